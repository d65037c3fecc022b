//! Cart-pole: linearise at the upright equilibrium from the generated Jacobians.
//!
//! `cargo run --example cartpole`

use ocp_runtime::check_model;
use ocp_toolkit::models::cartpole::{self, Params};

fn main() {
    let p = Params {
        m_cart: 1.0,
        m_pole: 0.1,
        l: 0.5,
        g: 9.81,
    }
    .to_array();
    let (x, u) = ([0.0; cartpole::NX], [0.0; cartpole::NU]);
    let (f, a, b) = cartpole::dynamics_jacobian(&x, &u, &p);
    assert!(f.iter().all(|v| *v == 0.0), "upright is an equilibrium");
    println!("linearisation x' = A x + B u at the upright equilibrium:");
    for (row_a, row_b) in a.iter().zip(&b) {
        println!("  A: {:>9.4?}   B: {:>8.4?}", row_a, row_b);
    }
    println!(
        "d f/d x non-zeros: {} of {}",
        cartpole::DYNAMICS_JAC_X.nnz(),
        cartpole::NX * cartpole::NX
    );

    let x = [0.2, 0.4, -0.5, 1.0];
    let u = [3.0];
    let report = check_model(&cartpole::Model, &x, &u, &p).expect("lengths from the model");
    print!("derivative check at x = {x:?}:\n{report}");
    assert!(report.within(1e-6));
}

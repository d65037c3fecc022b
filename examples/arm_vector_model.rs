//! The tray-shaped vector/matrix models: 21 states (tau, q, qd) and 37 states (+ Lambda).
//!
//! `cargo run --example arm_vector_model`

use ocp_runtime::check_model;
use ocp_toolkit::models::{arm21, arm37};

/// Deterministic, well-scaled parameters (a diagonally dominant inverse inertia).
fn params() -> arm37::Params {
    let m = |i: usize, j: usize, s: f64| ((i * 7 + j) as f64 * 0.37 + s).sin() * 0.1;
    arm37::Params {
        m_inv: std::array::from_fn(|i| {
            std::array::from_fn(|j| {
                if i == j {
                    1.0 + 0.1 * i as f64
                } else {
                    m(i, j, 0.0)
                }
            })
        }),
        coriolis: std::array::from_fn(|i| std::array::from_fn(|j| m(i, j, 1.0))),
        gravity: std::array::from_fn(|i| 10.0 * (i as f64).cos()),
        w_u: std::array::from_fn(|i| std::array::from_fn(|j| m(i, j, 2.0))),
        w_tau: std::array::from_fn(|i| std::array::from_fn(|j| m(i, j, 3.0))),
        w_0: std::array::from_fn(|i| 0.5 * (i as f64).sin()),
        q_ref: [0.0, 0.5, 0.0, -1.2, 0.0, 0.8, 0.0],
    }
}

fn main() {
    let p = params();
    println!(
        "arm37: NX = {}, NU = {}, NP = {}, NY = {}, NYN = {}, NH = {}",
        arm37::NX,
        arm37::NU,
        arm37::NP,
        arm37::NY,
        arm37::NYN,
        arm37::NH
    );
    for (name, s) in [
        ("d f/d x", arm37::DYNAMICS_JAC_X),
        ("d f/d u", arm37::DYNAMICS_JAC_U),
    ] {
        println!(
            "  {name}: {} structural non-zeros of {}",
            s.nnz(),
            s.rows * s.cols
        );
    }
    let x: [f64; arm37::NX] = std::array::from_fn(|i| 0.1 * (i as f64 * 1.3).sin());
    let u: [f64; arm37::NU] = std::array::from_fn(|i| (i as f64 * 0.7).cos());
    let (f, jac_x, _) = arm37::dynamics_jacobian(&x, &u, &p.to_array());
    println!("  qdd = {:.4?}", &f[14..21]);
    println!(
        "  d qdd_0 / d tau = {:.4?} (the first row of M^-1)",
        &jac_x[14][..7]
    );
    let report = check_model(&arm37::Model, &x, &u, &p.to_array()).expect("lengths from the model");
    print!("{report}");
    assert!(report.within(1e-6));

    let p21 = arm21::Params {
        m_inv: p.m_inv,
        coriolis: p.coriolis,
        gravity: p.gravity,
        q_ref: p.q_ref,
    };
    let x21: [f64; arm21::NX] = std::array::from_fn(|i| x[i]);
    let report =
        check_model(&arm21::Model, &x21, &u, &p21.to_array()).expect("lengths from the model");
    println!(
        "arm21: NX = {}, d f/d x non-zeros {}",
        arm21::NX,
        arm21::DYNAMICS_JAC_X.nnz()
    );
    assert!(report.within(1e-6), "{report}");
}

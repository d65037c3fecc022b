//! Unicycle: a model without parameters, with path constraints; drive a circle.
//!
//! `cargo run --example unicycle`

use ocp_runtime::check_model;
use ocp_toolkit::models::unicycle::{self, Input, State};

fn main() {
    println!(
        "unicycle: NX = {}, NU = {}, NP = {}, NH = {}",
        unicycle::NX,
        unicycle::NU,
        unicycle::NP,
        unicycle::NH
    );
    let u = Input {
        accel: 0.0,
        yaw_rate: 0.5,
    };
    let mut x = State {
        px: 0.0,
        py: -2.0,
        heading: 0.0,
        v: 1.0,
    };
    let dt = 0.01;
    for step in 0..=600 {
        if step % 150 == 0 {
            let (h, jac_x, _) = unicycle::constraints_jacobian(&x.to_array(), &u.to_array(), &[]);
            println!(
                "t = {:4.1} s  (px, py) = ({:+.3}, {:+.3})  lateral accel = {:.3}  radius = {:.3}  d radius/d (px, py) = ({:+.3}, {:+.3})",
                step as f64 * dt, x.px, x.py, h[0], h[1], jac_x[1][0], jac_x[1][1]
            );
        }
        let f = unicycle::dynamics(&x, &u);
        x = State::from_array(&std::array::from_fn(|i| {
            x.to_array()[i] + dt * f.to_array()[i]
        }));
    }
    let report = check_model(&unicycle::Model, &x.to_array(), &u.to_array(), &[])
        .expect("lengths from the model");
    print!("{report}");
    assert!(report.within(1e-6));
}

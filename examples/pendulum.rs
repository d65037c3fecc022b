//! Pendulum: simulate the plain-Rust dynamics, then print and check the generated Jacobians.
//!
//! `cargo run --example pendulum`

use ocp_runtime::check_model;
use ocp_toolkit::models::pendulum::{self, Input, Params, State};

/// One classic Runge-Kutta step of the user's own `dynamics`.
fn rk4(x: &State, u: &Input, p: &Params, dt: f64) -> State {
    let add = |a: &State, k: &State, h: f64| State {
        theta: a.theta + h * k.theta,
        omega: a.omega + h * k.omega,
    };
    let k1 = pendulum::dynamics(x, u, p);
    let k2 = pendulum::dynamics(&add(x, &k1, dt / 2.0), u, p);
    let k3 = pendulum::dynamics(&add(x, &k2, dt / 2.0), u, p);
    let k4 = pendulum::dynamics(&add(x, &k3, dt), u, p);
    State {
        theta: x.theta + dt / 6.0 * (k1.theta + 2.0 * k2.theta + 2.0 * k3.theta + k4.theta),
        omega: x.omega + dt / 6.0 * (k1.omega + 2.0 * k2.omega + 2.0 * k3.omega + k4.omega),
    }
}

fn main() {
    let p = Params {
        m: 1.0,
        l: 0.8,
        g: 9.81,
        b: 0.05,
    };
    let u = Input { torque: 0.0 };
    let mut x = State {
        theta: 2.5,
        omega: 0.0,
    };
    println!(
        "pendulum: NX = {}, NU = {}, NP = {}, NY = {}",
        pendulum::NX,
        pendulum::NU,
        pendulum::NP,
        pendulum::NY
    );
    for step in 0..=200 {
        if step % 50 == 0 {
            let energy = 0.5 * p.m * (p.l * x.omega).powi(2) - p.m * p.g * p.l * x.theta.cos();
            println!(
                "t = {:4.2} s  theta = {:+.4} rad  omega = {:+.4} rad/s  energy = {:.5} J",
                step as f64 * 0.01,
                x.theta,
                x.omega,
                energy
            );
        }
        x = rk4(&x, &u, &p, 0.01);
    }

    let (xa, ua, pa) = (x.to_array(), u.to_array(), p.to_array());
    let (f, jac_x, jac_u) = pendulum::dynamics_jacobian(&xa, &ua, &pa);
    println!("f = {f:?}\nd f/d x = {jac_x:?}\nd f/d u = {jac_u:?}");
    println!(
        "structural non-zeros of d f/d x: {:?}",
        pendulum::DYNAMICS_JAC_X.nonzeros
    );
    let report = check_model(&pendulum::Model, &xa, &ua, &pa).expect("lengths from the model");
    print!("{report}");
    assert!(report.within(1e-6));
}

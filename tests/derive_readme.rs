//! The README's "Declaring your own OCP" example, verbatim: it must compile and pass.

#[ocp_derive::ocp]
pub mod pendulum {
    pub struct State {
        pub theta: f64,
        pub omega: f64,
    }
    pub struct Input {
        pub torque: f64,
    }
    pub struct Params {
        pub m: f64,
        pub l: f64,
        pub g: f64,
    }

    pub fn dynamics(x: &State, u: &Input, p: &Params) -> State {
        State {
            theta: x.omega,
            omega: (u.torque - p.m * p.g * p.l * x.theta.sin()) / (p.m * p.l * p.l),
        }
    }
    pub fn stage_residual(x: &State, u: &Input, _p: &Params) -> [f64; 3] {
        [x.theta, x.omega, u.torque]
    }
    pub fn terminal_residual(x: &State, _p: &Params) -> [f64; 2] {
        [x.theta, x.omega]
    }
}

#[test]
fn jacobians_are_exact() {
    let (x, u, p) = ([0.3, -1.0], [0.5], [1.0, 0.8, 9.81]);
    let report = ocp_runtime::check_model(&pendulum::Model, &x, &u, &p).unwrap();
    assert!(report.within(1e-6), "{report}");
    // And the check is not vacuous: d omega' / d theta = -g cos(theta) / l.
    let (_, jac_x, _) = pendulum::dynamics_jacobian(&x, &u, &p);
    assert!((jac_x[1][0] + 9.81 * 0.3_f64.cos() / 0.8).abs() < 1e-12);
}

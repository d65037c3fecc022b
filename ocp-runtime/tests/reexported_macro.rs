//! The macro re-exported by the runtime (`#[ocp_runtime::ocp]`), and generated code that
//! reaches the runtime through another path (`crate = path`, for a renamed dependency).

use ocp_runtime::OcpModel;

/// The runtime under another name, as a renamed dependency would be.
pub(crate) use ocp_runtime as rt;

#[ocp_runtime::ocp]
pub mod decay {
    pub struct State {
        pub x: f64,
    }
    pub struct Input {
        pub u: f64,
    }
    pub fn dynamics(x: &State, u: &Input) -> State {
        State { x: -x.x + u.u }
    }
    pub fn stage_residual(x: &State, u: &Input) -> [f64; 2] {
        [x.x, u.u]
    }
}

#[rt::ocp(crate = crate::rt)]
pub mod renamed {
    pub struct State {
        pub x: f64,
        pub v: f64,
    }
    pub struct Input {
        pub f: f64,
    }
    pub fn dynamics(x: &State, u: &Input) -> State {
        State {
            x: x.v,
            v: u.f * x.x.cos(),
        }
    }
    pub fn stage_residual(x: &State, u: &Input) -> [f64; 3] {
        [x.x, x.v, u.f]
    }
}

fn assert_exact(report: ocp_runtime::ModelReport) {
    assert!(report.within(1e-6), "{report:?}");
}

#[test]
fn both_spellings_give_models_of_the_runtime() {
    assert_eq!(
        (
            <decay::Model as OcpModel>::NX,
            <decay::Model as OcpModel>::NY
        ),
        (1, 2)
    );
    assert_eq!(
        (
            <renamed::Model as OcpModel>::NX,
            <renamed::Model as OcpModel>::NU
        ),
        (2, 1)
    );
    assert_exact(ocp_runtime::check_model(&decay::Model, &[0.3], &[0.1], &[]).unwrap());
    assert_exact(ocp_runtime::check_model(&renamed::Model, &[0.3, -0.2], &[0.5], &[]).unwrap());
}

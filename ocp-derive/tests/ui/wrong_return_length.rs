#[ocp_derive::ocp]
pub mod m {
    pub struct State {
        pub a: f64,
        pub b: [f64; 2],
    }
    pub struct Input {
        pub f: f64,
    }
    pub fn dynamics(x: &State, u: &Input) -> State {
        State { a: x.a, b: [u.f, x.a] }
    }
    pub fn stage_residual(x: &State, u: &Input) -> [f64; 3] {
        [x.a, u.f]
    }
}

fn main() {}

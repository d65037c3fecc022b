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
        State { a: x.a.cbrt(), b: [u.f, x.a] }
    }
    pub fn stage_residual(x: &State, u: &Input) -> [f64; 2] {
        [x.zz, u.f]
    }
    pub fn terminal_residual(x: &State, u: &Input) -> [f64; 1] {
        [x.a + u.f]
    }
}

fn main() {}

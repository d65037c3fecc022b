#[ocp_derive::ocp]
pub mod m {
    pub struct State {
        pub a: f64,
        pub b: [f64; 2],
    }
    pub struct Input {
        pub f: f64,
    }
    pub fn stage_residual(x: &State, u: &Input) -> [f64; 2] {
        [x.a, u.f]
    }
}

fn main() {}

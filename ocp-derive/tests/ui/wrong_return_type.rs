#[ocp_derive::ocp]
pub mod m {
    pub struct State {
        pub a: f64,
        pub b: [f64; 2],
    }
    pub struct Input {
        pub f: f64,
    }
    pub fn dynamics(x: &State, u: &Input) -> [f64; 3] {
        [x.a, x.b[0], u.f]
    }
}

fn main() {}

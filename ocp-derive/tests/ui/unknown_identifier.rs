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
        State { a: x.b[0] * gain, b: [u.f, x.a] }
    }
}

fn main() {}

#[ocp_derive::ocp]
pub mod m {
    pub struct State {
        pub a: f64,
        pub b: [f64; 2],
    }
    pub struct Input {
        pub f: f64,
    }
    const dynamics: f64 = 1.0;
    pub fn dynamics(x: &State, u: &Input) -> State {
        State { a: x.a, b: [u.f, x.a] }
    }
}

fn main() {}

#[ocp_derive::ocp]
pub mod m {
    pub struct State {
        pub a: f64,
        pub b: [f64; 2],
    }
    pub struct Input {
        pub f: f64,
    }
    pub const NX: usize = 3;
    pub fn dynamics(x: &State, u: &Input) -> State {
        State { a: x.a, b: [u.f, x.a] }
    }
}

fn main() {}

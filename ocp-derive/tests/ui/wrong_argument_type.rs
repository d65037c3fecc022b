#[ocp_derive::ocp]
pub mod m {
    pub struct State {
        pub a: f64,
        pub b: [f64; 2],
    }
    pub struct Input {
        pub f: f64,
    }
    pub fn dynamics(x: &State, u: f64) -> State {
        State { a: x.a, b: [u, x.a] }
    }
}

fn main() {}

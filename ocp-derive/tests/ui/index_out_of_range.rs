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
        let k = 2;
        State { a: x.b[k], b: [u.f, x.a] }
    }
}

fn main() {}

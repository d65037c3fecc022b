#[ocp_derive::ocp]
pub mod m {
    pub struct State {
        pub a: f64,
        pub b: [f64; 2],
    }
    pub struct Input {
        pub f: f64,
    }
    fn twice(v: f64) -> f64 {
        twice(v) * 2.0
    }
    pub fn dynamics(x: &State, u: &Input) -> State {
        State { a: twice(x.a), b: [u.f, x.a] }
    }
}

fn main() {}

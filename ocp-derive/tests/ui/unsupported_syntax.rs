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
        let a = match 1 { 0 => x.a, _ => 0.0 };
        State { a, b: [u.f, x.a] }
    }
}

fn main() {}

#[ocp_derive::ocp(runtime = ocp_runtime)]
pub mod m {
    pub struct State {
        pub a: f64,
    }
    pub fn dynamics(x: &State) -> State {
        State { a: -x.a }
    }
}

fn main() {}

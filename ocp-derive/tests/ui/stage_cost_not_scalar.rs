#[ocp_derive::ocp(hessians)]
pub mod m {
    pub struct State {
        pub a: f64,
    }
    pub struct Input {
        pub u: f64,
    }
    pub fn dynamics(x: &State, u: &Input) -> State {
        State { a: -x.a + u.u }
    }
    pub fn stage_cost(x: &State, u: &Input) -> [f64; 1] {
        [x.a * x.a + u.u * u.u]
    }
}

fn main() {
    let _ = m::NX;
}

// A mistake inside the module is reported once, and the crate's uses of the generated
// items (`NX`, `Model` as an `OcpModel`) add no errors of their own.
#[ocp_derive::ocp]
pub mod m {
    pub struct State {
        pub a: f64,
    }
    pub struct Input {
        pub f: f64,
    }
    pub fn dynamics(x: &State, u: &Input) -> State {
        State { a: x.a * gain + u.f }
    }
}

fn nx<M: ocp_runtime::OcpModel>(_: &M) -> usize {
    M::NX
}

fn main() {
    let _ = m::NX + nx(&m::Model);
    let _ = m::dynamics(&m::State { a: 1.0 }, &m::Input { f: 0.0 });
}

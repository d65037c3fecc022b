//! The control loop allocates nothing: 1000 consecutive `step()` calls of a constructed
//! SQP-RTI solver with the Riccati backend, counted by a global allocator with a
//! thread-local counter (the test harness runs tests on several threads).

#[path = "sqp_models/mod.rs"]
mod sqp_models;

use ocp_runtime::alloc_count::{allocations, CountingAllocator};
use std::f64::consts::PI;

use ocp_runtime::qp::{IpmSettings, RiccatiIpm};
use ocp_runtime::sqp_rti::{ConstraintRow, SoftConstraint};
use ocp_runtime::{DiscreteDynamics, Erk, Error, SqpRti, SqpSettings};
use sqp_models::{CartPole, Pendulum, CARTPOLE_PARAMS};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn thousand_cartpole_steps_allocate_nothing() {
    let mut mpc = SqpRti::new(
        CartPole,
        Erk::rk4(0.05, 2).unwrap(),
        20,
        &[],
        SqpSettings::default(),
        |qp| RiccatiIpm::new(&qp.dims, IpmSettings::default()),
    )
    .unwrap();
    mpc.set_params_all(&CARTPOLE_PARAMS).unwrap();
    mpc.set_reference_all(&[0.0, PI, 0.0, 0.0, 0.0]).unwrap();
    mpc.set_terminal_reference(&[0.0, PI, 0.0, 0.0]).unwrap();
    mpc.set_weight_diag_all(&[2e3, 2e3, 2e-2, 2e-2, 2e-2])
        .unwrap();
    mpc.set_terminal_weight_diag(&[2e3, 2e3, 2e-2, 2e-2])
        .unwrap();
    mpc.set_input_bounds_all(&[-80.0], &[80.0]).unwrap();
    let mut plant = Erk::<CartPole>::rk4(0.05, 10).unwrap();
    let mut x = [0.0; 4];
    let mut x_next = [0.0; 4];

    let before = allocations();
    let mut solved = 0;
    for t in 0..1000 {
        // Moving reference of the cart position, set inside the loop like a user would.
        let p_ref = if (t / 200) % 2 == 0 { 0.0 } else { 0.5 };
        for k in 0..20 {
            mpc.set_reference(k, &[p_ref, PI, 0.0, 0.0, 0.0]).unwrap();
        }
        let out = mpc.step(&x).unwrap();
        solved += usize::from(out.status.is_success());
        let u = [out.u0[0]];
        plant.simulate(&CartPole, &x, &u, &CARTPOLE_PARAMS, &mut x_next);
        x = x_next;
        let _ = mpc.stats().time_qp;
    }
    let allocated = allocations() - before;
    assert_eq!(allocated, 0, "{allocated} allocations in 1000 steps");
    assert_eq!(solved, 1000);
    assert!(
        (x[1] - PI).abs() < 0.05,
        "the loop did real work: theta = {}",
        x[1]
    );
}

#[test]
fn soft_path_constrained_full_sqp_and_faults_allocate_nothing() {
    let soft = [
        SoftConstraint::new(ConstraintRow::State(1), 100.0, 1.0),
        SoftConstraint::new(ConstraintRow::Path(0), 100.0, 0.0),
    ];
    let mut mpc = SqpRti::new(
        Pendulum,
        Erk::rk4(0.05, 1).unwrap(),
        30,
        &soft,
        SqpSettings::full_sqp(3),
        |qp| RiccatiIpm::new(&qp.dims, IpmSettings::default()),
    )
    .unwrap();
    mpc.set_reference_all(&[PI, 0.0, 0.0]).unwrap();
    mpc.set_terminal_reference(&[PI, 0.0]).unwrap();
    mpc.set_weight_diag_all(&[10.0, 0.1, 0.01]).unwrap();
    mpc.set_input_bounds_all(&[-5.0], &[5.0]).unwrap();
    mpc.set_state_bounds_all(&[-10.0, -6.0], &[10.0, 6.0])
        .unwrap();
    mpc.set_path_bounds_all(&[-12.0], &[12.0]).unwrap();
    let mut plant = Erk::<Pendulum>::rk4(0.05, 10).unwrap();
    let mut x = [0.0; 2];
    let mut x_next = [0.0; 2];

    // 200 steps here (full SQP with soft rows costs several QPs a step); the 1000-step
    // count is the cart-pole test above.
    let before = allocations();
    let mut solved = 0;
    for t in 0..200 {
        if t % 50 == 25 {
            // A rejected measurement on the error path allocates nothing either.
            let r = mpc.step(&[f64::NAN, 0.0]);
            assert!(matches!(r, Err(Error::NonFinite { what: "x0", .. })));
        }
        let out = mpc.step(&x).unwrap();
        solved += usize::from(out.status.is_success());
        let u = [out.u0[0]];
        plant.simulate(&Pendulum, &x, &u, &[], &mut x_next);
        x = x_next;
    }
    let allocated = allocations() - before;
    assert_eq!(allocated, 0, "{allocated} allocations in 200 steps");
    assert_eq!(solved, 200);
    assert!(x[0].abs() > 0.1, "the loop did real work: theta = {}", x[0]);
}

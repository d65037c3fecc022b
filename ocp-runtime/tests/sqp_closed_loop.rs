//! Closed-loop behaviour of SQP-RTI on nonlinear models: cart-pole swing-up with force
//! limits and pendulum swing-up with torque limits, with both QP backends.

#[path = "sqp_models/mod.rs"]
mod sqp_models;

use std::f64::consts::PI;

use ocp_runtime::qp::{ClarabelQp, ClarabelSettings, IpmSettings, QpSolver, RiccatiIpm};
use ocp_runtime::{Erk, SqpRti, SqpSettings};
use sqp_models::{simulate_plant, CartPole, Pendulum, CARTPOLE_PARAMS};

const CART_DT: f64 = 0.05;
const CART_N: usize = 20;
const F_MAX: f64 = 80.0;

fn cartpole_mpc<Q: QpSolver>(
    make_qp: impl FnOnce(&ocp_runtime::qp::OcpQp) -> Q,
) -> SqpRti<CartPole, Erk<CartPole>, Q> {
    let mut mpc = SqpRti::new(
        CartPole,
        Erk::rk4(CART_DT, 2).unwrap(),
        CART_N,
        &[],
        SqpSettings::default(),
        |qp| Ok::<_, std::convert::Infallible>(make_qp(qp)),
    )
    .unwrap();
    mpc.set_params_all(&CARTPOLE_PARAMS).unwrap();
    mpc.set_reference_all(&[0.0, PI, 0.0, 0.0, 0.0]).unwrap();
    mpc.set_terminal_reference(&[0.0, PI, 0.0, 0.0]).unwrap();
    mpc.set_weight_diag_all(&[2e3, 2e3, 2e-2, 2e-2, 2e-2])
        .unwrap();
    mpc.set_terminal_weight_diag(&[2e3, 2e3, 2e-2, 2e-2])
        .unwrap();
    mpc.set_input_bounds_all(&[-F_MAX], &[F_MAX]).unwrap();
    mpc
}

/// Runs the cart-pole closed loop from hanging down for `steps` samples; returns the
/// state trajectory and the applied forces.
fn run_cartpole<Q: QpSolver>(
    mpc: &mut SqpRti<CartPole, Erk<CartPole>, Q>,
    steps: usize,
) -> (Vec<[f64; 4]>, Vec<f64>) {
    let mut x = [0.0; 4];
    let mut xs = vec![x];
    let mut us = Vec::new();
    for _ in 0..steps {
        let out = mpc.step(&x).expect("finite data");
        assert!(out.status.is_success(), "status {:?}", out.status);
        let u = out.u0[0];
        simulate_plant(&CartPole, &mut x, &[u], &CARTPOLE_PARAMS, CART_DT);
        xs.push(x);
        us.push(u);
    }
    (xs, us)
}

#[test]
fn cartpole_swings_up_and_stays_upright_riccati() {
    let mut mpc = cartpole_mpc(|qp| RiccatiIpm::new(&qp.dims, IpmSettings::default()).unwrap());
    let (xs, us) = run_cartpole(&mut mpc, 120);
    assert!(
        us.iter().all(|u| u.abs() <= F_MAX + 1e-6),
        "force limit violated"
    );
    assert!(
        us.iter().any(|u| u.abs() > F_MAX - 1e-3),
        "force limit never bit"
    );
    // The pole must reach the top and stay there for the last 2 seconds.
    for x in &xs[80..] {
        assert!(
            (x[1] - PI).abs() < 0.1,
            "pole not upright: theta = {}",
            x[1]
        );
    }
    let last = xs.last().unwrap();
    assert!(last[0].abs() < 0.1 && last[2].abs() < 0.1 && last[3].abs() < 0.1);
}

#[test]
fn cartpole_swings_up_with_clarabel_backend_too() {
    let mut mpc =
        cartpole_mpc(|qp| ClarabelQp::new(&qp.dims, ClarabelSettings::default()).unwrap());
    let (xs, us) = run_cartpole(&mut mpc, 100);
    assert!(us.iter().all(|u| u.abs() <= F_MAX + 1e-6));
    for x in &xs[80..] {
        assert!(
            (x[1] - PI).abs() < 0.1,
            "pole not upright: theta = {}",
            x[1]
        );
    }
}

const PEND_DT: f64 = 0.05;
const TAU_MAX: f64 = 5.0;
/// Limit on the mechanical power `|tau omega|` (the path constraint h), W.
const P_MAX: f64 = 12.0;

fn pendulum_mpc<Q: QpSolver>(
    n: usize,
    make_qp: impl FnOnce(&ocp_runtime::qp::OcpQp) -> Q,
) -> SqpRti<Pendulum, Erk<Pendulum>, Q> {
    let mut mpc = SqpRti::new(
        Pendulum,
        Erk::rk4(PEND_DT, 1).unwrap(),
        n,
        &[],
        SqpSettings::default(),
        |qp| Ok::<_, std::convert::Infallible>(make_qp(qp)),
    )
    .unwrap();
    mpc.set_reference_all(&[PI, 0.0, 0.0]).unwrap();
    mpc.set_terminal_reference(&[PI, 0.0]).unwrap();
    mpc.set_weight_diag_all(&[10.0, 0.1, 0.01]).unwrap();
    mpc.set_terminal_weight_diag(&[100.0, 10.0]).unwrap();
    mpc.set_input_bounds_all(&[-TAU_MAX], &[TAU_MAX]).unwrap();
    mpc
}

/// Runs the pendulum closed loop from hanging down, checking the torque limit and the
/// power limit `p_max` on every applied input; returns states and torques.
fn run_pendulum<Q: QpSolver>(
    mpc: &mut SqpRti<Pendulum, Erk<Pendulum>, Q>,
    steps: usize,
    p_max: f64,
) -> (Vec<[f64; 2]>, Vec<f64>) {
    let mut x = [0.0, 0.0];
    let mut xs = vec![x];
    let mut us = Vec::new();
    for _ in 0..steps {
        let out = mpc.step(&x).unwrap();
        assert!(out.status.is_success(), "status {:?}", out.status);
        let u = out.u0[0];
        assert!(u.abs() <= TAU_MAX + 1e-6, "torque limit violated: {u}");
        assert!(
            (u * x[1]).abs() <= p_max + 1e-6,
            "power limit violated: {}",
            u * x[1]
        );
        us.push(u);
        simulate_plant(&Pendulum, &mut x, &[u], &[], PEND_DT);
        xs.push(x);
    }
    (xs, us)
}

#[test]
fn pendulum_with_torque_and_power_limits_swings_up() {
    // tau_max = 5 N m < m g l = 9.81 N m: the pendulum cannot be lifted directly and
    // must be pumped up; the power limit |tau omega| <= 12 W (the path constraint h,
    // bilinear) caps the pumping. Both limits must bite and hold.
    let mut mpc = pendulum_mpc(60, |qp| {
        RiccatiIpm::new(&qp.dims, IpmSettings::default()).unwrap()
    });
    mpc.set_path_bounds_all(&[-P_MAX], &[P_MAX]).unwrap();
    let (xs, us) = run_pendulum(&mut mpc, 200, P_MAX);
    assert!(
        us.iter().filter(|u| u.abs() > TAU_MAX - 1e-3).count() > 5,
        "torque bound never bit"
    );
    let power_active = us
        .iter()
        .zip(&xs)
        .filter(|(u, x)| (*u * x[1]).abs() > P_MAX - 1e-3)
        .count();
    assert!(power_active > 5, "power bound never bit");
    for x in &xs[150..] {
        assert!(
            (x[0] - PI).abs() < 0.01 && x[1].abs() < 0.05,
            "not upright: {x:?}"
        );
    }
}

#[test]
fn pendulum_with_unbounded_path_rows_swings_up_clarabel() {
    // The path rows left at +-inf ("unbounded, cost nothing") must not change anything.
    let mut mpc = pendulum_mpc(60, |qp| {
        ClarabelQp::new(&qp.dims, ClarabelSettings::default()).unwrap()
    });
    let (xs, _) = run_pendulum(&mut mpc, 150, f64::INFINITY);
    for x in &xs[120..] {
        assert!(
            (x[0] - PI).abs() < 0.01 && x[1].abs() < 0.05,
            "not upright: {x:?}"
        );
    }
}

#[test]
fn pendulum_with_unbounded_path_rows_swings_up_riccati() {
    let mut mpc = pendulum_mpc(60, |qp| {
        RiccatiIpm::new(&qp.dims, IpmSettings::default()).unwrap()
    });
    let (xs, _) = run_pendulum(&mut mpc, 150, f64::INFINITY);
    for x in &xs[120..] {
        assert!(
            (x[0] - PI).abs() < 0.01 && x[1].abs() < 0.05,
            "not upright: {x:?}"
        );
    }
}

#[test]
fn riccati_and_clarabel_backends_give_the_same_feedback_along_a_swing_up() {
    // Both solvers see the same measured states (those of the Riccati closed loop), so
    // their plans must stay within the QP tolerances of each other at every step.
    let mut ric = cartpole_mpc(|qp| RiccatiIpm::new(&qp.dims, IpmSettings::default()).unwrap());
    let mut cla =
        cartpole_mpc(|qp| ClarabelQp::new(&qp.dims, ClarabelSettings::default()).unwrap());
    let mut x = [0.0; 4];
    let mut worst: f64 = 0.0;
    for _ in 0..60 {
        let ur = ric.step(&x).unwrap().u0[0];
        let uc = cla.step(&x).unwrap().u0[0];
        worst = worst.max((ur - uc).abs() / uc.abs().max(1.0));
        simulate_plant(&CartPole, &mut x, &[ur], &CARTPOLE_PARAMS, CART_DT);
    }
    // Measured: about 2e-7 (Riccati IPM tolerance 1e-6, Clarabel 1e-10).
    assert!(worst < 1e-5, "largest relative difference of u0: {worst:e}");
}

//! Bad input and faults: NaN/inf data are reported by name and leave the solver usable,
//! infeasible QPs give the slack (soft) or the shifted plan as fallback (hard), and
//! dimension mistakes are caught at construction and in the setters.

#[path = "sqp_models/mod.rs"]
mod sqp_models;

use ocp_runtime::qp::{
    ClarabelQp, ClarabelSettings, IpmSettings, OcpQp, QpSolver, QpStatus, RiccatiIpm,
};
use ocp_runtime::sqp_rti::{ConstraintRow, SoftConstraint};
use ocp_runtime::{Erk, Error, SqpRti, SqpSettings, SqpStatus};
use sqp_models::{CartPole, Pendulum, CARTPOLE_PARAMS};

const N: usize = 15;

fn riccati(qp: &OcpQp) -> Result<RiccatiIpm, ocp_runtime::qp::SolverError> {
    RiccatiIpm::new(&qp.dims, IpmSettings::default())
}

fn clarabel(qp: &OcpQp) -> Result<ClarabelQp, ocp_runtime::qp::QpError> {
    ClarabelQp::new(&qp.dims, ClarabelSettings::default())
}

fn cartpole() -> SqpRti<CartPole, Erk<CartPole>, RiccatiIpm> {
    let mut mpc = SqpRti::new(
        CartPole,
        Erk::rk4(0.05, 1).unwrap(),
        N,
        &[],
        SqpSettings::default(),
        riccati,
    )
    .unwrap();
    mpc.set_params_all(&CARTPOLE_PARAMS).unwrap();
    mpc.set_weight_diag_all(&[10.0, 10.0, 0.1, 0.1, 0.01])
        .unwrap();
    mpc.set_terminal_weight_diag(&[10.0, 10.0, 0.1, 0.1])
        .unwrap();
    mpc.set_input_bounds_all(&[-20.0], &[20.0]).unwrap();
    mpc
}

fn plan<M: ocp_runtime::OcpModel, D: ocp_runtime::DiscreteDynamics<M>, Q: QpSolver>(
    mpc: &SqpRti<M, D, Q>,
) -> (Vec<f64>, Vec<f64>) {
    let n = mpc.horizon();
    let x = (0..=n).flat_map(|k| mpc.state_plan(k).to_vec()).collect();
    let u = (0..n).flat_map(|k| mpc.input_plan(k).to_vec()).collect();
    (x, u)
}

const X0: [f64; 4] = [0.1, 0.2, 0.0, 0.0];

#[test]
fn nan_or_inf_in_x0_is_named_and_changes_nothing() {
    let mut mpc = cartpole();
    mpc.step(&X0).unwrap();
    mpc.prepare().unwrap();
    let before = plan(&mpc);
    for (index, bad) in [(2, f64::NAN), (0, f64::INFINITY), (3, f64::NEG_INFINITY)] {
        let mut x0 = X0;
        x0[index] = bad;
        match mpc.feedback(&x0) {
            Err(Error::NonFinite {
                what: "x0",
                index: i,
                ..
            }) => assert_eq!(i, index),
            other => panic!("expected NonFinite x0[{index}], got {other:?}"),
        }
        assert!(matches!(
            mpc.step(&x0),
            Err(Error::NonFinite { what: "x0", .. })
        ));
        assert_eq!(plan(&mpc), before, "a rejected call changed the plan");
    }
    // Still usable: the same feedback as a solver that never saw the bad calls.
    let u_after = mpc.feedback(&X0).unwrap().u0[0];
    let mut fresh = cartpole();
    fresh.step(&X0).unwrap();
    fresh.prepare().unwrap();
    let u_fresh = fresh.feedback(&X0).unwrap().u0[0];
    assert!((u_after - u_fresh).abs() < 1e-12, "{u_after} vs {u_fresh}");
}

#[test]
fn nan_parameter_is_named_by_stage_and_index_and_recoverable() {
    let mut mpc = cartpole();
    mpc.step(&X0).unwrap();
    let before = plan(&mpc);
    let mut p = CARTPOLE_PARAMS;
    p[2] = f64::NAN;
    mpc.set_params(7, &p).unwrap();
    let expect = |r: Result<(), Error>| match r {
        Err(Error::NonFinite {
            what: "parameter",
            stage: 7,
            index: 2,
            ..
        }) => {}
        other => panic!("expected NonFinite parameter[7][2], got {other:?}"),
    };
    expect(mpc.prepare());
    expect(mpc.feedback(&X0).map(|_| ()));
    expect(mpc.step(&X0).map(|_| ()));
    assert_eq!(plan(&mpc), before);
    // The message names the entry.
    let msg = mpc.prepare().unwrap_err().to_string();
    assert!(msg.contains("parameter[stage 7][2]"), "{msg}");
    mpc.set_params(7, &CARTPOLE_PARAMS).unwrap();
    let out = mpc.step(&X0).unwrap();
    assert_eq!(out.status, SqpStatus::Solved);
}

#[test]
fn nan_or_inf_reference_is_named() {
    let mut mpc = cartpole();
    mpc.set_reference(4, &[0.0, 0.0, f64::INFINITY, 0.0, 0.0])
        .unwrap();
    assert!(matches!(
        mpc.step(&X0),
        Err(Error::NonFinite {
            what: "y_ref",
            stage: 4,
            index: 2,
            ..
        })
    ));
    mpc.set_reference(4, &[0.0; 5]).unwrap();
    mpc.set_terminal_reference(&[f64::NAN, 0.0, 0.0, 0.0])
        .unwrap();
    assert!(matches!(
        mpc.step(&X0),
        Err(Error::NonFinite {
            what: "yN_ref",
            index: 0,
            ..
        })
    ));
    mpc.set_terminal_reference(&[0.0; 4]).unwrap();
    assert!(mpc.step(&X0).unwrap().status.is_success());
}

/// Pendulum with |omega| <= 1 at stages 1..N, torque |tau| <= 1, started at omega = 4:
/// the bound at stage 1 cannot hold.
fn pendulum_omega_bound<Q: QpSolver, E: ocp_runtime::IntoBackendError>(
    soft: &[SoftConstraint],
    make_qp: impl FnOnce(&OcpQp) -> Result<Q, E>,
) -> SqpRti<Pendulum, Erk<Pendulum>, Q> {
    let mut mpc = SqpRti::new(
        Pendulum,
        Erk::rk4(0.05, 1).unwrap(),
        N,
        soft,
        SqpSettings::default(),
        make_qp,
    )
    .unwrap();
    mpc.set_input_bounds_all(&[-1.0], &[1.0]).unwrap();
    mpc.set_state_bounds_all(&[-f64::INFINITY, -1.0], &[f64::INFINITY, 1.0])
        .unwrap();
    mpc
}

const X_FAST: [f64; 2] = [0.0, 4.0];

fn hard_infeasible_keeps_shifted_plan<Q: QpSolver>(
    mut mpc: SqpRti<Pendulum, Erk<Pendulum>, Q>,
) -> QpStatus {
    // A feasible step first, so that there is a plan to fall back on.
    let out = mpc.step(&[0.3, 0.2]).unwrap();
    assert_eq!(out.status, SqpStatus::Solved);
    let (x_old, u_old) = plan(&mpc);
    let out = mpc.step(&X_FAST).unwrap();
    let SqpStatus::QpFailure(qp_status) = out.status else {
        panic!("infeasible QP reported as {:?}", out.status);
    };
    // Fallback: the previous plan shifted by one stage.
    assert_eq!(out.u0, &u_old[1..2]);
    let (x_new, u_new) = plan(&mpc);
    assert_eq!(&x_new[..2 * N], &x_old[2..]);
    assert_eq!(&u_new[..N - 1], &u_old[1..]);
    assert!(!mpc.stats().status.is_success());
    // Usable afterwards.
    assert_eq!(mpc.step(&[0.3, 0.2]).unwrap().status, SqpStatus::Solved);
    qp_status
}

#[test]
fn hard_infeasible_qp_is_reported_with_the_shifted_plan_as_fallback_clarabel() {
    let status = hard_infeasible_keeps_shifted_plan(pendulum_omega_bound(&[], clarabel));
    assert_eq!(status, QpStatus::PrimalInfeasible);
}

#[test]
fn hard_infeasible_qp_is_reported_with_the_shifted_plan_as_fallback_riccati() {
    let status = hard_infeasible_keeps_shifted_plan(pendulum_omega_bound(&[], riccati));
    assert_eq!(status, QpStatus::PrimalInfeasible);
}

fn soft_bound_reports_slack<Q: QpSolver>(mut mpc: SqpRti<Pendulum, Erk<Pendulum>, Q>) -> f64 {
    let out = mpc.step(&X_FAST).unwrap();
    let status = out.status;
    assert_eq!(status, SqpStatus::Solved, "{:?}", mpc.stats());
    let slack = mpc.stats().max_slack;
    // omega_1 >= 4 - dt (g + d 4 + 1) roughly: at least 2.5 above the bound of 1.
    assert!(slack > 2.0, "slack {slack}");
    let x1 = mpc.state_plan(1)[1];
    assert!(
        (x1 - 1.0 - mpc.qp_solution().su[1][0]).abs() < 1e-6,
        "x1 = {x1}"
    );
    slack
}

#[test]
fn soft_state_bound_gives_a_solution_and_reports_the_slack() {
    let soft = [SoftConstraint::new(ConstraintRow::State(1), 1e3, 10.0)];
    soft_bound_reports_slack(pendulum_omega_bound(&soft, clarabel));
}

#[test]
fn soft_state_bound_riccati_agrees_with_clarabel_at_moderate_penalty() {
    let soft = [SoftConstraint::new(ConstraintRow::State(1), 100.0, 10.0)];
    let s_c = soft_bound_reports_slack(pendulum_omega_bound(&soft, clarabel));
    let s_r = soft_bound_reports_slack(pendulum_omega_bound(&soft, riccati));
    assert!(
        (s_c - s_r).abs() < 1e-5 * s_c,
        "Clarabel {s_c} vs Riccati {s_r}"
    );
}

#[test]
fn soft_state_bound_riccati_agrees_with_clarabel() {
    let soft = [SoftConstraint::new(ConstraintRow::State(1), 1e3, 10.0)];
    let s_c = soft_bound_reports_slack(pendulum_omega_bound(&soft, clarabel));
    let s_r = soft_bound_reports_slack(pendulum_omega_bound(&soft, riccati));
    assert!(
        (s_c - s_r).abs() < 1e-5 * s_c,
        "Clarabel {s_c} vs Riccati {s_r}"
    );
}

#[test]
fn exact_l1_penalty_leaves_feasible_problems_unchanged() {
    // From a state the hard problem can handle (energy too low to ever reach
    // |omega| = 1), a large L1 penalty gives zero slack and the hard solution.
    let soft = [SoftConstraint::new(ConstraintRow::State(1), 1e4, 0.0)];
    let mut hard = pendulum_omega_bound(&[], clarabel);
    let mut soft = pendulum_omega_bound(&soft, clarabel);
    let x0 = [0.1, 0.5];
    let out = hard.step(&x0).unwrap();
    assert_eq!(out.status, SqpStatus::Solved);
    let uh = out.u0[0];
    let us = soft.step(&x0).unwrap().u0[0];
    let st = (*hard.stats(), *soft.stats());
    assert!(soft.stats().max_slack < 1e-7, "{st:?}");
    assert!((uh - us).abs() < 1e-6, "{uh} vs {us}");
}

#[test]
fn dimension_and_range_mistakes_are_clear_errors() {
    let mut mpc = cartpole();
    assert_eq!(
        mpc.feedback(&[0.0; 3]).unwrap_err(),
        Error::DimensionMismatch {
            what: "x0",
            expected: 4,
            got: 3
        }
    );
    assert!(matches!(
        mpc.set_params(0, &[1.0; 3]),
        Err(Error::DimensionMismatch {
            what: "parameters",
            expected: 4,
            got: 3
        })
    ));
    assert!(matches!(
        mpc.set_params(N + 1, &CARTPOLE_PARAMS),
        Err(Error::StageOutOfRange {
            stage: 16,
            first: 0,
            last: 15,
            ..
        })
    ));
    assert!(matches!(
        mpc.set_reference(N, &[0.0; 5]),
        Err(Error::StageOutOfRange { what: "y_ref", .. })
    ));
    assert!(matches!(
        mpc.set_state_bounds(0, &[0.0; 4], &[1.0; 4]),
        Err(Error::StageOutOfRange {
            what: "state bounds",
            first: 1,
            ..
        })
    ));
    assert!(matches!(
        mpc.set_input_bounds(0, &[1.0], &[-1.0]),
        Err(Error::InvalidBounds {
            lower: 1.0,
            upper: -1.0,
            ..
        })
    ));
    assert!(matches!(
        mpc.set_input_bounds(0, &[f64::NAN], &[1.0]),
        Err(Error::NonFinite {
            what: "input bounds",
            ..
        })
    ));
    let mut w = [0.0; 25];
    w[1] = 1.0;
    assert!(matches!(
        mpc.set_weight(0, &w),
        Err(Error::AsymmetricWeight { row: 1, col: 0, .. })
    ));
    assert!(matches!(
        mpc.set_weight_diag(0, &[1.0, -1.0, 1.0, 1.0, 1.0]),
        Err(Error::Negative { index: 1, .. })
    ));
    assert!(matches!(
        mpc.set_terminal_weight(&[1.0; 9]),
        Err(Error::DimensionMismatch {
            what: "W_N",
            expected: 16,
            got: 9
        })
    ));
    // The rejected calls changed nothing: the solver still runs.
    assert!(mpc.step(&X0).unwrap().status.is_success());
}

#[test]
fn construction_mistakes_are_clear_errors() {
    let new = |n: usize, soft: &[SoftConstraint], s: SqpSettings| {
        SqpRti::new(Pendulum, Erk::rk4(0.05, 1).unwrap(), n, soft, s, clarabel).map(|_| ())
    };
    let ok = SqpSettings::default();
    assert!(matches!(
        new(0, &[], ok),
        Err(Error::InvalidSetting {
            name: "horizon",
            ..
        })
    ));
    assert!(matches!(
        new(
            5,
            &[SoftConstraint::new(ConstraintRow::State(2), 1.0, 0.0)],
            ok
        ),
        Err(Error::IndexOutOfRange {
            index: 2,
            size: 2,
            ..
        })
    ));
    assert!(matches!(
        new(
            5,
            &[SoftConstraint::new(ConstraintRow::Path(1), 1.0, 0.0)],
            ok
        ),
        Err(Error::IndexOutOfRange {
            index: 1,
            size: 1,
            ..
        })
    ));
    let twice = [
        SoftConstraint::new(ConstraintRow::Input(0), 1.0, 0.0),
        SoftConstraint::new(ConstraintRow::Input(0), 2.0, 0.0),
    ];
    assert!(matches!(
        new(5, &twice, ok),
        Err(Error::DuplicateSoft { index: 0, .. })
    ));
    let bad = SqpSettings {
        step_length: 1.5,
        ..ok
    };
    assert!(matches!(
        new(5, &[], bad),
        Err(Error::InvalidSetting {
            name: "step_length",
            ..
        })
    ));
    // A backend that refuses to be built: its error is passed through.
    let r = SqpRti::new(
        Pendulum,
        Erk::rk4(0.05, 1).unwrap(),
        5,
        &[],
        ok,
        |qp: &OcpQp| {
            RiccatiIpm::new(
                &qp.dims,
                IpmSettings {
                    max_iter: 0,
                    ..Default::default()
                },
            )
        },
    );
    let Err(Error::QpBackend(e)) = r else {
        panic!("expected a backend error");
    };
    // The backend's own error, kept: its type and its message.
    let ipm = e.inner().downcast_ref::<ocp_runtime::qp::SolverError>();
    assert!(ipm.is_some(), "{e:?}");
    assert!(e.to_string().contains("max_iter"), "{e}");
}

#[test]
fn stage_soft_penalties_are_set_and_checked() {
    let soft = [
        SoftConstraint::new(ConstraintRow::Input(0), 1.0, 0.0),
        SoftConstraint::new(ConstraintRow::State(1), 1.0, 0.0),
    ];
    let mut mpc = pendulum_omega_bound(&soft, clarabel);
    // The state bound does not exist at stage 0, the input bound not at N.
    assert!(matches!(
        mpc.set_soft_penalties(0, 1, 1.0, 1.0, 0.0, 0.0),
        Err(Error::StageOutOfRange {
            stage: 0,
            first: 1,
            ..
        })
    ));
    assert!(matches!(
        mpc.set_soft_penalties(N, 0, 1.0, 1.0, 0.0, 0.0),
        Err(Error::StageOutOfRange {
            stage: 15,
            last: 14,
            ..
        })
    ));
    assert!(matches!(
        mpc.set_soft_penalties(3, 2, 1.0, 1.0, 0.0, 0.0),
        Err(Error::IndexOutOfRange {
            index: 2,
            size: 2,
            ..
        })
    ));
    assert!(matches!(
        mpc.set_soft_penalties(3, 1, 1.0, -1.0, 0.0, 0.0),
        Err(Error::Negative { index: 1, .. })
    ));
    mpc.set_soft_penalties(3, 1, 5.0, 6.0, 7.0, 8.0).unwrap();
    mpc.set_soft_penalties(N, 1, 9.0, 9.0, 9.0, 9.0).unwrap();
    let qp = mpc.qp();
    // Stage 3 holds [input 0, state 1] in that order; stage N only the state bound.
    assert_eq!(qp.dims.soft_idx[3], vec![0, 2]);
    assert_eq!(
        (qp.zl[3][1], qp.zu[3][1], qp.zl2[3][1], qp.zu2[3][1]),
        (5.0, 6.0, 7.0, 8.0)
    );
    assert_eq!((qp.zl[3][0], qp.zl[4][1]), (1.0, 1.0));
    assert_eq!(qp.dims.soft_idx[N], vec![1]);
    assert_eq!(qp.zl[N][0], 9.0);
}

#[test]
fn a_model_evaluating_to_nan_is_a_qp_failure_not_a_panic() {
    // Zero parameters make the cart-pole dynamics 0/0: finite inputs, NaN outputs.
    fn run<Q: QpSolver, E: ocp_runtime::IntoBackendError>(
        make_qp: impl FnOnce(&OcpQp) -> Result<Q, E>,
    ) {
        let mut mpc = SqpRti::new(
            CartPole,
            Erk::rk4(0.05, 1).unwrap(),
            N,
            &[],
            SqpSettings::default(),
            make_qp,
        )
        .unwrap();
        mpc.set_params_all(&[0.0; 4]).unwrap();
        let out = mpc.step(&X0).unwrap();
        assert_eq!(out.status, SqpStatus::QpFailure(QpStatus::NanInData));
        assert_eq!(out.u0, &[0.0]);
        // Fixing the data recovers.
        mpc.set_params_all(&CARTPOLE_PARAMS).unwrap();
        assert_eq!(mpc.step(&X0).unwrap().status, SqpStatus::Solved);
        assert!(mpc.state_plan(N).iter().all(|v| v.is_finite()));
    }
    run(riccati);
    run(clarabel);
}

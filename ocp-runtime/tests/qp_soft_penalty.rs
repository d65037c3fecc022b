//! Soft constraints with large L1 penalties: the Riccati interior-point solver converges
//! and agrees with Clarabel when a soft row is active by a lot.
//!
//! The tray MPC keeps the non-sliding condition `Lambda >= 0` soft with an L1 penalty of
//! 1e3..1e5 so that its QP is never infeasible; the slack of such a row is then large
//! (the bound is violated by the initial state) while its multiplier sits near the L1
//! penalty. The fixed cases are a linearised pendulum whose angular velocity starts four
//! times above its soft bound; the property tests draw random QPs of the `qp_common`
//! families with penalties up to 1e5 and a soft state bound violated at `x_1`.

mod qp_common;

use ocp_runtime::qp::{
    kkt_residuals, ClarabelQp, ClarabelSettings, IpmSettings, OcpQp, QpSolution, QpSolver,
    QpStatus, RiccatiIpm,
};
use proptest::prelude::*;
use qp_common::{primal_rel_diff, random_qp, soft_pendulum as pendulum, Kind, Shape};

fn clarabel_reference(qp: &OcpQp) -> QpSolution {
    let settings = ClarabelSettings {
        tol_gap: 1e-12,
        tol_feas: 1e-12,
        ..ClarabelSettings::default()
    };
    let mut clarabel = ClarabelQp::new(&qp.dims, settings).unwrap();
    let mut sol = QpSolution::new(&qp.dims);
    let info = clarabel.solve(qp, &mut sol, false);
    // At tolerances of 1e-12 Clarabel can reach its iteration cap a hair short of them
    // (seen on one random case: residuals 5e-15 primal, 1e-7 dual, 8e-10 gap); such a
    // point is still a reference far tighter than the 1e-6 compared against.
    let nearly = info.status == QpStatus::MaxIterations
        && info.primal_residual <= 1e-9
        && info.dual_residual <= 1e-6
        && info.complementarity <= 1e-8;
    assert!(
        info.status == QpStatus::Solved || nearly,
        "clarabel: {info:?}"
    );
    sol
}

/// Solves with the default settings from `start` and checks the result against Clarabel:
/// status, objective (1e-6 relative), states and inputs (3e-5 relative: the default
/// tolerances are 1e-6 absolute, and with an L1 penalty of 1e3 on an active soft row a
/// complementarity of 2.5e-7 (mean) leaves the states 1.3e-5 from Clarabel's 1e-12
/// solution) and the slack of the soft row.
fn check_against_clarabel(qp: &OcpQp, start: &QpSolution, warm: bool) -> usize {
    let reference = clarabel_reference(qp);
    let mut ipm = RiccatiIpm::new(&qp.dims, IpmSettings::default()).unwrap();
    let mut sol = start.clone();
    let info = ipm.solve(qp, &mut sol, warm);
    assert_eq!(
        info.status,
        QpStatus::Solved,
        "riccati (warm {warm}): {info:?}"
    );
    let obj_ref = qp.objective(&reference);
    assert!(
        (info.objective - obj_ref).abs() <= 1e-6 * obj_ref.abs().max(1.0),
        "objective {} vs clarabel {obj_ref}",
        info.objective
    );
    let d = primal_rel_diff(&sol, &reference);
    assert!(d <= 3e-5, "solutions differ by {d:e}: {info:?}");
    let (s, s_ref) = (sol.max_slack(), reference.max_slack());
    assert!((s - s_ref).abs() <= 1e-5 * s_ref, "slack {s} vs {s_ref}");
    info.iterations
}

/// The start an SQP-RTI loop hands over on its first call: the state trajectory held at
/// `x0`, zero inputs and multipliers.
fn held_start(qp: &OcpQp) -> QpSolution {
    let mut sol = QpSolution::new(&qp.dims);
    for x in sol.x.iter_mut() {
        x.copy_from(&qp.x0);
    }
    sol
}

#[test]
fn pendulum_soft_bound_converges_for_large_l1_penalties() {
    for n in [10, 20] {
        for z1 in [1e2, 1e3, 1e4, 1e5] {
            for z2 in [10.0, 0.0] {
                let qp = pendulum(n, z1, z2);
                let zero = QpSolution::new(&qp.dims);
                let cold = check_against_clarabel(&qp, &zero, false);
                let warm_held = check_against_clarabel(&qp, &held_start(&qp), true);
                let warm0 = check_against_clarabel(&qp, &zero, true);

                // The slack really is used: omega_1 is about 2.5 above its bound.
                assert!(clarabel_reference(&qp).max_slack() > 2.0);
                eprintln!("N {n} z1 {z1:e} z2 {z2}: iterations cold {cold}, warm from zero {warm0}, warm held {warm_held}");
            }
        }
    }
}

/// Warm start from the solution of the same QP after the initial state moved: the
/// solver's own solution is a start with large soft multipliers and slacks. Also with the
/// real-time settings of the tray controller (a warm start barely pushed into the
/// interior, `mu_warm = 1e-8`, with and without the push scaled by the start's defect).
#[test]
fn pendulum_soft_bound_warm_started_along_a_sequence() {
    let rti = |scale: f64| IpmSettings {
        warm_start_defect_ratio: 1.0,
        mu_warm: 1e-8,
        mu_warm_defect_scale: scale,
        mu_warm_max: 1e-4,
        ..IpmSettings::default()
    };
    for settings in [IpmSettings::default(), rti(0.0), rti(1e-6), rti(1e-2)] {
        for z1 in [1e3, 1e5] {
            let mut qp = pendulum(15, z1, 10.0);
            let mut sol = QpSolution::new(&qp.dims);
            let mut ipm = RiccatiIpm::new(&qp.dims, settings).unwrap();
            for step in 0..8 {
                qp.x0[1] = 4.0 - 0.4 * step as f64;
                qp.x0[0] = 0.05 * step as f64;
                let info = ipm.solve(&qp, &mut sol, step > 0);
                let case = format!(
                    "z1 {z1:e} step {step} mu_warm {:e} scale {:e}",
                    settings.mu_warm, settings.mu_warm_defect_scale
                );
                assert_eq!(info.status, QpStatus::Solved, "{case}: {info:?}");
                let reference = clarabel_reference(&qp);
                let d = primal_rel_diff(&sol, &reference);
                assert!(d <= 1e-5, "{case}: solutions differ by {d:e}");
            }
        }
    }
}

/// The same sequence with the tray controller's current real-time settings: a warm start
/// pushed only to `mu_warm = 1e-12`, rebuilt with `mu_warm_max` when its steps stall
/// (`warm_restart_step`), no iterative refinement. The x0 moves of this sequence change
/// the active set, so the rescue runs, and every solve still matches Clarabel; without
/// the rescue the same tiny push needs more iterations in total.
#[test]
fn pendulum_soft_bound_sequence_with_warm_restarts() {
    let settings = |restart: f64| IpmSettings {
        warm_start_defect_ratio: 1.0,
        mu_warm: 1e-12,
        mu_warm_max: 1e-4,
        warm_restart_step: restart,
        refinement_steps: 0,
        ..IpmSettings::default()
    };
    for z1 in [1e3, 1e5] {
        let mut total = [0usize; 2];
        let mut restarts = [0usize; 2];
        for (v, restart) in [0.01, 0.0].into_iter().enumerate() {
            let mut qp = pendulum(15, z1, 10.0);
            let mut sol = QpSolution::new(&qp.dims);
            let mut ipm = RiccatiIpm::new(&qp.dims, settings(restart)).unwrap();
            for step in 0..8 {
                qp.x0[1] = 4.0 - 0.4 * step as f64;
                qp.x0[0] = 0.05 * step as f64;
                let info = ipm.solve(&qp, &mut sol, step > 0);
                let case = format!("z1 {z1:e} step {step} restart {restart}");
                assert_eq!(info.status, QpStatus::Solved, "{case}: {info:?}");
                let reference = clarabel_reference(&qp);
                let d = primal_rel_diff(&sol, &reference);
                assert!(d <= 3e-5, "{case}: solutions differ by {d:e}");
                total[v] += info.iterations;
            }
            restarts[v] = ipm.warm_restarts();
        }
        eprintln!(
            "z1 {z1:e}: iterations with / without the rescue {total:?}, restarts {restarts:?}"
        );
        assert!(restarts[0] > 0, "z1 {z1:e}: the rescue never ran");
        assert_eq!(restarts[1], 0);
        assert!(total[0] <= total[1], "z1 {z1:e}: {total:?}");
    }
}

/// Random QPs with soft rows, L1 penalties `10^e` for `e` in 2..5 and a state bound of
/// stage 1 made soft and violated by `gap` at the unconstrained reach.
fn soft_heavy(sh: &Shape, log_z1: f64, gap: f64) -> OcpQp {
    let (qp0, _) = random_qp(sh);
    let mut dims = qp0.dims.clone();
    let nu1 = dims.nu_at(1);
    if !dims.soft_idx[1].contains(&nu1) {
        dims.soft_idx[1].push(nu1);
    }
    let mut qp = OcpQp::new(dims.clone()).unwrap();
    // Copy the data; soft penalties are redrawn below.
    qp.x0 = qp0.x0.clone();
    qp.a = qp0.a.clone();
    qp.b = qp0.b.clone();
    qp.b_offset = qp0.b_offset.clone();
    qp.q_hess = qp0.q_hess.clone();
    qp.r_hess = qp0.r_hess.clone();
    qp.s_cross = qp0.s_cross.clone();
    qp.q_grad = qp0.q_grad.clone();
    qp.r_grad = qp0.r_grad.clone();
    qp.lbu = qp0.lbu.clone();
    qp.ubu = qp0.ubu.clone();
    qp.lbx = qp0.lbx.clone();
    qp.ubx = qp0.ubx.clone();
    qp.c = qp0.c.clone();
    qp.d = qp0.d.clone();
    qp.lg = qp0.lg.clone();
    qp.ug = qp0.ug.clone();
    let z1 = 10f64.powf(log_z1);
    for k in 0..=dims.n {
        for j in 0..dims.soft_idx[k].len() {
            // Penalties spread over two decades below z1, L2 sometimes zero.
            let f = 1.0 - 0.5 * ((j + k) % 3) as f64;
            qp.zl[k][j] = z1 * 10f64.powf(f - 1.0);
            qp.zu[k][j] = z1 * 10f64.powf(-f);
            qp.zl2[k][j] = if (j + k) % 2 == 0 { 0.0 } else { 10.0 };
            qp.zu2[k][j] = if (j + k) % 2 == 0 { 10.0 } else { 0.0 };
        }
    }
    // x_1[0] reachable range: A x0 + b + B u, u within the stage-0 input bounds when
    // they are finite. Put the lower bound `gap` above the largest value |u| <= 2 gives.
    let x1 = &qp.a[0] * &qp.x0 + &qp.b_offset[0];
    let reach: f64 = (0..dims.nu).map(|j| qp.b[0][(0, j)].abs() * 2.0).sum();
    qp.lbx[1][0] = x1[0] + reach + gap;
    qp.ubx[1][0] = f64::INFINITY;
    for i in 0..dims.nu {
        qp.lbu[0][i] = qp.lbu[0][i].max(-2.0);
        qp.ubu[0][i] = qp.ubu[0][i].min(2.0);
        if qp.lbu[0][i] > qp.ubu[0][i] {
            qp.lbu[0][i] = -2.0;
            qp.ubu[0][i] = 2.0;
        }
    }
    qp
}

fn heavy_shape() -> impl Strategy<Value = (Shape, f64, f64, bool)> {
    (
        1usize..=12,
        1usize..=8,
        1usize..=4,
        0usize..=2,
        any::<u64>(),
        2.0f64..=5.0,
        0.5f64..=5.0,
        any::<bool>(),
    )
        .prop_map(|(n, nx, nu, ng, seed, log_z1, gap, warm)| {
            let sh = Shape {
                n,
                nx,
                nu,
                ng,
                soft: true,
                kind: Kind::Regular,
                seed,
            };
            (sh, log_z1, gap, warm)
        })
}

proptest! {
    #![proptest_config(qp_common::proptest_config(200))]
    #[test]
    fn large_l1_penalties_agree_with_clarabel((sh, log_z1, gap, warm) in heavy_shape()) {
        let qp = soft_heavy(&sh, log_z1, gap);
        let reference = clarabel_reference(&qp);
        // Tighter than the defaults, the stationarity relative to the penalty: with
        // multipliers near z1 = 1e4..1e5, products of 1e-9 mean slacks of ~1e-14, where
        // the condensed weight nu / sig ~ 1e18 leaves few digits and the stationarity
        // stalls near 1e-9 z1 (a known limit, see the solver docs). Products to 1e-7:
        // the objective is then within (number of pairs) x 1e-7 of the optimum.
        let z1 = 10f64.powf(log_z1);
        let tol_stationarity = 1e-9 * z1;
        let tol_complementarity = 1e-7;
        let settings = IpmSettings {
            tol_stationarity,
            tol_equality: 1e-10,
            tol_inequality: 1e-10,
            tol_complementarity,
            ..IpmSettings::default()
        };
        let pairs: usize = (0..=qp.dims.n)
            .map(|k| 2 * (qp.dims.rows_at(k) + qp.dims.soft_idx[k].len()))
            .sum();
        let mut ipm = RiccatiIpm::new(&qp.dims, settings).unwrap();
        // The warm variant starts from the reference moved off the optimum.
        let mut sol = QpSolution::new(&qp.dims);
        if warm {
            sol = reference.clone();
            for x in sol.x.iter_mut().chain(sol.u.iter_mut()) {
                x.iter_mut().for_each(|e| *e = 0.9 * *e + 0.05);
            }
        }
        let info = ipm.solve(&qp, &mut sol, warm);
        prop_assert_eq!(info.status, QpStatus::Solved, "{:?} z1 1e{} gap {} warm {}: {:?}", sh, log_z1, gap, warm, info);
        let obj_ref = qp.objective(&reference);
        let gap = pairs as f64 * tol_complementarity;
        prop_assert!(
            (info.objective - obj_ref).abs() <= 1e-6 * obj_ref.abs().max(1.0) + gap,
            "objective {} vs clarabel {} on {:?}", info.objective, obj_ref, sh
        );
        let kkt = kkt_residuals(&qp, &sol);
        prop_assert!(
            kkt.primal < 1e-8 && kkt.dual < 2.0 * tol_stationarity,
            "{:?} on {:?}", kkt, sh
        );
        prop_assert!(sol.max_slack() > 0.1, "the soft bound of x_1 needs slack");
    }
}

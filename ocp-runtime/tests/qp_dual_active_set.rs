//! The dual active-set solver on the condensed QP agrees with Clarabel on random OCP QPs
//! (regular, degenerate, nearly infeasible; hard and soft rows, L1-only and L1 + L2
//! slack penalties), reports infeasibility alike, passes the independent KKT check, and
//! warm-started along a sequence of initial states ends where a cold solve does, in fewer
//! working-set changes.

mod qp_common;

use ocp_runtime::qp::{
    kkt_residuals, ClarabelQp, ClarabelSettings, DasSettings, DualActiveSet, QpSolution, QpSolver,
    QpStatus,
};
use proptest::prelude::*;
use qp_common::{
    primal_rel_diff, random_qp, shapes, soft_pendulum, strict_complementarity_margin, Kind, Shape,
};

fn settings() -> DasSettings {
    DasSettings {
        primal_tol: 1e-10,
        // Cold solves of the nearly infeasible family hold a few hundred rows.
        max_iterations: 5000,
        ..DasSettings::default()
    }
}

fn shape(kind: Kind) -> impl Strategy<Value = Shape> {
    shapes(kind, (20, 30, 8, 5))
}

fn reference(qp: &ocp_runtime::qp::OcpQp, kind: Kind) -> (QpSolution, ocp_runtime::qp::QpInfo) {
    let tol = if kind == Kind::Degenerate {
        1e-10
    } else {
        1e-12
    };
    let mut clarabel = ClarabelQp::new(
        &qp.dims,
        ClarabelSettings {
            tol_gap: tol,
            tol_feas: tol,
            accept_almost_solved: true,
            ..ClarabelSettings::default()
        },
    )
    .unwrap();
    let mut sc = QpSolution::new(&qp.dims);
    let ic = clarabel.solve(qp, &mut sc, false);
    if matches!(
        ic.status,
        QpStatus::MaxIterations | QpStatus::NumericalFailure
    ) && tol < 1e-10
    {
        // At 1e-12 Clarabel occasionally stalls or fails on a case it solves at 1e-10
        // (as in `qp_vs_clarabel.rs`): the reference is then taken there.
        let mut clarabel = ClarabelQp::new(
            &qp.dims,
            ClarabelSettings {
                tol_gap: 1e-10,
                tol_feas: 1e-10,
                accept_almost_solved: true,
                ..ClarabelSettings::default()
            },
        )
        .unwrap();
        let ic = clarabel.solve(qp, &mut sc, false);
        return (sc, ic);
    }
    (sc, ic)
}

fn compare(sh: &Shape) -> Result<(), TestCaseError> {
    let (qp, strictly_convex) = random_qp(sh);
    let (sc, ic) = reference(&qp, sh.kind);
    let mut das = DualActiveSet::new(&qp.dims, settings()).unwrap();
    let mut sd = QpSolution::new(&qp.dims);
    let id = das.solve(&qp, &mut sd, false);
    if sh.kind == Kind::Infeasible {
        prop_assert_eq!(
            ic.status,
            QpStatus::PrimalInfeasible,
            "clarabel on {:?}",
            sh
        );
        // A few hard infeasible QPs make the method cycle to its cap, or its multipliers
        // diverge along a nearly dependent working set until the final check of the point
        // fails (a numerical failure; see `infeasibility_is_detected_on_most_seeded_qps`);
        // none is reported solved.
        prop_assert!(
            matches!(
                id.status,
                QpStatus::PrimalInfeasible | QpStatus::MaxIterations | QpStatus::NumericalFailure
            ),
            "das on {:?}: {:?}",
            sh,
            id
        );
        return Ok(());
    }
    prop_assert_eq!(ic.status, QpStatus::Solved, "clarabel on {:?}", sh);
    prop_assert_eq!(id.status, QpStatus::Solved, "das on {:?}: {:?}", sh, id);
    let kkt = kkt_residuals(&qp, &sd);
    // Degenerate QPs hold dependent rows with multipliers up to ~1e6, whose products with
    // a slack at rounding level reach ~1e-6.
    let comp_tol = if sh.kind == Kind::Degenerate {
        1e-5
    } else {
        1e-6
    };
    // The same on the objective (both points KKT to their tolerances, Clarabel's at 1e-10).
    let obj_tol = if sh.kind == Kind::Degenerate {
        1e-5
    } else {
        1e-6
    };
    prop_assert!(
        kkt.primal < 1e-8 && kkt.dual < 1e-7 && kkt.complementarity < comp_tol,
        "KKT residuals {:?} on {:?}",
        kkt,
        sh
    );
    let scale = ic.objective.abs().max(1.0);
    let kkt_ref = kkt_residuals(&qp, &sc);
    let ref_is_kkt = kkt_ref.primal < 1e-6 && kkt_ref.dual < 1e-6 && kkt_ref.complementarity < 1e-6;
    if ref_is_kkt {
        prop_assert!(
            (id.objective - ic.objective).abs() <= obj_tol * scale,
            "objective {} vs clarabel {} on {:?}",
            id.objective,
            ic.objective,
            sh
        );
    }
    if strictly_convex && strict_complementarity_margin(&qp, &sc) >= 1e-5 {
        let d = primal_rel_diff(&sd, &sc);
        // Nearly infeasible QPs' 1e-4 boxes make the solution sensitive at the 1e-6 level.
        let tol = if sh.kind == Kind::NearlyInfeasible {
            1e-5
        } else {
            1e-6
        };
        prop_assert!(d <= tol, "solutions differ by {:e} on {:?}", d, sh);
    }
    // Warm-started from its own solution, the solver confirms it without changes.
    let mut again = sd.clone();
    let iw = das.solve(&qp, &mut again, true);
    prop_assert_eq!(iw.status, QpStatus::Solved);
    // On regular QPs the warm start from the solution itself confirms it at once. Degenerate
    // QPs have non-unique multipliers and dependent rows, which the warm start leaves out,
    // and nearly infeasible ones multipliers at the noise level of their 1e-4 boxes: there
    // re-finding them can cost as many changes as a cold solve (seen: 26 against 25, one
    // case in 6000), so only the end point is checked.
    if sh.kind == Kind::Regular {
        prop_assert!(
            iw.iterations <= 1,
            "{} changes from the solution itself on {:?}",
            iw.iterations,
            sh
        );
    }
    // The same point up to the conditioning of a different (degenerate) working set.
    let same_tol = if sh.kind == Kind::Regular { 1e-7 } else { 1e-5 };
    prop_assert!(primal_rel_diff(&again, &sd) <= same_tol);
    Ok(())
}

proptest! {
    #![proptest_config(qp_common::proptest_config(160))]
    #[test]
    fn agrees_on_regular_qps(sh in shape(Kind::Regular)) {
        compare(&sh)?;
    }
}

proptest! {
    #![proptest_config(qp_common::proptest_config(60))]
    #[test]
    fn agrees_on_degenerate_qps(sh in shape(Kind::Degenerate)) {
        compare(&sh)?;
    }

    #[test]
    fn agrees_on_nearly_infeasible_qps(sh in shape(Kind::NearlyInfeasible)) {
        compare(&sh)?;
    }

    #[test]
    fn detects_infeasible_qps(sh in shape(Kind::Infeasible)) {
        compare(&sh)?;
    }
}

/// Along a sequence of initial states (the MPC's use), warm starts reach the cold
/// solutions with fewer working-set changes in total.
#[test]
fn warm_starts_along_an_x0_sequence() {
    let mut qp = soft_pendulum(20, 50.0, 1.0);
    let mut das = DualActiveSet::new(&qp.dims, settings()).unwrap();
    let mut cold = DualActiveSet::new(&qp.dims, settings()).unwrap();
    let mut warm = QpSolution::new(&qp.dims);
    let (mut it_warm, mut it_cold) = (0, 0);
    let x00 = qp.x0.clone();
    for step in 0..40 {
        let t = step as f64 * 0.15;
        qp.x0 = &x00 * t.cos() + x00.map(|v| 0.3 * v) * t.sin();
        let iw = das.solve(&qp, &mut warm, step > 0);
        let mut sc = QpSolution::new(&qp.dims);
        let ic = cold.solve(&qp, &mut sc, false);
        assert_eq!(
            (iw.status, ic.status),
            (QpStatus::Solved, QpStatus::Solved),
            "step {step}"
        );
        let d = primal_rel_diff(&warm, &sc);
        assert!(d < 1e-8, "step {step}: warm and cold differ by {d:e}");
        let kkt = kkt_residuals(&qp, &warm);
        assert!(kkt.primal < 1e-8 && kkt.dual < 1e-7, "step {step}: {kkt:?}");
        it_warm += iw.iterations;
        it_cold += ic.iterations;
    }
    assert!(
        it_warm * 2 < it_cold,
        "warm {it_warm} vs cold {it_cold} changes"
    );
}

/// A preparation phase (condensing and factorisation before `x0` is known) changes
/// nothing: along an x0 sequence, prepared and unprepared solves agree bit for bit, in
/// the same number of working-set changes; a NaN x0 after a preparation is still caught.
#[test]
fn a_preparation_phase_changes_no_solution() {
    let mut qp = soft_pendulum(20, 50.0, 1.0);
    let mut prepared = DualActiveSet::new(&qp.dims, settings()).unwrap();
    let mut plain = DualActiveSet::new(&qp.dims, settings()).unwrap();
    let (mut sp, mut sq) = (QpSolution::new(&qp.dims), QpSolution::new(&qp.dims));
    let x00 = qp.x0.clone();
    for step in 0..30 {
        prepared.prepare(&qp);
        let t = step as f64 * 0.2;
        qp.x0 = &x00 * t.cos() + x00.map(|v| 0.3 * v) * t.sin();
        let ip = prepared.solve(&qp, &mut sp, step > 0);
        let iq = plain.solve(&qp, &mut sq, step > 0);
        assert_eq!(ip.status, QpStatus::Solved, "step {step}");
        assert_eq!(
            (ip.status, ip.iterations),
            (iq.status, iq.iterations),
            "step {step}"
        );
        assert_eq!(sp.x, sq.x, "step {step}");
        assert_eq!(sp.u, sq.u, "step {step}");
        assert_eq!(sp.lam_lower, sq.lam_lower, "step {step}");
    }
    prepared.prepare(&qp);
    qp.x0[0] = f64::NAN;
    assert_eq!(
        prepared.solve(&qp, &mut sp, true).status,
        QpStatus::NanInData
    );
}

/// Over 200 seeded infeasible QPs (hard, and with soft rows of every penalty kind),
/// infeasibility is reported on almost all and none is reported solved.
#[test]
fn infeasibility_is_detected_on_most_seeded_qps() {
    let (mut detected, mut capped) = (0, 0);
    for seed in 0..200u64 {
        let sh = Shape {
            n: 1 + (seed % 15) as usize,
            nx: 1 + (seed * 7 % 30) as usize,
            nu: 1 + (seed * 3 % 7) as usize,
            ng: (seed % 4) as usize,
            soft: seed % 2 == 0,
            kind: Kind::Infeasible,
            seed: seed * 7919 + 13,
        };
        let (qp, _) = random_qp(&sh);
        let mut das = DualActiveSet::new(&qp.dims, settings()).unwrap();
        let mut sol = QpSolution::new(&qp.dims);
        match das.solve(&qp, &mut sol, false).status {
            QpStatus::PrimalInfeasible => detected += 1,
            QpStatus::MaxIterations | QpStatus::NumericalFailure => capped += 1,
            other => panic!("{other:?} on {sh:?}"),
        }
    }
    assert!(detected >= 195, "detected {detected}, capped {capped}");
}

#[test]
fn bad_settings_are_rejected() {
    let qp = soft_pendulum(3, 1.0, 0.0);
    for s in [
        DasSettings {
            max_iterations: 0,
            ..DasSettings::default()
        },
        DasSettings {
            primal_tol: 0.0,
            ..DasSettings::default()
        },
        DasSettings {
            singular_tol: f64::NAN,
            ..DasSettings::default()
        },
    ] {
        let e = DualActiveSet::new(&qp.dims, s).unwrap_err();
        assert!(e.to_string().contains("invalid"), "{e}");
    }
}

/// A scalar chain x+ = x + u, unit weights, `ng0` general rows at stage 0.
fn scalar_chain(n: usize, ng0: usize) -> ocp_runtime::qp::OcpQp {
    let mut dims = ocp_runtime::qp::QpDims::new(n, 1, 1);
    dims.ng[0] = ng0;
    let mut qp = ocp_runtime::qp::OcpQp::new(dims).unwrap();
    for k in 0..n {
        qp.a[k][(0, 0)] = 1.0;
        qp.b[k][(0, 0)] = 1.0;
        qp.r_hess[k][(0, 0)] = 1.0;
        qp.r_grad[k][0] = 0.3;
    }
    for k in 0..=n {
        qp.q_hess[k][(0, 0)] = 1.0;
    }
    qp.x0[0] = 1.0;
    qp
}

fn solve_das(qp: &ocp_runtime::qp::OcpQp) -> (QpSolution, ocp_runtime::qp::QpInfo) {
    let mut das = DualActiveSet::new(&qp.dims, DasSettings::default()).unwrap();
    let mut sol = QpSolution::new(&qp.dims);
    let info = das.solve(qp, &mut sol, false);
    (sol, info)
}

/// Exact equalities (`lb == ub`) enter only when violated, on the violated side: redundant
/// consistent ones, one on a state the first input does not reach, and random QPs with
/// every third hard box pinned at Clarabel's optimum are solved (found by review: they
/// were reported infeasible).
#[test]
fn exact_equalities_are_solved() {
    let mut qp = scalar_chain(2, 1);
    qp.lbu[0][0] = 0.5;
    qp.ubu[0][0] = 0.5;
    qp.d[0][(0, 0)] = 1.0;
    qp.lg[0][0] = 0.5;
    qp.ug[0][0] = 0.5;
    let (sol, info) = solve_das(&qp);
    assert_eq!(info.status, QpStatus::Solved);
    assert!(kkt_residuals(&qp, &sol).primal < 1e-9);
    let mut qp = soft_pendulum(5, 50.0, 1.0);
    let x1 = &qp.a[0] * &qp.x0 + &qp.b_offset[0];
    qp.lbx[1][0] = x1[0];
    qp.ubx[1][0] = x1[0];
    assert_eq!(solve_das(&qp).1.status, QpStatus::Solved);
    for seed in 0..100u64 {
        let sh = Shape {
            n: 1 + (seed % 6) as usize,
            nx: 1 + (seed % 5) as usize,
            nu: 1 + (seed % 3) as usize,
            ng: (seed % 3) as usize,
            soft: seed % 2 == 0,
            kind: Kind::Regular,
            seed,
        };
        let (mut qp, _) = random_qp(&sh);
        let (sc, ic) = reference(&qp, Kind::Regular);
        assert_eq!(ic.status, QpStatus::Solved);
        let mut count = 0;
        for k in 0..=qp.dims.n {
            let nu = qp.dims.nu_at(k);
            for i in 0..qp.dims.rows_at(k) {
                let (lb, ub) = qp.row_bounds(k, i);
                let state_at_0 = k == 0 && i >= nu && i < nu + qp.dims.nx;
                if state_at_0
                    || qp.dims.soft_idx[k].contains(&i)
                    || !lb.is_finite()
                    || !ub.is_finite()
                {
                    continue;
                }
                count += 1;
                if count % 3 == 0 && i < nu + qp.dims.nx {
                    let v = if i < nu { sc.u[k][i] } else { sc.x[k][i - nu] };
                    qp_common::set_row_bounds(&mut qp, k, i, v, v);
                }
            }
        }
        let (_, ic) = reference(&qp, Kind::Regular);
        let (sol, info) = solve_das(&qp);
        let kkt = kkt_residuals(&qp, &sol);
        assert_eq!(info.status, QpStatus::Solved, "{sh:?}");
        assert!(kkt.primal < 1e-6 && kkt.dual < 1e-6, "{sh:?}: {kkt:?}");
        assert!(
            (info.objective - ic.objective).abs() < 1e-5 * ic.objective.abs().max(1.0),
            "{sh:?}: {} vs clarabel {}",
            info.objective,
            ic.objective
        );
    }
}

/// Bounds no point meets (`lb > ub`, `lb = ub = +inf`) are infeasible, not solved at a
/// violating point; a semidefinite condensed Hessian is a numerical failure (the dual
/// needs `L^-1`), which the fallback to the interior point then solves.
#[test]
fn impossible_bounds_and_semidefinite_hessians_are_not_solved() {
    let mut qp = scalar_chain(2, 0);
    qp.lbu[0][0] = 1.0;
    qp.ubu[0][0] = 0.0;
    assert_eq!(solve_das(&qp).1.status, QpStatus::PrimalInfeasible);
    let mut qp = scalar_chain(2, 0);
    qp.lbu[1][0] = f64::INFINITY;
    qp.ubu[1][0] = f64::INFINITY;
    assert_eq!(solve_das(&qp).1.status, QpStatus::PrimalInfeasible);
    let mut qp = scalar_chain(2, 0);
    qp.r_hess[1][(0, 0)] = 0.0;
    qp.q_hess[2][(0, 0)] = 0.0;
    qp.lbu[1][0] = -1.0;
    qp.ubu[1][0] = 1.0;
    assert_eq!(solve_das(&qp).1.status, QpStatus::NumericalFailure);
    let (sc, ic) = reference(&qp, Kind::Regular);
    let mut both = ocp_runtime::qp::Fallback::new(
        &qp.dims,
        DualActiveSet::new(&qp.dims, DasSettings::default()).unwrap(),
        ocp_runtime::qp::RiccatiIpm::new(&qp.dims, ocp_runtime::qp::IpmSettings::default())
            .unwrap(),
    );
    let mut sol = QpSolution::new(&qp.dims);
    let info = both.solve(&qp, &mut sol, false);
    assert_eq!((info.status, both.fallbacks()), (QpStatus::Solved, 1));
    assert!(
        (info.objective - ic.objective).abs() < 1e-6,
        "{info:?} vs {ic:?}"
    );
    assert!((sol.u[1][0] - sc.u[1][0]).abs() < 1e-4);
}

/// A soft row with a stiff L2 penalty, dependent on hard equalities, is violated, never
/// infeasible (found by review: its pivot, at least 1 / w, failed a relative test). At
/// w = 1e12 the dual system's condition (~w) costs the hard rows their tolerance: a
/// numerical failure, for a fallback solver, but not "infeasible".
#[test]
fn stiff_soft_rows_never_make_a_qp_infeasible() {
    for w in [1.0, 1e6, 1e9, 1e12] {
        let mut dims = ocp_runtime::qp::QpDims::new(1, 1, 2);
        dims.ng[0] = 1;
        dims.soft_idx[0] = vec![3]; // rows: 2 inputs, 1 state (fixed at k = 0), the general
        let mut qp = ocp_runtime::qp::OcpQp::new(dims).unwrap();
        qp.a[0][(0, 0)] = 1.0;
        qp.b[0][(0, 0)] = 1.0;
        qp.b[0][(0, 1)] = 1.0;
        qp.r_hess[0] = nalgebra::DMatrix::identity(2, 2);
        qp.q_hess[1][(0, 0)] = 1.0;
        for i in 0..2 {
            qp.lbu[0][i] = 0.0;
            qp.ubu[0][i] = 0.0;
        }
        qp.d[0][(0, 0)] = 1.0;
        qp.d[0][(0, 1)] = 1.0;
        qp.ug[0][0] = -1.0;
        qp.zu[0][0] = 1.0;
        qp.zu2[0][0] = w;
        qp.zl[0][0] = 1.0;
        let (sol, info) = solve_das(&qp);
        if w > 1e10 {
            assert_ne!(info.status, QpStatus::PrimalInfeasible);
            continue;
        }
        assert_eq!(info.status, QpStatus::Solved, "w {w:e}");
        // The hard rows hold to rounding, amplified by the dual system's condition (w).
        assert!(
            (sol.su[0][0] - 1.0).abs() < 1e-6,
            "w {w:e}: slack {}",
            sol.su[0][0]
        );
    }
}

/// A previous solution of other dimensions is refused, not indexed out of bounds.
#[test]
fn solutions_of_other_dimensions_are_refused() {
    let qp = scalar_chain(3, 0);
    let mut das = DualActiveSet::new(&qp.dims, DasSettings::default()).unwrap();
    let mut other = QpSolution::new(&ocp_runtime::qp::QpDims::new(2, 1, 1));
    for warm in [true, false] {
        assert_eq!(
            das.solve(&qp, &mut other, warm).status,
            QpStatus::DimensionMismatch
        );
    }
}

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
        // A few hard infeasible QPs make the method cycle to its cap (3 of 200 in
        // `infeasibility_is_detected_on_most_seeded_qps`); none is reported solved.
        prop_assert!(
            matches!(
                id.status,
                QpStatus::PrimalInfeasible | QpStatus::MaxIterations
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
    prop_assert!(
        kkt.primal < 1e-8 && kkt.dual < 1e-7 && kkt.complementarity < 1e-6,
        "KKT residuals {:?} on {:?}",
        kkt,
        sh
    );
    let scale = ic.objective.abs().max(1.0);
    let kkt_ref = kkt_residuals(&qp, &sc);
    let ref_is_kkt = kkt_ref.primal < 1e-6 && kkt_ref.dual < 1e-6 && kkt_ref.complementarity < 1e-6;
    if ref_is_kkt {
        prop_assert!(
            (id.objective - ic.objective).abs() <= 1e-6 * scale,
            "objective {} vs clarabel {} on {:?}",
            id.objective,
            ic.objective,
            sh
        );
    }
    if strictly_convex && strict_complementarity_margin(&qp, &sc) >= 1e-5 {
        let d = primal_rel_diff(&sd, &sc);
        prop_assert!(d <= 1e-6, "solutions differ by {:e} on {:?}", d, sh);
    }
    // Warm-started from its own solution, the solver confirms it without changes.
    let mut again = sd.clone();
    let iw = das.solve(&qp, &mut again, true);
    prop_assert_eq!(iw.status, QpStatus::Solved);
    // Degenerate QPs have non-unique multipliers and dependent rows, which the warm
    // start leaves out; a few changes bring them back.
    let allowed = if sh.kind == Kind::Degenerate { 8 } else { 1 };
    prop_assert!(
        iw.iterations <= allowed,
        "{} changes from the solution itself on {:?}",
        iw.iterations,
        sh
    );
    prop_assert!(primal_rel_diff(&again, &sd) <= 1e-7);
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 160, ..ProptestConfig::default() })]
    #[test]
    fn agrees_on_regular_qps(sh in shape(Kind::Regular)) {
        compare(&sh)?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 60, ..ProptestConfig::default() })]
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
            QpStatus::MaxIterations => capped += 1,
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

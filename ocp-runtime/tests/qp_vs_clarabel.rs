//! The Riccati interior-point solver agrees with the Clarabel backend on random OCP QPs.
//!
//! Property tests with shrinking over the shape (horizon 1..30, nx 1..40, nu 1..10,
//! general rows, soft rows) and the seed of the data (see `qp_common` for how the
//! feasible, degenerate, nearly infeasible and infeasible families are drawn). Most cases
//! are small so the suite stays fast at opt-level 1; one in six is large.

mod qp_common;

use ocp_runtime::qp::{
    kkt_residuals, ClarabelQp, ClarabelSettings, IpmSettings, QpSolution, QpSolver, QpStatus,
    RiccatiIpm,
};
use proptest::prelude::*;
use qp_common::{primal_rel_diff, random_qp, shapes, strict_complementarity_margin, Kind, Shape};

/// Tolerances of the structured solver in the comparison: tight enough that its
/// solution error is well under the 1e-6 the test asks for. Degenerate QPs (equality-like
/// bound pairs, duplicated rows) lose digits in the condensed Newton system as `lam / t`
/// grows (below mu ~ 1e-11 a pivot can fail); their solution is not unique anyway, so
/// they are held to 1e-8 (stationarity and largest product) and compared on the objective.
fn tight(kind: Kind) -> IpmSettings {
    IpmSettings {
        tol_stationarity: if kind == Kind::Degenerate { 1e-8 } else { 1e-9 },
        tol_equality: 1e-10,
        tol_inequality: 1e-10,
        tol_complementarity: if kind == Kind::Degenerate {
            1e-8
        } else {
            1e-10
        },
        max_iter: 100,
        ..IpmSettings::default()
    }
}

fn shape(kind: Kind) -> impl Strategy<Value = Shape> {
    shapes(kind, (30, 40, 10, 6))
}

/// Solves with both solvers and checks agreement; returns an error message on failure.
fn compare(sh: &Shape) -> Result<(), TestCaseError> {
    let (qp, strictly_convex) = random_qp(sh);
    // Clarabel's duality-gap test is on its equilibrated problem; at 1e-10 single
    // products lambda * t of nearly weakly-active rows stay near 1e-8, which moves the
    // solution by ~1e-6. The reference is held to 1e-12 where the solution is compared
    // (degenerate QPs, compared on the objective, keep the backend's 1e-10).
    let tol = if sh.kind == Kind::Degenerate {
        1e-10
    } else {
        1e-12
    };
    let reference = ClarabelSettings {
        tol_gap: tol,
        tol_feas: tol,
        accept_almost_solved: sh.kind == Kind::Degenerate,
        ..ClarabelSettings::default()
    };
    let mut clarabel = ClarabelQp::new(&qp.dims, reference).unwrap();
    let mut ipm = RiccatiIpm::new(&qp.dims, tight(sh.kind)).unwrap();
    let mut sc = QpSolution::new(&qp.dims);
    let mut sr = QpSolution::new(&qp.dims);
    let mut ic = clarabel.solve(&qp, &mut sc, false);
    if ic.status == QpStatus::MaxIterations && sh.kind != Kind::Infeasible {
        // At 1e-12 Clarabel occasionally stalls on a large case (seen: N 27, nx 36,
        // every residual ~1e-14 but its own gap test not met after 200 iterations);
        // the reference is then taken at 1e-10 with "almost solved" accepted.
        let fallback = ClarabelSettings {
            tol_gap: 1e-10,
            tol_feas: 1e-10,
            accept_almost_solved: true,
            ..ClarabelSettings::default()
        };
        clarabel = ClarabelQp::new(&qp.dims, fallback).unwrap();
        ic = clarabel.solve(&qp, &mut sc, false);
    }
    let ir = ipm.solve(&qp, &mut sr, false);
    if sh.kind == Kind::Infeasible {
        prop_assert_eq!(
            ic.status,
            QpStatus::PrimalInfeasible,
            "clarabel on {:?}",
            sh
        );
        prop_assert_eq!(ir.status, QpStatus::PrimalInfeasible, "riccati on {:?}", sh);
        return Ok(());
    }
    prop_assert_eq!(
        ic.status,
        QpStatus::Solved,
        "clarabel on {:?}: {:?}",
        sh,
        ic
    );
    prop_assert_eq!(ir.status, QpStatus::Solved, "riccati on {:?}: {:?}", sh, ir);
    let scale = ic.objective.abs().max(1.0);
    if (ir.objective - ic.objective).abs() > 1e-6 * scale {
        // A disagreement is accepted only where the reference is not a KKT point itself:
        // on some degenerate QPs Clarabel reports Solved (1e-12, "almost solved"
        // accepted) at a point whose complementarity is off by 1e-4..1e-3 (seen on two
        // random cases, N 23 / nx 33 and N 16 / nx 31: objectives 4.5e-5 and 2.9e-6
        // below the structured solver's, whose point meets the KKT conditions to 1e-9
        // and so is optimal by convexity; the structured point is checked below).
        let kkt_ref = kkt_residuals(&qp, &sc);
        prop_assert!(
            kkt_ref.primal > 1e-6 || kkt_ref.dual > 1e-6 || kkt_ref.complementarity > 1e-6,
            "objective {} vs clarabel {} on {:?}, both KKT points ({:?})",
            ir.objective,
            ic.objective,
            sh,
            kkt_ref
        );
    }
    // An independent KKT check of the structured solver's point.
    let kkt = kkt_residuals(&qp, &sr);
    prop_assert!(
        kkt.primal < 1e-8 && kkt.dual < 1e-6 && kkt.complementarity < 1e-6,
        "KKT residuals {:?} on {:?}",
        kkt,
        sh
    );
    // The primal solution is compared where it is well posed: strictly convex, and
    // strictly complementary at the reference (no row with both its multiplier and its
    // slack below 1e-5; on such weakly active rows the solution moves like sqrt(mu)).
    if strictly_convex && strict_complementarity_margin(&qp, &sc) >= 1e-5 {
        let d = primal_rel_diff(&sr, &sc);
        prop_assert!(
            d <= 1e-6,
            "solutions differ by {:e} (relative) on {:?}",
            d,
            sh
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(qp_common::proptest_config(160))]
    #[test]
    fn agrees_on_regular_qps(sh in shape(Kind::Regular)) {
        compare(&sh)?;
    }
}

/// The two degenerate cases where Clarabel's reference is not a KKT point (see
/// `compare`), always run.
#[test]
fn degenerate_cases_with_an_inexact_reference() {
    for sh in [
        Shape {
            n: 23,
            nx: 33,
            nu: 3,
            ng: 6,
            soft: true,
            kind: Kind::Degenerate,
            seed: 12261340579789466341,
        },
        Shape {
            n: 16,
            nx: 31,
            nu: 5,
            ng: 2,
            soft: false,
            kind: Kind::Degenerate,
            seed: 2016109562464019720,
        },
    ] {
        compare(&sh).unwrap();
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
}

proptest! {
    #![proptest_config(qp_common::proptest_config(40))]
    #[test]
    fn both_detect_infeasible_qps(sh in shape(Kind::Infeasible)) {
        compare(&sh)?;
    }
}

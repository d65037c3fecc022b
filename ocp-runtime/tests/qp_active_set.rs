//! The active-set phase of warm-started solves (`IpmSettings::active_set_iterations`)
//! finds the same solutions as the interior-point loop and Clarabel, on random OCP QPs
//! warm-started along x0 sequences (the phase finishes most of those solves) and on a
//! soft-constrained pendulum whose active set changes at every step; where its guesses
//! fail (a wrong or degenerate working set) the interior-point loop still solves the QP.

mod qp_common;

use ocp_runtime::qp::SettingError;
use ocp_runtime::qp::{
    kkt_residuals, ClarabelQp, ClarabelSettings, IpmSettings, OcpQp, QpSolution, QpSolver,
    QpStatus, RiccatiIpm,
};
use proptest::prelude::*;
use qp_common::{
    primal_rel_diff, random_qp, soft_pendulum as pendulum, strict_complementarity_margin, Kind,
    Shape,
};

/// Tolerances of the comparison: tight enough that both paths land within 1e-6 of each
/// other, with the phase on or off.
fn settings(active_set_iterations: usize) -> IpmSettings {
    IpmSettings {
        tol_stationarity: 1e-9,
        tol_equality: 1e-10,
        tol_inequality: 1e-10,
        tol_complementarity: 1e-10,
        max_iter: 100,
        // Every warm start is used, however far its dynamics defect (the phase runs only
        // on warm starts).
        warm_start_defect_ratio: 1e12,
        active_set_iterations,
        ..IpmSettings::default()
    }
}

fn reference(qp: &OcpQp) -> QpSolution {
    let settings = ClarabelSettings {
        tol_gap: 1e-12,
        tol_feas: 1e-12,
        accept_almost_solved: true,
        ..ClarabelSettings::default()
    };
    let mut clarabel = ClarabelQp::new(&qp.dims, settings).unwrap();
    let mut sol = QpSolution::new(&qp.dims);
    let info = clarabel.solve(qp, &mut sol, false);
    assert_eq!(info.status, QpStatus::Solved, "clarabel: {info:?}");
    sol
}

/// Solves `qp` warm from `start` with the phase on and off; both must be solved, meet an
/// independent KKT check, have the same objective and, where the solution is unique and
/// strictly complementary, the same states and inputs (or both report the QP
/// infeasible: `None`). Returns whether the phase finished the solve, and its iterations.
fn compare_warm(qp: &OcpQp, start: &QpSolution, strictly_convex: bool) -> Option<(bool, usize)> {
    let mut with = RiccatiIpm::new(&qp.dims, settings(6)).unwrap();
    let mut without = RiccatiIpm::new(&qp.dims, settings(0)).unwrap();
    let (mut sa, mut sb) = (start.clone(), start.clone());
    let ia = with.solve(qp, &mut sa, true);
    let ib = without.solve(qp, &mut sb, true);
    if ib.status == QpStatus::PrimalInfeasible {
        // x0 moved the random rows out of reach: the phase, finding no working set
        // that passes the termination test, leaves the verdict to the loop.
        assert_eq!(
            ia.status,
            QpStatus::PrimalInfeasible,
            "with the phase: {ia:?}"
        );
        assert_eq!(with.active_set_solves(), 0);
        return None;
    }
    assert_eq!(ia.status, QpStatus::Solved, "with the phase: {ia:?}");
    assert_eq!(ib.status, QpStatus::Solved, "without: {ib:?}");
    let kkt = kkt_residuals(qp, &sa);
    assert!(
        kkt.primal < 1e-8 && kkt.dual < 1e-7 && kkt.complementarity < 1e-7,
        "KKT residuals with the phase: {kkt:?} ({ia:?})"
    );
    let scale = ib.objective.abs().max(1.0);
    assert!(
        (ia.objective - ib.objective).abs() <= 1e-7 * scale,
        "objective {} with the phase vs {} without",
        ia.objective,
        ib.objective
    );
    if strictly_convex && strict_complementarity_margin(qp, &sb) >= 1e-5 {
        let d = primal_rel_diff(&sa, &sb);
        assert!(d <= 1e-6, "solutions differ by {d:e}");
    }
    Some((with.active_set_solves() == 1, ia.iterations))
}

fn shape(kind: Kind) -> impl Strategy<Value = Shape> {
    (
        1usize..=12,
        1usize..=10,
        1usize..=4,
        0usize..=3,
        any::<bool>(),
        any::<u64>(),
    )
        .prop_map(move |(n, nx, nu, ng, soft, seed)| Shape {
            n,
            nx,
            nu,
            ng,
            soft,
            kind,
            seed,
        })
}

proptest! {
    #![proptest_config(qp_common::proptest_config(96))]
    /// Random QPs solved cold, then warm along x0 moved in small steps (an RTI-like
    /// sequence): the phase on and off agree at every step.
    #[test]
    fn warm_sequences_agree_with_the_interior_point_loop(sh in shape(Kind::Regular), dir in any::<u64>()) {
        warm_sequence(&sh, dir)?;
    }

    /// The same on degenerate QPs (equality-like bound pairs, duplicated rows: pinned
    /// together, their multipliers are not unique).
    #[test]
    fn warm_sequences_agree_on_degenerate_qps(sh in shape(Kind::Degenerate), dir in any::<u64>()) {
        warm_sequence(&sh, dir)?;
    }
}

fn warm_sequence(sh: &Shape, dir: u64) -> Result<(), TestCaseError> {
    {
        let (mut qp, strictly_convex) = random_qp(sh);
        let mut sol = QpSolution::new(&qp.dims);
        let mut ipm = RiccatiIpm::new(&qp.dims, settings(0)).unwrap();
        prop_assert_eq!(ipm.solve(&qp, &mut sol, false).status, QpStatus::Solved);
        let x0 = qp.x0.clone();
        for step in 1..=4 {
            let eps = 0.02 * step as f64;
            for (i, v) in qp.x0.iter_mut().enumerate() {
                let sign = if (dir >> (i % 64)) & 1 == 1 {
                    1.0
                } else {
                    -1.0
                };
                *v = x0[i] + sign * eps * (1.0 + x0[i].abs());
            }
            if compare_warm(&qp, &sol, strictly_convex).is_none() {
                break;
            }
            // The sequence goes on from the interior-point solution.
            let info = ipm.solve(&qp, &mut sol, true);
            prop_assert_eq!(info.status, QpStatus::Solved);
        }
    }
    Ok(())
}

/// On a fixed set of random warm sequences the phase finishes most solves (what it is
/// for), in fewer iterations than the interior-point loop would take.
#[test]
fn the_phase_finishes_most_small_moves() {
    let (mut finished, mut total, mut it_with, mut it_without) = (0, 0, 0, 0);
    for seed in 0..24u64 {
        let sh = Shape {
            n: 10,
            nx: 6,
            nu: 3,
            ng: if seed % 3 == 0 { 2 } else { 0 },
            soft: seed % 2 == 0,
            kind: Kind::Regular,
            seed,
        };
        let (mut qp, convex) = random_qp(&sh);
        let mut sol = QpSolution::new(&qp.dims);
        let mut ipm = RiccatiIpm::new(&qp.dims, settings(0)).unwrap();
        assert_eq!(ipm.solve(&qp, &mut sol, false).status, QpStatus::Solved);
        let x0 = qp.x0.clone();
        for step in 1..=3 {
            for (i, v) in qp.x0.iter_mut().enumerate() {
                *v = x0[i] * (1.0 + 0.01 * step as f64) + 0.001 * i as f64;
            }
            let (done, iterations) =
                compare_warm(&qp, &sol, convex).expect("these moves keep the QP feasible");
            let mut s0 = sol.clone();
            it_without += ipm.solve(&qp, &mut s0, true).iterations;
            it_with += iterations;
            finished += usize::from(done);
            total += 1;
            sol = s0;
        }
    }
    eprintln!(
        "phase finished {finished} of {total}; iterations {it_with} with, {it_without} without"
    );
    assert!(
        2 * finished > total,
        "phase finished only {finished} of {total}"
    );
    assert!(it_with < it_without, "{it_with} vs {it_without} iterations");
}

/// A sequence whose x0 moves change which stages need slack (penalised rows) and which
/// input bounds are active: with the tray controller's real-time settings plus the
/// phase, every solve matches Clarabel (states and inputs to 3e-5 relative, as in
/// `qp_soft_penalty`; the slack to 1e-5), whichever path finished it.
#[test]
fn soft_pendulum_sequence_matches_clarabel() {
    let rt = IpmSettings::real_time();
    for z1 in [1e3, 1e5] {
        let mut qp = pendulum(15, z1, 10.0);
        let mut sol = QpSolution::new(&qp.dims);
        let mut ipm = RiccatiIpm::new(&qp.dims, rt).unwrap();
        for step in 0..12 {
            qp.x0[1] = 4.0 - 0.3 * step as f64;
            qp.x0[0] = 0.05 * step as f64;
            let info = ipm.solve(&qp, &mut sol, step > 0);
            let case = format!("z1 {z1:e} step {step}");
            assert_eq!(info.status, QpStatus::Solved, "{case}: {info:?}");
            let r = reference(&qp);
            let d = primal_rel_diff(&sol, &r);
            assert!(d <= 3e-5, "{case}: solutions differ by {d:e} ({info:?})");
            let (s, s_ref) = (sol.max_slack(), r.max_slack());
            assert!(
                (s - s_ref).abs() <= 1e-5 * s_ref.max(1e-3),
                "{case}: slack {s} vs {s_ref}"
            );
        }
        eprintln!(
            "z1 {z1:e}: phase finished {} solves, gave up on {}",
            ipm.active_set_solves(),
            ipm.active_set_fallbacks()
        );
        assert!(
            ipm.active_set_solves() > 0,
            "z1 {z1:e}: the phase never finished"
        );
        // Where it gave up, the loop started at the rescue's mu_warm_max at once: the
        // rescue itself never had to run.
        assert!(ipm.active_set_fallbacks() > 0);
        assert_eq!(ipm.warm_restarts(), 0);
    }
}

/// A warm start whose working set is mostly wrong (the solution for other bounds: the
/// same dynamics, so the start passes the defect test, but other rows active): the phase
/// gives up or converges, and either way the result is Clarabel's.
#[test]
fn a_wrong_working_set_still_ends_at_the_solution() {
    let mut qp = pendulum(15, 1e3, 10.0);
    let mut sol = QpSolution::new(&qp.dims);
    let mut ipm = RiccatiIpm::new(&qp.dims, settings(6)).unwrap();
    assert_eq!(ipm.solve(&qp, &mut sol, false).status, QpStatus::Solved);
    for k in 0..qp.dims.n {
        qp.lbu[k].fill(-0.4);
        qp.ubu[k].fill(0.4);
    }
    for k in 1..=qp.dims.n {
        qp.lbx[k][1] = -0.3;
        qp.ubx[k][1] = 2.5;
    }
    let info = ipm.solve(&qp, &mut sol, true);
    assert_eq!(info.status, QpStatus::Solved, "{info:?}");
    let d = primal_rel_diff(&sol, &reference(&qp));
    assert!(d <= 1e-6, "solutions differ by {d:e}");
    assert_eq!(ipm.active_set_solves() + ipm.active_set_fallbacks(), 1);
}

/// Cold solves never run the phase, and its penalty is validated.
#[test]
fn cold_solves_skip_the_phase_and_bad_penalties_are_named() {
    let qp = pendulum(5, 1e3, 10.0);
    let mut sol = QpSolution::new(&qp.dims);
    let mut ipm = RiccatiIpm::new(&qp.dims, settings(6)).unwrap();
    assert_eq!(ipm.solve(&qp, &mut sol, false).status, QpStatus::Solved);
    assert_eq!(ipm.active_set_solves() + ipm.active_set_fallbacks(), 0);
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let s = IpmSettings {
            active_set_penalty: bad,
            ..IpmSettings::default()
        };
        match s.validate() {
            Err(SettingError { name, .. }) => {
                assert_eq!(name, "active_set_penalty")
            }
            other => panic!("penalty {bad}: {other:?}"),
        }
    }
}

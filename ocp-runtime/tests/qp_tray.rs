//! Both solvers reproduce HPIPM's stored solution of the tray-shaped benchmark QPs
//! (`benches/data/qp_tray_{A,B}.json`, first initial state) to 1e-6 relative, and the
//! structured solver runs the 200-state warm-started sequence without a failure, also
//! with the active-set phase of warm starts, whose solutions along the sequence are at
//! least as close to tight cold solves as the interior-point loop's.
//!
//! The data are large (objective ~ -1.2e4, bounds up to 100): with the default absolute
//! tolerances 1e-6 the first solution is within a few 1e-5 of HPIPM's 1e-10 one; all four
//! tolerances at 1e-8 (one more iteration) bring it within ~3e-7.

#[path = "qp_common/tray.rs"]
mod tray;

use ocp_runtime::qp::{
    ClarabelQp, ClarabelSettings, IpmSettings, QpSolution, QpSolver, QpStatus, RiccatiIpm,
};

fn check(name: &str) {
    let t = tray::load(name);
    let dims = t.qp.dims.clone();
    let accurate = IpmSettings {
        tol_stationarity: 1e-8,
        tol_equality: 1e-8,
        tol_inequality: 1e-8,
        tol_complementarity: 1e-8,
        ..IpmSettings::default()
    };
    let mut ipm = RiccatiIpm::new(&dims, accurate).unwrap();
    let mut sol = QpSolution::new(&dims);
    let info = ipm.solve(&t.qp, &mut sol, false);
    assert_eq!(info.status, QpStatus::Solved, "{name}: {info:?}");
    let dev = tray::deviation_from_hpipm(&t, &sol);
    assert!(dev < 1e-6, "{name}: riccati deviates {dev:e} from HPIPM");
    let rel_obj = (info.objective - t.hpipm_obj).abs() / t.hpipm_obj.abs().max(1.0);
    assert!(
        rel_obj < 1e-6,
        "{name}: objective {} vs HPIPM {}",
        info.objective,
        t.hpipm_obj
    );

    let mut clarabel = ClarabelQp::new(&dims, ClarabelSettings::default()).unwrap();
    let mut sc = QpSolution::new(&dims);
    let ic = clarabel.solve(&t.qp, &mut sc, false);
    assert_eq!(ic.status, QpStatus::Solved, "{name}: clarabel {ic:?}");
    let dev = tray::deviation_from_hpipm(&t, &sc);
    assert!(dev < 1e-6, "{name}: clarabel deviates {dev:e} from HPIPM");

    // The closed-loop-like sequence, warm started, default tolerances.
    let mut ipm = RiccatiIpm::new(&dims, IpmSettings::default()).unwrap();
    let mut qp = t.qp.clone();
    let mut iters = 0;
    for x0 in &t.x0seq {
        qp.x0.copy_from(x0);
        let info = ipm.solve(&qp, &mut sol, true);
        assert_eq!(info.status, QpStatus::Solved, "{name}: {info:?}");
        iters += info.iterations;
    }
    // Warm starting must pay off on this closed-loop-like sequence.
    let mut cold_iters = 0;
    for x0 in &t.x0seq {
        qp.x0.copy_from(x0);
        cold_iters += ipm.solve(&qp, &mut sol, false).iterations;
    }
    assert!(
        2 * iters < cold_iters,
        "{name}: warm {iters} vs cold {cold_iters} iterations"
    );

    // The same sequence with the active-set phase: every solve solved, in fewer
    // factorisations, and each solution at least as close to a tight reference (1e-10,
    // solved cold) as the interior-point loop's at the same default tolerances (1e-6
    // absolute on data of size ~1e2 and objectives ~1e4, where rows are weakly active,
    // the loop's solutions sit up to 4.8e-4 (A) / 3.4e-4 (B) relative from the tight
    // ones, the phase's, with complementarity exact, up to 7.6e-5 / 1.5e-4).
    let phase = IpmSettings {
        active_set_iterations: 6,
        ..IpmSettings::default()
    };
    let tight = IpmSettings {
        tol_stationarity: 1e-10,
        tol_equality: 1e-10,
        tol_inequality: 1e-10,
        tol_complementarity: 1e-11,
        max_iter: 200,
        ..IpmSettings::default()
    };
    let mut with = RiccatiIpm::new(&dims, phase).unwrap();
    let mut without = RiccatiIpm::new(&dims, IpmSettings::default()).unwrap();
    let mut reference = RiccatiIpm::new(&dims, tight).unwrap();
    let (mut sa, mut sb, mut sr) = (
        QpSolution::new(&dims),
        QpSolution::new(&dims),
        QpSolution::new(&dims),
    );
    let (mut it_with, mut worst_with, mut worst_without) = (0, 0.0_f64, 0.0_f64);
    for (i, x0) in t.x0seq.iter().enumerate() {
        qp.x0.copy_from(x0);
        let ia = with.solve(&qp, &mut sa, i > 0);
        let ib = without.solve(&qp, &mut sb, i > 0);
        let ir = reference.solve(&qp, &mut sr, false);
        assert_eq!(ia.status, QpStatus::Solved, "{name} state {i}: {ia:?}");
        assert_eq!(ib.status, QpStatus::Solved, "{name} state {i}: {ib:?}");
        assert_eq!(ir.status, QpStatus::Solved, "{name} state {i}: {ir:?}");
        worst_with = worst_with.max(rel_diff(&sa, &sr));
        worst_without = worst_without.max(rel_diff(&sb, &sr));
        it_with += ia.iterations;
    }
    eprintln!(
        "{name}: with the phase {it_with} iterations (vs {iters}), finished {} of {}; \
         largest deviation from the tight solutions {worst_with:e} (without {worst_without:e})",
        with.active_set_solves(),
        t.x0seq.len() - 1
    );
    assert!(worst_with <= 2.5e-4, "{name}: deviation {worst_with:e}");
    assert!(
        worst_with <= worst_without,
        "{name}: {worst_with:e} vs {worst_without:e}"
    );
    assert!(it_with < iters, "{name}: {it_with} vs {iters} iterations");
}

/// `max |a - b|_inf / max(1, |b|_inf)` over states and inputs.
fn rel_diff(a: &QpSolution, b: &QpSolution) -> f64 {
    let (mut diff, mut scale) = (0.0_f64, 1.0_f64);
    for (p, q) in a.x.iter().zip(&b.x).chain(a.u.iter().zip(&b.u)) {
        for (x, y) in p.iter().zip(q.iter()) {
            diff = diff.max((x - y).abs());
            scale = scale.max(y.abs());
        }
    }
    diff / scale
}

#[test]
fn tray_a_matches_hpipm() {
    check("qp_tray_A.json");
}

#[test]
fn tray_b_matches_hpipm() {
    check("qp_tray_B.json");
}

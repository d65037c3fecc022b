//! Both solvers reproduce HPIPM's stored solution of the tray-shaped benchmark QPs
//! (`benches/data/qp_tray_{A,B}.json`, first initial state) to 1e-6 relative, and the
//! structured solver runs the 200-state warm-started sequence without a failure.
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
}

#[test]
fn tray_a_matches_hpipm() {
    check("qp_tray_A.json");
}

#[test]
fn tray_b_matches_hpipm() {
    check("qp_tray_B.json");
}

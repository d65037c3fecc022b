//! The tray MPC in closed loop with its default QP solver (the dual active set, backed by
//! the Riccati IPM where it stops; `rti_qp_solver`): on the rectangle, in
//! both formulations, it keeps the object in place and flies the same trajectory as the
//! Riccati interior point (both solve the same QPs, to their tolerances), without a
//! failed solve.

mod common;

use common::{assert_joint_limits, assert_no_slip, simulate, simulate_with};
use tray_transport::controller::{ControllerSettings, Formulation};
use tray_transport::sim::{SimulationSettings, TrajectoryKind};

fn same_run(formulation: Formulation) {
    let controller = ControllerSettings {
        formulation,
        ..ControllerSettings::default()
    };
    let (_, ipm) = simulate(
        TrajectoryKind::Rectangle,
        1.0,
        controller,
        SimulationSettings::default(),
    );
    let (system, das) = simulate_with(
        TrajectoryKind::Rectangle,
        1.0,
        controller,
        SimulationSettings::default(),
        tray_transport::controller::rti_qp_solver,
    );
    assert_eq!(das.summary.outcome.solver_failures, 0);
    assert_no_slip(&das);
    assert_joint_limits(&system, &das.rows);
    let (a, b) = (&ipm.summary, &das.summary);
    // Both solve every QP to their tolerances (the interior point to 1e-6, the active set
    // exactly); in closed loop the difference compounds where the soft path-speed bound
    // and the soft contact rows are active (an L1 kink the interior point approaches from
    // inside): measured 3e-3 relative on Lambda min (reduced) and 2.2e-5 / 3.0e-5 rad on q
    // over the run (paper / reduced).
    let close = |x: f64, y: f64, what: &str| {
        assert!(
            (x - y).abs() <= 1e-2 * x.abs().max(1e-3),
            "{formulation:?} {what}: riccati {x} vs dual active set {y}"
        );
    };
    close(a.e_p_rms_mm, b.e_p_rms_mm, "e_p RMS");
    close(a.e_p_max_mm, b.e_p_max_mm, "e_p max");
    close(a.e_o_max_deg, b.e_o_max_deg, "e_o max");
    close(a.lambda_min, b.lambda_min, "Lambda min");
    close(a.slip_margin_min, b.slip_margin_min, "true-cone margin");
    // The plans agree step by step: joint positions along the run.
    let mut worst: f64 = 0.0;
    for (ra, rb) in ipm.rows.iter().zip(&das.rows) {
        for j in 0..7 {
            worst = worst.max((ra.q[j] - rb.q[j]).abs());
        }
    }
    assert!(
        worst < 6e-5,
        "{formulation:?}: joint positions differ by {worst} rad"
    );
    assert_eq!(ipm.rows.len(), das.rows.len());
}

#[test]
fn paper_formulation_matches_the_interior_point() {
    same_run(Formulation::Paper);
}

#[test]
fn reduced_formulation_matches_the_interior_point() {
    same_run(Formulation::Reduced);
}

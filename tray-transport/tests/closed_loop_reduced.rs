//! The reduced formulation (Lambda eliminated, 21 states) in closed loop on the rectangle:
//! the object stays on the tray and the tracking is comparable to the paper's formulation
//! run on the same trajectory.

mod common;

use common::{assert_joint_limits, assert_no_slip, simulate};
use tray_transport::controller::{ControllerSettings, Formulation};
use tray_transport::sim::{SimulationSettings, TrajectoryKind, WrenchNoise};

#[test]
fn reduced_formulation_keeps_the_object_and_tracks_like_the_paper() {
    let reduced = ControllerSettings {
        formulation: Formulation::Reduced,
        ..ControllerSettings::default()
    };
    let (system, r) = simulate(
        TrajectoryKind::Rectangle,
        1.0,
        reduced,
        SimulationSettings::default(),
    );
    assert_no_slip(&r);
    assert_joint_limits(&system, &r.rows);
    assert_eq!(r.summary.outcome.solver_failures, 0);
    let s = &r.summary;
    assert!(s.slack_max < 1e-6, "slack {}", s.slack_max);
    assert!(
        s.e_p_max_mm > 1.0,
        "the friction limit must bind on the rectangle: {s:?}"
    );
    let end = r.rows.last().unwrap();
    assert!(end.e_p < 1e-3, "end error {} m", end.e_p);

    let (_, p) = simulate(
        TrajectoryKind::Rectangle,
        1.0,
        ControllerSettings::default(),
        SimulationSettings::default(),
    );
    let sp = &p.summary;
    // Comparable: within 25 % of the paper formulation's errors (measured: 4.50 vs 4.23 mm
    // RMS, 16.6 vs 14.2 mm max, 1.33 vs 1.29 deg).
    assert!(
        s.e_p_rms_mm < 1.25 * sp.e_p_rms_mm && s.e_p_max_mm < 1.25 * sp.e_p_max_mm,
        "reduced {s:?}\npaper {sp:?}"
    );
    assert!(
        s.e_o_max_deg < 1.25 * sp.e_o_max_deg,
        "reduced {s:?}\npaper {sp:?}"
    );
}

/// Model error and a noisy F/T sensor (the robustness tests' levels: a 20 % heavier object
/// than the controller believes, 0.05 N force noise): the noise enters the prediction through
/// the offset d every step, and the object stays in place. (The mass error alone scales
/// Lambda and leaves Lambda >= 0 unchanged; `tests/controller_reduced.rs` checks that the
/// offset moves the plan.)
#[test]
fn reduced_formulation_keeps_the_heavier_object_with_a_noisy_sensor() {
    let reduced = ControllerSettings {
        formulation: Formulation::Reduced,
        ..ControllerSettings::default()
    };
    let sim = SimulationSettings {
        plant_mass_factor: 1.2,
        wrench_noise: WrenchNoise {
            force_std: 0.05,
            torque_std: 0.0025,
        },
        ..SimulationSettings::default()
    };
    let (system, r) = simulate(TrajectoryKind::Rectangle, 1.0, reduced, sim);
    assert_no_slip(&r);
    assert_joint_limits(&system, &r.rows);
    assert_eq!(r.summary.outcome.solver_failures, 0);
    assert!(r.summary.e_p_max_mm < 40.0, "{:?}", r.summary);
}

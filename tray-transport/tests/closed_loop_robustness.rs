//! Robustness of the non-sliding MPC to plant errors: heavier object, lower true friction
//! with the safety margin on, noisy F/T readings; and the position-controlled mode.

mod common;

use common::{assert_joint_limits, assert_no_slip, simulate};
use tray_transport::controller::{ControllerSettings, ParameterMode};
use tray_transport::sim::{ActuationMode, SimulationSettings, TrajectoryKind, WrenchNoise};

#[test]
fn heavier_object_does_not_slide() {
    let sim = SimulationSettings {
        plant_mass_factor: 1.2,
        ..SimulationSettings::default()
    };
    let (system, r) = simulate(
        TrajectoryKind::Rectangle,
        1.0,
        ControllerSettings::default(),
        sim,
    );
    assert_no_slip(&r);
    assert_joint_limits(&system, &r.rows);
    assert!(r.summary.e_p_max_mm < 40.0, "{:?}", r.summary);
}

#[test]
fn lower_true_friction_with_the_margin_on_does_not_slide() {
    let controller = ControllerSettings {
        friction_factor: 0.9,
        ..ControllerSettings::default()
    };
    let sim = SimulationSettings {
        plant_mu_factor: 0.9,
        ..SimulationSettings::default()
    };
    let (system, r) = simulate(TrajectoryKind::Rectangle, 1.0, controller, sim);
    assert_no_slip(&r);
    assert_joint_limits(&system, &r.rows);
    assert!(r.summary.e_p_max_mm < 40.0, "{:?}", r.summary);
}

#[test]
fn noisy_wrench_feedback_keeps_working() {
    let sim = SimulationSettings {
        wrench_noise: WrenchNoise {
            force_std: 0.05,
            torque_std: 0.0025,
        },
        ..SimulationSettings::default()
    };
    let (system, r) = simulate(
        TrajectoryKind::Rectangle,
        1.0,
        ControllerSettings::default(),
        sim,
    );
    assert_no_slip(&r);
    assert_joint_limits(&system, &r.rows);
    // The noise shows in the fed-back Lambda (the logged, plant-side Lambda is noisy too).
    assert!(r.lambda_min_measured < -0.01);
    assert!(r.summary.e_p_max_mm < 40.0, "{:?}", r.summary);
}

#[test]
fn position_mode_runs_and_tracks() {
    let sim = SimulationSettings {
        mode: ActuationMode::Position,
        max_time: Some(2.5),
        ..SimulationSettings::default()
    };
    let (system, r) = simulate(
        TrajectoryKind::Rectangle,
        1.0,
        ControllerSettings::default(),
        sim,
    );
    assert_no_slip(&r);
    assert_joint_limits(&system, &r.rows);
    assert!(r.summary.e_p_max_mm < 30.0, "{:?}", r.summary);
    assert_eq!(r.rows.len(), (2.5f64 / 0.008).round() as usize);
}

#[test]
fn stage_varying_parameters_run_the_lemniscate() {
    let controller = ControllerSettings {
        parameter_mode: ParameterMode::StageVarying,
        ..ControllerSettings::default()
    };
    let sim = SimulationSettings {
        max_time: Some(2.0),
        ..SimulationSettings::default()
    };
    let (system, r) = simulate(TrajectoryKind::Lemniscate, 1.0, controller, sim);
    assert_no_slip(&r);
    assert_joint_limits(&system, &r.rows);
    assert!(r.summary.e_p_max_mm < 20.0, "{:?}", r.summary);
}

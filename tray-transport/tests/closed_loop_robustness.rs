//! Robustness of the path-following non-sliding MPC to plant errors at twice the nominal
//! speed (where the planner's cap and the non-sliding constraint bind): a 30 % heavier
//! object, a true mu 10 % below the believed one with the friction factor on, 0.1 N of F/T
//! noise, F/T dropouts; and the position-controlled mode and stage-varying parameters.

mod common;

use common::{assert_joint_limits, simulate};
use tray_transport::controller::{ControllerSettings, ParameterMode};
use tray_transport::sim::{
    ActuationMode, FtDropout, RunResult, SimulationSettings, TrajectoryKind, WrenchNoise,
};

/// Held: no fall, a slip below 1 mm (here: none at all), the path finished at rest.
fn assert_held(r: &RunResult) {
    let s = &r.summary;
    let o = &s.outcome;
    assert!(!o.object_fell_off && o.aborted.is_none(), "{o:?}");
    assert!(s.object_displacement_max_mm < 1.0, "{s:?}");
    assert_eq!(s.slip_events, 0, "{s:?}");
    assert!(o.completed, "{o:?}");
    assert_eq!(o.solver_failures, 0, "{o:?}");
}

fn perturbed(kind: TrajectoryKind, controller: ControllerSettings, sim: SimulationSettings) {
    let (system, r) = simulate(kind, 2.0, controller, sim);
    assert_held(&r);
    // The summary records the plant's object, the perturbations applied, for a replay.
    let object = r.summary.object.as_ref().expect("the plant's object");
    let believed = system.cuboid();
    assert_eq!(object.mass_kg, believed.mass() * sim.plant_mass_factor);
    assert_eq!(
        object.friction_coefficient,
        believed.friction_coefficient() * sim.plant_mu_factor
    );
    assert_eq!(object.size_m, <[f64; 3]>::from(believed.size()));
    assert_joint_limits(&system, &r.rows);
    assert!(
        r.summary.outcome.planner_ratio.unwrap() < 1.15,
        "{:?}",
        r.summary
    );
}

#[test]
fn heavier_object_is_held() {
    for kind in [TrajectoryKind::Rectangle, TrajectoryKind::Lemniscate] {
        let sim = SimulationSettings {
            plant_mass_factor: 1.3,
            ..SimulationSettings::default()
        };
        perturbed(kind, ControllerSettings::default(), sim);
    }
}

#[test]
fn lower_true_friction_with_the_friction_factor_is_held() {
    for kind in [TrajectoryKind::Rectangle, TrajectoryKind::Lemniscate] {
        let controller = ControllerSettings {
            friction_factor: 0.9,
            ..ControllerSettings::default()
        };
        let sim = SimulationSettings {
            plant_mu_factor: 0.9,
            ..SimulationSettings::default()
        };
        perturbed(kind, controller, sim);
    }
}

#[test]
fn noisy_wrench_feedback_is_held() {
    for kind in [TrajectoryKind::Rectangle, TrajectoryKind::Lemniscate] {
        let sim = SimulationSettings {
            wrench_noise: WrenchNoise {
                force_std: 0.1,
                torque_std: 0.005,
            },
            ..SimulationSettings::default()
        };
        let (system, r) = simulate(kind, 2.0, ControllerSettings::default(), sim);
        assert_held(&r);
        assert_joint_limits(&system, &r.rows);
        // The noise shows in the logged (plant-side, measured) Lambda.
        assert!(r.lambda_min_measured < -0.05);
        assert!(r.summary.path_deviation_max_mm < 25.0, "{:?}", r.summary);
    }
}

#[test]
fn ft_dropouts_are_held() {
    for kind in [TrajectoryKind::Rectangle, TrajectoryKind::Lemniscate] {
        let sim = SimulationSettings {
            ft_dropout: Some(FtDropout {
                period: 0.25,
                steps: 3,
            }),
            ..SimulationSettings::default()
        };
        let (system, r) = simulate(kind, 2.0, ControllerSettings::default(), sim);
        assert_held(&r);
        assert_joint_limits(&system, &r.rows);
        assert!(
            r.summary.outcome.ft_dropouts >= 3 * 14,
            "{:?}",
            r.summary.outcome
        );
    }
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
    assert_eq!(r.summary.slip_events, 0);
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
    assert_eq!(r.summary.slip_events, 0);
    assert_joint_limits(&system, &r.rows);
    assert!(r.summary.e_p_max_mm < 20.0, "{:?}", r.summary);
}

//! Shared setup of the closed-loop tests: the paper's object on the iiwa, the start pose,
//! the trajectories and a run with the Riccati IPM backend (or any other).

#![allow(dead_code)]

use ocp_runtime::qp::{OcpQp, QpSolver, RiccatiIpm};
use tray_transport::controller::{ControllerSettings, JointVector, TraySystem};
use tray_transport::object::Cuboid;
use tray_transport::report::LogRow;
use tray_transport::sim::{run, RunResult, Scenario, SimulationSettings, TrajectoryKind};

/// The speed factor at which the baseline (no Lambda >= 0) makes the object slide on the
/// rectangle while the non-sliding MPC keeps it in place (found with the CLI: at 1.0 the
/// baseline's wrench stays inside the true cones, at 1.1 it slides about 1 mm).
pub const SLIDING_SPEED: f64 = 1.1;

/// Runs the closed loop on `kind` at the commanded `speed` with the given settings.
pub fn simulate(
    kind: TrajectoryKind,
    speed: f64,
    controller: ControllerSettings,
    sim: SimulationSettings,
) -> (TraySystem, RunResult) {
    simulate_with(kind, speed, controller, sim, |qp| {
        RiccatiIpm::new(&qp.dims, ocp_runtime::qp::IpmSettings::real_time())
    })
}

/// Runs the closed loop on `kind` at the commanded `speed` with the QP solver `make_qp`
/// builds (the path is the trajectory at its nominal timing).
pub fn simulate_with<QS: QpSolver + Send + 'static, E: ocp_runtime::IntoBackendError>(
    kind: TrajectoryKind,
    speed: f64,
    controller: ControllerSettings,
    sim: SimulationSettings,
    make_qp: impl FnOnce(&OcpQp) -> Result<QS, E>,
) -> (TraySystem, RunResult) {
    simulate_object(Cuboid::paper(), kind, speed, controller, sim, make_qp)
}

/// [`simulate_with`] carrying `object` instead of the paper's.
pub fn simulate_object<QS: QpSolver + Send + 'static, E: ocp_runtime::IntoBackendError>(
    object: Cuboid,
    kind: TrajectoryKind,
    speed: f64,
    controller: ControllerSettings,
    sim: SimulationSettings,
    make_qp: impl FnOnce(&OcpQp) -> Result<QS, E>,
) -> (TraySystem, RunResult) {
    let system = TraySystem::iiwa14(object).unwrap();
    let Scenario {
        q_start: q0,
        nominal: trajectory,
    } = Scenario::new(&system, &kind).unwrap();
    let controller = ControllerSettings {
        commanded_speed: speed,
        ..controller
    };
    let result = run(
        &system,
        &trajectory,
        &q0,
        &controller,
        &sim,
        make_qp,
        |_, _| {},
    )
    .unwrap();
    (system, result)
}

/// Asserts the joint positions stay inside the URDF ranges and the velocities inside their
/// limits (1 % tolerance: the MPC bounds the predicted stages, the plant may overshoot a
/// bound by a hair between samples).
pub fn assert_joint_limits(system: &TraySystem, rows: &[LogRow]) {
    let chain = system.chain();
    let (lo, hi, vel) = (
        chain.position_lower_limits(),
        chain.position_upper_limits(),
        chain.velocity_limits(),
    );
    for r in rows {
        let q = JointVector::from_column_slice(&r.q);
        let qd = JointVector::from_column_slice(&r.q_dot);
        for j in 0..7 {
            assert!(
                q[j] > lo[j] && q[j] < hi[j],
                "q_{j} = {} at t = {}",
                q[j],
                r.time
            );
            assert!(
                qd[j].abs() <= vel[j] * 1.01,
                "q-dot_{j} = {} beyond {} at t = {}",
                qd[j],
                vel[j],
                r.time
            );
        }
    }
}

/// Asserts the object stayed in place: no slip step, non-negative plant margin, no
/// displacement.
pub fn assert_no_slip(result: &RunResult) {
    let s = &result.summary;
    assert_eq!(s.slip_events, 0, "slip events: {s:?}");
    assert!(
        s.slip_margin_min >= 0.0,
        "plant slip margin {}",
        s.slip_margin_min
    );
    assert_eq!(s.object_displacement_max_mm, 0.0);
    assert!(!s.outcome.object_fell_off);
    assert_eq!(s.outcome.solver_failures, 0);
}

/// The paper's fixed-time tracking (s = f t).
pub fn fixed_time() -> ControllerSettings {
    ControllerSettings {
        path_mode: tray_transport::controller::PathMode::FixedTime,
        ..ControllerSettings::default()
    }
}

/// A tall object, 40 x 40 x 250 mm with the paper's mass and mu, the inertia of a solid
/// cuboid: it tips at a/g = 0.16, before it slides at mu = 0.2.
#[allow(dead_code)]
pub fn tall_object() -> Cuboid {
    let paper = Cuboid::paper();
    let size = nalgebra::Vector3::new(0.040, 0.040, 0.250);
    Cuboid::new(
        size,
        paper.mass(),
        Cuboid::solid_inertia(&size, paper.mass()),
        paper.friction_coefficient(),
    )
    .unwrap()
}

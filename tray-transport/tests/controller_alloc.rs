//! The MPC step allocates nothing: 200 consecutive `TrayMpc::step` calls (parameters of
//! (2)/(8), references, SQP-RTI with the Riccati IPM or the default dual active set backed by it) along
//! the rectangle, held and stage-varying parameters, paper and reduced formulation,
//! counted by a global allocator with a thread-local counter.

use ocp_runtime::alloc_count::{allocations, CountingAllocator};
use ocp_runtime::qp::{QpSolver, RiccatiIpm};
use tray_transport::controller::{
    ControllerSettings, Formulation, ParameterBuilder, ParameterMode, StateReference, TrayMpc,
    TraySystem,
};
use tray_transport::ik::{joint_reference, level_start_configuration, IkSettings};
use tray_transport::object::Cuboid;
use tray_transport::sim::{desired_trajectory, TrajectoryKind};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

fn steps_allocate_nothing(mode: ParameterMode, formulation: Formulation) {
    steps_allocate_nothing_with(mode, formulation, |qp| {
        RiccatiIpm::new(&qp.dims, tray_transport::controller::rti_qp_settings())
    });
    steps_allocate_nothing_with(mode, formulation, tray_transport::controller::rti_qp_solver);
}

fn steps_allocate_nothing_with<QS: QpSolver, E: std::fmt::Display>(
    mode: ParameterMode,
    formulation: Formulation,
    make_qp: impl FnOnce(&ocp_runtime::qp::OcpQp) -> Result<QS, E>,
) {
    let system = TraySystem::iiwa14(Cuboid::paper()).unwrap();
    let q0 = level_start_configuration(&system).unwrap();
    let mut ws = system.workspace();
    let start = system.object_pose(&mut ws, &q0);
    let traj = desired_trajectory(&TrajectoryKind::Rectangle, &start, 1.0).unwrap();
    let settings = ControllerSettings {
        parameter_mode: mode,
        formulation,
        ..ControllerSettings::default()
    };
    let joints =
        joint_reference(&system, &traj, &q0, settings.dt, 20, &IkSettings::default()).unwrap();
    let params = ParameterBuilder::new(&system, &settings).unwrap();
    let reference = StateReference::new(&system, &joints, &params).unwrap();
    let mut mpc = TrayMpc::new(system, params, reference.clone(), settings, make_qp).unwrap();
    mpc.initialize(reference.at(0), 0).unwrap();
    // Warm-up step outside the count (nothing is expected to be lazy, but be fair).
    mpc.step(0, reference.at(0)).unwrap();
    let before = allocations();
    let mut solved = 0;
    for i in 1..=200 {
        // Feed the reference itself as the measurement (a perfectly tracking plant).
        let out = mpc.step(i, reference.at(i)).unwrap();
        solved += usize::from(out.status.is_success());
    }
    assert_eq!(allocations() - before, 0, "MPC steps allocated");
    assert_eq!(solved, 200);
}

#[test]
fn held_parameter_steps_allocate_nothing() {
    steps_allocate_nothing(ParameterMode::HeldOverHorizon, Formulation::Paper);
}

#[test]
fn stage_varying_steps_allocate_nothing() {
    steps_allocate_nothing(ParameterMode::StageVarying, Formulation::Paper);
}

#[test]
fn reduced_held_parameter_steps_allocate_nothing() {
    steps_allocate_nothing(ParameterMode::HeldOverHorizon, Formulation::Reduced);
}

#[test]
fn reduced_stage_varying_steps_allocate_nothing() {
    steps_allocate_nothing(ParameterMode::StageVarying, Formulation::Reduced);
}

//! The MPC step allocates nothing: 200 consecutive `TrayMpc::step` calls (parameters of
//! (2)/(8), the path reference, SQP-RTI with the Riccati IPM or the default dual active set
//! backed by it, the safety net) along the rectangle at the commanded speed 2 (the planner's
//! cap binds), held and stage-varying parameters, paper and reduced formulation, path
//! following and fixed-time tracking, a tilting tray, the eight-edge pyramids' rows, with an
//! F/T dropout, counted by a global allocator with a thread-local counter.

use ocp_runtime::alloc_count::{allocations, CountingAllocator};
use ocp_runtime::qp::{QpSolver, RiccatiIpm};
use tray_transport::controller::ocp::LAMBDA;
use tray_transport::controller::{
    ConeEdges, ContactForces, ControllerSettings, Formulation, ParameterMode, PathMode, TrayMpc,
    TrayOrientation, TraySystem,
};
use tray_transport::ik::level_start_configuration;
use tray_transport::object::Cuboid;
use tray_transport::sim::{desired_trajectory, TrajectoryKind};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

fn steps_allocate_nothing(mode: ParameterMode, formulation: Formulation, path: PathMode) {
    let settings = ControllerSettings {
        parameter_mode: mode,
        formulation,
        path_mode: path,
        commanded_speed: 2.0,
        ..ControllerSettings::default()
    };
    steps_allocate_nothing_in(settings);
}

fn steps_allocate_nothing_in(settings: ControllerSettings) {
    steps_allocate_nothing_with(settings, |qp| {
        RiccatiIpm::new(&qp.dims, ocp_runtime::qp::IpmSettings::real_time())
    });
    steps_allocate_nothing_with(settings, tray_transport::controller::rti_qp_solver);
}

fn steps_allocate_nothing_with<QS: QpSolver + Send + 'static, E: ocp_runtime::IntoBackendError>(
    settings: ControllerSettings,
    make_qp: impl FnOnce(&ocp_runtime::qp::OcpQp) -> Result<QS, E>,
) {
    let system = TraySystem::iiwa14(Cuboid::paper()).unwrap();
    let q0 = level_start_configuration(&system).unwrap();
    let mut ws = system.workspace();
    let start = system.object_pose(&mut ws, &q0);
    let traj = desired_trajectory(&TrajectoryKind::Rectangle, &start, 1.0).unwrap();
    let mut mpc = TrayMpc::along(&system, &traj, &q0, settings, make_qp).unwrap();
    let x0 = mpc.reference().arm_state(0.0, 0.0, 0.0);
    mpc.initialize(&x0, 0.0).unwrap();
    // Warm-up step outside the count (nothing is expected to be lazy, but be fair).
    mpc.step(&x0).unwrap();
    let before = allocations();
    let mut solved = 0;
    for i in 1..=200 {
        // Feed the plan's own prediction as the measurement (a plant that follows the
        // model), with an F/T dropout now and then.
        let mut x = *mpc.predicted_state(1);
        if i % 50 == 0 {
            x[LAMBDA] = f64::NAN;
        }
        let out = mpc.step(&x).unwrap();
        solved += usize::from(out.status.is_success());
    }
    assert_eq!(allocations() - before, 0, "MPC steps allocated");
    assert_eq!(solved, 200);
    assert!(mpc.path_state()[0] > 0.5, "the path coordinate moved on");
}

#[test]
fn held_parameter_steps_allocate_nothing() {
    steps_allocate_nothing(
        ParameterMode::HeldOverHorizon,
        Formulation::Paper,
        PathMode::Following,
    );
}

#[test]
fn fixed_time_steps_allocate_nothing() {
    steps_allocate_nothing(
        ParameterMode::HeldOverHorizon,
        Formulation::Paper,
        PathMode::FixedTime,
    );
}

#[test]
fn stage_varying_steps_allocate_nothing() {
    steps_allocate_nothing(
        ParameterMode::StageVarying,
        Formulation::Paper,
        PathMode::Following,
    );
}

#[test]
fn reduced_held_parameter_steps_allocate_nothing() {
    steps_allocate_nothing(
        ParameterMode::HeldOverHorizon,
        Formulation::Reduced,
        PathMode::Following,
    );
}

#[test]
fn reduced_stage_varying_steps_allocate_nothing() {
    steps_allocate_nothing(
        ParameterMode::StageVarying,
        Formulation::Reduced,
        PathMode::Following,
    );
}

/// The tilting tray: the tracking metrics (an eigen-decomposition and two Cholesky factors
/// of 7 x 7 matrices), the tilt rows and reference, the lean-angle limit's bounds.
#[test]
fn tilting_tray_steps_allocate_nothing() {
    for mode in [ParameterMode::HeldOverHorizon, ParameterMode::StageVarying] {
        steps_allocate_nothing_in(ControllerSettings {
            parameter_mode: mode,
            formulation: Formulation::Reduced,
            contact_forces: ContactForces::NullSpace,
            orientation: TrayOrientation::tilting(30f64.to_radians()),
            commanded_speed: 2.0,
            ..ControllerSettings::default()
        });
    }
}

/// The eight-edge pyramids' model (108 contact rows), level and tilting.
#[test]
fn eight_edge_steps_allocate_nothing() {
    for orientation in [
        TrayOrientation::Level,
        TrayOrientation::tilting(30f64.to_radians()),
    ] {
        steps_allocate_nothing_in(ControllerSettings {
            formulation: Formulation::Reduced,
            contact_forces: ContactForces::NullSpace,
            cone_edges: ConeEdges::Eight,
            orientation,
            commanded_speed: 2.0,
            ..ControllerSettings::default()
        });
    }
}

/// The controller can run in a thread of its own.
#[test]
fn the_mpc_is_send() {
    fn send<T: Send>() {}
    send::<TrayMpc<tray_transport::controller::TrayQpSolver>>();
}

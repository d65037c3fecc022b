//! Per-step cost of the tray MPC (parameters of (2)/(8), references, SQP-RTI prepare +
//! feedback with the Riccati IPM), N = 10, held and stage-varying parameters, and of one
//! plant step (RK4 of the full dynamics, 1 ms). Seeded, reproducible inputs: the state is the
//! reference x* at a corner of the rectangle, where the non-sliding constraint is active.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use ocp_runtime::qp::{IpmSettings, RiccatiIpm};
use tray_transport::controller::{
    ControllerSettings, JointVector, ParameterBuilder, ParameterMode, StateReference, TrayMpc,
    TraySystem,
};
use tray_transport::ik::{joint_reference, level_start_configuration, IkSettings};
use tray_transport::object::Cuboid;
use tray_transport::sim::{desired_trajectory, Plant, TrajectoryKind};

fn setup(mode: ParameterMode) -> (TrayMpc<RiccatiIpm>, StateReference) {
    let system = TraySystem::iiwa14(Cuboid::paper()).unwrap();
    let q0 = level_start_configuration(&system).unwrap();
    let mut ws = system.workspace();
    let start = system.object_pose(&mut ws, &q0);
    let traj = desired_trajectory(&TrajectoryKind::Rectangle, &start, 1.0).unwrap();
    let settings = ControllerSettings {
        parameter_mode: mode,
        ..ControllerSettings::default()
    };
    let joints =
        joint_reference(&system, &traj, &q0, settings.dt, 20, &IkSettings::default()).unwrap();
    let params = ParameterBuilder::new(&system, &settings).unwrap();
    let reference = StateReference::new(&system, &joints, &params).unwrap();
    let mpc = TrayMpc::new(system, params, reference.clone(), settings, |qp| {
        RiccatiIpm::new(&qp.dims, IpmSettings::default())
    })
    .unwrap();
    (mpc, reference)
}

fn bench(c: &mut Criterion) {
    for (name, mode) in [
        ("mpc_step_held", ParameterMode::HeldOverHorizon),
        ("mpc_step_stage_varying", ParameterMode::StageVarying),
    ] {
        let (mut mpc, reference) = setup(mode);
        let i = 40; // 0.32 s: the first blended corner
        let x0 = *reference.at(i);
        mpc.initialize(&x0, i).unwrap();
        c.bench_function(name, |b| {
            b.iter(|| black_box(mpc.step(i, black_box(&x0)).unwrap()))
        });
    }
    let system = TraySystem::iiwa14(Cuboid::paper()).unwrap();
    let q0 = level_start_configuration(&system).unwrap();
    let mut plant = Plant::new(system, q0);
    let tau = JointVector::repeat(0.5);
    c.bench_function("plant_rk4_step_1ms", |b| {
        b.iter(|| {
            plant
                .step(1e-3, |_, _, _, st| st.combined.gravity_vector + tau)
                .unwrap()
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);

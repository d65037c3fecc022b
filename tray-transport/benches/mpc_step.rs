//! Per-step cost of the tray MPC (parameters of (2)/(8), references, SQP-RTI prepare +
//! feedback with the Riccati IPM), N = 10, held and stage-varying parameters, and of one
//! plant step (RK4 of the full dynamics, 1 ms). Seeded, reproducible inputs: the state is the
//! reference x* at a corner of the rectangle, where the non-sliding constraint is active.
//!
//! Also the parts of a step: the parameters alone (RBD + eq. (2), (8) at one state), and a
//! breakdown printed over the whole rectangle reference (the MPC fed x* of every grid
//! point in sequence, warm-started as in closed loop): linearisation (integration with
//! sensitivities + Gauss-Newton), QP solve, QP iterations, median and p99 of each.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use ocp_runtime::qp::RiccatiIpm;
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
        RiccatiIpm::new(&qp.dims, tray_transport::controller::rti_qp_settings())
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
    breakdown();
    let system = TraySystem::iiwa14(Cuboid::paper()).unwrap();
    let params = ParameterBuilder::new(&system, &ControllerSettings::default()).unwrap();
    let mut ws = system.workspace();
    let q = JointVector::from_column_slice(&tray_transport::ik::START_CONFIGURATION);
    let qd = JointVector::from_fn(|i, _| 0.3 * (i as f64 + 1.0).sin());
    let mut p = [0.0; tray_transport::controller::ocp::NP];
    c.bench_function("mpc_parameters_one_state", |b| {
        b.iter(|| {
            let st = system
                .evaluate(&mut ws, black_box(&q), black_box(&qd))
                .unwrap();
            params.fill(&st, &qd, &mut p);
            black_box(&p);
        })
    });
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

/// Median and p99 of `v` (sorted in place).
fn median_p99(v: &mut [f64]) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    (at(0.5), at(0.99))
}

/// Prints the split of the step over the rectangle reference (held parameters): total
/// step (parameters + references + SQP), SQP prepare + feedback, linearisation, QP,
/// QP iterations.
fn breakdown() {
    let (mut mpc, reference) = setup(ParameterMode::HeldOverHorizon);
    let steps = reference.len().saturating_sub(mpc.settings().horizon + 1);
    mpc.initialize(reference.at(0), 0).unwrap();
    let mut rows: Vec<[f64; 6]> = Vec::with_capacity(steps);
    for i in 0..steps {
        let x0 = *reference.at(i);
        let t0 = std::time::Instant::now();
        let out = mpc.step(i, &x0).unwrap();
        let total = t0.elapsed().as_secs_f64();
        let st = mpc.stats();
        rows.push([
            total,
            out.solve_time,
            st.time_linearization,
            st.time_qp,
            st.qp_iterations as f64,
            st.time_qp / st.qp_iterations.max(1) as f64,
        ]);
    }
    // The structure the QP solver sees: non-zeros of A_0 (NX x NX) and B_0 (NX x NU).
    let qp = mpc.qp();
    let nnz = |m: &nalgebra::DMatrix<f64>| m.iter().filter(|v| **v != 0.0).count();
    let col_nnz: Vec<usize> = (0..qp.a[0].ncols())
        .map(|j| qp.a[0].column(j).iter().filter(|v| **v != 0.0).count())
        .collect();
    println!(
        "QP stage 0: A {}x{} with {} non-zeros (per column {:?}), B {}x{} with {}",
        qp.a[0].nrows(),
        qp.a[0].ncols(),
        nnz(&qp.a[0]),
        col_nnz,
        qp.b[0].nrows(),
        qp.b[0].ncols(),
        nnz(&qp.b[0]),
    );
    let names = [
        "step total (us)",
        "SQP prepare+feedback (us)",
        "  linearisation (us)",
        "  QP solve (us)",
        "  QP iterations",
        "  QP time / iteration (us)",
    ];
    println!("mpc breakdown over {steps} steps of the rectangle reference (held p):");
    for (j, name) in names.iter().enumerate() {
        let scale = if j == 4 { 1.0 } else { 1e6 };
        let mut v: Vec<f64> = rows.iter().map(|r| r[j] * scale).collect();
        let mean = v.iter().sum::<f64>() / v.len().max(1) as f64;
        let (med, p99) = median_p99(&mut v);
        println!("  {name:28} mean {mean:9.1}  median {med:9.1}  p99 {p99:9.1}");
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);

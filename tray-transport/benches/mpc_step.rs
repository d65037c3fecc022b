//! Per-step cost of the tray MPC (parameters of (2)/(8), references, SQP-RTI prepare +
//! feedback with the Riccati IPM), N = 10, held and stage-varying parameters, the paper's
//! formulation (37 states) and the reduced one (21 states, Lambda(x) >= 0 as general rows),
//! and of one plant step (RK4 of the full dynamics, 1 ms). Seeded, reproducible inputs: the
//! state is the reference x* at a corner of the rectangle, where the non-sliding constraint
//! is active.
//!
//! Also the parts of a step: the parameters alone (RBD + eq. (2), (8) at one state), a
//! breakdown printed over the whole rectangle reference for both formulations (the MPC fed
//! x* of every grid point in sequence, warm-started as in closed loop): linearisation
//! (integration with sensitivities + Gauss-Newton), QP solve, QP iterations, median and p99
//! of each; and the scaling table: the full step (prepare + feedback) over the rectangle for
//! N = 5, 10, 20, 40 in both formulations (median, p99, QP iterations), printed at the end,
//! followed by the README's comparison table: the full step at N = 10 with the Riccati IPM
//! and the dual active-set solver (both formulations) and with the Clarabel backend,
//! measured in the same run.
//!
//! `cargo bench -p tray-transport --bench mpc_step`

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use ocp_runtime::qp::{
    ClarabelQp, ClarabelSettings, DasSettings, DualActiveSet, OcpQp, QpSolver, RiccatiIpm,
};
use tray_transport::controller::{
    ControllerSettings, Formulation, JointVector, ParameterBuilder, ParameterMode, StateReference,
    TrayMpc, TraySystem,
};
use tray_transport::ik::{joint_reference, level_start_configuration, IkSettings};
use tray_transport::object::Cuboid;
use tray_transport::sim::{desired_trajectory, Plant, TrajectoryKind};

/// Grid points past the end of the rectangle (the longest horizon plus one, and more).
const EXTRA: usize = 50;
/// Horizons of the scaling table.
const HORIZONS: [usize; 4] = [5, 10, 20, 40];

/// The rectangle's x* (built once) and the system.
struct Fixture {
    system: TraySystem,
    reference: StateReference,
}

impl Fixture {
    fn new() -> Self {
        let system = TraySystem::iiwa14(Cuboid::paper()).unwrap();
        let q0 = level_start_configuration(&system).unwrap();
        let mut ws = system.workspace();
        let start = system.object_pose(&mut ws, &q0);
        let traj = desired_trajectory(&TrajectoryKind::Rectangle, &start, 1.0).unwrap();
        let settings = ControllerSettings::default();
        let joints = joint_reference(
            &system,
            &traj,
            &q0,
            settings.dt,
            EXTRA,
            &IkSettings::default(),
        )
        .unwrap();
        // The reference depends on the contact model and the damping only, the same for
        // every setting benchmarked here.
        let params = ParameterBuilder::new(&system, &settings).unwrap();
        let reference = StateReference::new(&system, &joints, &params).unwrap();
        Self { system, reference }
    }

    /// Grid points of the rectangle itself (4.5 s at 8 ms, without the extra rest points).
    fn steps(&self) -> usize {
        self.reference.len() - EXTRA
    }

    fn mpc(&self, formulation: Formulation, mode: ParameterMode, n: usize) -> TrayMpc<RiccatiIpm> {
        self.mpc_with(formulation, mode, n, |qp| {
            RiccatiIpm::new(&qp.dims, tray_transport::controller::rti_qp_settings())
        })
    }

    fn mpc_with<QS: QpSolver, E: std::fmt::Display>(
        &self,
        formulation: Formulation,
        mode: ParameterMode,
        n: usize,
        make_qp: impl FnOnce(&OcpQp) -> Result<QS, E>,
    ) -> TrayMpc<QS> {
        let settings = ControllerSettings {
            parameter_mode: mode,
            formulation,
            horizon: n,
            ..ControllerSettings::default()
        };
        let params = ParameterBuilder::new(&self.system, &settings).unwrap();
        TrayMpc::new(
            self.system.clone(),
            params,
            self.reference.clone(),
            settings,
            make_qp,
        )
        .unwrap()
    }
}

fn bench(c: &mut Criterion) {
    let fx = Fixture::new();
    for (name, formulation, mode) in [
        (
            "mpc_step_held",
            Formulation::Paper,
            ParameterMode::HeldOverHorizon,
        ),
        (
            "mpc_step_stage_varying",
            Formulation::Paper,
            ParameterMode::StageVarying,
        ),
        (
            "mpc_step_reduced_held",
            Formulation::Reduced,
            ParameterMode::HeldOverHorizon,
        ),
    ] {
        let mut mpc = fx.mpc(formulation, mode, 10);
        let i = 40; // 0.32 s: the first blended corner
        let x0 = *fx.reference.at(i);
        mpc.initialize(&x0, i).unwrap();
        c.bench_function(name, |b| {
            b.iter(|| black_box(mpc.step(i, black_box(&x0)).unwrap()))
        });
    }
    for formulation in [Formulation::Paper, Formulation::Reduced] {
        breakdown(&fx, formulation);
    }
    let system = fx.system.clone();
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
    scaling_table(&fx);
    comparison_table(&fx);
}

/// The README's comparison: the full step (prepare + feedback, N = 10, held parameters)
/// over the rectangle reference with the Riccati IPM (paper's and reduced formulation)
/// and, in the same run, with the Clarabel backend (paper's formulation); the paper's
/// and HPIPM's figures are quoted in the README, not measured here.
fn comparison_table(fx: &Fixture) {
    let summary = |rows: &[[f64; 6]]| {
        let mut t: Vec<f64> = rows.iter().map(|r| r[1] * 1e6).collect();
        let mean = t.iter().sum::<f64>() / t.len() as f64;
        let (med, p99) = median_p99(&mut t);
        let it = rows.iter().map(|r| r[4]).sum::<f64>() / rows.len() as f64;
        (mean, med, p99, it)
    };
    println!(
        "\nfull step (prepare + feedback), N = 10, held parameters, {} steps of the rectangle reference:",
        fx.steps()
    );
    println!("| solver | formulation | mean [us] | median [us] | p99 [us] | QP iterations mean |");
    println!("|---|---|---|---|---|---|");
    for formulation in [Formulation::Paper, Formulation::Reduced] {
        let mut mpc = fx.mpc(formulation, ParameterMode::HeldOverHorizon, 10);
        let (mean, med, p99, it) = summary(&sweep(fx, &mut mpc));
        println!("| Riccati IPM | {formulation:?} | {mean:.0} | {med:.0} | {p99:.0} | {it:.1} |");
    }
    for formulation in [Formulation::Paper, Formulation::Reduced] {
        let mut mpc = fx.mpc_with(
            formulation,
            ParameterMode::HeldOverHorizon,
            10,
            tray_transport::controller::rti_qp_solver,
        );
        let (mean, med, p99, it) = summary(&sweep(fx, &mut mpc));
        println!(
            "| dual active set (condensed) | {formulation:?} | {mean:.0} | {med:.0} | {p99:.0} | {it:.1} |"
        );
    }
    let mut mpc = fx.mpc_with(
        Formulation::Paper,
        ParameterMode::HeldOverHorizon,
        10,
        |qp| ClarabelQp::new(&qp.dims, ClarabelSettings::default()),
    );
    let (mean, med, p99, it) = summary(&sweep(fx, &mut mpc));
    println!("| Clarabel | Paper | {mean:.0} | {med:.0} | {p99:.0} | {it:.1} |");
}

/// Median and p99 of `v` (sorted in place).
fn median_p99(v: &mut [f64]) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    (at(0.5), at(0.99))
}

/// Runs `mpc` over the rectangle reference (x* of every grid point fed in sequence as the
/// measurement) and returns per step: total step, SQP prepare + feedback, linearisation,
/// QP solve (s), QP iterations, QP time per iteration (s).
fn sweep<QS: QpSolver>(fx: &Fixture, mpc: &mut TrayMpc<QS>) -> Vec<[f64; 6]> {
    let steps = fx.steps();
    mpc.initialize(fx.reference.at(0), 0).unwrap();
    let mut rows: Vec<[f64; 6]> = Vec::with_capacity(steps);
    for i in 0..steps {
        let x0 = *fx.reference.at(i);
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
    rows
}

/// Prints the split of the step over the rectangle reference (held parameters, N = 10):
/// total step (parameters + references + SQP), SQP prepare + feedback, linearisation, QP,
/// QP iterations.
fn breakdown(fx: &Fixture, formulation: Formulation) {
    let mut mpc = fx.mpc(formulation, ParameterMode::HeldOverHorizon, 10);
    let rows = sweep(fx, &mut mpc);
    // The structure the QP solver sees: non-zeros of A_0 (NX x NX) and B_0 (NX x NU).
    let qp = mpc.qp();
    let nnz = |m: &nalgebra::DMatrix<f64>| m.iter().filter(|v| **v != 0.0).count();
    let col_nnz: Vec<usize> = (0..qp.a[1].ncols())
        .map(|j| qp.a[1].column(j).iter().filter(|v| **v != 0.0).count())
        .collect();
    println!(
        "{formulation:?} formulation, QP stage 1: A {}x{} with {} non-zeros (per column {:?}), B {}x{} with {}, {} general rows",
        qp.a[1].nrows(),
        qp.a[1].ncols(),
        nnz(&qp.a[1]),
        col_nnz,
        qp.b[1].nrows(),
        qp.b[1].ncols(),
        nnz(&qp.b[1]),
        qp.c[1].nrows(),
    );
    let names = [
        "step total (us)",
        "SQP prepare+feedback (us)",
        "  linearisation (us)",
        "  QP solve (us)",
        "  QP iterations",
        "  QP time / iteration (us)",
    ];
    println!(
        "mpc breakdown over {} steps of the rectangle reference ({formulation:?}, held p, N = 10):",
        rows.len()
    );
    for (j, name) in names.iter().enumerate() {
        let scale = if j == 4 { 1.0 } else { 1e6 };
        let mut v: Vec<f64> = rows.iter().map(|r| r[j] * scale).collect();
        let mean = v.iter().sum::<f64>() / v.len().max(1) as f64;
        let (med, p99) = median_p99(&mut v);
        println!("  {name:28} mean {mean:9.1}  median {med:9.1}  p99 {p99:9.1}");
    }
}

/// The scaling table: full step (prepare + feedback) over the rectangle for every horizon
/// and both formulations (held parameters).
fn scaling_table(fx: &Fixture) {
    println!(
        "\ntray MPC step (prepare + feedback) over the {} steps of the rectangle reference:",
        fx.steps()
    );
    println!(
        "| QP solver | formulation | states | N | median [us] | p99 [us] | QP iterations mean / max |"
    );
    println!("|---|---|---|---|---|---|---|");
    fn row<QS: QpSolver>(
        fx: &Fixture,
        mut mpc: TrayMpc<QS>,
        solver: &str,
        formulation: Formulation,
        nx: usize,
        n: usize,
    ) {
        let rows = sweep(fx, &mut mpc);
        let mut t: Vec<f64> = rows.iter().map(|r| r[1] * 1e6).collect();
        let (med, p99) = median_p99(&mut t);
        let it_mean = rows.iter().map(|r| r[4]).sum::<f64>() / rows.len() as f64;
        let it_max = rows.iter().map(|r| r[4]).fold(0.0, f64::max);
        println!(
            "| {solver} | {formulation:?} | {nx} | {n} | {med:.0} | {p99:.0} | {it_mean:.1} / {it_max:.0} |"
        );
    }
    for n in HORIZONS {
        for (formulation, nx) in [(Formulation::Paper, 37), (Formulation::Reduced, 21)] {
            let mpc = fx.mpc(formulation, ParameterMode::HeldOverHorizon, n);
            row(fx, mpc, "Riccati IPM", formulation, nx, n);
            let mpc = fx.mpc_with(formulation, ParameterMode::HeldOverHorizon, n, |qp| {
                DualActiveSet::new(&qp.dims, DasSettings::default())
            });
            row(fx, mpc, "dual active set", formulation, nx, n);
        }
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .measurement_time(Duration::from_secs(2))
        .warm_up_time(Duration::from_millis(500))
        .sample_size(20);
    targets = bench
}
criterion_main!(benches);

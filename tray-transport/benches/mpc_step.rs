//! Per-step cost of the tray MPC in closed loop: the path-following controller (parameters
//! of (2)/(8), the path reference of every stage, SQP-RTI prepare + feedback, the safety
//! net) on the rectangle at the commanded speed 2 (infeasible: the planner's cap and the
//! non-sliding constraint bind at every corner), the plant simulated in full.
//!
//! Printed tables (median and p99 over the closed loop's steps of the per-step solve time,
//! each step's fastest of [`RUNS`] runs of the same, deterministic loop: a shared VM preempts
//! single steps by a timer tick, 4 ms here, which no solver change can move):
//!
//! - the step at N = 10 with each QP backend (the default dual active set backed by the
//!   Riccati IPM, the Riccati IPM alone, Clarabel) in both formulations, with the null-space
//!   contact forces (four- and eight-edge pyramids, level and tilting), and in the paper's
//!   fixed-time mode at speed 1;
//! - the scaling table: N = 5, 10, 20, 40, both formulations, dual active set and Riccati
//!   IPM;
//! - the split of the default step into linearisation and QP, by replaying the default
//!   closed loop's measurements into a fresh controller (the same controller takes the same
//!   decisions, so the replay is the closed loop).
//!
//! `MPC_STEP_TABLES=split` (or `steps`, `scaling`, comma-separated) prints only those.
//!
//! Criterion benches: one step at a corner of the loop (warm), each formulation; one plant
//! step (RK4 of the full dynamics, 1 ms).
//!
//! `cargo bench -p tray-transport --bench mpc_step`

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use ocp_runtime::qp::{
    ClarabelQp, ClarabelSettings, DasSettings, DualActiveSet, OcpQp, QpSolver, RiccatiIpm,
};
use tray_transport::controller::ocp::{LAMBDA, NX_ARM, Q, QD, TAU};
use tray_transport::controller::{
    rti_qp_solver, ConeEdges, ContactForces, ControllerSettings, Formulation, JointVector,
    ParameterMode, PathMode, TrayMpc, TrayOrientation, TraySystem,
};
use tray_transport::ik::level_start_configuration;
use tray_transport::object::Cuboid;
use tray_transport::report::LogRow;
use tray_transport::sim::{
    desired_trajectory, run, Plant, RunResult, SimulationSettings, TrajectoryKind,
};
use tray_transport::trajectory::{DesiredTrajectory, TimeScaled};

/// Runs of every closed loop; each step's time is its fastest.
const RUNS: usize = 5;

/// Horizons of the scaling table.
const HORIZONS: [usize; 4] = [5, 10, 20, 40];
/// The commanded speed of the benchmark loop.
const SPEED: f64 = 2.0;

/// The rectangle's path and the system.
struct Fixture {
    system: TraySystem,
    q0: JointVector,
    trajectory: TimeScaled<DesiredTrajectory>,
}

impl Fixture {
    fn new() -> Self {
        let system = TraySystem::iiwa14(Cuboid::paper()).unwrap();
        let q0 = level_start_configuration(&system).unwrap();
        let mut ws = system.workspace();
        let start = system.object_pose(&mut ws, &q0);
        let trajectory = desired_trajectory(&TrajectoryKind::Rectangle, &start, 1.0).unwrap();
        Self {
            system,
            q0,
            trajectory,
        }
    }

    fn settings(&self, formulation: Formulation, n: usize) -> ControllerSettings {
        ControllerSettings {
            formulation,
            horizon: n,
            commanded_speed: SPEED,
            ..ControllerSettings::default()
        }
    }

    /// The closed loop with `settings` and the QP backend `make_qp`, run [`RUNS`] times:
    /// the first run's log with every step's solve time the fastest of the runs.
    fn run<QS: QpSolver + Send + 'static, E: ocp_runtime::IntoBackendError>(
        &self,
        settings: &ControllerSettings,
        make_qp: impl Fn(&OcpQp) -> Result<QS, E> + Copy,
    ) -> RunResult {
        self.run_best_of(settings, make_qp, RUNS)
    }

    /// [`Self::run`] with `runs` runs.
    fn run_best_of<QS: QpSolver + Send + 'static, E: ocp_runtime::IntoBackendError>(
        &self,
        settings: &ControllerSettings,
        make_qp: impl Fn(&OcpQp) -> Result<QS, E> + Copy,
        runs: usize,
    ) -> RunResult {
        let once = || {
            run(
                &self.system,
                &self.trajectory,
                &self.q0,
                settings,
                &SimulationSettings::default(),
                make_qp,
                |_, _| {},
            )
            .unwrap()
        };
        let mut best = once();
        for _ in 1..runs {
            let again = once();
            for (b, a) in best.rows.iter_mut().zip(&again.rows) {
                b.solve_time_us = b.solve_time_us.min(a.solve_time_us);
            }
        }
        best
    }

    fn mpc(
        &self,
        settings: ControllerSettings,
    ) -> TrayMpc<tray_transport::controller::TrayQpSolver> {
        TrayMpc::along(
            &self.system,
            &self.trajectory,
            &self.q0,
            settings,
            rti_qp_solver,
        )
        .unwrap()
    }
}

/// The measured extended state of a log row (tau, q, q-dot and the plant's Lambda).
fn measured(r: &LogRow) -> [f64; NX_ARM] {
    let mut x = [0.0; NX_ARM];
    x[TAU..TAU + 7].copy_from_slice(&r.tau);
    x[Q..Q + 7].copy_from_slice(&r.q);
    x[QD..QD + 7].copy_from_slice(&r.q_dot);
    x[LAMBDA..].copy_from_slice(&r.lambda);
    x
}

/// Median and p99 of `v` (sorted in place).
fn median_p99(v: &mut [f64]) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    (at(0.5), at(0.99))
}

/// mean, median, p99 of the step time (us) and the QP iterations mean / max of a run.
fn step_stats(r: &RunResult) -> (f64, f64, f64, f64, u32) {
    let mut t: Vec<f64> = r.rows.iter().map(|r| r.solve_time_us).collect();
    let mean = t.iter().sum::<f64>() / t.len() as f64;
    let (med, p99) = median_p99(&mut t);
    (
        mean,
        med,
        p99,
        r.summary.qp_iterations_mean,
        r.summary.qp_iterations_max,
    )
}

fn bench(c: &mut Criterion) {
    let fx = Fixture::new();
    let default = fx.run(&fx.settings(Formulation::Paper, 10), rti_qp_solver);
    // A corner: the step with the most QP iterations in the first half of the loop.
    let half = default.rows.len() / 2;
    let corner = (0..half)
        .max_by_key(|&i| default.rows[i].qp_iterations)
        .unwrap();
    for (name, formulation) in [
        ("mpc_step_paper", Formulation::Paper),
        ("mpc_step_reduced", Formulation::Reduced),
    ] {
        let mut mpc = fx.mpc(fx.settings(formulation, 10));
        let x0 = measured(&default.rows[corner]);
        mpc.initialize(&x0, default.rows[corner].s).unwrap();
        c.bench_function(name, |b| {
            b.iter(|| black_box(mpc.step(black_box(&x0)).unwrap()))
        });
    }
    let q0 = fx.q0;
    let mut plant = Plant::new(fx.system.clone(), q0);
    let tau = JointVector::repeat(0.5);
    c.bench_function("plant_rk4_step_1ms", |b| {
        b.iter(|| {
            plant
                .step(1e-3, |_, _, _, st| st.combined.gravity_vector + tau)
                .unwrap()
        })
    });
    // `MPC_STEP_TABLES=split,scaling` prints only those tables (default: all).
    let tables = std::env::var("MPC_STEP_TABLES").unwrap_or_default();
    let wanted = |name: &str| tables.is_empty() || tables.split(',').any(|t| t.trim() == name);
    if wanted("steps") {
        step_table(&fx, &default);
    }
    if wanted("scaling") {
        scaling_table(&fx);
    }
    if wanted("split") {
        breakdown(&fx, &default);
    }
}

/// The step at N = 10 with each backend, both formulations, in closed loop.
fn step_table(fx: &Fixture, default: &RunResult) {
    println!(
        "\nclosed-loop MPC step (prepare + feedback), rectangle at speed {SPEED}, N = 10 ({} steps):",
        default.rows.len()
    );
    println!("| QP solver | formulation | mean [us] | median [us] | p99 [us] | QP iterations mean / max | completion [s] |");
    println!("|---|---|---|---|---|---|---|");
    let row = |solver: &str, formulation: &str, r: &RunResult| {
        let (mean, med, p99, it, it_max) = step_stats(r);
        let t = r.summary.outcome.completion_time_s.unwrap_or(f64::NAN);
        println!("| {solver} | {formulation} | {mean:.0} | {med:.0} | {p99:.0} | {it:.1} / {it_max} | {t:.3} |");
    };
    row("dual active set (+ Riccati IPM fallback)", "Paper", default);
    let reduced = fx.run(&fx.settings(Formulation::Reduced, 10), rti_qp_solver);
    row(
        "dual active set (+ Riccati IPM fallback)",
        "Reduced",
        &reduced,
    );
    let null_space = ControllerSettings {
        contact_forces: ContactForces::NullSpace,
        ..fx.settings(Formulation::Reduced, 10)
    };
    let r = fx.run(&null_space, rti_qp_solver);
    row(
        "dual active set (+ Riccati IPM fallback)",
        "Reduced, null-space contact forces",
        &r,
    );
    let tilting = ControllerSettings {
        orientation: TrayOrientation::tilting(30f64.to_radians()),
        parameter_mode: ParameterMode::HeldOverHorizon,
        ..null_space
    };
    let r = fx.run(&tilting, rti_qp_solver);
    row(
        "dual active set (+ Riccati IPM fallback)",
        "Reduced, null-space contact forces, tray tilting up to 30 deg",
        &r,
    );
    // The default while tilting (and the CLI's `--tilt`): the matrices at every stage.
    let per_stage = ControllerSettings {
        parameter_mode: ParameterMode::StageVarying,
        ..tilting
    };
    let r = fx.run(&per_stage, rti_qp_solver);
    row(
        "dual active set (+ Riccati IPM fallback)",
        "Reduced, null-space, tilting, matrices per stage (the default)",
        &r,
    );
    // The eight-edge pyramids' 108 contact rows, level and tilting (per stage).
    for (settings, what) in [
        (null_space, "Reduced, null-space, eight-edge pyramids"),
        (
            per_stage,
            "Reduced, null-space, eight-edge pyramids, tilting, matrices per stage",
        ),
    ] {
        let eight = ControllerSettings {
            cone_edges: ConeEdges::Eight,
            ..settings
        };
        let r = fx.run(&eight, rti_qp_solver);
        row("dual active set (+ Riccati IPM fallback)", what, &r);
    }
    for formulation in [Formulation::Paper, Formulation::Reduced] {
        let r = fx.run(&fx.settings(formulation, 10), |qp| {
            RiccatiIpm::new(&qp.dims, ocp_runtime::qp::IpmSettings::real_time())
        });
        row("Riccati IPM", &format!("{formulation:?}"), &r);
    }
    // One run: Clarabel allocates per solve and is the reference, not a real-time backend.
    let r = fx.run_best_of(
        &fx.settings(Formulation::Paper, 10),
        |qp| ClarabelQp::new(&qp.dims, ClarabelSettings::default()),
        1,
    );
    row("Clarabel (one run)", "Paper", &r);
    let fixed = ControllerSettings {
        path_mode: PathMode::FixedTime,
        commanded_speed: 1.0,
        ..fx.settings(Formulation::Paper, 10)
    };
    let r = fx.run(&fixed, rti_qp_solver);
    row("dual active set, fixed-time at speed 1", "Paper", &r);
}

/// The scaling table over the horizon, both formulations, both structured solvers.
fn scaling_table(fx: &Fixture) {
    println!("\nclosed-loop MPC step over the horizon, rectangle at speed {SPEED}:");
    println!("| QP solver | formulation | states | N | median [us] | p99 [us] | QP iterations mean / max | completion [s] |");
    println!("|---|---|---|---|---|---|---|---|");
    for n in HORIZONS {
        for (formulation, nx) in [(Formulation::Paper, 40), (Formulation::Reduced, 24)] {
            let settings = fx.settings(formulation, n);
            let runs = [
                (
                    "Riccati IPM",
                    fx.run(&settings, |qp| {
                        RiccatiIpm::new(&qp.dims, ocp_runtime::qp::IpmSettings::real_time())
                    }),
                ),
                (
                    "dual active set",
                    fx.run(&settings, |qp| {
                        DualActiveSet::new(&qp.dims, DasSettings::default())
                    }),
                ),
            ];
            for (solver, r) in runs {
                let (_, med, p99, it, it_max) = step_stats(&r);
                let t = r.summary.outcome.completion_time_s.unwrap_or(f64::NAN);
                println!("| {solver} | {formulation:?} | {nx} | {n} | {med:.0} | {p99:.0} | {it:.1} / {it_max} | {t:.3} |");
            }
        }
    }
}

/// The split of the default step: the default loop's measurements replayed into a fresh
/// controller.
fn breakdown(fx: &Fixture, default: &RunResult) {
    let mut mpc = fx.mpc(fx.settings(Formulation::Paper, 10));
    let rows = &default.rows;
    mpc.initialize(&measured(&rows[0]), 0.0).unwrap();
    let mut cols: [Vec<f64>; 7] = Default::default();
    for r in rows {
        let t0 = std::time::Instant::now();
        let out = mpc.step(&measured(r)).unwrap();
        let total = t0.elapsed().as_secs_f64();
        let st = mpc.stats();
        cols[0].push(total * 1e6);
        cols[1].push(out.solve_time * 1e6);
        cols[2].push(st.time_prepare * 1e6);
        cols[3].push(st.time_linearization * 1e6);
        cols[4].push(st.time_qp_prepare * 1e6);
        cols[5].push(st.time_feedback * 1e6);
        cols[6].push(st.time_qp * 1e6);
    }
    println!(
        "\nsplit of the default step (paper's formulation, N = 10, the loop replayed, {} steps):",
        rows.len()
    );
    for (name, v) in [
        "step total (parameters, reference, SQP) [us]",
        "SQP prepare + feedback [us]",
        "  prepare [us]",
        "    linearisation [us]",
        "    QP preparation (condensing, Cholesky) [us]",
        "  feedback (measurement to control) [us]",
        "    QP solve [us]",
    ]
    .iter()
    .zip(cols.iter_mut())
    {
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let (med, p99) = median_p99(v);
        println!("  {name:46} mean {mean:7.1}  median {med:7.1}  p99 {p99:7.1}");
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

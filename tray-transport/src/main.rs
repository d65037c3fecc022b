//! `tray-transport`: run the non-sliding tray MPC in closed loop and write its log, summary
//! and plots.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use ocp_runtime::qp::{ClarabelQp, ClarabelSettings, QpSolver, RiccatiIpm};

use tray_transport::controller::{
    ContactRates, ControllerSettings, Formulation, ParameterMode, PathMode, TraySystem,
};
use tray_transport::object::Cuboid;
use tray_transport::report::{plot_path, plot_tracking, LogWriter, PlotConfig};
use tray_transport::sim::{
    desired_trajectory, run, start_configuration, ActuationMode, FtDropout, RunResult,
    SimulationSettings, TrajectoryKind, WrenchNoise,
};
use tray_transport::trajectory::Trajectory;

#[derive(Parser)]
#[command(
    name = "tray-transport",
    version,
    about = "Non-sliding tray transport by MPC (Selvaggio et al.)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate the closed loop along a trajectory and write log.csv, summary.json and plots.
    Simulate(SimulateArgs),
}

#[derive(Clone, Copy, ValueEnum)]
enum Mode {
    Torque,
    Position,
}

#[derive(Clone, Copy, ValueEnum)]
enum FormulationArg {
    /// The paper's 37-state OCP (Lambda a state).
    Paper,
    /// Lambda eliminated: 21 states, Lambda >= 0 as 16 general constraints per stage.
    Reduced,
}

#[derive(Clone, Copy, ValueEnum)]
enum Backend {
    /// The structured Riccati interior-point solver.
    Riccati,
    /// The dual active-set solver on the condensed QP, warm-started by working set, with the
    /// Riccati IPM for the solves it stops on.
    DualActiveSet,
    /// Clarabel on the sparse QP (reference).
    Clarabel,
}

#[derive(clap::Args)]
struct SimulateArgs {
    /// `rectangle`, `lemniscate` or a CSV file of timed waypoints (t, x, y, z[, qw, qx, qy, qz]).
    #[arg(long, default_value = "rectangle")]
    trajectory: String,
    /// Speed factor (2 plays the path twice as fast).
    #[arg(long, default_value_t = 1.0)]
    speed: f64,
    /// Actuation of the simulated robot.
    #[arg(long, value_enum, default_value = "torque")]
    mode: Mode,
    /// The baseline: the same MPC without the non-sliding constraint Lambda >= 0.
    #[arg(long)]
    no_nonsliding: bool,
    /// Output directory (default out/<trajectory>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// QP backend of the SQP-RTI.
    #[arg(long, value_enum, default_value = "dual-active-set")]
    qp: Backend,
    /// Re-evaluate the matrices of (2)/(8) at every stage along the prediction.
    #[arg(long)]
    stage_varying: bool,
    /// Which OCP the MPC solves.
    #[arg(long, value_enum, default_value = "paper")]
    formulation: FormulationArg,
    /// Use eq. (8) as printed instead of the derived contact-rate matrices.
    #[arg(long)]
    printed_rates: bool,
    /// Friction safety factor: plan with mu_ctrl = factor * mu.
    #[arg(long, default_value_t = 1.0)]
    friction_factor: f64,
    /// The plant's true mu as a factor of the controller's believed mu.
    #[arg(long, default_value_t = 1.0)]
    plant_mu_factor: f64,
    /// The plant's object mass as a factor of the controller's.
    #[arg(long, default_value_t = 1.0)]
    plant_mass_factor: f64,
    /// Standard deviation of the F/T force noise (N); the moment noise is 1/20 of it in N m.
    #[arg(long, default_value_t = 0.0)]
    wrench_noise: f64,
    /// Override the weight on q - q* (see `Weights`).
    #[arg(long)]
    w_q: Option<f64>,
    /// Override the weight on q-dot - q-dot*.
    #[arg(long)]
    w_qd: Option<f64>,
    /// Override the weight on tau - tau*.
    #[arg(long)]
    w_tau: Option<f64>,
    /// Override the weight on Lambda - Lambda*.
    #[arg(long)]
    w_lambda: Option<f64>,
    /// Override the weight on tau-dot.
    #[arg(long)]
    w_u: Option<f64>,
    /// Override the weight on the tray's tilt error.
    #[arg(long)]
    w_tilt: Option<f64>,
    /// Override the terminal weight factor.
    #[arg(long)]
    w_terminal: Option<f64>,
    /// L1 penalty of the soft Lambda >= 0.
    #[arg(long)]
    slack_l1: Option<f64>,
    /// L2 penalty of the soft Lambda >= 0.
    #[arg(long)]
    slack_l2: Option<f64>,
    /// Margin of the non-sliding constraint: plan with Lambda >= this (N); default the
    /// controller's documented default.
    #[arg(long)]
    lambda_margin: Option<f64>,
    /// First shooting node whose q-dot is bounded (1 = every node; default the
    /// controller's documented default).
    #[arg(long)]
    velocity_bound_first_stage: Option<usize>,
    /// Horizon N.
    #[arg(long, default_value_t = 10)]
    horizon: usize,
    /// Bandwidth of the position mode's joint PD loop (rad/s).
    #[arg(long, default_value_t = 15.0)]
    pd_bandwidth: f64,
    /// Look-ahead of the position mode's set points along the plan (control intervals).
    #[arg(long, default_value_t = 0)]
    pd_lookahead: usize,
    /// Position mode: bare PD + gravity compensation, without the MPC's torque fed forward.
    #[arg(long)]
    no_pd_feedforward: bool,
    /// Stop after this much simulated time (s).
    #[arg(long)]
    max_time: Option<f64>,
    /// The paper's fixed-time tracking (s = speed * t) instead of path following.
    #[arg(long)]
    fixed_time: bool,
    /// F/T dropouts: NaN readings for this many control steps every `--ft-dropout-period`.
    #[arg(long)]
    ft_dropout_steps: Option<usize>,
    /// Period of the F/T dropouts (s).
    #[arg(long, default_value_t = 0.5)]
    ft_dropout_period: f64,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Simulate(args) => match simulate(&args) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::FAILURE
            }
        },
    }
}

fn simulate(args: &SimulateArgs) -> Result<(), Box<dyn std::error::Error>> {
    let kind = match args.trajectory.as_str() {
        "rectangle" => TrajectoryKind::Rectangle,
        "lemniscate" => TrajectoryKind::Lemniscate,
        path => TrajectoryKind::Csv(PathBuf::from(path)),
    };
    let system = TraySystem::iiwa14(Cuboid::paper())?;
    let q0 = start_configuration(&system, &kind)?;
    let mut ws = system.workspace();
    let start = system.object_pose(&mut ws, &q0);
    let trajectory = desired_trajectory(&kind, &start, 1.0)?;
    let mut weights = tray_transport::controller::Weights::default();
    for (slot, value) in [
        (&mut weights.q, args.w_q),
        (&mut weights.qd, args.w_qd),
        (&mut weights.tau, args.w_tau),
        (&mut weights.lambda, args.w_lambda),
        (&mut weights.tau_dot, args.w_u),
        (&mut weights.terminal_factor, args.w_terminal),
        (&mut weights.tilt, args.w_tilt),
    ] {
        if let Some(v) = value {
            *slot = v;
        }
    }
    let defaults = ControllerSettings::default();
    let controller = ControllerSettings {
        weights,
        lambda_slack_l1: args.slack_l1.unwrap_or(defaults.lambda_slack_l1),
        lambda_slack_l2: args.slack_l2.unwrap_or(defaults.lambda_slack_l2),
        lambda_margin: args.lambda_margin.unwrap_or(defaults.lambda_margin),
        velocity_bound_first_stage: args
            .velocity_bound_first_stage
            .unwrap_or(defaults.velocity_bound_first_stage),
        horizon: args.horizon,
        non_sliding: !args.no_nonsliding,
        parameter_mode: if args.stage_varying {
            ParameterMode::StageVarying
        } else {
            ParameterMode::HeldOverHorizon
        },
        contact_rates: if args.printed_rates {
            ContactRates::Printed
        } else {
            ContactRates::Derived
        },
        friction_factor: args.friction_factor,
        formulation: match args.formulation {
            FormulationArg::Paper => Formulation::Paper,
            FormulationArg::Reduced => Formulation::Reduced,
        },
        path_mode: if args.fixed_time {
            PathMode::FixedTime
        } else {
            PathMode::Following
        },
        commanded_speed: args.speed,
        ..ControllerSettings::default()
    };
    let sim = SimulationSettings {
        mode: match args.mode {
            Mode::Torque => ActuationMode::Torque,
            Mode::Position => ActuationMode::Position,
        },
        plant_mu_factor: args.plant_mu_factor,
        pd_bandwidth: args.pd_bandwidth,
        pd_lookahead: args.pd_lookahead,
        pd_feedforward: !args.no_pd_feedforward,
        max_time: args.max_time,
        plant_mass_factor: args.plant_mass_factor,
        ft_dropout: args.ft_dropout_steps.map(|steps| FtDropout {
            period: args.ft_dropout_period,
            steps,
        }),
        wrench_noise: WrenchNoise {
            force_std: args.wrench_noise,
            torque_std: args.wrench_noise / 20.0,
        },
        ..SimulationSettings::default()
    };
    let bar = std::io::stderr().is_terminal().then(|| {
        let b = ProgressBar::new(0);
        b.set_style(
            ProgressStyle::with_template("{bar:40} {pos}/{len} steps, {elapsed} (eta {eta})")
                .expect("static template"),
        );
        b
    });
    let progress = |i: usize, n: usize| {
        if let Some(b) = &bar {
            b.set_length(n as u64);
            b.set_position(i as u64);
        }
    };
    let result = match args.qp {
        Backend::Riccati => run_with(
            &system,
            &trajectory,
            &q0,
            &controller,
            &sim,
            progress,
            |qp| RiccatiIpm::new(&qp.dims, tray_transport::controller::rti_qp_settings()),
        )?,
        Backend::DualActiveSet => run_with(
            &system,
            &trajectory,
            &q0,
            &controller,
            &sim,
            progress,
            tray_transport::controller::rti_qp_solver,
        )?,
        Backend::Clarabel => run_with(
            &system,
            &trajectory,
            &q0,
            &controller,
            &sim,
            progress,
            |qp| ClarabelQp::new(&qp.dims, ClarabelSettings::default()),
        )?,
    };
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(kind.name()));
    std::fs::create_dir_all(&out)?;
    let mut log = LogWriter::create(out.join("log.csv"), result.rows[0].lambda.len())?;
    for row in &result.rows {
        log.write_row(row)?;
    }
    log.flush()?;
    result.summary.write_json(out.join("summary.json"))?;
    let title = format!(
        "{}, {:.2} s, speed x{}, {} mode{}",
        kind.name(),
        trajectory.duration(),
        args.speed,
        match args.mode {
            Mode::Torque => "torque",
            Mode::Position => "position",
        },
        if args.no_nonsliding {
            ", baseline (no Lambda >= 0)"
        } else {
            ""
        }
    );
    let q_dot_max: [f64; 7] = system.chain().velocity_limits().into();
    let config = PlotConfig::new(title, q_dot_max, 4);
    plot_tracking(&result.rows, &config, out.join("tracking"))?;
    plot_path(&result.rows, &config, out.join("path"))?;
    println!("{}", serde_json::to_string_pretty(&result.summary)?);
    let o = &result.summary.outcome;
    println!(
        "completed: {}, completion time: {}, planner T_min: {}, object fell off: {}, solver failures: {}, measured Lambda min: {:.4} N, output in {}",
        o.completed,
        o.completion_time_s.map_or("-".into(), |t| format!("{t:.3} s")),
        o.planner_t_min_s.map_or("-".into(), |t| format!("{t:.3} s")),
        o.object_fell_off,
        o.solver_failures,
        result.lambda_min_measured,
        out.display()
    );
    Ok(())
}

fn run_with<QS: QpSolver, E: std::fmt::Display>(
    system: &TraySystem,
    trajectory: &impl Trajectory,
    q0: &tray_transport::controller::JointVector,
    controller: &ControllerSettings,
    sim: &SimulationSettings,
    progress: impl FnMut(usize, usize),
    make_qp: impl FnOnce(&ocp_runtime::qp::OcpQp) -> Result<QS, E>,
) -> Result<RunResult, tray_transport::sim::SimError> {
    run(system, trajectory, q0, controller, sim, make_qp, progress)
}

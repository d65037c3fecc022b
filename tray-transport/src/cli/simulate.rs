//! `tray-transport simulate`: the closed loop, its log, summary, figures and a printout of
//! what happened.

use std::io::IsTerminal;
use std::path::PathBuf;

use indicatif::{ProgressBar, ProgressStyle};
use ocp_runtime::qp::{ClarabelQp, ClarabelSettings, QpSolver, RiccatiIpm, SolverChoice};
use tray_transport::controller::{
    ConeEdges, ContactForces, ContactRates, ControllerSettings, Formulation, JointVector,
    ParameterMode, PathMode, SafetySettings, TrayOrientation, TraySystem, Weights,
};
use tray_transport::report::{
    plot_lean, plot_path, plot_profile, plot_tracking, LogWriter, PlotConfig, ProfileSeries,
    Summary,
};
use tray_transport::sim::{
    run, ActuationMode, FtDropout, RunResult, Scenario, SimulationSettings, WrenchNoise,
};
use tray_transport::trajectory::Trajectory;

use super::args::{
    count, fraction, non_negative, planned_tilt_degrees, positive, tilt_degrees, Backend,
    ContactForcesArg, FormulationArg, Mode, PathArgs,
};

/// Simulate the closed loop along a path and write log.csv, summary.json and figures.
#[derive(clap::Args, Debug)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub path: PathArgs,
    /// The paper's fixed-time tracking (s = speed * t) instead of path following.
    #[arg(long)]
    pub fixed_time: bool,
    /// Actuation of the simulated robot.
    #[arg(long, value_enum, default_value = "torque")]
    pub mode: Mode,
    /// The baseline: the same MPC without the non-sliding constraint Lambda >= 0.
    #[arg(long)]
    pub no_nonsliding: bool,
    /// QP backend of the SQP-RTI.
    #[arg(long, value_enum, default_value = "auto")]
    pub qp: Backend,
    /// Which OCP the MPC solves [default: paper; reduced with --contact-forces null-space].
    #[arg(long, value_enum)]
    pub formulation: Option<FormulationArg>,
    /// The contact model of the non-sliding constraint: the paper's minimum-norm Lambda, or
    /// any force distribution the friction pyramids allow [default: minimum-norm; null-space
    /// with --tilt].
    #[arg(long, value_enum)]
    pub contact_forces: Option<ContactForcesArg>,
    /// Edges of each contact's friction pyramid in the null-space contact rows and the
    /// planner's cone: 4 (the paper's) or 8 (more of the true cone's friction, 108 rows
    /// instead of 26; the null-space contact forces, chosen by default with 8).
    #[arg(long, default_value_t = 4, value_parser = pyramid_edges)]
    pub cone_edges: usize,
    /// Let the tray tilt into the motion, up to this many degrees from level (the reduced
    /// OCP, contact forces free in the null space unless --contact-forces says otherwise; its
    /// planner envelope assumes --planned-tilt).
    #[arg(long, value_parser = tilt_degrees)]
    pub tilt: Option<f64>,
    /// The tilt (degrees) the planner's braking envelope assumes with --tilt [default: the
    /// object's lean angle, min(atan mu, tipping angle), at most --tilt].
    #[arg(long, requires = "tilt", value_parser = planned_tilt_degrees)]
    pub planned_tilt: Option<f64>,
    /// Re-evaluate the matrices of (2)/(8) at every stage along the prediction [default with
    /// --tilt: a tilting tray turns the object frame within the horizon, which the matrices
    /// held from the measured state miss].
    #[arg(long)]
    pub stage_varying: bool,
    /// Hold the matrices of (2)/(8) over the horizon even with --tilt (the paper's choice;
    /// the default on a level tray).
    #[arg(long, conflicts_with = "stage_varying")]
    pub held_parameters: bool,
    /// Use eq. (8) as printed instead of the derived contact-rate matrices.
    #[arg(long)]
    pub printed_rates: bool,
    /// Horizon N.
    #[arg(long, default_value_t = 10, value_parser = count)]
    pub horizon: usize,
    /// The plant's true mu as a factor of the controller's believed mu.
    #[arg(long, default_value_t = 1.0, value_parser = positive)]
    pub plant_mu_factor: f64,
    /// The plant's object mass as a factor of the controller's.
    #[arg(long, default_value_t = 1.0, value_parser = positive)]
    pub plant_mass_factor: f64,
    /// Standard deviation of the F/T force noise (N); the moment noise is 1/20 of it in N m.
    #[arg(long, default_value_t = 0.0, value_parser = non_negative)]
    pub wrench_noise: f64,
    /// F/T dropouts: NaN readings for this many control steps every `--ft-dropout-period`.
    #[arg(long, value_parser = count)]
    pub ft_dropout_steps: Option<usize>,
    /// Period of the F/T dropouts (s).
    #[arg(long, default_value_t = 0.5, value_parser = positive)]
    pub ft_dropout_period: f64,
    /// Gain in (0, 1] of the measured Lambda's disturbance filter (1: the raw reading).
    #[arg(long, value_parser = fraction)]
    pub lambda_filter_gain: Option<f64>,
    /// Fraction in (0, 1] of the planner's profile the path speed may use.
    #[arg(long, value_parser = fraction)]
    pub planner_fraction: Option<f64>,
    /// Turn the safety net off.
    #[arg(long)]
    pub no_safety_net: bool,
    /// Override the weight on q - q* (see `Weights`).
    #[arg(long, value_parser = non_negative)]
    pub w_q: Option<f64>,
    /// Override the weight on q-dot - q-dot*.
    #[arg(long, value_parser = non_negative)]
    pub w_qd: Option<f64>,
    /// Override the weight on tau - tau*.
    #[arg(long, value_parser = non_negative)]
    pub w_tau: Option<f64>,
    /// Override the weight on Lambda - Lambda*.
    #[arg(long, value_parser = non_negative)]
    pub w_lambda: Option<f64>,
    /// Override the weight on tau-dot.
    #[arg(long, value_parser = non_negative)]
    pub w_u: Option<f64>,
    /// Override the weight on the tray's tilt error (with --tilt: its preference for level).
    #[arg(long, value_parser = non_negative)]
    pub w_tilt: Option<f64>,
    /// Override the weight on the path speed error.
    #[arg(long, value_parser = non_negative)]
    pub w_speed: Option<f64>,
    /// Override the terminal weight factor.
    #[arg(long, value_parser = non_negative)]
    pub w_terminal: Option<f64>,
    /// L1 penalty of the soft Lambda >= 0.
    #[arg(long, value_parser = non_negative)]
    pub slack_l1: Option<f64>,
    /// L2 penalty of the soft Lambda >= 0.
    #[arg(long, value_parser = non_negative)]
    pub slack_l2: Option<f64>,
    /// Margin of the non-sliding constraint: plan with Lambda >= this (N).
    #[arg(long, value_parser = non_negative)]
    pub lambda_margin: Option<f64>,
    /// First shooting node whose q-dot is bounded (1 = every node).
    #[arg(long, value_parser = count)]
    pub velocity_bound_first_stage: Option<usize>,
    /// Bandwidth of the position mode's joint PD loop (rad/s).
    #[arg(long, default_value_t = 15.0, value_parser = positive)]
    pub pd_bandwidth: f64,
    /// Look-ahead of the position mode's set points along the plan (control intervals).
    #[arg(long, default_value_t = 0)]
    pub pd_lookahead: usize,
    /// Position mode: bare PD + gravity compensation, without the MPC's torque fed forward.
    #[arg(long)]
    pub no_pd_feedforward: bool,
    /// Stop after this much simulated time (s).
    #[arg(long, value_parser = positive)]
    pub max_time: Option<f64>,
}

impl SimulateArgs {
    /// The controller's settings from the flags (validated by the controller).
    fn controller(&self) -> ControllerSettings {
        let d = ControllerSettings::default();
        let mut weights = Weights::default();
        for (slot, value) in [
            (&mut weights.q, self.w_q),
            (&mut weights.qd, self.w_qd),
            (&mut weights.tau, self.w_tau),
            (&mut weights.lambda, self.w_lambda),
            (&mut weights.tau_dot, self.w_u),
            (&mut weights.terminal_factor, self.w_terminal),
            (&mut weights.tilt, self.w_tilt),
            (&mut weights.path_speed, self.w_speed),
        ] {
            if let Some(v) = value {
                *slot = v;
            }
        }
        ControllerSettings {
            weights,
            lambda_slack_l1: self.slack_l1.unwrap_or(d.lambda_slack_l1),
            lambda_slack_l2: self.slack_l2.unwrap_or(d.lambda_slack_l2),
            lambda_margin: self.lambda_margin.unwrap_or(d.lambda_margin),
            velocity_bound_first_stage: self
                .velocity_bound_first_stage
                .unwrap_or(d.velocity_bound_first_stage),
            horizon: self.horizon,
            non_sliding: !self.no_nonsliding,
            parameter_mode: if self.stage_varying {
                ParameterMode::StageVarying
            } else if self.held_parameters {
                ParameterMode::HeldOverHorizon
            } else {
                ParameterMode::Auto
            },
            contact_rates: if self.printed_rates {
                ContactRates::Printed
            } else {
                ContactRates::Derived
            },
            friction_factor: self.path.friction_factor,
            formulation: match (self.formulation, self.contact_forces(), self.tilt) {
                (Some(FormulationArg::Paper), _, _) => Formulation::Paper,
                (Some(FormulationArg::Reduced), _, _) => Formulation::Reduced,
                (None, ContactForcesArg::MinimumNorm, None) => Formulation::Paper,
                (None, ContactForcesArg::NullSpace, _) | (None, _, Some(_)) => Formulation::Reduced,
            },
            orientation: match self.tilt {
                None => TrayOrientation::Level,
                Some(deg) => {
                    let mut t = TrayOrientation::tilting(deg.to_radians());
                    if let TrayOrientation::Tilting(ts) = &mut t {
                        if let Some(p) = self.planned_tilt {
                            ts.planned_tilt = Some(p.to_radians());
                        }
                        // While tilting these weights are the tilt setting's own.
                        if let Some(w) = self.w_tilt {
                            ts.preference = w;
                        }
                        if let Some(w) = self.w_speed {
                            ts.path_speed = w;
                        }
                        if let Some(f) = self.planner_fraction {
                            ts.speed_fraction = f;
                        }
                    }
                    t
                }
            },
            contact_forces: match self.contact_forces() {
                ContactForcesArg::MinimumNorm => ContactForces::MinimumNorm,
                ContactForcesArg::NullSpace => ContactForces::NullSpace,
            },
            cone_edges: if self.cone_edges == 8 {
                ConeEdges::Eight
            } else {
                ConeEdges::Four
            },
            path_mode: if self.fixed_time {
                PathMode::FixedTime
            } else {
                PathMode::Following
            },
            commanded_speed: self.path.speed,
            lambda_filter_gain: self.lambda_filter_gain.unwrap_or(d.lambda_filter_gain),
            planner_speed_fraction: self.planner_fraction.unwrap_or(d.planner_speed_fraction),
            safety: SafetySettings {
                enabled: !self.no_safety_net,
                ..d.safety
            },
            ..d
        }
    }

    /// The contact model: as given, else null-space while tilting (a tilting tray is there
    /// to use the friction the minimum-norm distribution leaves) or with more pyramid edges
    /// (only the null-space rows have them), else minimum-norm.
    fn contact_forces(&self) -> ContactForcesArg {
        self.contact_forces
            .unwrap_or(if self.tilt.is_some() || self.cone_edges != 4 {
                ContactForcesArg::NullSpace
            } else {
                ContactForcesArg::MinimumNorm
            })
    }

    fn simulation(&self) -> SimulationSettings {
        SimulationSettings {
            mode: match self.mode {
                Mode::Torque => ActuationMode::Torque,
                Mode::Position => ActuationMode::Position,
            },
            plant_mu_factor: self.plant_mu_factor,
            plant_mass_factor: self.plant_mass_factor,
            pd_bandwidth: self.pd_bandwidth,
            pd_lookahead: self.pd_lookahead,
            pd_feedforward: !self.no_pd_feedforward,
            max_time: self.max_time,
            wrench_noise: WrenchNoise {
                force_std: self.wrench_noise,
                torque_std: self.wrench_noise / 20.0,
            },
            ft_dropout: self.ft_dropout_steps.map(|steps| FtDropout {
                period: self.ft_dropout_period,
                steps,
            }),
            ..SimulationSettings::default()
        }
    }
}

/// Runs the command.
pub fn simulate(args: &SimulateArgs) -> Result<(), Box<dyn std::error::Error>> {
    let kind = &args.path.trajectory;
    let system = TraySystem::iiwa14(args.path.object()?)?;
    let Scenario {
        q_start: q0,
        nominal,
    } = Scenario::new(&system, kind)?;
    let controller = args.controller();
    if let (Some(t), Some(p)) = (args.tilt, args.planned_tilt) {
        if p > t {
            return Err(format!(
                "--planned-tilt {p} is above --tilt {t}: the envelope may assume at most the tilt the controller may use"
            )
            .into());
        }
    }
    controller.validate()?;
    let sim = args.simulation();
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
    // The backend as run (for `auto`, the rule's pick for these dimensions).
    let chosen = std::cell::Cell::new(None);
    let pick = |qp: &ocp_runtime::qp::OcpQp| {
        let s = tray_transport::controller::rti_qp_solver(qp)?;
        chosen.set(Some(s.choice()));
        Ok::<_, String>(s)
    };
    let result = match args.qp {
        Backend::Riccati => run_with(&system, &nominal, &q0, &controller, &sim, progress, |qp| {
            RiccatiIpm::new(&qp.dims, ocp_runtime::qp::IpmSettings::real_time())
        })?,
        Backend::Auto => run_with(&system, &nominal, &q0, &controller, &sim, progress, pick)?,
        Backend::DualActiveSet => run_with(
            &system,
            &nominal,
            &q0,
            &controller,
            &sim,
            progress,
            tray_transport::controller::dual_active_set_qp_solver,
        )?,
        Backend::Clarabel => run_with(&system, &nominal, &q0, &controller, &sim, progress, |qp| {
            ClarabelQp::new(&qp.dims, ClarabelSettings::default())
        })?,
    };
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let out = args
        .path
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
    let backend = match (args.qp, chosen.get()) {
        (Backend::Auto, Some(SolverChoice::RiccatiIpm)) => "Riccati IPM (the rule's choice)",
        (Backend::Auto, _) => "dual active set + Riccati IPM fallback (the rule's choice)",
        (Backend::Riccati, _) => "Riccati IPM",
        (Backend::DualActiveSet, _) => "dual active set + Riccati IPM fallback",
        (Backend::Clarabel, _) => "Clarabel",
    };
    let what = run_description(args, &controller);
    let title = format!(
        "{}, {:.2} s nominal, speed x{}, {what}",
        kind.name(),
        nominal.duration(),
        args.path.speed
    );
    let q_dot_max: [f64; 7] = system.chain().velocity_limits().into();
    let config = PlotConfig::new(title.clone(), q_dot_max, 4);
    plot_tracking(&result.rows, &config, out.join("tracking"))?;
    plot_path(&result.rows, &config, out.join("path"))?;
    plot_profile(
        &title,
        &speed_series(&result, &controller),
        out.join("speed"),
    )?;
    let max_tilt = match controller.orientation {
        TrayOrientation::Level => None,
        TrayOrientation::Tilting(t) => Some(t.max_tilt.to_degrees()),
    };
    let lean_title = format!(
        "{} x{}: the tray's tilt and the friction left",
        kind.name(),
        args.path.speed
    );
    plot_lean(&lean_title, &result.rows, max_tilt, out.join("lean"))?;
    print_summary(kind.name(), &what, backend, args, &result.summary, &result);
    println!(
        "output in {} (log.csv, summary.json, tracking, path, speed and lean figures as .png and .svg)",
        out.display()
    );
    Ok(())
}

/// "path following, torque mode, dual active set" and the like.
fn run_description(args: &SimulateArgs, c: &ControllerSettings) -> String {
    let mut parts = vec![
        match c.path_mode {
            PathMode::Following => "path following",
            PathMode::FixedTime => "fixed-time tracking",
        }
        .to_string(),
        match args.mode {
            Mode::Torque => "torque mode",
            Mode::Position => "position mode",
        }
        .to_string(),
    ];
    if !c.non_sliding {
        parts.push("baseline (no Lambda >= 0)".into());
    }
    if c.formulation == Formulation::Reduced {
        parts.push("reduced OCP".into());
    }
    if c.non_sliding && c.contact_forces == ContactForces::NullSpace {
        parts.push(format!(
            "contact forces free in the null space ({}-edge pyramids)",
            c.cone_edges.count()
        ));
    }
    if let TrayOrientation::Tilting(t) = &c.orientation {
        parts.push(format!(
            "tray tilting up to {:.0} deg (envelope planned at {})",
            t.max_tilt.to_degrees(),
            match t.planned_tilt {
                Some(p) => format!("{:.1} deg", p.to_degrees()),
                None => "the object's lean angle".into(),
            }
        ));
    }
    if !c.parameters_held() {
        parts.push("matrices per stage".into());
    }
    parts.join(", ")
}

/// `--cone-edges`: the pyramid sizes the controller has a model for.
fn pyramid_edges(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(k @ (4 | 8)) => Ok(k),
        Ok(k) => Err(format!(
            "{k} edges: the controller has models for 4 and 8 (`plan --cone-edges` plans 4-16)"
        )),
        Err(_) => Err(format!("`{s}` is not a count")),
    }
}

/// The closed loop's s-dot along s, the planner's profile, its braking envelope (beta K)
/// and the commanded speed.
fn speed_series(r: &RunResult, c: &ControllerSettings) -> Vec<ProfileSeries> {
    let p = &r.profile;
    let grid = p.grid();
    let beta = c.speed_fraction();
    let k = p.controllable_speeds();
    vec![
        ProfileSeries {
            label: "time-optimal profile (planner, the controller's constraints)".into(),
            points: grid.iter().copied().zip(p.speeds()).collect(),
            color: 7,
            dashed: false,
        },
        ProfileSeries {
            label: format!("speed cap: {beta} x the planner's braking envelope"),
            points: grid.iter().zip(&k).map(|(&s, v)| (s, beta * v.1)).collect(),
            color: 3,
            dashed: true,
        },
        ProfileSeries {
            label: format!("commanded speed x{}", c.commanded_speed),
            points: vec![(0.0, c.commanded_speed), (r.path_length, c.commanded_speed)],
            color: 2,
            dashed: true,
        },
        ProfileSeries {
            label: "closed loop".into(),
            points: r.rows.iter().map(|row| (row.s, row.s_dot)).collect(),
            color: 0,
            dashed: false,
        },
    ]
}

fn print_summary(
    name: String,
    what: &str,
    backend: &str,
    args: &SimulateArgs,
    s: &Summary,
    r: &RunResult,
) {
    let o = &s.outcome;
    let secs = |t: Option<f64>| t.map_or("-".to_string(), |t| format!("{t:.3} s"));
    let headline = if o.completed {
        format!(
            "completed in {} (planner T_min {}, ratio {}; the commanded speed capped by the planner: {})",
            secs(o.completion_time_s),
            secs(o.planner_t_min_s),
            o.planner_ratio.map_or("-".into(), |r| format!("{r:.3}")),
            secs(o.commanded_time_s),
        )
    } else {
        format!(
            "NOT completed: progress {:.1} % of the path{}{}",
            100.0 * o.progress,
            if o.progress >= 1.0 && o.aborted.is_none() {
                " (the path state reached the end, the object never came to rest at the end pose)"
            } else {
                ""
            },
            o.aborted
                .as_ref()
                .map_or(String::new(), |a| format!(", aborted: {a}"))
        )
    };
    println!("{name} x{} ({what}): {headline}", args.path.speed);
    let held = if o.object_fell_off {
        "LOST (fell off)".to_string()
    } else if s.slip_events > 0 {
        format!(
            "slid ({} slip events, {:.3} mm at most)",
            s.slip_events, s.object_displacement_max_mm
        )
    } else {
        "held (no slip event)".to_string()
    };
    println!(
        "  object: {held}; tray tilt at most {:.2} deg; plant Lambda min {:.4} N",
        s.tilt_max_deg, r.lambda_min_measured
    );
    println!(
        "  path: deviation max {:.2} mm, RMS {:.2} mm; at the end {:.2} mm from the end pose, joints at {:.4} rad/s",
        s.path_deviation_max_mm, s.path_deviation_rms_mm, o.end_position_error_mm, o.end_joint_speed
    );
    let b = &s.binding_share;
    println!(
        "  binding (share of steps): speed cap {:.0} %, Lambda {:.0} %, q-dot {:.0} %, torque {:.0} %, torque rate {:.0} %, slack {:.0} %",
        100.0 * b.speed_cap,
        100.0 * b.lambda,
        100.0 * b.velocity,
        100.0 * b.torque,
        100.0 * b.torque_rate,
        100.0 * b.slack
    );
    println!(
        "  solver: {backend}, N = {}; {} failures, {} fallbacks; step {:.0} us mean, {:.0} us p99; {:.1} QP iterations a step",
        args.horizon, o.solver_failures, o.qp_fallbacks, s.solve_time_us.mean, s.solve_time_us.p99, s.qp_iterations_mean
    );
    println!(
        "  safety net: {}{}; F/T dropouts: {}",
        o.safety_final,
        if o.safety_triggers.is_empty() {
            ", never fired".to_string()
        } else {
            format!(
                ", fired in {} steps ({})",
                o.safety_trigger_steps, o.safety_triggers
            )
        },
        o.ft_dropouts
    );
}

fn run_with<QS: QpSolver + Send + 'static, E: ocp_runtime::IntoBackendError>(
    system: &TraySystem,
    trajectory: &impl Trajectory,
    q0: &JointVector,
    controller: &ControllerSettings,
    sim: &SimulationSettings,
    progress: impl FnMut(usize, usize),
    make_qp: impl FnOnce(&ocp_runtime::qp::OcpQp) -> Result<QS, E>,
) -> Result<RunResult, tray_transport::sim::SimError> {
    run(system, trajectory, q0, controller, sim, make_qp, progress)
}

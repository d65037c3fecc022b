//! The metrics of a closed-loop run, computed from its log rows and written as JSON.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::log::{LogRow, N_JOINTS};
use super::ReportError;

/// What the summary needs besides the log: the limits and tolerances.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SummaryConfig {
    /// Joint velocity limits q-dot_max [rad/s] (symmetric bounds, from the URDF).
    pub q_dot_max: [f64; N_JOINTS],
    /// Joint torque limits tau_max \[N m\] (symmetric; infinite when not given).
    pub tau_max: [f64; N_JOINTS],
    /// Torque-rate limits \[N m/s\] (symmetric; infinite when not given).
    pub tau_dot_max: [f64; N_JOINTS],
    /// The non-sliding constraint's margin \[N\]: a step binds it when its Lambda is below
    /// margin + `lambda_tolerance`.
    pub lambda_margin: f64,
    /// See `lambda_margin`. Default 0.002 N.
    pub lambda_tolerance: f64,
    /// The commanded path speed f: a step's speed is capped when s-dot_ref < (1 - tol) f.
    pub commanded_speed: f64,
    /// A bound counts as active when the value reaches (1 - tolerance) of it (velocity,
    /// torque, torque rate, speed cap). Default 0.01.
    pub velocity_bound_tolerance: f64,
    /// A step uses the slack of the soft Lambda >= 0 constraint when its slack exceeds this.
    /// Default 1e-6.
    pub slack_tolerance: f64,
}

impl SummaryConfig {
    /// Limits `q_dot_max` [rad/s] with the default tolerances, no torque or rate limits,
    /// margin 0, commanded speed 1.
    pub fn new(q_dot_max: [f64; N_JOINTS]) -> Self {
        Self {
            q_dot_max,
            tau_max: [f64::INFINITY; N_JOINTS],
            tau_dot_max: [f64::INFINITY; N_JOINTS],
            lambda_margin: 0.0,
            lambda_tolerance: 0.002,
            commanded_speed: 1.0,
            velocity_bound_tolerance: 0.01,
            slack_tolerance: 1e-6,
        }
    }
}

/// The facts of a run that the log rows do not hold.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct RunOutcome {
    /// Whether the path's end was reached at rest.
    pub completed: bool,
    /// Time at which the path's end was reached at rest \[s\] (none if it was not).
    pub completion_time_s: Option<f64>,
    /// Progress along the path at the end of the run, s / S (0..1).
    pub progress: f64,
    /// Distance of the object from the path's end pose at the end of the run \[mm\].
    pub end_position_error_mm: f64,
    /// Largest joint speed at the end of the run \[rad/s\].
    pub end_joint_speed: f64,
    /// Whether the object fell off the tray (slid past its edge or lifted off).
    pub object_fell_off: bool,
    /// Steps whose SQP-RTI call did not end successfully (the fallback input was applied).
    pub solver_failures: usize,
    /// QP solves a backup backend took over.
    pub qp_fallbacks: usize,
    /// Steps with an F/T dropout (the plan's Lambda used).
    pub ft_dropouts: usize,
    /// The safety net's final state.
    pub safety_final: String,
    /// The safety triggers that fired during the run (comma separated, empty if none).
    pub safety_triggers: String,
    /// Steps in which a safety trigger fired.
    pub safety_trigger_steps: usize,
    /// Why the run ended early, if it did (object lost, tray upside down, diverged).
    pub aborted: Option<String>,
    /// The planner's T_min \[s\] for the controller's constraint set and contact model.
    pub planner_t_min_s: Option<f64>,
    /// The contact model of `planner_t_min_s`.
    pub planner_contact: String,
    /// completion_time_s / planner_t_min_s.
    pub planner_ratio: Option<f64>,
    /// Time the commanded speed capped by the planner would take, the integral of
    /// ds / min(f, beta s-dot_max(s)) \[s\].
    pub commanded_time_s: Option<f64>,
}

/// Share of the steps (0..1) at which each constraint family binds.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct BindingShares {
    /// Some joint at its velocity bound.
    pub velocity: f64,
    /// Some joint at its torque limit.
    pub torque: f64,
    /// Some joint at its torque-rate limit.
    pub torque_rate: f64,
    /// The non-sliding constraint: the plant's smallest Lambda at the margin.
    pub lambda: f64,
    /// The path speed capped below the commanded one (by the planner or the safety net).
    pub speed_cap: f64,
    /// The plan used the non-sliding slack.
    pub slack: f64,
}

/// Statistics of the MPC solve time over a run \[us\].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SolveTimeStats {
    /// Mean \[us\].
    pub mean: f64,
    /// Population standard deviation \[us\].
    pub std: f64,
    /// 99th percentile (nearest rank) \[us\].
    pub p99: f64,
    /// Maximum \[us\].
    pub max: f64,
}

/// The metrics of one closed-loop run, as written to `summary.json`.
///
/// Errors in the paper's units: e_p in mm, e_o in degrees. e_p is measured against the
/// reference point on the path at the controller's path coordinate s (in fixed-time
/// tracking s = f t, the paper's time-indexed error); `path_deviation_*` against the
/// closest point of the path geometry.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// What happened: completion, the object, the solver, the safety net, the planner.
    pub outcome: RunOutcome,
    /// Largest distance of the object from the path geometry \[mm\].
    pub path_deviation_max_mm: f64,
    /// RMS distance of the object from the path geometry \[mm\].
    pub path_deviation_rms_mm: f64,
    /// Largest tilt of the tray from the path's reference normal \[deg\].
    pub tilt_max_deg: f64,
    /// Share of the steps each constraint family binds.
    pub binding_share: BindingShares,
    /// Largest error of the plans' linearised joint references against the exact q*(s)
    /// \[rad\] (the s-linearisation's one-step error, over all stages).
    pub reference_linearisation_error_max_rad: f64,
    /// Number of control steps (log rows).
    pub steps: usize,
    /// Time of the last row minus time of the first \[s\].
    pub duration_s: f64,
    /// RMS of e_p over the steps \[mm\].
    pub e_p_rms_mm: f64,
    /// Maximum e_p \[mm\].
    pub e_p_max_mm: f64,
    /// RMS of e_o over the steps \[deg\].
    pub e_o_rms_deg: f64,
    /// Maximum e_o \[deg\].
    pub e_o_max_deg: f64,
    /// Smallest Lambda component over all steps (>= 0 means no sliding, (5)).
    pub lambda_min: f64,
    /// Share of steps (0..1) with at least one joint at its velocity bound.
    pub velocity_bound_active_share: f64,
    /// Total variation of Lambda per second over the run \[N/s\]: the sum over consecutive
    /// rows of the l1 norm of the Lambda step (all components), divided by the time they
    /// span. A smooth Lambda moves by its net change; chattering adds twice its amplitude
    /// per period.
    pub lambda_variation_rate: f64,
    /// The same over the steps that start with a velocity bound active \[N/s\] (0 when no
    /// bound is ever active): the chattering of Lambda while the q-dot bounds bind.
    pub lambda_variation_rate_bound_active: f64,
    /// Number of slip episodes: maximal runs of consecutive steps with slip_margin < 0.
    pub slip_events: usize,
    /// Number of steps with slip_margin < 0.
    pub slip_steps: usize,
    /// Smallest slip margin over the run \[N\].
    pub slip_margin_min: f64,
    /// Object displacement on the tray at the end of the run \[mm\].
    pub object_displacement_mm: f64,
    /// Largest object displacement on the tray during the run \[mm\].
    pub object_displacement_max_mm: f64,
    /// Largest slack of the soft non-sliding constraint.
    pub slack_max: f64,
    /// Share of steps (0..1) whose solve used slack above the tolerance.
    pub slack_active_share: f64,
    /// MPC solve time statistics \[us\].
    pub solve_time_us: SolveTimeStats,
    /// Mean QP iterations per step.
    pub qp_iterations_mean: f64,
    /// Maximum QP iterations of a step.
    pub qp_iterations_max: u32,
    /// The plant's object (what a physics engine replaying `log.csv` needs; with the
    /// perturbation factors applied). `None` when the summary was built without it.
    #[serde(default)]
    pub object: Option<ObjectSummary>,
}

/// The plant's object: a rigid cuboid resting on the tray at its four bottom corners, in
/// the tray-surface frame {T} of the URDF (`tray_surface`, z_T the tray normal), the frame
/// the log's joint positions place.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObjectSummary {
    /// Edge lengths along x_O, y_O, z_O \[m\].
    pub size_m: [f64; 3],
    /// Mass \[kg\].
    pub mass_kg: f64,
    /// Inertia about the centre of mass in {O}, row-major \[kg m^2\].
    pub inertia_kg_m2: [[f64; 3]; 3],
    /// Coulomb friction coefficient between object and tray.
    pub friction_coefficient: f64,
    /// Position of the centre of mass in {T} at the start \[m\] (the bottom face on the
    /// tray: z = half the height).
    pub position_on_tray_m: [f64; 3],
    /// Orientation of {O} in {T} at the start, a unit quaternion (w, x, y, z).
    pub orientation_on_tray_wxyz: [f64; 4],
}

impl ObjectSummary {
    /// The summary of `cuboid`.
    pub fn of(cuboid: &crate::object::Cuboid) -> Self {
        let (size, inertia, pose) = (cuboid.size(), cuboid.inertia(), cuboid.pose_on_tray());
        let q = pose.rotation.quaternion();
        Self {
            size_m: [size.x, size.y, size.z],
            mass_kg: cuboid.mass(),
            inertia_kg_m2: std::array::from_fn(|i| std::array::from_fn(|j| inertia[(i, j)])),
            friction_coefficient: cuboid.friction_coefficient(),
            position_on_tray_m: pose.translation.vector.into(),
            orientation_on_tray_wxyz: [q.w, q.i, q.j, q.k],
        }
    }
}

impl Summary {
    /// Computes the summary of a run from its log rows and outcome (allocates one sorted
    /// copy of the solve times for the percentile).
    pub fn from_rows(
        rows: &[LogRow],
        config: &SummaryConfig,
        outcome: RunOutcome,
    ) -> Result<Self, ReportError> {
        let first = rows.first().ok_or(ReportError::EmptyLog)?;
        let last = rows.last().ok_or(ReportError::EmptyLog)?;
        let n = rows.len() as f64;
        let rms =
            |f: fn(&LogRow) -> f64| (rows.iter().map(|r| f(r).powi(2)).sum::<f64>() / n).sqrt();
        let max = |f: fn(&LogRow) -> f64| rows.iter().map(f).fold(f64::NEG_INFINITY, f64::max);
        let min = |f: fn(&LogRow) -> f64| rows.iter().map(f).fold(f64::INFINITY, f64::min);

        let mut slip_events = 0;
        let mut slip_steps = 0;
        let mut sliding = false;
        for r in rows {
            let now = r.slip_margin < 0.0;
            if now {
                slip_steps += 1;
                if !sliding {
                    slip_events += 1;
                }
            }
            sliding = now;
        }

        let bound_active = |r: &LogRow| {
            r.q_dot
                .iter()
                .zip(&config.q_dot_max)
                .any(|(v, vmax)| v.abs() >= (1.0 - config.velocity_bound_tolerance) * vmax)
        };
        let share =
            |pred: &dyn Fn(&LogRow) -> bool| rows.iter().filter(|r| pred(r)).count() as f64 / n;
        let near = 1.0 - config.velocity_bound_tolerance;
        let at_limit = |v: &[f64; N_JOINTS], lim: &[f64; N_JOINTS]| {
            v.iter().zip(lim).any(|(v, l)| v.abs() >= near * l)
        };
        let binding_share = BindingShares {
            velocity: share(&bound_active),
            torque: share(&|r: &LogRow| at_limit(&r.tau, &config.tau_max)),
            torque_rate: share(&|r: &LogRow| at_limit(&r.tau_dot, &config.tau_dot_max)),
            lambda: share(&|r: &LogRow| {
                r.lambda_min() < config.lambda_margin + config.lambda_tolerance
            }),
            speed_cap: share(&|r: &LogRow| r.s_dot_ref < near * config.commanded_speed),
            slack: share(&|r: &LogRow| r.slack > config.slack_tolerance),
        };

        // Total variation of Lambda, all steps and the steps starting at an active bound.
        let (mut tv, mut tv_span, mut tv_b, mut tv_b_span) = (0.0, 0.0, 0.0, 0.0);
        for w in rows.windows(2) {
            let step: f64 = w[0]
                .lambda
                .iter()
                .zip(&w[1].lambda)
                .map(|(a, b)| (b - a).abs())
                .sum();
            let span = w[1].time - w[0].time;
            tv += step;
            tv_span += span;
            if bound_active(&w[0]) {
                tv_b += step;
                tv_b_span += span;
            }
        }
        let rate = |v: f64, span: f64| if span > 0.0 { v / span } else { 0.0 };

        let mut times: Vec<f64> = rows.iter().map(|r| r.solve_time_us).collect();
        times.sort_by(f64::total_cmp);
        let mean = times.iter().sum::<f64>() / n;
        let var = times.iter().map(|t| (t - mean).powi(2)).sum::<f64>() / n;
        let rank = ((0.99 * n).ceil() as usize).clamp(1, times.len());

        Ok(Self {
            outcome,
            path_deviation_max_mm: 1e3 * max(|r| r.path_deviation),
            path_deviation_rms_mm: 1e3 * rms(|r| r.path_deviation),
            tilt_max_deg: max(|r| r.tilt).to_degrees(),
            binding_share,
            reference_linearisation_error_max_rad: max(|r| r.reference_linearisation_error),
            steps: rows.len(),
            duration_s: last.time - first.time,
            e_p_rms_mm: 1e3 * rms(|r| r.e_p),
            e_p_max_mm: 1e3 * max(|r| r.e_p),
            e_o_rms_deg: rms(|r| r.e_o).to_degrees(),
            e_o_max_deg: max(|r| r.e_o).to_degrees(),
            lambda_min: min(LogRow::lambda_min),
            velocity_bound_active_share: share(&bound_active),
            lambda_variation_rate: rate(tv, tv_span),
            lambda_variation_rate_bound_active: rate(tv_b, tv_b_span),
            slip_events,
            slip_steps,
            slip_margin_min: min(|r| r.slip_margin),
            object_displacement_mm: 1e3 * last.object_displacement,
            object_displacement_max_mm: 1e3 * max(|r| r.object_displacement),
            slack_max: max(|r| r.slack),
            slack_active_share: share(&|r: &LogRow| r.slack > config.slack_tolerance),
            solve_time_us: SolveTimeStats {
                mean,
                std: var.sqrt(),
                p99: times[rank - 1],
                max: times[times.len() - 1],
            },
            qp_iterations_mean: rows.iter().map(|r| f64::from(r.qp_iterations)).sum::<f64>() / n,
            qp_iterations_max: rows.iter().map(|r| r.qp_iterations).max().unwrap_or(0),
            object: None,
        })
    }

    /// Writes the summary as pretty-printed JSON to `path`.
    pub fn write_json(&self, path: impl AsRef<Path>) -> Result<(), ReportError> {
        let path = path.as_ref();
        let text = serde_json::to_string_pretty(self).map_err(|error| ReportError::Json {
            path: path.to_path_buf(),
            error,
        })?;
        std::fs::write(path, text + "\n").map_err(|error| ReportError::Io {
            path: path.to_path_buf(),
            error,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 100 rows at 8 ms with hand-countable metrics.
    fn rows() -> Vec<LogRow> {
        (0..100)
            .map(|k| {
                let mut r = LogRow::zeros(4);
                r.time = 0.008 * k as f64;
                // e_p alternates 3 mm and 4 mm: RMS sqrt(12.5) mm, max 4 mm.
                r.e_p = if k % 2 == 0 { 3e-3 } else { 4e-3 };
                r.e_o = if k == 50 { 2f64.to_radians() } else { 0.0 };
                // Lambda_0 chatters by 0.01 N while the bound is active (steps 10..30).
                let chatter = if (10..30).contains(&k) && k % 2 == 1 {
                    0.01
                } else {
                    0.0
                };
                r.lambda = vec![0.5 + chatter, 0.2, 0.3, if k == 7 { -0.01 } else { 0.1 }];
                // Joint 3 at 99.5 % of its 1.5 rad/s bound in steps 10..30 (20 steps).
                r.q_dot[3] = if (10..30).contains(&k) { -1.4925 } else { 0.3 };
                // Two slip episodes: steps 40..43 and 60.
                r.slip_margin = if (40..43).contains(&k) || k == 60 {
                    -0.2
                } else {
                    0.5
                };
                r.object_displacement = if k >= 40 { 1.5e-3 } else { 0.0 };
                r.slack = if k == 41 { 0.02 } else { 0.0 };
                r.path_deviation = if k == 20 { 2e-3 } else { 1e-3 };
                r.tilt = if k == 3 { 1f64.to_radians() } else { 0.0 };
                // Solve times 1..=100 us.
                r.solve_time_us = (k + 1) as f64;
                r.qp_iterations = (k % 10) as u32;
                r
            })
            .collect()
    }

    #[test]
    fn metrics_from_rows() {
        let s = Summary::from_rows(
            &rows(),
            &SummaryConfig::new([1.5; N_JOINTS]),
            RunOutcome::default(),
        )
        .unwrap();
        assert_eq!(s.steps, 100);
        assert!((s.duration_s - 0.792).abs() < 1e-12);
        assert!((s.e_p_rms_mm - 12.5f64.sqrt()).abs() < 1e-9);
        assert!((s.e_p_max_mm - 4.0).abs() < 1e-12);
        assert!((s.e_o_rms_deg - 2.0 / 10.0).abs() < 1e-9);
        assert!((s.e_o_max_deg - 2.0).abs() < 1e-9);
        assert_eq!(s.lambda_min, -0.01);
        assert!((s.velocity_bound_active_share - 0.2).abs() < 1e-12);
        // 0.22 N (the dip at step 7) + 20 chattering steps of 0.01 N over 0.792 s; the
        // 20 steps starting at an active bound move 0.2 N in 0.16 s.
        assert!((s.lambda_variation_rate - 0.42 / 0.792).abs() < 1e-9);
        assert!((s.lambda_variation_rate_bound_active - 1.25).abs() < 1e-9);
        assert_eq!((s.slip_events, s.slip_steps), (2, 4));
        assert_eq!(s.slip_margin_min, -0.2);
        assert!((s.object_displacement_mm - 1.5).abs() < 1e-12);
        assert_eq!(s.slack_max, 0.02);
        assert!((s.slack_active_share - 0.01).abs() < 1e-12);
        let st = s.solve_time_us;
        assert!((st.mean - 50.5).abs() < 1e-12);
        assert!((st.std - (9999.0f64 / 12.0).sqrt()).abs() < 1e-9);
        assert_eq!((st.p99, st.max), (99.0, 100.0));
        assert!((s.qp_iterations_mean - 4.5).abs() < 1e-12);
        assert_eq!(s.qp_iterations_max, 9);
        // Lambda below margin + 0.002 N at step 7 only; slack at step 41; the speed cap
        // (s-dot_ref 0 < f = 1) at every step; no torque limits given.
        let b = s.binding_share;
        assert!((b.velocity - 0.2).abs() < 1e-12);
        assert!((b.lambda - 0.01).abs() < 1e-12 && (b.slack - 0.01).abs() < 1e-12);
        assert_eq!((b.torque, b.torque_rate, b.speed_cap), (0.0, 0.0, 1.0));
        assert_eq!(s.path_deviation_max_mm, 2.0);
        assert!((s.tilt_max_deg - 1.0).abs() < 1e-9);
    }

    #[test]
    fn tighter_tolerance_sees_no_bound_and_json_round_trips() {
        let mut c = SummaryConfig::new([1.5; N_JOINTS]);
        c.velocity_bound_tolerance = 0.001;
        let s = Summary::from_rows(&rows(), &c, RunOutcome::default()).unwrap();
        assert_eq!(s.velocity_bound_active_share, 0.0);
        let dir = std::env::temp_dir().join(format!("tray-summary-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("summary.json");
        s.write_json(&path).unwrap();
        let back: Summary = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        assert_eq!(back, s);
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(matches!(
            Summary::from_rows(&[], &c, RunOutcome::default()),
            Err(ReportError::EmptyLog)
        ));
    }
}

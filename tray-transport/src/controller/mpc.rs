//! The tray MPC: SQP-RTI on the `#[ocp]` model with the paper's parameters, the path
//! reference, bounds, the soft non-sliding constraint and the safety net, in either
//! formulation ([`Formulation::Paper`]: the 40-state OCP of [`super::ocp`];
//! [`Formulation::Reduced`]: the 24-state OCP of [`super::ocp_reduced`] with
//! Lambda(x) >= 0 as general constraints, with the four- or the eight-edge pyramids' rows).
//! What each formulation does its own way (its parameters, its rows, its Lambda) sits behind
//! one trait (the private `formulation` module), the solver over its generated model behind
//! another (`solver`), so the MPC below is written once for all of them.
//!
//! The path state (s, s-dot, s-ddot) is the controller's own: it is not measured but
//! integrated from the path jerk the controller applies, like the torque of eq. (9).

use nalgebra::Vector3;
use ocp_runtime::integrator::AffineErk;
use ocp_runtime::qp::{OcpQp, QpSolver};
use ocp_runtime::sqp_rti::{ConstraintRow, SoftConstraint};
use ocp_runtime::{Erk, SqpRti, SqpSettings, SqpStats, SqpStatus};

use super::formulation::{Layout, PaperOcp, ReducedOcp, StagePoint, TiltState, TrayOcp};
use super::ocp::{
    residual_rows as row, tray, LAMBDA, NX_ARM, NY, NYN, N_LAMBDA, PATH_JERK, Q, QD, TAU,
};
use super::ocp_reduced::{self, tray_reduced, tray_reduced_k8};
use super::params::ParameterBuilder;
use super::reference::PathReference;
use super::safety::{SafetyMonitors, SafetyNet, SafetyState, SafetyTriggers};
use super::settings::{
    ConeEdges, ControllerSettings, Formulation, PathMode, SettingsError, TrayOrientation,
};
use super::solver::TraySqp;
use super::system::{JointVector, SystemError, TraySystem, NQ};
use crate::robot::Workspace;

/// The generated model of the tray OCP (the paper's formulation with the path state).
pub type TrayModel = tray::Model;

/// The tray OCP's discretisation: RK4 with the Jacobian cache of [`AffineErk`]. The
/// dynamics (7) are affine in `(x, u)` for frozen parameters, so with the paper's
/// parameters held over the horizon one sensitivity integration serves all N stages (the
/// stage-varying path reference does not enter the dynamics).
pub type TrayDynamics = AffineErk<TrayModel>;

/// The generated model of the reduced tray OCP (24 states).
pub type ReducedModel = tray_reduced::Model;

/// The reduced OCP's discretisation (RK4 with the Jacobian cache; affine in `(x, u)` too).
pub type ReducedDynamics = AffineErk<ReducedModel>;

/// The generated model of the reduced tray OCP with the eight-edge pyramids' 108 contact
/// rows ([`ConeEdges::Eight`]).
pub type ReducedModelK8 = tray_reduced_k8::Model;

/// Why the MPC could not be built or could not run a step.
#[derive(Debug, thiserror::Error)]
pub enum MpcError {
    /// A controller setting is out of range.
    #[error(transparent)]
    Settings(#[from] SettingsError),
    /// The robot/object model failed.
    #[error(transparent)]
    System(#[from] SystemError),
    /// The SQP solver rejected its data or setup.
    #[error("SQP-RTI: {0}")]
    Solver(#[from] ocp_runtime::Error),
    /// The path could not be built (IK, path dynamics).
    #[error(transparent)]
    Path(#[from] crate::path::PathError),
    /// The time-optimal planner found no feasible profile along the path.
    #[error("time-optimal planner: {0}")]
    Planner(#[from] crate::planner::PlannerError),
    /// The measured joint state is not finite (the F/T part may drop out; tau, q and q-dot
    /// may not).
    #[error("measured state: entry {index} ({what}) is {value}, not a finite number")]
    Measurement {
        /// Index in the extended state (tau 0..7, q 7..14, q-dot 14..21).
        index: usize,
        /// Which block.
        what: &'static str,
        /// The value.
        value: f64,
    },
}

/// What one MPC step gives the plant and the log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MpcStep {
    /// u_0 = tau-dot to apply over the next interval (N m/s).
    pub tau_dot: JointVector,
    /// How the SQP-RTI call ended.
    pub status: SqpStatus,
    /// Wall time of prepare + feedback (s).
    pub solve_time: f64,
    /// QP iterations.
    pub qp_iterations: usize,
    /// Largest slack of the soft Lambda >= 0 rows in this solve (N).
    pub slack: f64,
    /// The path state (s, s-dot, s-ddot) at the start of the step.
    pub path: [f64; 3],
    /// The path speed the step tracked at its first stage (s-dot_ref).
    pub speed_ref: f64,
    /// The safety net's state after the step.
    pub safety: SafetyState,
    /// The safety triggers that fired in this step.
    pub triggers: SafetyTriggers,
    /// Whether the measured Lambda was not finite (an F/T dropout) and the plan's
    /// prediction was used instead.
    pub ft_dropout: bool,
    /// Distance of the object from its reference point on the path at the step's start (m).
    pub tracking_error: f64,
    /// Angle of the tray normal from the reference's at the step's start (rad).
    pub tilt: f64,
    /// How far the linearised joint reference q*(s-bar) + q'(s-bar) (s - s-bar) is from the
    /// exact q*(s) at the new plan's s, largest over the stages and joints (rad).
    pub reference_linearisation_error: f64,
}

/// The SQP-RTI solver over the generated `model`: RK4 over the control interval with
/// `settings.integrator_steps` steps and the affine map's Jacobian cache, the soft rows
/// `soft`, the QP backend of `make_qp`.
fn sqp_over<M, QS, E>(
    model: M,
    settings: &ControllerSettings,
    soft: &[SoftConstraint],
    make_qp: impl FnOnce(&OcpQp) -> Result<QS, E>,
) -> Result<Box<dyn TraySqp<QS>>, MpcError>
where
    M: ocp_runtime::OcpModel + 'static,
    QS: QpSolver + 'static,
    E: ocp_runtime::IntoBackendError,
    SqpRti<M, AffineErk<M>, QS>: Send,
{
    let erk = AffineErk::new(Erk::rk4(settings.dt, settings.integrator_steps)?);
    let n = settings.horizon;
    let sqp = SqpRti::new(model, erk, n, soft, SqpSettings::default(), make_qp)?;
    Ok(Box::new(sqp))
}

/// How far the path state may run past the path's end S: as far as a horizon goes at the
/// largest path speed, so that no plan has to stop the path state before S.
///
/// Beyond S the path is at rest at its end pose (the joint path and its dynamics are
/// clamped there with zero derivatives; the speed reference and the planner's envelope
/// are 0). Every shipped path, and every CSV path, comes to rest at S with zero path
/// derivatives (rest-to-rest time laws, a clamped spline), so the path state may cross S
/// at speed and the arm still stops exactly as the time-scaled path does, which is what
/// the planner's T_min assumes. A bound s <= S instead made every plan brake the path
/// state itself to rest before S: the last 0.2 of the lemniscate's path cost 0.085 s more
/// than the reference, for a stop the arm did not need.
fn run_out(settings: &ControllerSettings) -> f64 {
    settings.max_path_speed * settings.horizon as f64 * settings.dt
}

/// Which bounds the path state gets.
#[derive(Debug, Clone, Copy, PartialEq)]
enum PathBounds {
    /// Path following: s <= S + run-out, 0 <= s-dot <= max, the path jerk free.
    Following {
        /// The upper bound of s: S plus the run-out.
        end: f64,
    },
    /// Fixed-time tracking: no path-state bounds (the path jerk is held at 0 by its weight,
    /// [`PINNED_JERK_WEIGHT`]).
    Pinned,
    /// Fixed-time tracking released by the safety net: 0 <= s-dot <= max, the jerk free.
    Released,
}

/// The state and input bounds of the tray OCP (one formulation's layout).
struct Bounds {
    lb: Vec<f64>,
    ub: Vec<f64>,
    /// The same with q-dot free, for the nodes before `velocity_bound_first_stage`.
    lb_free: Vec<f64>,
    ub_free: Vec<f64>,
    u_lo: Vec<f64>,
    u_hi: Vec<f64>,
}

impl Bounds {
    /// q and tau from the URDF, q-dot at `velocity_limit_fraction` of it, Lambda >= margin
    /// (paper's formulation, when non-sliding), tau-dot from `torque_rate_time`, and the
    /// path state's bounds.
    fn new(
        system: &TraySystem,
        settings: &ControllerSettings,
        layout: Layout,
        path_bounds: PathBounds,
    ) -> Self {
        let nx = layout.nx;
        let chain = system.chain();
        let (mut lb, mut ub) = (vec![f64::NEG_INFINITY; nx], vec![f64::INFINITY; nx]);
        let (lo, hi) = (chain.position_lower_limits(), chain.position_upper_limits());
        let (vel, eff) = (chain.velocity_limits(), chain.effort_limits());
        for i in 0..NQ {
            lb[TAU + i] = -eff[i];
            ub[TAU + i] = eff[i];
            lb[Q + i] = lo[i];
            ub[Q + i] = hi[i];
            lb[QD + i] = -vel[i] * settings.velocity_limit_fraction;
            ub[QD + i] = vel[i] * settings.velocity_limit_fraction;
        }
        let lambda_lower = if settings.non_sliding {
            settings.lambda_margin
        } else {
            f64::NEG_INFINITY
        };
        if settings.formulation == Formulation::Paper {
            for v in &mut lb[LAMBDA..LAMBDA + N_LAMBDA] {
                *v = lambda_lower;
            }
        }
        let path = layout.path;
        let max = settings.max_path_speed;
        let mut u_hi = vec![0.0; layout.nu];
        for i in 0..NQ {
            u_hi[i] = eff[i] / settings.torque_rate_time;
        }
        match path_bounds {
            PathBounds::Following { end } => {
                ub[path] = end;
                lb[path + 1] = 0.0;
                ub[path + 1] = max;
                u_hi[PATH_JERK] = f64::INFINITY;
            }
            PathBounds::Pinned => u_hi[PATH_JERK] = f64::INFINITY,
            PathBounds::Released => {
                lb[path + 1] = 0.0;
                ub[path + 1] = max;
                u_hi[PATH_JERK] = f64::INFINITY;
            }
        }
        let (mut lb_free, mut ub_free) = (lb.clone(), ub.clone());
        for i in 0..NQ {
            lb_free[QD + i] = f64::NEG_INFINITY;
            ub_free[QD + i] = f64::INFINITY;
        }
        let u_lo = u_hi.iter().map(|v| -v).collect();
        Self {
            lb,
            ub,
            lb_free,
            ub_free,
            u_lo,
            u_hi,
        }
    }

    /// Sets them on `sqp`, horizon `n` (q-dot free before `velocity_bound_first_stage`).
    fn apply<Q: QpSolver>(
        &self,
        sqp: &mut dyn TraySqp<Q>,
        first_bounded: usize,
    ) -> Result<(), MpcError> {
        sqp.set_state_bounds_all(&self.lb, &self.ub)?;
        for k in 1..first_bounded {
            sqp.set_state_bounds(k, &self.lb_free, &self.ub_free)?;
        }
        sqp.set_input_bounds_all(&self.u_lo, &self.u_hi)?;
        Ok(())
    }
}

/// Path grid points per control interval: the path (IK, path dynamics) and the planner run
/// on a grid of dt / 4 of nominal time (2 ms at the paper's 8 ms). The planner's
/// constraints hold at the grid points, so a coarse grid is conservative where the path
/// turns sharply (with the physical limits, the shipped zigzag's T_min is 2.45 s on 8 ms,
/// 2.35 s on 2 ms, 2.33 s on 1 ms; the rectangle's 3.88, 3.84, 3.84 s).
pub const PATH_GRID_REFINEMENT: usize = 4;

/// The weight on the path jerk while the path coordinate is pinned to s = f t: it keeps
/// the plan's jerk at zero to rounding (the tracking costs' pull on s through a jerk j is
/// about 1e-4 j^2 over the horizon, against 1e4 j^2), where a zero-width input bound would
/// make the interior-point QP degenerate.
pub const PINNED_JERK_WEIGHT: f64 = 1e4;

/// The diagonal cost weights of the stage and terminal residuals.
struct StageWeights {
    stage: [f64; NY],
    terminal: [f64; NYN],
}

impl StageWeights {
    fn new(settings: &ControllerSettings) -> Self {
        let w = &settings.weights;
        let mut wd = [0.0; NY];
        for i in 0..NQ {
            wd[row::TAU + i] = w.tau;
            wd[row::Q + i] = w.q;
            wd[row::QD + i] = w.qd;
            wd[row::TAU_DOT + i] = w.tau_dot;
        }
        for i in 0..N_LAMBDA {
            wd[row::LAMBDA + i] = w.lambda;
        }
        let (tilt, path_speed) = match &settings.orientation {
            TrayOrientation::Level => (w.tilt, w.path_speed),
            TrayOrientation::Tilting(t) => (t.preference, t.path_speed),
        };
        wd[row::TILT] = tilt;
        wd[row::TILT + 1] = tilt;
        wd[row::SPEED] = path_speed;
        wd[row::SPEED + 1] = w.path_acceleration;
        wd[row::PATH_JERK] = w.path_jerk;
        let mut wn = [0.0; NYN];
        wn[..row::TAU_DOT].copy_from_slice(&wd[..row::TAU_DOT]);
        wn[row::TILT_TERMINAL..row::TILT_TERMINAL + 4]
            .copy_from_slice(&wd[row::TILT..row::TILT + 4]);
        for v in wn.iter_mut() {
            *v *= w.terminal_factor;
        }
        Self {
            stage: wd,
            terminal: wn,
        }
    }

    /// Sets them on `sqp`, the path jerk's at [`PINNED_JERK_WEIGHT`] when `pinned`.
    fn apply<Q: QpSolver>(&self, sqp: &mut dyn TraySqp<Q>, pinned: bool) -> Result<(), MpcError> {
        let mut wd = self.stage;
        if pinned {
            wd[row::PATH_JERK] = PINNED_JERK_WEIGHT;
        }
        sqp.set_weight_diag_all(&wd)?;
        sqp.set_terminal_weight_diag(&self.terminal)?;
        Ok(())
    }
}

/// The model-predictive non-sliding manipulation controller of section II.B, following a
/// path with time scaling (or, in [`PathMode::FixedTime`], the paper's fixed-time
/// tracking).
///
/// Construction allocates the solver (plan, QP, workspaces) and the per-stage parameter
/// and plan buffers, nothing else; [`Self::step`] allocates nothing itself (the QP backend
/// aside: the Riccati IPM and the dual active set do not allocate, Clarabel does). Both
/// formulations take and give the paper's extended state (tau, q, q-dot, Lambda): the
/// reduced one reads the measured Lambda of `x0` as its offset-free feedback and reports
/// the predicted Lambda(x_k).
pub struct TrayMpc<QS: QpSolver> {
    sqp: Box<dyn TraySqp<QS>>,
    settings: ControllerSettings,
    layout: Layout,
    system: TraySystem,
    params: ParameterBuilder,
    reference: PathReference,
    ws: Workspace<NQ>,
    /// Parameters of every stage 0..=N (NP of the formulation each, stage-major).
    p: Vec<f64>,
    /// The reduced formulation's offset d of the latest step (zero for the paper's).
    lambda_offset: [f64; N_LAMBDA],
    /// The filtered disturbance d = measured Lambda - the model's Lambda of the measured
    /// arm state.
    disturbance: [f64; N_LAMBDA],
    /// Whether `disturbance` holds a measurement yet.
    disturbance_known: bool,
    /// The plan as extended states (x_k, Lambda), stages 0..=N, both formulations.
    plan: Vec<[f64; NX_ARM]>,
    /// The formulation's own work: its parameters, rows and Lambda.
    ocp: Box<dyn TrayOcp>,
    /// The initial state of the latest step (NX of the formulation).
    x0: Vec<f64>,
    /// The linearisation points s-bar of the stages (N + 1).
    s_bar: Vec<f64>,
    /// The controller's path state (s, s-dot, s-ddot) now.
    path_state: [f64; 3],
    /// Whether the next prepare shifts the plan (false right after `initialize`).
    shifts: bool,
    /// Whether the path coordinate is pinned to s = f t (fixed-time mode, net nominal).
    pinned: bool,
    /// The bounds of construction and, in fixed-time tracking, the bounds once the safety
    /// net releases the path coordinate (built at construction so that switching between
    /// them allocates nothing).
    bounds: Box<Bounds>,
    released: Option<Box<Bounds>>,
    /// Scratch upper state bounds of one stage (NX), for the path-speed envelope.
    ub_stage: Vec<f64>,
    /// The cost weights, with the path jerk free and pinned.
    weights: Box<StageWeights>,
    safety: SafetyNet,
    /// Soft-row positions of the Lambda rows per stage: `lambda_soft[k]` = how many of
    /// stage k's soft rows (its first ones) are Lambda rows.
    lambda_soft: Vec<usize>,
}

impl<QS: QpSolver + Send + 'static> TrayMpc<QS> {
    /// The MPC for `system` (the controller's model of robot and object) along `reference`,
    /// in the formulation `settings.formulation`, with `make_qp` building the QP backend
    /// for the solver's QP.
    ///
    /// Sets the weights, the bounds (q, tau from the URDF, q-dot from node
    /// `settings.velocity_bound_first_stage` on, tau-dot from `settings.torque_rate_time`,
    /// Lambda >= `settings.lambda_margin` soft when `settings.non_sliding`: state bounds on
    /// stages 1..N in the paper's formulation, general rows Lambda(x_{k+1}) >= margin on
    /// stages 0..N-1 in the reduced one, i.e. the same stages; in path following
    /// 0 <= s-dot <= `max_path_speed` and s <= S + a run-out of one horizon at
    /// `max_path_speed` (beyond S the path is at rest at its end pose, so the path state may
    /// cross S at speed), soft with the path penalties; in fixed-time tracking the path jerk
    /// is pinned to 0).
    pub fn new<E: ocp_runtime::IntoBackendError>(
        system: TraySystem,
        params: ParameterBuilder,
        reference: PathReference,
        settings: ControllerSettings,
        make_qp: impl FnOnce(&OcpQp) -> Result<QS, E>,
    ) -> Result<Self, MpcError> {
        settings.validate()?;
        let n = settings.horizon;
        let (dt, erk_steps) = (settings.dt, settings.integrator_steps);
        let lambda_lower = if settings.non_sliding {
            settings.lambda_margin
        } else {
            f64::NEG_INFINITY
        };
        // The formulation, and the reduced one's general rows: their bounds and where the
        // tilt limit's rows start.
        let (ocp, general_rows): (Box<dyn TrayOcp>, _) = match settings.formulation {
            Formulation::Paper => (Box::new(PaperOcp), None),
            Formulation::Reduced => {
                let contact_rows = ocp_reduced::ContactRowMap::new(
                    settings.contact_forces,
                    settings.cone_edges,
                    params.contacts(),
                    lambda_lower,
                )
                .map_err(crate::planner::PlannerError::from)?;
                let rows = contact_rows.layout();
                let (nc, nh) = (rows.nc, rows.nh);
                let upper = vec![f64::INFINITY; nh];
                let mut lower = vec![f64::NEG_INFINITY; nh];
                lower[..nc].copy_from_slice(contact_rows.lower());
                let tilt = match &settings.orientation {
                    TrayOrientation::Level => None,
                    TrayOrientation::Tilting(t) => {
                        let mut lean = lower.clone();
                        lower[nc..].fill(ocp_reduced::TiltLimit::new(t.max_tilt).lower());
                        let alpha = params.contacts().lean_angle().min(t.max_tilt);
                        lean[nc..].fill(ocp_reduced::TiltLimit::new(alpha).lower());
                        // Every stage's rows are written from its parameters before a solve.
                        let level =
                            ocp_reduced::TiltRows::new(&[0.0, 0.0, 1.0], &[[0.0; 7]; 3], &[0.0; 7]);
                        Some(TiltState {
                            rows: vec![level; n + 1],
                            bounds: [lower.clone(), lean],
                            upper: upper.clone(),
                            lean_limited: false,
                        })
                    }
                };
                let ocp: Box<dyn TrayOcp> = match settings.cone_edges {
                    ConeEdges::Four => Box::new(ReducedOcp::new(
                        tray_reduced::Model,
                        dt,
                        erk_steps,
                        contact_rows,
                        tilt,
                    )?),
                    ConeEdges::Eight => Box::new(ReducedOcp::new(
                        tray_reduced_k8::Model,
                        dt,
                        erk_steps,
                        contact_rows,
                        tilt,
                    )?),
                };
                (ocp, Some((lower, upper, nc)))
            }
        };
        let layout = ocp.layout();
        let (nx, path) = (layout.nx, layout.path);
        let following = settings.path_mode == PathMode::Following;
        let path_bounds = if following {
            PathBounds::Following {
                end: reference.length() + run_out(&settings),
            }
        } else {
            PathBounds::Pinned
        };
        let b = Bounds::new(&system, &settings, layout, path_bounds);
        // Soft rows: the non-sliding constraint's (the Lambda states of the paper's OCP, the
        // used contact rows of the reduced one), the tilt limit's after them on every stage,
        // the path state's.
        let mut soft = Vec::new();
        if settings.non_sliding {
            for i in 0..ocp.contact_rows() {
                soft.push(SoftConstraint::new(
                    ocp.contact_row(i),
                    settings.lambda_slack_l1,
                    settings.lambda_slack_l2,
                ));
            }
        }
        if let (TrayOrientation::Tilting(t), Some((_, _, nc))) =
            (&settings.orientation, &general_rows)
        {
            for j in 0..ocp_reduced::NT {
                soft.push(SoftConstraint::new(
                    ConstraintRow::Path(nc + j),
                    t.slack_l1,
                    t.slack_l2,
                ));
            }
        }
        for i in [path, path + 1] {
            soft.push(SoftConstraint::new(
                ConstraintRow::State(i),
                settings.path_slack_l1,
                settings.path_slack_l2,
            ));
        }
        let lambda_soft: Vec<usize> = (0..=n)
            .map(|k| {
                if settings.non_sliding && ocp.has_contact_rows(k, n) {
                    ocp.contact_rows()
                } else {
                    0
                }
            })
            .collect();
        let weights = StageWeights::new(&settings);
        let mut sqp = match (settings.formulation, settings.cone_edges) {
            (Formulation::Paper, _) => sqp_over(tray::Model, &settings, &soft, make_qp)?,
            (Formulation::Reduced, ConeEdges::Four) => {
                sqp_over(tray_reduced::Model, &settings, &soft, make_qp)?
            }
            (Formulation::Reduced, ConeEdges::Eight) => {
                sqp_over(tray_reduced_k8::Model, &settings, &soft, make_qp)?
            }
        };
        if let Some((lower, upper, _)) = &general_rows {
            sqp.set_path_bounds_all(lower, upper)?;
        }
        weights.apply(sqp.as_mut(), !following)?;
        b.apply(sqp.as_mut(), settings.velocity_bound_first_stage)?;
        let ws = system.workspace();
        let released = (!following).then(|| {
            Box::new(Bounds::new(
                &system,
                &settings,
                layout,
                PathBounds::Released,
            ))
        });
        let weights = Box::new(weights);
        Ok(Self {
            sqp,
            layout,
            system,
            params,
            reference,
            ws,
            p: vec![0.0; (n + 1) * layout.np],
            lambda_offset: [0.0; N_LAMBDA],
            disturbance: [0.0; N_LAMBDA],
            disturbance_known: false,
            plan: vec![[0.0; NX_ARM]; n + 1],
            ocp,
            x0: vec![0.0; nx],
            s_bar: vec![0.0; n + 1],
            path_state: [0.0; 3],
            shifts: false,
            pinned: !following,
            ub_stage: b.ub.clone(),
            bounds: Box::new(b),
            weights,
            released,
            safety: SafetyNet::new(settings.safety),
            lambda_soft,
            settings,
        })
    }

    /// The MPC along the path of `nominal` (a desired trajectory at its nominal timing: its
    /// time is the path coordinate) from the configuration `q_start`, with everything
    /// built for `settings`: the controller's parameter builder, the path on the control
    /// grid (IK, path dynamics, geometry) and the reference with the planner's speed cap.
    /// Allocates all of it (the IK and one rigid-body evaluation per grid point, the
    /// planner's LPs); call once before the loop.
    pub fn along<E: ocp_runtime::IntoBackendError>(
        system: &TraySystem,
        nominal: &impl crate::trajectory::Trajectory,
        q_start: &JointVector,
        settings: ControllerSettings,
        make_qp: impl FnOnce(&OcpQp) -> Result<QS, E>,
    ) -> Result<Self, MpcError> {
        settings.validate()?;
        let params = ParameterBuilder::new(system, &settings)?;
        let path = crate::path::TrayPath::new(
            system,
            nominal,
            q_start,
            settings.dt / PATH_GRID_REFINEMENT as f64,
            params.damping(),
        )?;
        let reference = PathReference::new(system, path, &params, &settings)?;
        Self::new(system.clone(), params, reference, settings, make_qp)
    }

    /// The settings.
    pub fn settings(&self) -> &ControllerSettings {
        &self.settings
    }

    /// The formulation this MPC solves.
    pub fn formulation(&self) -> Formulation {
        self.settings.formulation
    }

    /// The controller's contact model and parameter builder.
    pub fn parameters(&self) -> &ParameterBuilder {
        &self.params
    }

    /// The path reference.
    pub fn reference(&self) -> &PathReference {
        &self.reference
    }

    /// The safety net.
    pub fn safety(&self) -> &SafetyNet {
        &self.safety
    }

    /// The controller's path state (s, s-dot, s-ddot) now (after the latest step).
    pub fn path_state(&self) -> [f64; 3] {
        self.path_state
    }

    /// Changes the commanded speed factor f (finite, positive) from the next step on.
    pub fn set_commanded_speed(&mut self, speed: f64) -> Result<(), MpcError> {
        if !(speed.is_finite() && speed > 0.0) {
            return Err(SettingsError {
                name: "commanded_speed",
                value: speed,
                reason: "must be finite and positive",
            }
            .into());
        }
        self.settings.commanded_speed = speed;
        Ok(())
    }

    /// QP solves a backup backend took over so far (see `ocp_runtime::qp::Fallback`).
    pub fn qp_fallbacks(&self) -> usize {
        self.sqp.qp_solver().fallback_solves()
    }

    /// Timing and statistics of the latest step (prepare, feedback, QP, slack).
    pub fn stats(&self) -> &SqpStats {
        self.sqp.stats()
    }

    /// The QP of the latest linearisation (in step variables).
    pub fn qp(&self) -> &OcpQp {
        self.sqp.qp()
    }

    /// The reduced formulation's offset-free feedback of the latest step, the filtered
    /// d = Lambda_measured - Lambda(x_0) (N); zero in the paper's formulation (whose
    /// initial Lambda carries the same d).
    pub fn lambda_offset(&self) -> &[f64; N_LAMBDA] {
        &self.lambda_offset
    }

    /// Predicted extended state (tau, q, q-dot, Lambda) at stage `k` (`0..=N`, clamped) of
    /// the latest plan, 37 entries in both formulations (the reduced one's Lambda is
    /// Lambda(x_k) with stage k's parameters and the offset).
    pub fn predicted_state(&self, k: usize) -> &[f64; NX_ARM] {
        &self.plan[k.min(self.settings.horizon)]
    }

    /// Predicted path state (s, s-dot, s-ddot) at stage `k` (`0..=N`, clamped).
    pub fn predicted_path(&self, k: usize) -> [f64; 3] {
        let k = k.min(self.settings.horizon);
        let path = self.layout.path;
        let x = self.sqp.state_plan(k);
        [x[path], x[path + 1], x[path + 2]]
    }

    /// The linearisation points s-bar of the latest step's stages.
    pub fn linearisation_points(&self) -> &[f64] {
        &self.s_bar
    }

    /// Initialises the plan at the measured extended state `x0` with the path state at
    /// `s0`: at rest on the path (s-dot = 0) in path following, at s-dot = f in fixed-time
    /// tracking. Stage k's guess is the reference at s0 + k dt s-dot, u = 0. Resets the
    /// safety net.
    pub fn initialize(&mut self, x0: &[f64; NX_ARM], s0: f64) -> Result<(), MpcError> {
        let n = self.settings.horizon;
        let dt = self.settings.dt;
        let sd = match self.settings.path_mode {
            PathMode::Following => 0.0,
            PathMode::FixedTime => self.settings.commanded_speed,
        };
        self.path_state = [s0, sd, 0.0];
        self.safety = SafetyNet::new(self.settings.safety);
        let fixed_time = self.settings.path_mode == PathMode::FixedTime;
        if fixed_time && !self.pinned {
            let first = self.settings.velocity_bound_first_stage;
            self.bounds.apply(self.sqp.as_mut(), first)?;
            self.weights.apply(self.sqp.as_mut(), true)?;
        }
        self.pinned = fixed_time;
        self.disturbance = [0.0; N_LAMBDA];
        self.disturbance_known = false;
        let layout = self.layout;
        let nu = layout.nu;
        let mut x = vec![0.0; layout.nx];
        for k in 0..=n {
            let s = s0 + k as f64 * dt * sd;
            let arm = if k == 0 {
                *x0
            } else {
                self.reference.arm_state(s, sd, 0.0)
            };
            self.write_state(&arm, [s, sd, 0.0], &mut x);
            if k == 0 {
                self.sqp.initialize(&x, &vec![0.0; nu])?;
            } else {
                self.sqp.set_state_guess(k, &x)?;
            }
            self.plan[k] = arm;
            self.s_bar[k] = s;
        }
        self.shifts = false;
        Ok(())
    }

    /// Writes the formulation's state from an extended arm state and a path state.
    fn write_state(&self, arm: &[f64; NX_ARM], path: [f64; 3], x: &mut [f64]) {
        let p = self.layout.path;
        x[..p].copy_from_slice(&arm[..p]);
        x[p..p + 3].copy_from_slice(&path);
    }

    /// Writes the formulation's parameters at `(q, q-dot)` into stage `k`'s slot of `self.p`
    /// (the reduced one's offset from `self.lambda_offset`); returns the system's state.
    fn fill_stage(
        &mut self,
        k: usize,
        q: &JointVector,
        qd: &JointVector,
    ) -> Result<super::system::SystemState, MpcError> {
        let st = self.system.evaluate(&mut self.ws, q, qd)?;
        let np = self.layout.np;
        let pk = &mut self.p[k * np..(k + 1) * np];
        let at = StagePoint { state: &st, q, qd };
        self.ocp
            .fill_stage(&self.params, at, &self.lambda_offset, k, pk);
        Ok(st)
    }

    /// The path speed to track at `s`: the commanded speed times the safety factor, capped
    /// by the planner (the commanded speed itself while s is pinned to time).
    fn speed_ref(&self, s: f64) -> f64 {
        if self.pinned {
            return self.settings.commanded_speed;
        }
        (self.settings.commanded_speed * self.safety.speed_factor())
            .min(self.reference.speed_limit(s))
    }

    /// While tilting, stage `k`'s tilt reference t* (see [`PathReference::tilt_reference`]),
    /// the lean of the motion at its s-bar, clipped to the tilt limit: s-dot is the speed
    /// reference `speed`, capped by the previous plan's path speed at the stage, and
    /// s-ddot = s-dot d s-dot_ref / ds, by a central difference of the speed reference over
    /// half a control interval of path. (The MPC's own s-ddot, a decision variable, would
    /// make the preference a brake on the path acceleration while the tilt catches up.)
    /// `None` on a level tray.
    fn tilt_reference(&self, k: usize, speed: f64) -> Option<[f64; 2]> {
        let TrayOrientation::Tilting(t) = &self.settings.orientation else {
            return None;
        };
        let h = 0.5 * self.settings.dt * speed.max(1e-3);
        let (s, len) = (self.s_bar[k], self.reference.length());
        let (lo, hi) = ((s - h).max(0.0), (s + h).min(len));
        let slope = if hi > lo {
            (self.speed_ref(hi) - self.speed_ref(lo)) / (hi - lo)
        } else {
            0.0
        };
        // The reference motion at no more than the planned path speed (the previous plan's,
        // shifted, at this stage): where the path state runs below the reference, the
        // reference's own lean asks for an acceleration the motion does not have, and the
        // tray leans with nothing to hold the object there (14 deg at s-dot 0.2 on the
        // zigzag at x4, which overshot its first corner). Never more than the reference's
        // lean, so it cannot feed back into more acceleration.
        let sd = if self.shifts {
            let from = (k + 1).min(self.settings.horizon);
            self.predicted_path(from)[1].clamp(0.0, speed)
        } else {
            speed
        };
        let max_norm = -ocp_reduced::TiltLimit::new(t.max_tilt).lower();
        Some(
            self.reference
                .tilt_reference(s, sd, sd * slope, t.alignment, max_norm),
        )
    }

    /// Bounds the path speed of stages 1..=N by the planner's braking envelope at their
    /// linearisation points, s-dot_k <= beta K(s-bar_k) (soft, with the path penalties;
    /// the reference's own cap, `planner_speed_fraction` of the profile):
    /// the path state may not run ahead of what the constraints let the arm stop from,
    /// which a horizon shorter than the braking distance does not see. Nothing while s is
    /// pinned to time. Allocation-free.
    ///
    /// The envelope is read at most at the planner's last grid point before S: it is 0 at S,
    /// and a plan that arrived at S would otherwise, shifted, forbid any speed at the stage
    /// before, so that the next plan stops short and the one after arrives again; with a
    /// short horizon (N = 5) that cycle held the path state 4 ms of path time before the
    /// end for ever. The end itself is the reference speed, which goes to 0 at S (the path
    /// state may run on past S, where the path is at rest; see [`run_out`]).
    fn bound_path_speed(&mut self) -> Result<(), MpcError> {
        if self.pinned {
            return Ok(());
        }
        let b = match (&self.released, self.settings.path_mode) {
            (Some(r), PathMode::FixedTime) => r,
            _ => &self.bounds,
        };
        let (n, first, sd) = (
            self.settings.horizon,
            self.settings.velocity_bound_first_stage,
            self.layout.path + 1,
        );
        for k in 1..=n {
            let (lb, ub) = if k < first {
                (&b.lb_free, &b.ub_free)
            } else {
                (&b.lb, &b.ub)
            };
            self.ub_stage.copy_from_slice(ub);
            let at = self.s_bar[k].min(self.reference.last_grid_point());
            self.ub_stage[sd] = ub[sd].min(self.reference.speed_limit(at));
            self.sqp.set_state_bounds(k, lb, &self.ub_stage)?;
        }
        Ok(())
    }

    /// While the safety net acts (not nominal), a tilting tray's limit is the object's lean
    /// angle alpha = min(atan mu, tipping angle), at which it stays in place at rest: the net
    /// slows the path down, and a tray tilted past alpha at low speed holds the object only
    /// by accelerating, which drove a tall object's arm off the path until it fell. Back to
    /// `max_tilt` when the net returns to nominal. Nothing on a level tray. Allocation-free.
    fn limit_tilt_while_the_net_acts(&mut self) -> Result<(), MpcError> {
        let acting = self.safety.state() != SafetyState::Nominal;
        let Some(t) = self.ocp.tilt() else {
            return Ok(());
        };
        if t.lean_limited != acting {
            t.lean_limited = acting;
            self.sqp
                .set_path_bounds_all(&t.bounds[usize::from(acting)], &t.upper)?;
        }
        Ok(())
    }

    /// Releases the path coordinate from the clock (fixed-time mode after a safety
    /// trigger): the path jerk becomes free and 0 <= s-dot <= max is enforced.
    fn unpin(&mut self) -> Result<(), MpcError> {
        if let Some(b) = &self.released {
            let first = self.settings.velocity_bound_first_stage;
            b.apply(self.sqp.as_mut(), first)?;
        }
        self.weights.apply(self.sqp.as_mut(), false)?;
        self.pinned = false;
        Ok(())
    }

    /// One control step with the measured extended state `x0` (tau, q, q-dot, Lambda):
    /// parameters, the path reference of every stage, SQP-RTI prepare + feedback, the
    /// safety net, and the path state advanced by the applied path jerk.
    ///
    /// The initial Lambda is the model's Lambda of the measured (tau, q, q-dot) plus the
    /// disturbance d = measured - model, low-pass filtered with `lambda_filter_gain` (an
    /// offset-free disturbance observer: the model follows the fast motion, the filter
    /// averages the sensor noise out of the slow model error). A non-finite Lambda (an F/T
    /// dropout) keeps the previous d and is reported; a non-finite tau, q or q-dot is an
    /// error. The reduced formulation uses
    /// (tau, q, q-dot) of `x0` as its initial state and its Lambda for the offset
    /// d = Lambda_measured - Lambda(x_0). Allocation-free itself.
    pub fn step(&mut self, x0: &[f64; NX_ARM]) -> Result<MpcStep, MpcError> {
        let n = self.settings.horizon;
        let dt = self.settings.dt;
        let layout = self.layout;
        let np = layout.np;
        for (index, &value) in x0[..LAMBDA].iter().enumerate() {
            if !value.is_finite() {
                let what = ["tau", "q", "q-dot"][index / NQ];
                return Err(MpcError::Measurement { index, what, value });
            }
        }
        let mut xm = *x0;
        let ft_dropout = !xm[LAMBDA..].iter().all(|v| v.is_finite());
        let q = JointVector::from_column_slice(&xm[Q..Q + NQ]);
        let qd = JointVector::from_column_slice(&xm[QD..QD + NQ]);
        self.lambda_offset = [0.0; N_LAMBDA];
        let st = self.fill_stage(0, &q, &qd)?;
        let pose = st.frame.placement;
        // The model's Lambda at the measured (tau, q, q-dot) and the disturbance
        // d = measured - model, filtered; the initial Lambda is the model's plus d.
        let model = self.ocp.model_lambda(&self.params, &st, &xm, &self.p[..np]);
        if !ft_dropout {
            let gain = if self.disturbance_known {
                self.settings.lambda_filter_gain
            } else {
                1.0
            };
            for (j, d) in self.disturbance.iter_mut().enumerate() {
                *d += gain * (xm[LAMBDA + j] - model[j] - *d);
            }
            self.disturbance_known = true;
        }
        for j in 0..N_LAMBDA {
            xm[LAMBDA + j] = model[j] + self.disturbance[j];
        }
        if self.ocp.write_offset(&mut self.p[..np], &self.disturbance) {
            self.lambda_offset = self.disturbance;
        }

        // The safety monitors of the measured state.
        let s0 = self.path_state[0];
        let reference_pose = self.reference.path().geometry().pose(s0);
        let tracking_error = (pose.translation.vector - reference_pose.translation.vector).norm();
        let normal = pose.rotation * Vector3::z();
        let normal_ref = reference_pose.rotation * Vector3::z();
        let tilt = normal.dot(&normal_ref).clamp(-1.0, 1.0).acos();
        // The safety net watches the tilt beyond what the controller may use.
        let tilt_excess = (tilt - self.settings.orientation.max_tilt()).max(0.0);
        if self.pinned && self.safety.state() != SafetyState::Nominal {
            self.unpin()?;
        }

        // Linearisation points: the previous plan's s one stage on (the shift), the last
        // extrapolated.
        let f = self.settings.commanded_speed;
        for k in 0..=n {
            let from = if self.shifts { k + 1 } else { k };
            self.s_bar[k] = if k == 0 {
                s0
            } else if self.pinned {
                s0 + k as f64 * dt * f
            } else if from <= n {
                self.predicted_path(from)[0]
            } else {
                let [s, sd, _] = self.predicted_path(n);
                s + dt * sd
            };
        }

        // Matrices of every stage.
        let held = self.settings.parameters_held();
        let reference_at = layout.reference;
        if held {
            self.ocp.write_rows(&mut self.p, n, true);
            for k in 1..=n {
                self.p.copy_within(0..reference_at, k * np);
            }
        } else {
            for k in 1..=n {
                let from = if self.shifts { (k + 1).min(n) } else { k };
                let xk = &self.plan[from];
                let qk = JointVector::from_column_slice(&xk[Q..Q + NQ]);
                let qdk = JointVector::from_column_slice(&xk[QD..QD + NQ]);
                self.fill_stage(k, &qk, &qdk)?;
            }
            self.ocp.write_rows(&mut self.p, n, false);
        }
        self.bound_path_speed()?;
        self.limit_tilt_while_the_net_acts()?;
        // The path reference of every stage.
        for k in 0..=n {
            let speed = self.speed_ref(self.s_bar[k]);
            let tilt = self.tilt_reference(k, speed);
            let block = &mut self.p[k * np + reference_at..(k + 1) * np];
            self.reference.write_block(self.s_bar[k], speed, block);
            if let (Some(t), Some(tilt_at)) = (tilt, layout.tilt_reference) {
                let at = tilt_at - reference_at;
                block[at..at + 2].copy_from_slice(&t);
                // Past the path's end the tilt directions get the rest weight (the reference
                // is at rest there: nothing to lean for).
                if self.s_bar[k] >= self.reference.length() {
                    if let TrayOrientation::Tilting(ts) = &self.settings.orientation {
                        super::params::stiffen_tracking_metrics(
                            &mut self.p[k * np..(k + 1) * np],
                            ts.rest_weight - ts.joint_weight,
                            ts.rest_weight - ts.rate_weight,
                        );
                    }
                }
            }
        }
        let speed_ref = self.p[reference_at + super::ocp::reference_offsets::SPEED];
        for k in 0..=n {
            self.sqp.set_params(k, &self.p[k * np..(k + 1) * np])?;
        }

        let mut x0_full = std::mem::take(&mut self.x0);
        self.write_state(&xm, self.path_state, &mut x0_full);
        let stepped = self.sqp.step(&x0_full).map(|(u0, status)| {
            (
                JointVector::from_column_slice(&u0[..NQ]),
                u0[PATH_JERK],
                status,
            )
        });
        self.x0 = x0_full;
        let (u0, jerk, status) = stepped?;
        self.shifts = true;
        self.update_plan();
        let slack = self.lambda_slack();
        let reference_linearisation_error = self.reference_linearisation_error();

        let monitors = SafetyMonitors {
            slack,
            tracking_error,
            tilt: tilt_excess,
            qp_failed: !status.is_success(),
            dropout: ft_dropout,
            path_speed: self.path_state[1],
            joint_speed: qd.amax(),
        };
        let path = self.path_state;
        let triggers = self.safety.update(&monitors, dt);
        // The path state over the interval: the exact triple integrator with the applied
        // jerk (pinned: s = f t, no jerk).
        let j = if self.pinned { 0.0 } else { jerk };
        let [s, sd, sdd] = self.path_state;
        self.path_state = [
            s + dt * sd + dt * dt / 2.0 * sdd + dt * dt * dt / 6.0 * j,
            sd + dt * sdd + dt * dt / 2.0 * j,
            sdd + dt * j,
        ];
        let stats = self.stats();
        Ok(MpcStep {
            tau_dot: u0,
            status,
            solve_time: stats.time_prepare + stats.time_feedback,
            qp_iterations: stats.qp_iterations,
            slack,
            path,
            speed_ref,
            safety: self.safety.state(),
            triggers,
            ft_dropout,
            tracking_error,
            tilt,
            reference_linearisation_error,
        })
    }

    /// The largest |q*(s_k) - q*(s-bar_k) - q'(s-bar_k) (s_k - s-bar_k)| over the stages of
    /// the latest plan (rad).
    fn reference_linearisation_error(&self) -> f64 {
        let joints = self.reference.path().joints();
        let mut worst: f64 = 0.0;
        for k in 0..=self.settings.horizon {
            let s = self.predicted_path(k)[0];
            let at = joints.sample(s);
            let lin = joints.sample(self.s_bar[k]);
            let ds = s - self.s_bar[k];
            worst = worst.max((at.q - lin.q - lin.dq * ds).amax());
        }
        worst
    }

    /// The plan as extended states after a step (the reduced one with Lambda(x_k)).
    fn update_plan(&mut self) {
        let n = self.settings.horizon;
        let np = self.layout.np;
        for k in 0..=n {
            self.ocp.extended_state(
                self.sqp.state_plan(k),
                &self.p[k * np..(k + 1) * np],
                &mut self.plan[k],
            );
        }
    }

    /// Largest slack of the soft Lambda rows in the latest QP solution (N).
    fn lambda_slack(&self) -> f64 {
        let sol = self.sqp.qp_solution();
        let mut m: f64 = 0.0;
        for (k, &count) in self.lambda_soft.iter().enumerate() {
            for j in 0..count {
                m = m.max(sol.sl[k][j]).max(sol.su[k][j]);
            }
        }
        m
    }
}

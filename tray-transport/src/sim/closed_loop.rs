//! The closed loop: the tray MPC every control cycle on the plant's measured state.
//!
//! Per control step i (t_i = i dt):
//! 1. measure x0 = (tau, q, q-dot, Lambda): tau the integrated jerk of eq. (9) (in torque
//!    mode the torque applied now; in position mode the controller's own torque state, since
//!    feeding the PD loop's output back would close an algebraic loop through the set
//!    points: a leading set point raises the PD torque, which the MPC then extrapolates into
//!    a further leading plan), q and q-dot from the plant, Lambda = (G F-hat)^+ F_o from the
//!    simulated F/T reading (tray dynamics removed; NaN during a simulated dropout);
//! 2. run the MPC (parameters of (2)/(8) from x0, the path reference of every stage,
//!    SQP-RTI, the safety net);
//! 3. advance the plant over dt in plant steps (RK4, 1 ms by default), applying the torque of
//!    the actuation mode; at every plant step check slip with the plant's true mu and
//!    integrate the object's sliding;
//! 4. log a [`LogRow`] (its Lambda: the measured wrench in the plant's true pyramids).
//!
//! In path following the run is complete when it has *arrived* ([`Arrival`]): the path
//! state at the path's end and the object at rest at the end pose (in fixed-time tracking:
//! when the clock reaches the path's end). It ends `settle_time` after that (or after the
//! safety net stopped the arm), at the time budget, or at once when the object is lost (it
//! slid off or lifted off the tray) or the tray is upside down.

use nalgebra::{Isometry3, Point3, Translation3, Vector3};
use ocp_runtime::qp::{OcpQp, QpSolver};

use super::ft::{FtSensor, SensorError, WrenchNoise};
use super::plant::{PdGains, Plant};
use super::sliding::SlidingObject;
use crate::controller::ocp::{LAMBDA, NX_ARM, N_LAMBDA, Q, QD, TAU};
use crate::controller::system::{JointVector, SystemError, TraySystem, NQ};
use crate::controller::{ControllerSettings, MpcError, PathMode, SafetyState, TrayMpc};
use crate::ik::IkError;
use crate::object::{
    ContactModel, Cuboid, ObjectError, ObjectMotion, PaperContactModel, SlipCheck,
};
use crate::planner::TimeOptimalProfile;
use crate::report::{LogRow, ReportError, RunOutcome, Summary, SummaryConfig};
use crate::trajectory::Trajectory;

/// How the arm is actuated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ActuationMode {
    /// Joint torques from the integrated jerk, eq. (9).
    #[default]
    Torque,
    /// Joint PD loop with gravity compensation tracking the MPC's predicted q, q-dot.
    Position,
}

/// Settings of the simulation (the plant side), each with its default.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimulationSettings {
    /// Plant integration step (s). Default 0.001; must divide the control cycle.
    pub plant_dt: f64,
    /// Actuation mode. Default torque.
    pub mode: ActuationMode,
    /// Bandwidth of the position mode's PD loop (rad/s). Default 15: with the MPC's torque
    /// fed forward the loop only corrects model errors, and stiffer gains (30 rad/s and
    /// more) inject torque transients that make the object slip at the corners.
    pub pd_bandwidth: f64,
    /// Damping ratio of the PD loop. Default 1.
    pub pd_damping_ratio: f64,
    /// Feed the MPC's torque (the integrated jerk of eq. (9)) forward in the position mode:
    /// tau = tau_mpc + K_p (q_sp - q) + K_d (q-dot_sp - q-dot), the planned torque carrying
    /// the gravity compensation. Without it the loop is the bare PD + gravity compensation,
    /// tau = n-tilde(q) + K_p (q_sp - q) + K_d (q-dot_sp - q-dot). Default `true`.
    pub pd_feedforward: bool,
    /// Look-ahead L of the position mode's set points along the MPC's plan, in control
    /// intervals: the set point at t_i + s is the plan interpolated between stages L and
    /// L + 1 (clamped to N). Default 0 (the plan itself, in time). A bare PD loop lags a ramp
    /// by 2 zeta / omega, which a look-ahead can offset.
    pub pd_lookahead: usize,
    /// Noise of the F/T reading. Default none.
    pub wrench_noise: WrenchNoise,
    /// Seed of the noise. Default 7.
    pub seed: u64,
    /// True object mass = factor * the controller's. Default 1.
    pub plant_mass_factor: f64,
    /// True mu = factor * the controller's believed mu. Default 1.
    pub plant_mu_factor: f64,
    /// Time simulated after the path's end is reached at rest, or after the safety net
    /// stopped the arm (s). Default 0.3.
    pub settle_time: f64,
    /// Stop after this much simulated time (s) if given (shortened runs). Default none:
    /// the budget is twice the time of the commanded speed capped by the planner, plus
    /// 1 s and the settling time.
    pub max_time: Option<f64>,
    /// Simulated F/T dropouts: the reading is NaN for `steps` control steps every
    /// `period` seconds. Default none.
    pub ft_dropout: Option<FtDropout>,
    /// When a path-following run has arrived (its completion time). Default
    /// [`Arrival::default`].
    pub arrival: Arrival,
}

/// When a path-following run counts as complete: the path state has reached the path's end
/// S, and the object's place on the tray (its frame on the plant's tray; a slide on the tray
/// is reported as such, in the slip events and the end position error) is at the end pose
/// and at rest there, within these tolerances. The path state alone is not enough: it may
/// pass S at speed (the path is at rest beyond S) while the arm still catches up, or while
/// a tilted tray still turns back level.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arrival {
    /// Distance of the object's centre of mass from the end position (m). Default 2e-3.
    pub position: f64,
    /// Angle between the object's orientation and the end orientation (rad). Default 1 deg.
    pub orientation: f64,
    /// Speed of the object's centre of mass (m/s). Default 0.01.
    pub speed: f64,
    /// Angular speed of the object (rad/s). Default 2 deg/s.
    pub angular_speed: f64,
}

impl Default for Arrival {
    fn default() -> Self {
        Self {
            position: 2e-3,
            orientation: 1f64.to_radians(),
            speed: 0.01,
            angular_speed: 2f64.to_radians(),
        }
    }
}

impl Arrival {
    /// Whether the object at `pose`, moving with the velocity `linear` and the angular
    /// velocity `angular` (both in world), is at `end` and at rest, within the tolerances.
    pub fn holds(
        &self,
        pose: &Isometry3<f64>,
        end: &Isometry3<f64>,
        linear: &Vector3<f64>,
        angular: &Vector3<f64>,
    ) -> bool {
        let position = (pose.translation.vector - end.translation.vector).norm();
        let orientation = pose.rotation.angle_to(&end.rotation);
        position <= self.position
            && orientation <= self.orientation
            && linear.norm() <= self.speed
            && angular.norm() <= self.angular_speed
    }

    fn validate(&self) -> Result<(), SimError> {
        for (name, v) in [
            ("arrival.position", self.position),
            ("arrival.orientation", self.orientation),
            ("arrival.speed", self.speed),
            ("arrival.angular_speed", self.angular_speed),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(SimError::InvalidSetting {
                    name,
                    reason: "must be finite and positive",
                });
            }
        }
        Ok(())
    }
}

/// Periodic F/T dropouts: `steps` control steps of NaN readings, the first at `period`,
/// then every `period` seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FtDropout {
    /// Time between the starts of two dropouts (s).
    pub period: f64,
    /// Length of a dropout (control steps).
    pub steps: usize,
}

impl Default for SimulationSettings {
    fn default() -> Self {
        Self {
            plant_dt: 0.001,
            mode: ActuationMode::Torque,
            pd_bandwidth: 15.0,
            pd_damping_ratio: 1.0,
            pd_lookahead: 0,
            pd_feedforward: true,
            wrench_noise: WrenchNoise::default(),
            seed: 7,
            plant_mass_factor: 1.0,
            plant_mu_factor: 1.0,
            settle_time: 0.3,
            max_time: None,
            ft_dropout: None,
            arrival: Arrival::default(),
        }
    }
}

/// Why a run could not be done.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The IK of the desired trajectory failed.
    #[error(transparent)]
    Ik(#[from] IkError),
    /// The controller could not be built or stepped.
    #[error(transparent)]
    Mpc(#[from] MpcError),
    /// The robot/object model failed.
    #[error(transparent)]
    System(#[from] SystemError),
    /// The object model rejected the plant's object.
    #[error("plant object: {0}")]
    Object(#[from] ObjectError),
    /// The F/T sensor model could not be built.
    #[error(transparent)]
    Sensor(#[from] SensorError),
    /// The summary could not be computed.
    #[error(transparent)]
    Report(#[from] ReportError),
    /// The plant's state left the finite numbers or the joint ranges by far (the loop went
    /// unstable).
    #[error(
        "the closed loop diverged at t = {time:.3} s: joint state not finite or beyond \
         twice the joint range (unstable settings?)"
    )]
    Diverged {
        /// Simulated time (s).
        time: f64,
    },
    /// A simulation setting is out of range.
    #[error("invalid simulation setting `{name}`: {reason}")]
    InvalidSetting {
        /// Setting name.
        name: &'static str,
        /// What is wrong.
        reason: &'static str,
    },
}

/// The outcome of a run: its log and summary.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// One row per control step.
    pub rows: Vec<LogRow>,
    /// Metrics of the run (its `outcome` says what happened).
    pub summary: Summary,
    /// Smallest Lambda over the run (N) of the measured wrench in the plant's true friction
    /// pyramids (mu of the plant; the logged Lambda). The controller is fed the Lambda of
    /// its own pyramids (mu_ctrl).
    pub lambda_min_measured: f64,
    /// The planner's time-optimal profile of the controller's constraint set.
    pub profile: TimeOptimalProfile,
    /// Path length S.
    pub path_length: f64,
}

/// The torque law of the actuation mode over one control interval.
struct Actuator {
    mode: ActuationMode,
    feedforward: bool,
    gains: PdGains,
    dt: f64,
}

impl Actuator {
    /// Torque at time `s` into the interval: torque mode tau_k + u s (eq. (9)); position
    /// mode the PD loop on the plan interpolated between `setpoints[0]` and `setpoints[1]`
    /// plus the fed-forward MPC torque or the gravity compensation `gravity()`.
    #[allow(clippy::too_many_arguments)]
    fn torque(
        &self,
        s: f64,
        tau_k: &JointVector,
        u: &JointVector,
        setpoints: &[[f64; NX_ARM]; 2],
        q: &JointVector,
        qd: &JointVector,
        gravity: impl FnOnce() -> JointVector,
    ) -> JointVector {
        let tau_mpc = tau_k + u * s;
        match self.mode {
            ActuationMode::Torque => tau_mpc,
            ActuationMode::Position => {
                let a = (s / self.dt).clamp(0.0, 1.0);
                let lerp = |k: usize| {
                    JointVector::from_fn(|j, _| {
                        (1.0 - a) * setpoints[0][k + j] + a * setpoints[1][k + j]
                    })
                };
                let base = if self.feedforward { tau_mpc } else { gravity() };
                self.gains.kp.component_mul(&(lerp(Q) - q))
                    + self.gains.kd.component_mul(&(lerp(QD) - qd))
                    + base
            }
        }
    }
}

/// Whether `(q, q-dot)` is finite and q within twice the joint ranges about their middle.
fn state_is_sane(system: &TraySystem, q: &JointVector, qd: &JointVector) -> bool {
    let (lo, hi) = (
        system.chain().position_lower_limits(),
        system.chain().position_upper_limits(),
    );
    (0..NQ).all(|j| {
        let (mid, half) = (0.5 * (lo[j] + hi[j]), (hi[j] - lo[j]).abs());
        q[j].is_finite() && qd[j].is_finite() && (!half.is_finite() || (q[j] - mid).abs() <= half)
    })
}

/// The plant's object: the controller's with the mass and mu factors applied.
fn plant_cuboid(c: &Cuboid, s: &SimulationSettings) -> Result<Cuboid, ObjectError> {
    let pose = c.pose_on_tray();
    let (_, _, yaw) = pose.rotation.euler_angles();
    Cuboid::new(
        c.size(),
        c.mass() * s.plant_mass_factor,
        c.inertia() * s.plant_mass_factor,
        c.friction_coefficient() * s.plant_mu_factor,
    )?
    .placed_at(pose.translation.x, pose.translation.y, yaw)
}

/// Runs the closed loop of `system` (the controller's model) along the path of `nominal`
/// (the desired trajectory at its nominal timing: its time is the path coordinate) from
/// the configuration `q_start` (the object must start at the path's start pose), at the
/// commanded speed `controller.commanded_speed`.
///
/// `progress(step, steps)` is called after every control step (the CLI draws a bar;
/// `steps` is the step budget). Allocates the path, the planner's profile, the solver and
/// the log before the loop; the loop itself only pushes log rows.
pub fn run<QS: QpSolver + Send + 'static, E: ocp_runtime::IntoBackendError>(
    system: &TraySystem,
    nominal: &impl Trajectory,
    q_start: &JointVector,
    controller: &ControllerSettings,
    sim: &SimulationSettings,
    make_qp: impl FnOnce(&OcpQp) -> Result<QS, E>,
    mut progress: impl FnMut(usize, usize),
) -> Result<RunResult, SimError> {
    controller.validate().map_err(MpcError::from)?;
    let dt = controller.dt;
    let substeps = (dt / sim.plant_dt).round() as usize;
    if !(sim.plant_dt > 0.0 && substeps >= 1 && (substeps as f64 * sim.plant_dt - dt).abs() < 1e-12)
    {
        return Err(SimError::InvalidSetting {
            name: "plant_dt",
            reason: "must be positive and divide the control cycle dt",
        });
    }
    if !(sim.plant_mass_factor.is_finite() && sim.plant_mass_factor > 0.0) {
        return Err(SimError::InvalidSetting {
            name: "plant_mass_factor",
            reason: "must be finite and positive",
        });
    }
    if !(sim.plant_mu_factor.is_finite() && sim.plant_mu_factor > 0.0) {
        return Err(SimError::InvalidSetting {
            name: "plant_mu_factor",
            reason: "must be finite and positive",
        });
    }
    if !(sim.settle_time.is_finite() && sim.settle_time >= 0.0) {
        return Err(SimError::InvalidSetting {
            name: "settle_time",
            reason: "must be finite and >= 0",
        });
    }
    sim.arrival.validate()?;
    if let Some(m) = sim.max_time {
        if !(m.is_finite() && m > 0.0) {
            return Err(SimError::InvalidSetting {
                name: "max_time",
                reason: "must be finite and positive",
            });
        }
    }
    if let Some(d) = sim.ft_dropout {
        if !(d.period.is_finite() && d.period > 0.0 && d.steps >= 1) {
            return Err(SimError::InvalidSetting {
                name: "ft_dropout",
                reason: "the period must be finite and positive and a dropout at least one step",
            });
        }
    }
    let n = controller.horizon;
    let f = controller.commanded_speed;

    // Before the loop: the path, the planner, the controller.
    let mut mpc = TrayMpc::along(system, nominal, q_start, *controller, make_qp)?;
    let reference = mpc.reference();
    let path_length = reference.length();
    let commanded_time = match controller.path_mode {
        PathMode::Following => reference.commanded_time(f),
        PathMode::FixedTime => path_length / f,
    };
    let budget = sim
        .max_time
        .unwrap_or(2.0 * commanded_time + 1.0 + sim.settle_time);
    let steps = (budget / dt).round().max(1.0) as usize;
    let profile = reference.profile().clone();
    let planner_contact = reference.contact().name().to_string();
    let q_dot_max: [f64; NQ] = system.chain().velocity_limits().into();

    // The plant with its true object, the sensor, the slip check and the sliding model.
    let true_cuboid = plant_cuboid(system.cuboid(), sim)?;
    let plant_system = system.with_cuboid(true_cuboid);
    let mut plant = Plant::new(plant_system.clone(), *q_start);
    let mut sensor = FtSensor::new(&plant_system, sim.wrench_noise, sim.seed)?;
    let gravity = plant_system.gravity();
    let mut slip = SlipCheck::new(&true_cuboid, &gravity)?;
    // Lambda of the true cones (plant side, logged) next to the controller's (fed back).
    let true_contacts: PaperContactModel = ContactModel::from_points(
        true_cuboid.contact_points(),
        true_cuboid.friction_coefficient(),
    )?;
    let mut sliding = SlidingObject::new(true_cuboid.mass(), true_cuboid.friction_coefficient());
    let gains = PdGains::from_bandwidth(
        &plant_system,
        q_start,
        sim.pd_bandwidth,
        sim.pd_damping_ratio,
    )?;
    let mut ctrl_ws = system.workspace();

    // Initial torque: the static torque of the path's start (gravity compensation at rest).
    let start = mpc.reference().arm_state(0.0, 0.0, 0.0);
    let mut tau_cmd = JointVector::from_column_slice(&start[TAU..TAU + NQ]);
    let mut tau_applied = tau_cmd;
    let (mut qdd, mut st) = plant.acceleration(&tau_applied)?;
    let mut rows = Vec::with_capacity(steps);
    let mut x0 = [0.0; NX_ARM];
    let mut solver_failures = 0;
    let mut ft_dropouts = 0;
    let mut lambda_min_measured = f64::INFINITY;
    let la = sim.pd_lookahead.min(n);
    let lb = (sim.pd_lookahead + 1).min(n);
    let mut setpoints = [[0.0; NX_ARM]; 2];
    let actuator = Actuator {
        mode: sim.mode,
        feedforward: sim.pd_feedforward,
        gains,
        dt,
    };
    let geometry = mpc.reference().path().geometry().clone();
    let end_pose = geometry.pose(path_length);
    let mut completion_time = None;
    let mut stop_time = None;
    let mut aborted = None;

    for i in 0..steps {
        let t = i as f64 * dt;
        // 1. Measurement.
        let (q, qd) = (*plant.q(), *plant.qd());
        let motion = ObjectMotion::from_joint_motion(&st.object_frame, &qd, &qdd);
        let mut wrench = slip.required_wrench(&motion);
        let f_needed = Vector3::new(wrench[0], wrench[1], wrench[2]);
        let f_t = sliding.transmitted_tangential(&f_needed);
        wrench[0] = f_t.x;
        wrench[1] = f_t.y;
        let tray_motion = sensor.motion(&plant_system, plant.workspace(), &q, &qd, &qdd);
        let reading = sensor.read(&tray_motion, &wrench, &gravity);
        let dropout = sim.ft_dropout.is_some_and(|d| {
            let period = (d.period / dt).round().max(1.0) as usize;
            i >= period && (i % period) < d.steps
        });
        let lambda = mpc.parameters().contacts().lambda_from_measurement(
            &reading,
            sensor.tray(),
            &tray_motion,
            sensor.object_in_sensor(),
            &gravity,
        );
        let lambda_plant = true_contacts.lambda_from_measurement(
            &reading,
            sensor.tray(),
            &tray_motion,
            sensor.object_in_sensor(),
            &gravity,
        );
        for j in 0..NQ {
            x0[TAU + j] = tau_cmd[j];
            x0[Q + j] = q[j];
            x0[QD + j] = qd[j];
        }
        for j in 0..N_LAMBDA {
            x0[LAMBDA + j] = if dropout { f64::NAN } else { lambda[j] };
        }
        ft_dropouts += usize::from(dropout);
        lambda_min_measured = lambda_min_measured.min(lambda_plant.min());
        if i == 0 {
            mpc.initialize(&x0, 0.0)?;
        }

        let tau_logged = tau_applied;
        // 2. Control.
        let out = mpc.step(&x0)?;
        if !out.status.is_success() {
            solver_failures += 1;
        }
        let u = out.tau_dot;
        setpoints[0].copy_from_slice(mpc.predicted_state(la));
        setpoints[1].copy_from_slice(mpc.predicted_state(lb));

        // 3. Plant over one control interval.
        let mut margin_min = f64::INFINITY;
        let h = sim.plant_dt;
        for s in 0..substeps {
            let s0 = s as f64 * h;
            let tau_k = tau_cmd;
            let torque = |ds: f64,
                          q: &JointVector,
                          qd: &JointVector,
                          st: &crate::controller::SystemState| {
                actuator.torque(s0 + ds, &tau_k, &u, &setpoints, q, qd, || {
                    st.combined.gravity_vector
                })
            };
            plant.step(h, torque)?;
            if !state_is_sane(&plant_system, plant.q(), plant.qd()) {
                return Err(SimError::Diverged { time: plant.time() });
            }
            // Torque at the end of the plant step, its acceleration, the slip check.
            let (q1, qd1) = (*plant.q(), *plant.qd());
            let mut gravity_error = None;
            tau_applied =
                actuator.torque(
                    s0 + h,
                    &tau_cmd,
                    &u,
                    &setpoints,
                    &q1,
                    &qd1,
                    || match plant_system.evaluate(&mut ctrl_ws, &q1, &JointVector::zeros()) {
                        Ok(g) => g.combined.gravity_vector,
                        Err(e) => {
                            gravity_error = Some(e);
                            JointVector::zeros()
                        }
                    },
                );
            if let Some(e) = gravity_error {
                return Err(e.into());
            }
            (qdd, st) = plant.acceleration(&tau_applied)?;
            let qd1 = *plant.qd();
            let motion = ObjectMotion::from_joint_motion(&st.object_frame, &qd1, &qdd);
            let report = slip.check(&motion);
            margin_min = margin_min.min(report.margin);
            let w = report.wrench;
            sliding.step(&Vector3::new(w[0], w[1], w[2]), !report.slips(), h);
        }
        tau_cmd += u * dt;

        // 4. Log (the state at t_i, the input and the outcome of the interval).
        let mut row = LogRow::zeros(N_LAMBDA);
        row.time = t;
        let [s, s_dot, _] = out.path;
        let desired = geometry.pose(s);
        let pose_o = plant_system.object_pose(&mut ctrl_ws, &q);
        let offset = sliding.offset();
        let actual = pose_o
            * Isometry3::from_parts(
                Translation3::new(offset.x, offset.y, 0.0),
                Default::default(),
            );
        row.set_poses(&desired, &actual);
        row.q = q.into();
        row.q_dot = qd.into();
        row.tau = tau_logged.into();
        row.tau_dot = u.into();
        row.solve_time_us = out.solve_time * 1e6;
        row.qp_iterations = out.qp_iterations as u32;
        row.slip_margin = margin_min;
        row.slack = out.slack;
        row.object_displacement = sliding.displacement();
        row.s = s;
        row.s_dot = s_dot;
        row.s_dot_ref = out.speed_ref;
        row.s_dot_max = profile.speed_at(s);
        row.path_deviation = geometry
            .distance(&Point3::from(actual.translation.vector))
            .0;
        row.tilt = out.tilt;
        row.safety = out.safety as u8;
        row.ft_dropout = dropout;
        row.reference_linearisation_error = out.reference_linearisation_error;
        row.plan_q
            .copy_from_slice(&mpc.predicted_state(n)[Q..Q + NQ]);
        row.lambda.copy_from_slice(lambda_plant.as_slice());
        rows.push(row);
        progress(i + 1, steps);

        // 5. Completion, stop, loss.
        let s1 = mpc.path_state()[0];
        let at_end = completion_time.is_none()
            && match controller.path_mode {
                PathMode::Following => {
                    s1 >= path_length - 1e-6 && {
                        // The object's place on the tray at t + dt (the plant's state after the
                        // interval). A slide is reported as a slide, not as a run that never ends.
                        let pose = plant_system.object_pose(&mut ctrl_ws, plant.q());
                        let twist = st.object_frame.jacobian * plant.qd();
                        let linear = Vector3::new(twist[0], twist[1], twist[2]);
                        let angular = Vector3::new(twist[3], twist[4], twist[5]);
                        sim.arrival.holds(&pose, &end_pose, &linear, &angular)
                    }
                }
                PathMode::FixedTime => s1 >= path_length,
            };
        if at_end {
            completion_time = Some(t + dt);
        }
        if stop_time.is_none() && matches!(out.safety, SafetyState::Stopped) {
            stop_time = Some(t + dt);
        }
        if sliding.fell_off() {
            aborted = Some(format!(
                "the object fell off the tray at t = {:.3} s",
                t + dt
            ));
        } else if out.tilt > std::f64::consts::FRAC_PI_2 {
            aborted = Some(format!("the tray was upside down at t = {:.3} s", t + dt));
        }
        let done = completion_time.or(stop_time);
        if aborted.is_some() || done.is_some_and(|d| t + dt >= d + sim.settle_time - 1e-9) {
            break;
        }
    }
    let last = rows.last().ok_or(ReportError::EmptyLog)?;
    let end_position_error_mm =
        1e3 * (Vector3::from(last.p_o) - end_pose.translation.vector).norm();
    let end_joint_speed = last.q_dot.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
    let t_min = profile.duration();
    let outcome = RunOutcome {
        completed: completion_time.is_some(),
        completion_time_s: completion_time,
        progress: (mpc.path_state()[0] / path_length).clamp(0.0, 1.0),
        end_position_error_mm,
        end_joint_speed,
        object_fell_off: sliding.fell_off(),
        solver_failures,
        qp_fallbacks: mpc.qp_fallbacks(),
        ft_dropouts,
        safety_final: format!("{:?}", mpc.safety().state()).to_lowercase(),
        safety_triggers: mpc.safety().fired().names(),
        safety_trigger_steps: mpc.safety().trigger_steps(),
        aborted,
        planner_t_min_s: t_min.is_finite().then_some(t_min),
        planner_contact,
        planner_ratio: completion_time.map(|c| c / t_min),
        commanded_time_s: commanded_time.is_finite().then_some(commanded_time),
    };
    let chain = system.chain();
    let mut config = SummaryConfig::new(q_dot_max);
    config.tau_max = chain.effort_limits().into();
    config.tau_dot_max = (chain.effort_limits() / controller.torque_rate_time).into();
    config.lambda_margin = if controller.non_sliding {
        controller.lambda_margin
    } else {
        f64::NEG_INFINITY
    };
    config.commanded_speed = f;
    let mut summary = Summary::from_rows(&rows, &config, outcome)?;
    summary.object = Some(crate::report::ObjectSummary::of(&true_cuboid));
    Ok(RunResult {
        rows,
        summary,
        lambda_min_measured,
        profile,
        path_length,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    #[test]
    fn arrival_needs_the_end_pose_and_rest() {
        let a = Arrival::default();
        let end = Isometry3::from_parts(
            Translation3::new(0.5, 0.1, 0.8),
            UnitQuaternion::from_euler_angles(0.0, 0.0, 0.3),
        );
        let zero = Vector3::zeros();
        assert!(a.holds(&end, &end, &zero, &zero));
        // 1.5 mm and half a degree off, slow: arrived.
        let near = Isometry3::from_parts(
            Translation3::new(0.5015, 0.1, 0.8),
            UnitQuaternion::from_euler_angles(0.5f64.to_radians(), 0.0, 0.3),
        );
        assert!(a.holds(&near, &end, &Vector3::new(0.005, 0.0, 0.0), &zero));
        // Each tolerance on its own.
        let far = Isometry3::from_parts(Translation3::new(0.5025, 0.1, 0.8), end.rotation);
        assert!(!a.holds(&far, &end, &zero, &zero));
        let tilted = Isometry3::from_parts(
            end.translation,
            UnitQuaternion::from_euler_angles(1.5f64.to_radians(), 0.0, 0.3),
        );
        assert!(!a.holds(&tilted, &end, &zero, &zero));
        assert!(!a.holds(&end, &end, &Vector3::new(0.0, 0.011, 0.0), &zero));
        assert!(!a.holds(&end, &end, &zero, &Vector3::new(0.0, 0.0, 0.04)));
        let bad = Arrival {
            speed: 0.0,
            ..Arrival::default()
        };
        assert!(matches!(
            bad.validate(),
            Err(SimError::InvalidSetting {
                name: "arrival.speed",
                ..
            })
        ));
    }
}

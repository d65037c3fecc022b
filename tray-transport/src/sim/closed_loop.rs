//! The closed loop: the tray MPC every control cycle on the plant's measured state.
//!
//! Per control step i (t_i = i dt):
//! 1. measure x0 = (tau, q, q-dot, Lambda): tau the integrated jerk of eq. (9) (in torque
//!    mode the torque applied now; in position mode the controller's own torque state, since
//!    feeding the PD loop's output back would close an algebraic loop through the set
//!    points: a leading set point raises the PD torque, which the MPC then extrapolates into
//!    a further leading plan), q and q-dot from the plant, Lambda = (G F-hat)^+ F_o from the
//!    simulated F/T reading (tray dynamics removed);
//! 2. run the MPC (parameters of (2)/(8) from x0, x* from the precomputed IK, SQP-RTI);
//! 3. advance the plant over dt in plant steps (RK4, 1 ms by default), applying the torque of
//!    the actuation mode; at every plant step check slip with the plant's true mu and
//!    integrate the object's sliding;
//! 4. log a [`LogRow`] (its Lambda: the measured wrench in the plant's true pyramids).
//!
//! The run covers the trajectory plus a settling time at the end pose.

use nalgebra::{Isometry3, Translation3, Vector3};
use ocp_runtime::qp::{OcpQp, QpSolver};

use super::ft::{FtSensor, SensorError, WrenchNoise};
use super::plant::{PdGains, Plant};
use super::sliding::SlidingObject;
use crate::controller::ocp::{LAMBDA, NX, N_LAMBDA, Q, QD, TAU};
use crate::controller::system::{JointVector, SystemError, TraySystem, NQ};
use crate::controller::{ControllerSettings, MpcError, ParameterBuilder, StateReference, TrayMpc};
use crate::ik::{joint_reference, IkError, IkSettings};
use crate::object::{
    ContactModel, Cuboid, ObjectError, ObjectMotion, PaperContactModel, SlipCheck,
};
use crate::report::{LogRow, ReportError, Summary, SummaryConfig};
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
    /// Time simulated at the end pose after the trajectory (s). Default 0.3.
    pub settle_time: f64,
    /// Stop after this much simulated time (s) if given (shortened runs). Default none.
    pub max_time: Option<f64>,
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
    /// Metrics of the run.
    pub summary: Summary,
    /// Control steps whose SQP-RTI call did not end successfully (the fallback input was
    /// applied).
    pub solver_failures: usize,
    /// Smallest Lambda over the run (N) of the measured wrench in the plant's true friction
    /// pyramids (mu of the plant; the logged Lambda). The controller is fed the Lambda of
    /// its own pyramids (mu_ctrl).
    pub lambda_min_measured: f64,
    /// Whether the object slid off the tray.
    pub object_fell_off: bool,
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
        setpoints: &[[f64; NX]; 2],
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

/// Runs the closed loop of `system` (the controller's model) along `trajectory` from the
/// configuration `q_start` (the object must start at the trajectory's start pose).
///
/// `progress(step, steps)` is called after every control step (the CLI draws a bar).
/// Allocates the IK and reference tables, the solver and the log before the loop; the loop
/// itself only pushes log rows.
pub fn run<QS: QpSolver, E: std::fmt::Display>(
    system: &TraySystem,
    trajectory: &impl Trajectory,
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
    if !(sim.plant_mass_factor > 0.0 && sim.plant_mu_factor > 0.0 && sim.settle_time >= 0.0) {
        return Err(SimError::InvalidSetting {
            name: "plant_mass_factor / plant_mu_factor / settle_time",
            reason: "factors must be positive, the settling time >= 0",
        });
    }
    let total = trajectory.duration() + sim.settle_time;
    let total = sim.max_time.map_or(total, |m| m.min(total));
    let steps = (total / dt).round() as usize;
    let n = controller.horizon;

    // Before the loop: IK, x*, the controller.
    let joints = joint_reference(
        system,
        trajectory,
        q_start,
        dt,
        n + steps,
        &IkSettings::default(),
    )?;
    let params = ParameterBuilder::new(system, controller)?;
    let reference = StateReference::new(system, &joints, &params)?;
    let mut mpc = TrayMpc::new(system.clone(), params, reference, *controller, make_qp)?;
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

    // Initial torque: the reference's (gravity compensation at rest).
    let mut tau_cmd = JointVector::from_column_slice(&mpc.reference().at(0)[TAU..TAU + NQ]);
    let mut tau_applied = tau_cmd;
    let (mut qdd, mut st) = plant.acceleration(&tau_applied)?;
    let mut rows = Vec::with_capacity(steps);
    let mut x0 = [0.0; NX];
    let mut solver_failures = 0;
    let mut lambda_min_measured = f64::INFINITY;
    let la = sim.pd_lookahead.min(n);
    let lb = (sim.pd_lookahead + 1).min(n);
    let mut setpoints = [[0.0; NX]; 2];
    let actuator = Actuator {
        mode: sim.mode,
        feedforward: sim.pd_feedforward,
        gains,
        dt,
    };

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
            x0[LAMBDA + j] = lambda[j];
        }
        lambda_min_measured = lambda_min_measured.min(lambda_plant.min());
        if i == 0 {
            mpc.initialize(&x0, 0)?;
        }

        let tau_logged = tau_applied;
        // 2. Control.
        let out = mpc.step(i, &x0)?;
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
        let desired = trajectory.sample(t).pose();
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
        row.lambda.copy_from_slice(lambda_plant.as_slice());
        rows.push(row);
        progress(i + 1, steps);
    }
    let summary = Summary::from_rows(&rows, &SummaryConfig::new(q_dot_max))?;
    Ok(RunResult {
        rows,
        summary,
        solver_failures,
        lambda_min_measured,
        object_fell_off: sliding.fell_off(),
    })
}

//! Inverse kinematics of the object frame: the desired object trajectory x_o*(t) turned into
//! joint references q*(t), q-dot*(t), q-ddot*(t) on the controller's time grid.
//!
//! The paper (section II.B) computes q*, q-dot* "using a standard inverse kinematics routine,
//! under the assumption that the object is rigidly attached to the manipulator". Here:
//!
//! - position level: damped least squares (Levenberg-Marquardt) Newton iterations on the
//!   pose error e = (p* - p, log(R* R^T)) of {O} (world axes),
//!   `dq = J^T (J J^T + lambda^2 I)^-1 e`, warm-started from the previous grid point, every
//!   iterate clamped into the joint range shrunk by a margin; once per grid point a
//!   null-space step `(I - J^+ J) k_0 (q_rest - q)` pulls the redundant seventh degree of
//!   freedom back to the rest posture (the start configuration, well inside every range),
//!   so it cannot drift towards a limit along the path;
//! - velocity level: `q-dot* = J^# V* + (I - J^+ J) (k_0 / dt) (q_rest - q*)` with
//!   `V* = (p-dot*, omega*)` (`J^#` the damped pseudo-inverse), the posture pull included
//!   so that q-dot* is the time derivative of q*;
//! - acceleration level: `q-ddot* = J^# (A* - J-dot q-dot*) - (I - J^+ J) (k_0 / dt) q-dot*`,
//!   A* = (p-ddot*, omega-dot*) (the rate of the projector itself neglected).
//!
//! Velocity limits are deliberately not enforced here: where the desired path asks for more
//! than the joints can give, the MPC's bounds bind and the tracking error grows (Figs. 4, 5).
//!
//! # Start poses
//! Joints 2, 4 and 6 turn about parallel axes in the arm's vertical plane and the tray
//! normal tilts by `q_2 - q_4 + q_6`, so `q_6 = q_4 - q_2` makes the tray level (flange axis
//! up). [`level_configuration`] removes the residual tilt of a rounded guess with the IK.
//!
//! - [`START_CONFIGURATION`] (rad) `q = (0, 0.8, 0, -0.6, 0, -1.4, 0)`, the rectangle's
//!   (and a CSV path's) start: the upper arm leans 0.8 rad forward, the elbow is bent only
//!   0.6 rad and the wrist bends back up, the object's centre of mass at
//!   (0.695, 0, 0.933) m in the base frame with the identity orientation. The arm reaches
//!   forward nearly stretched, so moving the tray towards the base asks joint 4 (the
//!   elbow, 1.31 rad/s) for about 1.3 times its limit at the rectangle's cruise speed: the
//!   velocity bound binds (see [`crate::sim::scenario`]). Every joint keeps at least
//!   0.69 rad to its limit.
//! - [`LEMNISCATE_START_CONFIGURATION`] (rad) `q = (0, 0.4, 0, -1.3, 0, -1.7, 0)`, the
//!   lemniscate's start and centre: the upper arm leans 0.4 rad forward, the forearm points
//!   forward almost horizontally, the object at (0.560, 0, 0.907) m; every joint keeps at
//!   least 0.39 rad to its limit and the arm is far from the stretched and folded
//!   singularities.

use nalgebra::{Isometry3, Matrix6, UnitQuaternion, Vector3, Vector6};

use crate::controller::system::{JointMatrix, JointVector, TraySystem, NQ};
use crate::trajectory::Trajectory;

/// The documented start configuration (rad) of the rectangle and of CSV paths, see the
/// module docs.
pub const START_CONFIGURATION: [f64; NQ] = [0.0, 0.8, 0.0, -0.6, 0.0, -1.4, 0.0];

/// The documented start configuration (rad) of the lemniscate, see the module docs.
pub const LEMNISCATE_START_CONFIGURATION: [f64; NQ] = [0.0, 0.4, 0.0, -1.3, 0.0, -1.7, 0.0];

/// Settings of the IK routine, each with its default.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkSettings {
    /// Damping lambda of the least-squares step (m or rad). Default 1e-3.
    pub damping: f64,
    /// Newton iterations per grid point at most. Default 50.
    pub max_iterations: usize,
    /// Stop when the pose error norm falls below this (m / rad). Default 1e-10.
    pub tolerance: f64,
    /// Gain k_0 of the null-space pull towards the rest posture, per grid point. Default 0.02.
    pub null_space_gain: f64,
    /// Iterates are clamped into `[lower + margin, upper - margin]` (rad). Default 0.05.
    pub joint_limit_margin: f64,
}

impl Default for IkSettings {
    fn default() -> Self {
        Self {
            damping: 1e-3,
            max_iterations: 50,
            tolerance: 1e-10,
            null_space_gain: 0.02,
            joint_limit_margin: 0.05,
        }
    }
}

/// Why the IK failed.
#[derive(Debug, thiserror::Error)]
pub enum IkError {
    /// A grid point could not be reached within the tolerance.
    #[error(
        "inverse kinematics did not converge at t = {time:.4} s: pose error {error:.3e} after \
         {iterations} iterations (target out of reach or outside the joint ranges?)"
    )]
    NotConverged {
        /// Time of the grid point (s).
        time: f64,
        /// Remaining pose error norm (m, rad mixed).
        error: f64,
        /// Iterations taken.
        iterations: usize,
    },
    /// A setting is out of range.
    #[error("invalid IK setting `{name}`: {reason}")]
    InvalidSetting {
        /// Setting name.
        name: &'static str,
        /// What is wrong.
        reason: &'static str,
    },
}

/// Joint references on a uniform time grid `t_i = i dt`, i = 0..len.
///
/// Allocated once by [`joint_reference`] (three `Vec`s of 7-vectors); sampling is
/// allocation-free.
#[derive(Debug, Clone)]
pub struct JointReference {
    dt: f64,
    q: Vec<JointVector>,
    qd: Vec<JointVector>,
    qdd: Vec<JointVector>,
    max_pose_error: f64,
}

impl JointReference {
    /// Grid step (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Number of grid points.
    pub fn len(&self) -> usize {
        self.q.len()
    }

    /// Whether the grid is empty (never for a constructed reference).
    pub fn is_empty(&self) -> bool {
        self.q.is_empty()
    }

    /// Largest remaining IK pose error over the grid (m / rad).
    pub fn max_pose_error(&self) -> f64 {
        self.max_pose_error
    }

    /// `(q*, q-dot*, q-ddot*)` at grid index `i`, clamped to the last point (the end pose at
    /// rest) beyond the end.
    pub fn at(&self, i: usize) -> (JointVector, JointVector, JointVector) {
        let i = i.min(self.q.len() - 1);
        (self.q[i], self.qd[i], self.qdd[i])
    }

    /// `(q*, q-dot*, q-ddot*)` at time `t` (s): the nearest grid point at or before `t`
    /// (times on the grid are exact).
    pub fn at_time(&self, t: f64) -> (JointVector, JointVector, JointVector) {
        let i = if t <= 0.0 {
            0
        } else {
            (t / self.dt + 1e-9).floor() as usize
        };
        self.at(i)
    }

    /// All q* (rad).
    pub fn positions(&self) -> &[JointVector] {
        &self.q
    }

    /// All q-dot* (rad/s).
    pub fn velocities(&self) -> &[JointVector] {
        &self.qd
    }

    /// All q-ddot* (rad/s^2).
    pub fn accelerations(&self) -> &[JointVector] {
        &self.qdd
    }
}

/// Pose error e = (p* - p, log(R* R^T)) in world axes (m, rad).
pub fn pose_error(target: &Isometry3<f64>, actual: &Isometry3<f64>) -> Vector6<f64> {
    let dp = target.translation.vector - actual.translation.vector;
    let dr: UnitQuaternion<f64> = target.rotation * actual.rotation.inverse();
    let w = dr.scaled_axis();
    Vector6::new(dp.x, dp.y, dp.z, w.x, w.y, w.z)
}

/// The damped pseudo-inverse `J^T (J J^T + lambda^2 I)^-1` (7 x 6).
fn damped_pinv(j: &nalgebra::SMatrix<f64, 6, NQ>, damping: f64) -> nalgebra::SMatrix<f64, NQ, 6> {
    let jjt = j * j.transpose() + Matrix6::identity() * (damping * damping);
    match jjt.cholesky() {
        Some(c) => j.transpose() * c.inverse(),
        None => nalgebra::SMatrix::<f64, NQ, 6>::zeros(),
    }
}

/// Solves the position-level IK for the object pose `target`, starting from `q_init`.
///
/// The first iteration adds the null-space step `(I - J^+ J) k_0 (q_rest - q)` (when
/// `q_rest` is given), the following ones are pure damped Newton steps, so the task converges
/// to the tolerance while the posture is pulled a little per call. Returns the
/// configuration, the remaining pose error norm and the iterations. Allocation-free.
pub fn solve_pose(
    system: &TraySystem,
    ws: &mut crate::robot::Workspace<NQ>,
    target: &Isometry3<f64>,
    q_init: &JointVector,
    q_rest: Option<&JointVector>,
    settings: &IkSettings,
) -> (JointVector, f64, usize) {
    let chain = system.chain();
    let lo = chain
        .position_lower_limits()
        .add_scalar(settings.joint_limit_margin);
    let hi = chain
        .position_upper_limits()
        .add_scalar(-settings.joint_limit_margin);
    let mut q = *q_init;
    let mut err = f64::INFINITY;
    for it in 0..settings.max_iterations {
        let fk = system.object_kinematics(ws, &q, &JointVector::zeros());
        let e = pose_error(target, &fk.placement);
        err = e.norm();
        if err < settings.tolerance {
            return (q, err, it);
        }
        let mut dq = damped_pinv(&fk.jacobian, settings.damping) * e;
        if let (0, Some(rest)) = (it, q_rest) {
            dq += null_space_projector(&fk.jacobian) * (rest - q) * settings.null_space_gain;
        }
        q += dq;
        q = q.zip_zip_map(&lo, &hi, |v, l, h| v.clamp(l.min(h), h.max(l)));
    }
    let fk = system.object_pose(ws, &q);
    err = err.min(pose_error(target, &fk).norm());
    (q, err, settings.max_iterations)
}

/// The null-space projector `I - J^+ J` (undamped pseudo-inverse; J has full row rank away
/// from singularities).
fn null_space_projector(j: &nalgebra::SMatrix<f64, 6, NQ>) -> JointMatrix {
    JointMatrix::identity() - damped_pinv(j, 1e-9) * j
}

/// Tray level start configuration: [`level_configuration`] of the documented guess
/// [`START_CONFIGURATION`].
pub fn level_start_configuration(system: &TraySystem) -> Result<JointVector, IkError> {
    level_configuration(
        system,
        &JointVector::from_column_slice(&START_CONFIGURATION),
    )
}

/// The IK of `guess` with the target orientation level (tray normal up, yaw kept) at the
/// guess's object position: the tray-level configuration next to a rounded guess.
pub fn level_configuration(
    system: &TraySystem,
    guess: &JointVector,
) -> Result<JointVector, IkError> {
    let mut ws = system.workspace();
    let pose = system.object_pose(&mut ws, guess);
    let (_, _, yaw) = pose.rotation.euler_angles();
    let target = Isometry3::from_parts(
        pose.translation,
        UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
    );
    let settings = IkSettings::default();
    let (q, err, iterations) = solve_pose(system, &mut ws, &target, guess, None, &settings);
    if err > 1e-8 {
        return Err(IkError::NotConverged {
            time: 0.0,
            error: err,
            iterations,
        });
    }
    Ok(q)
}

/// Joint references along `trajectory` on the grid `t_i = i dt`, `i = 0 ..= ceil(T / dt) +
/// extra`, starting the Newton iterations at `q_start` (see the module docs).
///
/// `extra` grid points past the end (the end pose at rest) let the MPC's horizon run beyond
/// the trajectory. Allocates the three reference vectors. Errors when a grid point is not
/// reached to `1e-6` (m / rad).
pub fn joint_reference(
    system: &TraySystem,
    trajectory: &impl Trajectory,
    q_start: &JointVector,
    dt: f64,
    extra: usize,
    settings: &IkSettings,
) -> Result<JointReference, IkError> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(IkError::InvalidSetting {
            name: "dt",
            reason: "must be finite and positive",
        });
    }
    if !(settings.damping >= 0.0 && settings.max_iterations > 0) {
        return Err(IkError::InvalidSetting {
            name: "damping / max_iterations",
            reason: "damping must be >= 0 and max_iterations >= 1",
        });
    }
    let n = (trajectory.duration() / dt - 1e-9).ceil().max(0.0) as usize + 1 + extra;
    let mut ws = system.workspace();
    let mut q_prev = *q_start;
    let (mut qs, mut qds, mut qdds) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    let mut max_err: f64 = 0.0;
    for i in 0..n {
        let t = i as f64 * dt;
        let s = trajectory.sample(t);
        let (q, err, iterations) =
            solve_pose(system, &mut ws, &s.pose(), &q_prev, Some(q_start), settings);
        if err > 1e-6 {
            return Err(IkError::NotConverged {
                time: t,
                error: err,
                iterations,
            });
        }
        max_err = max_err.max(err);
        let fk = system.object_kinematics(&mut ws, &q, &JointVector::zeros());
        let pinv = damped_pinv(&fk.jacobian, settings.damping.min(1e-6));
        // The posture pull of the next grid point, as a velocity, keeps q-dot* = d q*/dt.
        let qd = pinv * s.twist()
            + null_space_projector(&fk.jacobian) * (q_start - q) * (settings.null_space_gain / dt);
        let fk = system.object_kinematics(&mut ws, &q, &qd);
        // Its derivative: d/dt of the pull term, with the projector's rate neglected.
        let qdd = pinv * (s.twist_derivative() - fk.acceleration_bias)
            - null_space_projector(&fk.jacobian) * qd * (settings.null_space_gain / dt);
        qs.push(q);
        qds.push(qd);
        qdds.push(qdd);
        q_prev = q;
    }
    Ok(JointReference {
        dt,
        q: qs,
        qd: qds,
        qdd: qdds,
        max_pose_error: max_err,
    })
}

/// The world-frame z axis of the tray normal at `pose` (for level checks).
pub fn tray_normal(pose: &Isometry3<f64>) -> Vector3<f64> {
    pose.rotation * Vector3::z()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::object::Cuboid;
    use crate::trajectory::{Rectangle, RectangleParams};

    fn system() -> TraySystem {
        TraySystem::iiwa14(Cuboid::paper()).unwrap()
    }

    #[test]
    fn start_configurations_are_level_and_in_front() {
        let sys = system();
        let lemniscate = JointVector::from_column_slice(&LEMNISCATE_START_CONFIGURATION);
        for (guess, x_range) in [
            (
                JointVector::from_column_slice(&START_CONFIGURATION),
                (0.65, 0.75),
            ),
            (lemniscate, (0.5, 0.6)),
        ] {
            let q = level_configuration(&sys, &guess).unwrap();
            let mut ws = sys.workspace();
            let pose = sys.object_pose(&mut ws, &q);
            assert!((tray_normal(&pose) - Vector3::z()).norm() < 1e-8);
            let p = pose.translation.vector;
            assert!(p.x > x_range.0 && p.x < x_range.1, "object x = {}", p.x);
            assert!(p.y.abs() < 1e-6 && p.z > 0.7 && p.z < 1.2, "{p:?}");
            assert!(
                (q - guess).amax() < 0.1,
                "level pose far from the documented guess: {q:?}"
            );
            let (lo, hi) = (
                sys.chain().position_lower_limits(),
                sys.chain().position_upper_limits(),
            );
            assert!((0..NQ).all(|j| q[j] - lo[j] > 0.35 && hi[j] - q[j] > 0.35));
        }
        assert_eq!(
            level_start_configuration(&sys).unwrap(),
            level_configuration(&sys, &JointVector::from_column_slice(&START_CONFIGURATION))
                .unwrap()
        );
    }

    #[test]
    fn reference_tracks_the_rectangle_with_consistent_rates() {
        let sys = system();
        let q0 = level_start_configuration(&sys).unwrap();
        let mut ws = sys.workspace();
        let start = sys.object_pose(&mut ws, &q0);
        let rect = Rectangle::new(RectangleParams {
            start,
            yaw: std::f64::consts::FRAC_PI_2,
            side_a: crate::sim::scenario::RECTANGLE_SIDE_A,
            side_b: crate::sim::scenario::RECTANGLE_SIDE_B,
            ..RectangleParams::default()
        })
        .unwrap();
        let dt = 0.008;
        let r = joint_reference(&sys, &rect, &q0, dt, 10, &IkSettings::default()).unwrap();
        assert_eq!(r.len(), (4.5f64 / dt).ceil() as usize + 11);
        assert!(r.max_pose_error() < 1e-8);
        let lo = sys.chain().position_lower_limits();
        let hi = sys.chain().position_upper_limits();
        for i in 0..r.len() {
            let (q, qd, _) = r.at(i);
            let s = rect.sample(i as f64 * dt);
            let fk = sys.object_kinematics(&mut ws, &q, &qd);
            assert!(
                pose_error(&s.pose(), &fk.placement).norm() < 1e-8,
                "pose at {i}"
            );
            assert!((fk.velocity - s.twist()).norm() < 1e-5, "twist at {i}");
            assert!((0..NQ).all(|j| q[j] > lo[j] && q[j] < hi[j]));
        }
        // q-dot* is the time derivative of q* (central differences on the grid: O(dt^2)
        // except next to the trajectory's acceleration jumps, where the difference quotient
        // is off by about dt |jump of q-ddot| / 4), and q-ddot* that of q-dot*.
        let (mut worst_v, mut mean_v): (f64, f64) = (0.0, 0.0);
        for i in 1..r.len() - 1 {
            let fd = (r.positions()[i + 1] - r.positions()[i - 1]) / (2.0 * dt);
            let e = (fd - r.velocities()[i]).amax();
            worst_v = worst_v.max(e);
            mean_v += e / (r.len() - 2) as f64;
        }
        assert!(worst_v < 1.5e-2, "q-dot* vs d q*/dt: worst {worst_v}");
        assert!(mean_v < 1e-3, "q-dot* vs d q*/dt: mean {mean_v}");
        // q-ddot* realises the desired object acceleration exactly (task space) ...
        for i in 0..r.len() {
            let (q, qd, qdd) = r.at(i);
            let s = rect.sample(i as f64 * dt);
            let fk = sys.object_kinematics(&mut ws, &q, &qd);
            let a = fk.jacobian * qdd + fk.acceleration_bias;
            assert!(
                (a - s.twist_derivative()).norm() < 1e-4,
                "acceleration at {i}"
            );
        }
        // ... and is the rate of q-dot* up to the neglected rate of the null-space projector
        // in the posture term (q-ddot* jumps with the trapezoidal profiles: median error).
        let mut e_a: Vec<f64> = (1..r.len() - 1)
            .map(|i| {
                let fd = (r.velocities()[i + 1] - r.velocities()[i - 1]) / (2.0 * dt);
                (fd - r.accelerations()[i]).amax()
            })
            .collect();
        e_a.sort_by(f64::total_cmp);
        assert!(
            e_a[e_a.len() / 2] < 0.1,
            "median q-ddot* error {}",
            e_a[e_a.len() / 2]
        );
    }
}

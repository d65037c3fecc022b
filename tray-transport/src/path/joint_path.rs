//! The joint path q(s): the IK of the path geometry on a grid of the path coordinate s,
//! interpolated between grid points.

use crate::controller::system::{JointVector, TraySystem};
use crate::ik::{joint_reference, IkError, IkSettings};
use crate::trajectory::Trajectory;

/// The grid step (s) for which the IK's per-point null-space gain is given: the default
/// 0.02 per point pulls at 2.5 per second of s.
pub const NULL_SPACE_GAIN_STEP: f64 = 0.008;

/// q(s), q'(s) = dq/ds and q''(s) = d^2q/ds^2 at one path coordinate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointPathSample {
    /// q(s) (rad).
    pub q: JointVector,
    /// q'(s) (rad per unit of s).
    pub dq: JointVector,
    /// q''(s) (rad per unit of s squared).
    pub ddq: JointVector,
}

/// The joint-space image of a path, on a uniform grid s_i = i h, i = 0..=n, S = n h.
///
/// Built from the IK of the path's nominal trajectory ([`crate::ik`]): with s the nominal
/// time, q(s) is the IK's q*(t = s), q'(s) its q-dot* and q''(s) its q-ddot* (the nominal
/// trajectory played at speed 1, so d/dt = d/ds). Between grid points q is the cubic
/// Hermite interpolant of (q_i, q'_i) and q' its derivative (so q' is exactly dq/ds of the
/// interpolant); q'' is interpolated linearly. Outside [0, S] the path is clamped to its end
/// points with zero derivatives (the path at rest). Allocated once (three `Vec`s of
/// 7-vectors); sampling is allocation-free.
#[derive(Debug, Clone)]
pub struct JointPath {
    h: f64,
    q: Vec<JointVector>,
    dq: Vec<JointVector>,
    ddq: Vec<JointVector>,
}

impl JointPath {
    /// The joint path of `nominal` (the trajectory at speed 1, its time is the path
    /// coordinate) on a uniform grid of step at most `step` that ends at the trajectory's
    /// end, the IK started at `q_start`. The IK's null-space gain (per grid point) is
    /// scaled by h / [`NULL_SPACE_GAIN_STEP`], so that the posture pull per unit of s is
    /// the same on every grid.
    pub fn from_trajectory(
        system: &TraySystem,
        nominal: &impl Trajectory,
        q_start: &JointVector,
        step: f64,
        ik: &IkSettings,
    ) -> Result<Self, IkError> {
        let duration = nominal.duration();
        let n = ((duration / step - 1e-9).ceil() as usize).max(1);
        let h = duration / n as f64;
        let ik = IkSettings {
            null_space_gain: ik.null_space_gain * h / NULL_SPACE_GAIN_STEP,
            ..*ik
        };
        let r = joint_reference(system, nominal, q_start, h, 0, &ik)?;
        Ok(Self {
            h,
            q: r.positions().to_vec(),
            dq: r.velocities().to_vec(),
            ddq: r.accelerations().to_vec(),
        })
    }

    /// A joint path from samples on the grid s_i = i `h`: q, q' and q'' at every grid point
    /// (at least two). Errors name the first inconsistency.
    pub fn from_samples(
        h: f64,
        q: Vec<JointVector>,
        dq: Vec<JointVector>,
        ddq: Vec<JointVector>,
    ) -> Result<Self, String> {
        if !(h.is_finite() && h > 0.0) {
            return Err(format!("grid step {h} is not finite and positive"));
        }
        if q.len() < 2 || dq.len() != q.len() || ddq.len() != q.len() {
            return Err(format!(
                "{} positions, {} first and {} second derivatives: need the same number, at least 2",
                q.len(),
                dq.len(),
                ddq.len()
            ));
        }
        let bad = q
            .iter()
            .chain(&dq)
            .chain(&ddq)
            .position(|v| !v.iter().all(|x| x.is_finite()));
        if let Some(i) = bad {
            return Err(format!("sample {} is not finite", i % q.len()));
        }
        Ok(Self { h, q, dq, ddq })
    }

    /// Grid step h (units of s).
    pub fn step(&self) -> f64 {
        self.h
    }

    /// Number of grid points n + 1.
    pub fn len(&self) -> usize {
        self.q.len()
    }

    /// Whether the grid is empty (never for a constructed path).
    pub fn is_empty(&self) -> bool {
        self.q.is_empty()
    }

    /// Path length S = n h: the end of the path coordinate.
    pub fn length(&self) -> f64 {
        (self.q.len() - 1) as f64 * self.h
    }

    /// s of grid point `i`.
    pub fn grid_point(&self, i: usize) -> f64 {
        i as f64 * self.h
    }

    /// The sample stored at grid point `i` (clamped to the last).
    pub fn at_grid(&self, i: usize) -> JointPathSample {
        let i = i.min(self.q.len() - 1);
        JointPathSample {
            q: self.q[i],
            dq: self.dq[i],
            ddq: self.ddq[i],
        }
    }

    /// Segment index and local coordinate t in [0, 1] of `s`, or `None` outside (0, S).
    pub(crate) fn locate(&self, s: f64) -> Option<(usize, f64)> {
        let n = self.q.len() - 1;
        if s.is_nan() || s <= 0.0 || n == 0 {
            return None;
        }
        let x = s / self.h;
        if x >= n as f64 {
            return None;
        }
        let i = (x.floor() as usize).min(n - 1);
        Some((i, x - i as f64))
    }

    /// q(s), q'(s), q''(s) (see the type's docs). Allocation-free.
    pub fn sample(&self, s: f64) -> JointPathSample {
        let Some((i, t)) = self.locate(s) else {
            let end = if s > 0.0 { self.q.len() - 1 } else { 0 };
            return JointPathSample {
                q: self.q[end],
                dq: JointVector::zeros(),
                ddq: JointVector::zeros(),
            };
        };
        let h = self.h;
        let (q0, q1, d0, d1) = (&self.q[i], &self.q[i + 1], &self.dq[i], &self.dq[i + 1]);
        let (t2, t3) = (t * t, t * t * t);
        let h00 = 2.0 * t3 - 3.0 * t2 + 1.0;
        let h10 = t3 - 2.0 * t2 + t;
        let h01 = -2.0 * t3 + 3.0 * t2;
        let h11 = t3 - t2;
        let q = q0 * h00 + d0 * (h * h10) + q1 * h01 + d1 * (h * h11);
        let g00 = (6.0 * t2 - 6.0 * t) / h;
        let g10 = 3.0 * t2 - 4.0 * t + 1.0;
        let g01 = (-6.0 * t2 + 6.0 * t) / h;
        let g11 = 3.0 * t2 - 2.0 * t;
        let dq = q0 * g00 + d0 * g10 + q1 * g01 + d1 * g11;
        let ddq = self.ddq[i] * (1.0 - t) + self.ddq[i + 1] * t;
        JointPathSample { q, dq, ddq }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::object::Cuboid;
    use crate::sim::{desired_trajectory, start_configuration, TrajectoryKind};

    #[test]
    fn interpolation_matches_the_grid_and_is_consistent() {
        let sys = TraySystem::iiwa14(Cuboid::paper()).unwrap();
        let kind = TrajectoryKind::Lemniscate;
        let q0 = start_configuration(&sys, &kind).unwrap();
        let mut ws = sys.workspace();
        let start = sys.object_pose(&mut ws, &q0);
        let traj = desired_trajectory(&kind, &start, 1.0).unwrap();
        let path =
            JointPath::from_trajectory(&sys, &traj, &q0, 0.008, &IkSettings::default()).unwrap();
        assert!((path.length() - traj.duration()).abs() < 1e-9);
        assert!(path.step() <= 0.008 && path.step() > 0.0079);
        for i in [0, 1, 100, path.len() - 2] {
            let a = path.sample(path.grid_point(i) + 1e-12);
            assert!((a.q - path.at_grid(i).q).amax() < 1e-9, "grid point {i}");
        }
        // q' is the derivative of q.
        let h = 1e-6;
        for k in 1..40 {
            let s = k as f64 * 0.1371;
            let (m, c, p) = (path.sample(s - h), path.sample(s), path.sample(s + h));
            assert!(((p.q - m.q) / (2.0 * h) - c.dq).amax() < 1e-7, "q' at {s}");
        }
        // q'' is the IK's q-ddot*: the path's task acceleration, exact at the grid points
        // (its null-space part neglects the projector's rate, so it is not exactly dq'/ds).
        for i in (0..path.len()).step_by(37) {
            let p = path.at_grid(i);
            let fk = sys.object_kinematics(&mut ws, &p.q, &p.dq);
            let a = fk.jacobian * p.ddq + fk.acceleration_bias;
            let want = traj.sample(path.grid_point(i)).twist_derivative();
            assert!((a - want).norm() < 1e-4, "task acceleration at {i}");
        }
        // Clamped outside the path.
        let end = path.sample(path.length() + 1.0);
        assert_eq!(end.q, path.at_grid(path.len() - 1).q);
        assert_eq!(end.dq, JointVector::zeros());
        assert_eq!(path.sample(-1.0).q, path.at_grid(0).q);
    }
}

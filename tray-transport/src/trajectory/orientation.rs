//! Orientation along a trajectory: constant, or slerp'd between timed waypoints.

use nalgebra::{UnitQuaternion, Vector3};

use super::TimeLaw;

/// Orientation R(t) with its world-frame angular velocity and acceleration.
///
/// Between two waypoints the rotation is a slerp about the fixed world axis of the relative
/// rotation R_{i+1} R_i^T (shortest way, angle <= pi), with the fraction following a quintic
/// time law on the segment: angular velocity and acceleration are continuous and zero at each
/// waypoint (the tray's attitude comes to rest at every orientation waypoint).
#[derive(Clone, Debug, PartialEq)]
pub enum OrientationProfile {
    /// The same orientation at all times.
    Constant(UnitQuaternion<f64>),
    /// Timed orientations (strictly increasing times \[s\], at least 2).
    Waypoints {
        /// Waypoint times \[s\], strictly increasing.
        times: Vec<f64>,
        /// Orientation at each waypoint.
        orientations: Vec<UnitQuaternion<f64>>,
        /// Scaled rotation axis (angle * unit axis) from waypoint i to i+1, world frame \[rad\];
        /// one fewer than the waypoints.
        rotations: Vec<Vector3<f64>>,
    },
}

impl OrientationProfile {
    /// Builds the slerp profile from timed orientations; the inputs must have the same
    /// length >= 2 and strictly increasing times (checked by the caller). Allocates three
    /// vectors once.
    pub fn from_waypoints(times: Vec<f64>, orientations: Vec<UnitQuaternion<f64>>) -> Self {
        let rotations = orientations
            .windows(2)
            .map(|w| {
                let rel = w[1] * w[0].inverse();
                // Shortest way: the quaternion with non-negative scalar part.
                let rel = if rel.w < 0.0 {
                    UnitQuaternion::new_unchecked(-rel.into_inner())
                } else {
                    rel
                };
                rel.scaled_axis()
            })
            .collect();
        Self::Waypoints {
            times,
            orientations,
            rotations,
        }
    }

    /// Orientation, angular velocity [rad/s] and angular acceleration [rad/s^2] (world
    /// frame) at time `t` \[s\]; holds the end orientations at rest outside the waypoint times.
    /// Allocation-free (binary search for the segment).
    pub fn sample(&self, t: f64) -> (UnitQuaternion<f64>, Vector3<f64>, Vector3<f64>) {
        match self {
            Self::Constant(q) => (*q, Vector3::zeros(), Vector3::zeros()),
            Self::Waypoints {
                times,
                orientations,
                rotations,
            } => {
                let n = times.len();
                if t <= times[0] {
                    return (orientations[0], Vector3::zeros(), Vector3::zeros());
                }
                if t >= times[n - 1] {
                    return (orientations[n - 1], Vector3::zeros(), Vector3::zeros());
                }
                let i = times
                    .partition_point(|&ti| ti <= t)
                    .saturating_sub(1)
                    .min(n - 2);
                let h = times[i + 1] - times[i];
                let s = TimeLaw::Quintic.sample(t - times[i], h);
                let w = rotations[i];
                let q = UnitQuaternion::from_scaled_axis(w * s.s) * orientations[i];
                (q, w * s.s_dot, w * s.s_ddot)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slerp_hits_waypoints_and_takes_the_short_way() {
        let q0 = UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3);
        let q1 = UnitQuaternion::from_euler_angles(0.4, 0.1, -0.5);
        // Same rotation as q1 with the opposite quaternion sign.
        let q1n = UnitQuaternion::new_unchecked(-q1.into_inner());
        let p = OrientationProfile::from_waypoints(vec![0.0, 1.0], vec![q0, q1n]);
        assert!(p.sample(0.0).0.angle_to(&q0) < 1e-12);
        assert!(p.sample(1.0).0.angle_to(&q1) < 1e-12);
        let (qm, ..) = p.sample(0.5);
        let half = q0.angle_to(&q1) * 0.5;
        assert!((qm.angle_to(&q0) - half).abs() < 1e-9);
    }

    #[test]
    fn angular_velocity_matches_finite_difference() {
        let q0 = UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3);
        let q1 = UnitQuaternion::from_euler_angles(0.4, 0.1, -0.5);
        let q2 = UnitQuaternion::from_euler_angles(-0.3, 0.2, 0.9);
        let p = OrientationProfile::from_waypoints(vec![0.0, 0.7, 2.0], vec![q0, q1, q2]);
        let h = 1e-6;
        for k in 1..40 {
            let t = k as f64 * 0.049;
            let (qa, wa, _) = p.sample(t - h);
            let (qc, wc, ac) = p.sample(t);
            let (qb, wb, _) = p.sample(t + h);
            let w_fd = (qb * qa.inverse()).scaled_axis() / (2.0 * h);
            assert!((wc - w_fd).norm() < 1e-6, "t={t}: {wc} vs {w_fd}");
            assert!((ac - (wb - wa) / (2.0 * h)).norm() < 1e-4);
            assert!(qc.angle_to(&qa) < 1e-3);
        }
    }
}

/// Any trajectory's path with its orientation replaced by an [`OrientationProfile`].
///
/// The rectangle and the lemniscate keep the tray level (constant orientation); this wrapper
/// lets a caller slerp the tray through timed orientations along any path. Times of the
/// profile are the trajectory's times \[s\].
#[derive(Clone, Debug)]
pub struct WithOrientation<T> {
    inner: T,
    orientation: OrientationProfile,
}

impl<T: super::Trajectory> WithOrientation<T> {
    /// Wraps `inner`, taking the orientation (and angular rates) from `orientation`.
    pub fn new(inner: T, orientation: OrientationProfile) -> Self {
        Self { inner, orientation }
    }

    /// The wrapped trajectory.
    pub fn inner(&self) -> &T {
        &self.inner
    }
}

impl<T: super::Trajectory> super::Trajectory for WithOrientation<T> {
    fn sample(&self, t: f64) -> super::PoseSample {
        let mut s = self.inner.sample(t);
        let (q, w, a) = self.orientation.sample(t);
        s.orientation = q;
        s.angular_velocity = w;
        s.angular_acceleration = a;
        s
    }

    fn duration(&self) -> f64 {
        self.inner.duration()
    }
}

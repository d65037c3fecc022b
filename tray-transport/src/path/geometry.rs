//! The path geometry p(s), R(s): the desired object poses along the path coordinate, and
//! the distance of a point from the path.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use crate::trajectory::Trajectory;

/// The desired object pose along the path, sampled densely from the nominal trajectory.
///
/// Poses at s_j = j h_g (h_g the sampling step), interpolated linearly in position and by
/// slerp in orientation; the distance of a point from the path is its distance from the
/// polyline through the sampled positions (the chord error of the sampling is below
/// h_g^2 |p''| / 8, under 0.01 mm for the shipped trajectories at the default step).
/// Allocated once; queries are allocation-free.
#[derive(Debug, Clone)]
pub struct PathGeometry {
    h: f64,
    positions: Vec<Vector3<f64>>,
    orientations: Vec<UnitQuaternion<f64>>,
}

impl PathGeometry {
    /// Samples `nominal` (its time is the path coordinate) on [0, `length`] with step about
    /// `step` (a whole number of steps).
    pub fn new(nominal: &impl Trajectory, length: f64, step: f64) -> Self {
        let n = ((length / step).ceil() as usize).max(1);
        let h = length / n as f64;
        let (mut positions, mut orientations) =
            (Vec::with_capacity(n + 1), Vec::with_capacity(n + 1));
        for j in 0..=n {
            let pose = nominal.sample(j as f64 * h);
            positions.push(pose.position);
            orientations.push(pose.orientation);
        }
        Self {
            h,
            positions,
            orientations,
        }
    }

    /// Path length S.
    pub fn length(&self) -> f64 {
        (self.positions.len() - 1) as f64 * self.h
    }

    /// The desired pose at `s` (clamped to [0, S]).
    pub fn pose(&self, s: f64) -> Isometry3<f64> {
        let n = self.positions.len() - 1;
        if n == 0 {
            return Isometry3::from_parts(
                Translation3::from(self.positions[0]),
                self.orientations[0],
            );
        }
        let (i, t) = super::grid_interval(s, self.h, n);
        let p = self.positions[i] * (1.0 - t) + self.positions[i + 1] * t;
        let r = self.orientations[i]
            .try_slerp(&self.orientations[i + 1], t, 1e-12)
            .unwrap_or(self.orientations[i]);
        Isometry3::from_parts(Translation3::from(p), r)
    }

    /// The distance (m) of `point` from the path, and the path coordinate of the closest
    /// point. Scans every segment (the path may cross itself, as the lemniscate does).
    pub fn distance(&self, point: &Point3<f64>) -> (f64, f64) {
        let x = point.coords;
        let mut best = (f64::INFINITY, 0.0);
        for (j, w) in self.positions.windows(2).enumerate() {
            let d = w[1] - w[0];
            let len2 = d.norm_squared();
            let t = if len2 > 0.0 {
                ((x - w[0]).dot(&d) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let dist = (w[0] + d * t - x).norm();
            if dist < best.0 {
                best = (dist, (j as f64 + t) * self.h);
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trajectory::{Rectangle, RectangleParams};

    #[test]
    fn distance_to_a_rectangle_side_and_poses() {
        let rect = Rectangle::new(RectangleParams::default()).unwrap();
        let g = PathGeometry::new(&rect, rect.duration(), 0.002);
        assert!((g.length() - rect.duration()).abs() < 1e-12);
        // The first side runs along +x from the origin (0.3 m): a point 5 cm off its middle.
        let (d, s) = g.distance(&Point3::new(0.15, -0.05, 0.0));
        assert!((d - 0.05).abs() < 1e-6, "{d}");
        let p = g.pose(s).translation.vector;
        assert!((p - Vector3::new(0.15, 0.0, 0.0)).norm() < 1e-6);
        assert!((g.pose(-1.0).translation.vector).norm() < 1e-12);
        let on = rect.sample(1.234).position;
        assert!(g.distance(&Point3::from(on)).0 < 1e-5);
    }
}

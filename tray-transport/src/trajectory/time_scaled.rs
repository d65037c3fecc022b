//! The speed factor: a trajectory played faster or slower.

use super::{positive, PoseSample, Trajectory, TrajectoryError};

/// A trajectory time-scaled by a speed factor `f`: x'(t) = x(f t).
///
/// Factor 2 plays the path twice as fast: the duration halves, velocities double,
/// accelerations grow by 4 and jerks by 8 (angular quantities alike).
#[derive(Clone, Debug)]
pub struct TimeScaled<T> {
    inner: T,
    factor: f64,
}

impl<T: Trajectory> TimeScaled<T> {
    /// Wraps `inner` with speed factor `factor` (finite, > 0).
    pub fn new(inner: T, factor: f64) -> Result<Self, TrajectoryError> {
        positive("speed_factor", factor)?;
        Ok(Self { inner, factor })
    }

    /// The speed factor f.
    pub fn factor(&self) -> f64 {
        self.factor
    }

    /// The unscaled trajectory.
    pub fn inner(&self) -> &T {
        &self.inner
    }
}

impl<T: Trajectory> Trajectory for TimeScaled<T> {
    fn sample(&self, t: f64) -> PoseSample {
        let f = self.factor;
        let s = self.inner.sample(t * f);
        PoseSample {
            time: s.time / f,
            position: s.position,
            velocity: s.velocity * f,
            acceleration: s.acceleration * (f * f),
            jerk: s.jerk * (f * f * f),
            orientation: s.orientation,
            angular_velocity: s.angular_velocity * f,
            angular_acceleration: s.angular_acceleration * (f * f),
        }
    }

    fn duration(&self) -> f64 {
        self.inner.duration() / self.factor
    }
}

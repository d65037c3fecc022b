//! The path: a desired trajectory's geometry, parameterised by a path coordinate s.
//!
//! The path coordinate is the trajectory's nominal time: s in [0, S] with S its duration at
//! speed 1, so the path speed s-dot = ds/dt is the time-scaling
//! rate and the commanded speed factor f of `--speed` is s-dot = f. The geometry p(s), R(s)
//! is the nominal trajectory's pose at t = s; a closed loop that follows the path at any
//! s-dot >= 0 stays on the same geometric path.
//!
//! - [`JointPath`]: q(s), q'(s), q''(s), the IK of the geometry;
//! - [`PathDynamics`]: tau and the object wrench along the path as a(s) s-ddot + b(s) s-dot^2
//!   + c(s) (TOPP's second-order form), for the planner and the controller's references;
//! - [`PathGeometry`]: the poses along the path and the distance of a point from it.

mod dynamics;
mod geometry;
mod joint_path;

pub use dynamics::{coefficients_at, PathDynamics, PathDynamicsSample};
pub use geometry::PathGeometry;
pub use joint_path::{JointPath, JointPathSample, NULL_SPACE_GAIN_STEP};

use crate::controller::system::{JointVector, SystemError, TraySystem};
use crate::ik::{IkError, IkSettings};
use crate::trajectory::Trajectory;

/// The interval of a uniform grid s_i = i h (i = 0..=n) holding `s`, and the position in
/// it: `(i, t)` with s = (i + t) h, `i < n`, `t` in [0, 1]; `s` clamped to [0, n h] (NaN
/// counts as 0). For n = 0, `(0, 0)`.
pub(crate) fn grid_interval(s: f64, h: f64, n: usize) -> (usize, f64) {
    if n == 0 {
        return (0, 0.0);
    }
    let x = if s.is_nan() {
        0.0
    } else {
        (s / h).clamp(0.0, n as f64)
    };
    let i = (x.floor() as usize).min(n - 1);
    (i, x - i as f64)
}

/// Why a path could not be built.
#[derive(Debug, thiserror::Error)]
pub enum PathError {
    /// The IK of the path failed.
    #[error(transparent)]
    Ik(#[from] IkError),
    /// The robot/object model failed along the path.
    #[error(transparent)]
    System(#[from] SystemError),
    /// A setting is out of range.
    #[error("invalid path setting `{name}` = {value}: {reason}")]
    InvalidSetting {
        /// Setting name.
        name: &'static str,
        /// Offending value.
        value: f64,
        /// The valid range.
        reason: &'static str,
    },
}

/// A path of the tray: its joint path, path dynamics and geometry, all on one grid of s.
///
/// Built once before a run (the IK and one rigid-body evaluation per grid point); every
/// query is allocation-free.
#[derive(Debug, Clone)]
pub struct TrayPath {
    joints: JointPath,
    dynamics: PathDynamics,
    geometry: PathGeometry,
}

impl TrayPath {
    /// The path of `nominal` (the trajectory at speed 1) for `system`, the IK started at
    /// `q_start`, on a uniform grid of step at most `step` (units of s) ending at S, with
    /// the joint damping `damping` in the torque coefficients.
    pub fn new(
        system: &TraySystem,
        nominal: &impl Trajectory,
        q_start: &JointVector,
        step: f64,
        damping: &JointVector,
    ) -> Result<Self, PathError> {
        if !(step.is_finite() && step > 0.0) {
            return Err(PathError::InvalidSetting {
                name: "step",
                value: step,
                reason: "must be finite and positive",
            });
        }
        let joints =
            JointPath::from_trajectory(system, nominal, q_start, step, &IkSettings::default())?;
        let dynamics = PathDynamics::new(system, &joints, damping)?;
        let geometry = PathGeometry::new(nominal, joints.length(), (step / 4.0).min(0.002));
        Ok(Self {
            joints,
            dynamics,
            geometry,
        })
    }

    /// A path from a given joint path (see [`JointPath::from_samples`]) and geometry, with
    /// the joint damping `damping` in the torque coefficients.
    pub fn from_parts(
        system: &TraySystem,
        joints: JointPath,
        geometry: PathGeometry,
        damping: &JointVector,
    ) -> Result<Self, PathError> {
        let dynamics = PathDynamics::new(system, &joints, damping)?;
        Ok(Self {
            joints,
            dynamics,
            geometry,
        })
    }

    /// Path length S (the end of the path coordinate).
    pub fn length(&self) -> f64 {
        self.joints.length()
    }

    /// The joint path q(s).
    pub fn joints(&self) -> &JointPath {
        &self.joints
    }

    /// The path dynamics coefficients.
    pub fn dynamics(&self) -> &PathDynamics {
        &self.dynamics
    }

    /// The geometry p(s), R(s).
    pub fn geometry(&self) -> &PathGeometry {
        &self.geometry
    }
}

#[cfg(test)]
mod tests {
    use super::grid_interval;

    #[test]
    fn grid_interval_locates_and_clamps() {
        let (i, t) = grid_interval(0.25, 0.1, 5);
        assert_eq!(i, 2);
        assert!((t - 0.5).abs() < 1e-12);
        // The last grid point belongs to the last interval, at its end.
        assert_eq!(grid_interval(0.5, 0.1, 5), (4, 1.0));
        // Outside [0, n h] and NaN clamp to the ends.
        assert_eq!(grid_interval(-1.0, 0.1, 5), (0, 0.0));
        assert_eq!(grid_interval(9.0, 0.1, 5), (4, 1.0));
        assert_eq!(grid_interval(f64::NAN, 0.1, 5), (0, 0.0));
        assert_eq!(grid_interval(0.3, 0.1, 0), (0, 0.0));
    }
}

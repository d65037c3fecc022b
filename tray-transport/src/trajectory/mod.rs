//! Desired object pose trajectories x_o*(t) for the tray controller (paper section III).
//!
//! Every trajectory gives, at any time `t` in seconds, the desired object pose and its
//! derivatives as a [`PoseSample`]: position p(t) \[m\], velocity [m/s], acceleration [m/s^2] and
//! jerk [m/s^3], orientation R(t) with angular velocity [rad/s] and angular acceleration
//! [rad/s^2]. All vectors are expressed in the world frame (z up). Sampling never allocates;
//! every constructor allocates at most once (the CSV waypoints) and validates its parameters.
//!
//! Kinds:
//! - [`Rectangle`]: the rectangle in the horizontal plane with three via points and trapezoidal
//!   velocity profiles (the paper's Fig. 4),
//! - [`Lemniscate`]: the figure-eight in a vertical plane from a periodic cubic B-spline
//!   (the paper's Fig. 5),
//! - [`WaypointTrajectory`]: any path read from a CSV of timed waypoints,
//! - [`TimeScaled`]: a speed factor applied to any of them,
//! - [`WithOrientation`]: any of them with the orientation slerp'd through timed waypoints.
//!
//! Outside `[0, duration()]` a trajectory holds its end pose at rest (zero derivatives).

mod lemniscate;
mod orientation;
mod rectangle;
mod time_law;
mod time_scaled;
mod waypoints;

pub use lemniscate::{Lemniscate, LemniscateParams, LEMNISCATE_CONTROL_POINTS};
pub use orientation::{OrientationProfile, WithOrientation};
pub use rectangle::{CornerMode, Rectangle, RectangleParams};
pub use time_law::{TimeLaw, TimeLawSample};
pub use time_scaled::TimeScaled;
pub use waypoints::WaypointTrajectory;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// The desired object pose and its time derivatives at one instant.
///
/// Units SI; all vectors in the world frame. `angular_velocity` is the world-frame angular
/// velocity omega with dR/dt = \[omega\]x R, `angular_acceleration` its time derivative.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseSample {
    /// Time of the sample \[s\], clamped to `[0, duration]`.
    pub time: f64,
    /// Object position p(t) \[m\].
    pub position: Vector3<f64>,
    /// Linear velocity dp/dt [m/s].
    pub velocity: Vector3<f64>,
    /// Linear acceleration d^2p/dt^2 [m/s^2].
    pub acceleration: Vector3<f64>,
    /// Linear jerk d^3p/dt^3 [m/s^3] (piecewise; may jump where the acceleration has a kink).
    pub jerk: Vector3<f64>,
    /// Object orientation R(t) (object frame to world frame).
    pub orientation: UnitQuaternion<f64>,
    /// Angular velocity omega [rad/s], world frame.
    pub angular_velocity: Vector3<f64>,
    /// Angular acceleration d omega/dt [rad/s^2], world frame.
    pub angular_acceleration: Vector3<f64>,
}

impl PoseSample {
    /// A sample at rest at `pose` (all derivatives zero).
    pub fn at_rest(time: f64, pose: &Isometry3<f64>) -> Self {
        Self {
            time,
            position: pose.translation.vector,
            velocity: Vector3::zeros(),
            acceleration: Vector3::zeros(),
            jerk: Vector3::zeros(),
            orientation: pose.rotation,
            angular_velocity: Vector3::zeros(),
            angular_acceleration: Vector3::zeros(),
        }
    }

    /// The pose as an isometry (object frame to world frame).
    pub fn pose(&self) -> Isometry3<f64> {
        Isometry3::from_parts(Translation3::from(self.position), self.orientation)
    }

    /// The 6D twist (linear velocity, angular velocity) stacked, world frame [m/s, rad/s].
    pub fn twist(&self) -> nalgebra::Vector6<f64> {
        let mut v = nalgebra::Vector6::zeros();
        v.fixed_rows_mut::<3>(0).copy_from(&self.velocity);
        v.fixed_rows_mut::<3>(3).copy_from(&self.angular_velocity);
        v
    }

    /// The 6D acceleration (linear, angular) stacked, world frame [m/s^2, rad/s^2].
    pub fn twist_derivative(&self) -> nalgebra::Vector6<f64> {
        let mut a = nalgebra::Vector6::zeros();
        a.fixed_rows_mut::<3>(0).copy_from(&self.acceleration);
        a.fixed_rows_mut::<3>(3)
            .copy_from(&self.angular_acceleration);
        a
    }
}

/// A desired object pose trajectory x_o*(t).
///
/// `sample` is allocation-free and total: times before 0 give the start pose at rest, times
/// after `duration()` the end pose at rest.
pub trait Trajectory {
    /// The desired pose and derivatives at time `t` \[s\].
    fn sample(&self, t: f64) -> PoseSample;
    /// Total duration \[s\] from the start at rest to the end at rest.
    fn duration(&self) -> f64;
}

impl<T: Trajectory + ?Sized> Trajectory for &T {
    fn sample(&self, t: f64) -> PoseSample {
        (**self).sample(t)
    }
    fn duration(&self) -> f64 {
        (**self).duration()
    }
}

impl<T: Trajectory + ?Sized> Trajectory for Box<T> {
    fn sample(&self, t: f64) -> PoseSample {
        (**self).sample(t)
    }
    fn duration(&self) -> f64 {
        (**self).duration()
    }
}

/// Standard gravity g [m/s^2], along -z of the world frame.
pub const GRAVITY: f64 = 9.81;

/// The smallest Coulomb friction coefficient that lets an object ride the trajectory rigidly.
///
/// A point-mass bound, evaluated at `samples` + 1 evenly spaced times: the contact force must
/// supply m (a - g); with the tray normal n = R(t) z_o, the required coefficient is
/// max_t ||(a - g) - ((a - g) . n) n|| / ((a - g) . n). Rotational inertia and the discrete
/// friction pyramid are ignored (the pyramid with k edges only allows mu cos(pi/k) in its
/// worst direction). Returns +inf if the normal force vanishes or turns negative (the
/// object lifts off). Use it with [`TimeScaled`] to find the speed factor at which an
/// unconstrained tracker must make the object slide.
pub fn required_friction(trajectory: &impl Trajectory, samples: usize) -> f64 {
    let d = trajectory.duration();
    let samples = samples.max(1);
    let mut mu: f64 = 0.0;
    for k in 0..=samples {
        let s = trajectory.sample(d * k as f64 / samples as f64);
        let specific = s.acceleration + Vector3::new(0.0, 0.0, GRAVITY);
        let n = s.orientation * Vector3::z();
        let normal = specific.dot(&n);
        if normal <= 0.0 {
            return f64::INFINITY;
        }
        mu = mu.max((specific - n * normal).norm() / normal);
    }
    mu
}

/// One of the trajectory kinds the CLI offers, without dynamic dispatch.
#[derive(Clone, Debug)]
pub enum DesiredTrajectory {
    /// The paper's rectangle (Fig. 4).
    Rectangle(Rectangle),
    /// The paper's lemniscate (Fig. 5).
    Lemniscate(Lemniscate),
    /// Timed waypoints read from CSV.
    Waypoints(WaypointTrajectory),
}

impl Trajectory for DesiredTrajectory {
    fn sample(&self, t: f64) -> PoseSample {
        match self {
            Self::Rectangle(r) => r.sample(t),
            Self::Lemniscate(l) => l.sample(t),
            Self::Waypoints(w) => w.sample(t),
        }
    }
    fn duration(&self) -> f64 {
        match self {
            Self::Rectangle(r) => r.duration(),
            Self::Lemniscate(l) => l.duration(),
            Self::Waypoints(w) => w.duration(),
        }
    }
}

/// Why a trajectory could not be built.
#[derive(Debug, thiserror::Error)]
pub enum TrajectoryError {
    /// A construction parameter is out of its valid range.
    #[error("invalid trajectory parameter `{name}` = {value}: {reason}")]
    InvalidParameter {
        /// Parameter name as in the params struct.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What the valid range is.
        reason: &'static str,
    },
    /// The waypoint file could not be opened or read.
    #[error("{source_name}: cannot read waypoint file: {error}")]
    Io {
        /// File path (or the name given to the reader).
        source_name: String,
        /// The underlying I/O error.
        #[source]
        error: std::io::Error,
    },
    /// The CSV is malformed (quoting, encoding) at a line.
    #[error("{source_name}:{line}: malformed CSV: {message}")]
    Csv {
        /// File path (or the name given to the reader).
        source_name: String,
        /// 1-based line number.
        line: u64,
        /// What the CSV parser reported.
        message: String,
    },
    /// A required column is missing from the header.
    #[error("{source_name}:{line}: missing column `{column}` (header must name t, x, y, z and optionally qw, qx, qy, qz)")]
    MissingColumn {
        /// File path (or the name given to the reader).
        source_name: String,
        /// 1-based line number of the header (the first line that is not a comment).
        line: u64,
        /// The missing column's name.
        column: &'static str,
    },
    /// The header names a column that is not known.
    #[error("{source_name}:{line}: column {index} `{column}` is not one of t, x, y, z, qw, qx, qy, qz (the first line that is not a `#` comment is the header)")]
    UnknownColumn {
        /// File path (or the name given to the reader).
        source_name: String,
        /// 1-based line number of the header.
        line: u64,
        /// 1-based column index.
        index: usize,
        /// The header text.
        column: String,
    },
    /// Only part of the quaternion columns are present.
    #[error(
        "{source_name}:{line}: orientation needs all of qw, qx, qy, qz; `{column}` is missing"
    )]
    PartialOrientation {
        /// File path (or the name given to the reader).
        source_name: String,
        /// 1-based line number of the header.
        line: u64,
        /// The first missing quaternion column.
        column: &'static str,
    },
    /// A row has a different number of fields than the header.
    #[error("{source_name}:{line}: {found} fields, but the header has {expected}")]
    FieldCount {
        /// File path (or the name given to the reader).
        source_name: String,
        /// 1-based line number.
        line: u64,
        /// Number of header columns.
        expected: usize,
        /// Number of fields on this line.
        found: usize,
    },
    /// A field is not a finite number.
    #[error("{source_name}:{line}: column {index} `{column}`: `{text}` is not a finite number")]
    BadNumber {
        /// File path (or the name given to the reader).
        source_name: String,
        /// 1-based line number.
        line: u64,
        /// 1-based column index.
        index: usize,
        /// Column name.
        column: String,
        /// The field's text.
        text: String,
    },
    /// Waypoint times must increase strictly.
    #[error("{source_name}:{line}: column {index} `t`: time {time} s is not after the previous waypoint's {previous} s")]
    NonMonotonicTime {
        /// File path (or the name given to the reader).
        source_name: String,
        /// 1-based line number.
        line: u64,
        /// 1-based column index of `t`.
        index: usize,
        /// This line's time \[s\].
        time: f64,
        /// The previous waypoint's time \[s\].
        previous: f64,
    },
    /// A quaternion has (near) zero norm.
    #[error("{source_name}:{line}: quaternion (qw, qx, qy, qz) has norm {norm}, cannot normalise")]
    ZeroQuaternion {
        /// File path (or the name given to the reader).
        source_name: String,
        /// 1-based line number.
        line: u64,
        /// The quaternion's norm.
        norm: f64,
    },
    /// Waypoint vectors given to [`WaypointTrajectory::new`] have different lengths.
    #[error("{what}: {found} entries, but there are {expected} waypoint times")]
    LengthMismatch {
        /// Which input ("positions" or "orientations").
        what: &'static str,
        /// Number of waypoint times.
        expected: usize,
        /// Number of entries given.
        found: usize,
    },
    /// Fewer than two waypoints.
    #[error("{source_name}: {count} waypoint(s); at least 2 are needed")]
    TooFewWaypoints {
        /// File path (or the name given to the reader).
        source_name: String,
        /// Number of waypoint rows read.
        count: usize,
    },
}

/// Checks that `value` is finite and strictly positive.
pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64, TrajectoryError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(TrajectoryError::InvalidParameter {
            name,
            value,
            reason: "must be finite and > 0",
        })
    }
}

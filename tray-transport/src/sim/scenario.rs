//! The paper's two trajectories placed in the iiwa's workspace, and CSV paths.
//!
//! Both start (and end) at the object's pose in the start configuration
//! ([`crate::ik::level_start_configuration`]: (0.560, 0, 0.907) m, identity orientation):
//!
//! - rectangle (Fig. 4): the trajectory module's default 0.3 m x 0.2 m, 4.5 s, 0.2 s
//!   acceleration time, blended via points; first side along +y (yaw = pi/2), then towards
//!   the base (-x), so the whole path stays inside the arm's reach;
//! - lemniscate (Fig. 5): a 0.66 m x 0.33 m figure-eight ([`LEMNISCATE_WIDTH`]), 5.5 s, in
//!   the vertical y-z plane facing the robot (plane normal x), centred at the start pose;
//! - a CSV of timed waypoints (absolute world positions, see
//!   [`crate::trajectory::WaypointTrajectory`]); its first waypoint should be the start pose
//!   above (the orientation defaults to the identity, which is the start orientation).
//!
//! Any of them is time-scaled by a speed factor.

use std::path::PathBuf;

use nalgebra::{Isometry3, Point3, Vector3};

use crate::trajectory::{
    DesiredTrajectory, Lemniscate, LemniscateParams, Rectangle, RectangleParams, TimeScaled,
    TrajectoryError, WaypointTrajectory,
};

/// Width of the lemniscate (m): the trajectory module's 0.6 m scaled by 1.1 so that joint 4's
/// velocity limit binds for part of the 5.5 s path (at 0.6 m it peaks at 97 % of the limit).
pub const LEMNISCATE_WIDTH: f64 = 0.66;

/// Height of the lemniscate (m), 0.3 m scaled by 1.1 as the width.
pub const LEMNISCATE_HEIGHT: f64 = 0.33;

/// Which desired trajectory.
#[derive(Debug, Clone, PartialEq)]
pub enum TrajectoryKind {
    /// The rectangle of Fig. 4.
    Rectangle,
    /// The lemniscate of Fig. 5.
    Lemniscate,
    /// Timed waypoints from a CSV file.
    Csv(PathBuf),
}

impl TrajectoryKind {
    /// A short name for titles and output directories.
    pub fn name(&self) -> String {
        match self {
            Self::Rectangle => "rectangle".into(),
            Self::Lemniscate => "lemniscate".into(),
            Self::Csv(p) => p
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "csv".into()),
        }
    }
}

/// The trajectory of `kind` starting at the object pose `start`, played at `speed`.
pub fn desired_trajectory(
    kind: &TrajectoryKind,
    start: &Isometry3<f64>,
    speed: f64,
) -> Result<TimeScaled<DesiredTrajectory>, TrajectoryError> {
    let inner = match kind {
        TrajectoryKind::Rectangle => {
            DesiredTrajectory::Rectangle(Rectangle::new(RectangleParams {
                start: *start,
                yaw: std::f64::consts::FRAC_PI_2,
                ..RectangleParams::default()
            })?)
        }
        TrajectoryKind::Lemniscate => {
            DesiredTrajectory::Lemniscate(Lemniscate::new(LemniscateParams {
                centre: Point3::from(start.translation.vector),
                orientation: start.rotation,
                normal: Vector3::x(),
                width: LEMNISCATE_WIDTH,
                height: LEMNISCATE_HEIGHT,
                ..LemniscateParams::default()
            })?)
        }
        TrajectoryKind::Csv(path) => {
            DesiredTrajectory::Waypoints(WaypointTrajectory::from_csv_path(path)?)
        }
    };
    TimeScaled::new(inner, speed)
}

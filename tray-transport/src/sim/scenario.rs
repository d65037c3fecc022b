//! The paper's two trajectories placed in the iiwa's workspace, and CSV paths.
//!
//! Each starts (and ends) at the object's pose in its start configuration
//! ([`start_configuration`], identity orientation, tray level):
//!
//! - rectangle (Fig. 4): from [`crate::ik::START_CONFIGURATION`], object at
//!   (0.695, 0, 0.933) m with the arm reaching forward nearly stretched; the trajectory
//!   module's 4.5 s, 0.2 s acceleration time, blended via points on a
//!   [`RECTANGLE_SIDE_A`] x [`RECTANGLE_SIDE_B`] rectangle: first 0.2 m along +y
//!   (yaw = pi/2), then 0.3 m towards the base (-x), back along -y and out along +x.
//!   Pulling the tray 0.3 m towards the base at the cruise speed of 0.233 m/s asks joint 4
//!   (the elbow) for about 1.3 times its 1.31 rad/s limit, so its velocity bound binds for
//!   part of both radial sides (about 9 % of the run), as in the paper's Fig. 4. Chosen
//!   from an IK scan of start poses (shoulder lean 0.2-1.0 rad, elbow -0.6 to -1.7 rad)
//!   and the eight ways to lay the rectangle from its start corner: from the lemniscate's
//!   start the rectangle peaks at 64 % of joint 4's limit in the reference (72 % in closed
//!   loop) and cannot bind; the placements that bind all pull the nearly stretched arm in;
//! - lemniscate (Fig. 5): from [`crate::ik::LEMNISCATE_START_CONFIGURATION`], object at
//!   (0.560, 0, 0.907) m; a 0.66 m x 0.33 m figure-eight ([`LEMNISCATE_WIDTH`]), 5.5 s, in
//!   the vertical y-z plane facing the robot (plane normal x), centred at the start pose;
//! - a CSV of timed waypoints (absolute world positions, see
//!   [`crate::trajectory::WaypointTrajectory`]): the arm starts where the object is at the
//!   first waypoint, in its orientation there (the identity, tray level, unless the file
//!   gives quaternions), the IK started from [`crate::ik::START_CONFIGURATION`]. (The
//!   shipped zigzag starts at the rectangle's start pose for the paper's object; a taller
//!   object has its centre of mass higher above the tray, and the arm starts lower.)
//!
//! Any of them is time-scaled by a speed factor.

use std::path::PathBuf;

use nalgebra::{Isometry3, Point3, Vector3};

use crate::controller::system::{JointVector, TraySystem};
use crate::ik::{
    level_configuration, level_start_configuration, solve_pose, IkError, IkSettings,
    LEMNISCATE_START_CONFIGURATION,
};
use crate::trajectory::Trajectory;
use crate::trajectory::{
    DesiredTrajectory, Lemniscate, LemniscateParams, Rectangle, RectangleParams, TimeScaled,
    TrajectoryError, WaypointTrajectory,
};

/// Width of the lemniscate (m): the trajectory module's 0.6 m scaled by 1.1 so that joint 4's
/// velocity limit binds for part of the 5.5 s path (at 0.6 m it peaks at 97 % of the limit).
pub const LEMNISCATE_WIDTH: f64 = 0.66;

/// Height of the lemniscate (m), 0.3 m scaled by 1.1 as the width.
pub const LEMNISCATE_HEIGHT: f64 = 0.33;

/// First side of the rectangle (m), run along +y from the start corner.
pub const RECTANGLE_SIDE_A: f64 = 0.2;

/// Second side of the rectangle (m), run towards the base (-x): the side along which the
/// elbow's velocity bound binds.
pub const RECTANGLE_SIDE_B: f64 = 0.3;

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
    /// The names of the built-in trajectories.
    pub const NAMES: [&'static str; 2] = ["rectangle", "lemniscate"];

    /// A built-in trajectory by name, or a CSV file of timed waypoints by path; the error
    /// names the valid choices (a path must be an existing file).
    pub fn from_arg(arg: &str) -> Result<Self, String> {
        match arg {
            "rectangle" => Ok(Self::Rectangle),
            "lemniscate" => Ok(Self::Lemniscate),
            _ => {
                let path = PathBuf::from(arg);
                if path.is_file() {
                    Ok(Self::Csv(path))
                } else {
                    Err(format!(
                        "unknown trajectory `{arg}`: expected {} or a CSV file of timed waypoints \
                         (t, x, y, z[, qw, qx, qy, qz]); no file `{arg}` exists",
                        Self::NAMES.join(", ")
                    ))
                }
            }
        }
    }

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

/// The tray-level start configuration of `kind` (see the module docs).
pub fn start_configuration(
    system: &TraySystem,
    kind: &TrajectoryKind,
) -> Result<JointVector, ScenarioError> {
    Ok(match kind {
        TrajectoryKind::Lemniscate => level_configuration(
            system,
            &JointVector::from_column_slice(&LEMNISCATE_START_CONFIGURATION),
        )?,
        TrajectoryKind::Rectangle => level_start_configuration(system)?,
        TrajectoryKind::Csv(path) => {
            let waypoints = WaypointTrajectory::from_csv_path(path)?;
            let first = waypoints.sample(0.0);
            let target = Isometry3::from_parts(first.position.into(), first.orientation);
            let guess = level_start_configuration(system)?;
            let settings = IkSettings::default();
            let mut ws = system.workspace();
            let (q, error, iterations) =
                solve_pose(system, &mut ws, &target, &guess, None, &settings);
            if error > 1e-8 {
                return Err(IkError::NotConverged {
                    time: 0.0,
                    error,
                    iterations,
                }
                .into());
            }
            q
        }
    })
}

/// The trajectory of `kind` starting at the object pose `start` (the object's pose in
/// [`start_configuration`]), played at `speed`.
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
                side_a: RECTANGLE_SIDE_A,
                side_b: RECTANGLE_SIDE_B,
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

/// Why a scenario could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The start configuration's IK failed.
    #[error(transparent)]
    Ik(#[from] IkError),
    /// The trajectory could not be built.
    #[error(transparent)]
    Trajectory(#[from] TrajectoryError),
}

/// A trajectory of some kind placed in the workspace: the arm's start configuration and
/// the trajectory at speed 1 from the object's pose there (the path the controller follows).
#[derive(Debug, Clone)]
pub struct Scenario {
    /// The tray-level start configuration ([`start_configuration`]).
    pub q_start: JointVector,
    /// The trajectory at its nominal timing ([`desired_trajectory`] at speed 1).
    pub nominal: TimeScaled<DesiredTrajectory>,
}

impl Scenario {
    /// The scenario of `kind` for `system`.
    pub fn new(system: &TraySystem, kind: &TrajectoryKind) -> Result<Self, ScenarioError> {
        let q_start = start_configuration(system, kind)?;
        let start = system.object_pose(&mut system.workspace(), &q_start);
        let nominal = desired_trajectory(kind, &start, 1.0)?;
        Ok(Self { q_start, nominal })
    }
}

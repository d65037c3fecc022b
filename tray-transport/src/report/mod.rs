//! Logs, summaries and plots of closed-loop runs.
//!
//! - [`log`]: the per-control-step CSV log ([`LogRow`], [`LogWriter`], [`read_log`]),
//! - [`summary`]: the run's metrics computed from the log rows ([`Summary`], JSON),
//! - [`plots`]: figures like the paper's Figs. 4 and 5, the desired vs actual path and the
//!   path speed (PNG and SVG, drawn with plotters and an embedded DejaVu Sans font);
//! - [`replay`]: an animated GIF of a run, the arm, tray, object and contact forces seen
//!   from the side and from above.
//!
//! `plots` and `replay` need the cargo feature `plots` (on by default, with `cli`); without
//! it the library does not depend on plotters.
//!
//! Tracking error as in the paper's section III: e_p = ||p_o* - p_o|| and e_o = ||phi_e|| with
//! phi_e the Euler angles (roll-pitch-yaw) of R_o*^T R_o; see [`tracking_error`]. Library code
//! never prints; all failures are [`ReportError`]s naming the file.

pub mod log;
#[cfg(feature = "plots")]
pub mod plots;
#[cfg(feature = "plots")]
pub mod replay;
pub mod summary;

pub use log::{read_log, read_log_from_reader, LogRow, LogWriter, N_JOINTS};
#[cfg(feature = "plots")]
pub use plots::{plot_lean, plot_path, plot_profile, plot_tracking, PlotConfig, ProfileSeries};
#[cfg(feature = "plots")]
pub use replay::{replay_gif, ReplayConfig};
pub use summary::{
    BindingShares, ObjectSummary, RunOutcome, SolveTimeStats, Summary, SummaryConfig,
};

use std::path::PathBuf;

use nalgebra::{Isometry3, UnitQuaternion};

/// Position and orientation tracking errors (e_p \[m\], e_o \[rad\]) of the paper's section III.
///
/// e_p = ||p* - p||; e_o = ||phi_e||, phi_e = roll-pitch-yaw angles of R*^T R (the rotation
/// error in the desired object frame).
pub fn tracking_error(desired: &Isometry3<f64>, actual: &Isometry3<f64>) -> (f64, f64) {
    let e_p = (desired.translation.vector - actual.translation.vector).norm();
    let (r, p, y) = (desired.rotation.inverse() * actual.rotation).euler_angles();
    (e_p, (r * r + p * p + y * y).sqrt())
}

/// Roll, pitch, yaw \[rad\] of an orientation (R = Rz(yaw) Ry(pitch) Rx(roll)), as logged.
pub fn roll_pitch_yaw(q: &UnitQuaternion<f64>) -> [f64; 3] {
    let (r, p, y) = q.euler_angles();
    [r, p, y]
}

/// Why a log, summary or plot could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A file could not be created, read or written.
    #[error("{path}: {error}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying I/O error.
        #[source]
        error: std::io::Error,
    },
    /// The CSV log is malformed at a line.
    #[error("{path}:{line}: {message}")]
    Csv {
        /// The file (or the name given to the reader).
        path: PathBuf,
        /// 1-based line number (0 if unknown).
        line: u64,
        /// What is wrong.
        message: String,
    },
    /// The CSV log's header is not the one [`LogRow::header`] writes.
    #[error("{path}:1: column {index}: expected `{expected}`, found `{found}`")]
    Header {
        /// The file (or the name given to the reader).
        path: PathBuf,
        /// 1-based column index.
        index: usize,
        /// The expected column name.
        expected: String,
        /// The column name found.
        found: String,
    },
    /// A row's Lambda has a different length than the log's k * n_c.
    #[error("log row at t = {time} s has {found} Lambda components, the log has {expected}")]
    LambdaLength {
        /// The row's time \[s\].
        time: f64,
        /// k * n_c of the log.
        expected: usize,
        /// Components in the row.
        found: usize,
    },
    /// A summary or plot was asked for with no rows.
    #[error("no log rows: nothing to summarise or plot")]
    EmptyLog,
    /// The summary could not be serialised.
    #[error("{path}: cannot write summary JSON: {error}")]
    Json {
        /// The file.
        path: PathBuf,
        /// The serde_json error.
        #[source]
        error: serde_json::Error,
    },
    /// plotters failed to draw or encode a figure.
    #[error("{path}: cannot draw plot: {message}")]
    Plot {
        /// The figure file.
        path: PathBuf,
        /// What plotters reported.
        message: String,
    },
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, Vector3};

    #[test]
    fn tracking_error_is_distance_and_rotation_angle_norm() {
        let d = Isometry3::from_parts(
            Translation3::new(0.1, 0.2, 0.3),
            UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3),
        );
        let small = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.05);
        let a = Isometry3::from_parts(Translation3::new(0.1, 0.23, 0.34), d.rotation * small);
        let (e_p, e_o) = tracking_error(&d, &a);
        assert!((e_p - 0.05).abs() < 1e-12);
        assert!((e_o - 0.05).abs() < 1e-12);
        let (e_p, e_o) = tracking_error(&d, &d);
        assert!(e_p == 0.0 && e_o < 1e-15);
    }
}

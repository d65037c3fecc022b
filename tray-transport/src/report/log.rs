//! The per-control-step CSV log of a closed-loop run.
//!
//! One row per control step (8 ms by default). Columns, in order (SI units, world frame):
//! `time`, `p_o_des_{x,y,z}`, `p_o_{x,y,z}`, `rpy_o_des_{roll,pitch,yaw}`,
//! `rpy_o_{roll,pitch,yaw}`, `e_p`, `e_o`, `q_{0..6}`, `q_dot_{0..6}`, `tau_{0..6}`,
//! `tau_dot_{0..6}`, `solve_time_us`, `qp_iterations`, `slip_margin`, `slack`,
//! `object_displacement`, `s`, `s_dot`, `s_dot_ref`, `s_dot_max`, `path_deviation`, `tilt`,
//! `safety`, `ft_dropout`, `reference_linearisation_error`, `plan_q_{0..6}`, then `lambda_0 .. lambda_{k n_c - 1}` (variable length, last so
//! serde's flat CSV encoding stays unambiguous).

use std::fs::File;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use nalgebra::Isometry3;

use super::{roll_pitch_yaw, tracking_error, ReportError};

/// Number of manipulator joints n (KUKA iiwa 14).
pub const N_JOINTS: usize = 7;

/// One control step of a closed-loop run.
///
/// Field names follow the paper: p_o, R_o (as roll-pitch-yaw), e_p, e_o (section III),
/// q, q-dot, tau, tau-dot (the extended state and input of (7)), Lambda (3).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LogRow {
    /// Time since the start of the run \[s\].
    pub time: f64,
    /// Desired object position p_o*(t) \[m\], world frame.
    pub p_o_des: [f64; 3],
    /// Actual object position p_o(t) \[m\], world frame.
    pub p_o: [f64; 3],
    /// Desired object orientation R_o* as roll, pitch, yaw \[rad\].
    pub rpy_o_des: [f64; 3],
    /// Actual object orientation R_o as roll, pitch, yaw \[rad\].
    pub rpy_o: [f64; 3],
    /// Position error e_p = ||p_o* - p_o|| \[m\].
    pub e_p: f64,
    /// Orientation error e_o = ||phi_e|| \[rad\], phi_e the Euler angles of R_o*^T R_o.
    pub e_o: f64,
    /// Joint positions q \[rad\].
    pub q: [f64; N_JOINTS],
    /// Joint velocities q-dot [rad/s].
    pub q_dot: [f64; N_JOINTS],
    /// Joint torques tau \[N m\] (the integrated jerk input, (9)).
    pub tau: [f64; N_JOINTS],
    /// Torque rates tau-dot = u [N m/s], the MPC's input.
    pub tau_dot: [f64; N_JOINTS],
    /// Wall-clock time of this step's MPC solve \[us\].
    pub solve_time_us: f64,
    /// QP iterations of this step's solve.
    pub qp_iterations: u32,
    /// Smallest friction-cone margin of the true contact forces over the step's plant steps
    /// \[N\]: min over contacts of mu f_n - ||f_t||; negative means the object slides.
    pub slip_margin: f64,
    /// Largest slack used by the softened non-sliding constraint Lambda >= 0 in this solve.
    pub slack: f64,
    /// Distance the object has slid on the tray from its initial place \[m\].
    pub object_displacement: f64,
    /// The controller's path coordinate s (the nominal time of the path, \[s\]).
    pub s: f64,
    /// The path speed s-dot (1 = the nominal timing).
    pub s_dot: f64,
    /// The path speed the controller tracked, s-dot_ref.
    pub s_dot_ref: f64,
    /// The time-optimal planner's s-dot at s (the fastest any controller could go there).
    pub s_dot_max: f64,
    /// Distance of the object from the path geometry \[m\] (closest point, any s).
    pub path_deviation: f64,
    /// Tilt of the tray normal from the path's reference normal \[rad\].
    pub tilt: f64,
    /// The safety net's state: 0 nominal, 1 slowing, 2 stopping, 3 stopped.
    pub safety: u8,
    /// Whether this step's F/T reading dropped out (non-finite).
    pub ft_dropout: bool,
    /// Largest error of the plan's linearised joint reference against the exact q*(s) \[rad\].
    pub reference_linearisation_error: f64,
    /// The plan's joint positions at the end of the horizon \[rad\].
    pub plan_q: [f64; N_JOINTS],
    /// Contact force coefficients Lambda (3), k n_c components (plant side, from the
    /// measured wrench).
    pub lambda: Vec<f64>,
}

impl LogRow {
    /// A row of zeros with `n_lambda` Lambda components (a buffer to fill and reuse).
    pub fn zeros(n_lambda: usize) -> Self {
        Self {
            time: 0.0,
            p_o_des: [0.0; 3],
            p_o: [0.0; 3],
            rpy_o_des: [0.0; 3],
            rpy_o: [0.0; 3],
            e_p: 0.0,
            e_o: 0.0,
            q: [0.0; N_JOINTS],
            q_dot: [0.0; N_JOINTS],
            tau: [0.0; N_JOINTS],
            tau_dot: [0.0; N_JOINTS],
            solve_time_us: 0.0,
            qp_iterations: 0,
            slip_margin: 0.0,
            slack: 0.0,
            object_displacement: 0.0,
            s: 0.0,
            s_dot: 0.0,
            s_dot_ref: 0.0,
            s_dot_max: 0.0,
            path_deviation: 0.0,
            tilt: 0.0,
            safety: 0,
            ft_dropout: false,
            reference_linearisation_error: 0.0,
            plan_q: [0.0; N_JOINTS],
            lambda: vec![0.0; n_lambda],
        }
    }

    /// Fills the desired and actual object pose columns and the tracking errors e_p, e_o
    /// (section III, [`super::tracking_error`]) from two poses (object frame to world).
    pub fn set_poses(&mut self, desired: &Isometry3<f64>, actual: &Isometry3<f64>) {
        self.p_o_des = desired.translation.vector.into();
        self.p_o = actual.translation.vector.into();
        self.rpy_o_des = roll_pitch_yaw(&desired.rotation);
        self.rpy_o = roll_pitch_yaw(&actual.rotation);
        (self.e_p, self.e_o) = tracking_error(desired, actual);
    }

    /// The CSV header for a log with `n_lambda` = k n_c Lambda components (allocates).
    pub fn header(n_lambda: usize) -> Vec<String> {
        let mut h = vec!["time".to_string()];
        for name in ["p_o_des", "p_o"] {
            h.extend(["x", "y", "z"].map(|a| format!("{name}_{a}")));
        }
        for name in ["rpy_o_des", "rpy_o"] {
            h.extend(["roll", "pitch", "yaw"].map(|a| format!("{name}_{a}")));
        }
        h.extend(["e_p", "e_o"].map(String::from));
        for name in ["q", "q_dot", "tau", "tau_dot"] {
            h.extend((0..N_JOINTS).map(|i| format!("{name}_{i}")));
        }
        h.extend(
            [
                "solve_time_us",
                "qp_iterations",
                "slip_margin",
                "slack",
                "object_displacement",
                "s",
                "s_dot",
                "s_dot_ref",
                "s_dot_max",
                "path_deviation",
                "tilt",
                "safety",
                "ft_dropout",
                "reference_linearisation_error",
            ]
            .map(String::from),
        );
        h.extend((0..N_JOINTS).map(|i| format!("plan_q_{i}")));
        h.extend((0..n_lambda).map(|i| format!("lambda_{i}")));
        h
    }

    /// Minimum Lambda component of the row (+inf without components).
    pub fn lambda_min(&self) -> f64 {
        self.lambda.iter().copied().fold(f64::INFINITY, f64::min)
    }
}

/// Number of fixed (non-Lambda) columns of the log.
fn fixed_columns() -> usize {
    LogRow::header(0).len()
}

/// Writes log rows as CSV, one row per control step; the header is written on creation.
///
/// Rows are formatted by the csv crate into its internal buffer (allocated once, on
/// creation) and flushed to the sink as it fills.
pub struct LogWriter<W: Write> {
    writer: csv::Writer<W>,
    n_lambda: usize,
    path: PathBuf,
}

impl LogWriter<File> {
    /// Creates (truncates) the log file at `path` for `n_lambda` = k n_c Lambda components.
    pub fn create(path: impl AsRef<Path>, n_lambda: usize) -> Result<Self, ReportError> {
        let path = path.as_ref();
        let file = File::create(path).map_err(|error| ReportError::Io {
            path: path.to_path_buf(),
            error,
        })?;
        Self::with_name(file, n_lambda, path.to_path_buf())
    }
}

impl<W: Write> LogWriter<W> {
    /// A log writer on any sink (e.g. a `Vec<u8>`), for `n_lambda` Lambda components.
    pub fn from_writer(writer: W, n_lambda: usize) -> Result<Self, ReportError> {
        Self::with_name(writer, n_lambda, PathBuf::from("<log>"))
    }

    fn with_name(writer: W, n_lambda: usize, path: PathBuf) -> Result<Self, ReportError> {
        let mut writer = csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(writer);
        writer
            .write_record(LogRow::header(n_lambda))
            .map_err(|e| csv_error(&path, e))?;
        Ok(Self {
            writer,
            n_lambda,
            path,
        })
    }

    /// Appends one row; its Lambda must have the log's length.
    pub fn write_row(&mut self, row: &LogRow) -> Result<(), ReportError> {
        if row.lambda.len() != self.n_lambda {
            return Err(ReportError::LambdaLength {
                time: row.time,
                expected: self.n_lambda,
                found: row.lambda.len(),
            });
        }
        self.writer
            .serialize(row)
            .map_err(|e| csv_error(&self.path, e))
    }

    /// Flushes buffered rows to the sink.
    pub fn flush(&mut self) -> Result<(), ReportError> {
        self.writer.flush().map_err(|error| ReportError::Io {
            path: self.path.clone(),
            error,
        })
    }

    /// Flushes and returns the sink.
    pub fn into_inner(self) -> Result<W, ReportError> {
        let path = self.path;
        self.writer.into_inner().map_err(|e| ReportError::Io {
            path,
            error: std::io::Error::other(e.to_string()),
        })
    }
}

fn csv_error(path: &Path, e: csv::Error) -> ReportError {
    ReportError::Csv {
        path: path.to_path_buf(),
        line: e.position().map_or(0, |p| p.line()),
        message: e.to_string(),
    }
}

/// Reads a log written by [`LogWriter`] from a file (allocates the rows).
pub fn read_log(path: impl AsRef<Path>) -> Result<Vec<LogRow>, ReportError> {
    let path = path.as_ref();
    let file = File::open(path).map_err(|error| ReportError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    read_log_from_reader(file, path)
}

/// Reads a log from any reader; `name` is used in error messages. Checks the header.
pub fn read_log_from_reader(
    reader: impl Read,
    name: impl AsRef<Path>,
) -> Result<Vec<LogRow>, ReportError> {
    let path = name.as_ref();
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(reader);
    let header = rdr.headers().map_err(|e| csv_error(path, e))?.clone();
    let n_lambda = header.len().saturating_sub(fixed_columns());
    let expected = LogRow::header(n_lambda);
    for (index, exp) in expected.iter().enumerate() {
        let found = header.get(index).unwrap_or("");
        if found != exp {
            return Err(ReportError::Header {
                path: path.to_path_buf(),
                index: index + 1,
                expected: exp.clone(),
                found: found.to_string(),
            });
        }
    }
    let mut rows = Vec::new();
    let mut record = csv::StringRecord::new();
    while rdr
        .read_record(&mut record)
        .map_err(|e| csv_error(path, e))?
    {
        let row: LogRow = record.deserialize(None).map_err(|e| csv_error(path, e))?;
        rows.push(row);
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(t: f64, n: usize) -> LogRow {
        let mut r = LogRow::zeros(n);
        r.time = t;
        r.p_o = [0.1, -0.2, 0.3 + t];
        r.rpy_o_des = [0.0, 0.01, -3.1];
        r.e_p = 1.5e-3;
        r.q = std::array::from_fn(|i| 0.1 * i as f64);
        r.q_dot[6] = -1.25;
        r.tau_dot[0] = 12.5;
        r.solve_time_us = 812.5;
        r.qp_iterations = 11;
        r.slip_margin = -0.01;
        r.slack = 1e-7;
        r.object_displacement = 2e-4;
        r.s = 1.25 * t;
        r.s_dot = 0.5;
        r.s_dot_ref = 0.75;
        r.s_dot_max = 1.5;
        r.path_deviation = 3e-3;
        r.tilt = 0.02;
        r.safety = 1;
        r.ft_dropout = true;
        r.reference_linearisation_error = 1e-6;
        r.plan_q[5] = 0.5;
        r.lambda = (0..n).map(|i| 0.25 * i as f64).collect();
        r
    }

    #[test]
    fn round_trip_through_csv() {
        let n = 16;
        let mut w = LogWriter::from_writer(Vec::new(), n).unwrap();
        let rows: Vec<LogRow> = (0..5).map(|k| row(0.008 * k as f64, n)).collect();
        for r in &rows {
            w.write_row(r).unwrap();
        }
        let bytes = w.into_inner().unwrap();
        let text = String::from_utf8(bytes.clone()).unwrap();
        let header = text.lines().next().unwrap();
        assert!(header.starts_with("time,p_o_des_x,p_o_des_y,p_o_des_z,p_o_x"));
        assert!(header.ends_with("object_displacement,s,s_dot,s_dot_ref,s_dot_max,path_deviation,tilt,safety,ft_dropout,reference_linearisation_error,plan_q_0,plan_q_1,plan_q_2,plan_q_3,plan_q_4,plan_q_5,plan_q_6,lambda_0,lambda_1,lambda_2,lambda_3,lambda_4,lambda_5,lambda_6,lambda_7,lambda_8,lambda_9,lambda_10,lambda_11,lambda_12,lambda_13,lambda_14,lambda_15"));
        assert_eq!(header.split(',').count(), LogRow::header(n).len());
        assert_eq!(text.lines().nth(1).unwrap().split(',').count(), 64 + n);
        let back = read_log_from_reader(bytes.as_slice(), "mem.csv").unwrap();
        assert_eq!(back, rows);
    }

    #[test]
    fn set_poses_fills_positions_angles_and_errors() {
        use nalgebra::{Translation3, UnitQuaternion};
        let d = Isometry3::from_parts(
            Translation3::new(0.5, 0.0, 0.8),
            UnitQuaternion::from_euler_angles(0.0, 0.0, 0.4),
        );
        let a = Isometry3::from_parts(
            Translation3::new(0.5, 0.003, 0.804),
            UnitQuaternion::from_euler_angles(0.02, 0.0, 0.4),
        );
        let mut r = LogRow::zeros(0);
        r.set_poses(&d, &a);
        assert_eq!(r.p_o_des, [0.5, 0.0, 0.8]);
        assert_eq!(r.p_o, [0.5, 0.003, 0.804]);
        assert!((r.rpy_o_des[2] - 0.4).abs() < 1e-12 && (r.rpy_o[0] - 0.02).abs() < 1e-12);
        assert!((r.e_p - 0.005).abs() < 1e-12);
        assert!((r.e_o - 0.02).abs() < 1e-9);
    }

    #[test]
    fn wrong_lambda_length_and_header_are_reported() {
        let mut w = LogWriter::from_writer(Vec::new(), 4).unwrap();
        let e = w.write_row(&row(0.0, 3)).unwrap_err();
        assert!(
            e.to_string().contains("3 Lambda components, the log has 4"),
            "{e}"
        );
        let bad = "time,p_o_des_x,WRONG\n";
        let e = read_log_from_reader(bad.as_bytes(), "bad.csv").unwrap_err();
        assert!(e.to_string().contains("bad.csv:1: column 3"), "{e}");
        let mut w = LogWriter::from_writer(Vec::new(), 2).unwrap();
        w.write_row(&row(0.0, 2)).unwrap();
        let mut text = String::from_utf8(w.into_inner().unwrap()).unwrap();
        text.push_str("0.1,nope\n");
        let e = read_log_from_reader(text.as_bytes(), "trunc.csv").unwrap_err();
        assert!(e.to_string().contains("trunc.csv:3"), "{e}");
    }
}

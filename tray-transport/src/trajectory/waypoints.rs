//! A path read from a CSV of timed waypoints, interpolated by a clamped cubic spline.
//!
//! File format: a header row naming the columns `t, x, y, z` and optionally all of
//! `qw, qx, qy, qz` (any order, case-insensitive, surrounding spaces ignored), then one
//! waypoint per row: time \[s\] strictly increasing, position \[m\] in the world frame, orientation
//! as a quaternion (normalised on reading). Lines starting with `#` are comments.
//!
//! Interpolation: each position coordinate is a cubic spline in time with zero end velocities
//! (clamped), so the path starts and ends at rest and has continuous velocity and
//! acceleration. Orientation, if given, follows [`OrientationProfile::Waypoints`]; otherwise it
//! is the identity. Times are shifted so the trajectory starts at t = 0.

use std::io::Read;
use std::path::Path;

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use super::{OrientationProfile, PoseSample, Trajectory, TrajectoryError};

const POSITION_COLUMNS: [&str; 4] = ["t", "x", "y", "z"];
const QUATERNION_COLUMNS: [&str; 4] = ["qw", "qx", "qy", "qz"];

/// A trajectory through timed waypoints (clamped cubic spline in position, slerp in
/// orientation).
#[derive(Clone, Debug)]
pub struct WaypointTrajectory {
    /// Knot times \[s\], starting at 0, strictly increasing.
    times: Vec<f64>,
    /// Waypoint positions \[m\].
    positions: Vec<Vector3<f64>>,
    /// Spline second derivatives at the knots [m/s^2].
    moments: Vec<Vector3<f64>>,
    orientation: OrientationProfile,
}

impl WaypointTrajectory {
    /// Builds the spline from waypoints: times \[s\] strictly increasing (shifted to start at 0),
    /// positions \[m\], optional orientations (same length). Allocates the knot vectors once.
    pub fn new(
        times: Vec<f64>,
        positions: Vec<Vector3<f64>>,
        orientations: Option<Vec<UnitQuaternion<f64>>>,
    ) -> Result<Self, TrajectoryError> {
        if times.len() < 2 {
            return Err(TrajectoryError::TooFewWaypoints {
                source_name: "waypoints".into(),
                count: times.len(),
            });
        }
        if positions.len() != times.len() {
            return Err(TrajectoryError::LengthMismatch {
                what: "positions",
                expected: times.len(),
                found: positions.len(),
            });
        }
        if let Some(q) = orientations.as_ref().filter(|q| q.len() != times.len()) {
            return Err(TrajectoryError::LengthMismatch {
                what: "orientations",
                expected: times.len(),
                found: q.len(),
            });
        }
        for (i, w) in times.windows(2).enumerate() {
            let increasing = w[1] > w[0] && w[0].is_finite() && w[1].is_finite();
            if !increasing {
                return Err(TrajectoryError::NonMonotonicTime {
                    source_name: "waypoints".into(),
                    line: i as u64 + 2,
                    index: 1,
                    time: w[1],
                    previous: w[0],
                });
            }
        }
        let t0 = times[0];
        let times: Vec<f64> = times.iter().map(|t| t - t0).collect();
        let moments = clamped_spline_moments(&times, &positions);
        let orientation = match orientations {
            Some(q) => OrientationProfile::from_waypoints(times.clone(), q),
            None => OrientationProfile::Constant(UnitQuaternion::identity()),
        };
        Ok(Self {
            times,
            positions,
            moments,
            orientation,
        })
    }

    /// Reads a waypoint CSV file (format in the module docs); errors name the file, line and
    /// column.
    pub fn from_csv_path(path: impl AsRef<Path>) -> Result<Self, TrajectoryError> {
        let path = path.as_ref();
        let name = path.display().to_string();
        let file = std::fs::File::open(path).map_err(|error| TrajectoryError::Io {
            source_name: name.clone(),
            error,
        })?;
        Self::from_csv_reader(file, &name)
    }

    /// Reads waypoint CSV text from any reader; `source_name` is used in error messages.
    pub fn from_csv_reader(
        mut reader: impl Read,
        source_name: &str,
    ) -> Result<Self, TrajectoryError> {
        let name = || source_name.to_string();
        // Read whole (waypoint files are small), so that the header's line, the first one
        // that is neither blank nor a `#` comment, can be named in errors.
        let mut text = Vec::new();
        reader
            .read_to_end(&mut text)
            .map_err(|error| TrajectoryError::Io {
                source_name: name(),
                error,
            })?;
        let header_line = text
            .split(|&b| b == b'\n')
            .position(|l| {
                let l = l.trim_ascii();
                !l.is_empty() && !l.starts_with(b"#")
            })
            .map_or(1, |i| i as u64 + 1);
        let mut rdr = csv::ReaderBuilder::new()
            .comment(Some(b'#'))
            .trim(csv::Trim::All)
            .has_headers(true)
            .from_reader(text.as_slice());
        let header = rdr
            .headers()
            .map_err(|e| csv_error(e, source_name))?
            .clone();
        let mut columns: [Option<usize>; 8] = [None; 8];
        for (index, field) in header.iter().enumerate() {
            let lower = field.to_ascii_lowercase();
            let slot = POSITION_COLUMNS
                .iter()
                .chain(QUATERNION_COLUMNS.iter())
                .position(|c| *c == lower)
                .ok_or_else(|| TrajectoryError::UnknownColumn {
                    source_name: name(),
                    line: header_line,
                    index: index + 1,
                    column: field.to_string(),
                })?;
            columns[slot] = Some(index);
        }
        for (k, c) in POSITION_COLUMNS.iter().enumerate() {
            if columns[k].is_none() {
                return Err(TrajectoryError::MissingColumn {
                    source_name: name(),
                    line: header_line,
                    column: c,
                });
            }
        }
        let has_q = columns[4..].iter().any(Option::is_some);
        if has_q {
            if let Some(k) = columns[4..].iter().position(Option::is_none) {
                return Err(TrajectoryError::PartialOrientation {
                    source_name: name(),
                    line: header_line,
                    column: QUATERNION_COLUMNS[k],
                });
            }
        }
        let used = if has_q { 8 } else { 4 };
        let mut times = Vec::new();
        let mut positions = Vec::new();
        let mut orientations = Vec::new();
        let mut record = csv::StringRecord::new();
        loop {
            match rdr.read_record(&mut record) {
                Ok(true) => {}
                Ok(false) => break,
                Err(e) => return Err(csv_error(e, source_name)),
            }
            let line = record.position().map_or(0, |p| p.line());
            let mut values = [0.0; 8];
            for (slot, value) in values.iter_mut().enumerate().take(used) {
                let index = columns[slot].expect("checked above");
                let text = record.get(index).unwrap_or("");
                *value = text
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| TrajectoryError::BadNumber {
                        source_name: name(),
                        line,
                        index: index + 1,
                        column: header.get(index).unwrap_or("").to_string(),
                        text: text.to_string(),
                    })?;
            }
            if let Some(&previous) = times.last() {
                if values[0] <= previous {
                    return Err(TrajectoryError::NonMonotonicTime {
                        source_name: name(),
                        line,
                        index: columns[0].expect("checked above") + 1,
                        time: values[0],
                        previous,
                    });
                }
            }
            times.push(values[0]);
            positions.push(Vector3::new(values[1], values[2], values[3]));
            if has_q {
                let q = Quaternion::new(values[4], values[5], values[6], values[7]);
                let norm = q.norm();
                if norm < 1e-9 {
                    return Err(TrajectoryError::ZeroQuaternion {
                        source_name: name(),
                        line,
                        norm,
                    });
                }
                orientations.push(UnitQuaternion::from_quaternion(q));
            }
        }
        if times.len() < 2 {
            return Err(TrajectoryError::TooFewWaypoints {
                source_name: name(),
                count: times.len(),
            });
        }
        Self::new(times, positions, has_q.then_some(orientations))
    }

    /// Knot times \[s\] (shifted to start at 0).
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// Waypoint positions \[m\], world frame.
    pub fn positions(&self) -> &[Vector3<f64>] {
        &self.positions
    }
}

fn csv_error(e: csv::Error, source_name: &str) -> TrajectoryError {
    let line = e.position().map_or(0, |p| p.line());
    match e.kind() {
        csv::ErrorKind::UnequalLengths {
            expected_len, len, ..
        } => TrajectoryError::FieldCount {
            source_name: source_name.to_string(),
            line,
            expected: *expected_len as usize,
            found: *len as usize,
        },
        _ => TrajectoryError::Csv {
            source_name: source_name.to_string(),
            line,
            message: e.to_string(),
        },
    }
}

/// Second derivatives M_i of the cubic spline through (t_i, y_i) with zero end slopes
/// (tridiagonal system solved by the Thomas algorithm; diagonally dominant).
fn clamped_spline_moments(t: &[f64], y: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
    let n = t.len();
    let h: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let slope = |i: usize| (y[i + 1] - y[i]) / h[i];
    let mut diag = vec![0.0; n];
    let mut upper = vec![0.0; n];
    let mut lower = vec![0.0; n];
    let mut rhs = vec![Vector3::zeros(); n];
    diag[0] = 2.0 * h[0];
    upper[0] = h[0];
    rhs[0] = slope(0) * 6.0;
    for i in 1..n - 1 {
        lower[i] = h[i - 1];
        diag[i] = 2.0 * (h[i - 1] + h[i]);
        upper[i] = h[i];
        rhs[i] = (slope(i) - slope(i - 1)) * 6.0;
    }
    lower[n - 1] = h[n - 2];
    diag[n - 1] = 2.0 * h[n - 2];
    rhs[n - 1] = -slope(n - 2) * 6.0;
    for i in 1..n {
        let w = lower[i] / diag[i - 1];
        diag[i] -= w * upper[i - 1];
        let prev = rhs[i - 1];
        rhs[i] -= prev * w;
    }
    let mut m = vec![Vector3::zeros(); n];
    m[n - 1] = rhs[n - 1] / diag[n - 1];
    for i in (0..n - 1).rev() {
        m[i] = (rhs[i] - m[i + 1] * upper[i]) / diag[i];
    }
    m
}

impl Trajectory for WaypointTrajectory {
    fn sample(&self, t: f64) -> PoseSample {
        let n = self.times.len();
        let d = self.times[n - 1];
        let (orientation, angular_velocity, angular_acceleration) = self.orientation.sample(t);
        let mut out = PoseSample {
            time: t.clamp(0.0, d),
            position: self.positions[0],
            velocity: Vector3::zeros(),
            acceleration: Vector3::zeros(),
            jerk: Vector3::zeros(),
            orientation,
            angular_velocity,
            angular_acceleration,
        };
        if t <= 0.0 {
            return out;
        }
        if t >= d {
            out.position = self.positions[n - 1];
            return out;
        }
        let i = self
            .times
            .partition_point(|&ti| ti <= t)
            .saturating_sub(1)
            .min(n - 2);
        let h = self.times[i + 1] - self.times[i];
        let (a, b) = (self.times[i + 1] - t, t - self.times[i]);
        let (m0, m1) = (self.moments[i], self.moments[i + 1]);
        let c0 = self.positions[i] / h - m0 * (h / 6.0);
        let c1 = self.positions[i + 1] / h - m1 * (h / 6.0);
        out.position =
            m0 * (a * a * a / (6.0 * h)) + m1 * (b * b * b / (6.0 * h)) + c0 * a + c1 * b;
        out.velocity = m1 * (b * b / (2.0 * h)) - m0 * (a * a / (2.0 * h)) + c1 - c0;
        out.acceleration = m0 * (a / h) + m1 * (b / h);
        out.jerk = (m1 - m0) / h;
        out
    }

    fn duration(&self) -> f64 {
        self.times[self.times.len() - 1]
    }
}

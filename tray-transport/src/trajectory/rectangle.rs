//! The rectangle in the horizontal plane with three via points (the paper's Fig. 4).
//!
//! The path starts at the start corner, runs along the four sides through the three other
//! corners (the via points) and ends at the start corner at rest. Each side j has its own
//! rest-to-rest trapezoidal time law s_j with acceleration time t_a (0.2 s in the paper), and
//! p(t) = p_0 + sum_j s_j(t - t_j) d_j with d_j the side's displacement.
//!
//! Reading of the paper's "three via points obtained imposing trapezoidal velocity profiles with
//! acceleration time equal to 0.2 seconds at the transitions between segments": a via point is
//! passed without stopping, so by default ([`CornerMode::Blended`]) each side starts t_a before
//! the previous one ends (Siciliano et al., *Robotics: Modelling, Planning and Control*,
//! sec. 4.4, motion through via points): the deceleration of one side and the acceleration of
//! the next overlap, the transition lasts exactly t_a and the speed never drops to zero. The
//! corner is then cut: the closest approach is sqrt(2) v t_a / 8 from the via point (v the
//! cruise speed; 8 mm for the defaults). [`CornerMode::RestToRest`] is the other reading: the
//! tray stops exactly at each corner (4 t_a of ramps per side pair, corners reached exactly).
//!
//! Split of the duration T: every side gets the same cruise speed v, as a planner limiting
//! the tool speed would do, so each side's time is T_j = L_j / v + t_a (proportional to its
//! length plus one ramp). Blended: T = sum_j T_j - 3 t_a, so v = P / (T - t_a) with P the
//! perimeter. Rest-to-rest: T = sum_j T_j, so v = P / (T - 4 t_a).

use nalgebra::{Isometry3, Point3, Vector3};

use super::{positive, PoseSample, TimeLaw, Trajectory, TrajectoryError};

/// How the path passes the via points (corners).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum CornerMode {
    /// Consecutive sides overlap by the acceleration time: no stop, corners cut slightly.
    #[default]
    Blended,
    /// Each side is rest-to-rest: the tray stops at every corner, corners reached exactly.
    RestToRest,
}

/// Parameters of the [`Rectangle`] trajectory.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RectangleParams {
    /// Start (and end) pose: the start corner and the constant tray orientation. Set from the
    /// robot's start configuration.
    pub start: Isometry3<f64>,
    /// Length of the first (and third) side \[m\], run first along `(cos yaw, sin yaw, 0)`.
    pub side_a: f64,
    /// Length of the second (and fourth) side \[m\], along `(-sin yaw, cos yaw, 0)`.
    pub side_b: f64,
    /// Heading of the first side about the world z axis \[rad\]; the path turns
    /// counter-clockwise seen from above.
    pub yaw: f64,
    /// Total duration T \[s\] (4.5 s in the paper).
    pub duration: f64,
    /// Acceleration time t_a of every ramp \[s\] (0.2 s in the paper).
    pub acceleration_time: f64,
    /// How the corners are passed.
    pub corner_mode: CornerMode,
}

impl Default for RectangleParams {
    /// The paper's timing (4.5 s, t_a = 0.2 s, blended via points) on a 0.3 m x 0.2 m rectangle
    /// starting at the world origin: cruise speed 0.233 m/s, peak acceleration 1.64 m/s^2 at
    /// the blended corners, so a level tray needs mu >= 0.168 (the paper's mu = 0.2 holds
    /// with the true cone; the inscribed 4-edge pyramid, mu cos(pi/4) = 0.141, binds). The
    /// needed friction grows with the square of a speed factor: mu = 0.2 is exceeded above
    /// a factor of about 1.09.
    fn default() -> Self {
        Self {
            start: Isometry3::identity(),
            side_a: 0.3,
            side_b: 0.2,
            yaw: 0.0,
            duration: 4.5,
            acceleration_time: 0.2,
            corner_mode: CornerMode::Blended,
        }
    }
}

/// The rectangle trajectory: four straight sides with trapezoidal velocity profiles.
#[derive(Clone, Debug)]
pub struct Rectangle {
    params: RectangleParams,
    /// Start corner followed by the three via points and the end corner (= start), world \[m\].
    corners: [Point3<f64>; 5],
    /// Displacement of each side \[m\].
    sides: [Vector3<f64>; 4],
    /// Start time of each side's time law \[s\].
    starts: [f64; 4],
    /// Duration of each side's time law \[s\].
    durations: [f64; 4],
    cruise_speed: f64,
}

impl Rectangle {
    /// Builds the rectangle; checks the parameters (positive sides and times, every side long
    /// enough to reach the cruise speed).
    pub fn new(params: RectangleParams) -> Result<Self, TrajectoryError> {
        let a = positive("side_a", params.side_a)?;
        let b = positive("side_b", params.side_b)?;
        let ta = positive("acceleration_time", params.acceleration_time)?;
        let total = positive("duration", params.duration)?;
        if !params.yaw.is_finite() {
            return Err(TrajectoryError::InvalidParameter {
                name: "yaw",
                value: params.yaw,
                reason: "must be finite",
            });
        }
        let ramps = match params.corner_mode {
            CornerMode::Blended => 1.0,
            CornerMode::RestToRest => 4.0,
        };
        if total <= ramps * ta {
            return Err(TrajectoryError::InvalidParameter {
                name: "duration",
                value: total,
                reason: "too short for the ramps (needs T > t_a blended, T > 4 t_a rest-to-rest)",
            });
        }
        let perimeter = 2.0 * (a + b);
        let v = perimeter / (total - ramps * ta);
        if a.min(b) < v * ta {
            return Err(TrajectoryError::InvalidParameter {
                name: "acceleration_time",
                value: ta,
                reason: "a side is shorter than v * t_a: it cannot reach the cruise speed",
            });
        }
        let (sin, cos) = params.yaw.sin_cos();
        let ea = Vector3::new(cos, sin, 0.0);
        let eb = Vector3::new(-sin, cos, 0.0);
        let sides = [ea * a, eb * b, -ea * a, -eb * b];
        let p0 = Point3::from(params.start.translation.vector);
        let mut corners = [p0; 5];
        let mut durations = [0.0; 4];
        let mut starts = [0.0; 4];
        let mut t = 0.0;
        for j in 0..4 {
            corners[j + 1] = corners[j] + sides[j];
            durations[j] = sides[j].norm() / v + ta;
            starts[j] = t;
            t += match params.corner_mode {
                CornerMode::Blended => durations[j] - ta,
                CornerMode::RestToRest => durations[j],
            };
        }
        corners[4] = p0;
        Ok(Self {
            params,
            corners,
            sides,
            starts,
            durations,
            cruise_speed: v,
        })
    }

    /// The parameters this rectangle was built from.
    pub fn params(&self) -> &RectangleParams {
        &self.params
    }

    /// Start corner, the three via points, end corner (= start), world frame \[m\].
    pub fn corners(&self) -> &[Point3<f64>; 5] {
        &self.corners
    }

    /// The common cruise speed v of all sides [m/s] (the peak speed of the path).
    pub fn cruise_speed(&self) -> f64 {
        self.cruise_speed
    }

    /// Start time and duration \[s\] of each side's trapezoidal time law.
    pub fn side_timing(&self) -> [(f64, f64); 4] {
        std::array::from_fn(|j| (self.starts[j], self.durations[j]))
    }
}

impl Trajectory for Rectangle {
    fn sample(&self, t: f64) -> PoseSample {
        let time = t.clamp(0.0, self.params.duration);
        let mut out = PoseSample::at_rest(time, &self.params.start);
        for j in 0..4 {
            let law = TimeLaw::Trapezoidal {
                acceleration_time: self.params.acceleration_time,
            };
            let s = law.sample(t - self.starts[j], self.durations[j]);
            out.position += self.sides[j] * s.s;
            out.velocity += self.sides[j] * s.s_dot;
            out.acceleration += self.sides[j] * s.s_ddot;
            out.jerk += self.sides[j] * s.s_dddot;
        }
        if t >= self.params.duration {
            // Exactly back at the start corner, free of round-off.
            out.position = self.params.start.translation.vector;
        }
        out
    }

    fn duration(&self) -> f64 {
        self.params.duration
    }
}

/// Unicycle (kinematic car) with acceleration and yaw-rate inputs, no parameters.
///
/// State `(px, py, heading, v)`: position (m), heading from the x axis (rad), forward speed
/// (m/s). Input: forward acceleration (m/s^2) and yaw rate (rad/s). The residuals drive the
/// vehicle to the origin pointing along x; the constraints are the lateral acceleration
/// `v * yaw_rate`, the distance from the origin and the bearing of the origin.
#[ocp_derive::ocp]
pub mod unicycle {
    /// Pose and speed.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct State {
        /// Position x (m).
        pub px: f64,
        /// Position y (m).
        pub py: f64,
        /// Heading from the x axis (rad).
        pub heading: f64,
        /// Forward speed (m/s).
        pub v: f64,
    }

    /// Acceleration and yaw rate.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Input {
        /// Forward acceleration (m/s^2).
        pub accel: f64,
        /// Yaw rate (rad/s).
        pub yaw_rate: f64,
    }

    /// Kinematics.
    pub fn dynamics(x: &State, u: &Input) -> State {
        State {
            px: x.v * x.heading.cos(),
            py: x.v * x.heading.sin(),
            heading: u.yaw_rate,
            v: u.accel,
        }
    }

    /// Position, heading error on the unit circle, speed, inputs.
    pub fn stage_residual(x: &State, u: &Input) -> [f64; 7] {
        [
            x.px,
            x.py,
            x.heading.sin(),
            1.0 - x.heading.cos(),
            x.v,
            u.accel,
            u.yaw_rate,
        ]
    }

    /// Position, heading error and speed.
    pub fn terminal_residual(x: &State) -> [f64; 5] {
        [x.px, x.py, x.heading.sin(), 1.0 - x.heading.cos(), x.v]
    }

    /// Lateral acceleration (m/s^2), distance from the origin (m), bearing of the vehicle
    /// seen from the origin (rad).
    pub fn constraints(x: &State, u: &Input) -> [f64; 3] {
        let r2 = x.px * x.px + x.py * x.py;
        [x.v * u.yaw_rate, r2.sqrt(), x.py.atan2(x.px)]
    }
}

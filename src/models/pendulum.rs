/// Damped pendulum driven by a torque at its pivot.
///
/// State `(theta, omega)`: angle from hanging straight down (rad) and its rate (rad/s).
/// Input: pivot torque (N m). Parameters: point mass (kg), rod length (m), gravity
/// (m/s^2), viscous damping at the pivot (N m s). The stage residual penalises the tip
/// position away from upright, the rate and the torque.
#[ocp_derive::ocp]
pub mod pendulum {
    /// Angle and angular rate.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct State {
        /// Angle from hanging straight down (rad).
        pub theta: f64,
        /// Angular rate (rad/s).
        pub omega: f64,
    }

    /// Torque at the pivot.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Input {
        /// Torque (N m).
        pub torque: f64,
    }

    /// Physical constants.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Params {
        /// Point mass (kg).
        pub m: f64,
        /// Rod length (m).
        pub l: f64,
        /// Gravity (m/s^2).
        pub g: f64,
        /// Viscous damping (N m s).
        pub b: f64,
    }

    /// Weight of the angular rate in the residuals.
    const RATE_WEIGHT: f64 = 0.1;

    /// Tip position relative to the pivot, `(x, y)` with y up (m).
    fn tip(theta: f64, l: f64) -> [f64; 2] {
        [l * theta.sin(), -l * theta.cos()]
    }

    /// `theta'' = (torque - b omega - m g l sin theta) / (m l^2)`.
    pub fn dynamics(x: &State, u: &Input, p: &Params) -> State {
        let inertia = p.m * p.l.powi(2);
        State {
            theta: x.omega,
            omega: (u.torque - p.b * x.omega - p.m * p.g * p.l * x.theta.sin()) / inertia,
        }
    }

    /// Tip offset from upright, weighted rate, torque.
    pub fn stage_residual(x: &State, u: &Input, p: &Params) -> [f64; 4] {
        let t = tip(x.theta, p.l);
        [t[0], t[1] - p.l, RATE_WEIGHT * x.omega, u.torque]
    }

    /// Tip offset from upright and weighted rate.
    pub fn terminal_residual(x: &State, p: &Params) -> [f64; 3] {
        let t = tip(x.theta, p.l);
        [t[0], t[1] - p.l, RATE_WEIGHT * x.omega]
    }
}

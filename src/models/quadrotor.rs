/// Planar quadrotor flying around a circular obstacle, with second derivatives.
///
/// State `(p, theta, v, omega)`: position (m), pitch (rad), velocity (m/s), pitch rate
/// (rad/s). Input: the two rotor thrusts (N). Parameters: mass (kg), the target position
/// (m), the obstacle's centre (m) and radius (m). The residuals track the target at hover
/// (thrusts at `m g / 2` each); the one path constraint is the squared distance from the
/// obstacle minus its radius squared (keep it `>= 0`). `#[ocp(hessians)]` generates the
/// weighted Hessians of every function for the exact-Hessian SQP.
#[ocp_derive::ocp(hessians)]
pub mod quadrotor {
    /// Position, pitch and their rates.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct State {
        /// Position (m).
        pub p: [f64; 2],
        /// Pitch (rad).
        pub theta: f64,
        /// Velocity (m/s).
        pub v: [f64; 2],
        /// Pitch rate (rad/s).
        pub omega: f64,
    }

    /// Rotor thrusts.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Input {
        /// Left and right thrust (N).
        pub thrust: [f64; 2],
    }

    /// Mass, target and obstacle.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Params {
        /// Mass (kg).
        pub mass: f64,
        /// Target position (m).
        pub target: [f64; 2],
        /// Obstacle centre (m).
        pub obstacle: [f64; 2],
        /// Obstacle radius (m).
        pub radius: f64,
    }

    const G: f64 = 9.81;
    /// Rotor distance from the centre (m).
    const ARM: f64 = 0.2;
    /// Pitch inertia (kg m^2).
    const INERTIA: f64 = 0.02;

    /// Continuous-time dynamics `x' = f(x, u, p)`.
    pub fn dynamics(x: &State, u: &Input, p: &Params) -> State {
        let total = u.thrust[0] + u.thrust[1];
        State {
            p: x.v,
            theta: x.omega,
            v: [
                -total * x.theta.sin() / p.mass,
                total * x.theta.cos() / p.mass - G,
            ],
            omega: (u.thrust[1] - u.thrust[0]) * ARM / INERTIA,
        }
    }

    fn squared_distance(a: [f64; 2], b: [f64; 2]) -> f64 {
        (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)
    }

    /// Stage residual: position error, pitch, velocities, thrusts about hover.
    pub fn stage_residual(x: &State, u: &Input, p: &Params) -> [f64; 8] {
        let hover = p.mass * G / 2.0;
        [
            x.p[0] - p.target[0],
            x.p[1] - p.target[1],
            x.theta,
            x.v[0],
            x.v[1],
            x.omega,
            u.thrust[0] - hover,
            u.thrust[1] - hover,
        ]
    }

    /// Terminal residual: the state's error.
    pub fn terminal_residual(x: &State, p: &Params) -> [f64; 6] {
        [
            x.p[0] - p.target[0],
            x.p[1] - p.target[1],
            x.theta,
            x.v[0],
            x.v[1],
            x.omega,
        ]
    }

    /// Clearance from the obstacle: `|p - c|^2 - r^2` (keep `>= 0`).
    pub fn constraints(x: &State, _u: &Input, p: &Params) -> [f64; 1] {
        [squared_distance(x.p, p.obstacle) - p.radius * p.radius]
    }
}

/// Cart-pole swing-up with a general (not least-squares) cost and second derivatives.
///
/// The dynamics of [`cartpole`] (theta = 0 hanging down, theta = pi upright). The stage
/// cost `w_up (1 + cos theta) + w_p p^2 + w_v (v^2 + omega^2) + w_f force^2` is zero
/// only upright at rest; its `cos` makes it nonconvex, which the SQP convexifies (see
/// `ocp_runtime::Hessian`). No residuals.
#[ocp_derive::ocp(hessians)]
pub mod cartpole_energy {
    /// Cart position, pole angle and their rates.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct State {
        /// Cart position (m).
        pub p: f64,
        /// Pole angle from hanging down (rad).
        pub theta: f64,
        /// Cart velocity (m/s).
        pub v: f64,
        /// Pole angular velocity (rad/s).
        pub omega: f64,
    }

    /// Horizontal force on the cart.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Input {
        /// Force (N).
        pub force: f64,
    }

    /// Physical constants and the cost's weights.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Params {
        /// Cart mass (kg).
        pub m_cart: f64,
        /// Pole mass (kg).
        pub m_pole: f64,
        /// Pole length to its centre of mass (m).
        pub l: f64,
        /// Gravity (m/s^2).
        pub g: f64,
        /// Weight of `1 + cos theta` (zero upright).
        pub w_up: f64,
        /// Weight of the cart position squared.
        pub w_p: f64,
        /// Weight of the velocities squared.
        pub w_v: f64,
        /// Weight of the force squared.
        pub w_f: f64,
    }

    /// Continuous-time dynamics `x' = f(x, u, p)` (those of `cartpole`).
    pub fn dynamics(x: &State, u: &Input, p: &Params) -> State {
        let s = x.theta.sin();
        let c = x.theta.cos();
        let den = p.m_cart + p.m_pole * s * s;
        State {
            p: x.v,
            theta: x.omega,
            v: (u.force + p.m_pole * s * (p.l * x.omega * x.omega + p.g * c)) / den,
            omega: (-u.force * c
                - p.m_pole * p.l * x.omega * x.omega * c * s
                - (p.m_cart + p.m_pole) * p.g * s)
                / (p.l * den),
        }
    }

    /// The swing-up cost of one stage.
    pub fn stage_cost(x: &State, u: &Input, p: &Params) -> f64 {
        p.w_up * (1.0 + x.theta.cos())
            + p.w_p * x.p * x.p
            + p.w_v * (x.v * x.v + x.omega * x.omega)
            + p.w_f * u.force * u.force
    }

    /// Ten times the stage cost's state part at the end of the horizon.
    pub fn terminal_cost(x: &State, p: &Params) -> f64 {
        10.0 * (p.w_up * (1.0 + x.theta.cos())
            + p.w_p * x.p * x.p
            + p.w_v * (x.v * x.v + x.omega * x.omega))
    }
}

/// A unicycle driving to a pose and stopping there, past a smooth bump in its cost, with
/// second derivatives.
///
/// State `(p, theta, v)`: position (m), heading (rad), speed (m/s). Input: acceleration
/// (m/s^2) and turn rate (rad/s). The cost is general (no residuals):
/// `w_a a^2 + w_omega omega^2 + w_bump exp(-|p - c|^2 / (2 sigma^2))`, the last term a
/// Gaussian hill around `c` to drive around (nonconvex). The path constraint is the lateral
/// acceleration `v omega` (it reads the input, so it also holds at stage 0); the terminal
/// constraints are the pose and speed errors to the goal (`0` for an exact stop).
#[ocp_derive::ocp(hessians)]
pub mod parking {
    /// Position, heading and speed.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct State {
        /// Position (m).
        pub p: [f64; 2],
        /// Heading (rad).
        pub theta: f64,
        /// Speed (m/s).
        pub v: f64,
    }

    /// Acceleration and turn rate.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Input {
        /// Acceleration (m/s^2).
        pub a: f64,
        /// Turn rate (rad/s).
        pub omega: f64,
    }

    /// The cost's weights, the bump and the goal.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Params {
        /// Weight of the acceleration squared.
        pub w_a: f64,
        /// Weight of the turn rate squared.
        pub w_omega: f64,
        /// Height of the bump.
        pub w_bump: f64,
        /// Centre of the bump (m).
        pub centre: [f64; 2],
        /// Width of the bump (m).
        pub sigma: f64,
        /// Goal position (m).
        pub goal: [f64; 2],
        /// Goal heading (rad).
        pub goal_theta: f64,
    }

    /// Continuous-time dynamics `x' = f(x, u)`.
    pub fn dynamics(x: &State, u: &Input) -> State {
        State {
            p: [x.v * x.theta.cos(), x.v * x.theta.sin()],
            theta: u.omega,
            v: u.a,
        }
    }

    /// Effort and the bump.
    pub fn stage_cost(x: &State, u: &Input, p: &Params) -> f64 {
        let d2 = (x.p[0] - p.centre[0]).powi(2) + (x.p[1] - p.centre[1]).powi(2);
        p.w_a * u.a * u.a
            + p.w_omega * u.omega * u.omega
            + p.w_bump * (-d2 / (2.0 * p.sigma * p.sigma)).exp()
    }

    /// Lateral acceleration `v omega`.
    pub fn constraints(x: &State, u: &Input) -> [f64; 1] {
        [x.v * u.omega]
    }

    /// Pose and speed errors at the end.
    pub fn terminal_constraints(x: &State, p: &Params) -> [f64; 4] {
        [
            x.p[0] - p.goal[0],
            x.p[1] - p.goal[1],
            x.theta - p.goal_theta,
            x.v,
        ]
    }
}

/// Cart-pole: a pole hinged on a cart that a horizontal force pushes.
///
/// State `(p, theta, v, omega)`: cart position (m), pole angle from hanging down (rad; pi
/// is upright), their rates (m/s, rad/s). Input: horizontal force on the cart (N).
/// Parameters: cart and pole masses (kg), pole length to its centre of mass (m), gravity
/// (m/s^2). Residuals regulate to the origin.
#[ocp_derive::ocp]
pub mod cartpole {
    /// Cart position, pole angle and their rates.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct State {
        /// Cart position (m).
        pub p: f64,
        /// Pole angle from hanging down (rad; pi is upright).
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

    /// Physical constants.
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
    }

    /// Continuous-time dynamics `x' = f(x, u, p)`.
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

    /// Stage residual: the state and the force.
    pub fn stage_residual(x: &State, u: &Input, _p: &Params) -> [f64; 5] {
        [x.p, x.theta, x.v, x.omega, u.force]
    }

    /// Terminal residual: the state.
    pub fn terminal_residual(x: &State, _p: &Params) -> [f64; 4] {
        [x.p, x.theta, x.v, x.omega]
    }

    /// Path constraints: the force and the cart position (bounds set at run time).
    pub fn constraints(x: &State, u: &Input, _p: &Params) -> [f64; 2] {
        [u.force, x.p]
    }
}

/// Two-link planar arm in a vertical plane, driven by joint torques, with second
/// derivatives.
///
/// State `(q, qd)`: joint angles (rad; `q1` from the horizontal, `q2` relative to the first
/// link, so `q = (-pi/2, 0)` hangs straight down) and their rates (rad/s). Input: the two
/// joint torques (N m). Links of uniform density: mass `m_i`, length `l_i`, centre of mass
/// at `l_i / 2`, inertia about it `m_i l_i^2 / 12`. Dynamics
/// `M(q) qdd + c(q, qd) + g(q) = tau` with the configuration-dependent mass matrix solved
/// in closed form. The stage residual is the joint error to `q_ref`, the rates and the
/// torques; the terminal one the joint error and the rates.
#[ocp_derive::ocp(hessians)]
pub mod two_link {
    /// Joint angles and rates.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct State {
        /// Joint angles (rad).
        pub q: [f64; 2],
        /// Joint rates (rad/s).
        pub qd: [f64; 2],
    }

    /// Joint torques.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Input {
        /// Torques at the shoulder and the elbow (N m).
        pub tau: [f64; 2],
    }

    /// Link masses and lengths, gravity, and the target.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Params {
        /// Link masses (kg).
        pub m: [f64; 2],
        /// Link lengths (m).
        pub l: [f64; 2],
        /// Gravity (m/s^2).
        pub g: f64,
        /// Target joint angles (rad).
        pub q_ref: [f64; 2],
    }

    /// Continuous-time dynamics: `qdd = M(q)^-1 (tau - c(q, qd) - g(q))`.
    pub fn dynamics(x: &State, u: &Input, p: &Params) -> State {
        let lc1 = 0.5 * p.l[0];
        let lc2 = 0.5 * p.l[1];
        let i1 = p.m[0] * p.l[0] * p.l[0] / 12.0;
        let i2 = p.m[1] * p.l[1] * p.l[1] / 12.0;
        let c2 = x.q[1].cos();
        let s2 = x.q[1].sin();
        let coupling = p.m[1] * p.l[0] * lc2;
        let m11 = i1 + i2 + p.m[0] * lc1 * lc1 + p.m[1] * (p.l[0] * p.l[0] + lc2 * lc2)
            + 2.0 * coupling * c2;
        let m12 = i2 + p.m[1] * lc2 * lc2 + coupling * c2;
        let m22 = i2 + p.m[1] * lc2 * lc2;
        // Coriolis and centrifugal torques.
        let c1 = -coupling * s2 * (2.0 * x.qd[0] * x.qd[1] + x.qd[1] * x.qd[1]);
        let cc2 = coupling * s2 * x.qd[0] * x.qd[0];
        // Gravity torques.
        let cos1 = x.q[0].cos();
        let cos12 = (x.q[0] + x.q[1]).cos();
        let g1 = (p.m[0] * lc1 + p.m[1] * p.l[0]) * p.g * cos1 + p.m[1] * lc2 * p.g * cos12;
        let g2 = p.m[1] * lc2 * p.g * cos12;
        let r1 = u.tau[0] - c1 - g1;
        let r2 = u.tau[1] - cc2 - g2;
        let det = m11 * m22 - m12 * m12;
        State {
            q: x.qd,
            qd: [(m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det],
        }
    }

    /// Stage residual: joint error, rates, torques.
    pub fn stage_residual(x: &State, u: &Input, p: &Params) -> [f64; 6] {
        [
            x.q[0] - p.q_ref[0],
            x.q[1] - p.q_ref[1],
            x.qd[0],
            x.qd[1],
            u.tau[0],
            u.tau[1],
        ]
    }

    /// Terminal residual: joint error and rates.
    pub fn terminal_residual(x: &State, p: &Params) -> [f64; 4] {
        [x.q[0] - p.q_ref[0], x.q[1] - p.q_ref[1], x.qd[0], x.qd[1]]
    }
}

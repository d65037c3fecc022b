/// Tray-shaped arm model, 21 states: joint torques, positions and rates of a 7-joint arm.
///
/// The shape of the tray-transport OCP (Selvaggio et al., eq. (7)) without the contact
/// forces: `x = (tau, q, qd)`, `u = tau_dot` (N m/s), and
/// `qdd = M^-1 (tau - C qd - n)` with the inverse inertia `M^-1`, the Coriolis matrix `C`
/// and the gravity torques `n` held constant over the horizon as parameters (as the paper
/// assumes). Units: N m, rad, rad/s.
// Indexed loops are the form #[ocp] unrolls (iterator adaptors are not read).
#[allow(clippy::needless_range_loop)]
#[ocp_derive::ocp]
pub mod arm21 {
    /// Number of joints.
    pub const N: usize = 7;

    /// Torques, joint positions, joint rates.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct State {
        /// Joint torques (N m).
        pub tau: [f64; N],
        /// Joint positions (rad).
        pub q: [f64; N],
        /// Joint rates (rad/s).
        pub qd: [f64; N],
    }

    /// Torque rates.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Input {
        /// Joint torque rates (N m/s).
        pub tau_dot: [f64; N],
    }

    /// Dynamics frozen over the horizon.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Params {
        /// Inverse joint-space inertia `M^-1`, row-major.
        pub m_inv: [[f64; N]; N],
        /// Coriolis/centrifugal matrix `C`, row-major.
        pub coriolis: [[f64; N]; N],
        /// Gravity torques `n` (N m).
        pub gravity: [f64; N],
        /// Reference joint positions (rad).
        pub q_ref: [f64; N],
    }

    /// `a b` for a 7x7 matrix and a 7-vector.
    fn mat_vec(a: &[[f64; N]; N], b: &[f64; N]) -> [f64; N] {
        let mut out = [0.0; N];
        for i in 0..N {
            for j in 0..N {
                out[i] += a[i][j] * b[j];
            }
        }
        out
    }

    /// Joint accelerations `M^-1 (tau - C qd - n)`.
    fn joint_acceleration(x: &State, p: &Params) -> [f64; N] {
        let c_qd = mat_vec(&p.coriolis, &x.qd);
        let mut rhs = [0.0; N];
        for i in 0..N {
            rhs[i] = x.tau[i] - c_qd[i] - p.gravity[i];
        }
        mat_vec(&p.m_inv, &rhs)
    }

    /// `(tau', q', qd') = (u, qd, M^-1 (tau - C qd - n))`.
    pub fn dynamics(x: &State, u: &Input, p: &Params) -> State {
        State {
            tau: u.tau_dot,
            q: x.qd,
            qd: joint_acceleration(x, p),
        }
    }

    /// Position error, rates, torque rates.
    pub fn stage_residual(x: &State, u: &Input, p: &Params) -> [f64; 21] {
        let mut y = [0.0; 21];
        for i in 0..N {
            y[i] = x.q[i] - p.q_ref[i];
            y[N + i] = x.qd[i];
            y[2 * N + i] = u.tau_dot[i];
        }
        y
    }

    /// Position error and rates.
    pub fn terminal_residual(x: &State, p: &Params) -> [f64; 14] {
        let mut y = [0.0; 14];
        for i in 0..N {
            y[i] = x.q[i] - p.q_ref[i];
            y[N + i] = x.qd[i];
        }
        y
    }
}

/// Tray-shaped arm model, 37 states: [`arm21`] plus the 16 friction-cone coefficients.
///
/// The full shape of the tray-transport OCP (Selvaggio et al., eq. (7)): `x = (tau, q, qd,
/// Lambda)`, `u = tau_dot`, with `Lambda' = W_u tau_dot + W_tau tau + w_0`, where
/// `W_u = (G F_c)^+ A`, `W_tau = (G F_c)^+ B` (16x7) and `w_0 = (G F_c)^+ C` (eq. (8)) are
/// held constant over the horizon as parameters. The constraints are `Lambda >= 0` (eq. (5))
/// with bounds set at run time.
// Indexed loops are the form #[ocp] unrolls (iterator adaptors are not read).
#[allow(clippy::needless_range_loop)]
#[ocp_derive::ocp]
pub mod arm37 {
    /// Number of joints.
    pub const N: usize = 7;
    /// Number of friction-cone coefficients (4 contacts x 4 edges).
    pub const NL: usize = 16;

    /// Torques, joint positions, joint rates, contact-force coefficients.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct State {
        /// Joint torques (N m).
        pub tau: [f64; N],
        /// Joint positions (rad).
        pub q: [f64; N],
        /// Joint rates (rad/s).
        pub qd: [f64; N],
        /// Friction-cone edge coefficients `Lambda` (N).
        pub lambda: [f64; NL],
    }

    /// Torque rates.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Input {
        /// Joint torque rates (N m/s).
        pub tau_dot: [f64; N],
    }

    /// Dynamics and contact maps frozen over the horizon.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Params {
        /// Inverse joint-space inertia `M^-1`, row-major.
        pub m_inv: [[f64; N]; N],
        /// Coriolis/centrifugal matrix `C`, row-major.
        pub coriolis: [[f64; N]; N],
        /// Gravity torques `n` (N m).
        pub gravity: [f64; N],
        /// `W_u = (G F_c)^+ A`, 16x7, row-major.
        pub w_u: [[f64; N]; NL],
        /// `W_tau = (G F_c)^+ B`, 16x7, row-major.
        pub w_tau: [[f64; N]; NL],
        /// `w_0 = (G F_c)^+ C`.
        pub w_0: [f64; NL],
        /// Reference joint positions (rad).
        pub q_ref: [f64; N],
    }

    /// `a b` for a 7x7 matrix and a 7-vector.
    fn mat_vec(a: &[[f64; N]; N], b: &[f64; N]) -> [f64; N] {
        let mut out = [0.0; N];
        for i in 0..N {
            for j in 0..N {
                out[i] += a[i][j] * b[j];
            }
        }
        out
    }

    /// `a b` for a 16x7 matrix and a 7-vector.
    fn contact_map(a: &[[f64; N]; NL], b: &[f64; N]) -> [f64; NL] {
        let mut out = [0.0; NL];
        for i in 0..NL {
            for j in 0..N {
                out[i] += a[i][j] * b[j];
            }
        }
        out
    }

    /// `(tau', q', qd', Lambda') = (u, qd, M^-1 (tau - C qd - n), W_u u + W_tau tau + w_0)`.
    pub fn dynamics(x: &State, u: &Input, p: &Params) -> State {
        let c_qd = mat_vec(&p.coriolis, &x.qd);
        let mut rhs = [0.0; N];
        for i in 0..N {
            rhs[i] = x.tau[i] - c_qd[i] - p.gravity[i];
        }
        let a_u = contact_map(&p.w_u, &u.tau_dot);
        let a_tau = contact_map(&p.w_tau, &x.tau);
        let mut lambda_dot = [0.0; NL];
        for i in 0..NL {
            lambda_dot[i] = a_u[i] + a_tau[i] + p.w_0[i];
        }
        State {
            tau: u.tau_dot,
            q: x.qd,
            qd: mat_vec(&p.m_inv, &rhs),
            lambda: lambda_dot,
        }
    }

    /// Position error, rates, torque rates.
    pub fn stage_residual(x: &State, u: &Input, p: &Params) -> [f64; 21] {
        let mut y = [0.0; 21];
        for i in 0..N {
            y[i] = x.q[i] - p.q_ref[i];
            y[N + i] = x.qd[i];
            y[2 * N + i] = u.tau_dot[i];
        }
        y
    }

    /// Position error and rates.
    pub fn terminal_residual(x: &State, p: &Params) -> [f64; 14] {
        let mut y = [0.0; 14];
        for i in 0..N {
            y[i] = x.q[i] - p.q_ref[i];
            y[N + i] = x.qd[i];
        }
        y
    }

    /// `Lambda` itself: the non-sliding constraints `Lambda >= 0` (eq. (5)).
    pub fn constraints(x: &State, _u: &Input, _p: &Params) -> [f64; NL] {
        x.lambda
    }
}

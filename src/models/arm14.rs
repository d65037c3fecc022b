/// Tray-shaped model of a 14-joint arm, 58 states: [`arm37`] with twice the joints.
///
/// "14 joints' worth of states" for the scaling benchmark: the structure of
/// [`arm37`] (Selvaggio et al., eq. (7)) with n = 14, `x = (tau, q, qd, Lambda)`
/// (14 + 14 + 14 + 16 = 58), `u = tau_dot` (14), `qdd = M^-1 (tau - C qd - n)` and
/// `Lambda' = W_u tau_dot + W_tau tau + w_0` with all matrices held over the horizon as
/// parameters, constraints `Lambda >= 0` (eq. (5)) with bounds set at run time. Units: N m,
/// rad, rad/s, N. (In its own file: the `ocp-derive` expansion test walks the modules of
/// `arm.rs` by name.)
// Indexed loops are the form #[ocp] unrolls (iterator adaptors are not read).
#[allow(clippy::needless_range_loop)]
#[ocp_derive::ocp]
pub mod arm58 {
    /// Number of joints.
    pub const N: usize = 14;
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
        /// Inverse joint-space inertia `M^-1`, 14x14, row-major.
        pub m_inv: [[f64; N]; N],
        /// Coriolis/centrifugal matrix `C`, 14x14, row-major.
        pub coriolis: [[f64; N]; N],
        /// Gravity torques `n` (N m).
        pub gravity: [f64; N],
        /// `W_u = (G F_c)^+ A`, 16x14, row-major.
        pub w_u: [[f64; N]; NL],
        /// `W_tau = (G F_c)^+ B`, 16x14, row-major.
        pub w_tau: [[f64; N]; NL],
        /// `w_0 = (G F_c)^+ C`.
        pub w_0: [f64; NL],
        /// Reference joint positions (rad).
        pub q_ref: [f64; N],
    }

    /// `a b` for a 14x14 matrix and a 14-vector.
    fn mat_vec(a: &[[f64; N]; N], b: &[f64; N]) -> [f64; N] {
        let mut out = [0.0; N];
        for i in 0..N {
            for j in 0..N {
                out[i] += a[i][j] * b[j];
            }
        }
        out
    }

    /// `a b` for a 16x14 matrix and a 14-vector.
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
    pub fn stage_residual(x: &State, u: &Input, p: &Params) -> [f64; 42] {
        let mut y = [0.0; 42];
        for i in 0..N {
            y[i] = x.q[i] - p.q_ref[i];
            y[N + i] = x.qd[i];
            y[2 * N + i] = u.tau_dot[i];
        }
        y
    }

    /// Position error and rates.
    pub fn terminal_residual(x: &State, p: &Params) -> [f64; 28] {
        let mut y = [0.0; 28];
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

#[cfg(test)]
mod arm58_tests {
    use super::arm58;

    #[test]
    fn arm58_has_the_tray_shape_and_exact_jacobians() {
        assert_eq!(
            (arm58::NX, arm58::NU, arm58::NP, arm58::NH),
            (58, 14, 884, 16)
        );
        let x: [f64; arm58::NX] = std::array::from_fn(|i| ((i as f64) * 0.37).sin());
        let u: [f64; arm58::NU] = std::array::from_fn(|i| ((i as f64) * 0.91).cos());
        let p: [f64; arm58::NP] = std::array::from_fn(|i| ((i as f64) * 0.13).sin() * 0.5);
        let report = ocp_runtime::check_model(&arm58::Model, &x, &u, &p).unwrap();
        assert!(report.within(1e-6), "{report}");
        // tau' = u, q' = qd, Lambda' = W_u u + W_tau tau + w_0: the Lambda rows do not
        // depend on q, qd or Lambda.
        let (_, jx, ju) = arm58::dynamics_jacobian(&x, &u, &p);
        assert_eq!(ju[0][0], 1.0);
        assert_eq!(jx[14][28], 1.0);
        assert!((14..58).all(|j| jx[42][j] == 0.0));
    }
}

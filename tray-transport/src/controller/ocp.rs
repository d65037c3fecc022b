//! The tray OCP of eq. (6)-(7), declared with `#[ocp_derive::ocp]`.
//!
//! Extended state x = (tau, q, q-dot, Lambda), 7 + 7 + 7 + 16 = 37 for n_c = 4 contacts with
//! k = 4 cone edges; input u = tau-dot (7). Dynamics (7) with the matrices of (2) and (8) as
//! parameters, row-major:
//!
//! ```text
//! tau'    = u
//! q'      = q-dot
//! q-dot'  = Minv_tilde (tau - C_tilde q-dot - n_tilde)
//! Lambda' = W_u u + W_tau tau + W_qd q-dot + w_0,
//!           W_u = (G F-hat)^+ A,  W_tau = (G F-hat)^+ B,  w_0 = (G F-hat)^+ C,
//!           W_qd = (G F-hat)^+ N_qd
//! ```
//!
//! W_qd is an addition to the paper's (7): freezing n_o over the horizon hides that turning
//! the tray turns gravity in the object frame, n_o-dot = (-m [R^T g]x omega_o, 0) with
//! omega_o = J_o,omega q-dot, so the frozen prediction believes tilting is free for Lambda.
//! With W_qd the tilt rate enters Lambda's prediction (linear in the state q-dot, exact at
//! the frozen rotation).
//!
//! Costs (6): stage residual (x, u), terminal residual x, each with two more rows J_tilt q
//! (an addition: the tray's tilt to first order, weighted apart, because the joint-space
//! costs of (6) price a tilt of the tray like any other joint error, while a tilt of
//! atan(mu cos(pi/k)) = 8 degrees alone uses up the whole friction pyramid); the references
//! x* and the diagonal
//! weights Q, R, Q_e are set at run time by the controller (`0.5 ||y - y_ref||^2_W`, so the
//! paper's `||.||^2_Q` is `W = 2 Q`). Bounds on q, q-dot, tau, tau-dot and Lambda >= 0 are
//! state and input bounds of the solver, also set at run time.

/// The tray OCP module (generated Jacobians, `Model` for `ocp-runtime`).
///
/// The macro reads `for i in 0..K` loops with constant bounds (unrolled), not iterators,
/// hence the allowed range loops.
#[allow(clippy::needless_range_loop, clippy::manual_memcpy)]
#[ocp_derive::ocp]
pub mod tray {
    /// Number of joints.
    pub const NJ: usize = 7;
    /// Number of contact force coefficients k n_c.
    pub const NL: usize = 16;

    /// Extended state x = (tau, q, q-dot, Lambda) of eq. (7).
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct State {
        /// Joint torques tau (N m).
        pub tau: [f64; 7],
        /// Joint positions q (rad).
        pub q: [f64; 7],
        /// Joint velocities q-dot (rad/s).
        pub qd: [f64; 7],
        /// Contact force coefficients Lambda (N), contact-major, k = 4 edges per contact.
        pub lambda: [f64; 16],
    }

    /// Input u = tau-dot (N m/s).
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Input {
        /// Torque rates (N m/s).
        pub tau_dot: [f64; 7],
    }

    /// Matrices of (2) and (8) held over the horizon (or per stage), row-major.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Params {
        /// M-tilde^-1 (7 x 7).
        pub minv: [[f64; 7]; 7],
        /// C-tilde (7 x 7), plus the joint viscous damping when the controller compensates it.
        pub c: [[f64; 7]; 7],
        /// n-tilde (7).
        pub n: [f64; 7],
        /// W_u = (G F-hat)^+ A (16 x 7).
        pub w_u: [[f64; 7]; 16],
        /// W_tau = (G F-hat)^+ B (16 x 7).
        pub w_tau: [[f64; 7]; 16],
        /// w_0 = (G F-hat)^+ C (16).
        pub w_0: [f64; 16],
        /// W_qd = (G F-hat)^+ N_qd (16 x 7): the rate of the object's gravity wrench as the
        /// tray turns, n_o-dot = (-m [R^T g]x J_o,omega q-dot, 0), linear in q-dot.
        pub w_qd: [[f64; 7]; 16],
        /// J_tilt (2 x 7): the world x and y rows of the object frame's angular Jacobian,
        /// so that J_tilt (q - q*) is the tray's tilt error to first order.
        pub j_tilt: [[f64; 7]; 2],
    }

    /// Continuous-time dynamics (7).
    pub fn dynamics(x: &State, u: &Input, p: &Params) -> State {
        let mut h = [0.0; 7];
        for i in 0..7 {
            let mut s = x.tau[i] - p.n[i];
            for j in 0..7 {
                s -= p.c[i][j] * x.qd[j];
            }
            h[i] = s;
        }
        let mut qdd = [0.0; 7];
        for i in 0..7 {
            let mut s = 0.0;
            for j in 0..7 {
                s += p.minv[i][j] * h[j];
            }
            qdd[i] = s;
        }
        let mut lambda_dot = [0.0; 16];
        for i in 0..16 {
            let mut s = p.w_0[i];
            for j in 0..7 {
                s += p.w_u[i][j] * u.tau_dot[j] + p.w_tau[i][j] * x.tau[j] + p.w_qd[i][j] * x.qd[j];
            }
            lambda_dot[i] = s;
        }
        State {
            tau: u.tau_dot,
            q: x.qd,
            qd: qdd,
            lambda: lambda_dot,
        }
    }

    /// Stage residual y = (tau, q, q-dot, Lambda, tau-dot, J_tilt q), tracked against
    /// (x*, 0, J_tilt q*).
    pub fn stage_residual(x: &State, u: &Input, p: &Params) -> [f64; 46] {
        let mut y = [0.0; 46];
        for r in 0..2 {
            let mut s = 0.0;
            for j in 0..7 {
                s += p.j_tilt[r][j] * x.q[j];
            }
            y[44 + r] = s;
        }
        for i in 0..7 {
            y[i] = x.tau[i];
            y[7 + i] = x.q[i];
            y[14 + i] = x.qd[i];
            y[37 + i] = u.tau_dot[i];
        }
        for i in 0..16 {
            y[21 + i] = x.lambda[i];
        }
        y
    }

    /// Terminal residual y_N = (x, J_tilt q), tracked against (x*(T), J_tilt q*(T)).
    pub fn terminal_residual(x: &State, p: &Params) -> [f64; 39] {
        let mut y = [0.0; 39];
        for r in 0..2 {
            let mut s = 0.0;
            for j in 0..7 {
                s += p.j_tilt[r][j] * x.q[j];
            }
            y[37 + r] = s;
        }
        for i in 0..7 {
            y[i] = x.tau[i];
            y[7 + i] = x.q[i];
            y[14 + i] = x.qd[i];
        }
        for i in 0..16 {
            y[21 + i] = x.lambda[i];
        }
        y
    }
}

/// Offset of tau in the state vector.
pub const TAU: usize = 0;
/// Offset of q in the state vector.
pub const Q: usize = 7;
/// Offset of q-dot in the state vector.
pub const QD: usize = 14;
/// Offset of Lambda in the state vector.
pub const LAMBDA: usize = 21;
/// Number of states NX = 37.
pub const NX: usize = tray::NX;
/// Number of inputs NU = 7.
pub const NU: usize = tray::NU;
/// Number of parameters NP = 471.
pub const NP: usize = tray::NP;
/// Length of the stage residual NY = 46.
pub const NY: usize = tray::NY;
/// Number of contact force coefficients (16).
pub const N_LAMBDA: usize = tray::NL;

/// Offsets of the parameter blocks in the flat parameter vector (row-major matrices).
pub mod param_offsets {
    /// M-tilde^-1.
    pub const MINV: usize = 0;
    /// C-tilde.
    pub const C: usize = 49;
    /// n-tilde.
    pub const N: usize = 98;
    /// W_u.
    pub const W_U: usize = 105;
    /// W_tau.
    pub const W_TAU: usize = 217;
    /// w_0.
    pub const W_0: usize = 329;
    /// W_qd.
    pub const W_QD: usize = 345;
    /// J_tilt.
    pub const J_TILT: usize = 457;
}

/// Offset of the tilt rows J_tilt q in the stage residual.
pub const TILT: usize = 44;
/// Offset of the tilt rows in the terminal residual.
pub const TILT_TERMINAL: usize = 37;
/// Length of the terminal residual NYN = 39.
pub const NYN: usize = tray::NYN;

#[cfg(test)]
mod tests {
    use super::*;
    use ocp_runtime::OcpModel;

    #[test]
    fn dimensions_and_layout_match_the_paper() {
        assert_eq!((NX, NU, NP, NY, NYN), (37, 7, 471, 46, 39));
        assert_eq!(param_offsets::W_0 + N_LAMBDA, param_offsets::W_QD);
        assert_eq!(param_offsets::W_QD + N_LAMBDA * 7, param_offsets::J_TILT);
        assert_eq!(param_offsets::J_TILT + 14, NP);
        assert_eq!(<tray::Model as OcpModel>::NH, 0);
    }

    #[test]
    fn generated_jacobians_match_finite_differences() {
        let x: [f64; NX] = std::array::from_fn(|i| ((i as f64) * 0.37).sin());
        let u: [f64; NU] = std::array::from_fn(|i| ((i as f64) * 0.91).cos());
        let p: [f64; NP] = std::array::from_fn(|i| ((i as f64) * 0.13).sin() * 0.5);
        let (f, jx, ju) = tray::dynamics_jacobian(&x, &u, &p);
        let f_of = |x: &[f64; NX], u: &[f64; NU]| {
            tray::dynamics(
                &tray::State::from_array(x),
                &tray::Input::from_array(u),
                &tray::Params::from_array(&p),
            )
            .to_array()
        };
        assert_eq!(f, f_of(&x, &u));
        let h = 1e-6;
        for j in 0..NX {
            let (mut xp, mut xm) = (x, x);
            xp[j] += h;
            xm[j] -= h;
            let (fp, fm) = (f_of(&xp, &u), f_of(&xm, &u));
            for i in 0..NX {
                assert!(
                    ((fp[i] - fm[i]) / (2.0 * h) - jx[i][j]).abs() < 1e-7,
                    "d f{i}/d x{j}"
                );
            }
        }
        for j in 0..NU {
            let (mut up, mut um) = (u, u);
            up[j] += h;
            um[j] -= h;
            let (fp, fm) = (f_of(&x, &up), f_of(&x, &um));
            for i in 0..NX {
                assert!(
                    ((fp[i] - fm[i]) / (2.0 * h) - ju[i][j]).abs() < 1e-7,
                    "d f{i}/d u{j}"
                );
            }
        }
        // tau' = u exactly, Lambda' = w_u u + ...
        assert_eq!(ju[0][0], 1.0);
        assert_eq!(ju[LAMBDA][0], p[param_offsets::W_U]);
    }
}

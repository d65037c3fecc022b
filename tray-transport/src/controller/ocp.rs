//! The tray OCP of eq. (6)-(7) with the path coordinate, declared with `#[ocp_derive::ocp]`.
//!
//! Extended state x = (tau, q, q-dot, Lambda, s, s-dot, s-ddot), 7 + 7 + 7 + 16 + 3 = 40 for
//! n_c = 4 contacts with k = 4 cone edges; input u = (tau-dot, s-dddot) (8). The arm's part
//! is the paper's; the path coordinate s (see [`crate::path`]) is a triple integrator with
//! its jerk as input, the same jerk-input structure as the arm's torques. Dynamics (7) with
//! the matrices of (2) and (8) as parameters, row-major:
//!
//! ```text
//! tau'    = u_tau
//! q'      = q-dot
//! q-dot'  = Minv_tilde (tau - C_tilde q-dot - n_tilde)
//! Lambda' = W_u u_tau + W_tau tau + W_qd q-dot + w_0,
//!           W_u = (G F-hat)^+ A,  W_tau = (G F-hat)^+ B,  w_0 = (G F-hat)^+ C,
//!           W_qd = (G F-hat)^+ N_qd
//! (s, s-dot, s-ddot)' = (s-dot, s-ddot, u_s)
//! ```
//!
//! W_qd is an addition to the paper's (7): freezing n_o over the horizon hides that turning
//! the tray turns gravity in the object frame, n_o-dot = (-m [R^T g]x omega_o, 0) with
//! omega_o = J_o,omega q-dot, so the frozen prediction believes tilting is free for Lambda.
//! With W_qd the tilt rate enters Lambda's prediction (linear in the state q-dot, exact at
//! the frozen rotation).
//!
//! # Costs: the reference along the path
//! The references of (6) are functions of the path state: q*(s), q-dot* = q'(s) s-dot,
//! tau* = a(s) s-ddot + b(s) s-dot^2 + c(s) + d(s) s-dot and Lambda* the same with the
//! wrench's coefficients through (G F-hat)^+ ([`crate::path::PathDynamics`]). They enter
//! linearised in s about a point s-bar of each stage (the previous plan's s there, a
//! parameter): q*(s) = q*(s-bar) + q'(s-bar) (s - s-bar), q'(s) = q'(s-bar) +
//! q''(s-bar) (s - s-bar), the coefficients a..d frozen at s-bar; the dependence on s-dot
//! and s-ddot is exact. The residuals are the errors themselves (y_ref = 0):
//!
//! ```text
//! y = (tau - tau*, q - q*, q-dot - q-dot*, Lambda - Lambda*, u_tau,
//!      J_tilt (q - q*), s-dot - s-dot_ref, s-ddot, u_s)              (49, stage)
//! y_N = (tau - tau*, q - q*, q-dot - q-dot*, Lambda - Lambda*,
//!        J_tilt (q - q*), s-dot - s-dot_ref, s-ddot)                 (41, terminal)
//! ```
//!
//! J_tilt q is the tray's tilt to first order (an addition: the joint-space costs of (6)
//! price a tilt of the tray like any other joint error, while a tilt of
//! atan(mu cos(pi/k)) = 8 degrees alone uses up the whole friction pyramid). s-dot_ref is
//! the commanded path speed capped by the time-optimal planner's profile
//! ([`crate::planner`]); with s-dot pinned (input u_s = 0, s-dot = the speed factor) the
//! OCP is the paper's fixed-time tracking, s = f t. Weights are set at run time
//! (`0.5 ||y||^2_W`, so the paper's `||.||^2_Q` is `W = 2 Q`); bounds on q, q-dot, tau,
//! tau-dot, Lambda >= 0 and on the path state (0 <= s-dot, s <= S + a run-out) are the
//! solver's state and input bounds, also set at run time.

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

    /// Extended state x = (tau, q, q-dot, Lambda) of eq. (7) and the path state.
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
        /// Path coordinate and its rates (s, s-dot, s-ddot).
        pub path: [f64; 3],
    }

    /// Input u = (tau-dot, s-dddot).
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Input {
        /// Torque rates (N m/s).
        pub tau_dot: [f64; 7],
        /// Jerk of the path coordinate.
        pub path_jerk: f64,
    }

    /// Matrices of (2) and (8) held over the horizon (or per stage), row-major, and the
    /// stage's path reference.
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
        /// The path reference's linearisation point s-bar (the reference block starts here,
        /// [`super::reference_offsets`]).
        pub s_bar: f64,
        /// q*(s-bar) (rad).
        pub q_ref: [f64; 7],
        /// q'(s-bar).
        pub dq_ref: [f64; 7],
        /// q''(s-bar).
        pub ddq_ref: [f64; 7],
        /// Torque coefficient a(s-bar) of s-ddot (N m).
        pub tau_a: [f64; 7],
        /// Torque coefficient b(s-bar) of s-dot^2 (N m).
        pub tau_b: [f64; 7],
        /// Torque coefficient c(s-bar), the static torque (N m).
        pub tau_c: [f64; 7],
        /// Torque coefficient d(s-bar) of s-dot, the damping (N m).
        pub tau_d: [f64; 7],
        /// Lambda* coefficient (G F-hat)^+ A(s-bar) of s-ddot (N).
        pub lambda_a: [f64; 16],
        /// Lambda* coefficient (G F-hat)^+ B(s-bar) of s-dot^2 (N).
        pub lambda_b: [f64; 16],
        /// Lambda* constant (G F-hat)^+ C(s-bar) (N).
        pub lambda_c: [f64; 16],
        /// The path speed to track, s-dot_ref.
        pub speed_ref: f64,
    }

    /// The errors shared by the stage and terminal residuals: (tau - tau*, q - q*,
    /// q-dot - q-dot*, Lambda - Lambda*, J_tilt (q - q*), s-dot - s-dot_ref, s-ddot).
    fn path_errors(x: &State, p: &Params) -> [f64; 41] {
        let ds = x.path[0] - p.s_bar;
        let sd = x.path[1];
        let sdd = x.path[2];
        let mut e = [0.0; 41];
        for i in 0..7 {
            e[i] =
                x.tau[i] - (p.tau_a[i] * sdd + p.tau_b[i] * sd * sd + p.tau_c[i] + p.tau_d[i] * sd);
            e[7 + i] = x.q[i] - p.q_ref[i] - p.dq_ref[i] * ds;
            e[14 + i] = x.qd[i] - (p.dq_ref[i] + p.ddq_ref[i] * ds) * sd;
        }
        for i in 0..16 {
            e[21 + i] =
                x.lambda[i] - (p.lambda_a[i] * sdd + p.lambda_b[i] * sd * sd + p.lambda_c[i]);
        }
        for k in 0..2 {
            let mut t = 0.0;
            for j in 0..7 {
                t += p.j_tilt[k][j] * e[7 + j];
            }
            e[37 + k] = t;
        }
        e[39] = sd - p.speed_ref;
        e[40] = sdd;
        e
    }

    /// Continuous-time dynamics (7) and the path coordinate's triple integrator.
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
            path: [x.path[1], x.path[2], u.path_jerk],
        }
    }

    /// Stage residual y (49, see the module docs), tracked against 0.
    pub fn stage_residual(x: &State, u: &Input, p: &Params) -> [f64; 49] {
        let e = path_errors(x, p);
        let mut y = [0.0; 49];
        for i in 0..37 {
            y[i] = e[i];
        }
        for i in 0..7 {
            y[37 + i] = u.tau_dot[i];
        }
        for i in 0..4 {
            y[44 + i] = e[37 + i];
        }
        y[48] = u.path_jerk;
        y
    }

    /// Terminal residual y_N (41, see the module docs), tracked against 0.
    pub fn terminal_residual(x: &State, p: &Params) -> [f64; 41] {
        path_errors(x, p)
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
/// Offset of the path state (s, s-dot, s-ddot) in the state vector.
pub const PATH: usize = 37;
/// Number of arm states (tau, q, q-dot, Lambda): the paper's extended state, 37.
pub const NX_ARM: usize = 37;
/// Number of states NX = 40.
pub const NX: usize = tray::NX;
/// Number of inputs NU = 8.
pub const NU: usize = tray::NU;
/// Offset of the path jerk in the input vector.
pub const PATH_JERK: usize = 7;
/// Number of parameters NP = 570.
pub const NP: usize = tray::NP;
/// Length of the stage residual NY = 49.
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
    /// The path reference block ([`super::reference_offsets`] within it).
    pub const REFERENCE: usize = 471;
}

/// Offsets within a model's path reference block (the `Params` fields from `s_bar` to
/// `speed_ref` of both tray models, in declaration order).
pub mod reference_offsets {
    /// s-bar.
    pub const S_BAR: usize = 0;
    /// q*(s-bar).
    pub const Q: usize = 1;
    /// q'(s-bar).
    pub const DQ: usize = 8;
    /// q''(s-bar).
    pub const DDQ: usize = 15;
    /// Torque coefficient a.
    pub const TAU_A: usize = 22;
    /// Torque coefficient b.
    pub const TAU_B: usize = 29;
    /// Torque coefficient c.
    pub const TAU_C: usize = 36;
    /// Torque coefficient d.
    pub const TAU_D: usize = 43;
    /// Lambda* coefficient of s-ddot.
    pub const LAMBDA_A: usize = 50;
    /// Lambda* coefficient of s-dot^2.
    pub const LAMBDA_B: usize = 66;
    /// Lambda* constant.
    pub const LAMBDA_C: usize = 82;
    /// s-dot_ref.
    pub const SPEED: usize = 98;
    /// Length of the block.
    pub const LEN: usize = 99;
}

/// Rows of the stage residual (49) and the terminal residual (41, the same up to the
/// tilt rows).
pub mod residual_rows {
    /// tau - tau*.
    pub const TAU: usize = 0;
    /// q - q*.
    pub const Q: usize = 7;
    /// q-dot - q-dot*.
    pub const QD: usize = 14;
    /// Lambda - Lambda*.
    pub const LAMBDA: usize = 21;
    /// tau-dot (stage only).
    pub const TAU_DOT: usize = 37;
    /// J_tilt (q - q*): 44 in the stage residual.
    pub const TILT: usize = 44;
    /// J_tilt (q - q*) in the terminal residual.
    pub const TILT_TERMINAL: usize = 37;
    /// s-dot - s-dot_ref, then s-ddot, in the stage residual (46, 47).
    pub const SPEED: usize = 46;
    /// The same in the terminal residual (39, 40).
    pub const SPEED_TERMINAL: usize = 39;
    /// The path jerk (stage only).
    pub const PATH_JERK: usize = 48;
}

/// Length of the terminal residual NYN = 41.
pub const NYN: usize = tray::NYN;

#[cfg(test)]
mod tests {
    use super::*;
    use ocp_runtime::OcpModel;

    #[test]
    fn dimensions_and_layout() {
        assert_eq!((NX, NU, NP, NY, NYN), (40, 8, 570, 49, 41));
        assert_eq!(param_offsets::W_0 + N_LAMBDA, param_offsets::W_QD);
        assert_eq!(param_offsets::W_QD + N_LAMBDA * 7, param_offsets::J_TILT);
        assert_eq!(param_offsets::J_TILT + 14, param_offsets::REFERENCE);
        assert_eq!(param_offsets::REFERENCE + reference_offsets::LEN, NP);
        assert_eq!(<tray::Model as OcpModel>::NH, 0);
        // The reference block's offsets are the fields' positions.
        let mut p = [0.0; NP];
        let r = param_offsets::REFERENCE;
        p[r + reference_offsets::S_BAR] = 1.0;
        p[r + reference_offsets::Q + 6] = 2.0;
        p[r + reference_offsets::DDQ] = 3.0;
        p[r + reference_offsets::TAU_D + 6] = 4.0;
        p[r + reference_offsets::LAMBDA_C + 15] = 5.0;
        p[r + reference_offsets::SPEED] = 6.0;
        let params = tray::Params::from_array(&p);
        assert_eq!(params.s_bar, 1.0);
        assert_eq!(params.q_ref[6], 2.0);
        assert_eq!(params.ddq_ref[0], 3.0);
        assert_eq!(params.tau_d[6], 4.0);
        assert_eq!(params.lambda_c[15], 5.0);
        assert_eq!(params.speed_ref, 6.0);
        // The dynamics read the matrices only, not the reference: the Jacobian cache keys
        // on them.
        assert_eq!(
            tray::DYNAMICS_PARAMS,
            &(0..param_offsets::J_TILT).collect::<Vec<_>>()[..]
        );
    }

    #[test]
    fn generated_jacobians_match_finite_differences() {
        let x: [f64; NX] = std::array::from_fn(|i| ((i as f64) * 0.37).sin());
        let u: [f64; NU] = std::array::from_fn(|i| ((i as f64) * 0.91).cos());
        let p: [f64; NP] = std::array::from_fn(|i| ((i as f64) * 0.13).sin() * 0.5);
        let report = ocp_runtime::check_model(&tray::Model, &x, &u, &p).unwrap();
        assert!(report.within(1e-6), "{report}");
        let (_, _, ju) = tray::dynamics_jacobian(&x, &u, &p);
        // tau' = u exactly, Lambda' = w_u u + ..., s-ddot' = the path jerk.
        assert_eq!(ju[0][0], 1.0);
        assert_eq!(ju[LAMBDA][0], p[param_offsets::W_U]);
        assert_eq!(ju[PATH + 2][PATH_JERK], 1.0);
    }

    /// With s at the linearisation point the residual's errors are the exact reference
    /// errors: q - q*(s-bar), q-dot - q'(s-bar) s-dot, tau - tau*(s-dot, s-ddot), ...
    #[test]
    fn residual_is_the_reference_error_at_the_linearisation_point() {
        let mut p: [f64; NP] = std::array::from_fn(|i| ((i as f64) * 0.29).cos());
        let r = param_offsets::REFERENCE;
        let s_bar = 1.7;
        p[r + reference_offsets::S_BAR] = s_bar;
        let mut x: [f64; NX] = std::array::from_fn(|i| ((i as f64) * 0.41).sin());
        let (sd, sdd) = (0.8, -0.3);
        x[PATH] = s_bar;
        x[PATH + 1] = sd;
        x[PATH + 2] = sdd;
        let u: [f64; NU] = std::array::from_fn(|i| i as f64);
        let (y, _, _) = tray::stage_residual_jacobian(&x, &u, &p);
        let at = |o: usize, i: usize| p[r + o + i];
        use reference_offsets as o;
        for i in 0..7 {
            let tau = at(o::TAU_A, i) * sdd
                + at(o::TAU_B, i) * sd * sd
                + at(o::TAU_C, i)
                + at(o::TAU_D, i) * sd;
            assert!((y[residual_rows::TAU + i] - (x[TAU + i] - tau)).abs() < 1e-12);
            assert!((y[residual_rows::Q + i] - (x[Q + i] - at(o::Q, i))).abs() < 1e-12);
            assert!((y[residual_rows::QD + i] - (x[QD + i] - at(o::DQ, i) * sd)).abs() < 1e-12);
            assert_eq!(y[residual_rows::TAU_DOT + i], u[i]);
        }
        for i in 0..16 {
            let l = at(o::LAMBDA_A, i) * sdd + at(o::LAMBDA_B, i) * sd * sd + at(o::LAMBDA_C, i);
            assert!((y[residual_rows::LAMBDA + i] - (x[LAMBDA + i] - l)).abs() < 1e-12);
        }
        assert!((y[residual_rows::SPEED] - (sd - at(o::SPEED, 0))).abs() < 1e-12);
        assert_eq!(y[residual_rows::SPEED + 1], sdd);
        assert_eq!(y[residual_rows::PATH_JERK], u[PATH_JERK]);
        let (yn, _) = tray::terminal_residual_jacobian(&x, &p);
        assert_eq!(&yn[..37], &y[..37]);
        assert_eq!(&yn[37..41], &y[44..48]);
    }
}

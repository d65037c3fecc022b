//! The reduced tray OCP: 21 arm states (tau, q, q-dot) and the path state, Lambda an affine
//! function of the state.
//!
//! The paper's formulation ([`super::ocp`]) carries the contact force coefficients Lambda
//! as 16 extra states driven by eq. (7)-(8). Under the same frozen matrices Lambda is not
//! an independent quantity: it is the minimum-norm force distribution of the object wrench
//! F_o, and F_o is fixed by the object's acceleration, which eq. (1) gives as an affine
//! function of (tau, q-dot). This module eliminates Lambda into that affine map and uses it
//! as 16 general constraints (the non-sliding constraint (5)) and as the tracking residual.
//!
//! # Derivation
//! With M-tilde, C-tilde, n-tilde of (2), J_o, J_o-dot, M_o, C_o, n_o frozen at the
//! linearisation point (q_0, q-dot_0) (the paper's assumption, section II.B) and D the joint
//! viscous damping the prediction includes (zero when not compensated), the model's joint
//! acceleration is
//!
//! ```text
//! q-ddot = M~^-1 (tau - (C~ + D) q-dot - n~)
//! ```
//!
//! and the object body wrench (Newton-Euler in {O}, see `object::dynamics`) along it
//!
//! ```text
//! F_o = M_o (J_o q-ddot + J_o-dot q-dot) + C_o J_o q-dot + n_o(q)
//!     = A tau + K q-dot + n_o(q) - A n~,
//! A   = M_o J_o M~^-1                                  (eq. (8)'s A),
//! K   = M_o J_o-dot + C_o J_o - A (C~ + D).
//! ```
//!
//! The only configuration dependence kept is the one the paper's formulation keeps through
//! W_qd ([`super::ocp`]): turning the tray turns gravity in {O},
//! n_o(q) = n_o(q_0) + N_qd (q - q_0) to first order, with N_qd = d n_o / d q =
//! (-m \[R^T g\]x J_o,omega, 0) (`ParameterBuilder::gravity_turn_rate`). With the minimum
//! two-norm solution of F_o = G F-hat Lambda (the paper's choice), Lambda = (G F-hat)^+ F_o:
//!
//! ```text
//! Lambda(x) = L_tau tau + L_q q + L_qd q-dot + l_0 + d,
//! L_tau = (G F-hat)^+ A,   L_qd = (G F-hat)^+ K,   L_q = (G F-hat)^+ N_qd,
//! l_0   = (G F-hat)^+ (n_o(q_0) - A n~ - N_qd q_0),
//! ```
//!
//! affine in the state and independent of the input u = tau-dot (the jerk only enters
//! Lambda's rate). `d` is the offset-free feedback of the F/T measurement: at every step
//! `d = Lambda_measured - (Lambda(x_0) with d = 0)`, held over the horizon as a parameter
//! (the constant output-disturbance model of offset-free MPC), so that Lambda(x_0) equals
//! the measured Lambda as the paper's x_0 does, and the model error (mass, friction,
//! unmodelled dynamics) the wrench reveals shifts the whole predicted Lambda.
//!
//! # Relation to the paper's 37-state prediction
//! Differentiating Lambda(x) along the reduced dynamics gives
//! `Lambda-dot = (G F-hat)^+ (A u + K q-ddot + N_qd q-dot)`; the paper's (7) with the derived
//! rates (`contact_rate_matrices_derived`) and W_qd integrates
//! `(G F-hat)^+ (A u + K M~^-1 (tau - C~ q-dot_0 - n~) + N_qd q-dot)`, i.e. the same with the
//! C~ q-dot term of q-ddot frozen at q-dot_0. Without damping (D = 0) the two predictions
//! start from the same Lambda (the offset makes Lambda(x_0) the measured one) with the same
//! rate, so they agree to first order and differ by O(t^2) (a test in
//! `tests/controller_reduced.rs`); with D != 0 the paper's rates also leave out the damping
//! that its q-ddot includes, and their rates differ by (G F-hat)^+ (K M~^-1 D q-dot_0 + A D q-ddot)
//! at t = 0 (small: the URDF's damping is a few N m s/rad). The reduced map is the exact
//! wrench of the model's own prediction.
//!
//! # The OCP
//! Dynamics: tau' = u_tau, q' = q-dot, q-dot' = M~^-1 (tau - C q-dot - n~) with C = C~ + D
//! (the `c` parameter, as in the paper's module), and the path coordinate's triple
//! integrator (s, s-dot, s-ddot)' = (s-dot, s-ddot, u_s): 24 states, 8 inputs. Stage and
//! terminal residuals are those of [`super::ocp`] (the errors to the path reference, 49 and
//! 41 rows in the same layout) with Lambda(x) in place of the Lambda state. Constraints: the
//! non-sliding constraint (5) on the next stage of the discretised prediction,
//! h(x_k, u_k) = Lambda(x_{k+1}) >= 0 (16 soft general rows, the same L1/L2 penalties as the
//! paper's soft state bounds). For frozen parameters the shooting map of the runtime (RK4)
//! is affine, x_{k+1} = A_d x_k + B_d u_k + c_d, so
//!
//! ```text
//! h(x_k, u_k) = H_x x_k + H_u u_k + h_0,   H_x = L' A_d,  H_u = L' B_d,  h_0 = L' c_d + l',
//! ```
//!
//! with L = [L_tau L_q L_qd], l = l_0 + d of the next stage (the same stage when the
//! parameters are held), over the 21 arm states (the path state does not enter Lambda).
//! The controller computes A_d, B_d, c_d with the same integrator and writes H_x, H_u, h_0
//! as parameters. On stages k = 0..N-1 this constrains Lambda on stages 1..N, exactly the
//! stages of the paper's state bounds (the runtime has path constraints on 0..N-1 only, and
//! Lambda(x_0) is the measurement). Bounds on tau, q, q-dot, tau-dot and the path state as
//! in the paper's formulation.

/// The reduced tray OCP as a module for `#[ocp]`, with `$nc` contact rows: one body, one
/// generated model per contact-row count (the faces of the four-edge and the eight-edge
/// pyramids' contact wrench cones), so that a controller with four-edge pyramids does not
/// carry the eight-edge cone's rows.
///
/// The macro reads `for i in 0..K` loops with constant bounds (unrolled), not iterators,
/// hence the allowed range loops.
macro_rules! reduced_ocp {
    ($(#[$doc:meta])* $name:ident, contact_rows = $nc:tt) => {
$(#[$doc])*
#[allow(clippy::needless_range_loop, clippy::manual_memcpy)]
#[ocp_derive::ocp]
pub mod $name {
    /// Number of joints.
    pub const NJ: usize = 7;
    /// Number of contact force coefficients k n_c.
    pub const NL: usize = 16;
    /// Number of contact rows: the 16 Lambda components of the minimum-norm distribution,
    /// or the faces of the contact wrench cone (26 for four contacts with four-edge
    /// pyramids, 108 with eight-edge ones), unused rows zero.
    pub const NC: usize = $nc;
    /// Number of tilt-limit rows: the faces of an octagon on the tray normal's tilt
    /// vector (zero rows on a level tray).
    pub const NT: usize = 8;
    /// Number of general rows: the contact rows, then the tilt-limit rows.
    pub const NG: usize = NC + NT;

    /// State x = (tau, q, q-dot) and the path state.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct State {
        /// Joint torques tau (N m).
        pub tau: [f64; 7],
        /// Joint positions q (rad).
        pub q: [f64; 7],
        /// Joint velocities q-dot (rad/s).
        pub qd: [f64; 7],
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

    /// Matrices of (2) and the affine Lambda map, held over the horizon (or per stage),
    /// row-major.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Params {
        /// M-tilde^-1 (7 x 7).
        pub minv: [[f64; 7]; 7],
        /// C-tilde (7 x 7), plus the joint viscous damping when the controller compensates it.
        pub c: [[f64; 7]; 7],
        /// n-tilde (7).
        pub n: [f64; 7],
        /// L_tau = (G F-hat)^+ A (16 x 7), N / (N m).
        pub l_tau: [[f64; 7]; 16],
        /// L_q = (G F-hat)^+ N_qd (16 x 7), N / rad.
        pub l_q: [[f64; 7]; 16],
        /// L_qd = (G F-hat)^+ K (16 x 7), N / (rad/s).
        pub l_qd: [[f64; 7]; 16],
        /// l_0 = (G F-hat)^+ (n_o(q_0) - A n-tilde - N_qd q_0) (16), N.
        pub l_0: [f64; 16],
        /// Offset-free feedback d = Lambda_measured - Lambda(x_0) at d = 0 (16), N.
        pub lambda_offset: [f64; 16],
        /// J_tilt (2 x 7): the world x and y rows of the object frame's angular Jacobian.
        pub j_tilt: [[f64; 7]; 2],
        /// T (7 x 7): the metric of the joint-space tracking errors, rows
        /// T (q - q*) and T (q-dot - q-dot*): the identity on a level tray; with tilting,
        /// the Cholesky factor of a task-space metric that leaves the tilt nearly free.
        pub task: [[f64; 7]; 7],
        /// T_v (7 x 7): the metric of the joint velocity errors, rows
        /// T_v (q-dot - q-dot*): the identity on a level tray; with tilting, the same
        /// task-space metric with its own weight on the tilt rates (their damping).
        pub task_rate: [[f64; 7]; 7],
        /// H_x (NG x 21): the contact rows R Lambda of the next stage,
        /// d R Lambda(x_{k+1}) / d x_k = R L' A_d, then the tilt-limit rows.
        pub h_x: [[f64; 21]; NG],
        /// H_u (NG x 7): d R Lambda(x_{k+1}) / d u_k = R L' B_d, then the tilt-limit rows.
        pub h_u: [[f64; 7]; NG],
        /// h_0 (NG): R (L' c_d + l_0' + d) (N), then the tilt-limit rows.
        pub h_0: [f64; NG],
        /// The path reference's linearisation point s-bar (the reference block starts here,
        /// laid out as in [`super::super::ocp::reference_offsets`]).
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
        /// The tilt reference t* (world x, y of the tilt vector, see [`super::TiltRows`]):
        /// the tilt that leans the tray into the gravito-inertial force of the reference
        /// motion at s-bar; zero on a level tray.
        pub tilt_ref: [f64; 2],
    }

    /// Lambda(x) = L_tau tau + L_q q + L_qd q-dot + l_0 + d.
    fn contact_coefficients(x: &State, p: &Params) -> [f64; 16] {
        let mut lambda = [0.0; 16];
        for i in 0..16 {
            let mut s = p.l_0[i] + p.lambda_offset[i];
            for j in 0..7 {
                s += p.l_tau[i][j] * x.tau[j] + p.l_q[i][j] * x.q[j] + p.l_qd[i][j] * x.qd[j];
            }
            lambda[i] = s;
        }
        lambda
    }

    /// Continuous-time dynamics: (7) without its Lambda row.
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
        State {
            tau: u.tau_dot,
            q: x.qd,
            qd: qdd,
            path: [x.path[1], x.path[2], u.path_jerk],
        }
    }

    /// The errors to the path reference (tau - tau*, T (q - q*), T_v (q-dot - q-dot*),
    /// Lambda(x) - Lambda*, J_tilt (q - q*) - t*, s-dot - s-dot_ref, s-ddot), as in the
    /// paper's module with the metric T and the tilt reference t* (the identity and zero
    /// on a level tray).
    fn path_errors(x: &State, p: &Params) -> [f64; 41] {
        let lambda = contact_coefficients(x, p);
        let ds = x.path[0] - p.s_bar;
        let sd = x.path[1];
        let sdd = x.path[2];
        let mut eq = [0.0; 7];
        let mut eqd = [0.0; 7];
        for i in 0..7 {
            eq[i] = x.q[i] - p.q_ref[i] - p.dq_ref[i] * ds;
            eqd[i] = x.qd[i] - (p.dq_ref[i] + p.ddq_ref[i] * ds) * sd;
        }
        let mut e = [0.0; 41];
        for i in 0..7 {
            e[i] =
                x.tau[i] - (p.tau_a[i] * sdd + p.tau_b[i] * sd * sd + p.tau_c[i] + p.tau_d[i] * sd);
            let mut tq = 0.0;
            let mut tqd = 0.0;
            for j in 0..7 {
                tq += p.task[i][j] * eq[j];
                tqd += p.task_rate[i][j] * eqd[j];
            }
            e[7 + i] = tq;
            e[14 + i] = tqd;
        }
        for i in 0..16 {
            e[21 + i] = lambda[i] - (p.lambda_a[i] * sdd + p.lambda_b[i] * sd * sd + p.lambda_c[i]);
        }
        for k in 0..2 {
            let mut t = 0.0;
            for j in 0..7 {
                t += p.j_tilt[k][j] * eq[j];
            }
            e[37 + k] = t - p.tilt_ref[k];
        }
        e[39] = sd - p.speed_ref;
        e[40] = sdd;
        e
    }

    /// Stage residual y (49, the layout of the paper's module), tracked against 0.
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

    /// Terminal residual y_N (41), tracked against 0.
    pub fn terminal_residual(x: &State, p: &Params) -> [f64; 41] {
        path_errors(x, p)
    }

    /// h(x_k, u_k) = H_x x_k + H_u u_k + h_0, NG general rows on the next stage of the
    /// discretised prediction: the non-sliding constraint R Lambda(x_{k+1}) >= margin
    /// (NC rows, R selects the contact model's rows, see [`super::ContactRowMap`]), then
    /// the tray's tilt limit (NT rows, see [`super::TiltLimit`]).
    pub fn constraints(x: &State, u: &Input, p: &Params) -> [f64; NG] {
        let mut h = [0.0; NG];
        for i in 0..NG {
            let mut s = p.h_0[i];
            for j in 0..7 {
                s += p.h_x[i][j] * x.tau[j]
                    + p.h_x[i][7 + j] * x.q[j]
                    + p.h_x[i][14 + j] * x.qd[j]
                    + p.h_u[i][j] * u.tau_dot[j];
            }
            h[i] = s;
        }
        h
    }
}
    };
}

reduced_ocp!(
    /// The reduced tray OCP with the four-edge pyramids' rows (NC = 26; generated
    /// Jacobians, `Model` for `ocp-runtime`).
    tray_reduced,
    contact_rows = 26
);

reduced_ocp!(
    /// The reduced tray OCP with the eight-edge pyramids' rows (NC = 108: the faces of the
    /// contact wrench cone of four contacts with eight-edge pyramids; generated Jacobians,
    /// `Model` for `ocp-runtime`).
    tray_reduced_k8,
    contact_rows = 108
);

/// Number of states NX = 24.
pub const NX: usize = tray_reduced::NX;
/// Number of arm states (tau, q, q-dot): 21, the columns of the Lambda map.
pub const NX_ARM: usize = 21;
/// Offset of the path state (s, s-dot, s-ddot) in the state vector.
pub const PATH: usize = 21;
/// Number of inputs NU = 8.
pub const NU: usize = tray_reduced::NU;
/// Number of arm inputs (tau-dot): 7.
pub const NU_ARM: usize = 7;
/// Number of parameters of the four-edge model [`tray_reduced`] (1672; the eight-edge
/// model's is [`RowLayout::EIGHT_EDGES`]`.np`).
pub const NP: usize = tray_reduced::NP;
/// Number of path constraints NH = NC + NT = 34 of the four-edge model (the contact rows
/// R Lambda(x_{k+1}), then the tilt-limit rows).
pub const NH: usize = tray_reduced::NH;
/// Number of tilt-limit rows (8).
pub const NT: usize = tray_reduced::NT;
/// Number of contact rows of the four-edge model (26).
pub const NC: usize = tray_reduced::NC;

/// Offsets of the parameter blocks every reduced model shares, in the flat parameter vector
/// (row-major matrices); the blocks from H_x on follow the model's row count
/// ([`RowLayout`]).
pub mod param_offsets {
    /// M-tilde^-1.
    pub const MINV: usize = 0;
    /// C-tilde (+ damping).
    pub const C: usize = 49;
    /// n-tilde.
    pub const N: usize = 98;
    /// L_tau.
    pub const L_TAU: usize = 105;
    /// L_q.
    pub const L_Q: usize = 217;
    /// L_qd.
    pub const L_QD: usize = 329;
    /// l_0.
    pub const L_0: usize = 441;
    /// The offset-free feedback d.
    pub const LAMBDA_OFFSET: usize = 457;
    /// J_tilt.
    pub const J_TILT: usize = 473;
    /// The tracking metric T (7 x 7).
    pub const TASK: usize = 487;
    /// The velocity tracking metric T_v (7 x 7).
    pub const TASK_RATE: usize = 536;
    /// H_x (NH x 21): the first block whose size follows the model's row count.
    pub const H_X: usize = 585;
}

/// The row count of one reduced model and where its parameter blocks from H_x on sit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RowLayout {
    /// Contact rows NC.
    pub nc: usize,
    /// General rows NH = NC + NT.
    pub nh: usize,
    /// Parameters NP.
    pub np: usize,
    /// H_u (NH x 7), after H_x.
    pub h_u: usize,
    /// h_0 (NH).
    pub h_0: usize,
    /// The path reference block (laid out as [`super::ocp::reference_offsets`]).
    pub reference: usize,
    /// The tilt reference t* (2), after the path reference block.
    pub tilt_reference: usize,
}

impl RowLayout {
    /// The layout of a model with `nc` contact rows.
    pub const fn with_contact_rows(nc: usize) -> Self {
        let nh = nc + NT;
        let h_u = param_offsets::H_X + nh * NX_ARM;
        let h_0 = h_u + nh * NU_ARM;
        let reference = h_0 + nh;
        let tilt_reference = reference + super::ocp::reference_offsets::LEN;
        Self {
            nc,
            nh,
            np: tilt_reference + 2,
            h_u,
            h_0,
            reference,
            tilt_reference,
        }
    }

    /// [`tray_reduced`]'s: the four-edge pyramids (NC = 26).
    pub const FOUR_EDGES: Self = Self::with_contact_rows(tray_reduced::NC);

    /// [`tray_reduced_k8`]'s: the eight-edge pyramids (NC = 108).
    pub const EIGHT_EDGES: Self = Self::with_contact_rows(tray_reduced_k8::NC);

    /// The model for pyramids with `edges`.
    pub fn for_edges(edges: super::ConeEdges) -> Self {
        match edges {
            super::ConeEdges::Four => Self::FOUR_EDGES,
            super::ConeEdges::Eight => Self::EIGHT_EDGES,
        }
    }
}

/// Number of contact force coefficients (16).
pub const NL: usize = tray_reduced::NL;

/// The affine map Lambda(x) = L x + l of parameters `p` (NP): `L` (16 x 21, columns in the
/// arm-state order tau, q, q-dot) and `l = l_0 + d` (N). Allocation-free.
pub fn lambda_map(p: &[f64]) -> ([[f64; NX_ARM]; NL], [f64; NL]) {
    use param_offsets as off;
    let mut l = [[0.0; NX_ARM]; NL];
    let mut c = [0.0; NL];
    for i in 0..NL {
        for j in 0..7 {
            l[i][j] = p[off::L_TAU + i * 7 + j];
            l[i][7 + j] = p[off::L_Q + i * 7 + j];
            l[i][14 + j] = p[off::L_QD + i * 7 + j];
        }
        c[i] = p[off::L_0 + i] + p[off::LAMBDA_OFFSET + i];
    }
    (l, c)
}

/// Lambda(x) of the reduced model for the arm state `x` (the first 21 entries of a state)
/// and parameters `p` (NP): the model's contact force coefficients (N), including the
/// offset stored in `p`. Allocation-free.
pub fn contact_coefficients(x: &[f64], p: &[f64]) -> [f64; NL] {
    let (l, c) = lambda_map(p);
    std::array::from_fn(|i| c[i] + (0..NX_ARM).map(|j| l[i][j] * x[j]).sum::<f64>())
}

/// The rows of the non-sliding constraint as a map from Lambda: row i of the constraint is
/// `R_i Lambda >= bound_i`. For the minimum-norm distribution (the paper's) `R = [I; 0]`
/// with bound `margin` on the 16 components; for "some Lambda >= 0 exists" the rows are the
/// faces of the contact wrench cone of the k-edge pyramids (k = 4 or 8), `R_i = -h_i' G F-hat`
/// with `h_i` a unit outer normal and G F-hat the four-edge grasp map of Lambda, so
/// `R_i Lambda = -h_i . F_o` is the distance of the object wrench inside face i
/// (`G F-hat Lambda = F_o` for the minimum-norm Lambda of every wrench). As many rows as the
/// model for the pyramids has ([`RowLayout::for_edges`]); unused rows are zero with no bound.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactRowMap {
    rows: Vec<[f64; NL]>,
    lower: Vec<f64>,
    used: usize,
    layout: RowLayout,
}

impl ContactRowMap {
    /// The rows of `forces` with `edges`-edge pyramids on the contacts of `contacts` (its
    /// points and friction coefficient; Lambda is its four-edge one), `margin` on each used
    /// row (`-inf` for every row without the non-sliding constraint, `margin = -inf`).
    ///
    /// Errors when the cone's faces cannot be computed or are more than the model's rows
    /// (`TooManyFaces`), or when `edges` is not four with the minimum-norm rows
    /// (`MinimumNormEdges`).
    pub fn new(
        forces: super::ContactForces,
        edges: super::ConeEdges,
        contacts: &crate::object::PaperContactModel,
        margin: f64,
    ) -> Result<Self, crate::planner::ConeError> {
        let layout = RowLayout::for_edges(edges);
        let mut rows = vec![[0.0; NL]; layout.nc];
        let used = match forces {
            super::ContactForces::MinimumNorm => {
                if edges != super::ConeEdges::Four {
                    return Err(crate::planner::ConeError::MinimumNormEdges {
                        edges: edges.count(),
                    });
                }
                for (i, r) in rows.iter_mut().enumerate().take(NL) {
                    r[i] = 1.0;
                }
                NL
            }
            super::ContactForces::NullSpace => {
                let cone = crate::planner::ContactCondition::ConeExists { margin };
                let faces = match edges {
                    super::ConeEdges::Four => cone.rows(contacts)?,
                    super::ConeEdges::Eight => {
                        cone.rows(&crate::object::ContactModel8::like(contacts))?
                    }
                }
                .map(|r| r.rows)
                .unwrap_or_default();
                if faces.len() > layout.nc {
                    return Err(crate::planner::ConeError::TooManyFaces {
                        count: faces.len(),
                        max: layout.nc,
                    });
                }
                let ge = contacts.grasp_edges();
                for (row, f) in rows.iter_mut().zip(&faces) {
                    for (j, v) in row.iter_mut().enumerate() {
                        *v = (0..6).map(|a| f[a] * ge[(a, j)]).sum();
                    }
                }
                faces.len()
            }
        };
        let mut lower = vec![f64::NEG_INFINITY; layout.nc];
        lower[..used].fill(margin);
        Ok(Self {
            rows,
            lower,
            used,
            layout,
        })
    }

    /// Number of rows in use (16, or the cone's faces).
    pub fn used(&self) -> usize {
        self.used
    }

    /// The layout of the model these rows are for.
    pub fn layout(&self) -> RowLayout {
        self.layout
    }

    /// Lower bounds of the model's contact rows (`-inf` on the unused ones).
    pub fn lower(&self) -> &[f64] {
        &self.lower
    }

    /// `R Lambda` for a Lambda (16), one entry per contact row of the model. Allocates.
    pub fn apply(&self, lambda: &[f64; NL]) -> Vec<f64> {
        self.rows
            .iter()
            .map(|r| (0..NL).map(|j| r[j] * lambda[j]).sum())
            .collect()
    }

    /// Row i of `(R L, R l)` for the affine map Lambda = L x + l.
    fn compose(&self, i: usize, l: &[[f64; NX_ARM]; NL], c: &[f64; NL]) -> ([f64; NX_ARM], f64) {
        let mut rl = [0.0; NX_ARM];
        let mut rc = 0.0;
        for (m, &r) in self.rows[i].iter().enumerate() {
            if r != 0.0 {
                for j in 0..NX_ARM {
                    rl[j] += r * l[m][j];
                }
                rc += r * c[m];
            }
        }
        (rl, rc)
    }
}

/// Writes the next-stage constraint rows into `out` (the model's NP, [`ContactRowMap::layout`]):
/// with the stage's discretised dynamics x_{k+1} = A_d x_k + B_d u_k + c_d (`a_d` NX x NX,
/// `b_d` NX x NU row-major, `c_d` NX, of the full model; their arm blocks are read), the next
/// stage's map Lambda = L' x + l' and the contact rows R, H_x = R L' A_d, H_u = R L' B_d,
/// h_0 = R (L' c_d + l'); then the tilt-limit rows of `tilt` at the next stage (zero rows for
/// `None`, a level tray). Allocation-free.
pub fn write_next_stage_rows(
    l: &[[f64; NX_ARM]; NL],
    c: &[f64; NL],
    rows: &ContactRowMap,
    tilt: Option<&TiltRows>,
    stage: StageMap<'_>,
    out: &mut [f64],
) {
    let StageMap { a_d, b_d, c_d } = stage;
    let lay = rows.layout();
    let (h_x, h_u, h_0) = (param_offsets::H_X, lay.h_u, lay.h_0);
    let (nc, nh, used) = (lay.nc, lay.nh, rows.used());
    // Unused rows are zero: no products for them (10 of 26 with the minimum-norm rows).
    out[h_x + used * NX_ARM..h_x + nc * NX_ARM].fill(0.0);
    out[h_u + used * NU_ARM..h_u + nc * NU_ARM].fill(0.0);
    out[h_0 + used..h_0 + nc].fill(0.0);
    let write = |i: usize, row: &[f64; NX_ARM], constant: f64, out: &mut [f64]| {
        for j in 0..NX_ARM {
            out[h_x + i * NX_ARM + j] = (0..NX_ARM).map(|m| row[m] * a_d[m * NX + j]).sum();
        }
        for j in 0..NU_ARM {
            out[h_u + i * NU_ARM + j] = (0..NX_ARM).map(|m| row[m] * b_d[m * NU + j]).sum();
        }
        out[h_0 + i] = constant + (0..NX_ARM).map(|m| row[m] * c_d[m]).sum::<f64>();
    };
    for i in 0..used {
        let (row, constant) = rows.compose(i, l, c);
        write(i, &row, constant, out);
    }
    match tilt {
        Some(t) => {
            for j in 0..NT {
                let (row, constant) = t.row(j);
                write(nc + j, &row, constant, out);
            }
        }
        None => {
            out[h_x + nc * NX_ARM..h_x + nh * NX_ARM].fill(0.0);
            out[h_u + nc * NU_ARM..h_u + nh * NU_ARM].fill(0.0);
            out[h_0 + nc..h_0 + nh].fill(0.0);
        }
    }
}

/// A stage's discretised dynamics x_{k+1} = A_d x_k + B_d u_k + c_d (row-major, of the
/// full model: `a_d` NX x NX, `b_d` NX x NU, `c_d` NX).
#[derive(Debug, Clone, Copy)]
pub struct StageMap<'a> {
    /// A_d.
    pub a_d: &'a [f64],
    /// B_d.
    pub b_d: &'a [f64],
    /// c_d.
    pub c_d: &'a [f64],
}

/// The tray's tilt limit as NT linear rows on the arm state.
///
/// The tilt vector of the tray is t(q) = n_0 x n(q), with n the tray normal and n_0 the
/// level normal (world z): |t| = sin(tilt), its direction the tilt axis. The limit
/// tilt <= theta is kept by the regular octagon inscribed in the disc |t| <= sin(theta):
/// d_j . t <= sin(theta) cos(pi / 8) for the eight unit directions d_j, so no direction
/// passes theta and none is held below theta cos(pi / 8) (28 deg of 30). Each row is
/// linearised at a configuration q_0 with t's Jacobian J_t = n_z J_w,xy - n_xy J_w,z
/// (from n-dot = omega x n): t(q) = t(q_0) + J_t (q - q_0) to first order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TiltRows {
    /// J_t (2 x 7), the world x and y rows.
    jacobian: [[f64; 7]; 2],
    /// t(q_0) - J_t q_0.
    offset: [f64; 2],
}

/// Directions of the tilt-limit octagon's faces, as angles (rad).
fn tilt_face(j: usize) -> (f64, f64) {
    let phi = std::f64::consts::PI * j as f64 / 4.0;
    (phi.cos(), phi.sin())
}

impl TiltRows {
    /// The rows linearised at a configuration with tray normal `normal` (world), the
    /// angular rows `angular` (3 x 7, world) of its frame Jacobian, and joint position `q`.
    pub fn new(normal: &[f64; 3], angular: &[[f64; 7]; 3], q: &[f64; 7]) -> Self {
        let t = [-normal[1], normal[0]];
        let mut jacobian = [[0.0; 7]; 2];
        for j in 0..7 {
            // t = (-n_y, n_x); t-dot = n_z omega_xy - n_xy omega_z.
            jacobian[0][j] = normal[2] * angular[0][j] - normal[0] * angular[2][j];
            jacobian[1][j] = normal[2] * angular[1][j] - normal[1] * angular[2][j];
        }
        let offset =
            std::array::from_fn(|r| t[r] - (0..7).map(|j| jacobian[r][j] * q[j]).sum::<f64>());
        Self { jacobian, offset }
    }

    /// The rows linearised at joint position `q`, from the kinematics of the tray frame
    /// there (`frame`: its placement and world-aligned Jacobian, whose angular rows turn the
    /// normal).
    pub fn at(frame: &crate::robot::FrameKinematics<7>, q: &[f64; 7]) -> Self {
        let n = frame.placement.rotation * nalgebra::Vector3::z();
        let j = &frame.jacobian;
        let angular = std::array::from_fn(|r| std::array::from_fn(|c| j[(3 + r, c)]));
        Self::new(&[n.x, n.y, n.z], &angular, q)
    }

    /// The linearised tilt vector t(q) (world x, y) at joint position `q`.
    pub fn tilt_vector(&self, q: &[f64; 7]) -> [f64; 2] {
        std::array::from_fn(|r| {
            self.offset[r] + (0..7).map(|j| self.jacobian[r][j] * q[j]).sum::<f64>()
        })
    }

    /// Row `j` as (coefficients on the arm state, constant): -d_j . t(q), to be kept
    /// `>= -sin(theta) cos(pi / 8)` ([`TiltLimit::lower`]).
    fn row(&self, j: usize) -> ([f64; NX_ARM], f64) {
        let (c, s) = tilt_face(j);
        let mut row = [0.0; NX_ARM];
        for (i, r) in row[7..14].iter_mut().enumerate() {
            *r = -(c * self.jacobian[0][i] + s * self.jacobian[1][i]);
        }
        (row, -(c * self.offset[0] + s * self.offset[1]))
    }
}

/// The bound of the tilt-limit rows for a largest tilt.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TiltLimit {
    max_tilt: f64,
}

impl TiltLimit {
    /// The limit `max_tilt` (rad, in (0, pi/2)).
    pub fn new(max_tilt: f64) -> Self {
        Self { max_tilt }
    }

    /// The largest tilt (rad).
    pub fn max_tilt(&self) -> f64 {
        self.max_tilt
    }

    /// The lower bound of every tilt-limit row: -sin(theta) cos(pi / 8).
    pub fn lower(&self) -> f64 {
        -self.max_tilt.sin() * (std::f64::consts::PI / 8.0).cos()
    }

    /// Whether the linearised tilt vector `t` is within the octagon (to `tol`).
    pub fn contains(&self, t: &[f64; 2], tol: f64) -> bool {
        (0..NT).all(|j| {
            let (c, s) = tilt_face(j);
            -(c * t[0] + s * t[1]) >= self.lower() - tol
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ocp_runtime::OcpModel;

    #[test]
    fn dimensions_and_layout() {
        assert_eq!((NX, NU, NP, NH), (24, 8, 1672, 34));
        for (layout, np, nh) in [
            (RowLayout::FOUR_EDGES, tray_reduced::NP, tray_reduced::NH),
            (
                RowLayout::EIGHT_EDGES,
                tray_reduced_k8::NP,
                tray_reduced_k8::NH,
            ),
        ] {
            assert_eq!((layout.np, layout.nh), (np, nh));
            assert_eq!(layout.h_u, param_offsets::H_X + nh * 21);
            assert_eq!(layout.h_0, layout.h_u + nh * 7);
            assert_eq!(layout.reference, layout.h_0 + nh);
            assert_eq!(
                layout.reference + super::super::ocp::reference_offsets::LEN,
                layout.tilt_reference
            );
        }
        assert_eq!(tray_reduced_k8::NC, 108);
        assert_eq!(
            (tray_reduced::NY, tray_reduced::NYN),
            (super::super::ocp::NY, super::super::ocp::NYN)
        );
        assert_eq!(param_offsets::J_TILT + 14, param_offsets::TASK);
        assert_eq!(param_offsets::TASK + 49, param_offsets::TASK_RATE);
        assert_eq!(param_offsets::TASK_RATE + 49, param_offsets::H_X);
        assert_eq!(param_offsets::LAMBDA_OFFSET + 16, param_offsets::J_TILT);
        // Lambda(x_{k+1}) depends on the arm input through B_d: dense rows over the arm.
        assert_eq!(
            <tray_reduced::Model as OcpModel>::CONSTRAINTS_JAC_U.nnz(),
            NH * 7
        );
        assert_eq!(
            <tray_reduced::Model as OcpModel>::CONSTRAINTS_JAC_X.nnz(),
            NH * 21
        );
    }

    #[test]
    fn generated_jacobians_match_finite_differences() {
        let x: [f64; NX] = std::array::from_fn(|i| ((i as f64) * 0.37).sin());
        let u: [f64; NU] = std::array::from_fn(|i| ((i as f64) * 0.91).cos());
        let p: [f64; NP] = std::array::from_fn(|i| ((i as f64) * 0.13).sin() * 0.5);
        let report = ocp_runtime::check_model(&tray_reduced::Model, &x, &u, &p).unwrap();
        assert!(report.within(1e-6), "{report}");
        // The residual's Lambda rows are Lambda(x) - Lambda* of `lambda_map`.
        let (y, _, _) = tray_reduced::stage_residual_jacobian(&x, &u, &p);
        let lx = contact_coefficients(&x, &p);
        let (r, o) = (
            RowLayout::FOUR_EDGES.reference,
            super::super::ocp::reference_offsets::LAMBDA_A,
        );
        let (sd, sdd) = (x[PATH + 1], x[PATH + 2]);
        for i in 0..16 {
            let star = p[r + o + i] * sdd + p[r + o + 16 + i] * sd * sd + p[r + o + 32 + i];
            assert!((y[21 + i] - (lx[i] - star)).abs() < 1e-12);
        }
        // The offset enters Lambda one to one.
        let mut p2 = p;
        p2[param_offsets::LAMBDA_OFFSET + 3] += 0.25;
        let (l1, l2) = (contact_coefficients(&x, &p), contact_coefficients(&x, &p2));
        for i in 0..16 {
            let expected = if i == 3 { 0.25 } else { 0.0 };
            assert!((l2[i] - l1[i] - expected).abs() < 1e-14);
        }
    }

    #[test]
    fn the_eight_edge_model_matches_finite_differences_and_the_four_edge_model() {
        let x: [f64; NX] = std::array::from_fn(|i| ((i as f64) * 0.41).sin());
        let u: [f64; NU] = std::array::from_fn(|i| ((i as f64) * 0.77).cos());
        let p: Vec<f64> = (0..tray_reduced_k8::NP)
            .map(|i| ((i as f64) * 0.17).sin() * 0.5)
            .collect();
        let report = ocp_runtime::check_model(&tray_reduced_k8::Model, &x, &u, &p).unwrap();
        assert!(report.within(1e-6), "{report}");
        // The same dynamics and residuals from the shared blocks and the reference block.
        let (four, eight) = (RowLayout::FOUR_EDGES, RowLayout::EIGHT_EDGES);
        let mut p4 = vec![0.0; four.np];
        p4[..param_offsets::H_X].copy_from_slice(&p[..param_offsets::H_X]);
        p4[four.reference..].copy_from_slice(&p[eight.reference..]);
        let p4: [f64; tray_reduced::NP] = p4.try_into().unwrap();
        let p8: [f64; tray_reduced_k8::NP] = p.try_into().unwrap();
        let (y4, _, _) = tray_reduced::stage_residual_jacobian(&x, &u, &p4);
        let (y8, _, _) = tray_reduced_k8::stage_residual_jacobian(&x, &u, &p8);
        assert_eq!(y4, y8);
    }
}

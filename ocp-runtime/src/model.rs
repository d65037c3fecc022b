//! The model trait: what `#[ocp_derive::ocp]` generates and what the solver consumes.
//!
//! A model is a continuous-time optimal-control problem in least-squares form:
//!
//! ```text
//! x' = f(x, u, p)                      dynamics
//! y  = y(x, u, p)                      stage residual,    cost 1/2 ||y - y_ref||^2_W
//! yN = yN(x, p)                        terminal residual, cost 1/2 ||yN - yN_ref||^2_WN
//! lh <= h(x, u, p) <= uh               path constraints (bounds set at run time)
//! lN <= h_N(x, p) <= uN                 terminal constraints
//! l(x, u, p), l_N(x, p)                optional general stage and terminal costs
//! ```
//!
//! Models may also give second derivatives: weighted Hessians `sum_i w_i d^2 g_i` of each
//! vector function `g` above over `(x, u)` (over `x` for the terminal ones), and the
//! Hessians of the general costs (`HAS_HESSIANS`, `HAS_STAGE_COST`, ...).
//!
//! Every vector is a flat `f64` slice of the documented length; every Jacobian is a
//! row-major slice, `jac[i * ncols + j] = d out_i / d in_j`. The runtime always passes
//! slices of exactly the lengths the associated constants give; an implementation may
//! panic on other lengths (that is a caller bug, never bad data). Evaluations never
//! allocate.

/// Structural non-zeros of a Jacobian, known at compile time.
///
/// `nonzeros` lists `(row, col)` pairs in row-major order; every other entry of the
/// `rows x cols` matrix is identically zero for every argument.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sparsity {
    /// Number of rows (outputs).
    pub rows: usize,
    /// Number of columns (inputs).
    pub cols: usize,
    /// Structural non-zeros, `(row, col)`, row-major order.
    pub nonzeros: &'static [(usize, usize)],
}

impl Sparsity {
    /// A pattern of `rows x cols` with the given structural non-zeros (`(row, col)`,
    /// row-major order), for hand-written models.
    pub const fn new(rows: usize, cols: usize, nonzeros: &'static [(usize, usize)]) -> Self {
        Self {
            rows,
            cols,
            nonzeros,
        }
    }

    /// Number of structural non-zeros.
    pub const fn nnz(&self) -> usize {
        self.nonzeros.len()
    }

    /// Whether entry `(row, col)` is a structural non-zero.
    pub fn contains(&self, row: usize, col: usize) -> bool {
        self.nonzeros
            .binary_search_by(|&(r, c)| (r, c).cmp(&(row, col)))
            .is_ok()
    }

    /// A dense pattern (every entry a structural non-zero) cannot be `const` without the
    /// list; this reports whether the pattern is in fact dense.
    pub const fn is_dense(&self) -> bool {
        self.nonzeros.len() == self.rows * self.cols
    }
}

/// A continuous-time least-squares optimal-control model with fixed dimensions.
///
/// Implemented by the `Model` struct that `#[ocp_derive::ocp]` emits; can be written by
/// hand too. Dimensions are associated constants so that the runtime sizes all of its
/// memory once, at construction.
pub trait OcpModel {
    /// Number of states.
    const NX: usize;
    /// Number of inputs.
    const NU: usize;
    /// Number of parameters (0 when the model declares no `Params`).
    const NP: usize;
    /// Length of the stage residual `y(x, u, p)`.
    const NY: usize;
    /// Length of the terminal residual `yN(x, p)`.
    const NYN: usize;
    /// Number of path constraints `h(x, u, p)` (0 when none are declared).
    const NH: usize;
    /// Number of terminal constraints `h_N(x, p)` (0 when none are declared, the default).
    const NHN: usize = 0;

    /// Sparsity of `d f / d x` (NX x NX).
    const DYNAMICS_JAC_X: Sparsity;
    /// Sparsity of `d f / d u` (NX x NU).
    const DYNAMICS_JAC_U: Sparsity;
    /// Sparsity of `d y / d x` (NY x NX).
    const STAGE_RESIDUAL_JAC_X: Sparsity;
    /// Sparsity of `d y / d u` (NY x NU).
    const STAGE_RESIDUAL_JAC_U: Sparsity;
    /// Sparsity of `d yN / d x` (NYN x NX).
    const TERMINAL_RESIDUAL_JAC_X: Sparsity;
    /// Sparsity of `d h / d x` (NH x NX).
    const CONSTRAINTS_JAC_X: Sparsity;
    /// Sparsity of `d h / d u` (NH x NU).
    const CONSTRAINTS_JAC_U: Sparsity;
    /// Sparsity of `d h_N / d x` (NHN x NX); empty by default.
    const TERMINAL_CONSTRAINTS_JAC_X: Sparsity = Sparsity::new(0, 0, &[]);

    /// Indices of the parameters the dynamics read, ascending, or `None` for "possibly all
    /// of them" (the default for hand-written models). The generated models list exactly
    /// the parameters their `dynamics` uses, so that a cache keyed on the parameters (see
    /// `AffineErk`) is not invalidated by parameters that only enter the costs or the
    /// constraints (stage-varying references, say).
    const DYNAMICS_PARAMS: Option<&'static [usize]> = None;

    /// Whether the model provides the weighted Hessians below (`#[ocp(hessians)]`). Solvers
    /// that need second derivatives refuse a model without them.
    const HAS_HESSIANS: bool = false;
    /// Whether the model declares a general stage cost `l(x, u, p)` (beside the residuals).
    const HAS_STAGE_COST: bool = false;
    /// Whether the model declares a general terminal cost `l_N(x, p)`.
    const HAS_TERMINAL_COST: bool = false;
    /// Sparsity of the weighted dynamics Hessian ((NX + NU) x (NX + NU), symmetric).
    const DYNAMICS_HESS: Sparsity = Sparsity::new(0, 0, &[]);
    /// Sparsity of the weighted stage-residual Hessian ((NX + NU) x (NX + NU)).
    const STAGE_RESIDUAL_HESS: Sparsity = Sparsity::new(0, 0, &[]);
    /// Sparsity of the weighted terminal-residual Hessian (NX x NX).
    const TERMINAL_RESIDUAL_HESS: Sparsity = Sparsity::new(0, 0, &[]);
    /// Sparsity of the weighted path-constraint Hessian ((NX + NU) x (NX + NU)).
    const CONSTRAINTS_HESS: Sparsity = Sparsity::new(0, 0, &[]);
    /// Sparsity of the weighted terminal-constraint Hessian (NX x NX).
    const TERMINAL_CONSTRAINTS_HESS: Sparsity = Sparsity::new(0, 0, &[]);
    /// Sparsity of the stage cost's Hessian ((NX + NU) x (NX + NU)).
    const STAGE_COST_HESS: Sparsity = Sparsity::new(0, 0, &[]);
    /// Sparsity of the terminal cost's Hessian (NX x NX).
    const TERMINAL_COST_HESS: Sparsity = Sparsity::new(0, 0, &[]);

    /// Continuous-time dynamics: writes `f(x, u, p)` (NX) into `f`.
    fn dynamics(&self, x: &[f64], u: &[f64], p: &[f64], f: &mut [f64]);

    /// Dynamics and their exact Jacobians: `f` (NX), `jac_x` (NX x NX), `jac_u` (NX x NU),
    /// row-major.
    fn dynamics_jacobian(
        &self,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        f: &mut [f64],
        jac_x: &mut [f64],
        jac_u: &mut [f64],
    );

    /// [`Self::dynamics_jacobian`] for callers that read the Jacobians only at their
    /// structural non-zeros ([`Self::DYNAMICS_JAC_X`], [`Self::DYNAMICS_JAC_U`]): every
    /// non-zero and `f` are written, the other entries may keep whatever the buffers held.
    /// The generated models skip the zero fill (two `NX x (NX + NU)` memsets per call);
    /// the default is the full evaluation.
    fn dynamics_jacobian_nonzeros(
        &self,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        f: &mut [f64],
        jac_x: &mut [f64],
        jac_u: &mut [f64],
    ) {
        self.dynamics_jacobian(x, u, p, f, jac_x, jac_u);
    }

    /// Stage residual `y(x, u, p)` (NY) into `y`.
    fn stage_residual(&self, x: &[f64], u: &[f64], p: &[f64], y: &mut [f64]);

    /// Stage residual and Jacobians: `y` (NY), `jac_x` (NY x NX), `jac_u` (NY x NU).
    fn stage_residual_jacobian(
        &self,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        y: &mut [f64],
        jac_x: &mut [f64],
        jac_u: &mut [f64],
    );

    /// [`Self::stage_residual_jacobian`] writing `y` and the Jacobians' structural
    /// non-zeros only ([`Self::STAGE_RESIDUAL_JAC_X`], [`Self::STAGE_RESIDUAL_JAC_U`]);
    /// other entries may keep whatever the buffers held. Default: the full evaluation.
    fn stage_residual_jacobian_nonzeros(
        &self,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        y: &mut [f64],
        jac_x: &mut [f64],
        jac_u: &mut [f64],
    ) {
        self.stage_residual_jacobian(x, u, p, y, jac_x, jac_u);
    }

    /// Terminal residual `yN(x, p)` (NYN) into `y`.
    fn terminal_residual(&self, x: &[f64], p: &[f64], y: &mut [f64]);

    /// Terminal residual and Jacobian: `y` (NYN), `jac_x` (NYN x NX).
    fn terminal_residual_jacobian(&self, x: &[f64], p: &[f64], y: &mut [f64], jac_x: &mut [f64]);

    /// [`Self::terminal_residual_jacobian`] writing `y` and the structural non-zeros of
    /// `jac_x` only ([`Self::TERMINAL_RESIDUAL_JAC_X`]); other entries may keep whatever
    /// the buffer held. Default: the full evaluation.
    fn terminal_residual_jacobian_nonzeros(
        &self,
        x: &[f64],
        p: &[f64],
        y: &mut [f64],
        jac_x: &mut [f64],
    ) {
        self.terminal_residual_jacobian(x, p, y, jac_x);
    }

    /// Path constraints `h(x, u, p)` (NH) into `h`. Models without constraints (NH = 0)
    /// write nothing.
    fn constraints(&self, x: &[f64], u: &[f64], p: &[f64], h: &mut [f64]);

    /// Path constraints and Jacobians: `h` (NH), `jac_x` (NH x NX), `jac_u` (NH x NU).
    fn constraints_jacobian(
        &self,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        h: &mut [f64],
        jac_x: &mut [f64],
        jac_u: &mut [f64],
    );

    /// [`Self::constraints_jacobian`] writing `h` and the Jacobians' structural non-zeros
    /// only ([`Self::CONSTRAINTS_JAC_X`], [`Self::CONSTRAINTS_JAC_U`]); other entries may
    /// keep whatever the buffers held. Default: the full evaluation.
    fn constraints_jacobian_nonzeros(
        &self,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        h: &mut [f64],
        jac_x: &mut [f64],
        jac_u: &mut [f64],
    ) {
        self.constraints_jacobian(x, u, p, h, jac_x, jac_u);
    }

    /// Terminal constraints: writes `h_N(x, p)` (NHN) into `h`. The default (no terminal
    /// constraints) writes nothing.
    fn terminal_constraints(&self, x: &[f64], p: &[f64], h: &mut [f64]) {
        let _ = (x, p, h);
    }

    /// Terminal constraints and their Jacobian `jac_x` (NHN x NX, row-major).
    fn terminal_constraints_jacobian(
        &self,
        x: &[f64],
        p: &[f64],
        h: &mut [f64],
        jac_x: &mut [f64],
    ) {
        let _ = (x, p, h, jac_x);
    }

    /// Weighted Hessian of the dynamics, `sum_i w_i d^2 f_i / d(x, u)^2` with `w` of length
    /// NX, into `hess` ((NX + NU) x (NX + NU), row-major, both triangles). Without
    /// [`OcpModel::HAS_HESSIANS`] the default fills `hess` with NaN.
    fn dynamics_hessian(&self, x: &[f64], u: &[f64], p: &[f64], w: &[f64], hess: &mut [f64]) {
        let _ = (x, u, p, w);
        hess.fill(f64::NAN);
    }

    /// Weighted Hessian of the stage residual (`w` of length NY), as
    /// [`OcpModel::dynamics_hessian`].
    fn stage_residual_hessian(&self, x: &[f64], u: &[f64], p: &[f64], w: &[f64], hess: &mut [f64]) {
        let _ = (x, u, p, w);
        hess.fill(f64::NAN);
    }

    /// Weighted Hessian of the terminal residual (`w` of length NYN) over x, NX x NX.
    fn terminal_residual_hessian(&self, x: &[f64], p: &[f64], w: &[f64], hess: &mut [f64]) {
        let _ = (x, p, w);
        hess.fill(f64::NAN);
    }

    /// Weighted Hessian of the path constraints (`w` of length NH), as
    /// [`OcpModel::dynamics_hessian`].
    fn constraints_hessian(&self, x: &[f64], u: &[f64], p: &[f64], w: &[f64], hess: &mut [f64]) {
        let _ = (x, u, p, w);
        hess.fill(f64::NAN);
    }

    /// Weighted Hessian of the terminal constraints (`w` of length NHN) over x, NX x NX.
    fn terminal_constraints_hessian(&self, x: &[f64], p: &[f64], w: &[f64], hess: &mut [f64]) {
        let _ = (x, p, w);
        hess.fill(f64::NAN);
    }

    /// The general stage cost `l(x, u, p)`; zero unless [`OcpModel::HAS_STAGE_COST`].
    fn stage_cost(&self, x: &[f64], u: &[f64], p: &[f64]) -> f64 {
        let _ = (x, u, p);
        0.0
    }

    /// The stage cost with its gradient over `(x, u)` (NX + NU) and its Hessian
    /// ((NX + NU) x (NX + NU), row-major); zeros unless [`OcpModel::HAS_STAGE_COST`].
    fn stage_cost_derivatives(
        &self,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        grad: &mut [f64],
        hess: &mut [f64],
    ) -> f64 {
        let _ = (x, u, p);
        grad.fill(0.0);
        hess.fill(0.0);
        0.0
    }

    /// The general terminal cost `l_N(x, p)`; zero unless [`OcpModel::HAS_TERMINAL_COST`].
    fn terminal_cost(&self, x: &[f64], p: &[f64]) -> f64 {
        let _ = (x, p);
        0.0
    }

    /// The terminal cost with its gradient (NX) and Hessian (NX x NX, row-major).
    fn terminal_cost_derivatives(
        &self,
        x: &[f64],
        p: &[f64],
        grad: &mut [f64],
        hess: &mut [f64],
    ) -> f64 {
        let _ = (x, p);
        grad.fill(0.0);
        hess.fill(0.0);
        0.0
    }
}

//! The stage-wise optimal-control QP, its solution, and the solvers for it.
//!
//! ```text
//! min  sum_{k<N} 1/2 [x_k; u_k]' [Q_k S_k'; S_k R_k] [x_k; u_k] + q_k' x_k + r_k' u_k
//!      + 1/2 x_N' Q_N x_N + q_N' x_N
//!      + sum_k  1/2 sl_k' Zl_k sl_k + zl_k' sl_k + 1/2 su_k' Zu_k su_k + zu_k' su_k
//! s.t. x_0 = x0                                   (fixed, not a variable)
//!      x_{k+1} = A_k x_k + B_k u_k + b_k           k = 0..N-1
//!      lbu_k <= u_k <= ubu_k                       k = 0..N-1
//!      lbx_k <= x_k <= ubx_k                       k = 1..N
//!      lg_k  <= C_k x_k + D_k u_k <= ug_k          k = 0..N (no D at N)
//!      soft rows relaxed by slacks sl_k, su_k >= 0
//! ```
//!
//! The constraints of stage `k` are numbered as in HPIPM: first the `nu` input bounds,
//! then the `nx` state bounds, then the `ng_k` general rows. A bound of `+-inf` means
//! "unbounded" and costs nothing. `soft_idx[k]` lists which of those numbered rows are
//! soft; `zl, zu` (L1) and `zl2, zu2` (diagonal L2) hold their penalties in the same order.
//!
//! All memory is allocated by [`OcpQp::new`]; the data are then updated in place.
//!
//! Solvers ([`QpSolver`]):
//! - [`RiccatiIpm`] ([`riccati_ipm`]): the structured primal-dual interior-point solver,
//!   Mehrotra predictor-corrector with the Newton systems solved by a backward Riccati
//!   recursion (HPIPM's approach); allocation-free after construction; warm starts.
//! - [`DualActiveSet`] ([`dual_active_set`]): a dual active-set method (DAQP's scheme) on
//!   the fully condensed QP, soft rows handled in the dual, warm-started from the previous
//!   working set; allocation-free after construction. Few working-set changes per solve
//!   along an MPC trajectory, where the interior point needs 10 or more iterations.
//! - [`Fallback`]: one solver, and a second for the QPs the first stops on (the dual
//!   active set backed by the interior point).
//! - [`RealTimeQp`]: the one of the two structured solvers that [`SolverChoice::for_dims`]
//!   picks for the dimensions, by a cost model of each one's worst step.
//! - `ClarabelQp` (module `clarabel`, cargo feature `clarabel`, on by default): the same
//!   QP as one sparse conic problem for Clarabel, set up once and updated in place; the
//!   reference and a fallback.
//!
//! [`kkt_residuals`] checks any candidate solution independently of the solver.

mod choice;
#[cfg(feature = "clarabel")]
pub mod clarabel;
pub(crate) mod condensing;
mod data;
pub mod dual_active_set;
mod fallback;
pub mod residuals;
pub mod riccati_ipm;

pub use choice::{CostEstimate, RealTimeQp, SolverChoice};
#[cfg(feature = "clarabel")]
pub use clarabel::{ClarabelQp, ClarabelSettings};
pub use data::{OcpQp, QpDims, QpError, QpInfo, QpSolution, QpStatus, SettingError, SolverError};
pub use dual_active_set::{DasSettings, DualActiveSet};
pub use fallback::Fallback;
pub use residuals::{data_is_usable, kkt_residuals, KktResiduals};
pub use riccati_ipm::{IpmSettings, RiccatiIpm};

/// A solver for [`OcpQp`]: constructed once for given dimensions, then called repeatedly.
pub trait QpSolver {
    /// Solves `qp`, writing the result into `sol`. With `warm_start`, `sol` holds the
    /// previous solution on entry and may be used as the starting point.
    ///
    /// Never panics on data: NaN or infinite data where they are not allowed give
    /// [`QpStatus::NanInData`]; the outcome is always reported in the returned info.
    fn solve(&mut self, qp: &OcpQp, sol: &mut QpSolution, warm_start: bool) -> QpInfo;

    /// Preparation: the work on `qp` that does not depend on its initial state `qp.x0`
    /// (condensing, factorisations), done before the state is measured. The next
    /// [`Self::solve`] reuses it and must then get the same data with at most `qp.x0`
    /// changed; a solve consumes the preparation, and a solve without one does all the
    /// work itself. The default does nothing.
    fn prepare(&mut self, qp: &OcpQp) {
        let _ = qp;
    }

    /// Asks for solutions accurate to `tol` (the infinity norms of the residuals the solver
    /// stops on): a solver with looser tolerances lowers them to `tol`; one that is tighter
    /// already, or exact for its working set (the dual active set), changes nothing. Full
    /// SQP with a KKT tolerance calls it ([`crate::SqpSettings::kkt_tolerance`]): its
    /// iterates are no more accurate than their QP solutions, and with the interior
    /// point's default 1e-6 a KKT test at 1e-8 would never be met. The default does
    /// nothing.
    fn require_accuracy(&mut self, tol: f64) {
        let _ = tol;
    }

    /// Number of solves so far that a backup backend took over (see [`Fallback`]); 0 for
    /// a single backend.
    fn fallback_solves(&self) -> usize {
        0
    }
}

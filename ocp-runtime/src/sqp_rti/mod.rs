//! SQP real-time iterations (SQP-RTI) and full SQP for multiple-shooting OCPs.
//!
//! The problem, over horizon N with stage-varying data:
//!
//! ```text
//! min  sum_{k<N} 1/2 ||y(x_k, u_k, p_k) - y_ref_k||^2_{W_k} + l(x_k, u_k, p_k)
//!      + 1/2 ||yN(x_N, p_N) - yN_ref||^2_{W_N} + l_N(x_N, p_N)
//!      + soft-constraint penalties (see [`SoftConstraint`])
//! s.t. x_0 = x0 (measured),  x_{k+1} = F(x_k, u_k, p_k)          k = 0..N-1
//!      lbu_k <= u_k <= ubu_k                                    k = 0..N-1
//!      lbx_k <= x_k <= ubx_k                                    k = 1..N
//!      lh_k  <= h(x_k, u_k, p_k) <= uh_k                        k = 0..N-1
//!      lhN   <= h_N(x_N, p_N) <= uhN                            (terminal constraints)
//! ```
//!
//! At stage 0, `x_0` is the measured state: state bounds do not apply there, and hard rows
//! of `h` that read no input are left out (see [`SqpRti::set_path_bounds`]).
//!
//! Each SQP iteration linearises around the plan `(x̄, ū)` and solves for the step
//! `(dx, du)` the Gauss-Newton QP (Hessian `J' W J` with `J = [dy/dx dy/du]`, gradient
//! `J' W (y - y_ref)`, dynamics `dx_{k+1} = A_k dx_k + B_k du_k + (F(x̄_k, ū_k) - x̄_{k+1})`,
//! bounds shifted by the plan), then sets `x̄ <- x̄ + alpha dx`, `ū <- ū + alpha du`.
//! A model's general costs `l(x, u, p)`, `l_N(x, p)` add their gradients and Hessians;
//! [`Hessian::Exact`] uses the Hessian of the Lagrangian instead of `J' W J` (see
//! `exact.rs`), and [`Globalization::MeritBacktracking`] a line search on a merit
//! function (see `globalization.rs`) with a stop on the KKT residuals.
//!
//! The real-time split is acados's: [`SqpRti::prepare`] shifts the previous plan and
//! builds the QP (everything that does not need the measured state, the QP solver's own
//! preparation included), and [`SqpRti::feedback`] only embeds `dx_0 = x0 - x̄_0`, solves
//! and returns `u_0`, so the feedback delay is the x0-dependent part of one QP solve. [`SqpRti::step`] does both. With
//! [`SqpSettings::max_iterations`] `> 1`, `feedback` continues with full SQP iterations
//! until the step or the KKT residuals are below their tolerances.
//!
//! Memory: everything (plan, data, QP, QP solution, workspaces) is allocated by
//! [`SqpRti::new`]; `prepare`, `feedback` and `step` allocate nothing themselves (the
//! QP backend must not either for the loop to be allocation-free; the Clarabel backend
//! does allocate per solve).

mod convexify;
mod exact;
mod feedback;
mod globalization;
mod hessian;
mod memory;
mod prepare;
mod settings;
mod shift;
mod soft;

pub use feedback::Feedback;
pub use settings::{Globalization, Hessian, ShiftMode, SqpSettings};
pub use soft::{ConstraintRow, SoftConstraint};

pub use crate::stats::{SqpStats, SqpStatus};

use crate::error::{Error, What};
use crate::integrator::DiscreteDynamics;
use crate::model::OcpModel;
use crate::qp::{OcpQp, QpDims, QpSolution, QpSolver};
use memory::{SqpMemory, SqpWorkspace};

/// The SQP-RTI solver for model `M`, discretised by `D`, with QP backend `Q`.
///
/// Construct once with [`SqpRti::new`], set parameters, references, weights and bounds
/// with the setters (which check dimensions), then call [`SqpRti::step`] (or
/// [`SqpRti::prepare`] and [`SqpRti::feedback`]) every sampling instant.
pub struct SqpRti<M: OcpModel, D: DiscreteDynamics<M>, Q: QpSolver> {
    model: M,
    dynamics: D,
    qp_solver: Q,
    settings: SqpSettings,
    soft: Vec<SoftConstraint>,
    mem: SqpMemory,
    ws: SqpWorkspace,
    qp: OcpQp,
    qp_sol: QpSolution,
    /// The NLP's multipliers (the QP's, moved by the step length): weights of the exact
    /// Hessian and of the KKT residuals; their primal part stays zero.
    multipliers: QpSolution,
    second: exact::SecondOrderWorkspace,
    convex: convexify::Convexification,
    /// The NLP's KKT residuals at the latest linearisation (when full SQP stops on them).
    kkt_at_linearization: Option<crate::qp::KktResiduals>,
    line_search: globalization::LineSearch,
    stats: SqpStats,
    /// Path rows left out at stage 0: hard rows whose Jacobian in `u` is structurally
    /// zero (at the fixed `x_0` they are constants the QP cannot change).
    h_fixed_at_x0: Vec<bool>,
}

impl<M: OcpModel, D: DiscreteDynamics<M>, Q: QpSolver> SqpRti<M, D, Q> {
    /// A solver over `horizon` intervals with the given soft constraints and settings.
    ///
    /// `make_qp` builds the QP backend for the QP this solver fills (its dimensions are
    /// `qp.dims`: `ng_k = NH` for `k < N`, `ng_N = NHN`, soft rows from `soft`), for
    /// example `|qp| RiccatiIpm::new(&qp.dims, IpmSettings::default())`; its error is
    /// reported as [`Error::QpBackend`], kept as it is (any error type, or a message).
    /// Allocates
    /// all memory: the plan, the data of every stage, the QP and its solution and the
    /// workspaces. Defaults: zero plan, parameters and references, identity weights,
    /// no bounds. Fails on a zero horizon, bad settings, or a soft constraint that names
    /// a non-existing component, has a negative penalty or is listed twice.
    pub fn new<E: crate::IntoBackendError>(
        model: M,
        dynamics: D,
        horizon: usize,
        soft: &[SoftConstraint],
        settings: SqpSettings,
        make_qp: impl FnOnce(&OcpQp) -> Result<Q, E>,
    ) -> Result<Self, Error> {
        let (nx, nu, np, ny, nyn, nh) = (M::NX, M::NU, M::NP, M::NY, M::NYN, M::NH);
        settings.validate()?;
        check_hessian_support(&settings, &model, &dynamics)?;
        if horizon == 0 {
            return Err(Error::InvalidSetting {
                name: "horizon",
                reason: "must be at least 1",
            });
        }
        for (j, s) in soft.iter().enumerate() {
            s.validate(nx, nu, nh, M::NHN)?;
            if soft[..j].iter().any(|t| t.row == s.row) {
                return Err(Error::DuplicateSoft {
                    what: s.row.kind(),
                    index: s.row.index(),
                });
            }
        }
        let n = horizon;
        let mut dims = QpDims::new(n, nx, nu);
        for k in 0..n {
            dims.ng[k] = nh;
        }
        dims.ng[n] = M::NHN;
        for k in 0..=n {
            dims.soft_idx[k] = soft
                .iter()
                .filter_map(|s| s.row.qp_row(k, n, nx, nu))
                .collect();
        }
        let mut qp = OcpQp::new(dims)?;
        for k in 0..=n {
            let mut j = 0;
            for s in soft {
                if s.row.qp_row(k, n, nx, nu).is_some() {
                    qp.zl[k][j] = s.l1_lower;
                    qp.zu[k][j] = s.l1_upper;
                    qp.zl2[k][j] = s.l2_lower;
                    qp.zu2[k][j] = s.l2_upper;
                    j += 1;
                }
            }
        }
        let qp_sol = QpSolution::new(&qp.dims);
        let multipliers = QpSolution::new(&qp.dims);
        let h_fixed_at_x0 = (0..nh)
            .map(|i| {
                let soft_at_0 = qp.dims.soft_idx[0].contains(&(nu + nx + i));
                let reads_u = M::CONSTRAINTS_JAC_U.nonzeros.iter().any(|&(r, _)| r == i);
                !soft_at_0 && !reads_u
            })
            .collect();
        let mut qp_solver =
            make_qp(&qp).map_err(|e| Error::QpBackend(crate::error::BackendError::new(e)))?;
        require_qp_accuracy(&settings, &mut qp_solver);
        Ok(Self {
            model,
            dynamics,
            qp_solver,
            settings,
            soft: soft.to_vec(),
            mem: SqpMemory::new(n, nx, nu, np, ny, nyn, nh, M::NHN),
            ws: SqpWorkspace::new(
                n,
                nx,
                nu,
                ny,
                nyn,
                nh,
                M::NHN,
                M::STAGE_RESIDUAL_JAC_X.nonzeros,
                M::STAGE_RESIDUAL_JAC_U.nonzeros,
                M::TERMINAL_RESIDUAL_JAC_X.nonzeros,
            ),
            qp,
            qp_sol,
            multipliers,
            second: exact::SecondOrderWorkspace::new(nx, nu, nh, M::NHN),
            convex: convexify::Convexification::new(n, nx, nu),
            kkt_at_linearization: None,
            line_search: globalization::LineSearch::new(n, nx, nu),
            stats: SqpStats::default(),
            h_fixed_at_x0,
        })
    }

    /// Horizon N (number of shooting intervals).
    pub fn horizon(&self) -> usize {
        self.mem.n
    }

    /// The model.
    pub fn model(&self) -> &M {
        &self.model
    }

    /// The discretisation.
    pub fn dynamics(&self) -> &D {
        &self.dynamics
    }

    /// The QP backend.
    pub fn qp_solver(&self) -> &Q {
        &self.qp_solver
    }

    /// The QP of the latest linearisation (in step variables `dx, du`).
    pub fn qp(&self) -> &OcpQp {
        &self.qp
    }

    /// The latest QP solution (step `dx, du`, multipliers, slacks).
    pub fn qp_solution(&self) -> &QpSolution {
        &self.qp_sol
    }

    /// The soft constraints given at construction.
    pub fn soft_constraints(&self) -> &[SoftConstraint] {
        &self.soft
    }

    /// The settings.
    pub fn settings(&self) -> &SqpSettings {
        &self.settings
    }

    /// Replaces the settings (validated first; on error the old ones stay).
    pub fn set_settings(&mut self, settings: SqpSettings) -> Result<(), Error> {
        settings.validate()?;
        check_hessian_support(&settings, &self.model, &self.dynamics)?;
        if settings.hessian != self.settings.hessian {
            // The prepared QP was built with the other Hessian.
            self.mem.prepared = false;
        }
        require_qp_accuracy(&settings, &mut self.qp_solver);
        self.settings = settings;
        Ok(())
    }

    /// The NLP multipliers of the latest iterate, in the QP's layout and signs (see
    /// [`crate::qp::QpSolution`]; the primal entries are zero): the dynamics multipliers
    /// `pi_k` and the constraint rows' `lam_lower`, `lam_upper`.
    pub fn multipliers(&self) -> &QpSolution {
        &self.multipliers
    }

    /// Timing and statistics of the latest `prepare` / `feedback`.
    pub fn stats(&self) -> &SqpStats {
        &self.stats
    }

    /// The whole planned state trajectory, `(N + 1) NX` entries, stage-major (`x_0` first).
    /// See [`Self::state_plan`].
    pub fn state_trajectory(&self) -> &[f64] {
        &self.mem.x
    }

    /// The whole planned input trajectory, `N NU` entries, stage-major (`u_0` first).
    pub fn input_trajectory(&self) -> &[f64] {
        &self.mem.u
    }

    /// Planned state at stage `k` (`0..=N`), NX. After a successful `feedback` this is the
    /// new plan; after a failed one, the previous (shifted) plan.
    ///
    /// Panics if `k > N` (an index bug, not data).
    pub fn state_plan(&self, k: usize) -> &[f64] {
        &self.mem.x[k * M::NX..(k + 1) * M::NX]
    }

    /// Planned input at stage `k` (`0..N`), NU. See [`Self::state_plan`].
    ///
    /// Panics if `k >= N` (an index bug, not data).
    pub fn input_plan(&self, k: usize) -> &[f64] {
        &self.mem.u[k * M::NU..(k + 1) * M::NU]
    }

    /// Sets the whole plan (the initial guess) to constant `x` and `u`.
    pub fn initialize(&mut self, x: &[f64], u: &[f64]) -> Result<(), Error> {
        check_vec("initial state guess", x, M::NX, 0, false)?;
        check_vec("initial input guess", u, M::NU, 0, false)?;
        for xk in self.mem.x.chunks_exact_mut(M::NX) {
            xk.copy_from_slice(x);
        }
        if M::NU > 0 {
            // (`chunks_exact_mut(0)` panics; a model without inputs has NU = 0.)
            for uk in self.mem.u.chunks_exact_mut(M::NU) {
                uk.copy_from_slice(u);
            }
        }
        self.invalidate_plan();
        Ok(())
    }

    /// Sets the state guess of stage `k` (`0..=N`).
    pub fn set_state_guess(&mut self, k: usize, x: &[f64]) -> Result<(), Error> {
        check_stage("state guess", k, 0, self.mem.n)?;
        check_vec("state guess", x, M::NX, k, false)?;
        self.mem.x[k * M::NX..(k + 1) * M::NX].copy_from_slice(x);
        self.invalidate_plan();
        Ok(())
    }

    /// Sets the input guess of stage `k` (`0..N`).
    pub fn set_input_guess(&mut self, k: usize, u: &[f64]) -> Result<(), Error> {
        check_stage("input guess", k, 0, self.mem.n - 1)?;
        check_vec("input guess", u, M::NU, k, false)?;
        self.mem.u[k * M::NU..(k + 1) * M::NU].copy_from_slice(u);
        self.invalidate_plan();
        Ok(())
    }

    /// Sets the parameters `p_k` of stage `k` (`0..=N`; `p_N` enters the terminal
    /// cost). Only the length is checked here: non-finite entries are reported by
    /// `prepare` / `feedback`, which then refuse to run until they are replaced.
    pub fn set_params(&mut self, k: usize, p: &[f64]) -> Result<(), Error> {
        check_stage("parameters", k, 0, self.mem.n)?;
        check_len("parameters", p, M::NP)?;
        self.mem.p[k * M::NP..(k + 1) * M::NP].copy_from_slice(p);
        self.mem.prepared = false;
        Ok(())
    }

    /// Sets the same parameters at every stage `0..=N`.
    pub fn set_params_all(&mut self, p: &[f64]) -> Result<(), Error> {
        check_len("parameters", p, M::NP)?;
        if M::NP > 0 {
            for pk in self.mem.p.chunks_exact_mut(M::NP) {
                pk.copy_from_slice(p);
            }
        }
        self.mem.prepared = false;
        Ok(())
    }

    /// Sets the stage reference `y_ref_k` (`k` in `0..N`, NY). Non-finite entries are
    /// reported by `prepare` / `feedback` (see [`Self::set_params`]).
    pub fn set_reference(&mut self, k: usize, y_ref: &[f64]) -> Result<(), Error> {
        check_stage("y_ref", k, 0, self.mem.n - 1)?;
        check_len("y_ref", y_ref, M::NY)?;
        self.mem.y_ref[k * M::NY..(k + 1) * M::NY].copy_from_slice(y_ref);
        self.mem.prepared = false;
        Ok(())
    }

    /// Sets the same stage reference at every stage `0..N`.
    pub fn set_reference_all(&mut self, y_ref: &[f64]) -> Result<(), Error> {
        check_len("y_ref", y_ref, M::NY)?;
        for r in self.mem.y_ref.chunks_exact_mut(M::NY) {
            r.copy_from_slice(y_ref);
        }
        self.mem.prepared = false;
        Ok(())
    }

    /// Sets the terminal reference `yN_ref` (NYN).
    pub fn set_terminal_reference(&mut self, y_ref: &[f64]) -> Result<(), Error> {
        check_len("yN_ref", y_ref, M::NYN)?;
        self.mem.y_ref_n.copy_from_slice(y_ref);
        self.mem.prepared = false;
        Ok(())
    }

    /// Sets the full stage weight `W_k` (`k` in `0..N`; NY x NY, row-major, symmetric,
    /// finite). It should be positive semi-definite for the Gauss-Newton Hessian to be.
    pub fn set_weight(&mut self, k: usize, w: &[f64]) -> Result<(), Error> {
        check_stage("W", k, 0, self.mem.n - 1)?;
        check_weight("W", w, M::NY, k)?;
        let m = M::NY * M::NY;
        self.mem.w[k * m..(k + 1) * m].copy_from_slice(w);
        self.mem.w_diag[k] = memory::is_diagonal(w, M::NY);
        self.mem.prepared = false;
        Ok(())
    }

    /// Sets a diagonal stage weight `W_k = diag(w)` (NY entries, finite, >= 0).
    pub fn set_weight_diag(&mut self, k: usize, w: &[f64]) -> Result<(), Error> {
        check_stage("W", k, 0, self.mem.n - 1)?;
        check_diag("W", w, M::NY, k)?;
        let ny = M::NY;
        let wk = &mut self.mem.w[k * ny * ny..(k + 1) * ny * ny];
        fill_diag(wk, w);
        self.mem.w_diag[k] = true;
        self.mem.prepared = false;
        Ok(())
    }

    /// Sets the same diagonal weight at every stage `0..N`.
    pub fn set_weight_diag_all(&mut self, w: &[f64]) -> Result<(), Error> {
        check_diag("W", w, M::NY, 0)?;
        let ny = M::NY;
        if ny > 0 {
            for wk in self.mem.w.chunks_exact_mut(ny * ny) {
                fill_diag(wk, w);
            }
        }
        self.mem.w_diag.fill(true);
        self.mem.prepared = false;
        Ok(())
    }

    /// Sets the full terminal weight `W_N` (NYN x NYN, row-major, symmetric, finite).
    pub fn set_terminal_weight(&mut self, w: &[f64]) -> Result<(), Error> {
        check_weight("W_N", w, M::NYN, self.mem.n)?;
        self.mem.w_n.copy_from_slice(w);
        self.mem.w_n_diag = memory::is_diagonal(w, M::NYN);
        self.mem.prepared = false;
        Ok(())
    }

    /// Sets a diagonal terminal weight `W_N = diag(w)` (NYN entries, finite, >= 0).
    pub fn set_terminal_weight_diag(&mut self, w: &[f64]) -> Result<(), Error> {
        check_diag("W_N", w, M::NYN, self.mem.n)?;
        fill_diag(&mut self.mem.w_n, w);
        self.mem.w_n_diag = true;
        self.mem.prepared = false;
        Ok(())
    }

    /// Sets the state bounds of stage `k` (`1..=N`; `x_0` is fixed by the measurement).
    /// Infinite entries mean unbounded; NaN or `lb > ub` is rejected.
    pub fn set_state_bounds(&mut self, k: usize, lb: &[f64], ub: &[f64]) -> Result<(), Error> {
        check_stage("state bounds", k, 1, self.mem.n)?;
        check_bounds("state bounds", lb, ub, M::NX, k)?;
        let r = k * M::NX..(k + 1) * M::NX;
        self.mem.lbx[r.clone()].copy_from_slice(lb);
        self.mem.ubx[r].copy_from_slice(ub);
        self.mem.prepared = false;
        Ok(())
    }

    /// Sets the same state bounds at every stage `1..=N`.
    pub fn set_state_bounds_all(&mut self, lb: &[f64], ub: &[f64]) -> Result<(), Error> {
        for k in 1..=self.mem.n {
            self.set_state_bounds(k, lb, ub)?;
        }
        Ok(())
    }

    /// Sets the input bounds of stage `k` (`0..N`). Infinite entries mean unbounded.
    pub fn set_input_bounds(&mut self, k: usize, lb: &[f64], ub: &[f64]) -> Result<(), Error> {
        check_stage("input bounds", k, 0, self.mem.n - 1)?;
        check_bounds("input bounds", lb, ub, M::NU, k)?;
        let r = k * M::NU..(k + 1) * M::NU;
        self.mem.lbu[r.clone()].copy_from_slice(lb);
        self.mem.ubu[r].copy_from_slice(ub);
        self.mem.prepared = false;
        Ok(())
    }

    /// Sets the same input bounds at every stage `0..N`.
    pub fn set_input_bounds_all(&mut self, lb: &[f64], ub: &[f64]) -> Result<(), Error> {
        for k in 0..self.mem.n {
            self.set_input_bounds(k, lb, ub)?;
        }
        Ok(())
    }

    /// Sets the bounds of the terminal constraints `h_N` (NHN) at stage N.
    pub fn set_terminal_path_bounds(&mut self, lh: &[f64], uh: &[f64]) -> Result<(), Error> {
        check_bounds("terminal constraint bounds", lh, uh, M::NHN, self.mem.n)?;
        self.mem.lhn.copy_from_slice(lh);
        self.mem.uhn.copy_from_slice(uh);
        self.mem.prepared = false;
        Ok(())
    }

    /// Sets the bounds of the path constraints `h` at stage `k` (`0..N`).
    ///
    /// At stage 0, a hard row whose Jacobian in `u` is structurally zero (its row of
    /// `CONSTRAINTS_JAC_U` empty) is left out of the QP: with `x_0` fixed to the measured
    /// state it is a constant the QP cannot change, and a measured state just outside it
    /// would make every QP infeasible (acados keeps an initial-stage constraint set for
    /// the same reason). Such a row acts from stage 1 on; a soft one stays at stage 0,
    /// where its slack takes the violation.
    pub fn set_path_bounds(&mut self, k: usize, lh: &[f64], uh: &[f64]) -> Result<(), Error> {
        check_stage("path constraint bounds", k, 0, self.mem.n - 1)?;
        check_bounds("path constraint bounds", lh, uh, M::NH, k)?;
        let r = k * M::NH..(k + 1) * M::NH;
        self.mem.lh[r.clone()].copy_from_slice(lh);
        self.mem.uh[r].copy_from_slice(uh);
        self.mem.prepared = false;
        Ok(())
    }

    /// Sets the same path-constraint bounds at every stage `0..N`.
    pub fn set_path_bounds_all(&mut self, lh: &[f64], uh: &[f64]) -> Result<(), Error> {
        for k in 0..self.mem.n {
            self.set_path_bounds(k, lh, uh)?;
        }
        Ok(())
    }

    /// Sets the penalties of soft constraint `j` (its index in the list given to
    /// [`Self::new`]) at stage `k` only: L1 `zl, zu` and L2 `Zl, Zu` (finite, >= 0).
    /// Fails if that constraint does not exist at stage `k` (state bounds live on
    /// `1..=N`, input and path bounds on `0..N`).
    pub fn set_soft_penalties(
        &mut self,
        k: usize,
        j: usize,
        l1_lower: f64,
        l1_upper: f64,
        l2_lower: f64,
        l2_upper: f64,
    ) -> Result<(), Error> {
        let n = self.mem.n;
        check_stage("soft penalties", k, 0, n)?;
        let Some(s) = self.soft.get(j) else {
            return Err(Error::IndexOutOfRange {
                what: "soft constraint",
                index: j,
                size: self.soft.len(),
            });
        };
        let (first, last) = match s.row {
            ConstraintRow::State(_) => (1, n),
            ConstraintRow::Input(_) | ConstraintRow::Path(_) => (0, n - 1),
            ConstraintRow::TerminalPath(_) => (n, n),
        };
        if s.row.qp_row(k, n, M::NX, M::NU).is_none() {
            return Err(Error::StageOutOfRange {
                what: s.row.kind(),
                stage: k,
                first,
                last,
            });
        }
        let pens = [l1_lower, l1_upper, l2_lower, l2_upper];
        check_diag(
            "soft penalty (l1_lower, l1_upper, l2_lower, l2_upper)",
            &pens,
            4,
            k,
        )?;
        let pos = self.soft[..j]
            .iter()
            .filter(|t| t.row.qp_row(k, n, M::NX, M::NU).is_some())
            .count();
        self.qp.zl[k][pos] = l1_lower;
        self.qp.zu[k][pos] = l1_upper;
        self.qp.zl2[k][pos] = l2_lower;
        self.qp.zu2[k][pos] = l2_upper;
        Ok(())
    }

    /// Marks the QP as stale and drops the QP warm start after the plan was replaced.
    fn invalidate_plan(&mut self) {
        self.mem.prepared = false;
        self.mem.needs_shift = false;
        self.mem.qp_warm = false;
    }
}

/// Checks a slice length.
/// [`Hessian::Exact`] needs second derivatives of the model and of its discretisation.
fn check_hessian_support<M: OcpModel, D: DiscreteDynamics<M>>(
    settings: &SqpSettings,
    model: &M,
    dynamics: &D,
) -> Result<(), Error> {
    if settings.hessian == Hessian::Exact && !(M::HAS_HESSIANS && dynamics.has_hessian(model)) {
        return Err(Error::InvalidSetting {
            name: "hessian",
            reason: "Hessian::Exact needs a model with second derivatives (#[ocp(hessians)]) \
                     and a discretisation that provides them (Erk does for such models)",
        });
    }
    Ok(())
}

fn check_len(what: What, v: &[f64], expected: usize) -> Result<(), Error> {
    if v.len() != expected {
        return Err(Error::DimensionMismatch {
            what,
            expected,
            got: v.len(),
        });
    }
    Ok(())
}

/// Checks a slice length and, unless `allow_inf`, that every entry is finite.
pub(crate) fn check_vec(
    what: What,
    v: &[f64],
    expected: usize,
    stage: usize,
    allow_inf: bool,
) -> Result<(), Error> {
    check_len(what, v, expected)?;
    first_non_finite(what, v, stage, allow_inf)
}

/// The first entry that is NaN (or infinite unless `allow_inf`), as an error.
pub(crate) fn first_non_finite(
    what: What,
    v: &[f64],
    stage: usize,
    allow_inf: bool,
) -> Result<(), Error> {
    if !allow_inf && crate::linalg::all_finite(v) {
        return Ok(()); // the common case, in one vectorised pass
    }
    match v
        .iter()
        .position(|e| e.is_nan() || (!allow_inf && e.is_infinite()))
    {
        Some(index) => Err(Error::NonFinite {
            what,
            stage,
            index,
            value: v[index],
        }),
        None => Ok(()),
    }
}

/// Checks a stage index against `first..=last`.
fn check_stage(what: What, stage: usize, first: usize, last: usize) -> Result<(), Error> {
    if stage < first || stage > last {
        return Err(Error::StageOutOfRange {
            what,
            stage,
            first,
            last,
        });
    }
    Ok(())
}

/// Checks a full weight: size, finite, symmetric (to a relative 1e-12).
fn check_weight(what: What, w: &[f64], m: usize, stage: usize) -> Result<(), Error> {
    check_vec(what, w, m * m, stage, false)?;
    for i in 0..m {
        for j in 0..i {
            let (a, b) = (w[i * m + j], w[j * m + i]);
            if (a - b).abs() > 1e-12 * a.abs().max(b.abs()).max(1.0) {
                return Err(Error::AsymmetricWeight {
                    what,
                    stage,
                    row: i,
                    col: j,
                    a,
                    b,
                });
            }
        }
    }
    Ok(())
}

/// Checks a diagonal weight: size, finite, non-negative.
fn check_diag(what: What, w: &[f64], m: usize, stage: usize) -> Result<(), Error> {
    check_vec(what, w, m, stage, false)?;
    if let Some(index) = w.iter().position(|&v| v < 0.0) {
        return Err(Error::Negative {
            what,
            stage,
            index,
            value: w[index],
        });
    }
    Ok(())
}

/// Checks a pair of bound vectors: sizes, no NaN, `lb <= ub`.
fn check_bounds(what: What, lb: &[f64], ub: &[f64], m: usize, stage: usize) -> Result<(), Error> {
    check_vec(what, lb, m, stage, true)?;
    check_vec(what, ub, m, stage, true)?;
    for (index, (&lower, &upper)) in lb.iter().zip(ub).enumerate() {
        if lower > upper || lower == f64::INFINITY || upper == f64::NEG_INFINITY {
            return Err(Error::InvalidBounds {
                what,
                stage,
                index,
                lower,
                upper,
            });
        }
    }
    Ok(())
}

/// Writes `diag(d)` into the row-major square matrix `w`.
fn fill_diag(w: &mut [f64], d: &[f64]) {
    let m = d.len();
    w.fill(0.0);
    for (i, &v) in d.iter().enumerate() {
        w[i * m + i] = v;
    }
}

/// The QP accuracy full SQP asks of its solver, relative to its KKT tolerance: the
/// residuals of an iterate are those of the QP solution it came from, to first order, and a
/// tenth leaves the KKT test a margin. On the three OCPs of `tests/unseen_ocps.rs` with the
/// interior point's default settings, the optima are then IPOPT's to 4.4e-10 in the
/// objective (4.9e-9 when asking for the KKT tolerance itself).
const QP_ACCURACY: f64 = 0.1;

/// With a KKT tolerance in full SQP, asks the QP solver for [`QP_ACCURACY`] of it.
fn require_qp_accuracy<Q: QpSolver>(settings: &SqpSettings, qp_solver: &mut Q) {
    if settings.max_iterations > 1 && settings.kkt_tolerance > 0.0 {
        qp_solver.require_accuracy(QP_ACCURACY * settings.kkt_tolerance);
    }
}

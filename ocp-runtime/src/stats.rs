//! Per-call timing and statistics of the SQP-RTI solver, cheap enough to leave on.
//!
//! Timers are `std::time::Instant` differences (a clock read, no allocation), in seconds,
//! named after acados's `time_lin`, `time_qp`, ... The statistics of the latest call are
//! kept in the solver and overwritten by the next call.

use crate::qp::{KktResiduals, QpStatus};

/// How the latest `feedback` ended. More outcomes may be added: match with a `_` arm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum SqpStatus {
    /// No `feedback` has run yet.
    NotSolved,
    /// RTI: the QP was solved and the plan updated. Full SQP: the KKT tolerance was met,
    /// or, without one (`kkt_tolerance = 0`), the step tolerance.
    Solved,
    /// Full SQP with a KKT tolerance: the step fell below the step tolerance before the
    /// KKT residuals met theirs (acados's `MINSTEP`); the plan holds the last iterate and
    /// [`SqpStats::kkt`] its residuals.
    MinStep,
    /// Full SQP only: the iteration cap was reached; the plan holds the last iterate.
    MaxIterations,
    /// The QP was not solved (infeasible, iteration cap, numerical failure, ...). The
    /// plan was not updated: it is the previous, shifted plan, and the returned input is
    /// its first input (the fallback).
    QpFailure(QpStatus),
}

impl SqpStatus {
    /// Whether the plan was updated from a QP solution.
    pub fn is_success(self) -> bool {
        matches!(
            self,
            SqpStatus::Solved | SqpStatus::MinStep | SqpStatus::MaxIterations
        )
    }
}

/// Timing and statistics of the latest `prepare` and `feedback` calls.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SqpStats {
    /// Wall time of the latest `prepare()` (shift, linearisation, QP build), seconds.
    pub time_prepare: f64,
    /// Wall time of the latest `feedback()` (embedding, QP solves, update; in full SQP
    /// also the re-linearisations), seconds.
    pub time_feedback: f64,
    /// Time spent in the model and integrator (linearisation) within both calls, seconds.
    pub time_linearization: f64,
    /// Time spent in the QP solver's preparation ([`crate::qp::QpSolver::prepare`]:
    /// condensing, factorisations) after each linearisation, seconds.
    pub time_qp_prepare: f64,
    /// Time spent in the QP solver within `feedback`, seconds (sum over SQP iterations).
    pub time_qp: f64,
    /// QP solver iterations within `feedback` (sum over SQP iterations).
    pub qp_iterations: usize,
    /// Status of the last QP solve.
    pub qp_status: QpStatus,
    /// SQP iterations taken by the latest `feedback` (1 in RTI mode).
    pub sqp_iterations: usize,
    /// How the latest `feedback` ended.
    pub status: SqpStatus,
    /// The objective
    /// `sum_k 1/2 ||y_k - y_ref_k||^2_W + l(x_k, u_k) + 1/2 ||y_N - yN_ref||^2_W_N + l_N(x_N)`
    /// (the stage sum and the terminal term, general costs included when the model
    /// declares them, soft-constraint penalties not included) at the
    /// latest linearisation point: the plan the last QP was built around, so in full SQP
    /// the iterate before the last step (below the step tolerance, the difference is of
    /// its order squared).
    pub cost: f64,
    /// Infinity norm of the dynamics defects `F(x_k, u_k, p_k) - x_{k+1}` at the latest
    /// linearisation point (continuity of the multiple-shooting plan).
    pub dynamics_defect: f64,
    /// Infinity norm of the last primal QP step `(dx, du)` (before the step length).
    pub step_norm: f64,
    /// Primal residual reported by the last QP solve (infinity norm).
    pub qp_primal_residual: f64,
    /// Dual residual reported by the last QP solve (infinity norm).
    pub qp_dual_residual: f64,
    /// Largest slack of any soft constraint in the last QP solution: how far the soft
    /// constraints had to be relaxed (0 when none were, or none are soft).
    pub max_slack: f64,
    /// KKT residuals of the NLP at the latest linearisation point with the multipliers
    /// of that point, when full SQP checks them ([`crate::SqpSettings::kkt_tolerance`]
    /// `> 0`); `None` otherwise. When the step tolerance or the iteration cap ended the
    /// iterations, that point is the one before the last step.
    pub kkt: Option<KktResiduals>,
    /// Step length of the latest SQP iteration (the line search's, or the fixed one).
    pub step_length: f64,
}

impl Default for SqpStats {
    fn default() -> Self {
        Self {
            time_prepare: 0.0,
            time_feedback: 0.0,
            time_linearization: 0.0,
            time_qp_prepare: 0.0,
            time_qp: 0.0,
            qp_iterations: 0,
            qp_status: QpStatus::NotSolved,
            sqp_iterations: 0,
            status: SqpStatus::NotSolved,
            cost: 0.0,
            dynamics_defect: 0.0,
            step_norm: 0.0,
            qp_primal_residual: 0.0,
            qp_dual_residual: 0.0,
            max_slack: 0.0,
            kkt: None,
            step_length: 0.0,
        }
    }
}

//! Feedback phase: embed the measured state, solve the QP, update the plan.

use std::time::Instant;

use super::{check_vec, Globalization, SqpRti, SqpStatus};
use crate::error::Error;
use crate::integrator::DiscreteDynamics;
use crate::model::OcpModel;
use crate::qp::{QpSolver, QpStatus};

/// Result of a `feedback` / `step` call: the input to apply and how the call ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Feedback<'a> {
    /// The input to apply now, `u_0` of the plan (NU). When [`Self::status`] is
    /// [`SqpStatus::QpFailure`] this is the fallback: the first input of the previous,
    /// shifted plan.
    pub u0: &'a [f64],
    /// How the call ended.
    pub status: SqpStatus,
}

impl<M: OcpModel, D: DiscreteDynamics<M>, Q: QpSolver> SqpRti<M, D, Q> {
    /// Feedback phase: embeds the measured state `x0` (NX) as `dx_0 = x0 - x̄_0`, solves
    /// the prepared QP, updates the plan and returns `u_0`.
    ///
    /// With [`super::SqpSettings::max_iterations`] `> 1` it continues with full SQP
    /// iterations (re-linearise, solve, update) until the step's infinity norm is below
    /// the step tolerance or the NLP's KKT residuals are below the KKT tolerance; with
    /// [`Globalization::MeritBacktracking`] the plan first starts at `x0` and each step
    /// length comes from the line search. If `prepare` has not run since the last `feedback` (or the data
    /// changed after it), its work (shift and linearisation) is done here first, so a
    /// loop of `feedback` calls alone behaves like a loop of `step` calls, with the
    /// preparation inside the feedback delay.
    ///
    /// Errors, changing nothing: a wrong length of `x0`, a NaN or infinite entry of
    /// `x0`, of a parameter or of a reference (named in the error). A QP that is not
    /// solved (infeasible, iteration cap, numerical failure) is not an error: the status
    /// says so and the previous, shifted plan stays, its first input returned as the
    /// fallback. Allocates nothing (the QP backend aside).
    pub fn feedback(&mut self, x0: &[f64]) -> Result<Feedback<'_>, Error> {
        let t0 = Instant::now();
        let (n, nx, nu) = (self.mem.n, M::NX, M::NU);
        check_vec("x0", x0, nx, 0, false)?;
        // Every setter of parameters or references clears `prepared`, so prepared data
        // were checked by `prepare` and need no second scan.
        if !self.mem.prepared {
            self.check_data()?;
            self.stats.time_linearization = 0.0;
            self.stats.time_qp_prepare = 0.0;
            self.stats.time_prepare = 0.0;
            self.shift_and_linearize();
        }
        let max_it = self.settings.max_iterations;
        let line_search =
            max_it > 1 && self.settings.globalization == Globalization::MeritBacktracking;
        let check_kkt = max_it > 1 && self.settings.kkt_tolerance > 0.0;
        self.stats.kkt = None;
        self.line_search.reset();
        if line_search && self.mem.x[..nx] != *x0 {
            // x_0 is data: the plan starts at the measured state, so that a shortened
            // step does not leave the initial condition violated.
            self.mem.x[..nx].copy_from_slice(x0);
            self.linearize();
        }
        let mut time_qp = 0.0;
        let mut qp_iterations = 0;
        let mut status = SqpStatus::Solved;
        let mut it = 0;
        while it < max_it {
            if it > 0 {
                self.linearize();
                if let (true, Some(kkt)) = (check_kkt, self.kkt_at_linearization) {
                    self.stats.kkt = Some(kkt);
                    if kkt_met(&kkt, self.settings.kkt_tolerance) {
                        status = SqpStatus::Solved;
                        break;
                    }
                }
            }
            it += 1;
            for ((d, m), p) in self.qp.x0.iter_mut().zip(x0).zip(&self.mem.x[..nx]) {
                *d = m - p;
            }
            let warm = self.settings.warm_start_qp && self.mem.qp_warm;
            let mut info = self.qp_solver.solve(&self.qp, &mut self.qp_sol, warm);
            time_qp += info.solve_time;
            qp_iterations += info.iterations;
            if warm && self.settings.retry_cold_qp && info.status != QpStatus::Solved {
                info = self.qp_solver.solve(&self.qp, &mut self.qp_sol, false);
                time_qp += info.solve_time;
                qp_iterations += info.iterations;
            }
            self.stats.qp_status = info.status;
            self.stats.qp_primal_residual = info.primal_residual;
            self.stats.qp_dual_residual = info.dual_residual;
            if info.status != QpStatus::Solved || !self.step_is_finite() {
                let qs = if info.status == QpStatus::Solved {
                    QpStatus::NumericalFailure
                } else {
                    info.status
                };
                status = SqpStatus::QpFailure(qs);
                self.mem.qp_warm = false;
                self.stats.max_slack = 0.0;
                break;
            }
            self.mem.qp_warm = true;
            self.stats.max_slack = self.qp_sol.max_slack();
            let alpha = if line_search {
                self.line_search()
            } else {
                self.settings.step_length
            };
            self.stats.step_length = alpha;
            self.update_multipliers(alpha);

            // Update the plan with the step and measure it.
            let mut step: f64 = 0.0;
            for k in 0..=n {
                let dx = &self.qp_sol.x[k];
                for i in 0..nx {
                    step = step.max(dx[i].abs());
                    self.mem.x[k * nx + i] += alpha * dx[i];
                }
            }
            for k in 0..n {
                let du = &self.qp_sol.u[k];
                for i in 0..nu {
                    step = step.max(du[i].abs());
                    self.mem.u[k * nu + i] += alpha * du[i];
                }
            }
            self.stats.step_norm = step;
            if max_it > 1 {
                if step <= self.settings.step_tolerance {
                    status = SqpStatus::Solved;
                    if check_kkt {
                        // Solved only if the new iterate meets the KKT tolerance too.
                        self.linearize();
                        self.stats.kkt = self.kkt_at_linearization;
                        let tol = self.settings.kkt_tolerance;
                        if !self
                            .kkt_at_linearization
                            .is_some_and(|kkt| kkt_met(&kkt, tol))
                        {
                            status = SqpStatus::MinStep;
                        }
                    }
                    break;
                }
                status = SqpStatus::MaxIterations;
            }
        }
        // The QP data now belong to the previous plan; the next call moves one
        // interval on.
        self.mem.prepared = false;
        self.mem.needs_shift = true;
        self.stats.sqp_iterations = it;
        self.stats.status = status;
        self.stats.time_qp = time_qp;
        self.stats.qp_iterations = qp_iterations;
        self.stats.time_feedback = t0.elapsed().as_secs_f64();
        Ok(Feedback {
            u0: &self.mem.u[..nu],
            status,
        })
    }

    /// One real-time iteration: [`Self::prepare`] then [`Self::feedback`] with `x0`.
    pub fn step(&mut self, x0: &[f64]) -> Result<Feedback<'_>, Error> {
        check_vec("x0", x0, M::NX, 0, false)?;
        self.prepare()?;
        self.feedback(x0)
    }

    /// Whether the QP step is finite everywhere (a backend reporting success on a
    /// non-finite point is treated as a numerical failure).
    fn step_is_finite(&self) -> bool {
        let s = &self.qp_sol;
        s.x.iter()
            .chain(s.u.iter())
            .all(|v| v.iter().all(|e| e.is_finite()))
    }
}

/// Whether every KKT residual is at most `tol`.
fn kkt_met(kkt: &crate::qp::KktResiduals, tol: f64) -> bool {
    kkt.primal <= tol && kkt.dual <= tol && kkt.complementarity <= tol
}

//! Globalisation of full SQP: a backtracking line search on the L1 merit function, and
//! the KKT residuals of the NLP that stop the iterations.
//!
//! The merit function of a plan `z = (x, u)` is
//!
//! ```text
//! phi(z) = cost(z) + soft penalties(z) + nu * (sum_k ||F(x_k, u_k) - x_{k+1}||_1 + hard violations(z))
//! ```
//!
//! with the least-squares and general costs, the soft rows' L1 and L2 penalties on their
//! violations, and the hard bound and constraint violations. It is exact for
//! `nu > max |multiplier|` (Nocedal and Wright, Numerical Optimization, 15.4 and 18.3). The QP step
//! `d` is a descent direction of `phi` for such `nu` (with a convex QP), with directional
//! derivative at most `D = grad' d - nu * violation(z)`; the step length `alpha` is
//! halved from [`super::SqpSettings::step_length`] until `phi(z + alpha d) <= phi_ref +
//! 1e-4 alpha D` (or it reaches the smallest allowed, which is then taken), where
//! `phi_ref` is the largest merit of the current and the last few accepted iterates of
//! this solve (a non-monotone test, Grippo, Lampariello and Lucidi 1986; Panier and
//! Tits 1991 for SQP): a full step that raises the merit for an iteration through its
//! second-order infeasibility (the Maratos effect) is still taken when the method is
//! converging. The penalty follows Powell's update, `nu <- max(nu_qp, (nu + nu_qp) / 2)`
//! with `nu_qp` 1.1 times the largest QP multiplier.
//!
//! The KKT residuals are those of the QP at a zero step with the NLP multipliers
//! ([`crate::qp::kkt_residuals`]): at a zero step the QP's stationarity, feasibility and
//! complementarity are the NLP's, whatever the QP's Hessian.

use super::SqpRti;
use crate::integrator::DiscreteDynamics;
use crate::model::OcpModel;
use crate::qp::{kkt_residuals, KktResiduals, QpSolver};

/// Sufficient-decrease constant of the Armijo condition.
const ARMIJO: f64 = 1e-4;
/// Iterates the non-monotone acceptance test compares with.
const NONMONOTONE_MEMORY: usize = 4;
/// Factor on the largest multiplier for the merit function's penalty.
const PENALTY_MARGIN: f64 = 1.1;

/// The line search's trial plan and evaluation buffers, allocated with the solver.
#[derive(Debug, Clone)]
pub(crate) struct LineSearch {
    x: Vec<f64>,
    u: Vec<f64>,
    f: Vec<f64>,
    /// The merit function's penalty `nu`.
    penalty: f64,
    /// `(cost, violation)` of the latest accepted iterates of this solve, newest last
    /// (at most [`NONMONOTONE_MEMORY`]), for the non-monotone acceptance test.
    history: [(f64, f64); NONMONOTONE_MEMORY],
    history_len: usize,
}

impl LineSearch {
    pub(crate) fn new(n: usize, nx: usize, nu: usize) -> Self {
        Self {
            x: vec![0.0; (n + 1) * nx],
            u: vec![0.0; n * nu],
            f: vec![0.0; nx],
            penalty: 0.0,
            history: [(0.0, 0.0); NONMONOTONE_MEMORY],
            history_len: 0,
        }
    }

    /// Forgets the previous solve's iterates (a new solve starts).
    pub(crate) fn reset(&mut self) {
        self.history_len = 0;
    }

    fn remember(&mut self, cost: f64, violation: f64) {
        if self.history_len == NONMONOTONE_MEMORY {
            self.history.copy_within(1.., 0);
            self.history_len -= 1;
        }
        self.history[self.history_len] = (cost, violation);
        self.history_len += 1;
    }

    /// The largest merit value of the remembered iterates under penalty `nu`.
    fn reference(&self, nu: f64) -> f64 {
        self.history[..self.history_len]
            .iter()
            .fold(f64::NEG_INFINITY, |m, &(c, v)| m.max(c + nu * v))
    }
}

/// `(lower, upper)` violations of `lb <= g <= ub`.
fn violations(g: f64, lb: f64, ub: f64) -> (f64, f64) {
    ((lb - g).max(0.0), (g - ub).max(0.0))
}

impl<M: OcpModel, D: DiscreteDynamics<M>, Q: QpSolver> SqpRti<M, D, Q> {
    /// The step length along the latest QP step from the current plan (see the module
    /// docs). Allocates nothing.
    pub(super) fn line_search(&mut self) -> f64 {
        let (n, nx, nu) = (self.mem.n, M::NX, M::NU);
        let largest = self
            .qp_sol
            .pi
            .iter()
            .chain(&self.qp_sol.lam_lower)
            .chain(&self.qp_sol.lam_upper)
            .flat_map(|v| v.iter())
            .fold(0.0_f64, |m, v| m.max(v.abs()));
        // Powell's update: at least the current multipliers, and half-way down from the
        // previous penalty otherwise, so one early large multiplier does not dominate
        // the merit for the rest of the solve.
        let target = PENALTY_MARGIN * largest;
        self.line_search.penalty = target.max(0.5 * (self.line_search.penalty + target));
        let nu_pen = self.line_search.penalty;

        self.line_search.x.copy_from_slice(&self.mem.x);
        self.line_search.u.copy_from_slice(&self.mem.u);
        let (phi0, violation0) = self.merit(nu_pen);
        if self.line_search.history_len == 0 {
            self.line_search
                .remember(phi0 - nu_pen * violation0, violation0);
        }
        // Non-monotone: a trial is compared with the largest merit of the last few
        // iterates, not only the current one, so that a full step whose second-order
        // infeasibility raises the merit for an iteration (the Maratos effect) is still
        // taken when the method is converging.
        let reference = self.line_search.reference(nu_pen).max(phi0);
        let mut slope = -nu_pen * violation0;
        for k in 0..=n {
            let dx = &self.qp_sol.x[k];
            slope += self.qp.q_grad[k].dot(dx);
            // The cost's own gradient, without the convexification's shift.
            let shift = self.convex.grad_shift(k, nx + nu);
            if self.convex.active {
                slope -= (0..nx).map(|i| shift[i] * dx[i]).sum::<f64>();
            }
            if k < n {
                let du = &self.qp_sol.u[k];
                slope += self.qp.r_grad[k].dot(du);
                if self.convex.active {
                    slope -= (0..nu).map(|i| shift[nx + i] * du[i]).sum::<f64>();
                }
            }
        }
        let slope = slope.min(0.0);
        let mut alpha = self.settings.step_length;
        let min_alpha = self.settings.min_step_length.min(alpha);
        loop {
            for k in 0..=n {
                for i in 0..nx {
                    self.line_search.x[k * nx + i] =
                        self.mem.x[k * nx + i] + alpha * self.qp_sol.x[k][i];
                }
            }
            for k in 0..n {
                for i in 0..nu {
                    self.line_search.u[k * nu + i] =
                        self.mem.u[k * nu + i] + alpha * self.qp_sol.u[k][i];
                }
            }
            let (phi, violation) = self.merit(nu_pen);
            if phi <= reference + ARMIJO * alpha * slope || alpha <= min_alpha {
                self.line_search
                    .remember(phi - nu_pen * violation, violation);
                return alpha;
            }
            alpha = (0.5 * alpha).max(min_alpha);
        }
    }

    /// `(phi, hard violation)` of the plan in the line search's buffers (module docs).
    // Index loops: stage-major flat buffers and per-stage QP rows side by side.
    #[allow(clippy::needless_range_loop)]
    fn merit(&mut self, nu_pen: f64) -> (f64, f64) {
        let (n, nx, nu, np, ny, nyn, nh, nhn) = (
            self.mem.n,
            M::NX,
            M::NU,
            M::NP,
            M::NY,
            M::NYN,
            M::NH,
            M::NHN,
        );
        let (mem, ws, qp, ls) = (&self.mem, &mut self.ws, &self.qp, &mut self.line_search);
        let mut cost = 0.0;
        let mut hard = 0.0;
        // Penalty of row `row` of stage `k` with value `g`: soft rows by their penalties,
        // hard ones into the violation sum.
        let mut row = |k: usize, row: usize, g: f64, lb: f64, ub: f64, cost: &mut f64| {
            let (vl, vu) = violations(g, lb, ub);
            if vl == 0.0 && vu == 0.0 {
                return;
            }
            match qp.dims.soft_idx[k].iter().position(|&r| r == row) {
                Some(j) => {
                    *cost += qp.zl[k][j] * vl + 0.5 * qp.zl2[k][j] * vl * vl;
                    *cost += qp.zu[k][j] * vu + 0.5 * qp.zu2[k][j] * vu * vu;
                }
                None => hard += vl + vu,
            }
        };
        let quadratic = |r: &[f64], w: &[f64], m: usize| -> f64 {
            let mut c = 0.0;
            for i in 0..m {
                let wr: f64 = (0..m).map(|j| w[i * m + j] * r[j]).sum();
                c += 0.5 * r[i] * wr;
            }
            c
        };
        let mut dynamics_defect = 0.0;
        for k in 0..n {
            let x = &ls.x[k * nx..(k + 1) * nx];
            let u = &ls.u[k * nu..(k + 1) * nu];
            let p = &mem.p[k * np..(k + 1) * np];
            if ny > 0 {
                self.model.stage_residual(x, u, p, &mut ws.res[..ny]);
                for (r, yr) in ws.res[..ny]
                    .iter_mut()
                    .zip(&mem.y_ref[k * ny..(k + 1) * ny])
                {
                    *r -= yr;
                }
                cost += quadratic(&ws.res[..ny], &mem.w[k * ny * ny..(k + 1) * ny * ny], ny);
            }
            if M::HAS_STAGE_COST {
                cost += self.model.stage_cost(x, u, p);
            }
            self.dynamics.simulate(&self.model, x, u, p, &mut ls.f);
            for i in 0..nx {
                dynamics_defect += (ls.f[i] - ls.x[(k + 1) * nx + i]).abs();
            }
            for i in 0..nu {
                row(
                    k,
                    i,
                    u[i],
                    mem.lbu[k * nu + i],
                    mem.ubu[k * nu + i],
                    &mut cost,
                );
            }
            if k > 0 {
                for i in 0..nx {
                    row(
                        k,
                        nu + i,
                        x[i],
                        mem.lbx[k * nx + i],
                        mem.ubx[k * nx + i],
                        &mut cost,
                    );
                }
            }
            if nh > 0 {
                self.model.constraints(x, u, p, &mut ws.h);
                for i in 0..nh {
                    if k == 0 && self.h_fixed_at_x0[i] {
                        continue;
                    }
                    let (lb, ub) = (mem.lh[k * nh + i], mem.uh[k * nh + i]);
                    row(k, nu + nx + i, ws.h[i], lb, ub, &mut cost);
                }
            }
        }
        let x = &ls.x[n * nx..(n + 1) * nx];
        let p = &mem.p[n * np..(n + 1) * np];
        if nyn > 0 {
            self.model.terminal_residual(x, p, &mut ws.res[..nyn]);
            for (r, yr) in ws.res[..nyn].iter_mut().zip(&mem.y_ref_n) {
                *r -= yr;
            }
            cost += quadratic(&ws.res[..nyn], &mem.w_n, nyn);
        }
        if M::HAS_TERMINAL_COST {
            cost += self.model.terminal_cost(x, p);
        }
        for i in 0..nx {
            row(
                n,
                i,
                x[i],
                mem.lbx[n * nx + i],
                mem.ubx[n * nx + i],
                &mut cost,
            );
        }
        if nhn > 0 {
            self.model.terminal_constraints(x, p, &mut ws.hn);
            for i in 0..nhn {
                row(n, nx + i, ws.hn[i], mem.lhn[i], mem.uhn[i], &mut cost);
            }
        }
        let violation = hard + dynamics_defect;
        (cost + nu_pen * violation, violation)
    }

    /// KKT residuals of the NLP at the current linearisation point with the NLP
    /// multipliers (module docs). Allocates nothing.
    pub(super) fn nlp_kkt(&mut self) -> KktResiduals {
        let n = self.mem.n;
        let m = &mut self.multipliers;
        // At a zero step a soft row's slack is its violation.
        for k in 0..=n {
            for (j, &r) in self.qp.dims.soft_idx[k].iter().enumerate() {
                let (lb, ub) = self.qp.row_bounds(k, r);
                m.sl[k][j] = lb.max(0.0);
                m.su[k][j] = (-ub).max(0.0);
            }
        }
        kkt_residuals(&self.qp, m)
    }
}

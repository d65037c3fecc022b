//! Second-order terms of the QP: the general costs' gradients and Hessians, and for
//! [`Hessian::Exact`] the curvature of the Lagrangian
//!
//! ```text
//! L = cost + sum_k pi_k' (F(x_k, u_k) - x_{k+1}) + sum_k mu_k' h(x_k, u_k) + mu_N' h_N(x_N)
//! ```
//!
//! (HPIPM's signs, `mu = lam_upper - lam_lower` of the general rows; bounds are linear):
//! the residuals' second derivatives weighted by `W (y - y_ref)` (what Gauss-Newton
//! leaves out of `J' W J`), the discrete dynamics' weighted by `pi_k`, the constraints'
//! by `mu_k`. The QP is then convexified where a block is indefinite (see
//! [`super::convexify`]), keeping the exact Newton step wherever the problem is locally
//! convex.
//!
//! The multipliers are those of the NLP: the QP's after a full step (with the
//! convexification's correction), moved by the step length otherwise, shifted with the
//! plan in RTI.

use super::convexify::{read_block, write_block};
use super::settings::Hessian;
use super::SqpRti;
use crate::integrator::DiscreteDynamics;
use crate::model::OcpModel;
use crate::qp::{QpSolution, QpSolver};

/// Buffers of the second-order terms, allocated with the solver.
#[derive(Debug, Clone)]
pub(crate) struct SecondOrderWorkspace {
    /// The stage block `[Q S'; S R]`, row-major, NV x NV.
    block: Vec<f64>,
    /// One term's Hessian, NV x NV.
    term: Vec<f64>,
    /// A general cost's gradient, NV.
    grad: Vec<f64>,
    /// Constraint-row weights `mu`, max(NH, NHN).
    mu: Vec<f64>,
}

impl SecondOrderWorkspace {
    pub(crate) fn new(nx: usize, nu: usize, nh: usize, nhn: usize) -> Self {
        let nv = nx + nu;
        Self {
            block: vec![0.0; nv * nv],
            term: vec![0.0; nv * nv],
            grad: vec![0.0; nv],
            mu: vec![0.0; nh.max(nhn)],
        }
    }
}

impl<M: OcpModel, D: DiscreteDynamics<M>, Q: QpSolver> SqpRti<M, D, Q> {
    /// Whether the QP needs more than the Gauss-Newton terms.
    pub(super) fn has_second_order(&self) -> bool {
        self.settings.hessian == Hessian::Exact || M::HAS_STAGE_COST || M::HAS_TERMINAL_COST
    }

    /// Adds the second-order terms of stage `k < N` to the QP (after its Gauss-Newton
    /// blocks and gradient) and returns the general stage cost. The blocks may be
    /// indefinite until [`Self::convexify`] runs.
    pub(super) fn add_second_order_stage(&mut self, k: usize) -> f64 {
        let (nx, nu, np, nh) = (M::NX, M::NU, M::NP, M::NH);
        let nv = nx + nu;
        let exact = self.settings.hessian == Hessian::Exact;
        let x = &self.mem.x[k * nx..(k + 1) * nx];
        let u = &self.mem.u[k * nu..(k + 1) * nu];
        let p = &self.mem.p[k * np..(k + 1) * np];
        let so = &mut self.second;
        read_block(&self.qp, k, nx, nu, &mut so.block);
        let mut cost = 0.0;
        if M::HAS_STAGE_COST {
            cost = self
                .model
                .stage_cost_derivatives(x, u, p, &mut so.grad, &mut so.term);
            add(&mut so.block, &so.term);
            for i in 0..nx {
                self.qp.q_grad[k][i] += so.grad[i];
            }
            for i in 0..nu {
                self.qp.r_grad[k][i] += so.grad[nx + i];
            }
        }
        if exact {
            let ny = M::NY;
            if ny > 0 {
                let (res, w_res) = (&mut self.ws.res[..ny], &mut self.ws.w_res[..ny]);
                self.model.stage_residual(x, u, p, res);
                let y_ref = &self.mem.y_ref[k * ny..(k + 1) * ny];
                weighted_residual(
                    res,
                    y_ref,
                    &self.mem.w[k * ny * ny..(k + 1) * ny * ny],
                    w_res,
                );
                self.model
                    .stage_residual_hessian(x, u, p, w_res, &mut so.term);
                add(&mut so.block, &so.term);
            }
            let pi = self.multipliers.pi[k].as_slice();
            self.dynamics
                .weighted_hessian(&self.model, x, u, p, pi, &mut so.term[..nv * nv]);
            add(&mut so.block, &so.term);
            if nh > 0 {
                general_row_weights(&self.multipliers, k, nu + nx, nh, &mut so.mu);
                self.model
                    .constraints_hessian(x, u, p, &so.mu[..nh], &mut so.term);
                add(&mut so.block, &so.term);
            }
        }
        write_block(&mut self.qp, k, nx, nu, &so.block);
        // The Gauss-Newton pass must zero the whole blocks before it writes its pattern.
        self.ws.qp_blocks_dense[k] = true;
        cost
    }

    /// The terminal stage's second-order terms (as [`Self::add_second_order_stage`]).
    pub(super) fn add_second_order_terminal(&mut self) -> f64 {
        let (n, nx, np, nhn) = (self.mem.n, M::NX, M::NP, M::NHN);
        let exact = self.settings.hessian == Hessian::Exact;
        let x = &self.mem.x[n * nx..(n + 1) * nx];
        let p = &self.mem.p[n * np..(n + 1) * np];
        let so = &mut self.second;
        let block = &mut so.block[..nx * nx];
        read_block(&self.qp, n, nx, 0, block);
        let term = &mut so.term[..nx * nx];
        let mut cost = 0.0;
        if M::HAS_TERMINAL_COST {
            cost = self
                .model
                .terminal_cost_derivatives(x, p, &mut so.grad[..nx], term);
            add(block, term);
            for i in 0..nx {
                self.qp.q_grad[n][i] += so.grad[i];
            }
        }
        if exact {
            let nyn = M::NYN;
            if nyn > 0 {
                let (res, w_res) = (&mut self.ws.res[..nyn], &mut self.ws.w_res[..nyn]);
                self.model.terminal_residual(x, p, res);
                weighted_residual(res, &self.mem.y_ref_n, &self.mem.w_n, w_res);
                self.model.terminal_residual_hessian(x, p, w_res, term);
                add(block, term);
            }
            if nhn > 0 {
                general_row_weights(&self.multipliers, n, nx, nhn, &mut so.mu);
                self.model
                    .terminal_constraints_hessian(x, p, &so.mu[..nhn], term);
                add(block, term);
            }
        }
        write_block(&mut self.qp, n, nx, 0, block);
        self.ws.qp_blocks_dense[n] = true;
        cost
    }

    /// Moves the NLP multipliers toward the latest QP's by `alpha` (all of the way for a
    /// full step).
    pub(super) fn update_multipliers(&mut self, alpha: f64) {
        let (m, q) = (&mut self.multipliers, &self.qp_sol);
        let blend = |a: &mut nalgebra::DVector<f64>, b: &nalgebra::DVector<f64>| {
            for (x, y) in a.iter_mut().zip(b.iter()) {
                *x += alpha * (y - *x);
            }
        };
        let (n, nx) = (self.mem.n, M::NX);
        let cv = &self.convex;
        for k in 0..n {
            // pi_k of the unconvexified QP: pi_k(QP) + Delta_{k+1} dx_{k+1}.
            let (a, b) = (&mut m.pi[k], &q.pi[k]);
            let dx = &q.x[k + 1];
            let delta = cv.delta(k + 1, nx);
            for i in 0..nx {
                let mut target = b[i];
                if cv.active {
                    target += (0..nx).map(|j| delta[i * nx + j] * dx[j]).sum::<f64>();
                }
                a[i] += alpha * (target - a[i]);
            }
        }
        for (a, b) in m.lam_lower.iter_mut().zip(&q.lam_lower) {
            blend(a, b);
        }
        for (a, b) in m.lam_upper.iter_mut().zip(&q.lam_upper) {
            blend(a, b);
        }
    }
}

/// `mu = lam_upper - lam_lower` of the `count` general rows of stage `k`, which start at
/// row `first` of the stage's constraint rows.
fn general_row_weights(m: &QpSolution, k: usize, first: usize, count: usize, mu: &mut [f64]) {
    for (i, w) in mu[..count].iter_mut().enumerate() {
        *w = m.lam_upper[k][first + i] - m.lam_lower[k][first + i];
    }
}

/// `w_res = W (res - y_ref)` (`res` is overwritten by the difference).
fn weighted_residual(res: &mut [f64], y_ref: &[f64], w: &[f64], w_res: &mut [f64]) {
    let m = res.len();
    for (r, yr) in res.iter_mut().zip(y_ref) {
        *r -= yr;
    }
    for i in 0..m {
        w_res[i] = (0..m).map(|j| w[i * m + j] * res[j]).sum();
    }
}

fn add(a: &mut [f64], b: &[f64]) {
    for (x, y) in a.iter_mut().zip(b) {
        *x += y;
    }
}

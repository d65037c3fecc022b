//! Convexification of an indefinite Lagrangian Hessian that keeps the Newton step:
//! the structure-preserving procedure of Verschueren, Zanon, Quirynen and Diehl ("A
//! sparsity preserving convexification procedure for indefinite quadratic programs
//! arising in direct optimal control", SIAM J. Optim. 27(3), 2017).
//!
//! Projecting each stage block of the exact Hessian onto the positive definite matrices
//! changes the QP wherever a block is indefinite, and stage blocks of a well-posed
//! problem often are (the curvature of the dynamics weighted by the costate couples
//! states and inputs); Newton's quadratic convergence is then lost. The dynamics
//! `x_{k+1} = A_k x_k + B_k u_k + b_k` allow another split of the same objective: a
//! quadratic `x_{k+1}' Delta_{k+1} x_{k+1} / 2` taken out of stage `k + 1` and added to
//! stage `k` as `(G z + b)' Delta (G z + b) / 2` (`G = [A B]`, `z = (x, u)`) leaves the
//! objective unchanged on every plan that satisfies the linearised dynamics, hence the
//! QP's primal solution too. Going backward from the last stage, each block keeps
//!
//! ```text
//! [S' R^-1 S + eps I   S']
//! [S                   R ]        (R: input block, with what later stages moved into it)
//! ```
//!
//! and moves the rest of its state block, `Delta_k`, to the stage before (at stage 0 it
//! only multiplies the fixed `x_0` and is dropped). Every block is then positive definite
//! with the same objective on the feasible set, so when the QP's reduced Hessian is
//! positive definite the step is the exact Newton step (the recursion is the Riccati
//! recursion, `R + B' Delta B` its reduced input Hessian). Where that reduced input
//! block is itself not positive definite the problem is not locally convex: that stage's
//! block (with what later stages moved into it) is projected onto the matrices with
//! eigenvalues `>= eps` (acados's `PROJECT`), nothing moves further back, and the step
//! is a regularised one.
//!
//! The moved terms change the QP's gradient (by `G' Delta b`) and its dynamics
//! multipliers: the NLP's are `pi_k = pi_k(QP) + Delta_{k+1} dx_{k+1}`, restored when the
//! multipliers are updated. The line search's slope and the KKT residuals use the
//! unmodified gradient. Nothing changes when every block already has eigenvalues `>= eps`.

use super::SqpRti;
use crate::integrator::DiscreteDynamics;
use crate::linalg::eigen::{project_min_eigenvalue, EigenWorkspace};
use crate::linalg::kernels::{cholesky_lower, trsv_lower};
use crate::model::OcpModel;
use crate::qp::{OcpQp, QpSolver};

/// A multiplier above this times `1 + the largest multiplier` marks its row active for
/// [`SqpRti::augment_active_rows`] (an interior-point QP leaves small multipliers on rows
/// near their bounds).
const ACTIVE_MULTIPLIER: f64 = 1e-6;

/// Attempts of the inertia correction after the unshifted one.
const MAX_SHIFTS: usize = 12;
/// First shift, relative to `1 + max |H_ij|`, when no earlier QP needed one.
const FIRST_SHIFT: f64 = 1e-4;
/// Growth of the shift between attempts.
const SHIFT_GROWTH: f64 = 8.0;

/// Pivot floor of the input block's Cholesky factor (its eigenvalues are `>= eps`).
const PIVOT_TOL: f64 = 1e-14;

/// Buffers and results of the convexification, allocated with the solver.
#[derive(Debug, Clone)]
pub(crate) struct Convexification {
    /// Whether the latest QP was convexified (the corrections below are then in force).
    pub(crate) active: bool,
    /// Stages whose reduced input block had to be projected in the latest QP.
    pub(crate) regularized_stages: usize,
    /// The inertia correction `delta` of the latest QP, and of the last one that needed
    /// a non-zero shift (where the next search starts).
    pub(crate) inertia_shift: f64,
    last_shift: f64,
    /// The blocks and gradients the corrections start from ((N + 1) x NV x NV and
    /// (N + 1) x NV), and the gradient shift of the active rows' terms.
    saved_blocks: Vec<f64>,
    saved_grad: Vec<f64>,
    saved_shift: Vec<f64>,
    /// `Delta_k` moved out of stage k's state block (N + 1 blocks of NX x NX, row-major;
    /// block 0 unused).
    delta: Vec<f64>,
    /// The gradient shift of stage k: `G_k' Delta_{k+1} b_k` and the active rows' terms
    /// ((N + 1) x NV; the terminal stage uses its first NX entries).
    grad_shift: Vec<f64>,
    /// Stage block (NV x NV), `Delta G` (NX x NV), input block and its factor (NU x NU),
    /// `L^-1 S` (NU x NX, column by column), `Delta b` (NX).
    block: Vec<f64>,
    dg: Vec<f64>,
    r: Vec<f64>,
    y: Vec<f64>,
    db: Vec<f64>,
    eig: EigenWorkspace,
}

impl Convexification {
    pub(crate) fn new(n: usize, nx: usize, nu: usize) -> Self {
        let nv = nx + nu;
        Self {
            active: false,
            regularized_stages: 0,
            inertia_shift: 0.0,
            last_shift: 0.0,
            saved_blocks: vec![0.0; (n + 1) * nv * nv],
            saved_grad: vec![0.0; (n + 1) * nv],
            saved_shift: vec![0.0; (n + 1) * nv],
            delta: vec![0.0; (n + 1) * nx * nx],
            grad_shift: vec![0.0; (n + 1) * nv],
            block: vec![0.0; nv * nv],
            dg: vec![0.0; nx * nv],
            r: vec![0.0; nu * nu],
            y: vec![0.0; nu * nx],
            db: vec![0.0; nx],
            eig: EigenWorkspace::new(nv),
        }
    }

    /// The shift of stage k's gradient (zero when not active).
    pub(crate) fn grad_shift(&self, k: usize, nv: usize) -> &[f64] {
        &self.grad_shift[k * nv..(k + 1) * nv]
    }

    /// `Delta_k` (NX x NX, row-major).
    pub(crate) fn delta(&self, k: usize, nx: usize) -> &[f64] {
        &self.delta[k * nx * nx..(k + 1) * nx * nx]
    }
}

impl<M: OcpModel, D: DiscreteDynamics<M>, Q: QpSolver> SqpRti<M, D, Q> {
    /// Makes every stage block of the QP positive definite without changing its solution
    /// where it is locally convex (module docs). Allocates nothing.
    pub(super) fn convexify(&mut self) {
        let (n, nx, nu) = (self.mem.n, M::NX, M::NU);
        let nv = nx + nu;
        let eps = self.settings.min_eigenvalue;
        let cv = &mut self.convex;
        cv.active = false;
        cv.regularized_stages = 0;
        cv.inertia_shift = 0.0;
        let mut scale: f64 = 0.0;
        let mut definite = true;
        for k in 0..=n {
            let (m, mu) = if k < n { (nv, nu) } else { (nx, 0) };
            let block = &mut cv.block[..m * m];
            read_block(&self.qp, k, nx, mu, block);
            scale = block.iter().fold(scale, |a, v| a.max(v.abs()));
            definite &= project_min_eigenvalue(block, m, eps, &mut cv.eig) >= eps;
        }
        if definite {
            return;
        }
        cv.active = true;
        cv.grad_shift.fill(0.0);
        self.augment_active_rows();
        // Every block is written densely: the next Gauss-Newton pass must clear it first.
        self.ws.qp_blocks_dense.fill(true);
        self.save_blocks();
        // Inertia correction (as IPOPT's): the smallest shift `delta I` of the Hessian
        // found in a geometric sequence under which the backward pass needs no
        // projection; the last attempt projects where it must.
        let mut delta = 0.0;
        for attempt in 0..=MAX_SHIFTS {
            let last = attempt == MAX_SHIFTS;
            self.restore_blocks(delta);
            if self.backward_pass(last) {
                break;
            }
            let cv = &mut self.convex;
            delta = if delta == 0.0 {
                if cv.last_shift > 0.0 {
                    cv.last_shift / 3.0
                } else {
                    FIRST_SHIFT * (1.0 + scale)
                }
            } else {
                delta * SHIFT_GROWTH
            };
        }
        self.convex.inertia_shift = delta;
        self.convex.last_shift = delta;
    }

    /// Stores the QP's blocks and gradients (after the active rows' terms), for
    /// [`Self::restore_blocks`].
    // Index loops: one index over the x and u parts of a stage vector.
    #[allow(clippy::needless_range_loop)]
    fn save_blocks(&mut self) {
        let (n, nx) = (self.mem.n, M::NX);
        let nv = nx + M::NU;
        let cv = &mut self.convex;
        for k in 0..=n {
            let nu = self.qp.dims.nu_at(k);
            let m = nx + nu;
            read_block(
                &self.qp,
                k,
                nx,
                nu,
                &mut cv.saved_blocks[k * nv * nv..k * nv * nv + m * m],
            );
            let g = &mut cv.saved_grad[k * nv..(k + 1) * nv];
            for i in 0..nx {
                g[i] = self.qp.q_grad[k][i];
            }
            for i in 0..nu {
                g[nx + i] = self.qp.r_grad[k][i];
            }
        }
        cv.saved_shift.copy_from_slice(&cv.grad_shift);
    }

    /// The saved blocks plus `delta I`, and the saved gradients, back into the QP.
    #[allow(clippy::needless_range_loop)]
    fn restore_blocks(&mut self, delta: f64) {
        let (n, nx) = (self.mem.n, M::NX);
        let nv = nx + M::NU;
        let cv = &mut self.convex;
        for k in 0..=n {
            let nu = self.qp.dims.nu_at(k);
            let m = nx + nu;
            let block = &mut cv.block[..m * m];
            block.copy_from_slice(&cv.saved_blocks[k * nv * nv..k * nv * nv + m * m]);
            for i in 0..m {
                block[i * m + i] += delta;
            }
            write_block(&mut self.qp, k, nx, nu, block);
            let g = &cv.saved_grad[k * nv..(k + 1) * nv];
            for i in 0..nx {
                self.qp.q_grad[k][i] = g[i];
            }
            for i in 0..nu {
                self.qp.r_grad[k][i] = g[nx + i];
            }
        }
        cv.grad_shift.copy_from_slice(&cv.saved_shift);
    }

    /// The backward pass of the module docs over the QP's blocks. Returns whether every
    /// reduced input block was positive definite; if not, with `project` the stages where
    /// one was not are projected and the pass completes, without it the pass stops there
    /// (leaving the QP to be restored).
    // Index loops: row-major blocks and column-major QP matrices side by side.
    #[allow(clippy::needless_range_loop)]
    fn backward_pass(&mut self, project: bool) -> bool {
        let (n, nx, nu) = (self.mem.n, M::NX, M::NU);
        let nv = nx + nu;
        let eps = self.settings.min_eigenvalue;
        let cv = &mut self.convex;
        cv.regularized_stages = 0;
        // Terminal stage: keep eps I, move the rest.
        {
            let q = &mut self.qp.q_hess[n];
            let d = &mut cv.delta[n * nx * nx..(n + 1) * nx * nx];
            for i in 0..nx {
                for j in 0..nx {
                    let keep = if i == j { eps } else { 0.0 };
                    d[i * nx + j] = q[(i, j)] - keep;
                    q[(i, j)] = keep;
                }
            }
        }
        for k in (0..n).rev() {
            let block = &mut cv.block[..nv * nv];
            read_block(&self.qp, k, nx, nu, block);
            let (a, b) = (&self.qp.a[k], &self.qp.b[k]);
            let g = |i: usize, j: usize| if j < nx { a[(i, j)] } else { b[(i, j - nx)] };
            // block += G' Delta G; gradient += G' Delta b.
            let (done, rest) = cv.delta.split_at_mut((k + 1) * nx * nx);
            let delta = &rest[..nx * nx];
            for i in 0..nx {
                for j in 0..nv {
                    cv.dg[i * nv + j] = (0..nx).map(|l| delta[i * nx + l] * g(l, j)).sum();
                }
                cv.db[i] = (0..nx)
                    .map(|l| delta[i * nx + l] * self.qp.b_offset[k][l])
                    .sum();
            }
            for r in 0..nv {
                for c in 0..nv {
                    let v: f64 = (0..nx).map(|l| g(l, r) * cv.dg[l * nv + c]).sum();
                    block[r * nv + c] += v;
                }
                let s: f64 = (0..nx).map(|l| g(l, r) * cv.db[l]).sum();
                cv.grad_shift[k * nv + r] += s;
                if r < nx {
                    self.qp.q_grad[k][r] += s;
                } else {
                    self.qp.r_grad[k][r - nx] += s;
                }
            }
            // The reduced input block R + B' Delta B, and its Cholesky factor.
            let r = &mut cv.r[..nu * nu];
            for i in 0..nu {
                for j in 0..nu {
                    r[i * nu + j] = block[(nx + i) * nv + nx + j];
                }
            }
            let d = &mut done[k * nx * nx..(k + 1) * nx * nx];
            let convex = project_min_eigenvalue(r, nu, eps, &mut cv.eig) >= eps
                && cholesky_lower(r, nu, nu, PIVOT_TOL).is_ok();
            if !convex {
                if !project {
                    return false;
                }
                // The problem is not locally convex here: project this stage's block
                // (with what later stages moved into it) and move nothing further.
                cv.regularized_stages += 1;
                project_min_eigenvalue(block, nv, eps, &mut cv.eig);
                d.fill(0.0);
            } else {
                // Y = L^-1 S, column j of S being the inputs' coupling with state j.
                for j in 0..nx {
                    let y = &mut cv.y[j * nu..(j + 1) * nu];
                    for i in 0..nu {
                        y[i] = block[(nx + i) * nv + j];
                    }
                    trsv_lower(r, nu, nu, y);
                }
                // Keep S' R^-1 S + eps I as the state block; Delta_k is the rest.
                for i in 0..nx {
                    for j in 0..nx {
                        let mut keep: f64 =
                            (0..nu).map(|l| cv.y[i * nu + l] * cv.y[j * nu + l]).sum();
                        if i == j {
                            keep += eps;
                        }
                        d[i * nx + j] = block[i * nv + j] - keep;
                        block[i * nv + j] = keep;
                    }
                }
            }
            write_block(&mut self.qp, k, nx, nu, block);
        }
        cv.regularized_stages == 0
    }
}

impl<M: OcpModel, D: DiscreteDynamics<M>, Q: QpSolver> SqpRti<M, D, Q> {
    /// Adds `rho / 2 (j' d)^2` to the QP's Hessian for every hard row that the NLP
    /// multipliers say is active (`j` the row's gradient, `d` the step, `rho` above the
    /// stage block's curvature over `|j|^2`). A Lagrangian that is convex only on the
    /// tangent space of its active rows (the second-order condition of a minimum) then
    /// becomes convex outright (Debreu's lemma) and passes the stage-wise convexification
    /// without a shift. The gradient is not touched, so a zero step stays a zero step and
    /// no point becomes stationary that was not; on an active row the step's `j' d` is the
    /// row's linearisation error, second order in the previous step, so the term changes
    /// the Newton step only at second order and quadratic convergence remains. Allocates
    /// nothing.
    // Index loops: row-major scratch and column-major QP matrices side by side.
    #[allow(clippy::needless_range_loop)]
    fn augment_active_rows(&mut self) {
        let (n, nx) = (self.mem.n, M::NX);
        let (qp, m, cv) = (&mut self.qp, &self.multipliers, &mut self.convex);
        let largest = m
            .lam_lower
            .iter()
            .chain(&m.lam_upper)
            .flat_map(|v| v.iter())
            .fold(0.0_f64, |a, v| a.max(v.abs()));
        let threshold = ACTIVE_MULTIPLIER * (1.0 + largest);
        for k in 0..=n {
            let nu = qp.dims.nu_at(k);
            let nv = nx + nu;
            let ng = qp.dims.ng[k];
            let block = &mut cv.block[..nv * nv];
            read_block(qp, k, nx, nu, block);
            let scale = 1.0 + block.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
            let mut changed = false;
            for row in 0..nu + nx + ng {
                let (ll, lu) = (m.lam_lower[k][row], m.lam_upper[k][row]);
                if ll.max(lu) <= threshold {
                    continue;
                }
                if qp.dims.soft_idx[k].contains(&row) {
                    continue;
                }
                // The row's gradient in (x, u) order.
                let j = &mut cv.dg[..nv];
                j.fill(0.0);
                if row < nu {
                    j[nx + row] = 1.0;
                } else if row < nu + nx {
                    j[row - nu] = 1.0;
                } else {
                    let g = row - nu - nx;
                    for i in 0..nx {
                        j[i] = qp.c[k][(g, i)];
                    }
                    for i in 0..nu {
                        j[nx + i] = qp.d[k][(g, i)];
                    }
                }
                let norm2: f64 = j.iter().map(|v| v * v).sum();
                if norm2 <= f64::EPSILON {
                    continue;
                }
                let rho = nv as f64 * scale / norm2;
                for r in 0..nv {
                    for col in 0..nv {
                        block[r * nv + col] += rho * j[r] * j[col];
                    }
                }
                changed = true;
            }
            if changed {
                write_block(qp, k, nx, nu, block);
            }
        }
    }
}

/// `[Q S'; S R]` of stage `k` into `block` (row-major, (nx + nu)^2).
pub(super) fn read_block(qp: &OcpQp, k: usize, nx: usize, nu: usize, block: &mut [f64]) {
    let nv = nx + nu;
    for i in 0..nx {
        for j in 0..nx {
            block[i * nv + j] = qp.q_hess[k][(i, j)];
        }
    }
    for a in 0..nu {
        for j in 0..nx {
            let s = qp.s_cross[k][(a, j)];
            block[(nx + a) * nv + j] = s;
            block[j * nv + nx + a] = s;
        }
        for b in 0..nu {
            block[(nx + a) * nv + nx + b] = qp.r_hess[k][(a, b)];
        }
    }
}

/// The inverse of [`read_block`].
pub(super) fn write_block(qp: &mut OcpQp, k: usize, nx: usize, nu: usize, block: &[f64]) {
    let nv = nx + nu;
    for i in 0..nx {
        for j in 0..nx {
            qp.q_hess[k][(i, j)] = block[i * nv + j];
        }
    }
    for a in 0..nu {
        for j in 0..nx {
            qp.s_cross[k][(a, j)] = block[(nx + a) * nv + j];
        }
        for b in 0..nu {
            qp.r_hess[k][(a, b)] = block[(nx + a) * nv + nx + b];
        }
    }
}

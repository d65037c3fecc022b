//! Memory of the Riccati interior-point solver: every buffer, sized once at construction.
//!
//! Per stage `k` the variables are `v_k = [u_k; x_k]` (HPIPM's order; `x_0` is data and its
//! direction is zero), the dynamics multiplier `pi_k`, and for every constraint row
//! `i` (input bounds, state bounds, general rows) and side (lower, upper) a slack `t >= 0`
//! and a multiplier `lam >= 0`; soft rows add `sig >= 0` (the QP's `sl`/`su`) with a
//! multiplier `nu >= 0`. All matrices are flat column-major buffers.

// Index loops mirror the stage/row notation.
#![allow(clippy::needless_range_loop)]

use super::dense::{self, Isa};
use super::dynamics::StageDynamics;
use crate::qp::{OcpQp, QpDims};

/// Sentinel of `soft_of_row` for a hard row.
pub(crate) const HARD: usize = usize::MAX;

/// Iterate, direction and Newton-system quantities of one side (lower or upper) of the
/// constraint rows of a stage, and of the soft slacks on that side.
#[derive(Debug, Clone)]
pub(crate) struct SideWs {
    /// Whether the side is a constraint (finite bound, not a state bound of stage 0).
    pub(crate) active: Vec<bool>,
    /// `active` as 1.0 / 0.0, for branch-free loops. An inactive side holds `t = 1`,
    /// `lam = 0` and zero `dt`, `dlam`, `r_c`, `r_m` throughout a solve.
    pub(crate) mask: Vec<f64>,
    /// Bound value of the side (`lb` or `ub`).
    pub(crate) bound: Vec<f64>,
    /// `bound` on active sides, 0 on inactive ones (finite everywhere, for masked loops).
    pub(crate) bound_m: Vec<f64>,
    pub(crate) t: Vec<f64>,
    /// `1 / t`, set with the barrier weights once per iteration (`t` is fixed within one),
    /// so the right-hand sides and directions multiply instead of dividing.
    pub(crate) t_inv: Vec<f64>,
    pub(crate) lam: Vec<f64>,
    pub(crate) dt: Vec<f64>,
    pub(crate) dlam: Vec<f64>,
    /// Primal inequality residual `c(v) + sig - t` (`c = g - lb` or `ub - g`).
    pub(crate) r_c: Vec<f64>,
    /// Complementarity residual `lam t - target`.
    pub(crate) r_m: Vec<f64>,
    /// Condensed barrier weight added to the Hessian along the row.
    pub(crate) d_eff: Vec<f64>,
    /// Condensed right-hand-side term of the row (`gamma` in the module docs).
    pub(crate) gam: Vec<f64>,
    /// Soft slack `sig` per soft row (ns).
    pub(crate) sig: Vec<f64>,
    pub(crate) nu: Vec<f64>,
    pub(crate) dsig: Vec<f64>,
    pub(crate) dnu: Vec<f64>,
    /// Slack stationarity residual `Z2 sig + z - lam - nu`.
    pub(crate) r_s: Vec<f64>,
    /// Complementarity residual `nu sig - target`.
    pub(crate) r_mn: Vec<f64>,
    /// `w = Z2 + lam/t + nu/sig` of the eliminated slack.
    pub(crate) w: Vec<f64>,
    /// Right-hand side of the eliminated slack.
    pub(crate) rho: Vec<f64>,
}

impl SideWs {
    fn new(nc: usize, ns: usize) -> Self {
        let z = |n: usize| vec![0.0; n];
        Self {
            active: vec![false; nc],
            mask: z(nc),
            bound_m: z(nc),
            bound: z(nc),
            t: z(nc),
            t_inv: z(nc),
            lam: z(nc),
            dt: z(nc),
            dlam: z(nc),
            r_c: z(nc),
            r_m: z(nc),
            d_eff: z(nc),
            gam: z(nc),
            sig: z(ns),
            nu: z(ns),
            dsig: z(ns),
            dnu: z(ns),
            r_s: z(ns),
            r_mn: z(ns),
            w: z(ns),
            rho: z(ns),
        }
    }
}

/// Everything one stage needs.
#[derive(Debug, Clone)]
pub(crate) struct StageWs {
    pub(crate) nu: usize,
    pub(crate) nx: usize,
    pub(crate) nv: usize,
    pub(crate) ng: usize,
    pub(crate) nc: usize,
    /// Lower triangle of the stage Hessian `[R S; S' Q]` in `[u; x]` order (nv x nv).
    pub(crate) rsq: Vec<f64>,
    /// Profile of `rsq`: the last row with a nonzero in each column (set by `load`), so
    /// products with a diagonal or block-diagonal Hessian (the tray's) cost `O(nnz)`.
    pub(crate) rsq_last: Vec<usize>,
    /// Stage gradient `[r; q]` (nv).
    pub(crate) grad: Vec<f64>,
    /// `[B A]` by column class (only `k < N`).
    pub(crate) ba: StageDynamics,
    /// `b_k` (nx, only `k < N`).
    pub(crate) b_off: Vec<f64>,
    /// General rows `[D C]`, row-major (ng x nv).
    pub(crate) dc: Vec<f64>,
    /// Soft index of each row or [`HARD`] (nc).
    pub(crate) soft_of_row: Vec<usize>,
    /// Row of each soft index (ns).
    pub(crate) soft_rows: Vec<usize>,
    /// `Z2` and `z` of the soft slacks, lower and upper (ns each).
    pub(crate) zl2: Vec<f64>,
    pub(crate) zl: Vec<f64>,
    pub(crate) zu2: Vec<f64>,
    pub(crate) zu: Vec<f64>,
    /// Riccati factor: `H_bar`, then `L` (uu), `L_xu` (xu) and `P_k` (xx, lower).
    pub(crate) h: Vec<f64>,
    /// `P_k` as a full symmetric matrix (nx x nx).
    pub(crate) p_full: Vec<f64>,
    /// Iterate `v = [u; x]`, `pi`.
    pub(crate) v: Vec<f64>,
    pub(crate) pi: Vec<f64>,
    /// Direction.
    pub(crate) dv: Vec<f64>,
    pub(crate) dpi: Vec<f64>,
    /// Residuals: stationarity (nv), dynamics (nx).
    pub(crate) r_z: Vec<f64>,
    pub(crate) r_pi: Vec<f64>,
    /// Newton gradient `g_tilde`, then `g_bar` after the backward sweep (nv).
    pub(crate) g: Vec<f64>,
    /// Value-function gradient `p_k` (nx).
    pub(crate) p_vec: Vec<f64>,
    /// `P_{k+1} r_pi_k` of the last solve with a new dynamics right-hand side (nx): the
    /// corrector has the predictor's `r_pi` and reuses it.
    pub(crate) p_rpi: Vec<f64>,
    /// Row values `g_i(v)` and their directions (nc).
    pub(crate) row: Vec<f64>,
    pub(crate) drow: Vec<f64>,
    pub(crate) lo: SideWs,
    pub(crate) up: SideWs,
    /// Saved direction and right-hand side during iterative refinement.
    pub(crate) saved: Saved,
}

/// Copies of a stage's direction and Newton right-hand side, for iterative refinement.
#[derive(Debug, Clone)]
pub(crate) struct Saved {
    pub(crate) dv: Vec<f64>,
    pub(crate) dpi: Vec<f64>,
    pub(crate) r_z: Vec<f64>,
    pub(crate) r_pi: Vec<f64>,
    /// Per side (lower, upper): `dt, dlam, r_c, r_m` (nc each), `dsig, dnu, r_s, r_mn` (ns each).
    pub(crate) rows: [[Vec<f64>; 4]; 2],
    pub(crate) soft: [[Vec<f64>; 4]; 2],
}

impl Saved {
    fn new(nv: usize, nx: usize, nc: usize, ns: usize) -> Self {
        let z = |n: usize| vec![0.0; n];
        let four = |n: usize| [z(n), z(n), z(n), z(n)];
        Self {
            dv: z(nv),
            dpi: z(nx),
            r_z: z(nv),
            r_pi: z(nx),
            rows: [four(nc), four(nc)],
            soft: [four(ns), four(ns)],
        }
    }
}

impl StageWs {
    fn new(dims: &QpDims, k: usize) -> Self {
        let (nx, nu) = (dims.nx, dims.nu_at(k));
        let nv = nx + nu;
        let ng = dims.ng[k];
        let nc = dims.rows_at(k);
        let ns = dims.soft_idx[k].len();
        let mut soft_of_row = vec![HARD; nc];
        for (j, &i) in dims.soft_idx[k].iter().enumerate() {
            soft_of_row[i] = j;
        }
        let z = |n: usize| vec![0.0; n];
        let has_dyn = k < dims.n;
        Self {
            nu,
            nx,
            nv,
            ng,
            nc,
            rsq: z(nv * nv),
            rsq_last: (0..nv).collect(),
            grad: z(nv),
            ba: StageDynamics::new(if has_dyn { nx } else { 0 }, if has_dyn { nv } else { 0 }),
            b_off: z(if has_dyn { nx } else { 0 }),
            dc: z(ng * nv),
            soft_of_row,
            soft_rows: dims.soft_idx[k].clone(),
            zl2: z(ns),
            zl: z(ns),
            zu2: z(ns),
            zu: z(ns),
            h: z(nv * nv),
            p_full: z(nx * nx),
            v: z(nv),
            pi: z(nx),
            dv: z(nv),
            dpi: z(nx),
            r_z: z(nv),
            r_pi: z(nx),
            g: z(nv),
            p_vec: z(nx),
            p_rpi: z(nx),
            row: z(nc),
            drow: z(nc),
            lo: SideWs::new(nc, ns),
            up: SideWs::new(nc, ns),
            saved: Saved::new(nv, nx, nc, ns),
        }
    }

    /// Number of soft rows.
    pub(crate) fn ns(&self) -> usize {
        self.soft_rows.len()
    }

    /// Copies stage `k` of `qp` into the stage buffers (once per solve).
    pub(crate) fn load(&mut self, qp: &OcpQp, k: usize) {
        let (nx, nu, nv) = (self.nx, self.nu, self.nv);
        let n = qp.dims.n;
        // Hessian lower triangle in [u; x] order.
        for j in 0..nu {
            for i in j..nu {
                self.rsq[j * nv + i] = 0.5 * (qp.r_hess[k][(i, j)] + qp.r_hess[k][(j, i)]);
            }
            for i in 0..nx {
                self.rsq[j * nv + nu + i] = qp.s_cross[k][(j, i)];
            }
            self.grad[j] = qp.r_grad[k][j];
        }
        let q = qp.q_hess[k].as_slice(); // column-major nx x nx
        for j in 0..nx {
            let col = &mut self.rsq[(nu + j) * nv + nu + j..(nu + j + 1) * nv];
            for (m, c) in col.iter_mut().enumerate() {
                let i = j + m;
                *c = 0.5 * (q[j * nx + i] + q[i * nx + j]);
            }
        }
        self.grad[nu..].copy_from_slice(qp.q_grad[k].as_slice());
        if k < n {
            self.ba.fill_from(&qp.b[k], &qp.a[k]);
            self.b_off.copy_from_slice(qp.b_offset[k].as_slice());
        }
        for r in 0..self.ng {
            for j in 0..nu {
                self.dc[r * nv + j] = qp.d[k][(r, j)];
            }
            for j in 0..nx {
                self.dc[r * nv + nu + j] = qp.c[k][(r, j)];
            }
        }
        for i in 0..self.nc {
            let (lb, ub) = qp.row_bounds(k, i);
            let fixed_state = k == 0 && i >= nu && i < nu + nx;
            self.lo.active[i] = lb.is_finite() && !fixed_state;
            self.up.active[i] = ub.is_finite() && !fixed_state;
            self.lo.mask[i] = f64::from(u8::from(self.lo.active[i]));
            self.up.mask[i] = f64::from(u8::from(self.up.active[i]));
            self.lo.bound[i] = lb;
            self.up.bound[i] = ub;
            self.lo.bound_m[i] = if self.lo.active[i] { lb } else { 0.0 };
            self.up.bound_m[i] = if self.up.active[i] { ub } else { 0.0 };
        }
        for j in 0..self.ns() {
            self.zl2[j] = qp.zl2[k][j];
            self.zl[j] = qp.zl[k][j];
            self.zu2[j] = qp.zu2[k][j];
            self.zu[j] = qp.zu[k][j];
        }
        if k == 0 {
            self.v[nu..].copy_from_slice(qp.x0.as_slice());
        }
        for j in 0..nv {
            let col = &self.rsq[j * nv + j..(j + 1) * nv];
            self.rsq_last[j] = j + col.iter().rposition(|&e| e != 0.0).unwrap_or(0);
        }
    }
}

/// All memory of the solver.
#[derive(Debug, Clone)]
pub(crate) struct Workspace {
    /// Kernel variant of the dense products (detected once at construction).
    pub(crate) isa: Isa,
    pub(crate) stages: Vec<StageWs>,
    /// `W = P_{k+1} [B A]_dense` (nx x (nu + nx) capacity).
    pub(crate) w: Vec<f64>,
    /// Scratch vector (nx).
    pub(crate) tmp: Vec<f64>,
    /// `[B A]_dense' W` of the stage being factorised (nv x nv capacity).
    pub(crate) hdd: Vec<f64>,
    /// `L_xu'` of the stage being factorised (nu x nx).
    pub(crate) lxu_t: Vec<f64>,
    /// General rows with a nonzero weight, packed as columns (nv x ng capacity).
    pub(crate) gen_a: Vec<f64>,
    /// The same rows scaled by their weights (ng x nv capacity).
    pub(crate) gen_b: Vec<f64>,
    /// Number of complementarity pairs (active sides plus soft slacks).
    pub(crate) n_pairs: usize,
}

impl Workspace {
    pub(crate) fn new(dims: &QpDims) -> Self {
        let nx = dims.nx;
        let nv = nx + dims.nu;
        Self {
            isa: dense::isa(),
            stages: (0..=dims.n).map(|k| StageWs::new(dims, k)).collect(),
            w: vec![0.0; nx * nv],
            tmp: vec![0.0; nx],
            hdd: vec![0.0; nv * nv],
            lxu_t: vec![0.0; nx * dims.nu],
            gen_a: vec![0.0; dims.ng.iter().copied().max().unwrap_or(0) * nv],
            gen_b: vec![0.0; dims.ng.iter().copied().max().unwrap_or(0) * nv],
            n_pairs: 0,
        }
    }

    /// Loads `qp` into all stages and counts the complementarity pairs.
    pub(crate) fn load(&mut self, qp: &OcpQp) {
        let mut pairs = 0;
        for (k, st) in self.stages.iter_mut().enumerate() {
            st.load(qp, k);
            pairs += st.lo.active.iter().filter(|a| **a).count();
            pairs += st.up.active.iter().filter(|a| **a).count();
            pairs += 2 * st.ns();
        }
        // x_0 enters the general rows of stage 0 through the fixed x-part of v_0.
        self.n_pairs = pairs;
    }
}

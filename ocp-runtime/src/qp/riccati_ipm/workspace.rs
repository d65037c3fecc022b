//! Memory of the Riccati interior-point solver: every buffer, sized once at construction.
//!
//! Per stage `k` the variables are `v_k = [u_k; x_k]` (HPIPM's order; `x_0` is data and its
//! direction is zero), the dynamics multiplier `pi_k`, and for every constraint row
//! `i` (input bounds, state bounds, general rows) and side (lower, upper) a slack `t >= 0`
//! and a multiplier `lam >= 0`; soft rows add `sig >= 0` (the QP's `sl`/`su`) with a
//! multiplier `nu >= 0`. All matrices are flat column-major buffers.

// Index loops mirror the stage/row notation.
#![allow(clippy::needless_range_loop)]

use super::dynamics::StageDynamics;
use crate::linalg::bitwise_equal;
use crate::linalg::dense::{self, Isa};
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
    /// Working set of the active-set phase, per row (`active_set`).
    pub(crate) set: Vec<RowSet>,
}

/// Where the active-set phase holds a row's side: off its bound, pinned to it, or (soft
/// rows) past it with the slack's penalty on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum RowSet {
    /// The bound is not in the working set.
    Free,
    /// The row is held at its bound (an equality, by an augmented-Lagrangian penalty).
    Pinned,
    /// A soft row past its bound: the slack `sig = -c` carries its L1 and L2 penalty.
    Penalised,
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
            set: vec![RowSet::Free; nc],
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

    /// Copies stage `k` of `qp` into the stage buffers (once per solve). `prev` is stage
    /// `k - 1`'s (already loaded) dynamics: when `[B_k A_k]` equals `[B_{k-1} A_{k-1}]`
    /// bit for bit (an SQP with parameters held over the horizon), its classification is
    /// copied instead of recomputed.
    pub(crate) fn load(&mut self, qp: &OcpQp, k: usize, prev: Option<&StageDynamics>, band: f64) {
        let (nx, nu, nv) = (self.nx, self.nu, self.nv);
        let n = qp.dims.n;
        self.load_hessian(qp, k);
        if nu > 0 {
            self.grad[..nu].copy_from_slice(qp.r_grad[k].as_slice());
        }
        self.grad[nu..].copy_from_slice(qp.q_grad[k].as_slice());
        if k < n {
            let same = k > 0
                && bitwise_equal(qp.a[k].as_slice(), qp.a[k - 1].as_slice())
                && bitwise_equal(qp.b[k].as_slice(), qp.b[k - 1].as_slice());
            match prev {
                Some(p) if same => self.ba.copy_structure_from(p),
                _ => self.ba.fill_from(&qp.b[k], &qp.a[k]),
            }
            self.b_off.copy_from_slice(qp.b_offset[k].as_slice());
        }
        if self.ng > 0 {
            // Column-major C (ng x nx) and D (ng x nu) into the row-major [D C].
            let (c, d) = (qp.c[k].as_slice(), qp.d[k].as_slice());
            for (r, row) in self.dc.chunks_exact_mut(nv).enumerate() {
                for j in 0..nu {
                    row[j] = d[j * self.ng + r];
                }
                for j in 0..nx {
                    row[nu + j] = c[j * self.ng + r];
                }
            }
        }
        // Rows in HPIPM's order: input bounds, state bounds (not at stage 0: x_0 is
        // fixed), general rows.
        let nb = if k == 0 { nu } else { nu + nx };
        let (lbu, ubu): (&[f64], &[f64]) = if k < n {
            (qp.lbu[k].as_slice(), qp.ubu[k].as_slice())
        } else {
            (&[], &[]) // no inputs at stage N
        };
        let bounds = lbu
            .iter()
            .chain(qp.lbx[k].iter())
            .chain(qp.lg[k].iter())
            .zip(ubu.iter().chain(qp.ubx[k].iter()).chain(qp.ug[k].iter()));
        for (i, (&lb, &ub)) in bounds.enumerate() {
            let fixed_state = i >= nb && i < nu + nx;
            let lo = lb.is_finite() && !fixed_state;
            let up = ub.is_finite() && !fixed_state;
            // Equal (or all but equal) bounds as a band of +-`band` about their middle: see
            // `Workspace::load`.
            let (lb, ub) = if lo && up && ub - lb < 2.0 * band {
                let mid = 0.5 * (lb + ub);
                (mid - band, mid + band)
            } else {
                (lb, ub)
            };
            self.lo.active[i] = lo;
            self.up.active[i] = up;
            self.lo.mask[i] = f64::from(u8::from(lo));
            self.up.mask[i] = f64::from(u8::from(up));
            self.lo.bound[i] = lb;
            self.up.bound[i] = ub;
            self.lo.bound_m[i] = if lo { lb } else { 0.0 };
            self.up.bound_m[i] = if up { ub } else { 0.0 };
        }
        let ns = self.ns();
        self.zl2.copy_from_slice(&qp.zl2[k].as_slice()[..ns]);
        self.zl.copy_from_slice(&qp.zl[k].as_slice()[..ns]);
        self.zu2.copy_from_slice(&qp.zu2[k].as_slice()[..ns]);
        self.zu.copy_from_slice(&qp.zu[k].as_slice()[..ns]);
        if k == 0 {
            self.v[nu..].copy_from_slice(qp.x0.as_slice());
        }
    }

    /// Lower triangle of the symmetrised stage Hessian `[R S; S' Q]` (`[u; x]` order)
    /// into `rsq`, and its profile `rsq_last`.
    ///
    /// `Q` is symmetrised as `(Q + Q') / 2` over 2 x 2 tiles: both tiles are read as
    /// contiguous column pairs (the transposed one without strided reads), which the
    /// compiler turns into packed loads and shuffles.
    fn load_hessian(&mut self, qp: &OcpQp, k: usize) {
        let (nx, nu, nv) = (self.nx, self.nu, self.nv);
        // R (column-major nu x nu) and S (column-major nu x nx); no inputs at stage N.
        let (r, s): (&[f64], &[f64]) = if nu > 0 {
            (qp.r_hess[k].as_slice(), qp.s_cross[k].as_slice())
        } else {
            (&[], &[])
        };
        for j in 0..nu {
            let col = &mut self.rsq[j * nv..(j + 1) * nv];
            for i in j..nu {
                col[i] = 0.5 * (r[j * nu + i] + r[i * nu + j]);
            }
            for (c, &v) in col[nu..].iter_mut().zip(s[j..].iter().step_by(nu)) {
                *c = v; // S[j, i], row j of the column-major S
            }
        }
        let q = qp.q_hess[k].as_slice(); // column-major nx x nx
        let at = |j: usize| (nu + j) * nv + nu; // start of Q's column j in rsq
        let mut j = 0;
        while j + 1 < nx {
            // Columns j, j + 1: the 2 x 2 diagonal tile, then the tiles below it.
            let (c0, c1) = (&q[j * nx..(j + 1) * nx], &q[(j + 1) * nx..(j + 2) * nx]);
            let (left, right) = self.rsq.split_at_mut(at(j + 1));
            let (d0, d1) = (&mut left[at(j) + j..at(j) + nx], &mut right[j..nx]);
            d0[0] = 0.5 * (c0[j] + c0[j]);
            d0[1] = 0.5 * (c0[j + 1] + c1[j]);
            d1[1] = 0.5 * (c1[j + 1] + c1[j + 1]);
            // Rows i, i + 1 (from j + 2): Q[i.., j..] from columns j, j + 1 and
            // Q[j.., i..] from columns i, i + 1 (`t`), all contiguous pairs.
            let (d0, d1) = (&mut d0[2..], &mut d1[2..]);
            let (a0, a1) = (&c0[j + 2..], &c1[j + 2..]);
            let t = &q[(j + 2) * nx..];
            let pairs = d0
                .chunks_exact_mut(2)
                .zip(d1.chunks_exact_mut(2))
                .zip(a0.chunks_exact(2).zip(a1.chunks_exact(2)))
                .zip(t.chunks_exact(2 * nx));
            for (((e0, e1), (p0, p1)), cols) in pairs {
                let (t0, t1) = (&cols[j..j + 2], &cols[nx + j..nx + j + 2]);
                e0[0] = 0.5 * (p0[0] + t0[0]);
                e0[1] = 0.5 * (p0[1] + t1[0]);
                e1[0] = 0.5 * (p1[0] + t0[1]);
                e1[1] = 0.5 * (p1[1] + t1[1]);
            }
            if (nx - j) % 2 == 1 {
                let i = nx - 1;
                d0[i - j - 2] = 0.5 * (c0[i] + q[i * nx + j]);
                d1[i - j - 2] = 0.5 * (c1[i] + q[i * nx + j + 1]);
            }
            j += 2;
        }
        if j < nx {
            self.rsq[at(j) + j] = 0.5 * (q[j * nx + j] + q[j * nx + j]);
        }
        // Profile: the last non-zero of each column, found from the end in blocks of 4.
        for j in 0..nv {
            let col = &self.rsq[j * nv + j..(j + 1) * nv];
            self.rsq_last[j] = j + last_nonzero(col).unwrap_or(0);
        }
    }
}

/// Index of the last non-zero of `v`, if any: blocks of 4 tested from the end without
/// branches inside a block.
fn last_nonzero(v: &[f64]) -> Option<usize> {
    let full = v.len() - v.len() % 4;
    if let Some(i) = v[full..].iter().rposition(|&e| e != 0.0) {
        return Some(full + i);
    }
    let b = v[..full]
        .chunks_exact(4)
        .rposition(|c| (c[0] != 0.0) | (c[1] != 0.0) | (c[2] != 0.0) | (c[3] != 0.0))?;
    v[4 * b..4 * b + 4]
        .iter()
        .rposition(|&e| e != 0.0)
        .map(|i| 4 * b + i)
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
        let ng_max = dims.ng.iter().copied().max().unwrap_or(0);
        Self {
            isa: dense::isa(),
            stages: (0..=dims.n).map(|k| StageWs::new(dims, k)).collect(),
            w: vec![0.0; nx * nv],
            tmp: vec![0.0; nx],
            hdd: vec![0.0; nv * nv],
            lxu_t: vec![0.0; nx * dims.nu],
            gen_a: vec![0.0; ng_max * nv],
            gen_b: vec![0.0; ng_max * nv],
            n_pairs: 0,
        }
    }

    /// Loads `qp` into all stages and counts the complementarity pairs. A row whose bounds
    /// are equal (or closer than `2 band`) is loaded as the band `+-band` about their
    /// middle: an equality kept by two barrier terms has no interior, both slacks go to zero
    /// together and their weights `lam / t` grow without bound (on a unicycle with terminal
    /// equalities the factorisation failed at tolerances of 1e-11, and at 1e-9 over 50
    /// stages). IPOPT relaxes its bounds so too (`bound_relax_factor`).
    pub(crate) fn load(&mut self, qp: &OcpQp, band: f64) {
        let mut pairs = 0;
        for k in 0..self.stages.len() {
            let (done, rest) = self.stages.split_at_mut(k);
            let st = &mut rest[0];
            st.load(qp, k, done.last().map(|p| &p.ba), band);
            pairs += st.lo.active.iter().filter(|a| **a).count();
            pairs += st.up.active.iter().filter(|a| **a).count();
            pairs += 2 * st.ns();
        }
        // x_0 enters the general rows of stage 0 through the fixed x-part of v_0.
        self.n_pairs = pairs;
    }
}

#[cfg(test)]
mod tests {
    use super::super::dynamics::Column;
    use super::*;
    use crate::linalg::test_util::lcg;

    /// A QP with non-symmetric Hessians, unit and dense dynamics columns (stage 1 a copy
    /// of stage 0), general rows and mixed finite / infinite bounds.
    fn qp(nx: usize, nu: usize) -> OcpQp {
        let mut dims = QpDims::new(3, nx, nu);
        dims.ng = vec![1, 2, 0, 1];
        let mut qp = OcpQp::new(dims).unwrap();
        let mut seed = 11;
        for k in 0..=3 {
            for e in qp.q_hess[k].iter_mut() {
                *e = if lcg(&mut seed) > 0.3 {
                    lcg(&mut seed)
                } else {
                    0.0
                };
            }
            for e in qp.c[k].iter_mut() {
                *e = lcg(&mut seed);
            }
            for e in qp.q_grad[k].iter_mut() {
                *e = lcg(&mut seed);
            }
            for i in 0..nx {
                qp.lbx[k][i] = if i % 3 == 0 {
                    f64::NEG_INFINITY
                } else {
                    -1.0 - i as f64
                };
                qp.ubx[k][i] = if i % 2 == 0 { 2.0 } else { f64::INFINITY };
            }
        }
        for k in 0..3 {
            for m in [
                &mut qp.r_hess[k],
                &mut qp.s_cross[k],
                &mut qp.d[k],
                &mut qp.b[k],
            ] {
                for e in m.iter_mut() {
                    *e = lcg(&mut seed);
                }
            }
            for i in 0..nx {
                qp.a[k][(i, i)] = 1.0; // unit columns, then dense ones
                if i % 2 == 1 {
                    qp.a[k][((i + 1) % nx, i)] = lcg(&mut seed);
                }
            }
            qp.lbu[k].fill(-0.5);
            if nu > 0 {
                qp.ubu[k][0] = f64::INFINITY;
            }
        }
        qp.a[1] = qp.a[0].clone();
        qp.b[1] = qp.b[0].clone();
        qp
    }

    #[test]
    fn load_symmetrises_classifies_and_flags_bounds() {
        for (nx, nu) in [(5, 2), (6, 3), (1, 1), (4, 0)] {
            let qp = qp(nx, nu);
            let mut ws = Workspace::new(&qp.dims);
            ws.load(&qp, 0.0);
            for (k, st) in ws.stages.iter().enumerate() {
                let (nu, nv) = (st.nu, st.nv);
                // [R S; S' Q] in [u; x] order, symmetrised, lower triangle.
                let h = |i: usize, j: usize| match (i < nu, j < nu) {
                    (true, true) => qp.r_hess[k][(i, j)],
                    (false, false) => qp.q_hess[k][(i - nu, j - nu)],
                    (false, true) => qp.s_cross[k][(j, i - nu)],
                    (true, false) => qp.s_cross[k][(i, j - nu)],
                };
                for j in 0..nv {
                    let mut last = j;
                    for i in j..nv {
                        let want = 0.5 * (h(i, j) + h(j, i));
                        let got = st.rsq[j * nv + i];
                        assert_eq!(
                            got.to_bits(),
                            want.to_bits(),
                            "{nx} {nu} stage {k} ({i}, {j})"
                        );
                        if want != 0.0 {
                            last = i;
                        }
                    }
                    assert_eq!(st.rsq_last[j], last, "{nx} {nu} stage {k} column {j}");
                }
                for r in 0..st.ng {
                    for j in 0..nv {
                        let want = if j < nu {
                            qp.d[k][(r, j)]
                        } else {
                            qp.c[k][(r, j - nu)]
                        };
                        assert_eq!(st.dc[r * nv + j], want);
                    }
                }
                for i in 0..st.nc {
                    let (lb, ub) = qp.row_bounds(k, i);
                    let fixed = k == 0 && i >= nu && i < nu + nx;
                    assert_eq!(
                        st.lo.active[i],
                        lb.is_finite() && !fixed,
                        "stage {k} row {i}"
                    );
                    assert_eq!(
                        st.up.active[i],
                        ub.is_finite() && !fixed,
                        "stage {k} row {i}"
                    );
                    assert_eq!(st.lo.mask[i], f64::from(u8::from(st.lo.active[i])));
                    assert_eq!(st.up.bound_m[i], if st.up.active[i] { ub } else { 0.0 });
                }
            }
            // Stage 1 repeats stage 0's [B A] (copied classification), stage 2 does not:
            // both as a fresh classification would have them.
            for k in 0..3 {
                let st = &ws.stages[k];
                let mut fresh = StageDynamics::new(nx, nx + nu);
                fresh.fill_from(&qp.b[k], &qp.a[k]);
                assert_eq!(st.ba.class, fresh.class, "{nx} {nu} stage {k}");
                assert_eq!(st.ba.unit_row, fresh.unit_row);
                let nd = fresh.nd();
                assert_eq!(st.ba.dense[..nx * nd], fresh.dense[..nx * nd]);
                for i in 0..nx {
                    let row = i * (nx + nu);
                    assert_eq!(st.ba.dense_t[row..row + nd], fresh.dense_t[row..row + nd]);
                }
                assert!(st.ba.class.iter().any(|c| matches!(c, Column::Unit(_))));
            }
        }
    }

    #[test]
    fn last_nonzero_finds_the_last_entry() {
        assert_eq!(last_nonzero(&[]), None);
        assert_eq!(last_nonzero(&[0.0; 9]), None);
        for len in 1..11 {
            for pos in 0..len {
                let mut v = vec![0.0; len];
                v[pos] = -0.5;
                if pos > 0 {
                    v[0] = 1.0;
                }
                assert_eq!(last_nonzero(&v), Some(pos), "len {len} pos {pos}");
            }
        }
    }
}

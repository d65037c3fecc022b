//! Residuals of the interior-point iterate, termination, and the infeasibility test.
//!
//! With the Lagrangian `L = f + sum_k pi_k'(B_k u_k + A_k x_k + b_k - x_{k+1})
//! - lam_l'(g - lb + sig_l - t_l) - lam_u'(ub - g + sig_u - t_u) - nu'sig` (per stage,
//! `g` the constraint rows), the residuals are
//!
//! ```text
//! r_z  = H v + [r; q] + [B A]' pi_k - [0; pi_{k-1}] + sum_i a_i (lam_u,i - lam_l,i)   (stationarity)
//! r_s  = Z2 sig + z - lam - nu                                          (slack stationarity)
//! r_pi = B u + A x + b - x_{k+1}                                        (dynamics)
//! r_c  = c(v) + sig - t,   c = g - lb  or  ub - g                       (inequalities)
//! mu   = mean(lam t, nu sig)                                            (complementarity)
//! ```
//!
//! Termination (HPIPM's absolute tolerances): `|r_z, r_s|_inf <= tol_stationarity`,
//! `|r_pi|_inf <= tol_equality`, `|r_c|_inf <= tol_inequality` and the largest single
//! product `max(lam t, nu sig) <= tol_complementarity` (HPIPM's `res_m` infinity norm;
//! the mean `mu` only drives the centring).
//!
//! Infeasibility (Farkas): the constraint part `phi(v) = L - f - slack costs` of the
//! Lagrangian, evaluated with the current multipliers `y = (pi, lam)`, is affine in the
//! variables; if its gradient vanishes and soft rows carry no multiplier, `phi` is a
//! constant, `phi = phi(0)`, while on any feasible point `phi <= 0`. The QP is declared
//! primal infeasible when `|y|_inf >= infeasibility_lambda` and, relative to `|y|_inf`,
//! the gradient of `phi` and the soft multipliers are below `infeasibility_tol` while
//! `phi(0)` is above it.

// Index loops mirror the notation above.
#![allow(clippy::needless_range_loop)]

use super::workspace::{StageWs, Workspace, HARD};
use crate::linalg::kernels::{axpy, hess_mul_add, row_values};

/// Norms of the residuals of one iterate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ResNorms {
    pub(crate) stationarity: f64,
    pub(crate) equality: f64,
    pub(crate) inequality: f64,
    pub(crate) mu: f64,
    /// Largest single product `lam t` or `nu sig` (HPIPM's `res_m` infinity norm).
    pub(crate) comp_max: f64,
    /// Largest multiplier `|pi, lam, nu|_inf`.
    pub(crate) max_multiplier: f64,
}

impl ResNorms {
    pub(crate) fn is_finite(&self) -> bool {
        self.stationarity.is_finite()
            && self.equality.is_finite()
            && self.inequality.is_finite()
            && self.mu.is_finite()
    }
}

/// Adds `sum_i a_i (lam_u,i - lam_l,i)` over the constraint rows of a stage to `out` (nv);
/// `dc` holds the general rows `[D C]` row-major.
fn add_constraint_gradient(nv: usize, dc: &[f64], lam_l: &[f64], lam_u: &[f64], out: &mut [f64]) {
    for i in 0..lam_l.len() {
        let m = lam_u[i] - lam_l[i];
        if m == 0.0 {
            continue;
        }
        if i < nv {
            out[i] += m;
        } else {
            let r = i - nv;
            let row = &dc[r * nv..(r + 1) * nv];
            axpy(m, row, out);
        }
    }
}

/// Stationarity `r_z` and dynamics `r_pi` of stage `k` of `n`, into the stage's buffers;
/// `prev_pi` is the costate `pi_{k-1}` (none at `k = 0`), `next_v` the next stage's
/// iterate and input count (none at `k = N`). Returns the two infinity norms and the
/// largest `|pi_k|`.
fn stage_stationarity_and_dynamics(
    st: &mut StageWs,
    k: usize,
    n: usize,
    prev_pi: Option<&[f64]>,
    next_v: Option<(&[f64], usize)>,
) -> (f64, f64, f64) {
    let (nu, nx, nv) = (st.nu, st.nx, st.nv);
    let (mut stat, mut eq, mut ymax) = (0.0_f64, 0.0_f64, 0.0_f64);
    st.r_z.fill(0.0);
    hess_mul_add(&st.rsq, nv, &st.rsq_last, &st.v, &mut st.r_z);
    for j in 0..nv {
        st.r_z[j] += st.grad[j];
    }
    if k < n {
        st.ba.gemv_t_add(&st.pi, &mut st.r_z);
        for &p in &st.pi {
            ymax = ymax.max(p.abs());
        }
    }
    if let Some(prev) = prev_pi {
        for i in 0..nx {
            st.r_z[nu + i] -= prev[i];
        }
    }
    add_constraint_gradient(nv, &st.dc, &st.lo.lam, &st.up.lam, &mut st.r_z);
    if k == 0 {
        st.r_z[nu..].fill(0.0);
    }
    for &r in &st.r_z {
        stat = stat.max(r.abs());
    }
    if let Some((v_next, nnu)) = next_v {
        for i in 0..nx {
            st.r_pi[i] = st.b_off[i] - v_next[nnu + i];
        }
        st.ba.gemv_add(&st.v, &mut st.r_pi);
        for &r in &st.r_pi {
            eq = eq.max(r.abs());
        }
    }
    (stat, eq, ymax)
}

/// Only the stationarity `r_z` and dynamics `r_pi` residuals (what a Newton step of the
/// active-set phase needs), into the workspace; the row residuals are left as they are.
pub(crate) fn stationarity_and_dynamics(ws: &mut Workspace) {
    let n = ws.stages.len() - 1;
    for k in 0..=n {
        let (head, tail) = ws.stages.split_at_mut(k);
        let (cur, after) = tail.split_at_mut(1);
        let prev_pi = head.last().map(|p| p.pi.as_slice());
        let next_v = after.first().map(|nx| (nx.v.as_slice(), nx.nu));
        stage_stationarity_and_dynamics(&mut cur[0], k, n, prev_pi, next_v);
    }
}

/// Computes all residuals into the workspace and returns their norms.
pub(crate) fn compute(ws: &mut Workspace) -> ResNorms {
    let n = ws.stages.len() - 1;
    let mut stat = 0.0_f64;
    let mut eq = 0.0_f64;
    let mut ineq = 0.0_f64;
    let mut comp = 0.0;
    let mut comp_max = 0.0_f64;
    let mut ymax = 0.0_f64;
    for k in 0..=n {
        let (head, tail) = ws.stages.split_at_mut(k);
        let (cur, after) = tail.split_at_mut(1);
        let st = &mut cur[0];
        let prev_pi = head.last().map(|p| p.pi.as_slice());
        let next_v = after.first().map(|nx| (nx.v.as_slice(), nx.nu));
        let (s_k, e_k, y_k) = stage_stationarity_and_dynamics(st, k, n, prev_pi, next_v);
        stat = stat.max(s_k);
        eq = eq.max(e_k);
        ymax = ymax.max(y_k);
        // Inequalities and soft slacks.
        row_values(st.nv, &st.dc, &st.v, &mut st.row);
        // Branch-free over all rows (an inactive side has mask 0, bound_m 0, lam 0,
        // t = 1), then the soft slacks.
        for (upper, side) in [(false, &mut st.lo), (true, &mut st.up)] {
            let sign = if upper { -1.0 } else { 1.0 };
            for i in 0..st.nc {
                let c = sign * (st.row[i] - side.bound_m[i]);
                side.r_c[i] = side.mask[i] * (c - side.t[i]);
            }
            for (j, &i) in st.soft_rows.iter().enumerate() {
                side.r_c[i] += side.mask[i] * side.sig[j];
            }
            for i in 0..st.nc {
                ineq = ineq.max(side.r_c[i].abs());
                let m = side.lam[i] * side.t[i];
                comp += m;
                comp_max = comp_max.max(m);
                ymax = ymax.max(side.lam[i]);
            }
        }
        for j in 0..st.ns() {
            let i = st.soft_rows[j];
            for upper in [false, true] {
                let (z2, z1) = if upper {
                    (st.zu2[j], st.zu[j])
                } else {
                    (st.zl2[j], st.zl[j])
                };
                let side = if upper { &mut st.up } else { &mut st.lo };
                let lam = if side.active[i] { side.lam[i] } else { 0.0 };
                side.r_s[j] = z2 * side.sig[j] + z1 - lam - side.nu[j];
                stat = stat.max(side.r_s[j].abs());
                let m = side.nu[j] * side.sig[j];
                comp += m;
                comp_max = comp_max.max(m);
                ymax = ymax.max(side.nu[j]);
            }
        }
    }
    ResNorms {
        stationarity: stat,
        equality: eq,
        inequality: ineq,
        mu: if ws.n_pairs > 0 {
            comp / ws.n_pairs as f64
        } else {
            0.0
        },
        comp_max,
        max_multiplier: ymax,
    }
}

/// The Farkas quantities of the current multipliers (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Farkas {
    /// `|grad phi|_inf`.
    pub(crate) gradient: f64,
    /// Largest multiplier of a soft row.
    pub(crate) soft: f64,
    /// `phi(0)`: positive for a certificate of infeasibility.
    pub(crate) phi0: f64,
    /// `|pi, lam|_inf`.
    pub(crate) scale: f64,
}

impl Farkas {
    /// Whether the multipliers certify primal infeasibility with relative tolerance `tol`.
    pub(crate) fn certifies(&self, tol: f64) -> bool {
        self.scale > 0.0
            && self.gradient <= tol * self.scale
            && self.soft <= tol * self.scale
            && self.phi0 > tol * self.scale
    }
}

/// Evaluates the Farkas test on the current multipliers. Uses `g` of every stage as
/// scratch (it is rebuilt before every Newton solve).
pub(crate) fn farkas(ws: &mut Workspace) -> Farkas {
    let n = ws.stages.len() - 1;
    let mut grad = 0.0_f64;
    let mut soft = 0.0_f64;
    let mut phi0 = 0.0;
    let mut scale = 0.0_f64;
    for k in 0..=n {
        let (head, tail) = ws.stages.split_at_mut(k);
        let st = &mut tail[0];
        let (nu, nx, nv) = (st.nu, st.nx, st.nv);
        st.g.fill(0.0);
        if k < n {
            st.ba.gemv_t_add(&st.pi, &mut st.g);
            for &p in &st.pi {
                scale = scale.max(p.abs());
            }
            phi0 += st.pi.iter().zip(&st.b_off).map(|(p, b)| p * b).sum::<f64>();
            if k == 0 {
                // pi_0' A_0 x_0: the x-part of [B A]' pi_0 dotted with x_0.
                phi0 += (0..nx).map(|i| st.g[nu + i] * st.v[nu + i]).sum::<f64>();
            }
        }
        if k > 0 {
            for i in 0..nx {
                st.g[nu + i] -= head[k - 1].pi[i];
            }
        }
        add_constraint_gradient(nv, &st.dc, &st.lo.lam, &st.up.lam, &mut st.g);
        if k == 0 {
            st.g[nu..].fill(0.0);
        }
        for &v in &st.g {
            grad = grad.max(v.abs());
        }
        for i in 0..st.nc {
            // Row value at the point v = 0 (x_0 kept at stage 0).
            let g0 = if k == 0 && i >= nv {
                let r = i - nv;
                (0..nx)
                    .map(|j| st.dc[r * nv + nu + j] * st.v[nu + j])
                    .sum::<f64>()
            } else {
                0.0
            };
            let soft_row = st.soft_of_row[i] != HARD;
            if st.lo.active[i] {
                let l = st.lo.lam[i];
                scale = scale.max(l);
                phi0 -= l * (g0 - st.lo.bound[i]);
                if soft_row {
                    soft = soft.max(l);
                }
            }
            if st.up.active[i] {
                let l = st.up.lam[i];
                scale = scale.max(l);
                phi0 += l * (g0 - st.up.bound[i]);
                if soft_row {
                    soft = soft.max(l);
                }
            }
        }
    }
    Farkas {
        gradient: grad,
        soft,
        phi0,
        scale,
    }
}

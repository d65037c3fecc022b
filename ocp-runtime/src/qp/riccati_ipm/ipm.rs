//! The primal-dual interior-point loop: starting point, Mehrotra predictor-corrector,
//! condensing of the constraint barrier terms, step length and update.
//!
//! Per constraint side with `c(v) = a'v - beta` (`a = row`, `beta = lb` for the lower
//! side; `a = -row`, `beta = -ub` for the upper) and residuals as in `residuals.rs`, the
//! Newton equations for `t, lam` (and, on soft rows, `sig, nu`) are eliminated:
//!
//! ```text
//! d = lam / t,  w = Z2 + d + nu / sig,  rho = -r_s - (r_m + lam r_c) / t - r_mn / sig
//! d_eff = d (Z2 + nu / sig) / w          (hard rows: d_eff = d)
//! gamma = (r_m + lam r_c) / t + d rho / w (hard rows: gamma = (r_m + lam r_c) / t)
//! H~ = H + sum a d_eff a',   g~ = r_z + sum a gamma
//! ```
//!
//! and recovered after the Riccati solve as `dsig = (rho - d a'dv) / w`,
//! `dt = a'dv + dsig + r_c`, `dlam = -(r_m + lam dt) / t`, `dnu = -(r_mn + nu dsig) / sig`.
//! A side without a bound (infinite, or a state bound of stage 0) is masked: no `t, lam`;
//! its soft slack, if any, keeps only `Z2 sig + z - nu = 0`.

// Index loops mirror the notation above.
#![allow(clippy::needless_range_loop)]

use super::refinement;
use super::residuals::{self, ResNorms};
use super::riccati;
use super::settings::IpmSettings;
use super::workspace::{SideWs, StageWs, Workspace, HARD};
use crate::linalg::dense::{self, Isa};
use crate::linalg::kernels::{axpy, row_values};
use crate::qp::{QpSolution, QpStatus};

/// Iterative refinement stops at this fraction of the stationarity tolerance, or at
/// [`REFINE_RESIDUAL_FRACTION`] of the current residuals, whichever is larger (an inexact
/// Newton direction needs no more).
const REFINE_TOL_FRACTION: f64 = 0.1;
/// See [`REFINE_TOL_FRACTION`].
const REFINE_RESIDUAL_FRACTION: f64 = 1e-3;

/// Outcome of the loop.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LoopResult {
    pub(crate) status: QpStatus,
    pub(crate) iterations: usize,
    pub(crate) res: ResNorms,
    /// The loop gave up on its start: an iteration could step less than the
    /// `restart_below` it was given (the step not taken; `iterations` counts it).
    pub(crate) blocked: bool,
}

/// Smallest soft-slack floor of a warm start relative to `sqrt(mu_warm)`: pushing an
/// unneeded soft slack all the way to `mu_warm / nu` puts every such pair at the barrier
/// level with tiny slacks, from which the loop can stall; a tenth of `sqrt(mu_warm)` keeps
/// the products near the barrier level without that (docs/design/ocp-runtime.md).
const SOFT_FLOOR_MIN: f64 = 0.1;

/// Starting point. Cold: `v = 0` (`x_0` fixed), `pi = 0`, `t = max(c(v) + sig, t_min)`,
/// `lam = mu0 / t`, soft slacks `sig = max(t_min, -c(v) + t_min)`.
/// Warm: `v, pi, lam, sig` from `sol`, then pushed into the interior: every slack at
/// least `sqrt(mu_warm)` (`mu_warm` as given: the setting, or scaled with the start's
/// defect) (a soft slack at least `-c(v) + sqrt(mu_warm)`, so that it
/// absorbs a violation of the start) and every multiplier at least `mu_warm / slack`.
/// A soft slack the start does not need (its row inside the bound by at least the
/// floor), whose multiplier `nu` is the L1 penalty left over (`Z2 sig + z - lam`, about
/// `z`), is pushed only to `clamp(mu_warm / nu, SOFT_FLOOR_MIN sqrt(mu_warm),
/// sqrt(mu_warm))`: with `sqrt(mu_warm)` its product was `z sqrt(mu_warm)`, 20 on the
/// tray's soft `Lambda >= 0` (`z = 2e3`, `mu_warm = 1e-4`), 1e5 times the barrier level,
/// in every stage, and the loop spent its first iterations bringing those products down
/// (see [`SOFT_FLOOR_MIN`] for why not all the way to `mu_warm / nu`).
/// Both: the soft multiplier `nu = max(Z2 sig + z - lam, mu / sig)` satisfies the slack
/// stationarity `Z2 sig + z - lam - nu = 0` whenever it can; `nu` is not part of
/// [`QpSolution`], and with `nu = mu / sig` the whole L1 penalty `z` (1e3..1e5 on the
/// tray's soft `Lambda >= 0`) was residual, a start so far off the central path that
/// Mehrotra's steps stalled at lengths of 1e-3.
///
/// Built in two parts, [`initialize_primal`] then [`initialize_slacks`], so that the
/// solver can judge the warm primal start (its dynamics defect) before choosing the
/// barrier level of the slacks. This part: `v` and `pi` from `sol` (warm) or zero (cold;
/// `x_0` stays as loaded).
pub(crate) fn initialize_primal(ws: &mut Workspace, sol: &QpSolution, warm: bool) {
    let n = ws.stages.len() - 1;
    for k in 0..=n {
        let st = &mut ws.stages[k];
        let nu = st.nu;
        if warm {
            st.v[..nu].copy_from_slice(sol.u.get(k).map_or(&[][..], |u| u.as_slice()));
            if k > 0 {
                st.v[nu..].copy_from_slice(sol.x[k].as_slice());
            }
            if k < n {
                st.pi.copy_from_slice(sol.pi[k].as_slice());
            }
        } else {
            st.v[..nu].fill(0.0);
            if k > 0 {
                st.v[nu..].fill(0.0);
            }
            st.pi.fill(0.0);
        }
    }
}

/// The slack part of the starting point (constraint slacks and multipliers, soft slacks
/// and theirs) around the `v` set by [`initialize_primal`].
pub(crate) fn initialize_slacks(
    ws: &mut Workspace,
    sol: &QpSolution,
    warm: bool,
    mu_warm: f64,
    s: &IpmSettings,
) {
    let n = ws.stages.len() - 1;
    let (t_floor, mu) = if warm {
        (mu_warm.sqrt(), mu_warm)
    } else {
        (s.t_min_init, s.mu0)
    };
    for k in 0..=n {
        let st = &mut ws.stages[k];
        row_values(st.nv, &st.dc, &st.v, &mut st.row);
        for upper in [false, true] {
            let (side, z1, z2) = if upper {
                (&mut st.up, &st.zu, &st.zu2)
            } else {
                (&mut st.lo, &st.zl, &st.zl2)
            };
            let lam_prev = if upper {
                &sol.lam_upper[k]
            } else {
                &sol.lam_lower[k]
            };
            let sig_prev = if upper { &sol.su[k] } else { &sol.sl[k] };
            for i in 0..st.nc {
                let js = st.soft_of_row[i];
                let c = if upper {
                    side.bound[i] - st.row[i]
                } else {
                    st.row[i] - side.bound[i]
                };
                if js != HARD {
                    // The slack absorbs a violation of the start (what it is for).
                    let given = if warm && sig_prev[js].is_finite() {
                        sig_prev[js]
                    } else {
                        0.0
                    };
                    // The multiplier the slack stationarity gives it (the row's own
                    // multiplier only on an active side).
                    let lam_row = if warm && side.active[i] && lam_prev[i].is_finite() {
                        lam_prev[i]
                    } else {
                        0.0
                    };
                    let nu_est = z2[js] * given + z1[js] - lam_row;
                    let floor = if warm && nu_est > 0.0 && (c >= t_floor || !side.active[i]) {
                        (mu / nu_est).clamp(SOFT_FLOOR_MIN * t_floor, t_floor)
                    } else {
                        t_floor
                    };
                    let sig = if side.active[i] {
                        given.max(t_floor - c)
                    } else {
                        given
                    }
                    .max(floor);
                    side.sig[js] = sig;
                    side.nu[js] = mu / sig;
                }
                if !side.active[i] {
                    side.t[i] = 1.0;
                    side.lam[i] = 0.0;
                    continue;
                }
                let sig = if js == HARD { 0.0 } else { side.sig[js] };
                let t = (c + sig).max(t_floor);
                side.t[i] = t;
                let lam0 = mu / t;
                side.lam[i] = if warm && lam_prev[i].is_finite() {
                    lam_prev[i].max(lam0)
                } else {
                    lam0
                };
            }
            // Soft slacks: `nu` from the slack stationarity `Z2 sig + z - lam - nu = 0`
            // (exact at a previous solution, whose `nu` is not stored), at least
            // `mu / sig`. Without this the L1 penalty `z` is all residual: with
            // `z = 1e3` the start is far off the central path and the steps stall.
            for j in 0..st.soft_rows.len() {
                let i = st.soft_rows[j];
                let lam = if side.active[i] { side.lam[i] } else { 0.0 };
                let sig = side.sig[j];
                side.nu[j] = (z2[j] * sig + z1[j] - lam).max(mu / sig);
            }
        }
    }
}

/// Largest dynamics defect `|B_k u_k + A_k x_k + b_k - x_{k+1}|_inf` of the primal
/// iterate `v` (with `cold`: of the cold start, `v = 0` except `x_0`). Uses `r_pi` as
/// scratch (it is recomputed with the residuals).
pub(crate) fn dynamics_defect(ws: &mut Workspace, cold: bool) -> f64 {
    let n = ws.stages.len() - 1;
    let mut defect = 0.0_f64;
    for k in 0..n {
        let (head, tail) = ws.stages.split_at_mut(k + 1);
        let (st, next) = (&mut head[k], &tail[0]);
        let nnu = next.nu;
        for i in 0..st.nx {
            st.r_pi[i] = st.b_off[i] - if cold { 0.0 } else { next.v[nnu + i] };
        }
        if !cold {
            st.ba.gemv_add(&st.v, &mut st.r_pi);
        } else if k == 0 {
            // v_0 = [0; x_0]: only the columns of A_0 contribute.
            st.ba.gemv_cols_add(st.nu, &st.v, &mut st.r_pi);
        }
        for &r in &st.r_pi {
            defect = defect.max(r.abs());
        }
    }
    defect
}

/// Condensed Hessian terms of one side (sets `d_eff` and the soft `w`): `lam / t` per row
/// (0 on inactive sides, which hold `lam = 0`, `t = 1`), then the soft rows' correction.
fn side_weights(side: &mut SideWs, soft_rows: &[usize], z2: &[f64]) {
    for (ti, &t) in side.t_inv.iter_mut().zip(&side.t) {
        *ti = 1.0 / t;
    }
    for ((d, &lam), &ti) in side.d_eff.iter_mut().zip(&side.lam).zip(&side.t_inv) {
        *d = lam * ti;
    }
    for (j, &i) in soft_rows.iter().enumerate() {
        let d = side.d_eff[i];
        let rest = z2[j] + side.nu[j] / side.sig[j];
        let w = d + rest;
        side.w[j] = w;
        side.d_eff[i] = if d == 0.0 { 0.0 } else { d * rest / w };
    }
}

/// Builds `H~_k` in every stage's factor buffer, plus `reg` on the diagonal (a static
/// primal regularisation, 0 unless a factorisation failed).
fn assemble_hessians(ws: &mut Workspace, reg: f64) {
    for st in ws.stages.iter_mut() {
        side_weights(&mut st.lo, &st.soft_rows, &st.zl2);
        side_weights(&mut st.up, &st.soft_rows, &st.zu2);
    }
    hessians_from_weights(ws, reg);
}

/// Builds `H~_k = H_k + sum a d_eff a' (+ reg I)` in every stage's factor buffer from the
/// row weights `d_eff` as they stand (set by the barrier terms, or by the active-set
/// phase).
pub(crate) fn hessians_from_weights(ws: &mut Workspace, reg: f64) {
    let isa = ws.isa;
    for st in ws.stages.iter_mut() {
        let nv = st.nv;
        // The factorisation reads and writes only the lower triangle.
        for j in 0..nv {
            let c = j * nv;
            st.h[c + j..c + nv].copy_from_slice(&st.rsq[c + j..c + nv]);
            st.h[c + j] += reg;
        }
        // Box rows: diagonal updates.
        for i in 0..st.nv.min(st.nc) {
            st.h[i * nv + i] += st.lo.d_eff[i] + st.up.d_eff[i];
        }
        if st.ng > 0 {
            add_general_rows(isa, st, &mut ws.gen_a, &mut ws.gen_b, &mut ws.hdd);
        }
    }
}

/// Lower triangle of `H += [D C]' diag(d) [D C]` over the general rows with a nonzero
/// weight `d = lam_l / t_l + lam_u / t_u` (condensed soft weights included): the weighted
/// rows are packed (`a`: the rows as columns, nv x m; `b`: the weighted rows, m x nv with
/// leading dimension ng) and multiplied by the register-blocked kernel into the scratch
/// `hdd`, whose lower triangle is then added (the kernel also writes a few entries above
/// the diagonal, which must not reach `H`'s unused upper triangle).
fn add_general_rows(isa: Isa, st: &mut StageWs, a: &mut [f64], b: &mut [f64], hdd: &mut [f64]) {
    let (nv, ng) = (st.nv, st.ng);
    let mut m = 0;
    for r in 0..ng {
        let d = st.lo.d_eff[nv + r] + st.up.d_eff[nv + r];
        if d == 0.0 {
            continue;
        }
        let row = &st.dc[r * nv..(r + 1) * nv];
        a[m * nv..(m + 1) * nv].copy_from_slice(row);
        for j in 0..nv {
            b[j * ng + m] = d * row[j];
        }
        m += 1;
    }
    if m == 0 {
        return;
    }
    dense::gemm(
        isa,
        1.0,
        dense::Mat::new(a, nv, m, nv),
        dense::Mat::new(b, m, nv, ng),
        dense::MatMut::new(hdd, nv, nv, nv),
        dense::Out::SetLower,
    );
    for j in 0..nv {
        let c = j * nv;
        for (hv, &e) in st.h[c + j..c + nv].iter_mut().zip(&hdd[c + j..c + nv]) {
            *hv += e;
        }
    }
}

/// The condensed right-hand-side term of one side (sets `gam` and the soft `rho`):
/// `(r_m + lam r_c) / t` per row (0 on inactive sides, where all three are 0 and `t = 1`),
/// then the soft rows' correction.
fn side_rhs(side: &mut SideWs, soft_rows: &[usize]) {
    for i in 0..side.gam.len() {
        side.gam[i] = (side.r_m[i] + side.lam[i] * side.r_c[i]) * side.t_inv[i];
    }
    for (j, &i) in soft_rows.iter().enumerate() {
        let base = side.gam[i];
        let d = side.lam[i] * side.t_inv[i];
        let rho = -side.r_s[j] - base - side.r_mn[j] / side.sig[j];
        side.rho[j] = rho;
        side.gam[i] = base + d * rho / side.w[j];
    }
}

/// Builds `g~_k = r_z + sum a gamma` in every stage.
fn assemble_rhs(ws: &mut Workspace) {
    for st in ws.stages.iter_mut() {
        side_rhs(&mut st.lo, &st.soft_rows);
        side_rhs(&mut st.up, &st.soft_rows);
    }
    rhs_from_terms(ws);
}

/// Builds `g~_k = r_z + sum a (gamma_l - gamma_u)` in every stage from the row terms
/// `gam` as they stand.
pub(crate) fn rhs_from_terms(ws: &mut Workspace) {
    for st in ws.stages.iter_mut() {
        let nv = st.nv;
        st.g.copy_from_slice(&st.r_z);
        for i in 0..st.nc {
            let m = st.lo.gam[i] - st.up.gam[i];
            if m == 0.0 {
                continue;
            }
            if i < nv {
                st.g[i] += m;
            } else {
                let r = i - nv;
                axpy(m, &st.dc[r * nv..(r + 1) * nv], &mut st.g);
            }
        }
    }
}

/// Recovers the slack and multiplier directions of one side; `adv` is `a'dv` per row
/// (`drow` for the lower side, `-drow` for the upper, passed as `sign`). First every row
/// as hard (masked to zero on inactive sides), then the soft rows add their slack's
/// direction.
fn side_directions(side: &mut SideWs, soft_rows: &[usize], drow: &[f64], sign: f64) {
    for i in 0..side.dt.len() {
        // A select, not a product with the mask: an exact zero on inactive sides even
        // when the row direction is not finite.
        let dt = if side.mask[i] != 0.0 {
            sign * drow[i] + side.r_c[i]
        } else {
            0.0
        };
        side.dt[i] = dt;
        side.dlam[i] = -(side.r_m[i] + side.lam[i] * dt) * side.t_inv[i];
    }
    for (j, &i) in soft_rows.iter().enumerate() {
        let adv = sign * drow[i];
        let d = side.lam[i] * side.t_inv[i];
        let ds = (side.rho[j] - d * adv) / side.w[j];
        side.dsig[j] = ds;
        side.dnu[j] = -(side.r_mn[j] + side.nu[j] * ds) / side.sig[j];
        let dt = if side.mask[i] != 0.0 {
            side.dt[i] + ds
        } else {
            0.0
        };
        side.dt[i] = dt;
        side.dlam[i] = -(side.r_m[i] + side.lam[i] * dt) * side.t_inv[i];
    }
}

fn directions(ws: &mut Workspace) {
    for st in ws.stages.iter_mut() {
        row_values(st.nv, &st.dc, &st.dv, &mut st.drow);
        side_directions(&mut st.lo, &st.soft_rows, &st.drow, 1.0);
        side_directions(&mut st.up, &st.soft_rows, &st.drow, -1.0);
    }
}

/// Largest `alpha` keeping `t, lam, sig, nu` nonnegative along the direction (infinite
/// when no component decreases).
fn max_step(ws: &Workspace) -> f64 {
    // Inactive sides hold t = 1, lam = 0 and a zero direction (`side_directions`), so
    // they never limit the step: no branch on `active`, and the loops vectorise.
    // Four running minima by compare-and-select (what the vector minimum computes; a
    // fold with `f64::min` stays scalar). A NaN ratio never wins a comparison, as it
    // never won `f64::min`.
    fn limit(x: &[f64], dx: &[f64]) -> f64 {
        #[inline(always)]
        fn ratio(x: f64, d: f64) -> f64 {
            if d < 0.0 {
                -x / d
            } else {
                f64::INFINITY
            }
        }
        let mut m = [f64::INFINITY; 4];
        let (xc, dc) = (x.chunks_exact(4), dx.chunks_exact(4));
        let (xr, dr) = (xc.remainder(), dc.remainder());
        for (xs, ds) in xc.zip(dc) {
            for l in 0..4 {
                let r = ratio(xs[l], ds[l]);
                m[l] = if r < m[l] { r } else { m[l] };
            }
        }
        for (l, (&x, &d)) in xr.iter().zip(dr).enumerate() {
            let r = ratio(x, d);
            m[l] = if r < m[l] { r } else { m[l] };
        }
        let a = if m[1] < m[0] { m[1] } else { m[0] };
        let b = if m[3] < m[2] { m[3] } else { m[2] };
        if b < a {
            b
        } else {
            a
        }
    }
    let mut alpha = f64::INFINITY;
    for st in &ws.stages {
        for side in [&st.lo, &st.up] {
            alpha = alpha
                .min(limit(&side.t, &side.dt))
                .min(limit(&side.lam, &side.dlam))
                .min(limit(&side.sig, &side.dsig))
                .min(limit(&side.nu, &side.dnu));
        }
    }
    alpha
}

/// The step taken for the longest feasible step `m` (HPIPM's fraction-to-boundary rule):
/// `m >= 1` in full, a shorter one scaled by a factor from `fraction_to_boundary` (short
/// steps) to `fraction_to_boundary_max` (steps near 1).
fn step_length(m: f64, s: &IpmSettings) -> f64 {
    if m >= 1.0 {
        1.0
    } else {
        m * ((1.0 - m) * s.fraction_to_boundary + m * s.fraction_to_boundary_max)
    }
}

/// Mean complementarity after a step `alpha` along the current direction.
fn mu_after(ws: &Workspace, alpha: f64) -> f64 {
    if ws.n_pairs == 0 {
        return 0.0;
    }
    // Inactive sides contribute (1 + 0)(0 + 0) = 0 (see `max_step`).
    fn products(x: &[f64], dx: &[f64], y: &[f64], dy: &[f64], alpha: f64) -> f64 {
        x.iter()
            .zip(dx)
            .zip(y.iter().zip(dy))
            .map(|((&x, &dx), (&y, &dy))| (x + alpha * dx) * (y + alpha * dy))
            .sum()
    }
    let mut s = 0.0;
    for st in &ws.stages {
        for side in [&st.lo, &st.up] {
            s += products(&side.t, &side.dt, &side.lam, &side.dlam, alpha);
            s += products(&side.sig, &side.dsig, &side.nu, &side.dnu, alpha);
        }
    }
    s / ws.n_pairs as f64
}

/// Sets the complementarity residuals: `lam t + corr - sigma mu`, where `corr` is the
/// Mehrotra second-order term of the affine direction (when `corrector`).
fn set_complementarity_rhs(ws: &mut Workspace, target: f64, corrector: bool) {
    for st in ws.stages.iter_mut() {
        let nc = st.nc;
        let ns = st.ns();
        // Inactive sides masked to zero (their lam = 0, t = 1 and zero direction leave
        // -target before the mask): no branch per row, and the loops vectorise.
        for side in [&mut st.lo, &mut st.up] {
            let rows = side.r_m[..nc]
                .iter_mut()
                .zip(&side.mask[..nc])
                .zip(side.lam[..nc].iter().zip(&side.t[..nc]));
            if corrector {
                let dir = side.dt[..nc].iter().zip(&side.dlam[..nc]);
                for (((r, &m), (&lam, &t)), (&dt, &dlam)) in rows.zip(dir) {
                    *r = m * (lam * t + dt * dlam - target);
                }
            } else {
                for ((r, &m), (&lam, &t)) in rows {
                    *r = m * (lam * t - target);
                }
            }
            for j in 0..ns {
                let corr = if corrector {
                    side.dsig[j] * side.dnu[j]
                } else {
                    0.0
                };
                side.r_mn[j] = side.nu[j] * side.sig[j] + corr - target;
            }
        }
    }
}

fn take_step(ws: &mut Workspace, alpha: f64) {
    let n = ws.stages.len() - 1;
    for (k, st) in ws.stages.iter_mut().enumerate() {
        // x_0 is fixed: at stage 0 only u moves.
        let len = if k == 0 { st.nu } else { st.nv };
        for j in 0..len {
            st.v[j] += alpha * st.dv[j];
        }
        if k < n {
            for j in 0..st.nx {
                st.pi[j] += alpha * st.dpi[j];
            }
        }
        // Inactive sides have a zero direction (see `max_step`).
        for side in [&mut st.lo, &mut st.up] {
            axpy(alpha, &side.dt, &mut side.t);
            axpy(alpha, &side.dlam, &mut side.lam);
            axpy(alpha, &side.dsig, &mut side.sig);
            axpy(alpha, &side.dnu, &mut side.nu);
        }
    }
}

/// Whether `res` meets all four tolerances.
pub(crate) fn converged(res: &ResNorms, s: &IpmSettings) -> bool {
    res.stationarity <= s.tol_stationarity
        && res.equality <= s.tol_equality
        && res.inequality <= s.tol_inequality
        && res.comp_max <= s.tol_complementarity
}

/// Runs up to `max_iter` interior-point iterations on the loaded and initialised
/// workspace. With `restart_below > 0` it stops, `blocked`, at the first iteration whose
/// step would be shorter (see [`IpmSettings::warm_restart_step`]).
pub(crate) fn run(
    ws: &mut Workspace,
    s: &IpmSettings,
    max_iter: usize,
    restart_below: f64,
) -> LoopResult {
    let mut res = residuals::compute(ws);
    for it in 0..max_iter {
        if !res.is_finite() {
            return LoopResult {
                status: QpStatus::NumericalFailure,
                iterations: it,
                res,
                blocked: false,
            };
        }
        if converged(&res, s) {
            return LoopResult {
                status: QpStatus::Solved,
                iterations: it,
                res,
                blocked: false,
            };
        }
        if res.max_multiplier >= s.infeasibility_lambda
            && residuals::farkas(ws).certifies(s.infeasibility_tol)
        {
            return LoopResult {
                status: QpStatus::PrimalInfeasible,
                iterations: it,
                res,
                blocked: false,
            };
        }
        assemble_hessians(ws, 0.0);
        if riccati::factorize(ws, s.pivot_tol).is_err() {
            // Cancellation made some H_bar_uu indefinite (degenerate constraints with huge
            // barrier weights): retry once with a static regularisation; the refinement
            // steps below correct the direction towards the unregularised system.
            assemble_hessians(ws, s.regularization);
            if riccati::factorize(ws, s.pivot_tol).is_err() {
                return LoopResult {
                    status: QpStatus::NumericalFailure,
                    iterations: it,
                    res,
                    blocked: false,
                };
            }
        }
        // Predictor (affine scaling).
        set_complementarity_rhs(ws, 0.0, false);
        assemble_rhs(ws);
        riccati::solve(ws, false);
        directions(ws);
        let alpha_aff = max_step(ws).min(1.0);
        let mu_aff = mu_after(ws, alpha_aff);
        let sigma = if res.mu > 0.0 {
            (mu_aff / res.mu).clamp(0.0, 1.0).powi(3)
        } else {
            0.0
        };
        // Corrector (centring plus second-order term). The centring target never drops
        // below a tenth of the complementarity tolerance: pushing mu far past it only
        // inflates the barrier weights lam/t and ruins the accuracy of the Newton step.
        // When the affine step is very short its direction is huge and its second-order
        // term unreliable (it makes Mehrotra's method cycle on degenerate QPs): then only
        // centre (safeguarded Mehrotra).
        let target = (sigma * res.mu).max(0.1 * s.tol_complementarity);
        set_complementarity_rhs(ws, target, alpha_aff >= 0.1);
        assemble_rhs(ws);
        // Same factorisation and dynamics right-hand side: only g~ changed.
        riccati::solve(ws, true);
        directions(ws);
        // Inexact Newton: the direction only needs to be accurate relative to the current
        // residuals, and to a tenth of the tolerance at the end.
        let refine_tol = (REFINE_TOL_FRACTION * s.tol_stationarity)
            .max(REFINE_RESIDUAL_FRACTION * res.stationarity.max(res.equality).max(res.inequality));
        for _ in 0..s.refinement_steps {
            if refinement::direction_error(ws) <= refine_tol {
                break;
            }
            refinement::residual_of_direction(ws);
            assemble_rhs(ws);
            riccati::solve(ws, false);
            directions(ws);
            refinement::restore(ws, true);
        }
        let mut alpha = step_length(max_step(ws), s);
        // Mehrotra's step can raise the complementarity through its second-order term
        // (a^2 mean(dt dlam)) and then cycle (seen on warm starts whose multipliers sit
        // at a large L1 penalty on rows the start moved off). Once only the
        // complementarity is left (the other residuals meet their tolerances), the step
        // is shortened until the mean product does not grow.
        let only_complementarity_left = res.stationarity <= s.tol_stationarity
            && res.equality <= s.tol_equality
            && res.inequality <= s.tol_inequality;
        let halvings = if only_complementarity_left { 4 } else { 0 };
        for _ in 0..halvings {
            if mu_after(ws, alpha) <= res.mu {
                break;
            }
            alpha *= 0.5;
        }
        if alpha < restart_below {
            return LoopResult {
                status: QpStatus::MaxIterations,
                iterations: it + 1,
                res,
                blocked: true,
            };
        }
        take_step(ws, alpha);
        res = residuals::compute(ws);
    }
    let status = if !res.is_finite() {
        QpStatus::NumericalFailure
    } else if converged(&res, s) {
        QpStatus::Solved
    } else if residuals::farkas(ws).certifies(s.infeasibility_tol) {
        QpStatus::PrimalInfeasible
    } else {
        QpStatus::MaxIterations
    };
    LoopResult {
        status,
        iterations: max_iter,
        res,
        blocked: false,
    }
}

/// Copies the iterate into `sol` (masked sides get zero multipliers).
pub(crate) fn write_solution(ws: &Workspace, x0: &[f64], sol: &mut QpSolution) {
    let n = ws.stages.len() - 1;
    sol.x[0].as_mut_slice().copy_from_slice(x0);
    for (k, st) in ws.stages.iter().enumerate() {
        let nu = st.nu;
        if k < n {
            sol.u[k].as_mut_slice().copy_from_slice(&st.v[..nu]);
            sol.pi[k].as_mut_slice().copy_from_slice(&st.pi);
        }
        if k > 0 {
            sol.x[k].as_mut_slice().copy_from_slice(&st.v[nu..]);
        }
        for i in 0..st.nc {
            sol.lam_lower[k][i] = if st.lo.active[i] { st.lo.lam[i] } else { 0.0 };
            sol.lam_upper[k][i] = if st.up.active[i] { st.up.lam[i] } else { 0.0 };
        }
        sol.sl[k].as_mut_slice().copy_from_slice(&st.lo.sig);
        sol.su[k].as_mut_slice().copy_from_slice(&st.up.sig);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::qp::{OcpQp, QpDims};
    use nalgebra::DMatrix;

    /// A warm start's soft slacks: one the start does not need (its row 0.5 inside the
    /// bound, no multiplier) starts with its pair near the barrier level, within the
    /// clamp; one at its bound, or violated, keeps the `sqrt(mu_warm)` floor (and absorbs
    /// the violation).
    #[test]
    fn warm_soft_slacks_start_near_the_barrier_level() {
        let mut dims = QpDims::new(1, 3, 1);
        // Rows of stage 1: the three state bounds; all soft.
        dims.soft_idx[1] = vec![0, 1, 2];
        let mut qp = OcpQp::new(dims.clone()).unwrap();
        qp.a[0] = DMatrix::identity(3, 3);
        qp.b[0].fill(0.0);
        qp.lbx[1].fill(0.0);
        qp.zl[1].fill(2e3);
        qp.zu[1].fill(2e3);
        let mut ws = Workspace::new(&dims);
        ws.load(&qp, 0.0);
        let mut sol = QpSolution::new(&dims);
        // x_1 = (0.5, 0, -0.2): inside, at the bound, violated.
        sol.x[1] = nalgebra::DVector::from_row_slice(&[0.5, 0.0, -0.2]);
        initialize_primal(&mut ws, &sol, true);
        let mu = 1e-4;
        initialize_slacks(&mut ws, &sol, true, mu, &IpmSettings::default());
        let (lo, floor) = (&ws.stages[1].lo, mu.sqrt());
        // Inside: the pair at mu / nu = 5e-8 would be below the clamp's lower end.
        assert_eq!(lo.sig[0], SOFT_FLOOR_MIN * floor);
        assert!(lo.nu[0] * lo.sig[0] <= 2e3 * SOFT_FLOOR_MIN * floor * (1.0 + 1e-12));
        assert!(lo.nu[0] * lo.sig[0] >= mu);
        // At the bound: the old floor.
        assert_eq!(lo.sig[1], floor);
        // Violated by 0.2: the slack absorbs it, t stays at the floor.
        assert!((lo.sig[2] - (0.2 + floor)).abs() < 1e-15);
        assert!((lo.t[2] - floor).abs() < 1e-12);
        // Cold starts are untouched by the rule.
        initialize_primal(&mut ws, &sol, false);
        initialize_slacks(&mut ws, &sol, false, mu, &IpmSettings::default());
        let s = IpmSettings::default();
        assert!(ws.stages[1].lo.sig.iter().all(|&v| v >= s.t_min_init));
    }
}

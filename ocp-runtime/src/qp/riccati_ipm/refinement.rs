//! Iterative refinement of the Newton direction (as HPIPM's robust mode does).
//!
//! The direction `d = (dv, dpi, dt, dlam, dsig, dnu)` should satisfy the unreduced
//! linearised KKT system `J d = -r`:
//!
//! ```text
//! H dv + [B A]' dpi_k - [0; dpi_{k-1}] + sum_i a_i (dlam_u,i - dlam_l,i) = -r_z
//! [B A] dv_k - dx_{k+1}                                                = -r_pi
//! +-(row' dv) + dsig - dt                                              = -r_c
//! t dlam + lam dt                                                      = -r_m
//! Z2 dsig - dlam - dnu                                                 = -r_s
//! sig dnu + nu dsig                                                    = -r_mn
//! ```
//!
//! Near the solution the condensed weights `lam / t` are huge and the multiplier
//! recovery `dlam = -(r_m + lam dt) / t` amplifies rounding in `dv`, so the first two rows
//! are violated by much more than rounding. One refinement step computes `e = J d + r`,
//! solves `J delta = -e` with the same factorisation, and adds `delta` to `d`; steps are
//! taken while `|e|` is above `max(tol_stationarity / 10, 1e-3 |current residuals|)`
//! (an inexact-Newton rule), up to `IpmSettings::refinement_steps`.

// Index loops mirror the equations above.
#![allow(clippy::needless_range_loop)]

use super::workspace::{SideWs, StageWs, Workspace, HARD};
use crate::linalg::kernels::{axpy, hess_mul_add, row_values};

/// `|e|_inf` of `e = J d + r` on the stationarity rows and the slack stationarity (the
/// ones the Riccati solve can violate; the dynamics rows hold by construction), without
/// changing anything but the scratch `g` of every stage (rebuilt before every solve).
/// The common case, a direction accurate enough, costs this one read-only pass.
pub(crate) fn direction_error(ws: &mut Workspace) -> f64 {
    let n = ws.stages.len() - 1;
    let mut norm = 0.0_f64;
    for k in 0..=n {
        let (head, tail) = ws.stages.split_at_mut(k);
        let st = &mut tail[0];
        let (nu, nx, nv) = (st.nu, st.nx, st.nv);
        let e = &mut st.g;
        e.copy_from_slice(&st.r_z);
        hess_mul_add(&st.rsq, nv, &st.rsq_last, &st.dv, e);
        if k < n {
            st.ba.gemv_t_add(&st.dpi, e);
        }
        if k > 0 {
            for i in 0..nx {
                e[nu + i] -= head[k - 1].dpi[i];
            }
        }
        add_row_gradients(nv, &st.dc, &st.lo.dlam, &st.up.dlam, e);
        if k == 0 {
            e[nu..].fill(0.0);
        }
        for &v in e.iter() {
            norm = norm.max(v.abs());
        }
        for j in 0..st.soft_rows.len() {
            let i = st.soft_rows[j];
            for (side, z2) in [(&st.lo, &st.zl2), (&st.up, &st.zu2)] {
                let dlam = if side.active[i] { side.dlam[i] } else { 0.0 };
                let r = side.r_s[j] + z2[j] * side.dsig[j] - dlam - side.dnu[j];
                norm = norm.max(r.abs());
            }
        }
    }
    norm
}

/// `out += sum_i a_i (dlam_u,i - dlam_l,i)` over the constraint rows (`dc` holds the
/// general rows `[D C]` row-major).
fn add_row_gradients(nv: usize, dc: &[f64], dlam_l: &[f64], dlam_u: &[f64], out: &mut [f64]) {
    for i in 0..dlam_l.len() {
        let m = dlam_u[i] - dlam_l[i];
        if m == 0.0 {
            continue;
        }
        if i < nv {
            out[i] += m;
        } else {
            let r = i - nv;
            axpy(m, &dc[r * nv..(r + 1) * nv], out);
        }
    }
}

/// Saves the direction and right-hand side of every stage, then overwrites the
/// right-hand side with the residual `e = J d + r` (the dynamics part is zero, see
/// [`direction_error`]).
pub(crate) fn residual_of_direction(ws: &mut Workspace) {
    let n = ws.stages.len() - 1;
    for k in 0..=n {
        let (head, tail) = ws.stages.split_at_mut(k);
        let st = &mut tail[0];
        save(st);
        let (nu, nx, nv) = (st.nu, st.nx, st.nv);
        // Stationarity row: r_z + H dv + [B A]' dpi - [0; dpi_{k-1}] + sum a (dlam_u - dlam_l).
        let e = &mut st.r_z;
        hess_mul_add(&st.rsq, nv, &st.rsq_last, &st.dv, e);
        if k < n {
            st.ba.gemv_t_add(&st.dpi, e);
        }
        if k > 0 {
            for i in 0..nx {
                e[nu + i] -= head[k - 1].dpi[i];
            }
        }
        add_row_gradients(nv, &st.dc, &st.lo.dlam, &st.up.dlam, e);
        if k == 0 {
            e[nu..].fill(0.0);
        }
        // Dynamics row: the forward sweep sets `dx_{k+1} = r_pi + [B A] dv_k` itself, so
        // (also for a sum of a direction and its corrections) this row holds to rounding.
        st.r_pi.fill(0.0);
        // Constraint rows: row directions of the current (possibly refined) dv.
        row_values(st.nv, &st.dc, &st.dv, &mut st.drow);
        let (sr, rows) = (&st.soft_of_row, &st.soft_rows);
        side_residual(&mut st.lo, sr, rows, &st.drow, 1.0, &st.zl2);
        side_residual(&mut st.up, sr, rows, &st.drow, -1.0, &st.zu2);
    }
}

fn side_residual(
    side: &mut SideWs,
    soft_of_row: &[usize],
    soft_rows: &[usize],
    drow: &[f64],
    sign: f64,
    z2: &[f64],
) {
    for i in 0..side.active.len() {
        let js = soft_of_row[i];
        if side.active[i] {
            let dsig = if js == HARD { 0.0 } else { side.dsig[js] };
            side.r_c[i] += sign * drow[i] + dsig - side.dt[i];
            side.r_m[i] += side.t[i] * side.dlam[i] + side.lam[i] * side.dt[i];
        } else {
            side.r_c[i] = 0.0;
            side.r_m[i] = 0.0;
        }
    }
    for j in 0..side.sig.len() {
        let i = soft_rows[j];
        let dlam = if side.active[i] { side.dlam[i] } else { 0.0 };
        side.r_s[j] += z2[j] * side.dsig[j] - dlam - side.dnu[j];
        side.r_mn[j] += side.sig[j] * side.dnu[j] + side.nu[j] * side.dsig[j];
    }
}

fn save(st: &mut StageWs) {
    let sv = &mut st.saved;
    sv.dv.copy_from_slice(&st.dv);
    sv.dpi.copy_from_slice(&st.dpi);
    sv.r_z.copy_from_slice(&st.r_z);
    sv.r_pi.copy_from_slice(&st.r_pi);
    for (s, side) in [&st.lo, &st.up].into_iter().enumerate() {
        sv.rows[s][0].copy_from_slice(&side.dt);
        sv.rows[s][1].copy_from_slice(&side.dlam);
        sv.rows[s][2].copy_from_slice(&side.r_c);
        sv.rows[s][3].copy_from_slice(&side.r_m);
        sv.soft[s][0].copy_from_slice(&side.dsig);
        sv.soft[s][1].copy_from_slice(&side.dnu);
        sv.soft[s][2].copy_from_slice(&side.r_s);
        sv.soft[s][3].copy_from_slice(&side.r_mn);
    }
}

/// Restores the saved right-hand side (and, with `add_saved`, adds the saved direction
/// to the correction now in the direction buffers: `d + delta`).
pub(crate) fn restore(ws: &mut Workspace, add_saved: bool) {
    for st in ws.stages.iter_mut() {
        let sv = &st.saved;
        if !add_saved {
            st.r_z.copy_from_slice(&sv.r_z);
            st.r_pi.copy_from_slice(&sv.r_pi);
            for (s, side) in [&mut st.lo, &mut st.up].into_iter().enumerate() {
                side.r_c.copy_from_slice(&sv.rows[s][2]);
                side.r_m.copy_from_slice(&sv.rows[s][3]);
                side.r_s.copy_from_slice(&sv.soft[s][2]);
                side.r_mn.copy_from_slice(&sv.soft[s][3]);
            }
            continue;
        }
        for (d, s) in st.dv.iter_mut().zip(&sv.dv) {
            *d += s;
        }
        for (d, s) in st.dpi.iter_mut().zip(&sv.dpi) {
            *d += s;
        }
        st.r_z.copy_from_slice(&sv.r_z);
        st.r_pi.copy_from_slice(&sv.r_pi);
        for (s, side) in [&mut st.lo, &mut st.up].into_iter().enumerate() {
            for (d, v) in side.dt.iter_mut().zip(&sv.rows[s][0]) {
                *d += v;
            }
            for (d, v) in side.dlam.iter_mut().zip(&sv.rows[s][1]) {
                *d += v;
            }
            side.r_c.copy_from_slice(&sv.rows[s][2]);
            side.r_m.copy_from_slice(&sv.rows[s][3]);
            for (d, v) in side.dsig.iter_mut().zip(&sv.soft[s][0]) {
                *d += v;
            }
            for (d, v) in side.dnu.iter_mut().zip(&sv.soft[s][1]) {
                *d += v;
            }
            side.r_s.copy_from_slice(&sv.soft[s][2]);
            side.r_mn.copy_from_slice(&sv.soft[s][3]);
        }
    }
}

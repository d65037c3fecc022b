//! Active-set phase of a warm-started solve: a primal-dual active-set method (the
//! semismooth Newton method of Hintermüller, Ito and Kunisch for bound constraints) on
//! the same Riccati recursion, tried before the interior-point loop.
//!
//! A warm start whose active set is right, or nearly right, is what an SQP real-time
//! iteration hands over at almost every sample. The interior-point method needs one
//! iteration where nothing changes, but ten to twenty where a few rows enter or leave
//! the active set (the shifted multipliers and slacks then sit on the wrong side and the
//! steps stall). The active-set phase instead guesses the working set from the warm start
//! and solves the equality-constrained QP it defines, one factorisation per guess:
//!
//! - per constraint side, with `c = a'v - lb` (lower) or `ub - a'v` (upper), a row is
//!   `Free` (no term), `Pinned` (`c = 0`, by the augmented Lagrangian term
//!   `-lam c + rho/2 c^2`: the weight `rho` in the Riccati factor, then multiplier
//!   updates `lam <- lam - rho c` that reuse the factorisation until `|c| <= tol / 10`)
//!   or, on soft rows, `Penalised` (`c < 0`, the slack `sig = -c` priced by its L1 and
//!   L2 penalty: weight `Z2`, multiplier `lam = z - Z2 c`);
//! - after each solve every row is moved at once: a free row that is violated is pinned;
//!   a pinned row whose multiplier is negative is freed, one of a soft row whose
//!   multiplier exceeds the L1 penalty `z` is penalised; a penalised row back inside
//!   its bound is pinned;
//! - when no row moves, the pinned box rows take their exact multipliers from their own
//!   stationarity entries (the penalty's `lam - rho c` carries `rho` times the rounding of
//!   `c`), the point is written in the interior-point form (`t = 0` on pinned and
//!   penalised rows, `t = c` on free ones, soft multipliers `nu = z - lam`) and must pass
//!   the interior-point solver's own termination test (every residual within its
//!   tolerance);
//! - otherwise the phase gives up, and the interior-point loop starts from the warm start
//!   as if the phase had not run: after `active_set_iterations` guesses, on a failed
//!   factorisation, or as soon as a guess moves at least as many rows as the one before.
//!   That last rule catches the method's known failure: nearly dependent rows pinned
//!   together (on the tray, friction-cone edges of the four contacts at a corner of the
//!   path: 16 coefficients of a 6-dimensional wrench) get huge multipliers of both signs,
//!   and ever more rows move; the interior point handles such degenerate sets, an
//!   active-set method without a proper independence test does not.
//!
//! Where the phase gives up, its factorisations come on top of the interior-point loop's,
//! which then starts at `mu_warm_max` (the failure being the evidence of an active-set
//! change). Its effect on the tray MPC: docs/design/ocp-runtime.md.

// Index loops over the rows of both sides mirror the notation above.
#![allow(clippy::needless_range_loop)]

use super::ipm::{converged, hessians_from_weights, rhs_from_terms};
use super::residuals::{self, ResNorms};
use super::riccati;
use super::settings::IpmSettings;
use super::workspace::{RowSet, SideWs, Workspace, HARD};
use crate::linalg::kernels::row_values;
use crate::qp::QpSolution;

/// Multiplier updates of the pinned rows per factorisation (each one a Riccati solve).
const MAX_UPDATES: usize = 4;

/// Result of the phase.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Outcome {
    /// Factorisations spent.
    pub(crate) iterations: usize,
    /// Residual norms of the iterate in the workspace when it is a solution (passed the
    /// termination test); `None` when the phase gave up.
    pub(crate) res: Option<ResNorms>,
}

/// Runs the phase on a loaded workspace whose primal iterate `v, pi` holds the warm
/// start (`initialize_primal`); `sol` supplies the warm multipliers and slacks.
pub(crate) fn solve(ws: &mut Workspace, sol: &QpSolution, s: &IpmSettings) -> Outcome {
    let tol = s.tol_inequality;
    let rho = s.active_set_penalty;
    guess(ws, sol, tol);
    let mut moved_before = usize::MAX;
    for it in 0..s.active_set_iterations {
        for st in ws.stages.iter_mut() {
            set_weights(&mut st.lo, &st.soft_of_row, &st.zl, &st.zl2, rho);
            set_weights(&mut st.up, &st.soft_of_row, &st.zu, &st.zu2, rho);
        }
        hessians_from_weights(ws, 0.0);
        if riccati::factorize(ws, s.pivot_tol).is_err() {
            return Outcome::failed(it + 1);
        }
        for _ in 0..MAX_UPDATES {
            newton_step(ws);
            if update_pinned(ws, rho) <= 0.1 * tol {
                break;
            }
        }
        let mut moved = 0;
        for st in ws.stages.iter_mut() {
            for (side, z1, sign) in [(&mut st.lo, &st.zl, 1.0), (&mut st.up, &st.zu, -1.0)] {
                moved += move_rows(side, &st.row, &st.soft_of_row, z1, sign, s);
            }
        }
        if moved >= moved_before {
            // Diverging (degenerate rows pinned together: their multipliers come out huge
            // and of both signs, and ever more rows move): the interior point takes over.
            return Outcome::failed(it + 1);
        }
        moved_before = moved;
        if moved == 0 {
            recover_box_multipliers(ws);
            for st in ws.stages.iter_mut() {
                let rows = &st.row;
                finish_side(&mut st.lo, rows, &st.soft_of_row, &st.zl, &st.zl2, 1.0);
                finish_side(&mut st.up, rows, &st.soft_of_row, &st.zu, &st.zu2, -1.0);
            }
            let res = residuals::compute(ws);
            return Outcome {
                iterations: it + 1,
                res: (res.is_finite() && converged(&res, s)).then_some(res),
            };
        }
    }
    Outcome::failed(s.active_set_iterations)
}

impl Outcome {
    fn failed(iterations: usize) -> Self {
        Self {
            iterations,
            res: None,
        }
    }
}

/// `c` of a row on a side (`sign` 1 lower, -1 upper); masked sides give 0.
fn slack(side: &SideWs, row: f64, i: usize, sign: f64) -> f64 {
    side.mask[i] * sign * (row - side.bound_m[i])
}

/// The initial working set and multipliers (module docs).
fn guess(ws: &mut Workspace, sol: &QpSolution, tol: f64) {
    for (k, st) in ws.stages.iter_mut().enumerate() {
        row_values(st.nv, &st.dc, &st.v, &mut st.row);
        for (upper, side) in [(false, &mut st.lo), (true, &mut st.up)] {
            let (lam_prev, sig_prev, z1, sign) = if upper {
                (&sol.lam_upper[k], &sol.su[k], &st.zu, -1.0)
            } else {
                (&sol.lam_lower[k], &sol.sl[k], &st.zl, 1.0)
            };
            for i in 0..st.nc {
                side.lam[i] = 0.0;
                side.set[i] = RowSet::Free;
                if !side.active[i] {
                    continue;
                }
                let c = slack(side, st.row[i], i, sign);
                let js = st.soft_of_row[i];
                let lam = if lam_prev[i].is_finite() {
                    lam_prev[i]
                } else {
                    0.0
                };
                if js != HARD && sig_prev[js].is_finite() && sig_prev[js] > tol {
                    side.set[i] = RowSet::Penalised;
                    side.lam[i] = z1[js];
                } else if lam > c.max(0.0) {
                    side.set[i] = RowSet::Pinned;
                    side.lam[i] = lam;
                } else if c < -tol {
                    side.set[i] = RowSet::Pinned;
                }
            }
        }
    }
}

/// Row weights of the working set: `rho` pinned, `Z2` penalised, 0 free; the penalised
/// rows' multiplier estimate is their L1 penalty (the linear part of the slack cost).
fn set_weights(side: &mut SideWs, soft_of_row: &[usize], z1: &[f64], z2: &[f64], rho: f64) {
    for i in 0..side.set.len() {
        side.d_eff[i] = match side.set[i] {
            RowSet::Free => 0.0,
            RowSet::Pinned => rho,
            RowSet::Penalised => {
                let js = soft_of_row[i];
                side.lam[i] = z1[js];
                z2[js]
            }
        };
    }
}

/// One Newton step on the working set's equality-constrained QP from the current
/// iterate (exact: the subproblem is quadratic), with the row terms `d_eff c` on top of
/// the stationarity residual of the current multiplier estimates; row values updated.
fn newton_step(ws: &mut Workspace) {
    residuals::stationarity_and_dynamics(ws);
    for st in ws.stages.iter_mut() {
        for (side, sign) in [(&mut st.lo, 1.0), (&mut st.up, -1.0)] {
            for i in 0..st.nc {
                side.gam[i] = side.d_eff[i] * slack(side, st.row[i], i, sign);
            }
        }
    }
    rhs_from_terms(ws);
    riccati::solve(ws, false);
    let n = ws.stages.len() - 1;
    for (k, st) in ws.stages.iter_mut().enumerate() {
        // x_0 is fixed: at stage 0 only u moves.
        let len = if k == 0 { st.nu } else { st.nv };
        for j in 0..len {
            st.v[j] += st.dv[j];
        }
        if k < n {
            for j in 0..st.nx {
                st.pi[j] += st.dpi[j];
            }
        }
        row_values(st.nv, &st.dc, &st.v, &mut st.row);
    }
}

/// Augmented-Lagrangian update of the pinned rows, `lam <- lam - rho c` (the multiplier
/// of the subproblem just solved); returns the largest `|c|` over them.
fn update_pinned(ws: &mut Workspace, rho: f64) -> f64 {
    let mut worst = 0.0_f64;
    for st in ws.stages.iter_mut() {
        for (side, sign) in [(&mut st.lo, 1.0), (&mut st.up, -1.0)] {
            for i in 0..st.nc {
                if side.set[i] == RowSet::Pinned {
                    let c = slack(side, st.row[i], i, sign);
                    side.lam[i] -= rho * c;
                    worst = worst.max(c.abs());
                }
            }
        }
    }
    worst
}

/// Moves the rows of one side whose sign conditions fail (module docs); returns how many
/// moved. Tolerances: the inequality one on `c`, the stationarity one on multipliers.
fn move_rows(
    side: &mut SideWs,
    rows: &[f64],
    soft_of_row: &[usize],
    z1: &[f64],
    sign: f64,
    s: &IpmSettings,
) -> usize {
    let (tol, tol_lam) = (s.tol_inequality, s.tol_stationarity);
    let mut moved = 0;
    for i in 0..side.set.len() {
        if !side.active[i] {
            continue;
        }
        let c = slack(side, rows[i], i, sign);
        let js = soft_of_row[i];
        match side.set[i] {
            RowSet::Free => {
                if c < -tol {
                    side.set[i] = RowSet::Pinned;
                    side.lam[i] = 0.0;
                    moved += 1;
                }
            }
            RowSet::Pinned => {
                if side.lam[i] < -tol_lam {
                    side.set[i] = RowSet::Free;
                    side.lam[i] = 0.0;
                    moved += 1;
                } else if js != HARD && side.lam[i] > z1[js] + tol_lam {
                    side.set[i] = RowSet::Penalised;
                    moved += 1;
                }
            }
            RowSet::Penalised => {
                if c > tol {
                    side.set[i] = RowSet::Pinned;
                    side.lam[i] = z1[js];
                    moved += 1;
                }
            }
        }
    }
    moved
}

/// Exact multipliers of the pinned box rows: `lam <- lam + r_z` on the row's own
/// stationarity entry (lower side; `-` upper). The penalty's estimate `lam - rho c` holds
/// the rounding of `c` times `rho` (1e-16 |row| 1e8: ~1e-8 on the stationarity); the
/// entry of the stationarity residual is exactly what is left. General rows keep the
/// estimate.
fn recover_box_multipliers(ws: &mut Workspace) {
    residuals::stationarity_and_dynamics(ws);
    for st in ws.stages.iter_mut() {
        for i in 0..st.nv.min(st.nc) {
            if st.lo.set[i] == RowSet::Pinned {
                st.lo.lam[i] += st.r_z[i];
            } else if st.up.set[i] == RowSet::Pinned {
                st.up.lam[i] -= st.r_z[i];
            }
        }
    }
}

/// Writes the working set's solution in the interior-point form: slacks `t`, `sig`
/// and multipliers `lam`, `nu` that satisfy complementarity exactly, so that the
/// residuals measure stationarity and feasibility only.
fn finish_side(
    side: &mut SideWs,
    rows: &[f64],
    soft_of_row: &[usize],
    z1: &[f64],
    z2: &[f64],
    sign: f64,
) {
    for i in 0..side.set.len() {
        let js = soft_of_row[i];
        let soft = js != HARD;
        if !side.active[i] {
            side.t[i] = 1.0;
            side.lam[i] = 0.0;
            if soft {
                side.sig[js] = 0.0;
                side.nu[js] = z1[js];
            }
            continue;
        }
        let c = slack(side, rows[i], i, sign);
        match side.set[i] {
            RowSet::Free => {
                side.t[i] = c.max(0.0);
                side.lam[i] = 0.0;
                if soft {
                    side.sig[js] = 0.0;
                    side.nu[js] = z1[js];
                }
            }
            RowSet::Pinned => {
                side.t[i] = 0.0;
                side.lam[i] = side.lam[i].max(0.0);
                if soft {
                    side.lam[i] = side.lam[i].min(z1[js]);
                    side.sig[js] = 0.0;
                    side.nu[js] = z1[js] - side.lam[i];
                }
            }
            RowSet::Penalised => {
                let sig = (-c).max(0.0);
                side.sig[js] = sig;
                side.t[i] = 0.0;
                side.lam[i] = z1[js] + z2[js] * sig;
                side.nu[js] = 0.0;
            }
        }
    }
}

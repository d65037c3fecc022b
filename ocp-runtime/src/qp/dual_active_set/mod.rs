//! A dual active-set QP solver on the fully condensed problem (in the spirit of DAQP and
//! of Goldfarb and Idnani's method), warm-started from the previous working set.
//!
//! The states are eliminated (`condense.rs`): `min 1/2 u' H u + f' u` over the stacked
//! inputs, every bound and general row `lb <= a' u + c <= ub`. With `H = L L'` and the
//! scaled rows `mt = sigma L^{-1} a` (`sigma` the held side), the dual of the working set
//! `W` is the small positive definite system `(M_WW + Delta) lambda = rhs`, `M = mt' mt`,
//! factored as `L D L'` and updated as rows enter and leave (`working_set.rs`). The method
//! is a primal active-set method on the dual, as DAQP's:
//!
//! 1. solve the working set's dual system for `lambda*`;
//! 2. if some multiplier leaves its range, step towards `lambda*` until the first one
//!    reaches its limit and drop that row (or change its mode, see below); go to 1;
//! 3. otherwise the primal point `u = -L^{-T} (v + sum lambda_j mt_j)` (`v = L^{-1} f`)
//!    is optimal for `W`; add the most violated row, or stop when none is violated
//!    beyond `primal_tol`.
//!
//! A row that depends linearly on the working set gives a zero pivot; the multipliers
//! then move along the dual direction that leaves the primal point unchanged until one
//! reaches its limit (that row leaves), and infeasibility shows as a direction no
//! multiplier limits.
//!
//! Soft rows (L1 penalty `rho`, L2 penalty `w` on the slack) need no slack variables:
//! the slack is eliminated in the dual, where it bounds the multiplier. A soft row held
//! at its bound has `0 <= lambda <= rho`; at `rho` it becomes *violated*: with `w > 0`
//! it stays in `W` with `lambda >= rho` and `Delta = 1 / w` (its slack is
//! `(lambda - rho) / w`), with `w = 0` it leaves `W` with its multiplier fixed at `rho`
//! (its term moves into `v`).
//!
//! Cost per solve: the condensing (`O(N^2 nx^2 nu)`), one Cholesky factorisation of the
//! `N nu`-square `H`, and per working-set change a triangular solve and `O(|W|^2)`
//! factor work plus one simulation of the rows. Warm-started along a trajectory, a few
//! changes per solve are typical. Nothing allocates after construction.
//!
//! The multipliers and costates of the returned solution are exact for the working set
//! (costates by the backward recursion of the stationarity in `x`), so the solution
//! passes [`super::kkt_residuals`] like the interior-point one.

// Index loops mirror the stage/row notation.
#![allow(clippy::needless_range_loop)]

mod settings;
mod solution;
mod working_set;

use std::time::Instant;

use super::condensing::Condensed;
use super::residuals::data_but_x0_usable;
use super::{OcpQp, QpDims, QpInfo, QpSolution, QpSolver, QpStatus, SolverError};
use crate::linalg::all_finite;
pub use settings::DasSettings;
use working_set::{Mode, WorkingSet};

use crate::linalg::dense;
use crate::linalg::kernels::axpy;

/// Components of a dual direction below this fraction of its largest are rounding, and
/// do not limit a step along it.
const DIRECTION_FLOOR: f64 = 1e-12;
/// A previous multiplier at most this enters no warm-start working set.
const WARM_MULTIPLIER_MIN: f64 = 1e-9;
/// A soft row's previous multiplier within this relative distance of its penalty counts
/// as at the penalty in a warm start.
const WARM_PENALTY_REL: f64 = 1e-9;

/// One constraint side that can be held: row `i` (HPIPM numbering) of stage `k`.
#[derive(Debug, Clone, Copy)]
struct Row {
    k: usize,
    i: usize,
    lb: f64,
    ub: f64,
    /// Position in `soft_idx[k]` for a soft row.
    soft: Option<usize>,
    /// Offset `c` of the row as `a' u + c` (set when the row's vector is formed).
    c0: f64,
}

impl Row {
    /// The bound of side `sigma` (+1: upper, -1: lower).
    fn bound(&self, sigma: f64) -> f64 {
        if sigma > 0.0 {
            self.ub
        } else {
            self.lb
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum RowState {
    Out,
    Working,
    /// A soft row violated on side `sigma` with its multiplier at `rho` (an L1-only row
    /// whose slack is positive, or any soft row at the kink `lambda = rho`, slack zero).
    AtPenalty {
        sigma: f64,
        rho: f64,
    },
}

/// What limits a step of the multipliers.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Limit {
    /// Entry `j` reaches the lower end of its range.
    Lower(usize),
    /// Entry `j` reaches the upper end of its range.
    Upper(usize),
}

/// Failure of a solve (the status to report).
type Fail = QpStatus;

/// The dual active-set solver for [`OcpQp`] (see the module docs).
#[derive(Debug, Clone)]
pub struct DualActiveSet {
    settings: DasSettings,
    dims: QpDims,
    cond: Condensed,
    ws: WorkingSet,
    rows: Vec<Row>,
    state: Vec<RowState>,
    /// Row values at the current primal point.
    val: Vec<f64>,
    /// `v = L^{-1} f` plus the terms of the rows at their penalty.
    vu: Vec<f64>,
    u: Vec<f64>,
    a: Vec<f64>,
    mt: Vec<f64>,
    lam_star: Vec<f64>,
    dir: Vec<f64>,
    x: Vec<f64>,
    /// General-row values per stage (`ng_max` each).
    gval: Vec<f64>,
    ng_max: usize,
    /// The outcome of [`QpSolver::prepare`] for the next solve (rows, condensed Hessian
    /// and its factor), if it ran.
    prepared: Option<Result<(), QpStatus>>,
}

impl DualActiveSet {
    /// Allocates the solver for QPs of dimensions `dims`.
    pub fn new(dims: &QpDims, settings: DasSettings) -> Result<Self, SolverError> {
        settings.validate()?;
        dims.validate()?;
        let n = dims.n * dims.nu;
        let m: usize = (0..=dims.n).map(|k| dims.rows_at(k)).sum();
        let ng_max = dims.ng.iter().copied().max().unwrap_or(0);
        let n_soft: usize = dims.soft_idx.iter().map(Vec::len).sum();
        Ok(Self {
            settings,
            dims: dims.clone(),
            cond: Condensed::new(dims),
            // At most n independent rows without regularisation, plus the soft rows that
            // can be held violated with one.
            ws: WorkingSet::new(n, m.min(n + n_soft)),
            rows: Vec::with_capacity(m),
            state: Vec::with_capacity(m),
            val: vec![0.0; m],
            vu: vec![0.0; n],
            u: vec![0.0; n],
            a: vec![0.0; n],
            mt: vec![0.0; n],
            lam_star: vec![0.0; m],
            dir: vec![0.0; m],
            x: vec![0.0; (dims.n + 1) * dims.nx],
            gval: vec![0.0; (dims.n + 1) * ng_max],
            ng_max,
            prepared: None,
        })
    }

    /// The settings.
    pub fn settings(&self) -> &DasSettings {
        &self.settings
    }

    /// The table of rows with a finite side (stage-0 state rows excluded: x0 is fixed);
    /// false when a hard row has a side no point meets (`lb > ub`, `lb = +inf`,
    /// `ub = -inf`). A soft row's impossible side is left out (its slack covers any gap
    /// to the other side).
    fn build_rows(&mut self, qp: &OcpQp) -> bool {
        self.rows.clear();
        self.state.clear();
        let d = &qp.dims;
        for k in 0..=d.n {
            let nu = d.nu_at(k);
            for i in 0..d.rows_at(k) {
                if k == 0 && i >= nu && i < nu + d.nx {
                    continue;
                }
                let (mut lb, mut ub) = qp.row_bounds(k, i);
                let soft = d.soft_idx[k].iter().position(|&s| s == i);
                if lb == f64::INFINITY || ub == f64::NEG_INFINITY || (soft.is_none() && lb > ub) {
                    if soft.is_none() {
                        return false;
                    }
                    if lb == f64::INFINITY {
                        lb = f64::NEG_INFINITY;
                    }
                    if ub == f64::NEG_INFINITY {
                        ub = f64::INFINITY;
                    }
                }
                if lb == f64::NEG_INFINITY && ub == f64::INFINITY {
                    continue;
                }
                self.rows.push(Row {
                    k,
                    i,
                    lb,
                    ub,
                    soft,
                    c0: 0.0,
                });
                self.state.push(RowState::Out);
            }
        }
        true
    }

    /// L1 and L2 penalties of side `sigma` of row `r` (soft rows only).
    fn penalties(qp: &OcpQp, row: &Row, sigma: f64) -> Option<(f64, f64)> {
        row.soft.map(|j| {
            if sigma > 0.0 {
                (qp.zu[row.k][j], qp.zu2[row.k][j])
            } else {
                (qp.zl[row.k][j], qp.zl2[row.k][j])
            }
        })
    }

    /// The mode a row enters the working set with, held at side `sigma`.
    fn entry_mode(qp: &OcpQp, row: &Row, sigma: f64) -> Mode {
        match Self::penalties(qp, row, sigma) {
            Some((rho, w)) => Mode::Tight { rho, w },
            None if row.lb == row.ub => Mode::Equality,
            None => Mode::Hard,
        }
    }

    /// Forms the scaled row `mt = sigma L^{-1} a` of row `r` into `self.mt` (and its offset).
    fn scaled_row(&mut self, qp: &OcpQp, r: usize, sigma: f64) {
        let n = self.cond.n;
        let row = self.rows[r];
        let c0 = self.cond.row(qp, row.k, row.i, &mut self.a);
        self.rows[r].c0 = c0;
        for j in 0..n {
            self.mt[j] = sigma * self.a[j];
        }
        dense::trsv_lower(self.cond.isa, &self.cond.l, n, n, &mut self.mt);
    }

    /// Right-hand side of every working-set entry for the current `vu`.
    fn set_rhs(&mut self) {
        for j in 0..self.ws.len {
            let row = &self.rows[self.ws.row[j]];
            let sigma = self.ws.sigma[j];
            let beta = row.bound(sigma);
            let (_, shift) = self.ws.mode[j].regularisation();
            self.ws.rhs[j] = sigma * (row.c0 - beta)
                - dense::dot(self.cond.isa, self.ws.mt_of(j), &self.vu)
                + shift;
        }
    }

    /// The pivot a candidate enters on, or `None` when it depends on the working set: more
    /// than n unregularised rows are dependent whatever the rounding says, and a
    /// regularised row's pivot is at least `delta` in exact arithmetic (rounding may take
    /// it below when `delta` is tiny against `M_rr`), so it always enters.
    fn entry_pivot(&self, delta: f64, piv: f64, mrr: f64) -> Option<f64> {
        if delta > 0.0 {
            return Some(piv.max(delta));
        }
        let room = self.ws.unregularised() < self.cond.n;
        (room && piv > self.settings.singular_tol * mrr.max(f64::MIN_POSITIVE)).then_some(piv)
    }

    /// Puts row `r` (its scaled row in `self.mt`) into the working set.
    fn hold(&mut self, r: usize, sigma: f64, mode: Mode, lambda: f64, pivot: (f64, f64)) {
        let mt = std::mem::take(&mut self.mt);
        self.ws.push(r, sigma, mode, lambda, &mt, pivot);
        self.mt = mt;
        self.state[r] = RowState::Working;
    }

    /// Working entry `j` leaves with its multiplier fixed at `rho` (its term joins `vu`).
    fn leave_at_penalty(&mut self, j: usize, rho: f64) -> Result<(), Fail> {
        let sigma = self.ws.sigma[j];
        axpy(rho, self.ws.mt_of(j), &mut self.vu);
        self.state[self.ws.row[j]] = RowState::AtPenalty { sigma, rho };
        self.ws.remove(j).map_err(|_| QpStatus::NumericalFailure)
    }

    /// Adds `mt` (already in `self.mt`) of row `r` at side `sigma` with multiplier `lr`,
    /// moving along the singular direction while it depends on the working set.
    /// `increase` tells whether the row wants its multiplier up (entering from outside)
    /// or down (leaving its penalty).
    fn add_row(
        &mut self,
        r: usize,
        sigma: f64,
        mut mode: Mode,
        mut lr: f64,
        increase: bool,
    ) -> Result<(), Fail> {
        let s = if increase { 1.0 } else { -1.0 };
        loop {
            let (delta, _) = mode.regularisation();
            let (piv, mrr) = self.ws.candidate_pivot(&self.mt, delta);
            if let Some(piv) = self.entry_pivot(delta, piv, mrr) {
                if self.ws.is_full() {
                    return Err(QpStatus::NumericalFailure);
                }
                self.hold(r, sigma, mode, lr, (piv, mrr));
                return Ok(());
            }
            // Dependent: lambda_W += t s p, lambda_r += t s until a multiplier reaches
            // the end of its range.
            let len = self.ws.len;
            self.ws.singular_direction(&mut self.dir[..len]);
            // Components at rounding level (relative to the direction, whose own entry is
            // 1) do not limit the step.
            let p_floor =
                DIRECTION_FLOOR * self.dir[..len].iter().fold(1.0_f64, |m, p| m.max(p.abs()));
            let mut t_max = f64::INFINITY;
            let mut limit = None;
            for j in 0..len {
                let pj = s * self.dir[j];
                if pj.abs() <= p_floor {
                    continue;
                }
                let (lo, hi) = self.ws.mode[j].range();
                let lj = self.ws.lambda[j];
                if pj < 0.0 && lo.is_finite() {
                    let t = (lj - lo).max(0.0) / -pj;
                    if t < t_max {
                        t_max = t;
                        limit = Some(Limit::Lower(j));
                    }
                } else if pj > 0.0 && hi.is_finite() {
                    let t = (hi - lj).max(0.0) / pj;
                    if t < t_max {
                        t_max = t;
                        limit = Some(Limit::Upper(j));
                    }
                }
            }
            let (lo_r, hi_r) = mode.range();
            let own = if increase {
                hi_r - lr
            } else {
                (lr - lo_r).max(0.0)
            };
            let own_limit = own.is_finite() && own <= t_max;
            if own_limit {
                t_max = own.max(0.0);
            }
            if !t_max.is_finite() {
                // Nothing limits the dual. If the dependence runs through regularised
                // (violated soft) rows and the pivot is positive, the row is not truly
                // dependent: their `Delta` keeps the system definite, and the row enters on
                // its small pivot. Otherwise the hard rows cannot all hold.
                let through_soft = (0..len).any(|j| {
                    self.dir[j].abs() > p_floor && self.ws.mode[j].regularisation().0 > 0.0
                });
                let room = self.ws.unregularised() < self.cond.n && !self.ws.is_full();
                if through_soft && piv > 0.0 && room {
                    self.hold(r, sigma, mode, lr, (piv, mrr));
                    return Ok(());
                }
                return Err(QpStatus::PrimalInfeasible);
            }
            for j in 0..len {
                self.ws.lambda[j] += t_max * s * self.dir[j];
            }
            lr += t_max * s;
            if own_limit {
                match mode {
                    Mode::Tight { rho, w } if increase => {
                        if w > 0.0 {
                            mode = Mode::Violated { rho, w };
                            lr = rho;
                        } else {
                            // Leaves at its penalty: its term joins v.
                            axpy(rho, &self.mt, &mut self.vu);
                            self.state[r] = RowState::AtPenalty { sigma, rho };
                            return Ok(());
                        }
                    }
                    _ => {
                        // Down to zero: the row stays out.
                        self.state[r] = RowState::Out;
                        return Ok(());
                    }
                }
            } else {
                self.apply_limit(limit.expect("finite step has a limit"))?;
            }
        }
    }

    /// A working-set multiplier reached the end of its range: drop it or change its mode.
    fn apply_limit(&mut self, limit: Limit) -> Result<(), Fail> {
        let fail = |_| QpStatus::NumericalFailure;
        match limit {
            Limit::Lower(j) => match self.ws.mode[j] {
                // Back to its bound. Without its `Delta` the row may depend on the rest of
                // the working set, so it leaves with its multiplier at `rho`; the next pass
                // re-enters it from there as a tight row if its multiplier should drop
                // below `rho`.
                Mode::Violated { rho, .. } => self.leave_at_penalty(j, rho),
                _ => {
                    self.state[self.ws.row[j]] = RowState::Out;
                    self.ws.remove(j).map_err(fail)
                }
            },
            Limit::Upper(j) => match self.ws.mode[j] {
                Mode::Tight { rho, w } if w > 0.0 => {
                    self.ws.lambda[j] = rho;
                    self.ws.set_mode(j, Mode::Violated { rho, w }).map_err(fail)
                }
                Mode::Tight { rho, .. } => self.leave_at_penalty(j, rho),
                _ => Err(QpStatus::NumericalFailure),
            },
        }
    }

    /// Primal point of the current multipliers, the states and every row's value.
    fn primal(&mut self, qp: &OcpQp) {
        let n = self.cond.n;
        let (nn, nx, nu) = (qp.dims.n, qp.dims.nx, qp.dims.nu);
        self.u.copy_from_slice(&self.vu);
        for j in 0..self.ws.len {
            axpy(self.ws.lambda[j], self.ws.mt_of(j), &mut self.u);
        }
        dense::trsv_lower_t(self.cond.isa, &self.cond.l, n, n, &mut self.u);
        for v in self.u.iter_mut() {
            *v = -*v;
        }
        self.x[..nx].copy_from_slice(qp.x0.as_slice());
        let isa = self.cond.isa;
        for k in 0..nn {
            let (xk, xk1) = self.x.split_at_mut((k + 1) * nx);
            let xk = &xk[k * nx..];
            let xk1 = &mut xk1[..nx];
            xk1.copy_from_slice(qp.b_offset[k].as_slice());
            dense::gemv_add(isa, nx, nx, qp.a[k].as_slice(), nx, xk, xk1);
            let uk = &self.u[k * nu..(k + 1) * nu];
            dense::gemv_add(isa, nx, nu, qp.b[k].as_slice(), nx, uk, xk1);
        }
        // General rows of every stage at once, then each row's value by a pick.
        for k in 0..=nn {
            let ng = qp.dims.ng[k];
            if ng == 0 {
                continue;
            }
            let g = &mut self.gval[k * self.ng_max..k * self.ng_max + ng];
            g.fill(0.0);
            dense::gemv_add(
                isa,
                ng,
                nx,
                qp.c[k].as_slice(),
                ng,
                &self.x[k * nx..(k + 1) * nx],
                g,
            );
            let nuk = qp.dims.nu_at(k);
            if nuk > 0 {
                dense::gemv_add(
                    isa,
                    ng,
                    nuk,
                    qp.d[k].as_slice(),
                    ng,
                    &self.u[k * nu..(k + 1) * nu],
                    g,
                );
            }
        }
        for (r, row) in self.rows.iter().enumerate() {
            let (k, i) = (row.k, row.i);
            let nuk = qp.dims.nu_at(k);
            self.val[r] = if i < nuk {
                self.u[k * nu + i]
            } else if i < nuk + nx {
                self.x[k * nx + i - nuk]
            } else {
                self.gval[k * self.ng_max + i - nuk - nx]
            };
        }
    }

    /// Largest violation of a hard side over every row at the current point.
    fn hard_violation(&self) -> f64 {
        let mut worst: f64 = 0.0;
        for (r, row) in self.rows.iter().enumerate() {
            if row.soft.is_none() {
                let v = self.val[r];
                worst = worst.max(row.lb - v).max(v - row.ub);
            }
        }
        worst
    }

    /// Largest distance of a working multiplier outside its range.
    fn multiplier_range_violation(&self) -> f64 {
        let mut worst: f64 = 0.0;
        for j in 0..self.ws.len {
            let (lo, hi) = self.ws.mode[j].range();
            let l = self.ws.lambda[j];
            worst = worst.max(lo - l).max(l - hi);
        }
        worst
    }

    /// The most violated row outside the working set (`sigma`, amount), or a row at its
    /// penalty whose slack would be negative.
    fn most_violated(&self, qp: &OcpQp) -> Option<(usize, f64, f64)> {
        let tol = self.settings.primal_tol;
        let mut best: Option<(usize, f64, f64)> = None;
        let mut consider = |r: usize, sigma: f64, amount: f64| {
            if amount > tol && best.is_none_or(|b| amount > b.2) {
                best = Some((r, sigma, amount));
            }
        };
        for (r, row) in self.rows.iter().enumerate() {
            let v = self.val[r];
            match self.state[r] {
                RowState::Working => {}
                RowState::Out => {
                    for (sigma, amount) in [(-1.0, row.lb - v), (1.0, v - row.ub)] {
                        if amount > tol {
                            let counts = match Self::penalties(qp, row, sigma) {
                                Some((rho, w)) => rho > 0.0 || w > 0.0,
                                None => true,
                            };
                            if counts {
                                consider(r, sigma, amount);
                            }
                        }
                    }
                }
                RowState::AtPenalty { sigma, .. } => {
                    // Over-penalised (its slack would be negative), or, with an L2
                    // penalty, violated by more than a zero slack allows.
                    let excess = sigma * (v - row.bound(sigma));
                    let w = Self::penalties(qp, row, sigma).map_or(0.0, |p| p.1);
                    consider(r, sigma, if w > 0.0 { excess.abs() } else { -excess });
                }
            }
        }
        best
    }

    /// Builds the working set of a warm start from the previous multipliers.
    fn warm_start(&mut self, qp: &OcpQp, prev: &QpSolution) -> Result<(), Fail> {
        for r in 0..self.rows.len() {
            if self.state[r] != RowState::Out {
                continue;
            }
            let row = self.rows[r];
            let (ll, lu) = (prev.lam_lower[row.k][row.i], prev.lam_upper[row.k][row.i]);
            let (sigma, lam) = if lu > ll { (1.0, lu) } else { (-1.0, ll) };
            if lam.is_nan() || lam <= WARM_MULTIPLIER_MIN || !row.bound(sigma).is_finite() {
                continue;
            }
            let mut mode = Self::entry_mode(qp, &row, sigma);
            if let Mode::Tight { rho, w } = mode {
                let slack = row.soft.map_or(0.0, |j| {
                    if sigma > 0.0 {
                        prev.su[row.k][j]
                    } else {
                        prev.sl[row.k][j]
                    }
                });
                if lam >= rho * (1.0 - WARM_PENALTY_REL) && slack > self.settings.primal_tol {
                    if w > 0.0 {
                        mode = Mode::Violated { rho, w };
                    } else {
                        self.scaled_row(qp, r, sigma);
                        axpy(rho, &self.mt, &mut self.vu);
                        self.state[r] = RowState::AtPenalty { sigma, rho };
                        continue;
                    }
                }
            }
            if self.ws.is_full() {
                break;
            }
            self.scaled_row(qp, r, sigma);
            let (delta, _) = mode.regularisation();
            let (piv, mrr) = self.ws.candidate_pivot(&self.mt, delta);
            if let Some(piv) = self.entry_pivot(delta, piv, mrr) {
                let (lo, hi) = mode.range();
                self.hold(r, sigma, mode, lam.clamp(lo, hi), (piv, mrr));
            }
        }
        Ok(())
    }

    /// The active-set iterations; returns the number of working-set changes.
    fn iterate(&mut self, qp: &OcpQp) -> Result<(QpStatus, usize), Fail> {
        let dual_tol = self.settings.dual_tol;
        for it in 0..self.settings.max_iterations {
            self.set_rhs();
            let len = self.ws.len;
            self.ws.solve(&mut self.lam_star[..len]);
            // Ratio test towards lambda*.
            let mut alpha = 1.0;
            let mut limit = None;
            for j in 0..len {
                let (lo, hi) = self.ws.mode[j].range();
                let (l, ls) = (self.ws.lambda[j], self.lam_star[j]);
                if ls < lo - dual_tol {
                    let a = ((l - lo) / (l - ls)).clamp(0.0, 1.0);
                    if a < alpha || limit.is_none() {
                        alpha = a.min(alpha);
                        limit = Some(Limit::Lower(j));
                    }
                } else if ls > hi + dual_tol {
                    let a = ((hi - l) / (ls - l)).clamp(0.0, 1.0);
                    if a < alpha || limit.is_none() {
                        alpha = a.min(alpha);
                        limit = Some(Limit::Upper(j));
                    }
                }
            }
            if let Some(limit) = limit {
                for j in 0..len {
                    let l = &mut self.ws.lambda[j];
                    *l += alpha * (self.lam_star[j] - *l);
                }
                self.apply_limit(limit)?;
                continue;
            }
            self.ws.lambda[..len].copy_from_slice(&self.lam_star[..len]);
            self.primal(qp);
            let Some((r, sigma, _)) = self.most_violated(qp) else {
                return Ok((QpStatus::Solved, it));
            };
            let row = self.rows[r];
            match self.state[r] {
                RowState::AtPenalty { sigma, rho } => {
                    let under = sigma * (self.val[r] - row.bound(sigma)) > 0.0;
                    self.scaled_row(qp, r, sigma);
                    axpy(-rho, &self.mt, &mut self.vu);
                    let w = Self::penalties(qp, &row, sigma).map_or(0.0, |p| p.1);
                    if under {
                        // Only with w > 0: its multiplier rises above rho.
                        self.add_row(r, sigma, Mode::Violated { rho, w }, rho, true)?;
                    } else {
                        self.add_row(r, sigma, Mode::Tight { rho, w }, rho, false)?;
                    }
                }
                _ => {
                    self.scaled_row(qp, r, sigma);
                    let mode = Self::entry_mode(qp, &row, sigma);
                    self.add_row(r, sigma, mode, 0.0, true)?;
                }
            }
        }
        Ok((QpStatus::MaxIterations, self.settings.max_iterations))
    }

    /// The part of a solve that does not depend on `x0`: the data check, the table of
    /// rows, the condensed Hessian and its Cholesky factor.
    fn prepare_matrices(&mut self, qp: &OcpQp) -> Result<(), QpStatus> {
        if qp.dims != self.dims {
            return Err(QpStatus::DimensionMismatch);
        }
        if !data_but_x0_usable(qp) {
            return Err(QpStatus::NanInData);
        }
        if !self.build_rows(qp) {
            // A hard side no point can meet (lb > ub, lb = +inf or ub = -inf).
            return Err(QpStatus::PrimalInfeasible);
        }
        self.cond.build_matrices(qp);
        self.cond
            .factor(self.settings.pivot_tol)
            .map_err(|_| QpStatus::NumericalFailure)
    }
}

impl QpSolver for DualActiveSet {
    fn prepare(&mut self, qp: &OcpQp) {
        self.prepared = Some(self.prepare_matrices(qp));
    }

    fn solve(&mut self, qp: &OcpQp, sol: &mut QpSolution, warm_start: bool) -> QpInfo {
        let start = Instant::now();
        let fail = |status, start: Instant| QpInfo {
            solve_time: start.elapsed().as_secs_f64(),
            ..QpInfo::failed(status)
        };
        let prepared = self.prepared.take();
        if !sol.fits(&self.dims) {
            return fail(QpStatus::DimensionMismatch, start);
        }
        if let Err(status) = prepared.unwrap_or_else(|| self.prepare_matrices(qp)) {
            return fail(status, start);
        }
        if !all_finite(qp.x0.as_slice()) {
            return fail(QpStatus::NanInData, start);
        }
        self.cond.build_vectors(qp);
        let n = self.cond.n;
        self.vu.copy_from_slice(&self.cond.f);
        dense::trsv_lower(self.cond.isa, &self.cond.l, n, n, &mut self.vu);
        self.ws.clear();
        let run = (|| {
            // Equality rows enter like the others, once violated, on the violated side.
            if warm_start {
                self.warm_start(qp, sol)?;
            }
            self.iterate(qp)
        })();
        match run {
            Ok((mut status, it)) => {
                if status == QpStatus::MaxIterations {
                    self.primal(qp);
                }
                // Independent of the bookkeeping: every hard side of every row, working
                // ones included, and a finite point; otherwise the factorisations lost it.
                let primal = self.hard_violation();
                let finite = self.u.iter().all(|v| v.is_finite());
                if status == QpStatus::Solved
                    && (!finite || primal > 10.0 * self.settings.primal_tol)
                {
                    status = QpStatus::NumericalFailure;
                }
                if !finite {
                    return fail(status, start);
                }
                self.write_solution(qp, sol);
                QpInfo {
                    status,
                    iterations: it,
                    objective: qp.objective(sol),
                    primal_residual: primal,
                    dual_residual: self.multiplier_range_violation(),
                    // Exact by construction: working rows sit at their bound, the others
                    // have zero multipliers.
                    complementarity: 0.0,
                    solve_time: start.elapsed().as_secs_f64(),
                }
            }
            Err(status) => fail(status, start),
        }
    }
}

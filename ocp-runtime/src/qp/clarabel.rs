//! Clarabel backend: the stage-wise QP as one sparse conic problem, the reference solver.
//!
//! The decision vector is `z = [u_0, x_1, u_1, x_2, ..., u_{N-1}, x_N, sl_0, su_0, ..., sl_N, su_N]`
//! (`x_0` is data). Clarabel solves `min 1/2 z'Pz + q'z s.t. Az + s = b, s in K` with
//! `K = {0}^(N nx) x R_+^m`:
//!
//! - zero cone: the dynamics `x_{k+1} - A_k x_k - B_k u_k = b_k` (`A_0 x_0` moved into `b`);
//! - nonnegative cone, for every constraint row `g` of every stage (HPIPM numbering) and
//!   both sides: `-g(z) - sl <= -lb` and `g(z) - su <= ub` (the slack only on soft rows),
//!   then `-sl <= 0`, `-su <= 0` for every soft row.
//!
//! The sparsity pattern is fixed by the dimensions alone (dense `A_k, B_k, C_k, D_k`, `Q_k`,
//! `R_k`, `S_k` blocks, zeros stored), so new data are written in place with Clarabel's
//! data updaters (presolve and zero dropping are off). A side with an infinite bound keeps
//! its row with zero coefficients and right-hand side 1 (`0 <= 1`, always strictly
//! satisfied, multiplier driven to 0); the state-bound rows of stage 0 are not built.
//! Clarabel equilibrates once, on the first solve; later data reuse that scaling.
//!
//! Multipliers follow [`QpSolution`]'s convention: `lam_lower, lam_upper` are the duals of
//! the two inequality rows, and `pi_k = -y_k` for the dual `y_k` of the dynamics rows
//! (Clarabel's Lagrangian is `f + y'(Az - b)`).

// Index loops mirror the stage/row/column notation of the formulation.
#![allow(clippy::needless_range_loop)]

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

use super::residuals::{data_is_usable, kkt_residuals, KktResiduals};
use super::{OcpQp, QpDims, QpError, QpInfo, QpSolution, QpSolver, QpStatus};

/// Settings of the Clarabel backend, passed through to Clarabel.
#[derive(Debug, Clone, PartialEq)]
pub struct ClarabelSettings {
    /// Iteration cap. Default 200.
    pub max_iter: u32,
    /// Absolute and relative duality-gap tolerance. Default 1e-10 (tighter than
    /// Clarabel's 1e-8: this backend is the reference).
    pub tol_gap: f64,
    /// Primal and dual feasibility tolerance. Default 1e-10.
    pub tol_feas: f64,
    /// Whether Clarabel's reduced-accuracy outcome (`AlmostSolved`) counts as
    /// [`QpStatus::Solved`]. Default `false`: it is reported as `MaxIterations`.
    pub accept_almost_solved: bool,
}

impl Default for ClarabelSettings {
    fn default() -> Self {
        Self {
            max_iter: 200,
            tol_gap: 1e-10,
            tol_feas: 1e-10,
            accept_almost_solved: false,
        }
    }
}

/// Where the value of one stored entry of `P` or `A` comes from.
#[derive(Debug, Clone, Copy)]
enum Src {
    Const(f64),
    A(usize, usize, usize, f64),
    B(usize, usize, usize, f64),
    C(usize, usize, usize, f64),
    D(usize, usize, usize, f64),
    /// Symmetrised `Q_k(i, j)`.
    Q(usize, usize, usize),
    /// Symmetrised `R_k(i, j)`.
    R(usize, usize, usize),
    /// `S_k(i, j)` (row `i` of the input, column `j` of the state).
    S(usize, usize, usize),
    Zl2(usize, usize),
    Zu2(usize, usize),
}

/// The bound a row depends on: its entries are zero when that bound is infinite.
#[derive(Debug, Clone, Copy)]
struct Side {
    stage: usize,
    row: usize,
    upper: bool,
}

/// A fixed CSC pattern with the data source of every stored entry (column-major order).
#[derive(Debug, Clone)]
struct Pattern {
    m: usize,
    n: usize,
    colptr: Vec<usize>,
    rowval: Vec<usize>,
    src: Vec<(Src, Option<Side>)>,
}

impl Pattern {
    fn from_triplets(m: usize, n: usize, mut t: Vec<(usize, usize, Src, Option<Side>)>) -> Self {
        t.sort_by_key(|e| (e.1, e.0));
        let mut colptr = vec![0; n + 1];
        for e in &t {
            colptr[e.1 + 1] += 1;
        }
        for j in 0..n {
            colptr[j + 1] += colptr[j];
        }
        Self {
            m,
            n,
            colptr,
            rowval: t.iter().map(|e| e.0).collect(),
            src: t.iter().map(|e| (e.2, e.3)).collect(),
        }
    }

    fn fill(&self, qp: &OcpQp, out: &mut [f64]) {
        for (v, &(src, side)) in out.iter_mut().zip(&self.src) {
            let masked = side.is_some_and(|s| {
                let (lb, ub) = qp.row_bounds(s.stage, s.row);
                if s.upper {
                    ub.is_infinite()
                } else {
                    lb.is_infinite()
                }
            });
            *v = if masked {
                0.0
            } else {
                match src {
                    Src::Const(c) => c,
                    Src::A(k, i, j, s) => s * qp.a[k][(i, j)],
                    Src::B(k, i, j, s) => s * qp.b[k][(i, j)],
                    Src::C(k, i, j, s) => s * qp.c[k][(i, j)],
                    Src::D(k, i, j, s) => s * qp.d[k][(i, j)],
                    Src::Q(k, i, j) => 0.5 * (qp.q_hess[k][(i, j)] + qp.q_hess[k][(j, i)]),
                    Src::R(k, i, j) => 0.5 * (qp.r_hess[k][(i, j)] + qp.r_hess[k][(j, i)]),
                    Src::S(k, i, j) => qp.s_cross[k][(i, j)],
                    Src::Zl2(k, j) => qp.zl2[k][j],
                    Src::Zu2(k, j) => qp.zu2[k][j],
                }
            };
        }
    }

    fn matrix(&self, nzval: Vec<f64>) -> CscMatrix<f64> {
        CscMatrix::new(
            self.m,
            self.n,
            self.colptr.clone(),
            self.rowval.clone(),
            nzval,
        )
    }
}

/// The rows of `A z + s = b` that belong to one side of one constraint row.
#[derive(Debug, Clone, Copy)]
struct IneqRow {
    stage: usize,
    row: usize,
    /// Row index of the lower side in Clarabel's `A`.
    lower: usize,
    /// Row index of the upper side.
    upper: usize,
}

/// The Clarabel backend for [`OcpQp`]: a [`QpSolver`] built on Clarabel's sparse
/// interior-point method.
///
/// [`ClarabelQp::new`] allocates the sparsity patterns and value buffers; Clarabel itself is
/// set up on the first solve (so its equilibration sees real data) and updated in place
/// after that. Warm starting is not supported by Clarabel; the flag is ignored. As with
/// [`RiccatiIpm`](super::RiccatiIpm), `sol` is only written for `Solved` and
/// `MaxIterations`; otherwise it is left as given and the objective is NaN.
pub struct ClarabelQp {
    dims: QpDims,
    settings: ClarabelSettings,
    p: Pattern,
    a: Pattern,
    p_val: Vec<f64>,
    a_val: Vec<f64>,
    q_vec: Vec<f64>,
    b_vec: Vec<f64>,
    ineq: Vec<IneqRow>,
    /// First slack variable of each stage (`sl` then `su`, `ns_k` each).
    slack_off: Vec<usize>,
    /// First row of the slack nonnegativity rows of each stage.
    slack_row_off: Vec<usize>,
    n_eq: usize,
    solver: Option<DefaultSolver<f64>>,
}

impl std::fmt::Debug for ClarabelQp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ClarabelQp")
            .field("dims", &self.dims)
            .field("settings", &self.settings)
            .field("set_up", &self.solver.is_some())
            .finish()
    }
}

impl ClarabelQp {
    /// Builds the conic pattern for QPs of dimensions `dims`; allocates all buffers.
    pub fn new(dims: &QpDims, settings: ClarabelSettings) -> Result<Self, QpError> {
        dims.validate()?;
        let (n, nx, nu) = (dims.n, dims.nx, dims.nu);
        let u_idx = |k: usize| k * (nu + nx);
        let x_idx = |k: usize| (k - 1) * (nu + nx) + nu;
        let n_primal = n * (nu + nx);
        let mut slack_off = Vec::with_capacity(n + 1);
        let mut nvar = n_primal;
        for k in 0..=n {
            slack_off.push(nvar);
            nvar += 2 * dims.soft_idx[k].len();
        }

        // Hessian P (upper triangle).
        let mut pt = Vec::new();
        for k in 0..=n {
            if k >= 1 {
                let xo = x_idx(k);
                for j in 0..nx {
                    for i in 0..=j {
                        pt.push((xo + i, xo + j, Src::Q(k, i, j), None));
                    }
                }
            }
            if k < n {
                let uo = u_idx(k);
                for j in 0..nu {
                    for i in 0..=j {
                        pt.push((uo + i, uo + j, Src::R(k, i, j), None));
                    }
                }
                if k >= 1 {
                    // u' S x: x_k precedes u_k, so the upper triangle holds S' at (x, u).
                    let xo = x_idx(k);
                    for i in 0..nu {
                        for j in 0..nx {
                            pt.push((xo + j, uo + i, Src::S(k, i, j), None));
                        }
                    }
                }
            }
            let ns = dims.soft_idx[k].len();
            for j in 0..ns {
                let sl = slack_off[k] + j;
                pt.push((sl, sl, Src::Zl2(k, j), None));
                pt.push((sl + ns, sl + ns, Src::Zu2(k, j), None));
            }
        }
        let p = Pattern::from_triplets(nvar, nvar, pt);

        // Constraints A.
        let mut at = Vec::new();
        let n_eq = n * nx;
        for k in 0..n {
            let r0 = k * nx;
            let xn = x_idx(k + 1);
            for i in 0..nx {
                at.push((r0 + i, xn + i, Src::Const(1.0), None));
                if k >= 1 {
                    for j in 0..nx {
                        at.push((r0 + i, x_idx(k) + j, Src::A(k, i, j, -1.0), None));
                    }
                }
                for j in 0..nu {
                    at.push((r0 + i, u_idx(k) + j, Src::B(k, i, j, -1.0), None));
                }
            }
        }
        let mut row = n_eq;
        let mut ineq = Vec::new();
        for k in 0..=n {
            let nu_k = dims.nu_at(k);
            let ns = dims.soft_idx[k].len();
            for i in 0..dims.rows_at(k) {
                if k == 0 && i >= nu_k && i < nu_k + nx {
                    continue; // x_0 is fixed: its bounds are not constraints
                }
                let (lo, up) = (row, row + 1);
                row += 2;
                ineq.push(IneqRow {
                    stage: k,
                    row: i,
                    lower: lo,
                    upper: up,
                });
                let sl = Some(Side {
                    stage: k,
                    row: i,
                    upper: false,
                });
                let su = Some(Side {
                    stage: k,
                    row: i,
                    upper: true,
                });
                let mut push_g = |col: usize, src_lo: Src, src_up: Src| {
                    at.push((lo, col, src_lo, sl));
                    at.push((up, col, src_up, su));
                };
                if i < nu_k {
                    push_g(u_idx(k) + i, Src::Const(-1.0), Src::Const(1.0));
                } else if i < nu_k + nx {
                    let xo = x_idx(k) + i - nu_k;
                    push_g(xo, Src::Const(-1.0), Src::Const(1.0));
                } else {
                    let r = i - nu_k - nx;
                    if k >= 1 {
                        for j in 0..nx {
                            push_g(x_idx(k) + j, Src::C(k, r, j, -1.0), Src::C(k, r, j, 1.0));
                        }
                    }
                    for j in 0..nu_k {
                        push_g(u_idx(k) + j, Src::D(k, r, j, -1.0), Src::D(k, r, j, 1.0));
                    }
                }
                if let Some(js) = dims.soft_idx[k].iter().position(|&s| s == i) {
                    at.push((lo, slack_off[k] + js, Src::Const(-1.0), sl));
                    at.push((up, slack_off[k] + ns + js, Src::Const(-1.0), su));
                }
            }
        }
        let mut slack_row_off = Vec::with_capacity(n + 1);
        for k in 0..=n {
            slack_row_off.push(row);
            for j in 0..2 * dims.soft_idx[k].len() {
                at.push((row, slack_off[k] + j, Src::Const(-1.0), None));
                row += 1;
            }
        }
        let a = Pattern::from_triplets(row, nvar, at);
        Ok(Self {
            dims: dims.clone(),
            settings,
            p_val: vec![0.0; p.rowval.len()],
            a_val: vec![0.0; a.rowval.len()],
            q_vec: vec![0.0; nvar],
            b_vec: vec![0.0; row],
            p,
            a,
            ineq,
            slack_off,
            slack_row_off,
            n_eq,
            solver: None,
        })
    }

    fn clarabel_settings(&self) -> DefaultSettings<f64> {
        let s = &self.settings;
        DefaultSettingsBuilder::default()
            .max_iter(s.max_iter)
            .tol_gap_abs(s.tol_gap)
            .tol_gap_rel(s.tol_gap)
            .tol_feas(s.tol_feas)
            .verbose(false)
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .build()
            .unwrap_or_default()
    }

    /// Writes the values of `P, q, A, b` for `qp` into the buffers.
    fn fill(&mut self, qp: &OcpQp) {
        let (n, nx, nu) = (self.dims.n, self.dims.nx, self.dims.nu);
        let u_idx = |k: usize| k * (nu + nx);
        let x_idx = |k: usize| (k - 1) * (nu + nx) + nu;
        self.p.fill(qp, &mut self.p_val);
        self.a.fill(qp, &mut self.a_val);
        for k in 0..n {
            for i in 0..nu {
                let mut v = qp.r_grad[k][i];
                if k == 0 {
                    v += (0..nx)
                        .map(|j| qp.s_cross[0][(i, j)] * qp.x0[j])
                        .sum::<f64>();
                }
                self.q_vec[u_idx(k) + i] = v;
            }
            for i in 0..nx {
                self.q_vec[x_idx(k + 1) + i] = qp.q_grad[k + 1][i];
                let mut v = qp.b_offset[k][i];
                if k == 0 {
                    v += (0..nx).map(|j| qp.a[0][(i, j)] * qp.x0[j]).sum::<f64>();
                }
                self.b_vec[k * nx + i] = v;
            }
        }
        for k in 0..=n {
            let ns = self.dims.soft_idx[k].len();
            for j in 0..ns {
                self.q_vec[self.slack_off[k] + j] = qp.zl[k][j];
                self.q_vec[self.slack_off[k] + ns + j] = qp.zu[k][j];
            }
            for j in 0..2 * ns {
                self.b_vec[self.slack_row_off[k] + j] = 0.0;
            }
        }
        for r in &self.ineq {
            let (lb, ub) = qp.row_bounds(r.stage, r.row);
            let nu_k = self.dims.nu_at(r.stage);
            // At stage 0 the general rows see C_0 x_0 as a constant.
            let shift = if r.stage == 0 && r.row >= nu_k + nx {
                let g = r.row - nu_k - nx;
                (0..nx).map(|j| qp.c[0][(g, j)] * qp.x0[j]).sum::<f64>()
            } else {
                0.0
            };
            self.b_vec[r.lower] = if lb.is_infinite() { 1.0 } else { shift - lb };
            self.b_vec[r.upper] = if ub.is_infinite() { 1.0 } else { ub - shift };
        }
    }

    fn cones(&self) -> Vec<SupportedConeT<f64>> {
        vec![
            SupportedConeT::ZeroConeT(self.n_eq),
            SupportedConeT::NonnegativeConeT(self.a.m - self.n_eq),
        ]
    }

    fn map_status(&self, s: SolverStatus) -> QpStatus {
        match s {
            SolverStatus::Solved => QpStatus::Solved,
            SolverStatus::AlmostSolved if self.settings.accept_almost_solved => QpStatus::Solved,
            SolverStatus::AlmostSolved | SolverStatus::MaxIterations | SolverStatus::MaxTime => {
                QpStatus::MaxIterations
            }
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                QpStatus::PrimalInfeasible
            }
            SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => {
                QpStatus::DualInfeasible
            }
            SolverStatus::NumericalError
            | SolverStatus::InsufficientProgress
            | SolverStatus::CallbackTerminated
            | SolverStatus::Unsolved => QpStatus::NumericalFailure,
        }
    }

    /// Copies Clarabel's primal and dual solution into `sol`.
    fn extract(&self, qp: &OcpQp, x: &[f64], y: &[f64], sol: &mut QpSolution) {
        let (n, nx, nu) = (self.dims.n, self.dims.nx, self.dims.nu);
        let u_idx = |k: usize| k * (nu + nx);
        let x_idx = |k: usize| (k - 1) * (nu + nx) + nu;
        sol.x[0].copy_from(&qp.x0);
        for k in 0..n {
            for i in 0..nu {
                sol.u[k][i] = x[u_idx(k) + i];
            }
            for i in 0..nx {
                sol.x[k + 1][i] = x[x_idx(k + 1) + i];
                sol.pi[k][i] = -y[k * nx + i];
            }
        }
        for k in 0..=n {
            sol.lam_lower[k].fill(0.0);
            sol.lam_upper[k].fill(0.0);
            let ns = self.dims.soft_idx[k].len();
            for j in 0..ns {
                sol.sl[k][j] = x[self.slack_off[k] + j].max(0.0);
                sol.su[k][j] = x[self.slack_off[k] + ns + j].max(0.0);
            }
        }
        for r in &self.ineq {
            let (lb, ub) = qp.row_bounds(r.stage, r.row);
            if lb.is_finite() {
                sol.lam_lower[r.stage][r.row] = y[r.lower].max(0.0);
            }
            if ub.is_finite() {
                sol.lam_upper[r.stage][r.row] = y[r.upper].max(0.0);
            }
        }
    }
}

impl QpSolver for ClarabelQp {
    fn solve(&mut self, qp: &OcpQp, sol: &mut QpSolution, _warm_start: bool) -> QpInfo {
        let start = std::time::Instant::now();
        if qp.dims != self.dims || !sol.fits(&self.dims) {
            return QpInfo::failed(QpStatus::DimensionMismatch);
        }
        if !data_is_usable(qp) {
            return QpInfo::failed(QpStatus::NanInData);
        }
        self.fill(qp);
        let updated = match self.solver.as_mut() {
            Some(s) => s
                .update_P(&self.p_val)
                .and_then(|_| s.update_A(&self.a_val))
                .and_then(|_| s.update_q(&self.q_vec))
                .and_then(|_| s.update_b(&self.b_vec))
                .is_ok(),
            None => false,
        };
        if !updated {
            let p = self.p.matrix(self.p_val.clone());
            let a = self.a.matrix(self.a_val.clone());
            match DefaultSolver::new(
                &p,
                &self.q_vec,
                &a,
                &self.b_vec,
                &self.cones(),
                self.clarabel_settings(),
            ) {
                Ok(s) => self.solver = Some(s),
                Err(_) => return QpInfo::failed(QpStatus::NumericalFailure),
            }
        }
        let Some(solver) = self.solver.as_mut() else {
            return QpInfo::failed(QpStatus::NumericalFailure);
        };
        solver.solve();
        let status = solver.solution.status;
        let iterations = solver.solution.iterations as usize;
        let (x, y) = (
            std::mem::take(&mut solver.solution.x),
            std::mem::take(&mut solver.solution.z),
        );
        let qp_status = self.map_status(status);
        let usable = matches!(qp_status, QpStatus::Solved | QpStatus::MaxIterations)
            && x.iter().chain(y.iter()).all(|v| v.is_finite());
        if usable {
            self.extract(qp, &x, &y, sol);
        }
        if let Some(s) = self.solver.as_mut() {
            s.solution.x = x;
            s.solution.z = y;
        }
        let res = if usable {
            kkt_residuals(qp, sol)
        } else {
            KktResiduals {
                primal: f64::NAN,
                dual: f64::NAN,
                complementarity: f64::NAN,
                complementarity_mean: f64::NAN,
            }
        };
        QpInfo {
            status: qp_status,
            iterations,
            objective: if usable { qp.objective(sol) } else { f64::NAN },
            primal_residual: res.primal,
            dual_residual: res.dual,
            complementarity: res.complementarity_mean,
            solve_time: start.elapsed().as_secs_f64(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// min 1/2 (x_1^2 + u_0^2), x_1 = x_0 + u_0, x_0 = 1: u_0 = -1/2, x_1 = 1/2.
    #[test]
    fn scalar_lq_matches_closed_form() {
        let dims = QpDims::new(1, 1, 1);
        let mut qp = OcpQp::new(dims.clone()).unwrap();
        qp.a[0][(0, 0)] = 1.0;
        qp.b[0][(0, 0)] = 1.0;
        qp.r_hess[0][(0, 0)] = 1.0;
        qp.q_hess[1][(0, 0)] = 1.0;
        qp.x0[0] = 1.0;
        let mut s = ClarabelQp::new(&dims, ClarabelSettings::default()).unwrap();
        let mut sol = QpSolution::new(&dims);
        let info = s.solve(&qp, &mut sol, false);
        assert_eq!(info.status, QpStatus::Solved);
        assert!((sol.u[0][0] + 0.5).abs() < 1e-8);
        assert!((sol.x[1][0] - 0.5).abs() < 1e-8);
        // pi_0 = dV/dx_1 = x_1.
        assert!((sol.pi[0][0] - 0.5).abs() < 1e-7);

        // Same solver, updated in place: the bound u_0 >= -0.2 becomes active.
        qp.lbu[0][0] = -0.2;
        let info = s.solve(&qp, &mut sol, false);
        assert_eq!(info.status, QpStatus::Solved);
        assert!((sol.u[0][0] + 0.2).abs() < 1e-8);
        // Stationarity: u + pi - lam = 0 with pi = x_1 = 0.8.
        assert!((sol.lam_lower[0][0] - 0.6).abs() < 1e-7);
        assert!(info.dual_residual < 1e-7 && info.primal_residual < 1e-7);
    }

    #[test]
    fn soft_bound_uses_slack_and_hard_bound_is_infeasible() {
        let mut dims = QpDims::new(1, 1, 1);
        dims.soft_idx[1] = vec![0]; // state bound of x_1
        let mut qp = OcpQp::new(dims.clone()).unwrap();
        qp.a[0][(0, 0)] = 1.0;
        qp.b[0][(0, 0)] = 1.0;
        qp.r_hess[0][(0, 0)] = 1.0;
        qp.x0[0] = 5.0;
        qp.lbu[0][0] = -1.0;
        qp.ubu[0][0] = 1.0;
        qp.ubx[1][0] = 2.0; // x_1 >= 4 whatever u_0: needs slack 2
        qp.zu[1][0] = 10.0;
        qp.zl[1][0] = 10.0;
        let mut s = ClarabelQp::new(&dims, ClarabelSettings::default()).unwrap();
        let mut sol = QpSolution::new(&dims);
        let info = s.solve(&qp, &mut sol, false);
        assert_eq!(info.status, QpStatus::Solved);
        assert!((sol.u[0][0] + 1.0).abs() < 1e-7);
        assert!((sol.su[1][0] - 2.0).abs() < 1e-7);
        assert!((sol.lam_upper[1][0] - 10.0).abs() < 1e-6);

        let dims_hard = QpDims::new(1, 1, 1);
        let mut hard = OcpQp::new(dims_hard.clone()).unwrap();
        hard.a[0][(0, 0)] = 1.0;
        hard.b[0][(0, 0)] = 1.0;
        hard.r_hess[0][(0, 0)] = 1.0;
        hard.x0[0] = 5.0;
        hard.lbu[0][0] = -1.0;
        hard.ubu[0][0] = 1.0;
        hard.ubx[1][0] = 2.0;
        let mut s = ClarabelQp::new(&dims_hard, ClarabelSettings::default()).unwrap();
        let mut sol = QpSolution::new(&dims_hard);
        assert_eq!(
            s.solve(&hard, &mut sol, false).status,
            QpStatus::PrimalInfeasible
        );
        hard.x0[0] = f64::NAN;
        assert_eq!(s.solve(&hard, &mut sol, false).status, QpStatus::NanInData);
    }
}

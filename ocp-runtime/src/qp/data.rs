//! Problem data, solution and outcome types of the stage-wise QP (see the module docs).

use nalgebra::{DMatrix, DVector};

/// A solver setting out of its allowed range (every solver's settings report this).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{solver} setting `{name}` = {value} is invalid: {allowed}")]
pub struct SettingError {
    /// The solver whose settings these are (`"Riccati IPM"`, `"dual active set"`).
    pub solver: &'static str,
    /// Name of the setting (a field of the settings struct, or a relation of two).
    pub name: &'static str,
    /// The value given (for a count, as a float).
    pub value: f64,
    /// What is allowed.
    pub allowed: &'static str,
}

/// Why a QP solver could not be constructed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolverError {
    /// The QP dimensions are invalid.
    #[error(transparent)]
    Dims(#[from] QpError),
    /// A setting is out of range.
    #[error(transparent)]
    Setting(#[from] SettingError),
}

/// Misuse of the QP types: wrong dimensions or indices, caught at construction.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum QpError {
    /// A dimension is not allowed (for example a zero horizon).
    #[error("invalid QP dimension: {0}")]
    InvalidDimension(String),
    /// A soft-constraint index does not name a constraint row of its stage.
    #[error("stage {stage}: soft constraint index {index} is out of range (stage has {rows} constraint rows)")]
    SoftIndexOutOfRange {
        /// Stage of the offending index.
        stage: usize,
        /// The index given.
        index: usize,
        /// Number of constraint rows of the stage (`nu + nx + ng`, or `nx + ng` at N).
        rows: usize,
    },
}

/// Sizes of an [`OcpQp`]: horizon, state and input sizes (constant over the stages), the
/// number of general constraints and the soft rows of every stage.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct QpDims {
    /// Horizon length N (number of intervals), at least 1.
    pub n: usize,
    /// State size.
    pub nx: usize,
    /// Input size.
    pub nu: usize,
    /// General constraints per stage, `N + 1` entries.
    pub ng: Vec<usize>,
    /// Soft rows per stage, `N + 1` lists of constraint-row indices (see module docs).
    pub soft_idx: Vec<Vec<usize>>,
}

impl QpDims {
    /// Dimensions with no general and no soft constraints.
    pub fn new(n: usize, nx: usize, nu: usize) -> Self {
        Self {
            n,
            nx,
            nu,
            ng: vec![0; n + 1],
            soft_idx: vec![Vec::new(); n + 1],
        }
    }

    /// Number of input variables at stage `k` (`nu` for `k < N`, 0 at `N`).
    pub fn nu_at(&self, k: usize) -> usize {
        if k < self.n {
            self.nu
        } else {
            0
        }
    }

    /// Number of constraint rows at stage `k`: input bounds, state bounds, general rows.
    pub fn rows_at(&self, k: usize) -> usize {
        self.nu_at(k) + self.nx + self.ng[k]
    }

    /// Checks sizes and soft indices.
    pub fn validate(&self) -> Result<(), QpError> {
        if self.n == 0 {
            return Err(QpError::InvalidDimension(
                "horizon N must be at least 1".into(),
            ));
        }
        if self.nx == 0 {
            return Err(QpError::InvalidDimension("nx must be at least 1".into()));
        }
        if self.ng.len() != self.n + 1 {
            return Err(QpError::InvalidDimension(format!(
                "ng has {} entries, expected N + 1 = {}",
                self.ng.len(),
                self.n + 1
            )));
        }
        if self.soft_idx.len() != self.n + 1 {
            return Err(QpError::InvalidDimension(format!(
                "soft_idx has {} entries, expected N + 1 = {}",
                self.soft_idx.len(),
                self.n + 1
            )));
        }
        for (k, idx) in self.soft_idx.iter().enumerate() {
            let rows = self.rows_at(k);
            for &i in idx {
                if i >= rows {
                    return Err(QpError::SoftIndexOutOfRange {
                        stage: k,
                        index: i,
                        rows,
                    });
                }
            }
            let mut sorted = idx.clone();
            sorted.sort_unstable();
            sorted.dedup();
            if sorted.len() != idx.len() {
                return Err(QpError::InvalidDimension(format!(
                    "stage {k}: soft_idx lists a row twice"
                )));
            }
        }
        Ok(())
    }
}

/// The stage-wise OCP QP (see the module docs for the formulation).
///
/// Vectors indexed by stage have `N` entries for inputs and dynamics (`k = 0..N-1`) and
/// `N + 1` for states (`k = 0..N`). The state bounds at `k = 0` are ignored: `x0` is fixed.
#[derive(Debug, Clone)]
pub struct OcpQp {
    /// Dimensions the data were allocated for.
    pub dims: QpDims,
    /// Fixed initial state (nx).
    pub x0: DVector<f64>,
    /// Dynamics `A_k` (nx x nx), `N` entries.
    pub a: Vec<DMatrix<f64>>,
    /// Dynamics `B_k` (nx x nu), `N` entries.
    pub b: Vec<DMatrix<f64>>,
    /// Dynamics offsets `b_k` (nx), `N` entries.
    pub b_offset: Vec<DVector<f64>>,
    /// State Hessians `Q_k` (nx x nx, symmetric), `N + 1` entries (`Q_N` terminal).
    pub q_hess: Vec<DMatrix<f64>>,
    /// Input Hessians `R_k` (nu x nu, symmetric), `N` entries.
    pub r_hess: Vec<DMatrix<f64>>,
    /// Cross terms `S_k` (nu x nx), `N` entries.
    pub s_cross: Vec<DMatrix<f64>>,
    /// State gradients `q_k` (nx), `N + 1` entries.
    pub q_grad: Vec<DVector<f64>>,
    /// Input gradients `r_k` (nu), `N` entries.
    pub r_grad: Vec<DVector<f64>>,
    /// Input lower bounds (nu), `N` entries.
    pub lbu: Vec<DVector<f64>>,
    /// Input upper bounds (nu), `N` entries.
    pub ubu: Vec<DVector<f64>>,
    /// State lower bounds (nx), `N + 1` entries (entry 0 ignored).
    pub lbx: Vec<DVector<f64>>,
    /// State upper bounds (nx), `N + 1` entries (entry 0 ignored).
    pub ubx: Vec<DVector<f64>>,
    /// General constraint matrices `C_k` (ng_k x nx), `N + 1` entries.
    pub c: Vec<DMatrix<f64>>,
    /// General constraint matrices `D_k` (ng_k x nu), `N + 1` entries (`D_N` is ng_N x 0).
    pub d: Vec<DMatrix<f64>>,
    /// General lower bounds (ng_k), `N + 1` entries.
    pub lg: Vec<DVector<f64>>,
    /// General upper bounds (ng_k), `N + 1` entries.
    pub ug: Vec<DVector<f64>>,
    /// L1 penalty on lower slacks, per soft row (ns_k), `N + 1` entries.
    pub zl: Vec<DVector<f64>>,
    /// L1 penalty on upper slacks (ns_k), `N + 1` entries.
    pub zu: Vec<DVector<f64>>,
    /// Diagonal L2 penalty on lower slacks (ns_k), `N + 1` entries.
    pub zl2: Vec<DVector<f64>>,
    /// Diagonal L2 penalty on upper slacks (ns_k), `N + 1` entries.
    pub zu2: Vec<DVector<f64>>,
}

impl OcpQp {
    /// Allocates a QP of the given dimensions: zero data, unbounded everywhere, zero
    /// penalties. This is the only allocation; the data are then updated in place.
    pub fn new(dims: QpDims) -> Result<Self, QpError> {
        dims.validate()?;
        let (n, nx, nu) = (dims.n, dims.nx, dims.nu);
        let inf = f64::INFINITY;
        let per_stage_vec = |len: &dyn Fn(usize) -> usize, count: usize, fill: f64| {
            (0..count)
                .map(|k| DVector::from_element(len(k), fill))
                .collect::<Vec<_>>()
        };
        let ng = dims.ng.clone();
        let ns: Vec<usize> = dims.soft_idx.iter().map(Vec::len).collect();
        Ok(Self {
            x0: DVector::zeros(nx),
            a: vec![DMatrix::zeros(nx, nx); n],
            b: vec![DMatrix::zeros(nx, nu); n],
            b_offset: vec![DVector::zeros(nx); n],
            q_hess: vec![DMatrix::zeros(nx, nx); n + 1],
            r_hess: vec![DMatrix::zeros(nu, nu); n],
            s_cross: vec![DMatrix::zeros(nu, nx); n],
            q_grad: vec![DVector::zeros(nx); n + 1],
            r_grad: vec![DVector::zeros(nu); n],
            lbu: vec![DVector::from_element(nu, -inf); n],
            ubu: vec![DVector::from_element(nu, inf); n],
            lbx: vec![DVector::from_element(nx, -inf); n + 1],
            ubx: vec![DVector::from_element(nx, inf); n + 1],
            c: (0..=n).map(|k| DMatrix::zeros(ng[k], nx)).collect(),
            d: (0..=n)
                .map(|k| DMatrix::zeros(ng[k], dims.nu_at(k)))
                .collect(),
            lg: per_stage_vec(&|k| ng[k], n + 1, -inf),
            ug: per_stage_vec(&|k| ng[k], n + 1, inf),
            zl: per_stage_vec(&|k| ns[k], n + 1, 0.0),
            zu: per_stage_vec(&|k| ns[k], n + 1, 0.0),
            zl2: per_stage_vec(&|k| ns[k], n + 1, 0.0),
            zu2: per_stage_vec(&|k| ns[k], n + 1, 0.0),
            dims,
        })
    }

    /// Lower and upper bound of constraint row `i` of stage `k` (HPIPM numbering:
    /// input bounds, state bounds, general rows).
    pub fn row_bounds(&self, k: usize, i: usize) -> (f64, f64) {
        let nu = self.dims.nu_at(k);
        let nx = self.dims.nx;
        if i < nu {
            (self.lbu[k][i], self.ubu[k][i])
        } else if i < nu + nx {
            (self.lbx[k][i - nu], self.ubx[k][i - nu])
        } else {
            (self.lg[k][i - nu - nx], self.ug[k][i - nu - nx])
        }
    }

    /// Cost of a primal point (without constant terms), slack costs included.
    ///
    /// Allocation-free (plain loops over the column-major data), so a control loop may call it.
    pub fn objective(&self, sol: &QpSolution) -> f64 {
        fn quad(m: &DMatrix<f64>, y: &DVector<f64>, x: &DVector<f64>) -> f64 {
            // y' M x, column by column (contiguous dot products).
            m.column_iter()
                .zip(x.iter())
                .map(|(c, &xj)| c.dot(y) * xj)
                .sum()
        }
        let n = self.dims.n;
        let mut obj = 0.0;
        for k in 0..n {
            let (x, u) = (&sol.x[k], &sol.u[k]);
            obj += 0.5 * quad(&self.q_hess[k], x, x)
                + 0.5 * quad(&self.r_hess[k], u, u)
                + quad(&self.s_cross[k], u, x)
                + self.q_grad[k].dot(x)
                + self.r_grad[k].dot(u);
        }
        let x = &sol.x[n];
        obj += 0.5 * quad(&self.q_hess[n], x, x) + self.q_grad[n].dot(x);
        for k in 0..=n {
            let (sl, su) = (&sol.sl[k], &sol.su[k]);
            for j in 0..sl.len() {
                obj += 0.5 * self.zl2[k][j] * sl[j] * sl[j]
                    + self.zl[k][j] * sl[j]
                    + 0.5 * self.zu2[k][j] * su[j] * su[j]
                    + self.zu[k][j] * su[j];
            }
        }
        obj
    }

    /// The first entry of the data that is NaN (or infinite where only finite values are
    /// allowed), named by field and position, or `None` when all data are usable.
    /// Bounds may be infinite; every other number must be finite.
    pub fn first_bad_entry(&self) -> Option<String> {
        fn vec_bad(name: &str, k: usize, v: &DVector<f64>, allow_inf: bool) -> Option<String> {
            v.iter()
                .position(|e| e.is_nan() || (!allow_inf && e.is_infinite()))
                .map(|i| format!("{name}[{k}][{i}] = {}", v[i]))
        }
        fn mat_bad(name: &str, k: usize, m: &DMatrix<f64>) -> Option<String> {
            for i in 0..m.nrows() {
                for j in 0..m.ncols() {
                    if !m[(i, j)].is_finite() {
                        return Some(format!("{name}[{k}][({i}, {j})] = {}", m[(i, j)]));
                    }
                }
            }
            None
        }
        if let Some(s) = vec_bad("x0", 0, &self.x0, false) {
            return Some(s);
        }
        let mats: [(&str, &Vec<DMatrix<f64>>); 7] = [
            ("A", &self.a),
            ("B", &self.b),
            ("Q", &self.q_hess),
            ("R", &self.r_hess),
            ("S", &self.s_cross),
            ("C", &self.c),
            ("D", &self.d),
        ];
        for (name, list) in mats {
            for (k, m) in list.iter().enumerate() {
                if let Some(s) = mat_bad(name, k, m) {
                    return Some(s);
                }
            }
        }
        let vecs: [(&str, &Vec<DVector<f64>>, bool); 13] = [
            ("b", &self.b_offset, false),
            ("q", &self.q_grad, false),
            ("r", &self.r_grad, false),
            ("lbu", &self.lbu, true),
            ("ubu", &self.ubu, true),
            ("lbx", &self.lbx, true),
            ("ubx", &self.ubx, true),
            ("lg", &self.lg, true),
            ("ug", &self.ug, true),
            ("zl", &self.zl, false),
            ("zu", &self.zu, false),
            ("zl2", &self.zl2, false),
            ("zu2", &self.zu2, false),
        ];
        for (name, list, allow_inf) in vecs {
            for (k, v) in list.iter().enumerate() {
                if let Some(s) = vec_bad(name, k, v, allow_inf) {
                    return Some(s);
                }
            }
        }
        None
    }
}

/// A primal-dual solution of an [`OcpQp`], allocated once for given dimensions.
///
/// Multipliers follow HPIPM's sign convention: `lam_lower, lam_upper >= 0` per
/// constraint row of the stage (input bounds, state bounds, general rows), `pi_k` for
/// the dynamics `x_{k+1} = A_k x_k + B_k u_k + b_k`.
#[derive(Debug, Clone, PartialEq)]
pub struct QpSolution {
    /// States, `N + 1` entries (`x[0] = x0`).
    pub x: Vec<DVector<f64>>,
    /// Inputs, `N` entries.
    pub u: Vec<DVector<f64>>,
    /// Dynamics multipliers, `N` entries.
    pub pi: Vec<DVector<f64>>,
    /// Multipliers of the lower constraint bounds, `N + 1` entries of `rows_at(k)`.
    pub lam_lower: Vec<DVector<f64>>,
    /// Multipliers of the upper constraint bounds, `N + 1` entries of `rows_at(k)`.
    pub lam_upper: Vec<DVector<f64>>,
    /// Lower slacks of the soft rows, `N + 1` entries of `ns_k`.
    pub sl: Vec<DVector<f64>>,
    /// Upper slacks of the soft rows, `N + 1` entries of `ns_k`.
    pub su: Vec<DVector<f64>>,
}

impl QpSolution {
    /// A zero solution for the given dimensions.
    pub fn new(dims: &QpDims) -> Self {
        let (n, nx, nu) = (dims.n, dims.nx, dims.nu);
        Self {
            x: vec![DVector::zeros(nx); n + 1],
            u: vec![DVector::zeros(nu); n],
            pi: vec![DVector::zeros(nx); n],
            lam_lower: (0..=n).map(|k| DVector::zeros(dims.rows_at(k))).collect(),
            lam_upper: (0..=n).map(|k| DVector::zeros(dims.rows_at(k))).collect(),
            sl: dims
                .soft_idx
                .iter()
                .map(|s| DVector::zeros(s.len()))
                .collect(),
            su: dims
                .soft_idx
                .iter()
                .map(|s| DVector::zeros(s.len()))
                .collect(),
        }
    }

    /// Whether every vector has the length `dims` asks for (a solution of other
    /// dimensions is refused rather than indexed out of bounds).
    pub fn fits(&self, dims: &QpDims) -> bool {
        let (n, nx, nu) = (dims.n, dims.nx, dims.nu);
        let ns = |k: usize| dims.soft_idx[k].len();
        self.x.len() == n + 1
            && self.u.len() == n
            && self.pi.len() == n
            && self.lam_lower.len() == n + 1
            && self.lam_upper.len() == n + 1
            && self.sl.len() == n + 1
            && self.su.len() == n + 1
            && self.x.iter().all(|v| v.len() == nx)
            && self.u.iter().all(|v| v.len() == nu)
            && self.pi.iter().all(|v| v.len() == nx)
            && (0..=n).all(|k| {
                self.lam_lower[k].len() == dims.rows_at(k)
                    && self.lam_upper[k].len() == dims.rows_at(k)
                    && self.sl[k].len() == ns(k)
                    && self.su[k].len() == ns(k)
            })
    }

    /// Copies `other` into `self` without allocating; `false` (nothing copied) when their
    /// shapes differ.
    pub fn copy_from(&mut self, other: &QpSolution) -> bool {
        fn same(a: &[DVector<f64>], b: &[DVector<f64>]) -> bool {
            a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.len() == y.len())
        }
        let pairs = [
            (&mut self.x, &other.x),
            (&mut self.u, &other.u),
            (&mut self.pi, &other.pi),
            (&mut self.lam_lower, &other.lam_lower),
            (&mut self.lam_upper, &other.lam_upper),
            (&mut self.sl, &other.sl),
            (&mut self.su, &other.su),
        ];
        if !pairs.iter().all(|(a, b)| same(a, b)) {
            return false;
        }
        for (a, b) in pairs {
            for (x, y) in a.iter_mut().zip(b) {
                x.copy_from(y);
            }
        }
        true
    }

    /// Largest slack of any soft row (0 when there are none): how far the soft
    /// constraints had to be relaxed.
    pub fn max_slack(&self) -> f64 {
        self.sl
            .iter()
            .chain(self.su.iter())
            .flat_map(|v| v.iter().copied())
            .fold(0.0, f64::max)
    }
}

/// How a QP solve ended. More outcomes may be added: match with a `_` arm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum QpStatus {
    /// Converged to the requested tolerances.
    Solved,
    /// Stopped at the iteration cap; the iterate is returned but not converged.
    MaxIterations,
    /// The constraints cannot all hold (hard constraints only).
    PrimalInfeasible,
    /// The objective is unbounded below on the feasible set.
    DualInfeasible,
    /// A factorisation failed or the iterates became non-finite.
    NumericalFailure,
    /// The data contain NaN (or infinite values where only finite ones are allowed).
    NanInData,
    /// A caller mistake: the QP or the solution has other dimensions than the solver
    /// was built for. Nothing was solved.
    DimensionMismatch,
    /// No solve has run yet (the status of statistics before the first solve).
    NotSolved,
}

impl QpStatus {
    /// Whether the returned solution can be used as a solution.
    pub fn is_solved(self) -> bool {
        self == QpStatus::Solved
    }
}

/// Outcome and statistics of one QP solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QpInfo {
    /// How the solve ended.
    pub status: QpStatus,
    /// Iterations taken, in the backend's own unit: interior-point iterations (Riccati
    /// IPM, its active-set phase's guesses included; Clarabel), working-set changes (dual
    /// active set: rows added or dropped); for [`Fallback`](crate::qp::Fallback) the
    /// first's plus the second's.
    pub iterations: usize,
    /// Objective at the returned point (without constant terms).
    pub objective: f64,
    /// Infinity norm of the primal residual (equalities and constraint violation).
    pub primal_residual: f64,
    /// Infinity norm of the dual (stationarity) residual.
    pub dual_residual: f64,
    /// Complementarity measure (mean of the products of slacks and multipliers).
    pub complementarity: f64,
    /// Wall time of the solve in seconds.
    pub solve_time: f64,
}

impl QpInfo {
    /// An info for a solve that did not run (for example because of bad data).
    pub fn failed(status: QpStatus) -> Self {
        Self {
            status,
            iterations: 0,
            objective: f64::NAN,
            primal_residual: f64::NAN,
            dual_residual: f64::NAN,
            complementarity: f64::NAN,
            solve_time: 0.0,
        }
    }
}

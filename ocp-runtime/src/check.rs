//! Derivative checker: compares exact Jacobians (and Hessians) with central finite
//! differences.
//!
//! For use in tests (`cargo test`), not in a control loop: each check allocates its
//! finite-difference workspace on the heap.
//!
//! The step for variable `j` is `h_j = cbrt(eps) * max(|x_j|, 1)` (about `6e-6` relative),
//! rounded so that `x_j + h_j` is exactly representable; the central difference
//! `(f(x + h_j e_j) - f(x - h_j e_j)) / (2 h_j)` then has truncation and rounding errors of
//! the same order, about `1e-10` relative to the scale of `f`. A mismatch is measured
//! three ways, each reported with the `(row, col)` where it is largest:
//!
//! - absolute: `|J - J_fd|`;
//! - relative: `|J - J_fd| / max(|J|, |J_fd|)` (0 where both are 0);
//! - mixed: `|J - J_fd| / (1 + |J_fd|)`, what [`JacobianReport::within`] compares with a
//!   tolerance (absolute for small entries, relative for large ones).

use crate::model::{OcpModel, Sparsity};

/// Misuse of the checker: slices whose lengths do not fit together.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CheckError {
    /// A slice has the wrong length.
    #[error("{what} has length {found}, expected {expected}")]
    Length {
        /// Which argument.
        what: &'static str,
        /// Length required by the other arguments or the model's dimensions.
        expected: usize,
        /// Length passed.
        found: usize,
    },
}

/// The worst mismatch between an exact Jacobian and its finite-difference estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JacobianReport {
    /// Rows (outputs) of the Jacobian.
    pub rows: usize,
    /// Columns (inputs) of the Jacobian.
    pub cols: usize,
    /// Largest `|J - J_fd|`.
    pub max_abs_error: f64,
    /// `(row, col)` of `max_abs_error`.
    pub max_abs_at: (usize, usize),
    /// Largest `|J - J_fd| / max(|J|, |J_fd|)`.
    pub max_rel_error: f64,
    /// `(row, col)` of `max_rel_error`.
    pub max_rel_at: (usize, usize),
    /// Largest `|J - J_fd| / (1 + |J_fd|)`.
    pub max_mixed_error: f64,
    /// `(row, col)` of `max_mixed_error`.
    pub max_mixed_at: (usize, usize),
    /// Entries that are non-zero in `J` or in `J_fd` (beyond the mixed tolerance `1e-6`)
    /// but outside the declared sparsity pattern, when one was given.
    pub sparsity_violations: usize,
}

impl JacobianReport {
    /// Whether every entry agrees within `tol` in the mixed measure and no entry violates
    /// the sparsity pattern.
    pub fn within(&self, tol: f64) -> bool {
        self.max_mixed_error <= tol && self.sparsity_violations == 0
    }
}

impl std::fmt::Display for JacobianReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}x{}: max abs {:.3e} at {:?}, max rel {:.3e} at {:?}, max mixed {:.3e} at {:?}, {} sparsity violations",
            self.rows,
            self.cols,
            self.max_abs_error,
            self.max_abs_at,
            self.max_rel_error,
            self.max_rel_at,
            self.max_mixed_error,
            self.max_mixed_at,
            self.sparsity_violations
        )
    }
}

/// The finite-difference step for a variable at value `x`, exactly representable as
/// `(x + h) - x`.
pub fn step(x: f64) -> f64 {
    let h = f64::EPSILON.cbrt() * x.abs().max(1.0);
    (x + h) - x
}

/// Central finite differences of `f: R^n -> R^rows` at `x` into `jac` (row-major,
/// `rows x n`).
///
/// `f(x, out)` writes `rows` values into `out`. Allocates two output buffers and a copy of
/// `x`.
pub fn finite_difference_jacobian(
    mut f: impl FnMut(&[f64], &mut [f64]),
    x: &[f64],
    rows: usize,
    jac: &mut [f64],
) -> Result<(), CheckError> {
    let n = x.len();
    if jac.len() != rows * n {
        return Err(CheckError::Length {
            what: "jac",
            expected: rows * n,
            found: jac.len(),
        });
    }
    let mut xs = x.to_vec();
    let mut fp = vec![0.0; rows];
    let mut fm = vec![0.0; rows];
    for j in 0..n {
        let h = step(x[j]);
        xs[j] = x[j] + h;
        f(&xs, &mut fp);
        xs[j] = x[j] - h;
        f(&xs, &mut fm);
        xs[j] = x[j];
        for i in 0..rows {
            jac[i * n + j] = (fp[i] - fm[i]) / (2.0 * h);
        }
    }
    Ok(())
}

/// Compares `jac` (row-major, `rows x x.len()`) with central finite differences of `f` at
/// `x`; with `sparsity`, also counts non-zeros outside the declared pattern.
pub fn check_jacobian(
    f: impl FnMut(&[f64], &mut [f64]),
    x: &[f64],
    rows: usize,
    jac: &[f64],
    sparsity: Option<&Sparsity>,
) -> Result<JacobianReport, CheckError> {
    let n = x.len();
    if jac.len() != rows * n {
        return Err(CheckError::Length {
            what: "jac",
            expected: rows * n,
            found: jac.len(),
        });
    }
    let mut fd = vec![0.0; rows * n];
    finite_difference_jacobian(f, x, rows, &mut fd)?;
    Ok(compare(jac, &fd, rows, n, sparsity))
}

/// Compares an exact Jacobian with a reference (both row-major, `rows x cols`).
pub fn compare(
    jac: &[f64],
    reference: &[f64],
    rows: usize,
    cols: usize,
    sparsity: Option<&Sparsity>,
) -> JacobianReport {
    let mut r = JacobianReport {
        rows,
        cols,
        max_abs_error: 0.0,
        max_abs_at: (0, 0),
        max_rel_error: 0.0,
        max_rel_at: (0, 0),
        max_mixed_error: 0.0,
        max_mixed_at: (0, 0),
        sparsity_violations: 0,
    };
    for i in 0..rows {
        for j in 0..cols {
            let (a, b) = (jac[i * cols + j], reference[i * cols + j]);
            let abs = (a - b).abs();
            let scale = a.abs().max(b.abs());
            let rel = if scale == 0.0 { 0.0 } else { abs / scale };
            let mixed = abs / (1.0 + b.abs());
            // NaN compares false: report it as infinitely wrong rather than hiding it.
            let (abs, rel, mixed) = if abs.is_nan() {
                (f64::INFINITY, f64::INFINITY, f64::INFINITY)
            } else {
                (abs, rel, mixed)
            };
            if abs > r.max_abs_error {
                r.max_abs_error = abs;
                r.max_abs_at = (i, j);
            }
            if rel > r.max_rel_error {
                r.max_rel_error = rel;
                r.max_rel_at = (i, j);
            }
            if mixed > r.max_mixed_error {
                r.max_mixed_error = mixed;
                r.max_mixed_at = (i, j);
            }
            if let Some(s) = sparsity {
                let nonzero = a != 0.0 || b.abs() / (1.0 + a.abs()) > 1e-6;
                if nonzero && !s.contains(i, j) {
                    r.sparsity_violations += 1;
                }
            }
        }
    }
    r
}

/// Reports for every Jacobian of an [`OcpModel`] at one point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelReport {
    /// `d f / d x`.
    pub dynamics_x: JacobianReport,
    /// `d f / d u`.
    pub dynamics_u: JacobianReport,
    /// `d y / d x`.
    pub stage_residual_x: JacobianReport,
    /// `d y / d u`.
    pub stage_residual_u: JacobianReport,
    /// `d yN / d x`.
    pub terminal_residual_x: JacobianReport,
    /// `d h / d x`.
    pub constraints_x: JacobianReport,
    /// `d h / d u`.
    pub constraints_u: JacobianReport,
    /// `d h_N / d x`.
    pub terminal_constraints_x: JacobianReport,
}

impl ModelReport {
    /// All reports with their names, in declaration order.
    pub fn all(&self) -> [(&'static str, &JacobianReport); 8] {
        [
            ("dynamics d/dx", &self.dynamics_x),
            ("dynamics d/du", &self.dynamics_u),
            ("stage_residual d/dx", &self.stage_residual_x),
            ("stage_residual d/du", &self.stage_residual_u),
            ("terminal_residual d/dx", &self.terminal_residual_x),
            ("constraints d/dx", &self.constraints_x),
            ("constraints d/du", &self.constraints_u),
            ("terminal_constraints d/dx", &self.terminal_constraints_x),
        ]
    }

    /// Whether every Jacobian is [`JacobianReport::within`] `tol`.
    pub fn within(&self, tol: f64) -> bool {
        self.all().iter().all(|(_, r)| r.within(tol))
    }
}

impl std::fmt::Display for ModelReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (name, r) in self.all() {
            writeln!(f, "{name}: {r}")?;
        }
        Ok(())
    }
}

fn expect_len(what: &'static str, s: &[f64], expected: usize) -> Result<(), CheckError> {
    if s.len() == expected {
        Ok(())
    } else {
        Err(CheckError::Length {
            what,
            expected,
            found: s.len(),
        })
    }
}

/// Checks every Jacobian of `model` at `(x, u, p)` against central finite differences of
/// the model's own value functions, and against its declared sparsity.
///
/// ```text
/// let report = ocp_runtime::check_model(&my_ocp::Model, &x, &u, &p)?;
/// assert!(report.within(1e-6), "{report}");
/// ```
///
/// For a single function, [`check_jacobian`]:
///
/// ```
/// use ocp_runtime::check::check_jacobian;
/// let f = |x: &[f64], out: &mut [f64]| out[0] = x[0].sin() * x[1];
/// let x = [0.4_f64, 2.0];
/// let jac = [x[0].cos() * x[1], x[0].sin()];
/// let report = check_jacobian(f, &x, 1, &jac, None).unwrap();
/// assert!(report.within(1e-8), "{report}");
/// ```
pub fn check_model<M: OcpModel>(
    model: &M,
    x: &[f64],
    u: &[f64],
    p: &[f64],
) -> Result<ModelReport, CheckError> {
    expect_len("x", x, M::NX)?;
    expect_len("u", u, M::NU)?;
    expect_len("p", p, M::NP)?;
    let (nx, nu) = (M::NX, M::NU);

    type Stage<'a, M> = &'a dyn Fn(&M, &[f64], &[f64], &[f64], &mut [f64], &mut [f64], &mut [f64]);
    type Value<'a, M> = &'a dyn Fn(&M, &[f64], &[f64], &[f64], &mut [f64]);
    let stage = |rows: usize,
                 value: Value<'_, M>,
                 jacobian: Stage<'_, M>,
                 sx: &Sparsity,
                 su: &Sparsity|
     -> Result<(JacobianReport, JacobianReport), CheckError> {
        let mut out = vec![0.0; rows];
        let mut jx = vec![0.0; rows * nx];
        let mut ju = vec![0.0; rows * nu];
        jacobian(model, x, u, p, &mut out, &mut jx, &mut ju);
        let rx = check_jacobian(|xs, o| value(model, xs, u, p, o), x, rows, &jx, Some(sx))?;
        let ru = check_jacobian(|us, o| value(model, x, us, p, o), u, rows, &ju, Some(su))?;
        Ok((rx, ru))
    };
    let (dynamics_x, dynamics_u) = stage(
        M::NX,
        &|m, x, u, p, o| m.dynamics(x, u, p, o),
        &|m, x, u, p, o, jx, ju| m.dynamics_jacobian(x, u, p, o, jx, ju),
        &M::DYNAMICS_JAC_X,
        &M::DYNAMICS_JAC_U,
    )?;
    let (stage_residual_x, stage_residual_u) = stage(
        M::NY,
        &|m, x, u, p, o| m.stage_residual(x, u, p, o),
        &|m, x, u, p, o, jx, ju| m.stage_residual_jacobian(x, u, p, o, jx, ju),
        &M::STAGE_RESIDUAL_JAC_X,
        &M::STAGE_RESIDUAL_JAC_U,
    )?;
    let (constraints_x, constraints_u) = stage(
        M::NH,
        &|m, x, u, p, o| m.constraints(x, u, p, o),
        &|m, x, u, p, o, jx, ju| m.constraints_jacobian(x, u, p, o, jx, ju),
        &M::CONSTRAINTS_JAC_X,
        &M::CONSTRAINTS_JAC_U,
    )?;
    let mut yn = vec![0.0; M::NYN];
    let mut jn = vec![0.0; M::NYN * nx];
    model.terminal_residual_jacobian(x, p, &mut yn, &mut jn);
    let terminal_residual_x = check_jacobian(
        |xs, o| model.terminal_residual(xs, p, o),
        x,
        M::NYN,
        &jn,
        Some(&M::TERMINAL_RESIDUAL_JAC_X),
    )?;
    let mut hn = vec![0.0; M::NHN];
    let mut jhn = vec![0.0; M::NHN * nx];
    model.terminal_constraints_jacobian(x, p, &mut hn, &mut jhn);
    let terminal_constraints_x = check_jacobian(
        |xs, o| model.terminal_constraints(xs, p, o),
        x,
        M::NHN,
        &jhn,
        Some(&M::TERMINAL_CONSTRAINTS_JAC_X),
    )?;
    Ok(ModelReport {
        dynamics_x,
        dynamics_u,
        stage_residual_x,
        stage_residual_u,
        terminal_residual_x,
        constraints_x,
        constraints_u,
        terminal_constraints_x,
    })
}

/// Reports for the second derivatives of an [`OcpModel`] at one point: each weighted
/// Hessian against central differences of the weighted Jacobian rows, each cost gradient
/// against differences of the cost, each cost Hessian against differences of its gradient.
/// Roles without Hessians (`HAS_HESSIANS` false) report a 0 x 0 comparison.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HessianReport {
    /// `sum_i w_i d^2 f_i / d(x, u)^2`.
    pub dynamics: JacobianReport,
    /// `sum_i w_i d^2 y_i / d(x, u)^2`.
    pub stage_residual: JacobianReport,
    /// `sum_i w_i d^2 yN_i / dx^2`.
    pub terminal_residual: JacobianReport,
    /// `sum_i w_i d^2 h_i / d(x, u)^2`.
    pub constraints: JacobianReport,
    /// `sum_i w_i d^2 h_N,i / dx^2`.
    pub terminal_constraints: JacobianReport,
    /// The stage cost's gradient (1 x (NX + NU)).
    pub stage_cost_gradient: JacobianReport,
    /// The stage cost's Hessian.
    pub stage_cost: JacobianReport,
    /// The terminal cost's gradient (1 x NX).
    pub terminal_cost_gradient: JacobianReport,
    /// The terminal cost's Hessian.
    pub terminal_cost: JacobianReport,
}

impl HessianReport {
    /// All reports with their names.
    pub fn all(&self) -> [(&'static str, &JacobianReport); 9] {
        [
            ("dynamics hessian", &self.dynamics),
            ("stage_residual hessian", &self.stage_residual),
            ("terminal_residual hessian", &self.terminal_residual),
            ("constraints hessian", &self.constraints),
            ("terminal_constraints hessian", &self.terminal_constraints),
            ("stage_cost gradient", &self.stage_cost_gradient),
            ("stage_cost hessian", &self.stage_cost),
            ("terminal_cost gradient", &self.terminal_cost_gradient),
            ("terminal_cost hessian", &self.terminal_cost),
        ]
    }

    /// Whether every comparison is [`JacobianReport::within`] `tol`.
    pub fn within(&self, tol: f64) -> bool {
        self.all().iter().all(|(_, r)| r.within(tol))
    }
}

impl std::fmt::Display for HessianReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (name, r) in self.all() {
            writeln!(f, "{name}: {r}")?;
        }
        Ok(())
    }
}

/// The weights `check_hessians` applies to a function's outputs: `w_i = (-1)^i (1 + i / n)`,
/// so that no output's second derivative cancels another's by accident.
pub fn check_weights(n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| {
            let w = 1.0 + i as f64 / n as f64;
            if i % 2 == 0 {
                w
            } else {
                -w
            }
        })
        .collect()
}

/// Checks the second derivatives of `model` at `(x, u, p)` (see [`HessianReport`]), with
/// the output weights of [`check_weights`], against central differences of the model's
/// own first derivatives and against the declared Hessian sparsity.
///
/// ```text
/// let report = ocp_runtime::check::check_hessians(&my_ocp::Model, &x, &u, &p)?;
/// assert!(report.within(1e-6), "{report}");
/// ```
pub fn check_hessians<M: OcpModel>(
    model: &M,
    x: &[f64],
    u: &[f64],
    p: &[f64],
) -> Result<HessianReport, CheckError> {
    expect_len("x", x, M::NX)?;
    expect_len("u", u, M::NU)?;
    expect_len("p", p, M::NP)?;
    let (nx, nu) = (M::NX, M::NU);
    let n = nx + nu;
    let xu: Vec<f64> = x.iter().chain(u).copied().collect();
    let empty = compare(&[], &[], 0, 0, None);

    type Jac<'a, M> = &'a dyn Fn(&M, &[f64], &[f64], &[f64], &mut [f64], &mut [f64], &mut [f64]);
    type Hess<'a, M> = &'a dyn Fn(&M, &[f64], &[f64], &[f64], &[f64], &mut [f64]);
    // Stage roles: the Hessian over (x, u) against differences of w^T [J_x J_u].
    let stage = |rows: usize,
                 jacobian: Jac<'_, M>,
                 hessian: Hess<'_, M>,
                 sparsity: &Sparsity|
     -> Result<JacobianReport, CheckError> {
        if !M::HAS_HESSIANS {
            return Ok(empty);
        }
        let w = check_weights(rows);
        let mut hess = vec![0.0; n * n];
        hessian(model, x, u, p, &w, &mut hess);
        let (mut out, mut jx, mut ju) =
            (vec![0.0; rows], vec![0.0; rows * nx], vec![0.0; rows * nu]);
        let gradient = |z: &[f64], g: &mut [f64]| {
            jacobian(model, &z[..nx], &z[nx..], p, &mut out, &mut jx, &mut ju);
            for j in 0..nx {
                g[j] = (0..rows).map(|i| w[i] * jx[i * nx + j]).sum();
            }
            for j in 0..nu {
                g[nx + j] = (0..rows).map(|i| w[i] * ju[i * nu + j]).sum();
            }
        };
        check_jacobian(gradient, &xu, n, &hess, Some(sparsity))
    };
    let dynamics = stage(
        nx,
        &|m, x, u, p, o, jx, ju| m.dynamics_jacobian(x, u, p, o, jx, ju),
        &|m, x, u, p, w, h| m.dynamics_hessian(x, u, p, w, h),
        &M::DYNAMICS_HESS,
    )?;
    let stage_residual = stage(
        M::NY,
        &|m, x, u, p, o, jx, ju| m.stage_residual_jacobian(x, u, p, o, jx, ju),
        &|m, x, u, p, w, h| m.stage_residual_hessian(x, u, p, w, h),
        &M::STAGE_RESIDUAL_HESS,
    )?;
    let constraints = stage(
        M::NH,
        &|m, x, u, p, o, jx, ju| m.constraints_jacobian(x, u, p, o, jx, ju),
        &|m, x, u, p, w, h| m.constraints_hessian(x, u, p, w, h),
        &M::CONSTRAINTS_HESS,
    )?;

    type TJac<'a, M> = &'a dyn Fn(&M, &[f64], &[f64], &mut [f64], &mut [f64]);
    type THess<'a, M> = &'a dyn Fn(&M, &[f64], &[f64], &[f64], &mut [f64]);
    let terminal = |rows: usize,
                    jacobian: TJac<'_, M>,
                    hessian: THess<'_, M>,
                    sparsity: &Sparsity|
     -> Result<JacobianReport, CheckError> {
        if !M::HAS_HESSIANS {
            return Ok(empty);
        }
        let w = check_weights(rows);
        let mut hess = vec![0.0; nx * nx];
        hessian(model, x, p, &w, &mut hess);
        let (mut out, mut jx) = (vec![0.0; rows], vec![0.0; rows * nx]);
        let gradient = |z: &[f64], g: &mut [f64]| {
            jacobian(model, z, p, &mut out, &mut jx);
            for j in 0..nx {
                g[j] = (0..rows).map(|i| w[i] * jx[i * nx + j]).sum();
            }
        };
        check_jacobian(gradient, x, nx, &hess, Some(sparsity))
    };
    let terminal_residual = terminal(
        M::NYN,
        &|m, x, p, o, jx| m.terminal_residual_jacobian(x, p, o, jx),
        &|m, x, p, w, h| m.terminal_residual_hessian(x, p, w, h),
        &M::TERMINAL_RESIDUAL_HESS,
    )?;
    let terminal_constraints = terminal(
        M::NHN,
        &|m, x, p, o, jx| m.terminal_constraints_jacobian(x, p, o, jx),
        &|m, x, p, w, h| m.terminal_constraints_hessian(x, p, w, h),
        &M::TERMINAL_CONSTRAINTS_HESS,
    )?;

    // Costs: the gradient against differences of the value, the Hessian against
    // differences of the gradient.
    let (mut grad, mut hess) = (vec![0.0; n], vec![0.0; n * n]);
    model.stage_cost_derivatives(x, u, p, &mut grad, &mut hess);
    let stage_cost_gradient = check_jacobian(
        |z, o| o[0] = model.stage_cost(&z[..nx], &z[nx..], p),
        &xu,
        1,
        &grad,
        None,
    )?;
    let (mut g2, mut h2) = (vec![0.0; n], vec![0.0; n * n]);
    let stage_cost = check_jacobian(
        |z, o| {
            model.stage_cost_derivatives(&z[..nx], &z[nx..], p, &mut g2, &mut h2);
            o.copy_from_slice(&g2);
        },
        &xu,
        n,
        &hess,
        M::HAS_STAGE_COST.then_some(&M::STAGE_COST_HESS),
    )?;
    let (mut grad, mut hess) = (vec![0.0; nx], vec![0.0; nx * nx]);
    model.terminal_cost_derivatives(x, p, &mut grad, &mut hess);
    let terminal_cost_gradient =
        check_jacobian(|z, o| o[0] = model.terminal_cost(z, p), x, 1, &grad, None)?;
    let (mut g2, mut h2) = (vec![0.0; nx], vec![0.0; nx * nx]);
    let terminal_cost = check_jacobian(
        |z, o| {
            model.terminal_cost_derivatives(z, p, &mut g2, &mut h2);
            o.copy_from_slice(&g2);
        },
        x,
        nx,
        &hess,
        M::HAS_TERMINAL_COST.then_some(&M::TERMINAL_COST_HESS),
    )?;
    Ok(HessianReport {
        dynamics,
        stage_residual,
        terminal_residual,
        constraints,
        terminal_constraints,
        stage_cost_gradient,
        stage_cost,
        terminal_cost_gradient,
        terminal_cost,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// f(x) = [x0 * x1, sin(x0), exp(x1)].
    fn f(x: &[f64], out: &mut [f64]) {
        out[0] = x[0] * x[1];
        out[1] = x[0].sin();
        out[2] = x[1].exp();
    }

    fn exact(x: &[f64]) -> Vec<f64> {
        vec![x[1], x[0], x[0].cos(), 0.0, 0.0, x[1].exp()]
    }

    #[test]
    fn exact_jacobian_passes() {
        let x = [0.3, -1.7];
        let r = check_jacobian(f, &x, 3, &exact(&x), None).unwrap();
        assert!(r.max_mixed_error < 1e-9, "{r}");
        assert!(r.within(1e-8));
    }

    #[test]
    fn wrong_entry_is_found_and_located() {
        let x = [0.3, 2.0];
        let mut j = exact(&x);
        j[5] += 1e-3;
        let r = check_jacobian(f, &x, 3, &j, None).unwrap();
        assert_eq!(r.max_abs_at, (2, 1));
        assert!((r.max_abs_error - 1e-3).abs() < 1e-8);
        assert!(!r.within(1e-6));
    }

    #[test]
    fn entries_outside_the_pattern_are_counted() {
        let x = [0.3, 2.0];
        let pattern = Sparsity {
            rows: 3,
            cols: 2,
            nonzeros: &[(0, 0), (0, 1), (1, 0)],
        };
        let r = check_jacobian(f, &x, 3, &exact(&x), Some(&pattern)).unwrap();
        assert_eq!(r.sparsity_violations, 1);
        assert!(!r.within(1e-3));
    }

    #[test]
    fn nan_is_reported_not_hidden() {
        let x = [0.3, 2.0];
        let mut j = exact(&x);
        j[1] = f64::NAN;
        let r = check_jacobian(f, &x, 3, &j, None).unwrap();
        assert!(r.max_abs_error.is_infinite());
        assert_eq!(r.max_abs_at, (0, 1));
    }

    #[test]
    fn wrong_lengths_are_errors() {
        let e = check_jacobian(f, &[0.0, 1.0], 3, &[0.0; 5], None).unwrap_err();
        assert_eq!(
            e,
            CheckError::Length {
                what: "jac",
                expected: 6,
                found: 5
            }
        );
    }

    #[test]
    fn step_is_representable_and_scaled() {
        for x in [0.0, 1e-3, 0.7, -3.0, 1e6] {
            let h = step(x);
            assert_eq!((x + h) - x, h);
            assert!(h >= 0.5 * f64::EPSILON.cbrt() * x.abs().max(1.0));
        }
    }
}

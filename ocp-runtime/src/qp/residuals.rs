//! KKT residuals of a candidate [`QpSolution`] of an [`OcpQp`], independent of any solver.
//!
//! With the Lagrangian (HPIPM's signs)
//! `L = f + sum_k pi_k'(A_k x_k + B_k u_k + b_k - x_{k+1})
//!        - lam_lower'(g - lb + sl) + lam_upper'(g - ub - su) - nu_l'sl - nu_u'su`,
//! the residuals are the infinity norms of stationarity in `u_k, x_k (k >= 1)` and in the
//! slacks (`nu = Z2 s + z - lam` must be nonnegative), of the dynamics defects and of the
//! constraint violations, and the products of multipliers with the constraint slacks.
//! Nothing is allocated.

// Index loops mirror the stage/row/column notation of the formulation.
#![allow(clippy::needless_range_loop)]

use super::{OcpQp, QpSolution};

/// Residuals of a candidate solution (all infinity norms except `complementarity_mean`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct KktResiduals {
    /// Dynamics defects, bound and general-row violations, negative slacks.
    pub primal: f64,
    /// Stationarity of the Lagrangian in `u, x` and in the slacks, negative multipliers.
    pub dual: f64,
    /// Largest product of a multiplier with its constraint's slack.
    pub complementarity: f64,
    /// Mean of those products over the finite constraint sides.
    pub complementarity_mean: f64,
}

/// Value of constraint row `i` of stage `k` at the point in `sol`.
pub(crate) fn row_value(qp: &OcpQp, sol: &QpSolution, k: usize, i: usize) -> f64 {
    let nu = qp.dims.nu_at(k);
    let nx = qp.dims.nx;
    if i < nu {
        sol.u[k][i]
    } else if i < nu + nx {
        sol.x[k][i - nu]
    } else {
        let r = i - nu - nx;
        let mut g = 0.0;
        for j in 0..nx {
            g += qp.c[k][(r, j)] * sol.x[k][j];
        }
        for j in 0..nu {
            g += qp.d[k][(r, j)] * sol.u[k][j];
        }
        g
    }
}

/// Computes the KKT residuals of `sol` for `qp` (see the module docs).
pub fn kkt_residuals(qp: &OcpQp, sol: &QpSolution) -> KktResiduals {
    let d = &qp.dims;
    let (n, nx) = (d.n, d.nx);
    let mut primal = 0.0_f64;
    let mut dual = 0.0_f64;
    let mut comp = 0.0_f64;
    let mut comp_sum = 0.0;
    let mut comp_cnt = 0usize;

    for k in 0..n {
        for i in 0..nx {
            let mut r = qp.b_offset[k][i] - sol.x[k + 1][i];
            for j in 0..nx {
                r += qp.a[k][(i, j)] * sol.x[k][j];
            }
            for j in 0..d.nu {
                r += qp.b[k][(i, j)] * sol.u[k][j];
            }
            primal = primal.max(r.abs());
        }
    }

    for k in 0..=n {
        let nu = d.nu_at(k);
        let lam_diff = |i: usize| sol.lam_upper[k][i] - sol.lam_lower[k][i];
        // Stationarity in u_k.
        for i in 0..nu {
            let mut g = qp.r_grad[k][i] + lam_diff(i);
            for j in 0..nu {
                g += qp.r_hess[k][(i, j)] * sol.u[k][j];
            }
            for j in 0..nx {
                g += qp.s_cross[k][(i, j)] * sol.x[k][j] + qp.b[k][(j, i)] * sol.pi[k][j];
            }
            for r in 0..d.ng[k] {
                g += qp.d[k][(r, i)] * lam_diff(nu + nx + r);
            }
            dual = dual.max(g.abs());
        }
        // Stationarity in x_k (x_0 is fixed).
        if k >= 1 {
            for i in 0..nx {
                let mut g = qp.q_grad[k][i] - sol.pi[k - 1][i] + lam_diff(nu + i);
                for j in 0..nx {
                    g += qp.q_hess[k][(i, j)] * sol.x[k][j];
                }
                if k < n {
                    for j in 0..nu {
                        g += qp.s_cross[k][(j, i)] * sol.u[k][j];
                    }
                    for j in 0..nx {
                        g += qp.a[k][(j, i)] * sol.pi[k][j];
                    }
                }
                for r in 0..d.ng[k] {
                    g += qp.c[k][(r, i)] * lam_diff(nu + nx + r);
                }
                dual = dual.max(g.abs());
            }
        }
        // Constraint rows.
        for i in 0..d.rows_at(k) {
            let (ll, lu) = (sol.lam_lower[k][i], sol.lam_upper[k][i]);
            dual = dual.max((-ll).max(0.0)).max((-lu).max(0.0));
            if k == 0 && i >= nu && i < nu + nx {
                dual = dual.max(ll.abs()).max(lu.abs());
                continue;
            }
            let (lb, ub) = qp.row_bounds(k, i);
            let g = row_value(qp, sol, k, i);
            let (sl, su) = match d.soft_idx[k].iter().position(|&s| s == i) {
                Some(j) => (sol.sl[k][j], sol.su[k][j]),
                None => (0.0, 0.0),
            };
            if lb.is_finite() {
                let t = g - lb + sl;
                primal = primal.max((-t).max(0.0));
                let c = (ll * t).abs();
                comp = comp.max(c);
                comp_sum += c;
                comp_cnt += 1;
            } else {
                dual = dual.max(ll.abs());
            }
            if ub.is_finite() {
                let t = ub - g + su;
                primal = primal.max((-t).max(0.0));
                let c = (lu * t).abs();
                comp = comp.max(c);
                comp_sum += c;
                comp_cnt += 1;
            } else {
                dual = dual.max(lu.abs());
            }
        }
        // Slacks: nu = Z2 s + z - lam >= 0, nu s = 0, s >= 0.
        for (j, &i) in d.soft_idx[k].iter().enumerate() {
            let sides = [
                (sol.sl[k][j], qp.zl2[k][j], qp.zl[k][j], sol.lam_lower[k][i]),
                (sol.su[k][j], qp.zu2[k][j], qp.zu[k][j], sol.lam_upper[k][i]),
            ];
            for (s, z2, z1, lam) in sides {
                let nu_s = z2 * s + z1 - lam;
                primal = primal.max((-s).max(0.0));
                dual = dual.max((-nu_s).max(0.0));
                let c = (nu_s * s).abs();
                comp = comp.max(c);
                comp_sum += c;
                comp_cnt += 1;
            }
        }
    }
    KktResiduals {
        primal,
        dual,
        complementarity: comp,
        complementarity_mean: if comp_cnt > 0 {
            comp_sum / comp_cnt as f64
        } else {
            0.0
        },
    }
}

/// Whether every number of `qp` is usable (bounds may be infinite, nothing is NaN, every
/// other entry is finite): the allocation-free form of [`OcpQp::first_bad_entry`], for
/// the solve path.
pub fn data_is_usable(qp: &OcpQp) -> bool {
    crate::linalg::all_finite(qp.x0.as_slice()) && data_but_x0_usable(qp)
}

/// [`data_is_usable`] for everything but `x0`: the check of a solver's preparation
/// phase, before the measured state is known.
pub(crate) fn data_but_x0_usable(qp: &OcpQp) -> bool {
    use crate::linalg::all_finite;
    fn no_nan(s: &[f64]) -> bool {
        s.iter().fold(0u64, |a, &e| a | u64::from(e.is_nan())) == 0
    }
    fn vecs_ok(v: &[nalgebra::DVector<f64>], allow_inf: bool) -> bool {
        v.iter().all(|x| {
            if allow_inf {
                no_nan(x.as_slice())
            } else {
                all_finite(x.as_slice())
            }
        })
    }
    fn mats_ok(v: &[nalgebra::DMatrix<f64>]) -> bool {
        v.iter().all(|m| all_finite(m.as_slice()))
    }
    mats_ok(&qp.a)
        && mats_ok(&qp.b)
        && mats_ok(&qp.q_hess)
        && mats_ok(&qp.r_hess)
        && mats_ok(&qp.s_cross)
        && mats_ok(&qp.c)
        && mats_ok(&qp.d)
        && vecs_ok(&qp.b_offset, false)
        && vecs_ok(&qp.q_grad, false)
        && vecs_ok(&qp.r_grad, false)
        && vecs_ok(&qp.lbu, true)
        && vecs_ok(&qp.ubu, true)
        && vecs_ok(&qp.lbx, true)
        && vecs_ok(&qp.ubx, true)
        && vecs_ok(&qp.lg, true)
        && vecs_ok(&qp.ug, true)
        && vecs_ok(&qp.zl, false)
        && vecs_ok(&qp.zu, false)
        && vecs_ok(&qp.zl2, false)
        && vecs_ok(&qp.zu2, false)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::qp::QpDims;

    /// Negative and zero entries pass, infinite bounds pass, a NaN anywhere or an infinite
    /// non-bound entry fails.
    #[test]
    fn data_is_usable_separates_bounds_from_data() {
        let mut qp = OcpQp::new(QpDims::new(2, 3, 1)).unwrap();
        qp.a[1][(2, 0)] = -5.0;
        qp.q_grad[0][1] = -0.0;
        qp.lbx[1][0] = f64::NEG_INFINITY;
        qp.ubu[0][0] = f64::INFINITY;
        assert!(data_is_usable(&qp));
        let mut bad = qp.clone();
        bad.b[0][(1, 0)] = f64::NEG_INFINITY;
        assert!(!data_is_usable(&bad));
        let mut bad = qp.clone();
        bad.q_hess[2][(0, 0)] = f64::NAN;
        assert!(!data_is_usable(&bad));
        let mut bad = qp.clone();
        bad.ubx[2][1] = f64::NAN;
        assert!(!data_is_usable(&bad));
    }
}

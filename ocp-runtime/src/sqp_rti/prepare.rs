//! Preparation phase: shift the previous plan, linearise around it, build the QP.

use std::time::Instant;

use super::{first_non_finite, ShiftMode, SqpRti};
use crate::error::Error;
use crate::integrator::DiscreteDynamics;
use crate::model::OcpModel;
use crate::qp::QpSolver;

impl<M: OcpModel, D: DiscreteDynamics<M>, Q: QpSolver> SqpRti<M, D, Q> {
    /// Preparation phase: shifts the previous plan (per [`super::SqpSettings::shift`],
    /// once per `feedback`) and builds the Gauss-Newton QP around it, everything that does
    /// not need the measured state.
    ///
    /// Fails, changing nothing, if a parameter or reference is NaN or infinite (the
    /// error names the entry). Allocates nothing.
    pub fn prepare(&mut self) -> Result<(), Error> {
        let t0 = Instant::now();
        self.stats.time_linearization = 0.0;
        self.stats.time_qp_prepare = 0.0;
        self.check_data()?;
        self.shift_and_linearize();
        self.stats.time_prepare = t0.elapsed().as_secs_f64();
        Ok(())
    }

    /// Shift (if a `feedback` ran since the last shift and the settings ask for it),
    /// then linearise. The data must have been checked.
    pub(super) fn shift_and_linearize(&mut self) {
        if self.mem.needs_shift && self.settings.shift == ShiftMode::Shift {
            self.shift();
        }
        self.mem.needs_shift = false;
        self.linearize();
    }

    /// The first non-finite parameter or reference, as an error.
    pub(super) fn check_data(&self) -> Result<(), Error> {
        let (n, np, ny) = (self.mem.n, M::NP, M::NY);
        for k in 0..=n {
            first_non_finite("parameter", &self.mem.p[k * np..(k + 1) * np], k, false)?;
        }
        for k in 0..n {
            first_non_finite("y_ref", &self.mem.y_ref[k * ny..(k + 1) * ny], k, false)?;
        }
        first_non_finite("yN_ref", &self.mem.y_ref_n, n, false)
    }

    /// Builds the QP in step variables around the current plan; records the cost and
    /// the dynamics defect in the stats.
    // Index loops: the same index runs over several row-major and column-major blocks.
    #[allow(clippy::needless_range_loop)]
    pub(super) fn linearize(&mut self) {
        let t0 = Instant::now();
        let (n, nx, nu, np, ny, nyn, nh) = (self.mem.n, M::NX, M::NU, M::NP, M::NY, M::NYN, M::NH);
        let nv = nx + nu;
        let lm = self.settings.levenberg_marquardt;
        let (mem, ws, qp) = (&self.mem, &mut self.ws, &mut self.qp);
        let mut cost = 0.0;
        let mut defect: f64 = 0.0;

        for k in 0..n {
            let x = &mem.x[k * nx..(k + 1) * nx];
            let u = &mem.u[k * nu..(k + 1) * nu];
            let p = &mem.p[k * np..(k + 1) * np];

            // Dynamics: A_k, B_k and the defect b_k = F(x_k, u_k) - x_{k+1}.
            if k > 0 && self.dynamics.sensitivities_repeat(p) {
                // The map's latest Jacobians are stage k-1's, already in the QP: a
                // contiguous copy instead of an integration and a strided transpose.
                self.dynamics.simulate(&self.model, x, u, p, &mut ws.f);
                copy_from_previous(&mut qp.a, k);
                copy_from_previous(&mut qp.b, k);
            } else {
                self.dynamics.simulate_with_sensitivities(
                    &self.model,
                    x,
                    u,
                    p,
                    &mut ws.f,
                    &mut ws.jac_fx,
                    &mut ws.jac_fu,
                );
                // Row-major sensitivities into the column-major QP matrices.
                transpose_into(&ws.jac_fx[..nx * nx], nx, nx, qp.a[k].as_mut_slice());
                transpose_into(&ws.jac_fu[..nx * nu], nx, nu, qp.b[k].as_mut_slice());
            }
            let x_next = &mem.x[(k + 1) * nx..(k + 2) * nx];
            let b_off = &mut qp.b_offset[k];
            for i in 0..nx {
                let d = ws.f[i] - x_next[i];
                b_off[i] = d;
                defect = defect.max(d.abs());
            }

            // Gauss-Newton cost of the stage residual.
            // Only the structural non-zeros are read below.
            self.model.stage_residual_jacobian_nonzeros(
                x,
                u,
                p,
                &mut ws.res[..ny],
                &mut ws.jac_yx[..ny * nx],
                &mut ws.jac_yu[..ny * nu],
            );
            let y_ref = &mem.y_ref[k * ny..(k + 1) * ny];
            for (r, yr) in ws.res[..ny].iter_mut().zip(y_ref) {
                *r -= yr;
            }
            for &(r, c) in M::STAGE_RESIDUAL_JAC_X.nonzeros {
                ws.jac_y[r * nv + c] = ws.jac_yx[r * nx + c];
            }
            for &(r, c) in M::STAGE_RESIDUAL_JAC_U.nonzeros {
                ws.jac_y[r * nv + nx + c] = ws.jac_yu[r * nu + c];
            }
            let w = &mem.w[k * ny * ny..(k + 1) * ny * ny];
            let (qh, rh, sc) = (&mut qp.q_hess[k], &mut qp.r_hess[k], &mut qp.s_cross[k]);
            if mem.w_diag[k] {
                // Straight into Q, S, R at the Hessian's structural non-zeros.
                if ws.qp_blocks_dense[k] {
                    qh.fill(0.0);
                    rh.fill(0.0);
                    sc.fill(0.0);
                    ws.qp_blocks_dense[k] = false;
                }
                cost += ws.hess_y.gauss_newton_into(
                    ny,
                    &ws.jac_y,
                    &ws.res,
                    w,
                    &mut ws.w_res,
                    &mut ws.grad,
                    qh.as_mut_slice(),
                    sc.as_mut_slice(),
                    rh.as_mut_slice(),
                );
            } else {
                cost += ws.gauss_newton(ny, nv, w, false);
                ws.qp_blocks_dense[k] = true;
                // The Gauss-Newton Hessian (row-major [x; u] blocks) into the QP's
                // column-major Q, S (nu x nx) and R.
                let hess = &ws.hess[..nv * nv];
                for i in 0..nx {
                    // Column i of Q is row i of the symmetric Hessian; column i of S is
                    // the u-part.
                    let row = &hess[i * nv..(i + 1) * nv];
                    qh.as_mut_slice()[i * nx..(i + 1) * nx].copy_from_slice(&row[..nx]);
                    sc.as_mut_slice()[i * nu..(i + 1) * nu].copy_from_slice(&row[nx..]);
                }
                for i in 0..nu {
                    let row = &hess[(nx + i) * nv..(nx + i + 1) * nv];
                    rh.as_mut_slice()[i * nu..(i + 1) * nu].copy_from_slice(&row[nx..]);
                }
            }
            for i in 0..nx {
                qh[(i, i)] += lm;
                qp.q_grad[k][i] = ws.grad[i];
            }
            for i in 0..nu {
                rh[(i, i)] += lm;
                qp.r_grad[k][i] = ws.grad[nx + i];
            }

            // Bounds in step variables.
            for i in 0..nu {
                qp.lbu[k][i] = mem.lbu[k * nu + i] - u[i];
                qp.ubu[k][i] = mem.ubu[k * nu + i] - u[i];
            }
            if k > 0 {
                for i in 0..nx {
                    qp.lbx[k][i] = mem.lbx[k * nx + i] - x[i];
                    qp.ubx[k][i] = mem.ubx[k * nx + i] - x[i];
                }
            }

            // Path constraints, linearised.
            if nh > 0 {
                // Only the structural non-zeros: the buffers' other entries are never
                // written and stay zero.
                self.model.constraints_jacobian_nonzeros(
                    x,
                    u,
                    p,
                    &mut ws.h,
                    &mut ws.jac_hx,
                    &mut ws.jac_hu,
                );
                let (c, d) = (&mut qp.c[k], &mut qp.d[k]);
                for i in 0..nh {
                    for j in 0..nx {
                        c[(i, j)] = ws.jac_hx[i * nx + j];
                    }
                    for j in 0..nu {
                        d[(i, j)] = ws.jac_hu[i * nu + j];
                    }
                    if k == 0 && self.h_fixed_at_x0[i] {
                        // A constant of the measured state (see `set_path_bounds`).
                        qp.lg[k][i] = f64::NEG_INFINITY;
                        qp.ug[k][i] = f64::INFINITY;
                    } else {
                        qp.lg[k][i] = mem.lh[k * nh + i] - ws.h[i];
                        qp.ug[k][i] = mem.uh[k * nh + i] - ws.h[i];
                    }
                }
            }
        }

        // Terminal stage.
        let x = &mem.x[n * nx..(n + 1) * nx];
        let p = &mem.p[n * np..(n + 1) * np];
        self.model.terminal_residual_jacobian_nonzeros(
            x,
            p,
            &mut ws.res[..nyn],
            &mut ws.jac_yx[..nyn * nx],
        );
        for (r, yr) in ws.res[..nyn].iter_mut().zip(&mem.y_ref_n) {
            *r -= yr;
        }
        for &(r, c) in M::TERMINAL_RESIDUAL_JAC_X.nonzeros {
            ws.jac_y[r * nx + c] = ws.jac_yx[r * nx + c];
        }
        let qh = &mut qp.q_hess[n];
        if mem.w_n_diag {
            if ws.qp_blocks_dense[n] {
                qh.fill(0.0);
                ws.qp_blocks_dense[n] = false;
            }
            cost += ws.hess_yn.gauss_newton_into(
                nyn,
                &ws.jac_y,
                &ws.res,
                &mem.w_n,
                &mut ws.w_res,
                &mut ws.grad,
                qh.as_mut_slice(),
                &mut [],
                &mut [],
            );
        } else {
            cost += ws.gauss_newton(nyn, nx, &mem.w_n, true);
            ws.qp_blocks_dense[n] = true;
            // Column i of Q_N is row i of the symmetric Hessian.
            qh.as_mut_slice().copy_from_slice(&ws.hess[..nx * nx]);
        }
        for i in 0..nx {
            qh[(i, i)] += lm;
            qp.q_grad[n][i] = ws.grad[i];
            qp.lbx[n][i] = mem.lbx[n * nx + i] - x[i];
            qp.ubx[n][i] = mem.ubx[n * nx + i] - x[i];
        }

        // Terminal constraints h_N(x_N, p_N), linearised.
        let nhn = M::NHN;
        if nhn > 0 {
            let (x, p) = (&mem.x[n * nx..(n + 1) * nx], &mem.p[n * np..(n + 1) * np]);
            self.model
                .terminal_constraints_jacobian(x, p, &mut ws.hn, &mut ws.jac_hnx);
            let c = &mut qp.c[n];
            for i in 0..nhn {
                for j in 0..nx {
                    c[(i, j)] = ws.jac_hnx[i * nx + j];
                }
                qp.lg[n][i] = mem.lhn[i] - ws.hn[i];
                qp.ug[n][i] = mem.uhn[i] - ws.hn[i];
            }
        }

        if self.has_second_order() {
            for k in 0..n {
                cost += self.add_second_order_stage(k);
            }
            cost += self.add_second_order_terminal();
        }
        // The KKT residuals need the QP's own gradient, before convexification moves
        // terms between stages.
        self.kkt_at_linearization =
            if self.settings.max_iterations > 1 && self.settings.kkt_tolerance > 0.0 {
                Some(self.nlp_kkt())
            } else {
                None
            };
        if self.has_second_order() {
            self.convexify();
        } else {
            self.convex.active = false;
        }
        self.stats.cost = cost;
        self.stats.dynamics_defect = defect;
        self.mem.prepared = true;
        let t1 = Instant::now();
        self.stats.time_linearization += (t1 - t0).as_secs_f64();
        // The QP solver's own x0-independent work (condensing, factorisations).
        self.qp_solver.prepare(&self.qp);
        self.stats.time_qp_prepare += t1.elapsed().as_secs_f64();
    }
}

/// Copies matrix `k - 1` of `mats` into matrix `k` (same shape; `k >= 1`), column by
/// column: pieces below glibc's `rep movsb` threshold (2 KiB) take the vector copy, about
/// as fast as one long copy and a small fraction of its instruction count.
fn copy_from_previous(mats: &mut [nalgebra::DMatrix<f64>], k: usize) {
    let (prev, cur) = mats.split_at_mut(k);
    let rows = prev[k - 1].nrows().max(1);
    let (src, dst) = (prev[k - 1].as_slice(), cur[0].as_mut_slice());
    for (d, s) in dst.chunks_mut(rows).zip(src.chunks(rows)) {
        d.copy_from_slice(s);
    }
}

/// Copies the row-major `rows x cols` matrix `src` into the column-major `dst`.
fn transpose_into(src: &[f64], rows: usize, cols: usize, dst: &mut [f64]) {
    if rows == 0 || cols == 0 {
        return; // (`chunks_exact(0)` panics; a model without inputs has NU = 0)
    }
    for (i, row) in src.chunks_exact(cols).take(rows).enumerate() {
        for (j, &v) in row.iter().enumerate() {
            dst[j * rows + i] = v;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::transpose_into;

    #[test]
    fn transpose_copies_and_accepts_empty_shapes() {
        let src = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]; // 2 x 3 row-major
        let mut dst = [0.0; 6];
        transpose_into(&src, 2, 3, &mut dst);
        assert_eq!(dst, [1.0, 4.0, 2.0, 5.0, 3.0, 6.0]);
        transpose_into(&[], 4, 0, &mut []);
        transpose_into(&[], 0, 4, &mut []);
    }
}

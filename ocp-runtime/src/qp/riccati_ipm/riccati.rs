//! Backward Riccati factorisation and solve of the interior-point Newton system.
//!
//! The Newton system of one iteration is the equality-constrained LQ problem
//! `min sum_k 1/2 dv_k' H~_k dv_k + g~_k' dv_k  s.t.  dx_{k+1} = B_k du_k + A_k dx_k + r_pi_k`,
//! `dx_0 = 0`, where `H~_k` is the stage Hessian with the barrier terms of the bound,
//! general and soft constraints condensed into it and `g~_k` the matching gradient
//! (built in `ipm.rs`). With `[B A]` the stage's dynamics matrix:
//!
//! ```text
//! P_N = H~_N,                                   p_N = g~_N
//! H_bar_k = H~_k + [B A]' P_{k+1} [B A],        g_bar_k = g~_k + [B A]' (P_{k+1} r_pi_k + p_{k+1})
//! H_bar_uu = L L',  L_xu = H_bar_xu L^{-T},     P_k = H_bar_xx - L_xu L_xu'
//! l_k = L^{-1} g_bar_u,                         p_k = g_bar_x - L_xu l_k
//! du_k = -L^{-T} (l_k + L_xu' dx_k),            dx_{k+1} = B du_k + A dx_k + r_pi_k
//! dpi_k = P_{k+1} dx_{k+1} + p_{k+1}
//! ```
//!
//! (HPIPM's Cholesky-based backward Riccati recursion.) `factorize` needs only the
//! Hessians; `solve` only the right-hand side, so the predictor and the corrector share one
//! factorisation. Products with `[B A]` run over its dense columns only, unit columns
//! being index picks ([`StageDynamics`]); `P_k = H_bar_xx - L_xu L_xu'` and the products
//! with `P` are register-blocked dense kernels. Nothing allocates.

// Index loops mirror the notation above.
#![allow(clippy::needless_range_loop)]

#[cfg(doc)]
use super::dynamics::StageDynamics;
use super::workspace::Workspace;
use crate::linalg::dense;
use crate::linalg::kernels::{
    axpy, cholesky_lower, copy_lower_block, mirror_lower, solve_lxu, symmetrize_block, trsv_lower,
    trsv_lower_t,
};

/// Factorises the Newton matrix; `stages[k].h` must hold the lower triangle of `H~_k`.
/// Fails with the stage whose `H_bar_uu` is not positive definite.
pub(crate) fn factorize(ws: &mut Workspace, pivot_tol: f64) -> Result<(), usize> {
    let n = ws.stages.len() - 1;
    let isa = ws.isa;
    {
        let st = &mut ws.stages[n];
        symmetrize_block(&st.h, st.nv, 0, st.nx, &mut st.p_full);
    }
    for k in (0..n).rev() {
        let (head, tail) = ws.stages.split_at_mut(k + 1);
        let st = &mut head[k];
        let next = &tail[0];
        let (nu, nx, nv) = (st.nu, st.nx, st.nv);
        // At stage 0 x_0 is fixed: only H_bar_uu (the B columns) is needed.
        let cols = if k == 0 { nu } else { nv };
        st.ba
            .add_quadratic_lower(&next.p_full, &mut ws.w, &mut ws.hdd, &mut st.h, nv, cols);
        cholesky_lower(&mut st.h, nv, nu, pivot_tol).map_err(|_| k)?;
        if k > 0 {
            // L_xu = H_xu L^-T, then P_k = H_bar_xx - L_xu L_xu' as a full matrix.
            solve_lxu(&mut st.h, nv, nu, nx);
            // Lower triangle only, then mirrored: the product below is formed on and below
            // the diagonal (the few entries above it in tiles that straddle it are exact
            // too, and overwritten by the mirror).
            copy_lower_block(&st.h, nv, nu, nx, &mut st.p_full);
            // L_xu' (nu x nx) packed for the product's B operand.
            for c in 0..nu {
                for j in 0..nx {
                    ws.lxu_t[j * nu + c] = st.h[c * nv + nu + j];
                }
            }
            dense::gemm(
                isa,
                -1.0,
                dense::Mat::new(&st.h[nu..], nx, nu, nv),
                dense::Mat::new(&ws.lxu_t, nu, nx, nu),
                dense::MatMut::new(&mut st.p_full, nx, nx, nx),
                dense::Out::AddLower,
            );
            mirror_lower(&mut st.p_full, nx);
        }
    }
    Ok(())
}

/// Solves the Newton system for the right-hand side in `stages[k].g` (`g~_k`) and
/// `stages[k].r_pi`, writing `dv_k` and `dpi_k`. `g` is overwritten. With `same_r_pi`
/// the dynamics right-hand side is that of the previous call (predictor -> corrector)
/// and its products `P_{k+1} r_pi_k` are reused.
pub(crate) fn solve(ws: &mut Workspace, same_r_pi: bool) {
    let n = ws.stages.len() - 1;
    let isa = ws.isa;
    {
        let st = &mut ws.stages[n];
        st.p_vec.copy_from_slice(&st.g[..st.nx]);
    }
    for k in (0..n).rev() {
        let (head, tail) = ws.stages.split_at_mut(k + 1);
        let st = &mut head[k];
        let next = &tail[0];
        let (nu, nx, nv) = (st.nu, st.nx, st.nv);
        if !same_r_pi {
            st.p_rpi.fill(0.0);
            dense::gemv_add(isa, nx, nx, &next.p_full, nx, &st.r_pi, &mut st.p_rpi);
        }
        for i in 0..nx {
            ws.tmp[i] = st.p_rpi[i] + next.p_vec[i];
        }
        st.ba.gemv_t_add(&ws.tmp, &mut st.g);
        trsv_lower(&st.h, nv, nu, &mut st.g[..nu]);
        if k > 0 {
            // p_k = g_bar_x - L_xu l_k, by columns of L_xu.
            let (l, gx) = st.g.split_at(nu);
            st.p_vec.copy_from_slice(gx);
            for j in 0..nu {
                axpy(-l[j], &st.h[j * nv + nu..(j + 1) * nv], &mut st.p_vec);
            }
        }
    }
    // Forward sweep.
    ws.stages[0].dv.fill(0.0);
    for k in 0..n {
        let (head, tail) = ws.stages.split_at_mut(k + 1);
        let st = &mut head[k];
        let next = &mut tail[0];
        let (nu, nx, nv) = (st.nu, st.nx, st.nv);
        // du = g_bar_u-part + L_xu' dx.
        let (du, dx) = st.dv.split_at_mut(nu);
        du.copy_from_slice(&st.g[..nu]);
        dense::gemv_t_add(isa, nx, nu, &st.h[nu..], nv, dx, du);
        trsv_lower_t(&st.h, nv, nu, &mut st.dv[..nu]);
        for j in 0..nu {
            st.dv[j] = -st.dv[j];
        }
        let nnu = next.nu;
        let dx_next = &mut next.dv[nnu..nnu + nx];
        dx_next.copy_from_slice(&st.r_pi);
        st.ba.gemv_add(&st.dv, dx_next);
        st.dpi.copy_from_slice(&next.p_vec);
        dense::gemv_add(isa, nx, nx, &next.p_full, nx, dx_next, &mut st.dpi);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::dense::{isa, Isa};
    use crate::linalg::test_util::lcg;
    use crate::qp::QpDims;
    use nalgebra::{DMatrix, DVector};

    /// Overwrites column `j` of `c` with the unit vector `e_r`.
    fn unit(c: &mut DMatrix<f64>, j: usize, r: usize) {
        c.column_mut(j).fill(0.0);
        c[(r, j)] = 1.0;
    }

    /// The Riccati factorisation and solve give the same direction and multipliers as
    /// a dense solve of the KKT system of the equality-constrained LQ problem; with
    /// `structured`, `[B A]` has the column classes the kernels special-case: unit
    /// columns in B and in A (two of them with the same row, one sharing a row with B's),
    /// zero columns, a single -1 entry.
    fn check_against_dense_kkt(n: usize, nx: usize, nu: usize, structured: bool, isa: Isa) {
        let dims = QpDims::new(n, nx, nu);
        let mut ws = Workspace::new(&dims);
        ws.isa = isa;
        let mut seed = 7u64;
        let nv = nx + nu;
        let mut hs = Vec::new();
        let mut bas = Vec::new();
        for k in 0..=n {
            let nvk = if k < n { nv } else { nx };
            let g = DMatrix::from_fn(nvk, nvk, |_, _| lcg(&mut seed));
            let h = &g * g.transpose() + DMatrix::identity(nvk, nvk) * 0.5;
            let st = &mut ws.stages[k];
            st.h.copy_from_slice(h.as_slice());
            for j in 0..st.nv {
                st.g[j] = lcg(&mut seed);
            }
            if k < n {
                let mut b = DMatrix::from_fn(nx, nu, |_, _| lcg(&mut seed));
                let mut a = DMatrix::from_fn(nx, nx, |_, _| lcg(&mut seed));
                a[(0, 1.min(nx - 1))] = 0.0; // an exact zero inside a dense column
                if structured {
                    if nu >= 1 {
                        unit(&mut b, 0, nx - 1);
                    }
                    if nu >= 2 {
                        b.column_mut(1).fill(0.0);
                    }
                    if nu >= 3 {
                        unit(&mut b, 2, 0);
                    }
                    unit(&mut a, 0, nx / 2);
                    if nx >= 2 {
                        unit(&mut a, 1, nx / 2);
                    }
                    if nx >= 3 {
                        a.column_mut(2).fill(0.0);
                    }
                    if nx >= 5 {
                        unit(&mut a, 4, 0);
                    }
                    if nx >= 6 {
                        unit(&mut a, 5, 3);
                        a[(3, 5)] = -1.0;
                    }
                    if nx >= 8 {
                        unit(&mut a, 7, 7);
                    }
                }
                st.ba.isa = isa;
                st.ba.fill_from(&b, &a);
                for i in 0..nx {
                    st.r_pi[i] = lcg(&mut seed);
                }
                bas.push((b, a));
            }
            hs.push(h);
        }
        let gs: Vec<Vec<f64>> = ws.stages.iter().map(|s| s.g.clone()).collect();
        let rpis: Vec<Vec<f64>> = ws.stages.iter().map(|s| s.r_pi.clone()).collect();
        factorize(&mut ws, 1e-13).unwrap();
        solve(&mut ws, false);

        // Dense KKT: z = [du_0, dx_1, du_1, ..., dx_N], multipliers pi_0..pi_{N-1}.
        let nz = n * nv;
        let m = nz + n * nx;
        let (u_off, x_off) = (|k: usize| k * nv, |k: usize| (k - 1) * nv + nu);
        let mut kkt = DMatrix::zeros(m, m);
        let mut rhs = DVector::zeros(m);
        for k in 0..=n {
            let h = &hs[k];
            let idx = |i: usize| -> Option<usize> {
                if k < n && i < nu {
                    Some(u_off(k) + i)
                } else if k > 0 {
                    Some(x_off(k) + i - if k < n { nu } else { 0 })
                } else {
                    None // dx_0 = 0
                }
            };
            let nvk = h.nrows();
            for i in 0..nvk {
                let Some(zi) = idx(i) else { continue };
                rhs[zi] = -gs[k][i];
                for j in 0..nvk {
                    if let Some(zj) = idx(j) {
                        kkt[(zi, zj)] = h[(i, j)];
                    }
                }
            }
        }
        for (k, (b, a)) in bas.iter().enumerate() {
            let row = nz + k * nx;
            for i in 0..nx {
                for j in 0..nu {
                    kkt[(row + i, u_off(k) + j)] = b[(i, j)];
                    kkt[(u_off(k) + j, row + i)] = b[(i, j)];
                }
                if k > 0 {
                    for j in 0..nx {
                        kkt[(row + i, x_off(k) + j)] = a[(i, j)];
                        kkt[(x_off(k) + j, row + i)] = a[(i, j)];
                    }
                }
                kkt[(row + i, x_off(k + 1) + i)] = -1.0;
                kkt[(x_off(k + 1) + i, row + i)] = -1.0;
                rhs[row + i] = -rpis[k][i];
            }
        }
        let sol = kkt.lu().solve(&rhs).expect("KKT matrix is nonsingular");
        for k in 0..n {
            for j in 0..nu {
                assert!(
                    (ws.stages[k].dv[j] - sol[u_off(k) + j]).abs() < 1e-10,
                    "du_{k}"
                );
            }
            let nnu = ws.stages[k + 1].nu;
            for i in 0..nx {
                let dx = ws.stages[k + 1].dv[nnu + i];
                assert!((dx - sol[x_off(k + 1) + i]).abs() < 1e-10, "dx_{}", k + 1);
                assert!(
                    (ws.stages[k].dpi[i] - sol[nz + k * nx + i]).abs() < 1e-10,
                    "dpi_{k}"
                );
            }
        }
    }

    #[test]
    fn riccati_matches_dense_kkt() {
        // Sizes around the 8- and 4-row tiles, nu = 0, N = 1, nu > nx.
        for &(n, nx, nu) in &[
            (4, 3, 2),
            (1, 1, 1),
            (1, 4, 1),
            (2, 4, 0),
            (3, 9, 3),
            (2, 13, 5),
            (2, 17, 8),
            (1, 12, 9),
            (3, 6, 2),
            (2, 9, 12),
        ] {
            for structured in [false, true] {
                // Both kernel variants (the same one twice on a CPU without AVX2 + FMA).
                for isa in [Isa::BASE, isa()] {
                    check_against_dense_kkt(n, nx, nu, structured, isa);
                }
            }
        }
    }
}

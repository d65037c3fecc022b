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
//! factorisation. Products with `[B A]` run over its nonzeros ([`SparseCols`]).
//! Nothing allocates.

// Index loops mirror the notation above.
#![allow(clippy::needless_range_loop)]

#[cfg(doc)]
use super::kernels::SparseCols;
use super::kernels::{
    cholesky_lower, gemv_sym_full, schur_lower, symmetrize_block, trsv_lower, trsv_lower_t,
};
use super::workspace::Workspace;

/// Factorises the Newton matrix; `stages[k].h` must hold the lower triangle of `H~_k`.
/// Fails with the stage whose `H_bar_uu` is not positive definite.
pub(crate) fn factorize(ws: &mut Workspace, pivot_tol: f64) -> Result<(), usize> {
    let n = ws.stages.len() - 1;
    {
        let st = &mut ws.stages[n];
        symmetrize_block(&st.h, st.nv, 0, st.nx, &mut st.p_full);
    }
    for k in (0..n).rev() {
        let (head, tail) = ws.stages.split_at_mut(k + 1);
        let st = &mut head[k];
        let next = &tail[0];
        let (nu, nx, nv) = (st.nu, st.nx, st.nv);
        st.ba.left_mul(&next.p_full, nx, &mut ws.w);
        st.ba.add_mt_w_lower(&ws.w, &mut st.h, nv);
        cholesky_lower(&mut st.h, nv, nu, pivot_tol).map_err(|_| k)?;
        if k > 0 {
            schur_lower(&mut st.h, nv, nu, nx);
            symmetrize_block(&st.h, nv, nu, nx, &mut st.p_full);
        }
    }
    Ok(())
}

/// Solves the Newton system for the right-hand side in `stages[k].g` (`g~_k`) and
/// `stages[k].r_pi`, writing `dv_k` and `dpi_k`. `g` is overwritten.
pub(crate) fn solve(ws: &mut Workspace) {
    let n = ws.stages.len() - 1;
    {
        let st = &mut ws.stages[n];
        st.p_vec.copy_from_slice(&st.g[..st.nx]);
    }
    for k in (0..n).rev() {
        let (head, tail) = ws.stages.split_at_mut(k + 1);
        let st = &mut head[k];
        let next = &tail[0];
        let (nu, nx, nv) = (st.nu, st.nx, st.nv);
        gemv_sym_full(&next.p_full, nx, &st.r_pi, &next.p_vec, &mut ws.tmp);
        st.ba.gemv_t_add(&ws.tmp, &mut st.g);
        trsv_lower(&st.h, nv, nu, &mut st.g[..nu]);
        if k > 0 {
            for i in 0..nx {
                let mut s = st.g[nu + i];
                for j in 0..nu {
                    s -= st.h[j * nv + nu + i] * st.g[j];
                }
                st.p_vec[i] = s;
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
        for j in 0..nu {
            let mut s = st.g[j];
            for i in 0..nx {
                s += st.h[j * nv + nu + i] * st.dv[nu + i];
            }
            st.dv[j] = s;
        }
        trsv_lower_t(&st.h, nv, nu, &mut st.dv[..nu]);
        for j in 0..nu {
            st.dv[j] = -st.dv[j];
        }
        let nnu = next.nu;
        let dx_next = &mut next.dv[nnu..nnu + nx];
        dx_next.copy_from_slice(&st.r_pi);
        st.ba.gemv_add(&st.dv, dx_next);
        gemv_sym_full(&next.p_full, nx, dx_next, &next.p_vec, &mut st.dpi);
    }
}

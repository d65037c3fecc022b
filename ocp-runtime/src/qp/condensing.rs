//! Full condensing: the stage-wise QP as a dense QP in the stacked inputs.
//!
//! With `u = (u_0, ..., u_{N-1})` (`n = N nu` entries) the states are affine in `u`:
//! `x_k = G_k u + xbar_k`, where `xbar` is the free response (`xbar_0 = x0`,
//! `xbar_{k+1} = A_k xbar_k + b_k`) and `G_k` (nx x k nu, the columns of inputs after
//! `k - 1` are zero and not stored) follows `G_{k+1} = [A_k G_k  B_k]`. Then
//!
//! ```text
//! H = sum_{k<N} E_k' R_k E_k + (E_k' S_k G_k + G_k' S_k' E_k) + sum_{k>=1} G_k' Q_k G_k
//! f = sum_{k<N} E_k' (r_k + S_k xbar_k) + sum_{k>=1} G_k' (Q_k xbar_k + q_k)
//! ```
//!
//! (`E_k` picks `u_k`), and every constraint row is `a' u + c` with `a` a row of `G_k`
//! (state bounds), a unit vector (input bounds) or `C_k G_k + D_k E_k` (general rows).
//!
//! `H` is formed one of two ways, whichever costs fewer multiply-adds for the sizes and the
//! non-zeros of `Q` ([`HessianCondensing`]):
//!
//! - **forward**, the sum above term by term: `O(N^3 nx nu^2)` for the `G_k' Q_k G_k`;
//! - **backward** (Frison's `O(N^2 nx nu^2)` condensing): with `P_N = Q_N`,
//!   `P_j = Q_j + A_j' P_{j+1} A_j` (the cost-to-go of the state terms, no input eliminated),
//!   the block column `j` is
//!   `H_jj = R_j + B_j' P_{j+1} B_j` and `H_[<j], j = G_j' (A_j' P_{j+1} B_j + S_j')`, since
//!   every later state's sensitivity to `u_i`, `i < j`, passes through `x_{j+1} = A_j x_j + ...`.
//!   `O(N nx^3 + N^2 nx nu^2)`: at N = 40 on the tray's 40 states and 8 inputs about a
//!   quarter of the forward sum.
//!
//! The dense products run on the register-blocked kernels of the Riccati solver; nothing
//! allocates after construction. `G` costs `O(N^2 nx^2 nu)` (less where `A` has unit
//! columns), about 1.2 M multiply-adds with `H` for the tray's 37 states, 7 inputs and
//! N = 10.

// Index loops mirror the stage/row notation.
#![allow(clippy::needless_range_loop)]

use super::{OcpQp, QpDims};
use crate::linalg::dense::{self, Isa};
use crate::linalg::kernels::axpy;
#[cfg(doc)]
use crate::linalg::kernels::cholesky_lower;

/// How [`Condensed`] forms the Hessian (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum HessianCondensing {
    /// The sum of `E' R E`, the cross terms and `G_k' Q_k G_k`.
    Forward,
    /// The backward recursion over `P_j = Q_j + A_j' P_{j+1} A_j`.
    Backward,
}

impl HessianCondensing {
    /// Multiply-adds of `(forward, backward)` for horizon `nn`, sizes `nx`, `nu` and
    /// `q_nonzeros` non-zeros in `Q`: forward `sum_k (k nu)^2 nx / 2 + k nu q_nonzeros`,
    /// backward `sum_j 2 nx^3 + 2 nx^2 nu + j nu (nu + 1) nx`. (The sensitivities `G`,
    /// which both need, cost the same either way.)
    pub(crate) fn costs(nn: usize, nx: usize, nu: usize, q_nonzeros: usize) -> (usize, usize) {
        let (mut forward, mut backward) = (0usize, 0usize);
        for k in 0..=nn {
            forward += (k * nu).pow(2) * nx / 2 + k * nu * q_nonzeros;
            backward += 2 * nx.pow(3) + 2 * nx * nx * nu + k * nu * (nu + 1) * nx;
        }
        (forward, backward)
    }

    /// The method with the smaller count of [`Self::costs`].
    pub(crate) fn choose(nn: usize, nx: usize, nu: usize, q_nonzeros: usize) -> Self {
        let (forward, backward) = Self::costs(nn, nx, nu, q_nonzeros);
        if backward < forward {
            HessianCondensing::Backward
        } else {
            HessianCondensing::Forward
        }
    }
}

/// The condensed Hessian, gradient and sensitivities of one QP.
#[derive(Debug, Clone)]
pub(crate) struct Condensed {
    pub(crate) isa: Isa,
    /// Horizon, state and input sizes, `n = N nu`.
    pub(crate) horizon: usize,
    pub(crate) nx: usize,
    pub(crate) nu: usize,
    pub(crate) n: usize,
    /// `G_k` for k = 0..=N (nx x k nu, column-major, leading dimension nx) at `g_start[k]`:
    /// one after the other (at `g_off[k]`), or, when the dynamics are the same at every
    /// stage, all of them tails of one array `[A^{N-1} B, ..., A B, B]` (`G_k` is its last
    /// `k` blocks: no copies of the blocks they share).
    g: Vec<f64>,
    g_off: Vec<usize>,
    g_start: Vec<usize>,
    /// `G_k'` (k nu x nx, leading dimension `n`), scratch of the Hessian products.
    gt: Vec<f64>,
    /// `Q_k G_k` / `G_k' Q_k` (k nu x nx, leading dimension `n`) and `S_k G_k`, scratch.
    qg: Vec<f64>,
    /// Non-zeros of `Q_k` by column: `(row, value)` from `qnz_start[j]`, scratch.
    qnz: Vec<(usize, f64)>,
    qnz_start: Vec<usize>,
    /// The columns of the latest `A_k` classified, for the products `A_k G`.
    a: StructuredA,
    /// How the last [`Self::build_matrices`] formed `H`.
    pub(crate) hessian: HessianCondensing,
    /// The method to use, or `None` for the cheaper by [`HessianCondensing::choose`].
    pub(crate) force_hessian: Option<HessianCondensing>,
    /// Scratch of the backward recursion: `P_{j+1}` (nx x nx), `A_j'` (nx x nx), `P A`
    /// (nx x nx), `P B` (nx x nu), `A' P B + S'` (nx x nu).
    p_mat: Vec<f64>,
    a_t: Vec<f64>,
    pa: Vec<f64>,
    pb: Vec<f64>,
    m_j: Vec<f64>,
    /// Free response `xbar_k`, k = 0..=N (nx each).
    pub(crate) xbar: Vec<f64>,
    /// `H` (n x n, column-major), full.
    pub(crate) h: Vec<f64>,
    /// Its Cholesky factor `L` (lower triangle, `H = L L'`).
    pub(crate) l: Vec<f64>,
    /// `f` (n).
    pub(crate) f: Vec<f64>,
    /// Scratch of the factorisation: the original diagonal and a packed panel.
    diag: Vec<f64>,
    /// `Q_k xbar_k + q_k` (nx), scratch of the gradient.
    w: Vec<f64>,
    panel: Vec<f64>,
    panel_t: Vec<f64>,
}

impl Condensed {
    pub(crate) fn new(dims: &QpDims) -> Self {
        let (nn, nx, nu) = (dims.n, dims.nx, dims.nu);
        let n = nn * nu;
        let mut g_off = Vec::with_capacity(nn + 2);
        let mut off = 0;
        for k in 0..=nn {
            g_off.push(off);
            off += nx * k * nu;
        }
        g_off.push(off);
        Self {
            isa: dense::isa(),
            horizon: nn,
            nx,
            nu,
            n,
            g: vec![0.0; off],
            g_start: g_off[..=nn].to_vec(),
            g_off,
            gt: vec![0.0; n * nx],
            qg: vec![0.0; nx.max(nu) * n],
            qnz: Vec::with_capacity(nx * nx),
            qnz_start: Vec::with_capacity(nx + 1),
            a: StructuredA {
                dense: vec![0.0; nx * nx],
                dense_idx: Vec::with_capacity(nx),
                unit: Vec::with_capacity(nx),
                rows: vec![0.0; nx * n],
            },
            hessian: HessianCondensing::Forward,
            force_hessian: None,
            p_mat: vec![0.0; nx * nx],
            a_t: vec![0.0; nx * nx],
            pa: vec![0.0; nx * nx],
            pb: vec![0.0; nx * nu],
            m_j: vec![0.0; nx * nu],
            xbar: vec![0.0; (nn + 1) * nx],
            h: vec![0.0; n * n],
            l: vec![0.0; n * n],
            f: vec![0.0; n],
            diag: vec![0.0; n],
            w: vec![0.0; nx],
            panel: vec![0.0; 8 * n],
            panel_t: vec![0.0; 8 * n],
        }
    }

    /// `G_k` (nx x k nu, leading dimension nx).
    pub(crate) fn g_block(&self, k: usize) -> &[f64] {
        g_of(&self.g, &self.g_start, k, self.nx * self.nu)
    }

    /// Builds `G`, `xbar`, `H` and `f` from `qp`.
    #[cfg(test)]
    pub(crate) fn build(&mut self, qp: &OcpQp) {
        self.build_matrices(qp);
        self.build_vectors(qp);
    }

    /// Builds the sensitivities `G` and the Hessian `H`: everything that does not depend
    /// on `x0` or on the QP's vectors (`b`, `q`, `r`).
    pub(crate) fn build_matrices(&mut self, qp: &OcpQp) {
        let (nn, nx, nu) = (self.horizon, self.nx, self.nu);
        let isa = self.isa;
        // Sensitivities.
        // While the dynamics are the same at every stage so far (the tray's matrices held
        // over the horizon), G_{k+1} = [A G_k[:, ..nu]  G_k]: only the oldest input's block
        // is new.
        let same_dynamics = (1..nn).all(|k| {
            qp.a[k].as_slice() == qp.a[k - 1].as_slice()
                && qp.b[k].as_slice() == qp.b[k - 1].as_slice()
        });
        if same_dynamics && nn > 0 {
            self.toeplitz_sensitivities(qp);
        } else {
            self.g_start.copy_from_slice(&self.g_off[..=nn]);
        }
        let mut invariant = true;
        for k in 0..nn {
            if same_dynamics {
                break;
            }
            let (a, b) = (qp.a[k].as_slice(), qp.b[k].as_slice());
            let kc = k * nu;
            let same_a = k > 0 && a == qp.a[k - 1].as_slice();
            invariant &= k == 0 || (same_a && b == qp.b[k - 1].as_slice());
            if !same_a {
                self.a.classify(a, nx);
            }
            let (head, tail) = self.g.split_at_mut(self.g_off[k + 1]);
            let gk = &head[self.g_off[k]..];
            let gk1 = &mut tail[..nx * (k + 1) * nu];
            // With invariant dynamics only the first block is multiplied; the others
            // are G_k's, one block later.
            let kc = if invariant && k > 0 {
                gk1[nx * nu..nx * (k + 1) * nu].copy_from_slice(&gk[..nx * kc]);
                nu
            } else {
                kc
            };
            let gk1 = &mut gk1[..nx * (kc + nu)];
            // G_{k+1}[:, ..kc] = A_k G_k.
            self.a.product(isa, nx, gk, kc, gk1);
            let k_full = k * nu;
            if kc == k_full {
                gk1[nx * kc..].copy_from_slice(b);
            }
        }
        if qp.q_hess.len() > 1 && nn > 0 {
            self.scan_q(qp.q_hess[1].as_slice());
        }
        let method = self
            .force_hessian
            .unwrap_or_else(|| HessianCondensing::choose(nn, nx, nu, self.qnz.len()));
        self.hessian = method;
        match method {
            HessianCondensing::Forward => self.hessian_forward(qp),
            HessianCondensing::Backward => self.hessian_backward(qp),
        }
    }

    /// `H` as the sum of its terms (see the module docs), lower triangle then mirrored.
    fn hessian_forward(&mut self, qp: &OcpQp) {
        let (nn, nx, nu, n) = (self.horizon, self.nx, self.nu, self.n);
        let isa = self.isa;
        // Input Hessians.
        self.h.fill(0.0);
        for k in 0..nn {
            let o = k * nu;
            let r = qp.r_hess[k].as_slice();
            for j in 0..nu {
                for i in 0..nu {
                    self.h[(o + j) * n + o + i] += r[j * nu + i];
                }
            }
            // Cross terms E_k' S_k G_k (rows o.., columns 0..k nu) and their transpose.
            if k > 0 && qp.s_cross[k].iter().any(|&v| v != 0.0) {
                let kc = k * nu;
                let s = qp.s_cross[k].as_slice();
                // S_k G_k (nu x kc) into qg, then scattered both ways.
                dense::gemm(
                    isa,
                    1.0,
                    dense::Mat::new(s, nu, nx, nu),
                    dense::Mat::new(g_of(&self.g, &self.g_start, k, nx * nu), nx, kc, nx),
                    dense::MatMut::new(&mut self.qg, nu, kc, nu),
                    dense::Out::Set,
                );
                for c in 0..kc {
                    for i in 0..nu {
                        let v = self.qg[c * nu + i];
                        self.h[c * n + o + i] += v;
                        self.h[(o + i) * n + c] += v;
                    }
                }
            }
        }
        // State terms: H += G_k' Q_k G_k (lower triangle), with T = G_k' Q_k formed from the non-zeros of Q_k (diagonal plus small blocks
        // in least-squares tracking costs).
        for k in 1..=nn {
            let kc = k * nu;
            let q = qp.q_hess[k].as_slice();
            let same_q = k > 1 && q == qp.q_hess[k - 1].as_slice();
            if !same_q {
                self.scan_q(q);
            }
            let gk = g_of(&self.g, &self.g_start, k, nx * nu);
            for i in 0..nx {
                for c in 0..kc {
                    self.gt[i * n + c] = gk[c * nx + i];
                }
            }
            if 4 * self.qnz.len() > nx * nx {
                dense::gemm(
                    isa,
                    1.0,
                    dense::Mat::new(&self.gt, kc, nx, n),
                    dense::Mat::new(q, nx, nx, nx),
                    dense::MatMut::new(&mut self.qg, kc, nx, n),
                    dense::Out::Set,
                );
            } else {
                for j in 0..nx {
                    let t = &mut self.qg[j * n..j * n + kc];
                    t.fill(0.0);
                    for &(i, v) in &self.qnz[self.qnz_start[j]..self.qnz_start[j + 1]] {
                        axpy(v, &self.gt[i * n..i * n + kc], t);
                    }
                }
            }
            dense::gemm(
                isa,
                1.0,
                dense::Mat::new(&self.qg, kc, nx, n),
                dense::Mat::new(gk, nx, kc, nx),
                dense::MatMut::new(&mut self.h, kc, kc, n),
                dense::Out::AddLower,
            );
        }
        // The state terms filled the lower triangle only (the input and cross terms both):
        // mirror it.
        for j in 0..n {
            for i in j + 1..n {
                self.h[i * n + j] = self.h[j * n + i];
            }
        }
    }

    /// `H` by the backward recursion of the module docs: block column `j` from
    /// `P_{j+1}`, above the diagonal and on it, then mirrored.
    fn hessian_backward(&mut self, qp: &OcpQp) {
        let (nn, nx, nu, n) = (self.horizon, self.nx, self.nu, self.n);
        let isa = self.isa;
        self.p_mat.copy_from_slice(qp.q_hess[nn].as_slice());
        for j in (0..nn).rev() {
            let (a, b) = (qp.a[j].as_slice(), qp.b[j].as_slice());
            // P B (nx x nu).
            dense::gemm(
                isa,
                1.0,
                dense::Mat::new(&self.p_mat, nx, nx, nx),
                dense::Mat::new(b, nx, nu, nx),
                dense::MatMut::new(&mut self.pb, nx, nu, nx),
                dense::Out::Set,
            );
            // H_jj = R_j + B' P B.
            let o = j * nu;
            let r = qp.r_hess[j].as_slice();
            for c in 0..nu {
                for i in 0..nu {
                    let bpb: f64 = (0..nx).map(|t| b[i * nx + t] * self.pb[c * nx + t]).sum();
                    self.h[(o + c) * n + o + i] = r[c * nu + i] + bpb;
                }
            }
            if j == 0 {
                break;
            }
            for c in 0..nx {
                for r in 0..nx {
                    self.a_t[r * nx + c] = a[c * nx + r];
                }
            }
            // M_j = A' P B + S' (nx x nu).
            dense::gemm(
                isa,
                1.0,
                dense::Mat::new(&self.a_t, nx, nx, nx),
                dense::Mat::new(&self.pb, nx, nu, nx),
                dense::MatMut::new(&mut self.m_j, nx, nu, nx),
                dense::Out::Set,
            );
            let s_j = qp.s_cross[j].as_slice();
            for c in 0..nu {
                for t in 0..nx {
                    self.m_j[c * nx + t] += s_j[t * nu + c];
                }
            }
            // H[..o, o..o + nu] = G_j' M_j.
            let gj = g_of(&self.g, &self.g_start, j, nx * nu);
            for i in 0..nx {
                for c in 0..o {
                    self.gt[i * n + c] = gj[c * nx + i];
                }
            }
            dense::gemm(
                isa,
                1.0,
                dense::Mat::new(&self.gt, o, nx, n),
                dense::Mat::new(&self.m_j, nx, nu, nx),
                dense::MatMut::new(&mut self.h[o * n..], o, nu, n),
                dense::Out::Set,
            );
            // P_j = Q_j + A' (P A).
            dense::gemm(
                isa,
                1.0,
                dense::Mat::new(&self.p_mat, nx, nx, nx),
                dense::Mat::new(a, nx, nx, nx),
                dense::MatMut::new(&mut self.pa, nx, nx, nx),
                dense::Out::Set,
            );
            self.p_mat.copy_from_slice(qp.q_hess[j].as_slice());
            dense::gemm(
                isa,
                1.0,
                dense::Mat::new(&self.a_t, nx, nx, nx),
                dense::Mat::new(&self.pa, nx, nx, nx),
                dense::MatMut::new(&mut self.p_mat, nx, nx, nx),
                dense::Out::Add,
            );
        }
        // Block columns hold the upper triangle (and the diagonal blocks): mirror it.
        for j in 0..n {
            for i in j + 1..n {
                self.h[j * n + i] = self.h[i * n + j];
            }
        }
    }

    /// Builds the free response `xbar` (from `x0`) and the gradient `f` for the `G` of
    /// [`Self::build_matrices`] (same data but the vectors): the work of a solve that
    /// depends on the measured state, `O(N nx (nx + N nu))`.
    pub(crate) fn build_vectors(&mut self, qp: &OcpQp) {
        let (nn, nx, nu) = (self.horizon, self.nx, self.nu);
        let isa = self.isa;
        self.xbar[..nx].copy_from_slice(qp.x0.as_slice());
        for k in 0..nn {
            let (xk, xk1) = self.xbar.split_at_mut((k + 1) * nx);
            let xk = &xk[k * nx..];
            let xk1 = &mut xk1[..nx];
            xk1.copy_from_slice(qp.b_offset[k].as_slice());
            dense::gemv_add(isa, nx, nx, qp.a[k].as_slice(), nx, xk, xk1);
        }
        // f_k = r_k + S_k xbar_k on the inputs of stage k, then
        // f[..k nu] += G_k' (Q_k xbar_k + q_k) for the states.
        for k in 0..nn {
            let fk = &mut self.f[k * nu..(k + 1) * nu];
            fk.copy_from_slice(qp.r_grad[k].as_slice());
            let xk = &self.xbar[k * nx..(k + 1) * nx];
            dense::gemv_add(isa, nu, nx, qp.s_cross[k].as_slice(), nu, xk, fk);
        }
        for k in 1..=nn {
            let w = &mut self.w;
            w.copy_from_slice(qp.q_grad[k].as_slice());
            let xk = &self.xbar[k * nx..(k + 1) * nx];
            dense::gemv_add(isa, nx, nx, qp.q_hess[k].as_slice(), nx, xk, w);
            let gk = g_of(&self.g, &self.g_start, k, nx * nu);
            dense::gemv_t_add(isa, nx, k * nu, gk, nx, &self.w, &mut self.f[..k * nu]);
        }
    }

    /// The non-zeros of `q` (nx x nx) by column.
    fn scan_q(&mut self, q: &[f64]) {
        let nx = self.nx;
        self.qnz.clear();
        self.qnz_start.clear();
        for j in 0..nx {
            self.qnz_start.push(self.qnz.len());
            for i in 0..nx {
                let v = q[j * nx + i];
                if v != 0.0 {
                    self.qnz.push((i, v));
                }
            }
        }
        self.qnz_start.push(self.qnz.len());
    }

    /// The sensitivities of dynamics that are the same at every stage: `T_j = A^j B` into
    /// one array `[T_{N-1}, ..., T_1, T_0]` (nx x N nu), `G_k` its last `k` blocks.
    fn toeplitz_sensitivities(&mut self, qp: &OcpQp) {
        let (nn, nx, nu) = (self.horizon, self.nx, self.nu);
        let isa = self.isa;
        let block = nx * nu;
        for k in 0..=nn {
            self.g_start[k] = (nn - k) * block;
        }
        self.a.classify(qp.a[0].as_slice(), nx);
        self.g[(nn - 1) * block..nn * block].copy_from_slice(qp.b[0].as_slice());
        for j in (0..nn - 1).rev() {
            // Block j = A (block j + 1).
            let (head, tail) = self.g.split_at_mut((j + 1) * block);
            self.a
                .product(isa, nx, &tail[..block], nu, &mut head[j * block..]);
        }
    }

    /// Cholesky factor of `H` into `l`; fails with the column whose pivot is not positive.
    ///
    /// Right-looking by panels of `PANEL` columns: each panel is factored column by
    /// column (as [`cholesky_lower`], but a pivot at most `pivot_tol` times the original
    /// diagonal fails instead of being floored),
    /// then the trailing matrix takes the panel's product `-L21 L21'` through the
    /// register-blocked kernel, where most of the `n^3 / 6` multiply-adds run.
    pub(crate) fn factor(&mut self, pivot_tol: f64) -> Result<(), usize> {
        const PANEL: usize = 8;
        let n = self.n;
        self.l.copy_from_slice(&self.h);
        for j in 0..n {
            self.diag[j] = self.h[j * n + j].abs().max(1.0);
        }
        let mut j0 = 0;
        while j0 < n {
            let jb = PANEL.min(n - j0);
            for j in j0..j0 + jb {
                let (left, col) = self.l.split_at_mut(j * n);
                let col = &mut col[..n];
                for m in j0..j {
                    let ljm = left[m * n + j];
                    if ljm != 0.0 {
                        axpy(-ljm, &left[m * n + j..(m + 1) * n], &mut col[j..]);
                    }
                }
                // H must be positive definite: the dual needs L^-1, and a floored pivot
                // would blow its rows up (a semidefinite H is a failure, left to a
                // fallback solver).
                let d = col[j];
                if !d.is_finite() || d <= pivot_tol * self.diag[j] {
                    return Err(j);
                }
                let sq = d.sqrt();
                col[j] = sq;
                let inv = 1.0 / sq;
                for v in &mut col[j + 1..] {
                    *v *= inv;
                }
            }
            let t0 = j0 + jb;
            let m2 = n - t0;
            if m2 > 0 {
                // L21 (m2 x jb) and its transpose, packed, then A22 -= L21 L21'.
                for c in 0..jb {
                    let src = &self.l[(j0 + c) * n + t0..(j0 + c + 1) * n];
                    self.panel[c * m2..(c + 1) * m2].copy_from_slice(src);
                    for (i, &v) in src.iter().enumerate() {
                        self.panel_t[i * jb + c] = v;
                    }
                }
                dense::gemm(
                    self.isa,
                    -1.0,
                    dense::Mat::new(&self.panel, m2, jb, m2),
                    dense::Mat::new(&self.panel_t, jb, m2, jb),
                    dense::MatMut::new(&mut self.l[t0 * n + t0..], m2, m2, n),
                    dense::Out::AddLower,
                );
            }
            j0 = t0;
        }
        Ok(())
    }

    /// Row `i` (HPIPM numbering) of stage `k` as `a' u + c`: writes `a` (n entries) and
    /// returns `c`. `k = 0` state rows are not rows of the dense QP (x0 is fixed).
    pub(crate) fn row(&self, qp: &OcpQp, k: usize, i: usize, a: &mut [f64]) -> f64 {
        let (nx, nu, n) = (self.nx, self.nu, self.n);
        let nuk = qp.dims.nu_at(k);
        a[..n].fill(0.0);
        let xk = &self.xbar[k * nx..(k + 1) * nx];
        let gk = self.g_block(k);
        let kc = k * nu;
        if i < nuk {
            a[k * nu + i] = 1.0;
            0.0
        } else if i < nuk + nx {
            let r = i - nuk;
            for c in 0..kc {
                a[c] = gk[c * nx + r];
            }
            xk[r]
        } else {
            let r = i - nuk - nx;
            let cm = &qp.c[k];
            let mut c0 = 0.0;
            for j in 0..nx {
                let v = cm[(r, j)];
                if v != 0.0 {
                    c0 += v * xk[j];
                    for c in 0..kc {
                        a[c] += v * gk[c * nx + j];
                    }
                }
            }
            for j in 0..nuk {
                a[k * nu + j] += qp.d[k][(r, j)];
            }
            c0
        }
    }
}

/// The columns of a dynamics matrix `A` (nx x nx): dense ones packed (nx x nd), unit ones
/// `e_r` as (column, row), zero ones left out; and the matching rows of an operand gathered
/// (nd x cols), scratch.
#[derive(Debug, Clone)]
struct StructuredA {
    dense: Vec<f64>,
    dense_idx: Vec<usize>,
    unit: Vec<(usize, usize)>,
    rows: Vec<f64>,
}

impl StructuredA {
    /// Splits the columns of `a` (nx x nx) into zero, unit (`e_r`) and dense ones.
    fn classify(&mut self, a: &[f64], nx: usize) {
        self.dense_idx.clear();
        self.unit.clear();
        for j in 0..nx {
            let col = &a[j * nx..(j + 1) * nx];
            let nnz = col.iter().filter(|&&v| v != 0.0).count();
            if nnz == 0 {
                continue;
            }
            if nnz == 1 {
                let r = col.iter().position(|&v| v != 0.0).unwrap_or(0);
                if col[r] == 1.0 {
                    self.unit.push((j, r));
                    continue;
                }
            }
            let d = self.dense_idx.len();
            self.dense[d * nx..(d + 1) * nx].copy_from_slice(col);
            self.dense_idx.push(j);
        }
    }

    /// `dst = A src` over `cols` columns (nx each): the dense columns' product, plus the
    /// unit columns' rows.
    fn product(&mut self, isa: dense::Isa, nx: usize, src: &[f64], cols: usize, dst: &mut [f64]) {
        let nd = self.dense_idx.len();
        for c in 0..cols {
            for (d, &j) in self.dense_idx.iter().enumerate() {
                self.rows[c * nd + d] = src[c * nx + j];
            }
        }
        if nd > 0 {
            dense::gemm(
                isa,
                1.0,
                dense::Mat::new(&self.dense, nx, nd, nx),
                dense::Mat::new(&self.rows, nd, cols, nd),
                dense::MatMut::new(dst, nx, cols, nx),
                dense::Out::Set,
            );
        } else {
            dst[..nx * cols].fill(0.0);
        }
        for &(j, r) in &self.unit {
            for c in 0..cols {
                dst[c * nx + r] += src[c * nx + j];
            }
        }
    }
}

/// `G_k` (nx x k nu) of the sensitivities `g` laid out from `start` (`block` = nx nu).
fn g_of<'a>(g: &'a [f64], start: &[usize], k: usize, block: usize) -> &'a [f64] {
    &g[start[k]..start[k] + k * block]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::test_util::lcg;
    use crate::qp::residuals::row_value;
    use nalgebra::{DMatrix, DVector};

    /// The condensed objective and rows equal the stage-wise ones at random inputs.
    #[test]
    fn condensed_objective_and_rows_match_the_stagewise_ones() {
        let (nn, nx, nu, ng) = (4, 5, 2, 2);
        let mut dims = QpDims::new(nn, nx, nu);
        dims.ng = vec![ng; nn + 1];
        let mut qp = OcpQp::new(dims).unwrap();
        let mut s = 3u64;
        for k in 0..=nn {
            let m = DMatrix::from_fn(nx, nx, |_, _| lcg(&mut s));
            qp.q_hess[k] = &m * m.transpose();
            qp.q_grad[k] = DVector::from_fn(nx, |_, _| lcg(&mut s));
            qp.c[k] = DMatrix::from_fn(ng, nx, |_, _| lcg(&mut s));
            if k < nn {
                qp.d[k] = DMatrix::from_fn(ng, nu, |_, _| lcg(&mut s));
                qp.a[k] = DMatrix::from_fn(nx, nx, |_, _| lcg(&mut s));
                // Integrator-chain columns (unit, off the diagonal too) and a zero one:
                // the structured product G_{k+1} = A_k G_k special-cases them.
                for (j, r) in [(0, 0), (2, 3)] {
                    qp.a[k].column_mut(j).fill(0.0);
                    qp.a[k][(r, j)] = 1.0;
                }
                qp.a[k].column_mut(4).fill(0.0);
                qp.b[k] = DMatrix::from_fn(nx, nu, |_, _| lcg(&mut s));
                qp.b_offset[k] = DVector::from_fn(nx, |_, _| lcg(&mut s));
                let m = DMatrix::from_fn(nu, nu, |_, _| lcg(&mut s));
                qp.r_hess[k] = &m * m.transpose() + DMatrix::identity(nu, nu);
                qp.s_cross[k] = DMatrix::from_fn(nu, nx, |_, _| 0.1 * lcg(&mut s));
                qp.r_grad[k] = DVector::from_fn(nu, |_, _| lcg(&mut s));
            }
        }
        qp.x0 = DVector::from_fn(nx, |_, _| lcg(&mut s));
        check_condensed(&qp, &mut s);
        // Dynamics and weights held over the horizon: one array of blocks A^j B.
        for k in 1..nn {
            qp.a[k] = qp.a[0].clone();
            qp.b[k] = qp.b[0].clone();
            qp.q_hess[k] = qp.q_hess[1].clone();
        }
        check_condensed(&qp, &mut s);
        // Held up to the last stage: the shifted-block path of the stage-wise layout.
        qp.b[nn - 1] = DMatrix::from_fn(nx, nu, |_, _| lcg(&mut s));
        check_condensed(&qp, &mut s);
    }

    fn check_condensed(qp: &OcpQp, s: &mut u64) {
        let mut h = Vec::new();
        for method in [HessianCondensing::Forward, HessianCondensing::Backward] {
            let mut c = Condensed::new(&qp.dims);
            c.force_hessian = Some(method);
            c.build(qp);
            assert_eq!(c.hessian, method);
            check_condensed_with(qp, &c, s);
            h.push(c.h);
        }
        // Both ways give one Hessian, to rounding.
        let scale = h[0].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for (a, b) in h[0].iter().zip(&h[1]) {
            assert!((a - b).abs() <= 1e-12 * scale, "{a} vs {b}");
        }
    }

    fn check_condensed_with(qp: &OcpQp, c: &Condensed, s: &mut u64) {
        let (nn, nx, nu) = (qp.dims.n, qp.dims.nx, qp.dims.nu);
        let n = nn * nu;
        let h = DMatrix::from_column_slice(n, n, &c.h);
        let f = DVector::from_column_slice(&c.f);
        let obj0 = {
            let mut sol = crate::qp::QpSolution::new(&qp.dims);
            let u = DVector::zeros(n);
            simulate(qp, &u, &mut sol);
            qp.objective(&sol)
        };
        let mut a = vec![0.0; n];
        for _ in 0..3 {
            let u = DVector::from_fn(n, |_, _| lcg(s));
            let mut sol = crate::qp::QpSolution::new(&qp.dims);
            simulate(qp, &u, &mut sol);
            let want = qp.objective(&sol) - obj0;
            let got = 0.5 * u.dot(&(&h * &u)) + f.dot(&u);
            assert!(
                (got - want).abs() < 1e-10 * (1.0 + want.abs()),
                "{got} vs {want}"
            );
            for k in 0..=nn {
                for i in 0..qp.dims.rows_at(k) {
                    if k == 0 && (nu..nu + nx).contains(&i) {
                        continue;
                    }
                    let c0 = c.row(qp, k, i, &mut a);
                    let got = a.iter().zip(u.iter()).map(|(x, y)| x * y).sum::<f64>() + c0;
                    let want = row_value(qp, &sol, k, i);
                    assert!(
                        (got - want).abs() < 1e-10 * (1.0 + want.abs()),
                        "row ({k},{i})"
                    );
                }
            }
        }
    }

    /// The panel factorisation equals the column-by-column one (sizes around the panel
    /// width, a pivot at the floor).
    #[test]
    fn panel_cholesky_matches_the_unblocked_one() {
        let mut s = 5u64;
        for (nn, nu) in [(1, 3), (2, 4), (3, 3), (5, 7), (10, 7)] {
            let dims = QpDims::new(nn, 2, nu);
            let mut c = Condensed::new(&dims);
            let n = nn * nu;
            let g = DMatrix::from_fn(n, n, |_, _| lcg(&mut s));
            let h = &g * g.transpose() + DMatrix::identity(n, n) * 0.1;
            c.h.copy_from_slice(h.as_slice());
            c.factor(1e-14).unwrap();
            let mut want = c.h.clone();
            crate::linalg::kernels::cholesky_lower(&mut want, n, n, 1e-14).unwrap();
            for j in 0..n {
                for i in j..n {
                    let (a, b) = (c.l[j * n + i], want[j * n + i]);
                    assert!(
                        (a - b).abs() < 1e-11 * (1.0 + b.abs()),
                        "({i},{j}) {a} vs {b}"
                    );
                }
            }
        }
    }

    fn simulate(qp: &OcpQp, u: &DVector<f64>, sol: &mut crate::qp::QpSolution) {
        let nu = qp.dims.nu;
        sol.x[0] = qp.x0.clone();
        for k in 0..qp.dims.n {
            sol.u[k] = u.rows(k * nu, nu).into_owned();
            sol.x[k + 1] = &qp.a[k] * &sol.x[k] + &qp.b[k] * &sol.u[k] + &qp.b_offset[k];
        }
    }
}

//! Memory kept between calls (plan and problem data) and scratch workspace, both sized
//! once at construction (acados's memory / workspace split).
//!
//! Everything is a flat, stage-major `Vec<f64>`: stage `k` of a quantity of size `m` is
//! `[k * m .. (k + 1) * m]`; matrices are row-major within their stage.

use super::hessian::HessianPattern;

/// Plan and problem data, kept between calls.
#[derive(Debug, Clone)]
pub(crate) struct SqpMemory {
    /// Horizon N.
    pub n: usize,
    /// Linearisation point / current plan of states, `(N + 1) x NX`.
    pub x: Vec<f64>,
    /// Linearisation point / current plan of inputs, `N x NU`.
    pub u: Vec<f64>,
    /// Parameters `p_k`, `(N + 1) x NP`.
    pub p: Vec<f64>,
    /// Stage references `y_ref_k`, `N x NY`.
    pub y_ref: Vec<f64>,
    /// Terminal reference, NYN.
    pub y_ref_n: Vec<f64>,
    /// Stage weights `W_k`, `N x NY x NY`, symmetric, row-major.
    pub w: Vec<f64>,
    /// Terminal weight `W_N`, NYN x NYN, symmetric, row-major.
    pub w_n: Vec<f64>,
    /// Whether `W_k` is diagonal (kept by the setters; selects the cheap Gauss-Newton).
    pub w_diag: Vec<bool>,
    /// Whether `W_N` is diagonal.
    pub w_n_diag: bool,
    /// State bounds, `(N + 1) x NX` (stage 0 unused).
    pub lbx: Vec<f64>,
    /// State bounds, `(N + 1) x NX` (stage 0 unused).
    pub ubx: Vec<f64>,
    /// Input bounds, `N x NU`.
    pub lbu: Vec<f64>,
    /// Input bounds, `N x NU`.
    pub ubu: Vec<f64>,
    /// Path-constraint bounds, `N x NH`.
    pub lh: Vec<f64>,
    /// Path-constraint bounds, `N x NH`.
    pub uh: Vec<f64>,
    /// Lower bounds of the terminal constraints `h_N`, NHN.
    pub lhn: Vec<f64>,
    /// Upper bounds of the terminal constraints `h_N`, NHN.
    pub uhn: Vec<f64>,
    /// Whether the next `prepare` shifts the plan (a `feedback` ran since the last one).
    pub needs_shift: bool,
    /// Whether the QP data match the current plan (a linearisation ran since the last
    /// update of the plan).
    pub prepared: bool,
    /// Whether the QP solution holds a usable warm start.
    pub qp_warm: bool,
}

impl SqpMemory {
    /// Memory for horizon `n` and the given model sizes: zero plan, zero parameters and
    /// references, identity weights, no bounds.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        n: usize,
        nx: usize,
        nu: usize,
        np: usize,
        ny: usize,
        nyn: usize,
        nh: usize,
        nhn: usize,
    ) -> Self {
        let inf = f64::INFINITY;
        let eye = |m: usize, count: usize| {
            let mut w = vec![0.0; count * m * m];
            for k in 0..count {
                for i in 0..m {
                    w[k * m * m + i * m + i] = 1.0;
                }
            }
            w
        };
        Self {
            n,
            x: vec![0.0; (n + 1) * nx],
            u: vec![0.0; n * nu],
            p: vec![0.0; (n + 1) * np],
            y_ref: vec![0.0; n * ny],
            y_ref_n: vec![0.0; nyn],
            w: eye(ny, n),
            w_n: eye(nyn, 1),
            w_diag: vec![true; n],
            w_n_diag: true,
            lbx: vec![-inf; (n + 1) * nx],
            ubx: vec![inf; (n + 1) * nx],
            lbu: vec![-inf; n * nu],
            ubu: vec![inf; n * nu],
            lh: vec![-inf; n * nh],
            uh: vec![inf; n * nh],
            lhn: vec![-inf; nhn],
            uhn: vec![inf; nhn],
            needs_shift: false,
            prepared: false,
            qp_warm: false,
        }
    }
}

/// Scratch buffers of one stage evaluation, overwritten freely.
#[derive(Debug, Clone)]
pub(crate) struct SqpWorkspace {
    /// `F(x_k, u_k, p_k)`, NX.
    pub f: Vec<f64>,
    /// `dF/dx`, NX x NX.
    pub jac_fx: Vec<f64>,
    /// `dF/du`, NX x NU.
    pub jac_fu: Vec<f64>,
    /// Residual value minus reference, max(NY, NYN).
    pub res: Vec<f64>,
    /// `W (y - y_ref)`, max(NY, NYN).
    pub w_res: Vec<f64>,
    /// Residual Jacobian `[dy/dx dy/du]`, max(NY, NYN) x NV, row-major. Only the
    /// structural non-zeros are ever written, the rest stays zero.
    pub jac_y: Vec<f64>,
    /// Scratch for the model's `dy/dx`, max(NY, NYN) x NX.
    pub jac_yx: Vec<f64>,
    /// Scratch for the model's `dy/du`, NY x NU.
    pub jac_yu: Vec<f64>,
    /// `W J`, max(NY, NYN) x NV, row-major.
    pub wj: Vec<f64>,
    /// Gauss-Newton Hessian `J' W J`, NV x NV, row-major.
    pub hess: Vec<f64>,
    /// Gradient `J' W (y - y_ref)`, NV.
    pub grad: Vec<f64>,
    /// `h(x_k, u_k, p_k)`, NH.
    pub h: Vec<f64>,
    /// `dh/dx`, NH x NX.
    pub jac_hx: Vec<f64>,
    /// `dh/du`, NH x NU.
    pub jac_hu: Vec<f64>,
    /// `h_N(x_N, p_N)`, NHN.
    pub hn: Vec<f64>,
    /// `d h_N / d x`, NHN x NX, row-major.
    pub jac_hnx: Vec<f64>,
    /// Structural non-zeros of `[dy/dx dy/du]` as `(row, column in 0..NV)`.
    pub nz_y: Vec<(usize, usize)>,
    /// Structural non-zeros of `dyN/dx`.
    pub nz_yn: Vec<(usize, usize)>,
    /// Pattern of the stage Gauss-Newton Hessian for a diagonal `W_k`.
    pub hess_y: HessianPattern,
    /// Pattern of the terminal Gauss-Newton Hessian for a diagonal `W_N`.
    pub hess_yn: HessianPattern,
    /// Per stage (N + 1): whether the QP's `Q_k`, `S_k`, `R_k` were last written in
    /// full (general `W`), so that entries outside the diagonal-W pattern may be
    /// non-zero. Kept across calls (the pattern path relies on those entries being zero).
    pub qp_blocks_dense: Vec<bool>,
}

/// Whether the row-major `m x m` matrix `w` has no non-zero off the diagonal.
pub fn is_diagonal(w: &[f64], m: usize) -> bool {
    m == 0
        || w[..m * m].chunks_exact(m).enumerate().all(|(i, row)| {
            row[..i].iter().all(|&v| v == 0.0) && row[i + 1..].iter().all(|&v| v == 0.0)
        })
}

impl SqpWorkspace {
    /// Workspace for horizon `n`, the given sizes and residual sparsity.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        n: usize,
        nx: usize,
        nu: usize,
        ny: usize,
        nyn: usize,
        nh: usize,
        nhn: usize,
        nz_yx: &[(usize, usize)],
        nz_yu: &[(usize, usize)],
        nz_yn: &[(usize, usize)],
    ) -> Self {
        let nv = nx + nu;
        let nym = ny.max(nyn);
        let mut nz_y: Vec<(usize, usize)> = nz_yx
            .iter()
            .copied()
            .chain(nz_yu.iter().map(|&(r, c)| (r, nx + c)))
            .collect();
        nz_y.sort_unstable();
        // A repeated (row, column) would be counted twice in J' W J.
        nz_y.dedup();
        let mut nz_yn = nz_yn.to_vec();
        nz_yn.sort_unstable();
        nz_yn.dedup();
        Self {
            f: vec![0.0; nx],
            jac_fx: vec![0.0; nx * nx],
            jac_fu: vec![0.0; nx * nu],
            res: vec![0.0; nym],
            w_res: vec![0.0; nym],
            jac_y: vec![0.0; nym * nv],
            jac_yx: vec![0.0; nym * nx],
            jac_yu: vec![0.0; ny * nu],
            wj: vec![0.0; nym * nv],
            hess: vec![0.0; nv * nv],
            grad: vec![0.0; nv],
            h: vec![0.0; nh],
            jac_hx: vec![0.0; nh * nx],
            jac_hu: vec![0.0; nh * nu],
            hn: vec![0.0; nhn],
            jac_hnx: vec![0.0; nhn * nx],
            hess_y: HessianPattern::new(&nz_y, nx, nu),
            hess_yn: HessianPattern::new(&nz_yn, nx, 0),
            qp_blocks_dense: vec![false; n + 1],
            nz_y,
            nz_yn,
        }
    }

    /// Gauss-Newton Hessian and gradient of `1/2 ||r + J d||^2_W` over `nv` variables
    /// for a general (not diagonal) weight: `hess = J' W J`, `grad = J' W r`, with `J`
    /// (`ny x nv`, row-major in `jac_y`) read only at its structural non-zeros, `W`
    /// (`ny x ny`, row-major, symmetric) and `r` in `res`. Returns `1/2 r' W r`. Cost
    /// `O(nnz (ny + nv) + ny^2 + nv^2)`, no allocation. (A diagonal `W` goes through
    /// [`super::hessian::HessianPattern`] instead, straight into the QP.)
    /// `terminal` selects the terminal residual's non-zeros.
    pub fn gauss_newton(&mut self, ny: usize, nv: usize, w: &[f64], terminal: bool) -> f64 {
        // No residual (a model without a terminal cost, say): no cost, no curvature.
        self.hess[..nv * nv].fill(0.0);
        self.grad[..nv].fill(0.0);
        if ny == 0 {
            return 0.0;
        }
        let nz = if terminal { &self.nz_yn } else { &self.nz_y };
        let (jac, wj, res, w_res) = (&self.jac_y, &mut self.wj, &self.res, &mut self.w_res);
        // w_res = W r
        let mut cost = 0.0;
        for i in 0..ny {
            let row = &w[i * ny..(i + 1) * ny];
            let v: f64 = row.iter().zip(&res[..ny]).map(|(a, b)| a * b).sum();
            w_res[i] = v;
            cost += 0.5 * res[i] * v;
        }
        // wj = W J: column c of J has entries at its non-zeros (r, c).
        wj[..ny * nv].fill(0.0);
        for &(r, c) in nz.iter() {
            let j = jac[r * nv + c];
            for i in 0..ny {
                wj[i * nv + c] += w[i * ny + r] * j;
            }
        }
        // hess = J' (W J), grad = J' (W r).
        for &(r, a) in nz.iter() {
            let j = jac[r * nv + a];
            let src = &wj[r * nv..(r + 1) * nv];
            for (h, s) in self.hess[a * nv..(a + 1) * nv].iter_mut().zip(src) {
                *h += j * s;
            }
            self.grad[a] += j * w_res[r];
        }
        cost
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_newton_matches_dense_products() {
        // J = [[1, 2, 0], [0, 3, 4]] with the zero at (0, 2), (1, 0) structural.
        let (nx, nu, ny) = (2, 1, 2);
        let nz_x = [(0, 0), (0, 1), (1, 1)];
        let nz_u = [(1, 0)];
        let mut ws = SqpWorkspace::new(1, nx, nu, ny, 1, 0, 0, &nz_x, &nz_u, &[(0, 0)]);
        let jac = [1.0, 2.0, 0.0, 0.0, 3.0, 4.0];
        ws.jac_y[..6].copy_from_slice(&jac);
        ws.res[..2].copy_from_slice(&[0.5, -1.0]);
        let w = [2.0, 0.5, 0.5, 1.0];
        let cost = ws.gauss_newton(ny, 3, &w, false);
        // Dense reference.
        let mut wj = [0.0; 6];
        for i in 0..2 {
            for c in 0..3 {
                for r in 0..2 {
                    wj[i * 3 + c] += w[i * 2 + r] * jac[r * 3 + c];
                }
            }
        }
        for a in 0..3 {
            for b in 0..3 {
                let h: f64 = (0..2).map(|r| jac[r * 3 + a] * wj[r * 3 + b]).sum();
                assert!((ws.hess[a * 3 + b] - h).abs() < 1e-14);
            }
            let wr: Vec<f64> = (0..2).map(|i| w[i * 2] * 0.5 - w[i * 2 + 1]).collect();
            let g: f64 = (0..2).map(|r| jac[r * 3 + a] * wr[r]).sum();
            assert!((ws.grad[a] - g).abs() < 1e-14);
        }
        let expect = 0.5 * (0.5 * (2.0 * 0.5 - 0.5) - (0.5 * 0.5 - 1.0));
        assert!((cost - expect).abs() < 1e-14);
        // A diagonal W takes the pattern path into Q, S, R: the same as the general
        // products with an off-diagonal entry of 1e-300.
        let diag = [2.0, 0.0, 0.0, 0.5];
        let (mut q, mut s, mut r) = ([0.0; 4], [0.0; 2], [0.0; 1]);
        let (jac_y, res) = (ws.jac_y.clone(), ws.res.clone());
        let cost_d = ws.hess_y.gauss_newton_into(
            ny,
            &jac_y,
            &res,
            &diag,
            &mut ws.w_res,
            &mut ws.grad,
            &mut q,
            &mut s,
            &mut r,
        );
        let grad_d = ws.grad[..3].to_vec();
        let nearly = [2.0, 1e-300, 1e-300, 0.5];
        let cost_g = ws.gauss_newton(ny, 3, &nearly, false);
        assert!((cost_d - cost_g).abs() < 1e-14);
        // Column-major Q (2 x 2), S (1 x 2), R (1 x 1) against the row-major 3 x 3 Hessian.
        let h = &ws.hess[..9];
        let blocks = [
            (q[0], h[0]),
            (q[1], h[1]),
            (q[2], h[3]),
            (q[3], h[4]),
            (s[0], h[2]),
            (s[1], h[5]),
            (r[0], h[8]),
        ];
        for (e, (a, b)) in blocks.iter().enumerate() {
            assert!((a - b).abs() < 1e-14, "hess {e}");
        }
        for (e, (a, b)) in grad_d.iter().zip(&ws.grad[..3]).enumerate() {
            assert!((a - b).abs() < 1e-14, "grad {e}");
        }
        // No residual: no cost, zero curvature (and no panic on the empty weight).
        ws.hess[0] = 7.0;
        assert_eq!(ws.gauss_newton(0, 3, &[], true), 0.0);
        assert!(ws.hess[..9].iter().all(|&h| h == 0.0));
    }

    /// A non-zero listed twice counts once.
    #[test]
    fn repeated_nonzeros_count_once() {
        let mut ws = SqpWorkspace::new(1, 2, 0, 1, 0, 0, 0, &[(0, 1), (0, 1), (0, 0)], &[], &[]);
        ws.jac_y[..2].copy_from_slice(&[1.0, 2.0]);
        ws.res[0] = 0.5;
        ws.gauss_newton(1, 2, &[3.0], false);
        assert_eq!(&ws.hess[..4], &[3.0, 6.0, 6.0, 12.0]);
        assert_eq!(&ws.grad[..2], &[1.5, 3.0]);
        let (mut q, jac, res) = ([0.0; 4], ws.jac_y.clone(), ws.res.clone());
        ws.hess_y.gauss_newton_into(
            1,
            &jac,
            &res,
            &[3.0],
            &mut ws.w_res,
            &mut ws.grad,
            &mut q,
            &mut [],
            &mut [],
        );
        assert_eq!(q, [3.0, 6.0, 6.0, 12.0]);
        assert_eq!(&ws.grad[..2], &[1.5, 3.0]);
    }
}

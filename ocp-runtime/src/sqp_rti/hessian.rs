//! Gauss-Newton Hessian of a diagonally weighted least-squares residual, accumulated
//! straight into the QP's column-major `Q`, `S`, `R` at its structural non-zeros.
//!
//! With `W = diag(w)` the Hessian is `J' W J = sum_r w_r J_r' J_r` over the residual rows
//! `r`, so its structural non-zeros are the union over the rows of (non-zeros of row `r`)
//! x (non-zeros of row `r`), known once the Jacobian's sparsity is (the macro's
//! constants). Only those entries are zeroed and accumulated; every other entry of the
//! QP blocks stays the zero it was allocated as. The tray's Hessian (diagonal plus one
//! 7 x 7 block) costs `O(nnz)` this way instead of `O(nv^2)` memsets and copies.

/// Column range `[lo, hi)` of a run of consecutive non-zeros of a row, if it is one.
type Run = Option<(usize, usize)>;

/// Structural non-zeros of a residual Jacobian `J` (`ny x nv`, `nv = nx + nu`) grouped by
/// row, and the entries of the QP blocks `Q` (nx x nx), `S` (nu x nx) and `R` (nu x nu)
/// that `J' W J` can make non-zero. Allocated once at construction.
#[derive(Debug, Clone)]
pub(crate) struct HessianPattern {
    nx: usize,
    nu: usize,
    /// Structural non-zeros `(row, column in 0..nv)`, sorted, without repeats.
    nz: Vec<(usize, usize)>,
    /// One `(start, split, end)` per row with non-zeros: the row's entries are
    /// `nz[start..end]`, those in the x-columns `nz[start..split]`.
    groups: Vec<(usize, usize, usize)>,
    /// Per group: the column range `[lo, hi)` of its x-columns, and of its u-columns, when
    /// they are one run of at least 4 consecutive columns (a dense row): the products
    /// then run over contiguous slices.
    runs: Vec<(Run, Run)>,
    /// Column-major slice indices of the possibly non-zero entries of `Q` (the diagonal
    /// always included), of `R` (likewise) and of `S`.
    q_idx: Vec<usize>,
    r_idx: Vec<usize>,
    s_idx: Vec<usize>,
}

impl HessianPattern {
    /// The pattern of `J' diag(w) J` for the non-zeros `nz` (`(row, column in 0..nx + nu)`,
    /// sorted, without repeats) of a Jacobian over `nx` state and `nu` input columns.
    pub(crate) fn new(nz: &[(usize, usize)], nx: usize, nu: usize) -> Self {
        let nv = nx + nu;
        let mut groups = Vec::new();
        let mut start = 0;
        while start < nz.len() {
            let r = nz[start].0;
            let end = start + nz[start..].partition_point(|&(ri, _)| ri == r);
            let split = start + nz[start..end].partition_point(|&(_, c)| c < nx);
            groups.push((start, split, end));
            start = end;
        }
        // Runs shorter than 4 gain nothing from the slice loop (its setup costs more).
        let run = |g: &[(usize, usize)]| {
            let consecutive = g.windows(2).all(|w| w[1].1 == w[0].1 + 1);
            (g.len() >= 4 && consecutive).then(|| (g[0].1, g[g.len() - 1].1 + 1))
        };
        let runs = groups
            .iter()
            .map(|&(s, m, e)| (run(&nz[s..m]), run(&nz[m..e])))
            .collect();
        let mut hit = vec![false; nv * nv];
        for i in 0..nv {
            hit[i * nv + i] = true;
        }
        for &(s, _, e) in &groups {
            for &(_, a) in &nz[s..e] {
                for &(_, b) in &nz[s..e] {
                    hit[a * nv + b] = true;
                }
            }
        }
        // Entry (a, b) of the [x; u] Hessian is column a, row b of Q (a, b < nx), of R
        // (both >= nx) and, for a < nx <= b, column a, row b - nx of S.
        let (mut q_idx, mut r_idx, mut s_idx) = (Vec::new(), Vec::new(), Vec::new());
        for a in 0..nv {
            for b in 0..nv {
                if !hit[a * nv + b] {
                    continue;
                }
                match (a < nx, b < nx) {
                    (true, true) => q_idx.push(a * nx + b),
                    (false, false) => r_idx.push((a - nx) * nu + b - nx),
                    (true, false) => s_idx.push(a * nu + b - nx),
                    (false, true) => {} // the transpose of S's entry: not stored
                }
            }
        }
        Self {
            nx,
            nu,
            nz: nz.to_vec(),
            groups,
            runs,
            q_idx,
            r_idx,
            s_idx,
        }
    }

    /// Writes the Gauss-Newton model of `1/2 ||res + J d||^2_W`, `W = diag(w)`: the
    /// Hessian `J' W J` into the column-major `q` (nx x nx), `s` (nu x nx) and `r`
    /// (nu x nu) at the pattern's entries, the gradient `J' W res` into `grad` (nv) and
    /// `W res` into `w_res` (ny). Returns `1/2 res' W res`.
    ///
    /// `jac` is `J` (ny x nv, row-major, read at the structural non-zeros only), `w` the
    /// row-major `ny x ny` weight of which only the diagonal is read. Entries of `q`, `s`,
    /// `r` outside the pattern are not touched: the caller keeps them zero. Each entry is
    /// summed over the rows in increasing order from an exact zero, as the dense product
    /// would. No allocation.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn gauss_newton_into(
        &self,
        ny: usize,
        jac: &[f64],
        res: &[f64],
        w: &[f64],
        w_res: &mut [f64],
        grad: &mut [f64],
        q: &mut [f64],
        s: &mut [f64],
        r: &mut [f64],
    ) -> f64 {
        let (nx, nu) = (self.nx, self.nu);
        let nv = nx + nu;
        let mut cost = 0.0;
        for i in 0..ny {
            let v = w[i * ny + i] * res[i];
            w_res[i] = v;
            cost += 0.5 * res[i] * v;
        }
        for &i in &self.q_idx {
            q[i] = 0.0;
        }
        for &i in &self.s_idx {
            s[i] = 0.0;
        }
        for &i in &self.r_idx {
            r[i] = 0.0;
        }
        grad[..nv].fill(0.0);
        for (&(start, split, end), &(x_run, u_run)) in self.groups.iter().zip(&self.runs) {
            let row = self.nz[start].0;
            let jrow = &jac[row * nv..(row + 1) * nv];
            let wr = w[row * ny + row];
            let (xs, us) = (&self.nz[start..split], &self.nz[split..end]);
            if end - start == 1 {
                // One non-zero (the tray's rows): one diagonal entry.
                let a = self.nz[start].1;
                let ja = jrow[a];
                grad[a] += ja * w_res[row];
                let wja = wr * ja;
                if a < nx {
                    q[a * nx + a] += wja * ja;
                } else {
                    r[(a - nx) * nu + a - nx] += wja * ja;
                }
                continue;
            }
            for &(_, a) in &self.nz[start..end] {
                let ja = jrow[a];
                grad[a] += ja * w_res[row];
                let wja = wr * ja;
                if a < nx {
                    let qcol = &mut q[a * nx..(a + 1) * nx];
                    add_scaled(qcol, 0, jrow, xs, x_run, wja);
                    let scol = &mut s[a * nu..(a + 1) * nu];
                    add_scaled(scol, nx, jrow, us, u_run, wja);
                } else {
                    let rcol = &mut r[(a - nx) * nu..(a - nx + 1) * nu];
                    add_scaled(rcol, nx, jrow, us, u_run, wja);
                }
            }
        }
        cost
    }
}

/// `col[b - offset] += wja * jrow[b]` over the columns `b` of `nz`; over contiguous
/// slices when `run` gives them as the range `[lo, hi)` (same operations in the same
/// order, in a loop the compiler vectorises).
#[inline(always)]
fn add_scaled(
    col: &mut [f64],
    offset: usize,
    jrow: &[f64],
    nz: &[(usize, usize)],
    run: Run,
    wja: f64,
) {
    match run {
        Some((lo, hi)) => {
            for (d, j) in col[lo - offset..hi - offset].iter_mut().zip(&jrow[lo..hi]) {
                *d += wja * j;
            }
        }
        None => {
            for &(_, b) in nz {
                col[b - offset] += wja * jrow[b];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sqp_rti::memory::SqpWorkspace;

    /// Against a dense reference summing `(w_r J_ra) J_rb` over the rows in order (the
    /// products the diagonal path always formed: bit for bit) and against the general
    /// dense `J' (W J)` (to rounding): Q, S, R, gradient and cost, and the entries
    /// outside the pattern are left as they were.
    #[test]
    fn matches_dense_gauss_newton_and_leaves_structural_zeros() {
        // nx = 3, nu = 2; rows: x-only (a gap), mixed, u-only (a run), x-only dense
        // (a run), x-only again.
        let (nx, nu, ny) = (3, 2, 5);
        let nv = nx + nu;
        let nz_x = [(0, 0), (0, 2), (1, 1), (3, 0), (3, 1), (3, 2), (4, 0)];
        let nz_u = [(1, 0), (2, 0), (2, 1)];
        let mut ws = SqpWorkspace::new(1, nx, nu, ny, 0, 0, 0, &nz_x, &nz_u, &[]);
        let nz = ws.nz_y.clone();
        let pattern = HessianPattern::new(&nz, nx, nu);
        for (e, &(r, c)) in nz.iter().enumerate() {
            ws.jac_y[r * nv + c] = 0.1 + e as f64 * 0.75 - if e % 2 == 0 { 2.0 } else { 0.0 };
        }
        let res = [0.3, -1.2, 2.0, 5.0, 0.7];
        ws.res[..ny].copy_from_slice(&res);
        let wd = [2.0, 0.5, 3.1, 1.5, 0.25];
        let mut w = vec![0.0; ny * ny];
        for (i, wi) in wd.iter().enumerate() {
            w[i * ny + i] = *wi;
        }
        let jac = ws.jac_y.clone();
        let cost_dense = ws.gauss_newton(ny, nv, &w, false);
        let (hess_dense, grad_dense) = (ws.hess[..nv * nv].to_vec(), ws.grad[..nv].to_vec());

        let has = |row: usize, c: usize| nz.contains(&(row, c));
        let mut hess_ref = vec![0.0; nv * nv];
        let mut grad_ref = vec![0.0; nv];
        for row in 0..ny {
            for a in (0..nv).filter(|&a| has(row, a)) {
                let ja = jac[row * nv + a];
                grad_ref[a] += ja * (wd[row] * res[row]);
                for b in (0..nv).filter(|&b| has(row, b)) {
                    hess_ref[a * nv + b] += wd[row] * ja * jac[row * nv + b];
                }
            }
        }

        // Sentinels outside the pattern must survive; inside they are overwritten.
        let (mut q, mut s, mut r) = (vec![9.0; nx * nx], vec![9.0; nu * nx], vec![9.0; nu * nu]);
        let cost = pattern.gauss_newton_into(
            ny,
            &jac,
            &res,
            &w,
            &mut ws.w_res,
            &mut ws.grad,
            &mut q,
            &mut s,
            &mut r,
        );
        assert!((cost - cost_dense).abs() < 1e-14);
        for a in 0..nv {
            assert_eq!(ws.grad[a].to_bits(), grad_ref[a].to_bits(), "grad {a}");
            assert!((ws.grad[a] - grad_dense[a]).abs() < 1e-13, "grad {a}");
        }
        let structural =
            |a: usize, b: usize| a == b || (0..ny).any(|row| has(row, a) && has(row, b));
        let mut checked = 0;
        for a in 0..nv {
            for b in 0..nv {
                let got = match (a < nx, b < nx) {
                    (true, true) => q[a * nx + b],
                    (false, false) => r[(a - nx) * nu + b - nx],
                    (true, false) => s[a * nu + b - nx],
                    (false, true) => continue,
                };
                if structural(a, b) {
                    assert_eq!(got.to_bits(), hess_ref[a * nv + b].to_bits(), "({a}, {b})");
                    assert!((got - hess_dense[a * nv + b]).abs() < 1e-13, "({a}, {b})");
                    checked += 1;
                } else {
                    assert_eq!(
                        hess_dense[a * nv + b],
                        0.0,
                        "({a}, {b}) is a structural zero"
                    );
                    assert_eq!(got, 9.0, "({a}, {b}) outside the pattern was written");
                }
            }
        }
        // Diagonal (5) plus the off-diagonal couplings (0, 2), (2, 0), (1, 3), (3, 4), (4, 3)
        // and those of the dense row, (0, 1), (1, 0), (1, 2), (2, 1); the (u, x) entry
        // (3, 1) is not stored.
        assert_eq!(checked, 5 + 2 + 1 + 2 + 4);
    }

    /// No residual rows: zero gradient, zero diagonal, zero cost.
    #[test]
    fn empty_jacobian_gives_zero_diagonal() {
        let pattern = HessianPattern::new(&[], 2, 1);
        let (mut q, mut s, mut r) = (vec![4.0; 4], vec![4.0; 2], vec![4.0; 1]);
        let (mut w_res, mut grad) = (vec![], vec![1.0; 3]);
        let cost = pattern.gauss_newton_into(
            0,
            &[],
            &[],
            &[],
            &mut w_res,
            &mut grad,
            &mut q,
            &mut s,
            &mut r,
        );
        assert_eq!(cost, 0.0);
        assert_eq!(grad, [0.0; 3]);
        assert_eq!(q, [0.0, 4.0, 4.0, 0.0]);
        assert_eq!(r, [0.0]);
        assert_eq!(s, [4.0, 4.0]);
    }
}

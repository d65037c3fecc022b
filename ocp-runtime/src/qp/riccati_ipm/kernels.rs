//! Small dense and column-sparse kernels on preallocated column-major buffers.
//!
//! Every matrix is a flat `[f64]` in column-major order with an explicit leading
//! dimension `ld` (so blocks of a larger matrix can be addressed in place). Nothing here
//! allocates.

// Index loops are the clearest form of these kernels.
#![allow(clippy::needless_range_loop)]

use nalgebra::DMatrix;

/// The stored nonzeros of `[B_k A_k]` (nx x (nu + nx)), by column (CSC), rebuilt per solve.
///
/// The dynamics of the tray model are very sparse (identity and `dt` blocks, `Lambda`
/// columns nearly empty); products with `[B A]` run over its nonzeros only. Capacity is
/// the dense size, allocated once.
#[derive(Debug, Clone)]
pub(crate) struct SparseCols {
    pub(crate) nrows: usize,
    pub(crate) ncols: usize,
    pub(crate) colptr: Vec<usize>,
    pub(crate) rowidx: Vec<usize>,
    pub(crate) vals: Vec<f64>,
}

impl SparseCols {
    /// Allocates a dense-capacity pattern for an `nrows x ncols` matrix.
    pub(crate) fn new(nrows: usize, ncols: usize) -> Self {
        Self {
            nrows,
            ncols,
            colptr: vec![0; ncols + 1],
            rowidx: vec![0; nrows * ncols],
            vals: vec![0.0; nrows * ncols],
        }
    }

    /// Stores the nonzeros of `[b a]` (exact zeros are dropped).
    pub(crate) fn fill_from(&mut self, b: &DMatrix<f64>, a: &DMatrix<f64>) {
        let nu = b.ncols();
        let mut nnz = 0;
        let n = self.nrows;
        for j in 0..self.ncols {
            self.colptr[j] = nnz;
            let col = if j < nu {
                &b.as_slice()[j * n..(j + 1) * n]
            } else {
                &a.as_slice()[(j - nu) * n..(j - nu + 1) * n]
            };
            for (i, &v) in col.iter().enumerate() {
                if v != 0.0 {
                    self.rowidx[nnz] = i;
                    self.vals[nnz] = v;
                    nnz += 1;
                }
            }
        }
        self.colptr[self.ncols] = nnz;
    }

    /// Number of stored nonzeros.
    #[cfg(test)]
    pub(crate) fn nnz(&self) -> usize {
        self.colptr[self.ncols]
    }

    /// `y += M x` (y: nrows, x: ncols).
    pub(crate) fn gemv_add(&self, x: &[f64], y: &mut [f64]) {
        self.gemv_cols_add(0, x, y);
    }

    /// `y += M[:, first..] x[first..]`: the product with the columns from `first` on.
    pub(crate) fn gemv_cols_add(&self, first: usize, x: &[f64], y: &mut [f64]) {
        for j in first..self.ncols {
            let xj = x[j];
            if xj == 0.0 {
                continue;
            }
            for p in self.colptr[j]..self.colptr[j + 1] {
                y[self.rowidx[p]] += self.vals[p] * xj;
            }
        }
    }

    /// `y += M' x` (y: ncols, x: nrows).
    pub(crate) fn gemv_t_add(&self, x: &[f64], y: &mut [f64]) {
        for j in 0..self.ncols {
            let mut s = 0.0;
            for p in self.colptr[j]..self.colptr[j + 1] {
                s += self.vals[p] * x[self.rowidx[p]];
            }
            y[j] += s;
        }
    }

    /// The first `cols` columns of `w = P M` for a full symmetric `P` (nrows x nrows,
    /// leading dimension `ldp`); `w` is nrows x ncols with leading dimension `nrows`.
    pub(crate) fn left_mul(&self, p: &[f64], ldp: usize, w: &mut [f64], cols: usize) {
        let n = self.nrows;
        for j in 0..cols.min(self.ncols) {
            let wj = &mut w[j * n..(j + 1) * n];
            let (p0, p1) = (self.colptr[j], self.colptr[j + 1]);
            if p0 == p1 {
                wj.fill(0.0);
                continue;
            }
            // The first nonzero initialises the column (no separate zeroing pass), the
            // others are added four at a time (one pass over the column per four).
            let (r, v) = (self.rowidx[p0], self.vals[p0]);
            for (d, &x) in wj.iter_mut().zip(&p[r * ldp..r * ldp + n]) {
                *d = v * x;
            }
            let mut q = p0 + 1;
            while q + 4 <= p1 {
                let col = |m: usize| {
                    let r = self.rowidx[q + m];
                    &p[r * ldp..r * ldp + n]
                };
                let (c0, c1, c2, c3) = (col(0), col(1), col(2), col(3));
                let (v0, v1, v2, v3) = (
                    self.vals[q],
                    self.vals[q + 1],
                    self.vals[q + 2],
                    self.vals[q + 3],
                );
                let it = wj.iter_mut().zip(c0).zip(c1).zip(c2).zip(c3);
                for ((((d, &a0), &a1), &a2), &a3) in it {
                    *d += v0 * a0 + v1 * a1 + v2 * a2 + v3 * a3;
                }
                q += 4;
            }
            for q in q..p1 {
                let (r, v) = (self.rowidx[q], self.vals[q]);
                axpy(v, &p[r * ldp..r * ldp + n], wj);
            }
        }
    }

    /// Lower triangle of `H += M' W` (H: ncols x ncols, leading dimension `ldh`), where
    /// `W = P M` is nrows x ncols with leading dimension `nrows`: column `j2` of `H` gets
    /// the sparse dots `H[j1, j2] += M[:, j1]' W[:, j2]`, `j1 >= j2`, so every write is
    /// contiguous and nothing needs transposing or folding. The strict upper triangle
    /// of `H` is not touched.
    ///
    /// Only the leading `cols x cols` block is formed (`cols <= ncols`; `w` needs its
    /// first `cols` columns).
    pub(crate) fn add_mt_w_lower(&self, w: &[f64], h: &mut [f64], ldh: usize, cols: usize) {
        let n = self.nrows;
        let cols = cols.min(self.ncols);
        for j2 in 0..cols {
            let wcol = &w[j2 * n..(j2 + 1) * n];
            let hcol = &mut h[j2 * ldh + j2..j2 * ldh + cols];
            for (m, hv) in hcol.iter_mut().enumerate() {
                let j1 = j2 + m;
                let (p0, p1) = (self.colptr[j1], self.colptr[j1 + 1]);
                let mut s = 0.0;
                for (&r, &v) in self.rowidx[p0..p1].iter().zip(&self.vals[p0..p1]) {
                    s += v * wcol[r];
                }
                *hv += s;
            }
        }
    }
}

/// `y += H v` for the symmetric `H` stored as its lower triangle (n x n, leading
/// dimension `n`).
pub(crate) fn symv_lower_add(h: &[f64], n: usize, v: &[f64], y: &mut [f64]) {
    for j in 0..n {
        let col = &h[j * n + j..(j + 1) * n];
        let vj = v[j];
        let (yj, ytail) = y[j..n].split_first_mut().expect("j < n");
        let mut s = col[0] * vj;
        for ((yi, &hij), &vi) in ytail.iter_mut().zip(&col[1..]).zip(&v[j + 1..n]) {
            *yi += hij * vj;
            s += hij * vi;
        }
        *yj += s;
    }
}

/// `y += H v` for a stage Hessian stored as its lower triangle (n x n, leading
/// dimension `n`), `O(n)` when it is known to be diagonal.
pub(crate) fn hess_mul_add(h: &[f64], n: usize, diagonal: bool, v: &[f64], y: &mut [f64]) {
    if diagonal {
        for i in 0..n {
            y[i] += h[i * n + i] * v[i];
        }
    } else {
        symv_lower_add(h, n, v, y);
    }
}

/// `dst += alpha * src` over equal-length slices (the compiler vectorises this form).
#[inline]
pub(crate) fn axpy(alpha: f64, src: &[f64], dst: &mut [f64]) {
    for (d, &x) in dst.iter_mut().zip(src) {
        *d += alpha * x;
    }
}

/// Splits out column `j` (rows `r0..r1`, mutable) and the columns before it (shared).
#[inline]
fn column_and_left(h: &mut [f64], ld: usize, j: usize) -> (&[f64], &mut [f64]) {
    let (left, right) = h.split_at_mut(j * ld);
    (left, &mut right[..ld])
}

/// In-place Cholesky `H = L L'` of the leading `n x n` block (lower triangle read and
/// overwritten).
///
/// A pivot is judged against its own diagonal entry before elimination, `h0 = max(1, H_jj)`
/// (so huge barrier weights elsewhere do not reject well-conditioned columns): above
/// `pivot_tol h0` it is used; between `-sqrt(eps) h0` and that it is a rounding casualty of
/// near-dependent columns (duplicated or equality-like constraints near the solution) and
/// is replaced by `pivot_tol h0`, a tiny static regularisation of that column; below, or
/// not finite, the block is not positive definite and the index is returned.
pub(crate) fn cholesky_lower(
    h: &mut [f64],
    ld: usize,
    n: usize,
    pivot_tol: f64,
) -> Result<(), usize> {
    for j in 0..n {
        let h0 = h[j * ld + j].abs().max(1.0);
        // Left-looking: column j -= sum_{m<j} L[j,m] L[:,m].
        {
            let (left, col) = column_and_left(h, ld, j);
            for m in 0..j {
                let ljm = left[m * ld + j];
                if ljm != 0.0 {
                    axpy(-ljm, &left[m * ld + j..m * ld + n], &mut col[j..n]);
                }
            }
        }
        let mut d = h[j * ld + j];
        if !d.is_finite() || d < -f64::EPSILON.sqrt() * h0 {
            return Err(j);
        }
        if d <= pivot_tol * h0 {
            d = pivot_tol * h0;
        }
        let s = d.sqrt();
        h[j * ld + j] = s;
        let inv = 1.0 / s;
        for i in j + 1..n {
            h[j * ld + i] *= inv;
        }
    }
    Ok(())
}

/// With `L` (n x n lower, at `h[0..]`) factored, the block below it (rows `n..n + m`,
/// columns `0..n`, i.e. `H_xu`) becomes `L_xu = H_xu L^{-T}` and the trailing block's
/// lower triangle (`H_xx`, rows and columns `n..n + m`) becomes `H_xx - L_xu L_xu'`.
pub(crate) fn schur_lower(h: &mut [f64], ld: usize, n: usize, m: usize) {
    // L_xu column j = (H_xu[:, j] - sum_{c<j} L_xu[:, c] L[j, c]) / L[j, j].
    for j in 0..n {
        let (left, col) = column_and_left(h, ld, j);
        for c in 0..j {
            let ljc = left[c * ld + j];
            if ljc != 0.0 {
                axpy(-ljc, &left[c * ld + n..c * ld + n + m], &mut col[n..n + m]);
            }
        }
        let inv = 1.0 / col[j];
        for v in &mut col[n..n + m] {
            *v *= inv;
        }
    }
    // H_xx -= L_xu L_xu' (lower triangle), column by column of H_xx.
    for j in n..n + m {
        let (left, col) = column_and_left(h, ld, j);
        for c in 0..n {
            let v = left[c * ld + j];
            if v != 0.0 {
                axpy(-v, &left[c * ld + j..c * ld + n + m], &mut col[j..n + m]);
            }
        }
    }
}

/// Solves `L y = b` in place (`L` the leading n x n lower block).
pub(crate) fn trsv_lower(l: &[f64], ld: usize, n: usize, y: &mut [f64]) {
    for j in 0..n {
        y[j] /= l[j * ld + j];
        let yj = y[j];
        for i in j + 1..n {
            y[i] -= l[j * ld + i] * yj;
        }
    }
}

/// Solves `L' y = b` in place (`L` the leading n x n lower block).
pub(crate) fn trsv_lower_t(l: &[f64], ld: usize, n: usize, y: &mut [f64]) {
    for j in (0..n).rev() {
        let mut s = y[j];
        for i in j + 1..n {
            s -= l[j * ld + i] * y[i];
        }
        y[j] = s / l[j * ld + j];
    }
}

/// Copies the lower triangle of the `n x n` block at offset `(o, o)` of `h` into the
/// full symmetric `p` (n x n, leading dimension `n`).
pub(crate) fn symmetrize_block(h: &[f64], ld: usize, o: usize, n: usize, p: &mut [f64]) {
    for j in 0..n {
        for i in j..n {
            let v = h[(o + j) * ld + o + i];
            p[j * n + i] = v;
            p[i * n + j] = v;
        }
    }
}

/// `y = P x` for a full `n x n` `P` (leading dimension `n`).
pub(crate) fn gemv_full(p: &[f64], n: usize, x: &[f64], y: &mut [f64]) {
    y[..n].fill(0.0);
    for j in 0..n {
        let xj = x[j];
        if xj != 0.0 {
            axpy(xj, &p[j * n..(j + 1) * n], &mut y[..n]);
        }
    }
}

/// `y = P x + c` for a full `n x n` `P` (leading dimension `n`).
pub(crate) fn gemv_sym_full(p: &[f64], n: usize, x: &[f64], c: &[f64], y: &mut [f64]) {
    y[..n].copy_from_slice(&c[..n]);
    for j in 0..n {
        let xj = x[j];
        if xj != 0.0 {
            axpy(xj, &p[j * n..(j + 1) * n], &mut y[..n]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    #[test]
    fn cholesky_and_schur_match_nalgebra() {
        // SPD 5x5: (2 + 3) block split.
        let g = DMatrix::from_fn(5, 5, |i, j| ((i * 7 + j * 3) % 5) as f64 - 2.0);
        let h = &g * g.transpose() + DMatrix::identity(5, 5);
        let mut buf = h.as_slice().to_vec();
        cholesky_lower(&mut buf, 5, 2, 1e-14).unwrap();
        schur_lower(&mut buf, 5, 2, 3);
        let huu = h.view((0, 0), (2, 2)).into_owned();
        let l = huu.clone().cholesky().unwrap().l();
        for i in 0..2 {
            for j in 0..=i {
                assert!((buf[j * 5 + i] - l[(i, j)]).abs() < 1e-12);
            }
        }
        let hxu = h.view((2, 0), (3, 2)).into_owned();
        let schur = h.view((2, 2), (3, 3)).into_owned()
            - &hxu * huu.try_inverse().unwrap() * hxu.transpose();
        for i in 0..3 {
            for j in 0..=i {
                assert!((buf[(2 + j) * 5 + 2 + i] - schur[(i, j)]).abs() < 1e-11);
            }
        }
        let mut y = [1.0, -2.0];
        trsv_lower(&buf, 5, 2, &mut y);
        trsv_lower_t(&buf, 5, 2, &mut y);
        let want = h.view((0, 0), (2, 2)).into_owned().try_inverse().unwrap()
            * nalgebra::DVector::from_vec(vec![1.0, -2.0]);
        assert!((y[0] - want[0]).abs() < 1e-12 && (y[1] - want[1]).abs() < 1e-12);
    }

    #[test]
    fn cholesky_rejects_indefinite_and_regularises_rounding() {
        let mut buf = vec![1.0, 2.0, 2.0, 1.0];
        assert_eq!(cholesky_lower(&mut buf, 2, 2, 1e-14), Err(1));
        // Singular to rounding: [1 1; 1 1] gets the pivot 1e-14 * 1 instead of failing.
        let mut sing = vec![1.0, 1.0, 1.0, 1.0];
        assert_eq!(cholesky_lower(&mut sing, 2, 2, 1e-14), Ok(()));
        assert!((sing[3] - 1e-7).abs() < 1e-12);
        let mut nan = vec![f64::NAN];
        assert_eq!(cholesky_lower(&mut nan, 1, 1, 1e-14), Err(0));
    }

    #[test]
    fn sparse_products_match_dense() {
        let a = DMatrix::from_fn(3, 3, |i, j| {
            if (i + j) % 2 == 0 {
                (i + 2 * j) as f64
            } else {
                0.0
            }
        });
        let b = DMatrix::from_fn(3, 2, |i, j| if i == j { 0.5 } else { 0.0 });
        let mut s = SparseCols::new(3, 5);
        s.fill_from(&b, &a);
        let ba = DMatrix::from_fn(3, 5, |i, j| if j < 2 { b[(i, j)] } else { a[(i, j - 2)] });
        assert_eq!(s.nnz(), ba.iter().filter(|v| **v != 0.0).count());
        let p = DMatrix::from_fn(3, 3, |i, j| 1.0 + (i + j) as f64);
        let mut w = vec![0.0; 15];
        s.left_mul(p.as_slice(), 3, &mut w, 5);
        let wd = &p * &ba;
        assert!(w.iter().zip(wd.iter()).all(|(x, y)| (x - y).abs() < 1e-12));
        let mut h = vec![0.0; 25];
        s.add_mt_w_lower(&w, &mut h, 5, 5);
        let hd = ba.transpose() * &wd;
        for j in 0..5 {
            for i in j..5 {
                assert!((h[j * 5 + i] - hd[(i, j)]).abs() < 1e-12);
            }
        }
        let x = [1.0, 2.0, 3.0, 4.0, 5.0];
        let mut y = [0.0; 3];
        s.gemv_add(&x, &mut y);
        let yd = &ba * nalgebra::DVector::from_row_slice(&x);
        assert!(y.iter().zip(yd.iter()).all(|(a, b)| (a - b).abs() < 1e-12));
        let mut z = [0.0; 5];
        s.gemv_t_add(&y, &mut z);
        let zd = ba.transpose() * yd;
        assert!(z.iter().zip(zd.iter()).all(|(a, b)| (a - b).abs() < 1e-12));
    }
}

//! Small dense kernels (Cholesky, triangular solves, symmetric products) on preallocated
//! column-major buffers.
//!
//! Every matrix is a flat `[f64]` in column-major order with an explicit leading
//! dimension `ld` (so blocks of a larger matrix can be addressed in place). Nothing here
//! allocates.

// Index loops are the clearest form of these kernels.
#![allow(clippy::needless_range_loop)]

/// `y += H v` for the symmetric `H` stored as its lower triangle (n x n, leading
/// dimension `n`), whose column `j` has no nonzero below row `last[j]` (its profile, set
/// once per solve): `O(nnz)` for diagonal or block-diagonal stage Hessians.
pub(crate) fn hess_mul_add(h: &[f64], n: usize, last: &[usize], v: &[f64], y: &mut [f64]) {
    for j in 0..n {
        let end = last[j] + 1;
        let col = &h[j * n + j..j * n + end];
        let vj = v[j];
        let (yj, ytail) = y[j..end].split_first_mut().expect("j < end");
        let mut s = col[0] * vj;
        for ((yi, &hij), &vi) in ytail.iter_mut().zip(&col[1..]).zip(&v[j + 1..end]) {
            *yi += hij * vj;
            s += hij * vi;
        }
        *yj += s;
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
/// Values of a stage's constraint rows at `v` (`[u; x]`), into `out` (nc): the box rows,
/// the first `min(nv, nc)`, are `v` itself (one slice copy), the general rows the dot
/// products with `[D C]` (row-major `dc`, leading dimension `nv`). The same values as
/// `StageWs::row_value` row by row, without its per-row dispatch.
pub(crate) fn row_values(nv: usize, dc: &[f64], v: &[f64], out: &mut [f64]) {
    let nb = nv.min(out.len());
    out[..nb].copy_from_slice(&v[..nb]);
    for (r, o) in out[nb..].iter_mut().enumerate() {
        let row = &dc[r * nv..(r + 1) * nv];
        *o = row.iter().zip(v).map(|(a, b)| a * b).sum();
    }
}

#[cfg(test)]
pub(crate) fn schur_lower(h: &mut [f64], ld: usize, n: usize, m: usize) {
    solve_lxu(h, ld, n, m);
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

/// With `L` (n x n lower, at `h[0..]`) factored, the block below it (rows `n..n + m`,
/// columns `0..n`, `H_xu`) becomes `L_xu = H_xu L^{-T}`.
pub(crate) fn solve_lxu(h: &mut [f64], ld: usize, n: usize, m: usize) {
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
    copy_lower_block(h, ld, o, n, p);
    mirror_lower(p, n);
}

/// Copies the lower triangle of the `n x n` block at offset `(o, o)` of `h` into the
/// lower triangle of `p` (n x n, leading dimension `n`); the strict upper triangle of `p`
/// is not touched.
pub(crate) fn copy_lower_block(h: &[f64], ld: usize, o: usize, n: usize, p: &mut [f64]) {
    for j in 0..n {
        p[j * n + j..(j + 1) * n].copy_from_slice(&h[(o + j) * ld + o + j..(o + j) * ld + o + n]);
    }
}

/// Copies the lower triangle of `p` (n x n, leading dimension `n`) onto its upper one.
pub(crate) fn mirror_lower(p: &mut [f64], n: usize) {
    for j in 0..n {
        for i in j + 1..n {
            p[i * n + j] = p[j * n + i];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    #[test]
    fn row_values_are_the_box_rows_and_the_general_rows() {
        // nv = 3, two general rows; every box row is a variable.
        let dc = [1.0, 2.0, 3.0, -1.0, 0.5, 0.0];
        let v = [0.5, -2.0, 4.0];
        let mut out = [f64::NAN; 5];
        row_values(3, &dc, &v, &mut out);
        assert_eq!(out, [0.5, -2.0, 4.0, 0.5 - 4.0 + 12.0, -0.5 - 1.0]);
        // Without general rows only the copy.
        let mut out = [f64::NAN; 3];
        row_values(3, &[], &v, &mut out);
        assert_eq!(out, v);
    }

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
    fn profile_product_matches_dense() {
        // Lower triangle of a 4x4 with column profiles [2, 1, 3, 3].
        let full = DMatrix::from_row_slice(
            4,
            4,
            &[
                2.0, 1.0, 0.0, 0.0, 1.0, 3.0, 0.0, 0.0, 0.0, 0.0, 4.0, 0.5, 0.0, 0.0, 0.5, 5.0,
            ],
        );
        let mut h = vec![0.0; 16];
        for j in 0..4 {
            for i in j..4 {
                h[j * 4 + i] = full[(i, j)];
            }
        }
        let (v, mut y) = ([1.0, -2.0, 3.0, 0.5], [1.0; 4]);
        hess_mul_add(&h, 4, &[1, 1, 3, 3], &v, &mut y);
        let want = full * nalgebra::DVector::from_row_slice(&v);
        for i in 0..4 {
            assert!((y[i] - 1.0 - want[i]).abs() < 1e-14);
        }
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
}

//! Register-blocked dense kernels with run-time instruction-set dispatch.
//!
//! The Riccati recursion's cost is a handful of small dense products per stage
//! (`P_{k+1} [B A]_dense`, `[B A]_dense' W`, `L_xu L_xu'`, `P x`). Written as plain loops
//! over column-major slices they run at a fraction of the machine's floating-point rate:
//! the compiler targets baseline x86-64 (SSE2, no FMA) unless told otherwise, and an
//! `axpy`-per-column product loads and stores the output column once per inner index.
//! Here every product is a loop over fixed-size tiles (8 x 4 output entries kept in
//! registers over the whole inner dimension), written once generically and compiled twice:
//! for the baseline and, behind `#[target_feature(enable = "avx2,fma")]`, for CPUs that have
//! AVX2 and FMA, chosen at run time (`is_x86_feature_detected!`, cached by the standard
//! library). No `-C target-cpu` is needed; the binary stays portable. With FMA the products
//! are fused (one rounding per multiply-add), so the two paths agree to rounding, not
//! bit for bit.
//!
//! All matrices are column-major with explicit leading dimensions; nothing allocates.

// The tile loops index fixed-size arrays; ranges are the clearest form.
#![allow(clippy::needless_range_loop, clippy::too_many_arguments)]

/// Which compiled variant of the kernels runs: an opaque token, so the AVX2 + FMA variant
/// can only be chosen by [`isa`], after run-time detection (the soundness of the
/// `unsafe` calls below rests on that).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Isa(Kind);

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    /// Baseline x86-64 / any other target: separate multiply and add.
    Base,
    /// AVX2 + FMA (x86-64 only, detected at run time).
    #[cfg(target_arch = "x86_64")]
    Avx2Fma,
}

impl Isa {
    /// The baseline variant, valid on every CPU.
    pub(crate) const BASE: Isa = Isa(Kind::Base);
}

/// The best variant this CPU runs.
#[inline]
pub(crate) fn isa() -> Isa {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            return Isa(Kind::Avx2Fma);
        }
    }
    Isa::BASE
}

/// `a * b + c`, fused when compiled for FMA.
#[inline(always)]
fn madd<const FMA: bool>(a: f64, b: f64, c: f64) -> f64 {
    if FMA {
        a.mul_add(b, c)
    } else {
        a * b + c
    }
}

/// The two compiled variants of a matrix-vector kernel `body::<FMA>(m, n, a, lda, x, y)`
/// and its run-time dispatch `name(isa, m, n, a, lda, x, y)`.
macro_rules! dispatch {
    ($(#[$doc:meta])* $name:ident, $avx2:ident, $body:ident) => {
        /// # Safety
        /// The CPU must support AVX2 and FMA.
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2,fma")]
        unsafe fn $avx2(m: usize, n: usize, a: &[f64], lda: usize, x: &[f64], y: &mut [f64]) {
            $body::<true>(m, n, a, lda, x, y);
        }

        $(#[$doc])*
        pub(crate) fn $name(
            isa: Isa,
            m: usize,
            n: usize,
            a: &[f64],
            lda: usize,
            x: &[f64],
            y: &mut [f64],
        ) {
            match isa {
                Isa(Kind::Base) => $body::<false>(m, n, a, lda, x, y),
                // SAFETY: `Kind::Avx2Fma` is only constructed by `isa()`, when the CPU
                // has both features.
                #[cfg(target_arch = "x86_64")]
                Isa(Kind::Avx2Fma) => unsafe { $avx2(m, n, a, lda, x, y) },
            }
        }
    };
}

/// One `R x C` tile of `A B` at rows `i..i + R`, inner dimension `k`, with the `C` columns
/// of `B` given as slices of length `k`.
#[inline(always)]
fn tile<const R: usize, const C: usize, const FMA: bool>(
    i: usize,
    k: usize,
    a: &[f64],
    lda: usize,
    bcols: [&[f64]; C],
) -> [[f64; R]; C] {
    let mut acc = [[0.0; R]; C];
    if k == 0 {
        return acc;
    }
    // Bounds once per tile, not per multiply-add (the index arithmetic and checks cost
    // as many instructions as the arithmetic otherwise).
    let last = (k - 1)
        .checked_mul(lda)
        .and_then(|o| o.checked_add(i + R))
        .expect("tile of A: index overflow");
    assert!(last <= a.len(), "tile of A out of bounds");
    assert!(bcols.iter().all(|b| b.len() >= k), "column of B too short");
    let ap0 = a[i..].as_ptr();
    for p in 0..k {
        // SAFETY: p < k, so i + p lda + R <= a.len() (asserted above).
        let ap: &[f64; R] = unsafe { &*(ap0.add(p * lda) as *const [f64; R]) };
        for jj in 0..C {
            // SAFETY: p < k <= bcols[jj].len() (asserted above).
            let bv = unsafe { *bcols[jj].get_unchecked(p) };
            for ii in 0..R {
                acc[jj][ii] = madd::<FMA>(ap[ii], bv, acc[jj][ii]);
            }
        }
    }
    acc
}

/// Writes `c = alpha * acc` or `c += alpha * acc` for one tile.
#[inline(always)]
fn store<const R: usize, const C: usize>(
    acc: &[[f64; R]; C],
    i: usize,
    j: usize,
    alpha: f64,
    accumulate: bool,
    c: &mut [f64],
    ldc: usize,
) {
    for jj in 0..C {
        let col = &mut c[(j + jj) * ldc + i..(j + jj) * ldc + i + R];
        if accumulate {
            for ii in 0..R {
                col[ii] += alpha * acc[jj][ii];
            }
        } else {
            for ii in 0..R {
                col[ii] = alpha * acc[jj][ii];
            }
        }
    }
}

/// The rows `i..m` of columns `j..j + C`, in tiles of 8, 4 and 1 rows.
#[inline(always)]
fn column_block<const C: usize, const FMA: bool>(
    first_row: usize,
    m: usize,
    j: usize,
    k: usize,
    a: &[f64],
    lda: usize,
    b: &[f64],
    ldb: usize,
    alpha: f64,
    accumulate: bool,
    c: &mut [f64],
    ldc: usize,
) {
    let bcols: [&[f64]; C] = std::array::from_fn(|jj| &b[(j + jj) * ldb..(j + jj) * ldb + k]);
    let mut i = first_row;
    while i + 8 <= m {
        let t = tile::<8, C, FMA>(i, k, a, lda, bcols);
        store(&t, i, j, alpha, accumulate, c, ldc);
        i += 8;
    }
    if i + 4 <= m {
        let t = tile::<4, C, FMA>(i, k, a, lda, bcols);
        store(&t, i, j, alpha, accumulate, c, ldc);
        i += 4;
    }
    while i < m {
        let t = tile::<1, C, FMA>(i, k, a, lda, bcols);
        store(&t, i, j, alpha, accumulate, c, ldc);
        i += 1;
    }
}

#[inline(always)]
fn gemm_body<const FMA: bool>(
    lower: bool,
    m: usize,
    n: usize,
    k: usize,
    alpha: f64,
    a: &[f64],
    lda: usize,
    b: &[f64],
    ldb: usize,
    accumulate: bool,
    c: &mut [f64],
    ldc: usize,
) {
    // With `lower`, the tiles of column block j start at row j: everything on and below
    // the diagonal, plus the few entries above it inside the block's first tile.
    let first = |j: usize| if lower { j.min(m) } else { 0 };
    let mut j = 0;
    while j + 4 <= n {
        column_block::<4, FMA>(first(j), m, j, k, a, lda, b, ldb, alpha, accumulate, c, ldc);
        j += 4;
    }
    while j < n {
        column_block::<1, FMA>(first(j), m, j, k, a, lda, b, ldb, alpha, accumulate, c, ldc);
        j += 1;
    }
}

/// # Safety
/// The CPU must support AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn gemm_avx2(
    lower: bool,
    m: usize,
    n: usize,
    k: usize,
    alpha: f64,
    a: &[f64],
    lda: usize,
    b: &[f64],
    ldb: usize,
    accumulate: bool,
    c: &mut [f64],
    ldc: usize,
) {
    gemm_body::<true>(lower, m, n, k, alpha, a, lda, b, ldb, accumulate, c, ldc);
}

/// A column-major matrix view: `rows x cols`, column `j` at `data[j * ld..j * ld + rows]`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Mat<'a> {
    pub(crate) data: &'a [f64],
    pub(crate) rows: usize,
    pub(crate) cols: usize,
    pub(crate) ld: usize,
}

impl<'a> Mat<'a> {
    /// The `rows x cols` matrix in `data` with leading dimension `ld` (`ld >= rows`).
    #[inline]
    pub(crate) fn new(data: &'a [f64], rows: usize, cols: usize, ld: usize) -> Self {
        debug_assert!(ld >= rows && (cols == 0 || data.len() >= (cols - 1) * ld + rows));
        Self {
            data,
            rows,
            cols,
            ld,
        }
    }
}

/// A mutable column-major matrix view (see [`Mat`]).
#[derive(Debug)]
pub(crate) struct MatMut<'a> {
    pub(crate) data: &'a mut [f64],
    pub(crate) rows: usize,
    pub(crate) cols: usize,
    pub(crate) ld: usize,
}

impl<'a> MatMut<'a> {
    /// The `rows x cols` matrix in `data` with leading dimension `ld` (`ld >= rows`).
    #[inline]
    pub(crate) fn new(data: &'a mut [f64], rows: usize, cols: usize, ld: usize) -> Self {
        debug_assert!(ld >= rows && (cols == 0 || data.len() >= (cols - 1) * ld + rows));
        Self {
            data,
            rows,
            cols,
            ld,
        }
    }
}

/// How [`gemm`] writes its product into `C`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Out {
    /// `C = alpha A B`.
    Set,
    /// `C += alpha A B`.
    Add,
    /// `C = alpha A B` on and below the diagonal (see [`gemm`]).
    SetLower,
    /// `C += alpha A B` on and below the diagonal.
    AddLower,
}

impl Out {
    fn lower(self) -> bool {
        matches!(self, Out::SetLower | Out::AddLower)
    }

    fn accumulate(self) -> bool {
        matches!(self, Out::Add | Out::AddLower)
    }
}

/// `C = alpha A B` or `C += alpha A B` (per `out`), `A` m x k, `B` k x n, `C` m x n. With a
/// lower `out`, only the entries on and below the diagonal are guaranteed (some above it
/// are written too, in the tiles that straddle it, exact as well; the rest of the strict
/// upper triangle is not touched): meant for a scratch `C`, or for a symmetric one whose
/// upper triangle is rebuilt from the lower one afterwards.
pub(crate) fn gemm(isa: Isa, alpha: f64, a: Mat<'_>, b: Mat<'_>, c: MatMut<'_>, out: Out) {
    debug_assert!(a.cols == b.rows && c.rows == a.rows && c.cols == b.cols);
    let (m, n, k) = (a.rows, b.cols, a.cols);
    let (lower, accumulate) = (out.lower(), out.accumulate());
    let (a, lda, b, ldb, ldc, c) = (a.data, a.ld, b.data, b.ld, c.ld, c.data);
    match isa {
        Isa(Kind::Base) => {
            gemm_body::<false>(lower, m, n, k, alpha, a, lda, b, ldb, accumulate, c, ldc)
        }
        // SAFETY: `Kind::Avx2Fma` is only constructed by `isa()`, when the CPU has both
        // features.
        #[cfg(target_arch = "x86_64")]
        Isa(Kind::Avx2Fma) => unsafe {
            gemm_avx2(lower, m, n, k, alpha, a, lda, b, ldb, accumulate, c, ldc)
        },
    }
}

/// Dot products of column `x` with the four columns `ys` (all of length `n`), eight
/// lanes at a time.
#[inline(always)]
fn dot4<const FMA: bool>(x: &[f64], ys: [&[f64]; 4], n: usize) -> [f64; 4] {
    let mut acc = [[0.0; 8]; 4];
    let mut p = 0;
    while p + 8 <= n {
        let xv: &[f64; 8] = x[p..p + 8].try_into().expect("in bounds");
        for c in 0..4 {
            let yv: &[f64; 8] = ys[c][p..p + 8].try_into().expect("in bounds");
            for l in 0..8 {
                acc[c][l] = madd::<FMA>(xv[l], yv[l], acc[c][l]);
            }
        }
        p += 8;
    }
    let mut out = [0.0; 4];
    for c in 0..4 {
        let a = &acc[c];
        let mut s = ((a[0] + a[4]) + (a[1] + a[5])) + ((a[2] + a[6]) + (a[3] + a[7]));
        for q in p..n {
            s = madd::<FMA>(x[q], ys[c][q], s);
        }
        out[c] = s;
    }
    out
}

#[inline(always)]
fn dot1<const FMA: bool>(x: &[f64], y: &[f64], n: usize) -> f64 {
    let mut acc = [0.0; 8];
    let mut p = 0;
    while p + 8 <= n {
        let xv: &[f64; 8] = x[p..p + 8].try_into().expect("in bounds");
        let yv: &[f64; 8] = y[p..p + 8].try_into().expect("in bounds");
        for l in 0..8 {
            acc[l] = madd::<FMA>(xv[l], yv[l], acc[l]);
        }
        p += 8;
    }
    let a = &acc;
    let mut s = ((a[0] + a[4]) + (a[1] + a[5])) + ((a[2] + a[6]) + (a[3] + a[7]));
    for q in p..n {
        s = madd::<FMA>(x[q], y[q], s);
    }
    s
}

#[inline(always)]
fn gemv_body<const FMA: bool>(m: usize, n: usize, a: &[f64], lda: usize, x: &[f64], y: &mut [f64]) {
    // Four columns at a time: one pass over y per four columns.
    let mut j = 0;
    while j + 4 <= n {
        let (x0, x1, x2, x3) = (x[j], x[j + 1], x[j + 2], x[j + 3]);
        let c0 = &a[j * lda..j * lda + m];
        let c1 = &a[(j + 1) * lda..(j + 1) * lda + m];
        let c2 = &a[(j + 2) * lda..(j + 2) * lda + m];
        let c3 = &a[(j + 3) * lda..(j + 3) * lda + m];
        let y = &mut y[..m];
        for i in 0..m {
            let s = madd::<FMA>(c0[i], x0, y[i]);
            let s = madd::<FMA>(c1[i], x1, s);
            let s = madd::<FMA>(c2[i], x2, s);
            y[i] = madd::<FMA>(c3[i], x3, s);
        }
        j += 4;
    }
    while j < n {
        let xj = x[j];
        let c0 = &a[j * lda..j * lda + m];
        let y = &mut y[..m];
        for i in 0..m {
            y[i] = madd::<FMA>(c0[i], xj, y[i]);
        }
        j += 1;
    }
}

dispatch! {
    /// `y += A x`, `A` m x n (leading dimension `lda`).
    gemv_add, gemv_avx2, gemv_body
}

#[inline(always)]
fn gemv_t_body<const FMA: bool>(
    m: usize,
    n: usize,
    a: &[f64],
    lda: usize,
    x: &[f64],
    y: &mut [f64],
) {
    let mut j = 0;
    while j + 4 <= n {
        let cs = [
            &a[j * lda..j * lda + m],
            &a[(j + 1) * lda..(j + 1) * lda + m],
            &a[(j + 2) * lda..(j + 2) * lda + m],
            &a[(j + 3) * lda..(j + 3) * lda + m],
        ];
        let d = dot4::<FMA>(x, cs, m);
        for c in 0..4 {
            y[j + c] += d[c];
        }
        j += 4;
    }
    while j < n {
        y[j] += dot1::<FMA>(x, &a[j * lda..j * lda + m], m);
        j += 1;
    }
}

dispatch! {
    /// `y += A' x`, `A` m x n (leading dimension `lda`), `x` of length m, `y` of length n.
    gemv_t_add, gemv_t_avx2, gemv_t_body
}

/// # Safety
/// The CPU must support AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn dot_avx2(x: &[f64], y: &[f64], n: usize) -> f64 {
    dot1::<true>(x, y, n)
}

/// `x . y` over the shorter length, in eight independent sums (a reduction the compiler
/// does not reorder by itself: one sum is bound by the add latency, four cycles per entry).
pub(crate) fn dot(isa: Isa, x: &[f64], y: &[f64]) -> f64 {
    let n = x.len().min(y.len());
    match isa {
        Isa(Kind::Base) => dot1::<false>(x, y, n),
        // SAFETY: `Kind::Avx2Fma` is only constructed by `isa()`, when the CPU has both
        // features.
        #[cfg(target_arch = "x86_64")]
        Isa(Kind::Avx2Fma) => unsafe { dot_avx2(x, y, n) },
    }
}

#[inline(always)]
fn trsv_lower_body<const FMA: bool>(l: &[f64], ld: usize, n: usize, y: &mut [f64]) {
    // Column by column: y_j is final, then an axpy of column j below the diagonal.
    for j in 0..n {
        let yj = y[j] / l[j * ld + j];
        y[j] = yj;
        let col = &l[j * ld + j + 1..j * ld + n];
        for (yi, &lij) in y[j + 1..n].iter_mut().zip(col) {
            *yi = madd::<FMA>(-lij, yj, *yi);
        }
    }
}

/// # Safety
/// The CPU must support AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn trsv_lower_avx2(l: &[f64], ld: usize, n: usize, y: &mut [f64]) {
    trsv_lower_body::<true>(l, ld, n, y);
}

/// Solves `L y = b` in place, `L` the leading `n x n` lower triangle of the column-major
/// `l` (leading dimension `ld`).
pub(crate) fn trsv_lower(isa: Isa, l: &[f64], ld: usize, n: usize, y: &mut [f64]) {
    match isa {
        Isa(Kind::Base) => trsv_lower_body::<false>(l, ld, n, y),
        // SAFETY: as in `dot`.
        #[cfg(target_arch = "x86_64")]
        Isa(Kind::Avx2Fma) => unsafe { trsv_lower_avx2(l, ld, n, y) },
    }
}

#[inline(always)]
fn trsv_lower_t_body<const FMA: bool>(l: &[f64], ld: usize, n: usize, y: &mut [f64]) {
    // Backward: y_j = (b_j - L[j+1.., j] . y[j+1..]) / L_jj, the column below the diagonal
    // being contiguous; the dot product in eight sums.
    for j in (0..n).rev() {
        let col = &l[j * ld + j + 1..j * ld + n];
        let s = y[j] - dot1::<FMA>(col, &y[j + 1..n], n - j - 1);
        y[j] = s / l[j * ld + j];
    }
}

/// # Safety
/// The CPU must support AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn trsv_lower_t_avx2(l: &[f64], ld: usize, n: usize, y: &mut [f64]) {
    trsv_lower_t_body::<true>(l, ld, n, y);
}

/// Solves `L' y = b` in place, `L` the leading `n x n` lower triangle of the column-major
/// `l` (leading dimension `ld`).
pub(crate) fn trsv_lower_t(isa: Isa, l: &[f64], ld: usize, n: usize, y: &mut [f64]) {
    match isa {
        Isa(Kind::Base) => trsv_lower_t_body::<false>(l, ld, n, y),
        // SAFETY: as in `dot`.
        #[cfg(target_arch = "x86_64")]
        Isa(Kind::Avx2Fma) => unsafe { trsv_lower_t_avx2(l, ld, n, y) },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::test_util::lcg;
    use nalgebra::DMatrix;

    fn random(r: usize, c: usize, seed: &mut u64) -> DMatrix<f64> {
        DMatrix::from_fn(r, c, |_, _| lcg(seed))
    }

    fn variants() -> Vec<Isa> {
        let mut v = vec![Isa::BASE];
        if isa() != Isa::BASE {
            v.push(isa());
        }
        v
    }

    /// Every tile shape (8/4/1 rows, 4/1 columns) against nalgebra, for both variants,
    /// overwrite and accumulate.
    #[test]
    fn gemm_matches_nalgebra_on_all_tile_remainders() {
        let mut seed = 3;
        for isa in variants() {
            for &(m, n, k) in &[(37, 21, 37), (1, 1, 1), (13, 6, 5), (44, 37, 7), (8, 4, 3)] {
                let a = random(m + 2, k, &mut seed); // lda = m + 2
                let b = random(k, n, &mut seed);
                let c0 = random(m, n, &mut seed);
                let want = &c0 - 2.0 * a.rows(0, m) * &b;
                let mut c = c0.as_slice().to_vec();
                gemm(
                    isa,
                    -2.0,
                    Mat::new(a.as_slice(), m, k, m + 2),
                    Mat::new(b.as_slice(), k, n, k),
                    MatMut::new(&mut c, m, n, m),
                    Out::Add,
                );
                let err = (DMatrix::from_vec(m, n, c) - &want).amax();
                assert!(err < 1e-12, "{isa:?} {m}x{n}x{k}: {err}");
                // Overwriting: the NaNs must not survive.
                let mut c = vec![f64::NAN; m * n];
                gemm(
                    isa,
                    1.0,
                    Mat::new(a.as_slice(), m, k, m + 2),
                    Mat::new(b.as_slice(), k, n, k),
                    MatMut::new(&mut c, m, n, m),
                    Out::Set,
                );
                let err = (DMatrix::from_vec(m, n, c) - a.rows(0, m) * &b).amax();
                assert!(err < 1e-12, "{isa:?} overwrite {m}x{n}x{k}: {err}");
                // Lower triangle only: on and below the diagonal exact, far above untouched.
                let mut c = vec![7.0; m * n];
                gemm(
                    isa,
                    1.0,
                    Mat::new(a.as_slice(), m, k, m + 2),
                    Mat::new(b.as_slice(), k, n, k),
                    MatMut::new(&mut c, m, n, m),
                    Out::SetLower,
                );
                let full = a.rows(0, m) * &b;
                for j in 0..n {
                    for i in 0..m {
                        if i >= j {
                            assert!((c[j * m + i] - full[(i, j)]).abs() < 1e-12, "{isa:?} lower");
                        } else if i + 4 <= j {
                            assert_eq!(c[j * m + i], 7.0, "{isa:?} above the diagonal");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn gemv_match_nalgebra() {
        let mut seed = 11;
        for isa in variants() {
            for &(n, k) in &[(21, 37), (3, 5), (9, 16)] {
                let x = random(k, n, &mut seed);
                let v = random(n, 1, &mut seed);
                let mut out = vec![1.0; k];
                gemv_add(isa, k, n, x.as_slice(), k, v.as_slice(), &mut out);
                let want = (&x * &v).add_scalar(1.0);
                assert!(out
                    .iter()
                    .zip(want.iter())
                    .all(|(a, b)| (a - b).abs() < 1e-12));
                let w = random(k, 1, &mut seed);
                let mut out = vec![-1.0; n];
                gemv_t_add(isa, k, n, x.as_slice(), k, w.as_slice(), &mut out);
                let want = (x.transpose() * &w).add_scalar(-1.0);
                assert!(out
                    .iter()
                    .zip(want.iter())
                    .all(|(a, b)| (a - b).abs() < 1e-12));
            }
        }
    }

    /// The dispatched dot product and triangular solve against plain loops, both variants,
    /// on lengths around the eight-wide blocks.
    #[test]
    fn dot_and_trsv_match_plain_loops() {
        let mut seed = 11;
        for isa in variants() {
            for n in [0, 1, 7, 8, 9, 17, 64, 131] {
                let x: Vec<f64> = (0..n).map(|_| lcg(&mut seed)).collect();
                let y: Vec<f64> = (0..n + 3).map(|_| lcg(&mut seed)).collect();
                let want: f64 = x.iter().zip(&y).map(|(a, b)| a * b).sum();
                assert!((dot(isa, &x, &y) - want).abs() < 1e-12 * (1.0 + n as f64));
                let ld = n + 2;
                let mut l = vec![0.0; ld * n.max(1)];
                for j in 0..n {
                    l[j * ld + j] = 2.0 + lcg(&mut seed).abs();
                    for i in j + 1..n {
                        l[j * ld + i] = 0.3 * lcg(&mut seed);
                    }
                }
                let b: Vec<f64> = (0..n).map(|_| lcg(&mut seed)).collect();
                let mut got = b.clone();
                trsv_lower(isa, &l, ld, n, &mut got);
                let mut plain = b.clone();
                crate::linalg::kernels::trsv_lower(&l, ld, n, &mut plain);
                for i in 0..n {
                    assert!(
                        (got[i] - plain[i]).abs() < 1e-12 * (1.0 + plain[i].abs()),
                        "{isa:?} n={n}"
                    );
                }
                let mut got = b.clone();
                trsv_lower_t(isa, &l, ld, n, &mut got);
                let mut plain = b.clone();
                crate::linalg::kernels::trsv_lower_t(&l, ld, n, &mut plain);
                for i in 0..n {
                    assert!(
                        (got[i] - plain[i]).abs() < 1e-12 * (1.0 + plain[i].abs()),
                        "{isa:?} L' n={n}"
                    );
                }
            }
        }
    }
}

//! The stage dynamics matrix `[B_k A_k]`, stored by the structure of its columns.
//!
//! Optimal-control models are full of integrator chains: a state that the next stage
//! carries over unchanged plus terms from other states (`q+ = q + dt q-dot + ...`,
//! `tau+ = tau + dt u`, the tray's `Lambda+ = Lambda + ...`). Its column of `A` is then the
//! unit vector `e_r` (the entries `dt` sit in *other* columns). In the tray MPC's QP, 23 of
//! the 44 columns of `[B A]` are unit columns. Each column is classified once per solve:
//!
//! - **zero**: skipped everywhere;
//! - **unit** `e_r`: products reduce to picking row `r` (`P [B A]` for that column is
//!   column `r` of `P`, the Hessian block between two unit columns is `P[r1, r2]`);
//! - **dense**: copied into a packed `nx x nd` column-major block, on which the
//!   register-blocked kernels of [`super::dense`] run.
//!
//! The backward Riccati product `[B A]' P [B A]` then costs `nx^2 nd + nx nd^2 / 2`
//! multiply-adds instead of `nx^2 (nu + nx) + nx (nu + nx)^2 / 2`. Within the dense
//! columns, the rows that few of them fill (the `dt` and the ones of the integrator
//! chains) lie outside a dense row band and enter `P [B A]_dense` as single axpys, so
//! that its kernel's inner dimension is the band's height (23 of 37 rows on the tray).
//! Unit columns that continue each other (consecutive columns and rows: an identity
//! block) are scattered as slices. Capacity is the dense size, allocated once.

// Index loops mirror the column classes.
#![allow(clippy::needless_range_loop)]

use nalgebra::DMatrix;

use crate::linalg::dense::{self, Isa};
use crate::linalg::kernels::axpy;

/// How column `j` of `[B A]` is stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Column {
    /// All zeros.
    Zero,
    /// The unit vector `e_r`.
    Unit(usize),
    /// Column `d` of the packed dense block.
    Dense(usize),
}

/// `[B_k A_k]` (nx x (nu + nx)) by column class.
#[derive(Debug, Clone)]
pub(crate) struct StageDynamics {
    /// Kernel variant (detected once at construction).
    pub(crate) isa: Isa,
    pub(crate) nrows: usize,
    pub(crate) ncols: usize,
    /// Class of every column.
    pub(crate) class: Vec<Column>,
    /// Indices of the dense columns, increasing.
    pub(crate) dense_idx: Vec<usize>,
    /// Packed dense columns (nx x nd, column-major, leading dimension nx).
    pub(crate) dense: Vec<f64>,
    /// Their transpose (nd x nx, column-major, leading dimension ncols).
    pub(crate) dense_t: Vec<f64>,
    /// Indices of the unit columns, increasing, and the row of their one.
    pub(crate) unit_idx: Vec<usize>,
    pub(crate) unit_row: Vec<usize>,
    /// Per unit column `u`, the end of the run of unit columns from `u` on whose indices
    /// and rows both go up by one (an integrator chain's block of the identity): the
    /// products' scatters run over such runs as slices.
    unit_run_end: Vec<usize>,
    /// Per dense column `d`, the end of the run of consecutive dense column indices (one
    /// kernel call per run in the products, one slice per run in the scatters).
    dense_run_end: Vec<usize>,
    /// The dense columns' row band `band.0..band.1`: the rows from the first to the last
    /// that more than a quarter of the dense columns fill. `W = P M_dense` runs over the
    /// band as a dense kernel and over the entries outside it (`outside`) as single
    /// axpys: in the tray's QP the torque and position rows of the 21 dense columns hold
    /// only the `dt` and the ones of the integrator chains (2 and 1 entries), the
    /// velocity and Lambda rows 14 (band 14..37: the product's inner dimension 37 -> 23).
    band: (usize, usize),
    /// Entries of the dense columns outside the band: (row, dense column, value).
    outside: Vec<(usize, usize, f64)>,
    /// Scratch of the classification: non-zeros per row of the dense block.
    row_nnz: Vec<usize>,
}

impl StageDynamics {
    /// Allocates room for an `nrows x ncols` matrix of any structure.
    pub(crate) fn new(nrows: usize, ncols: usize) -> Self {
        Self {
            isa: dense::isa(),
            nrows,
            ncols,
            class: vec![Column::Zero; ncols],
            dense_idx: Vec::with_capacity(ncols),
            dense: vec![0.0; nrows * ncols],
            dense_t: vec![0.0; nrows * ncols],
            unit_idx: Vec::with_capacity(ncols),
            unit_row: Vec::with_capacity(ncols),
            unit_run_end: Vec::with_capacity(ncols),
            dense_run_end: Vec::with_capacity(ncols),
            band: (0, nrows),
            outside: Vec::with_capacity(nrows * ncols),
            row_nnz: vec![0; nrows],
        }
    }

    /// The dense block's row band and the entries outside it (within capacity).
    fn set_band(&mut self) {
        let (n, nd) = (self.nrows, self.dense_idx.len());
        self.row_nnz.fill(0);
        for d in 0..nd {
            for (c, &v) in self.row_nnz.iter_mut().zip(&self.dense[d * n..(d + 1) * n]) {
                *c += usize::from(v != 0.0);
            }
        }
        let full = |c: usize| 4 * c > nd;
        let lo = self.row_nnz.iter().position(|&c| full(c));
        let hi = self.row_nnz.iter().rposition(|&c| full(c));
        self.band = match (lo, hi) {
            (Some(lo), Some(hi)) => (lo, hi + 1),
            _ => (0, 0),
        };
        self.outside.clear();
        let (b0, b1) = self.band;
        for d in 0..nd {
            let col = &self.dense[d * n..(d + 1) * n];
            for i in (0..b0).chain(b1..n) {
                if col[i] != 0.0 {
                    self.outside.push((i, d, col[i]));
                }
            }
        }
    }

    /// Recomputes the run ends from the column classes (within capacity).
    fn set_runs(&mut self) {
        let nun = self.unit_idx.len();
        self.unit_run_end.clear();
        self.unit_run_end.resize(nun, nun);
        for u in (0..nun.saturating_sub(1)).rev() {
            let chained = self.unit_idx[u + 1] == self.unit_idx[u] + 1
                && self.unit_row[u + 1] == self.unit_row[u] + 1;
            self.unit_run_end[u] = if chained {
                self.unit_run_end[u + 1]
            } else {
                u + 1
            };
        }
        let nd = self.dense_idx.len();
        self.dense_run_end.clear();
        self.dense_run_end.resize(nd, nd);
        for d in (0..nd.saturating_sub(1)).rev() {
            self.dense_run_end[d] = if self.dense_idx[d + 1] == self.dense_idx[d] + 1 {
                self.dense_run_end[d + 1]
            } else {
                d + 1
            };
        }
    }

    /// Number of dense columns.
    pub(crate) fn nd(&self) -> usize {
        self.dense_idx.len()
    }

    /// Classifies and stores the columns of `[b a]` (exact zeros and exact ones decide;
    /// within capacity, so nothing allocates).
    pub(crate) fn fill_from(&mut self, b: &DMatrix<f64>, a: &DMatrix<f64>) {
        let nu = b.ncols();
        let n = self.nrows;
        self.dense_idx.clear();
        self.unit_idx.clear();
        self.unit_row.clear();
        for j in 0..self.ncols {
            let col = if j < nu {
                &b.as_slice()[j * n..(j + 1) * n]
            } else {
                &a.as_slice()[(j - nu) * n..(j - nu + 1) * n]
            };
            // Branch-free count (vectorises); the position only matters for one non-zero.
            let nnz: usize = col.iter().map(|&v| usize::from(v != 0.0)).sum();
            let last = if nnz == 1 {
                col.iter().position(|&v| v != 0.0).unwrap_or(0)
            } else {
                0
            };
            self.class[j] = if nnz == 0 {
                Column::Zero
            } else if nnz == 1 && col[last] == 1.0 {
                self.unit_idx.push(j);
                self.unit_row.push(last);
                Column::Unit(last)
            } else {
                let d = self.dense_idx.len();
                self.dense_idx.push(j);
                self.dense[d * n..(d + 1) * n].copy_from_slice(col);
                for (i, &v) in col.iter().enumerate() {
                    self.dense_t[i * self.ncols + d] = v;
                }
                Column::Dense(d)
            };
        }
        self.set_runs();
        self.set_band();
    }

    /// Copies the classification and packed columns of `other`, a matrix of the same
    /// shape whose `[B A]` equals, bit for bit, the one this stage would classify (the
    /// caller compares: [`bitwise_equal`]). Cheaper than [`Self::fill_from`]: no
    /// classification, no strided transpose writes, and only the packed part is copied.
    pub(crate) fn copy_structure_from(&mut self, other: &StageDynamics) {
        let (n, nd, ldt) = (self.nrows, other.nd(), self.ncols);
        self.class.copy_from_slice(&other.class);
        self.dense_idx.clear();
        self.dense_idx.extend_from_slice(&other.dense_idx);
        self.unit_idx.clear();
        self.unit_idx.extend_from_slice(&other.unit_idx);
        self.unit_row.clear();
        self.unit_row.extend_from_slice(&other.unit_row);
        self.unit_run_end.clear();
        self.unit_run_end.extend_from_slice(&other.unit_run_end);
        self.dense_run_end.clear();
        self.dense_run_end.extend_from_slice(&other.dense_run_end);
        self.band = other.band;
        self.outside.clear();
        self.outside.extend_from_slice(&other.outside);
        // Column by column and row by row: the used part only, in pieces short enough
        // for the vector copy (not the byte loop of a long `memcpy`).
        for (dst, src) in self.dense[..n * nd]
            .chunks_exact_mut(n)
            .zip(other.dense[..n * nd].chunks_exact(n))
        {
            dst.copy_from_slice(src);
        }
        if nd > 0 {
            for i in 0..n {
                self.dense_t[i * ldt..i * ldt + nd]
                    .copy_from_slice(&other.dense_t[i * ldt..i * ldt + nd]);
            }
        }
    }

    /// `y += M x` (y: nrows, x: ncols).
    pub(crate) fn gemv_add(&self, x: &[f64], y: &mut [f64]) {
        self.gemv_cols_add(0, x, y);
    }

    /// `y += M[:, first..] x[first..]`: the product with the columns from `first` on.
    pub(crate) fn gemv_cols_add(&self, first: usize, x: &[f64], y: &mut [f64]) {
        let (n, isa) = (self.nrows, self.isa);
        // The dense columns from `first` on are a tail of the packed block; each run of
        // consecutive column indices is one gemv.
        let d0 = self.dense_idx.partition_point(|&j| j < first);
        let nd = self.nd();
        let mut d = d0;
        while d < nd {
            // Longest run of consecutive column indices: one gemv call over it.
            let e = self.dense_run_end[d];
            let j = self.dense_idx[d];
            dense::gemv_add(isa, n, e - d, &self.dense[d * n..], n, &x[j..], y);
            d = e;
        }
        let u0 = self.unit_idx.partition_point(|&j| j < first);
        for (&j, &r) in self.unit_idx[u0..].iter().zip(&self.unit_row[u0..]) {
            y[r] += x[j];
        }
    }

    /// `y += M' x` (y: ncols, x: nrows).
    pub(crate) fn gemv_t_add(&self, x: &[f64], y: &mut [f64]) {
        let (n, isa) = (self.nrows, self.isa);
        let nd = self.nd();
        let mut d = 0;
        while d < nd {
            let e = self.dense_run_end[d];
            // Rows d..e of the stored transpose times x: column-oriented (axpy) passes,
            // no horizontal sums.
            let j = self.dense_idx[d];
            let ldt = self.ncols;
            dense::gemv_add(isa, e - d, n, &self.dense_t[d..], ldt, x, &mut y[j..]);
            d = e;
        }
        for (&j, &r) in self.unit_idx.iter().zip(&self.unit_row) {
            y[j] += x[r];
        }
    }

    /// Lower triangle of `H += M' P M` over the leading `cols x cols` block, `P` full
    /// symmetric (nrows x nrows, leading dimension nrows), `H` with leading dimension
    /// `ldh`; `w` (nrows x nd) and `hdd` (nd x nd) are scratch of at least the dense size.
    /// The strict upper triangle of `H` is not touched.
    pub(crate) fn add_quadratic_lower(
        &self,
        p: &[f64],
        w: &mut [f64],
        hdd: &mut [f64],
        h: &mut [f64],
        ldh: usize,
        cols: usize,
    ) {
        let (n, isa) = (self.nrows, self.isa);
        let cols = cols.min(self.ncols);
        let nd = self.dense_idx.partition_point(|&j| j < cols);
        let nun = self.unit_idx.partition_point(|&j| j < cols);
        // W = P M_dense: the band's rows by the kernel, the entries outside it as axpys
        // with the matching column of P (= its row, P being symmetric).
        let (b0, b1) = self.band;
        dense::gemm(
            isa,
            1.0,
            dense::Mat::new(&p[b0 * n..], n, b1 - b0, n),
            dense::Mat::new(&self.dense[b0..], b1 - b0, nd, n),
            dense::MatMut::new(w, n, nd, n),
            dense::Out::Set,
        );
        for &(r, d, v) in &self.outside {
            if d < nd {
                axpy(v, &p[r * n..(r + 1) * n], &mut w[d * n..(d + 1) * n]);
            }
        }
        // Dense x dense: H[D1, D2] += M_D1' W_D2 (lower triangle, then scattered), over
        // all rows (the entries outside the band as rows of W would be strided reads).
        let ldt = self.ncols;
        dense::gemm(
            isa,
            1.0,
            dense::Mat::new(&self.dense_t, nd, n, ldt),
            dense::Mat::new(w, n, nd, n),
            dense::MatMut::new(hdd, nd, nd, nd),
            dense::Out::SetLower,
        );
        for d2 in 0..nd {
            let hc = &mut h[self.dense_idx[d2] * ldh..];
            let hddc = &hdd[d2 * nd..(d2 + 1) * nd];
            let mut d1 = d2;
            while d1 < nd {
                // Runs end at `nd` at the latest; `cols` may cut the last one short.
                let e = self.dense_run_end[d1].min(nd);
                let j = self.dense_idx[d1];
                axpy(1.0, &hddc[d1..e], &mut hc[j..j + e - d1]);
                d1 = e;
            }
        }
        // Unit x dense: M_U' W_D = W[r_U, D] (and its transpose by the symmetry of P). The
        // unit columns before a dense column fill its row, those after it its column.
        for d in 0..nd {
            let jd = self.dense_idx[d];
            let wcol = &w[d * n..(d + 1) * n];
            let split = self.unit_idx[..nun].partition_point(|&j| j < jd);
            for u in 0..split {
                let (ju, r) = (self.unit_idx[u], self.unit_row[u]);
                h[ju * ldh + jd] += wcol[r];
            }
            let hc = &mut h[jd * ldh..(jd + 1) * ldh];
            let mut u = split;
            while u < nun {
                let e = self.unit_run_end[u].min(nun);
                let (j, r) = (self.unit_idx[u], self.unit_row[u]);
                axpy(1.0, &wcol[r..r + e - u], &mut hc[j..j + e - u]);
                u = e;
            }
        }
        // Unit x unit: P[r1, r2].
        for u2 in 0..nun {
            let (j2, r2) = (self.unit_idx[u2], self.unit_row[u2]);
            let pcol = &p[r2 * n..(r2 + 1) * n];
            let hc = &mut h[j2 * ldh..(j2 + 1) * ldh];
            let mut u1 = u2;
            while u1 < nun {
                let e = self.unit_run_end[u1].min(nun);
                let (j1, r1) = (self.unit_idx[u1], self.unit_row[u1]);
                axpy(1.0, &pcol[r1..r1 + e - u1], &mut hc[j1..j1 + e - u1]);
                u1 = e;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::test_util::lcg;

    /// A tray-like `[B A]`: dense, unit (in and out of order), zero and one-entry
    /// non-unit columns; every product against the dense matrix.
    #[test]
    fn products_match_dense() {
        let (nx, nu) = (6, 2);
        let mut seed = 5;
        let b = DMatrix::from_fn(nx, nu, |_, _| lcg(&mut seed));
        let mut a = DMatrix::zeros(nx, nx);
        for i in 0..nx {
            a[(i, 0)] = lcg(&mut seed); // dense
        }
        a[(1, 1)] = 1.0; // unit, diagonal
        a[(4, 2)] = 1.0; // unit, off the diagonal
        a[(3, 3)] = 2.0; // one entry but not a one: dense
                         // column 4 zero
        a[(5, 5)] = 1.0;
        a[(0, 5)] = 0.5; // two entries: dense
        let mut m = StageDynamics::new(nx, nx + nu);
        m.fill_from(&b, &a);
        assert_eq!(m.class[nu + 1], Column::Unit(1));
        assert_eq!(m.class[nu + 2], Column::Unit(4));
        assert_eq!(m.class[nu + 4], Column::Zero);
        assert!(matches!(m.class[nu + 3], Column::Dense(_)));
        assert_eq!(m.nd(), nu + 3);
        let ba = DMatrix::from_fn(
            nx,
            nx + nu,
            |i, j| if j < nu { b[(i, j)] } else { a[(i, j - nu)] },
        );
        let g = DMatrix::from_fn(nx, nx, |_, _| lcg(&mut seed));
        let p = &g * g.transpose();
        for isa in [Isa::BASE, dense::isa()] {
            m.isa = isa;
            for cols in [nu, nx + nu] {
                let nv = nx + nu;
                let mut h = vec![0.25; nv * nv];
                let mut w = vec![0.0; nx * nv];
                let mut hdd = vec![0.0; nv * nv];
                m.add_quadratic_lower(p.as_slice(), &mut w, &mut hdd, &mut h, nv, cols);
                let want = ba.transpose() * &p * &ba;
                for j in 0..nv {
                    for i in 0..nv {
                        let expect = if i >= j && i < cols && j < cols {
                            0.25 + want[(i, j)]
                        } else {
                            0.25
                        };
                        assert!((h[j * nv + i] - expect).abs() < 1e-12, "{isa:?} ({i},{j})");
                    }
                }
            }
            let x: Vec<f64> = (0..nx + nu).map(|i| 1.0 + i as f64).collect();
            let mut y = vec![0.5; nx];
            m.gemv_add(&x, &mut y);
            let want = (&ba * nalgebra::DVector::from_column_slice(&x)).add_scalar(0.5);
            assert!(y
                .iter()
                .zip(want.iter())
                .all(|(a, b)| (a - b).abs() < 1e-12));
            let mut y = vec![0.0; nx];
            m.gemv_cols_add(nu + 1, &x, &mut y);
            let want =
                ba.columns(nu + 1, nx - 1) * nalgebra::DVector::from_column_slice(&x[nu + 1..]);
            assert!(y
                .iter()
                .zip(want.iter())
                .all(|(a, b)| (a - b).abs() < 1e-12));
            let z: Vec<f64> = (0..nx).map(|i| (i as f64).sin()).collect();
            let mut y = vec![0.0; nx + nu];
            m.gemv_t_add(&z, &mut y);
            let want = ba.transpose() * nalgebra::DVector::from_column_slice(&z);
            assert!(y
                .iter()
                .zip(want.iter())
                .all(|(a, b)| (a - b).abs() < 1e-12));
        }
    }

    /// Chains of unit columns (an identity block, as the integrator chains of the tray's
    /// q and Lambda give), one of them running from the last column of B into A so that
    /// the stage-0 product (B columns only) cuts it, and a run of dense columns: the
    /// slice scatters match the dense product.
    #[test]
    fn unit_chains_match_dense() {
        let (nx, nu) = (7, 3);
        let mut seed = 11;
        let mut b = DMatrix::from_fn(nx, nu, |_, _| lcg(&mut seed));
        b.column_mut(1).fill(0.0);
        b[(1, 1)] = 1.0; // B column 1 -> row 1 ...
        b.column_mut(2).fill(0.0);
        b[(2, 2)] = 1.0; // ... column 2 -> row 2 ...
        let mut a = DMatrix::zeros(nx, nx);
        a[(3, 0)] = 1.0; // ... A column 0 -> row 3: one chain across B and A
        a[(4, 1)] = 1.0;
        for i in 0..nx {
            a[(i, 2)] = lcg(&mut seed); // dense, breaks the chain
            a[(i, 3)] = lcg(&mut seed); // dense, a run with column 2
        }
        a[(5, 4)] = 1.0; // chain 5, 6
        a[(6, 5)] = 1.0;
        a[(0, 6)] = 1.0; // a unit column on its own
        let mut m = StageDynamics::new(nx, nx + nu);
        m.fill_from(&b, &a);
        assert_eq!(m.unit_run_end, vec![4, 4, 4, 4, 6, 6, 7]);
        quadratic_matches_dense(&m, &b, &a, &mut seed);
    }

    /// A tray-like dense block: torque-like rows with one `dt` entry per column, a dense
    /// band of velocity-like rows, one dense column that lives mostly outside the band,
    /// and a row inside the band that is empty: the band product plus the entries
    /// outside it match the dense product, for both operand widths.
    #[test]
    fn band_and_outside_entries_match_dense() {
        let (nx, nu) = (9, 3);
        let mut seed = 21;
        let mut b = DMatrix::zeros(nx, nu);
        let mut a = DMatrix::zeros(nx, nx);
        for j in 0..nu {
            b[(j, j)] = 0.008; // a dt on its own row
            for i in 4..nx {
                b[(i, j)] = lcg(&mut seed); // the band
            }
        }
        for j in 0..3 {
            for i in 4..nx {
                a[(i, j)] = lcg(&mut seed);
            }
        }
        b[(6, 1)] = 0.0; // a hole in the band
        for j in 0..nu {
            b[(7, j)] = 0.0;
        }
        for j in 0..3 {
            a[(7, j)] = 0.0; // row 7 empty in every dense column but the next
        }
        a[(3, 3)] = 0.5; // outside the band ...
        a[(5, 3)] = -0.7; // ... and inside it
        a[(8, 4)] = 1.0; // a unit column
        let mut m = StageDynamics::new(nx, nx + nu);
        m.fill_from(&b, &a);
        assert_eq!(m.nd(), nu + 4);
        assert_eq!(m.band, (4, nx));
        // The 3 dt entries and the 0.5.
        assert_eq!(m.outside.len(), 4);
        quadratic_matches_dense(&m, &b, &a, &mut seed);
    }

    /// `add_quadratic_lower` of `m` (classified from `[b a]`) and of a structure copied from
    /// it, both kernel variants, the stage-0 width (B's columns) and the full one, against
    /// the dense `[B A]' P [B A]` for a random SPD `P`.
    fn quadratic_matches_dense(
        m: &StageDynamics,
        b: &DMatrix<f64>,
        a: &DMatrix<f64>,
        seed: &mut u64,
    ) {
        let (nx, nu) = (a.nrows(), b.ncols());
        let nv = nx + nu;
        let ba = DMatrix::from_fn(
            nx,
            nv,
            |i, j| if j < nu { b[(i, j)] } else { a[(i, j - nu)] },
        );
        let g = DMatrix::from_fn(nx, nx, |_, _| lcg(seed));
        let p = &g * g.transpose();
        let want = ba.transpose() * &p * &ba;
        let mut copy = StageDynamics::new(nx, nv);
        copy.copy_structure_from(m);
        assert_eq!((copy.band, &copy.outside), (m.band, &m.outside));
        let mut fresh = m.clone();
        for isa in [Isa::BASE, dense::isa()] {
            for dyn_ in [&mut fresh, &mut copy] {
                dyn_.isa = isa;
                for cols in [nu, nv] {
                    let mut h = vec![0.0; nv * nv];
                    let mut w = vec![0.0; nx * nv];
                    let mut hdd = vec![0.0; nv * nv];
                    dyn_.add_quadratic_lower(p.as_slice(), &mut w, &mut hdd, &mut h, nv, cols);
                    for j in 0..cols {
                        for i in j..cols {
                            let got = h[j * nv + i];
                            assert!(
                                (got - want[(i, j)]).abs() < 1e-12,
                                "{isa:?} cols {cols} ({i},{j}): {got} vs {}",
                                want[(i, j)]
                            );
                        }
                    }
                }
            }
        }
    }
}

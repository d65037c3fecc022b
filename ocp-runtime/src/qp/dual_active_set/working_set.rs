//! The working set of the dual active-set method and the `L D L'` factor of its dual
//! Hessian block `M_WW + Delta`.
//!
//! Entry `j` of the working set is a constraint row held at one of its sides `sigma_j`
//! (+1: upper, -1: lower) with the scaled row `mt_j = sigma_j L^{-1} a_j` (`H = L L'`),
//! so that `M_ij = mt_i' mt_j`. `Delta_jj = 1 / w_j` for a soft row whose slack is
//! positive (its L2 penalty `w_j` regularises the dual), zero otherwise. Rows are kept in
//! the order they entered; removing or re-weighting entry `p` refactors rows `p..` only
//! (`O(|W|^3)` at worst, `|W|` is a few tens here). Capacity is fixed at construction.

// Index loops mirror the factorisation's notation.
#![allow(clippy::needless_range_loop)]

/// A pivot of the refactorisation at most this fraction of its diagonal entry counts as
/// zero (the row depends on the rows before it).
use crate::linalg::dense::{self, Isa};

const REFACTOR_PIVOT_REL: f64 = 1e-14;

/// How the multiplier of a working-set entry is bounded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Mode {
    /// An equality row: the multiplier is free.
    Equality,
    /// A hard inequality held at its bound: `lambda >= 0`.
    Hard,
    /// A soft row held at its bound (slack zero): `0 <= lambda <= rho`.
    Tight {
        /// L1 penalty of the held side.
        rho: f64,
        /// L2 penalty of the held side.
        w: f64,
    },
    /// A soft row violated by a positive slack `(lambda - rho) / w`: `lambda >= rho`,
    /// `Delta = 1 / w` (only with `w > 0`).
    Violated {
        /// L1 penalty of the held side.
        rho: f64,
        /// L2 penalty of the held side (positive).
        w: f64,
    },
}

impl Mode {
    /// Range of the multiplier.
    pub(crate) fn range(self) -> (f64, f64) {
        match self {
            Mode::Equality => (f64::NEG_INFINITY, f64::INFINITY),
            Mode::Hard => (0.0, f64::INFINITY),
            Mode::Tight { rho, .. } => (0.0, rho),
            Mode::Violated { rho, .. } => (rho, f64::INFINITY),
        }
    }

    /// `Delta_jj` and the matching right-hand-side shift `rho / w`.
    pub(crate) fn regularisation(self) -> (f64, f64) {
        match self {
            Mode::Violated { rho, w } => (1.0 / w, rho / w),
            _ => (0.0, 0.0),
        }
    }
}

/// The working set with its factor.
#[derive(Debug, Clone)]
pub(crate) struct WorkingSet {
    /// Dense size `n` of the scaled rows.
    n: usize,
    cap: usize,
    /// Number of entries.
    pub(crate) len: usize,
    /// Per entry: row index (into the solver's row table), side, mode, multiplier.
    pub(crate) row: Vec<usize>,
    pub(crate) sigma: Vec<f64>,
    pub(crate) mode: Vec<Mode>,
    pub(crate) lambda: Vec<f64>,
    /// Right-hand side of the subproblem per entry (set by the caller).
    pub(crate) rhs: Vec<f64>,
    /// Scaled rows `mt_j` (n each, entry-major).
    pub(crate) mt: Vec<f64>,
    /// `M_WW + Delta` (cap x cap, row-major, full) and its unit lower factor `L`
    /// (row-major, strictly lower part) and diagonal `D`.
    m: Vec<f64>,
    lf: Vec<f64>,
    d: Vec<f64>,
    /// `M_Wr` of the latest candidate (its dot products with the entries), for [`Self::push`].
    mwr: Vec<f64>,
    /// The kernels' instruction set.
    isa: Isa,
    /// Scratch of the solves.
    y: Vec<f64>,
}

impl WorkingSet {
    pub(crate) fn new(n: usize, cap: usize) -> Self {
        Self {
            n,
            cap,
            len: 0,
            row: Vec::with_capacity(cap),
            sigma: Vec::with_capacity(cap),
            mode: Vec::with_capacity(cap),
            lambda: Vec::with_capacity(cap),
            rhs: Vec::with_capacity(cap),
            mt: vec![0.0; cap * n],
            m: vec![0.0; cap * cap],
            lf: vec![0.0; cap * cap],
            d: vec![0.0; cap],
            mwr: vec![0.0; cap],
            isa: dense::isa(),
            y: vec![0.0; cap],
        }
    }

    pub(crate) fn clear(&mut self) {
        self.len = 0;
        self.row.clear();
        self.sigma.clear();
        self.mode.clear();
        self.lambda.clear();
        self.rhs.clear();
    }

    /// Number of entries without regularisation (at most `n` can be independent).
    pub(crate) fn unregularised(&self) -> usize {
        self.mode
            .iter()
            .filter(|m| m.regularisation().0 == 0.0)
            .count()
    }

    pub(crate) fn is_full(&self) -> bool {
        self.len == self.cap
    }

    /// Scaled row of entry `j`.
    pub(crate) fn mt_of(&self, j: usize) -> &[f64] {
        &self.mt[j * self.n..(j + 1) * self.n]
    }

    /// Pivot of a candidate entry with scaled row `mt` and regularisation `delta` against
    /// the current factor, without adding it: `M_rr + delta - y' D^-1 y`. Leaves the
    /// candidate's column of `M` in `self.y`'s solve form for [`Self::push`] and the
    /// singular direction.
    pub(crate) fn candidate_pivot(&mut self, mt: &[f64], delta: f64) -> (f64, f64) {
        let (len, n) = (self.len, self.n);
        let isa = self.isa;
        let mrr = dense::dot(isa, mt, mt) + delta;
        for j in 0..len {
            let v = dense::dot(isa, &self.mt[j * n..(j + 1) * n], mt);
            self.mwr[j] = v;
            self.y[j] = v;
        }
        // Forward solve L y = M_Wr.
        for i in 0..len {
            let li = &self.lf[i * self.cap..i * self.cap + i];
            let mut s = self.y[i];
            for t in 0..i {
                s -= li[t] * self.y[t];
            }
            self.y[i] = s;
        }
        let mut piv = mrr;
        for i in 0..len {
            piv -= self.y[i] * self.y[i] / self.d[i];
        }
        (piv, mrr)
    }

    /// Direction of the singular case: `p_W = -(M_WW + Delta)^-1 M_Wr` for the candidate
    /// of the last [`Self::candidate_pivot`] call, written to `p` (len entries).
    pub(crate) fn singular_direction(&self, p: &mut [f64]) {
        let len = self.len;
        for i in 0..len {
            p[i] = -self.y[i] / self.d[i];
        }
        for i in (0..len).rev() {
            let mut s = p[i];
            for t in i + 1..len {
                s -= self.lf[t * self.cap + i] * p[t];
            }
            p[i] = s;
        }
    }

    /// Appends an entry (after [`Self::candidate_pivot`] with the same `mt` and `delta`,
    /// whose pivot is positive).
    pub(crate) fn push(
        &mut self,
        row: usize,
        sigma: f64,
        mode: Mode,
        lambda: f64,
        mt: &[f64],
        (piv, mrr): (f64, f64),
    ) {
        let (j, n, cap) = (self.len, self.n, self.cap);
        debug_assert!(j < cap);
        self.mt[j * n..(j + 1) * n].copy_from_slice(mt);
        for i in 0..j {
            // M_Wr of the candidate, from `candidate_pivot` (called with this `mt`).
            let v = self.mwr[i];
            self.m[i * cap + j] = v;
            self.m[j * cap + i] = v;
            self.lf[j * cap + i] = self.y[i] / self.d[i];
        }
        self.m[j * cap + j] = mrr;
        self.d[j] = piv;
        self.row.push(row);
        self.sigma.push(sigma);
        self.mode.push(mode);
        self.lambda.push(lambda);
        self.rhs.push(0.0);
        self.len += 1;
    }

    /// Removes entry `p` and refactors the entries after it.
    pub(crate) fn remove(&mut self, p: usize) -> Result<(), usize> {
        let (len, n, cap) = (self.len, self.n, self.cap);
        self.row.remove(p);
        self.sigma.remove(p);
        self.mode.remove(p);
        self.lambda.remove(p);
        self.rhs.remove(p);
        self.mt.copy_within((p + 1) * n..len * n, p * n);
        // Shift rows and columns of M.
        for i in p..len - 1 {
            self.m
                .copy_within((i + 1) * cap..(i + 1) * cap + len, i * cap);
        }
        for i in 0..len - 1 {
            self.m
                .copy_within(i * cap + p + 1..i * cap + len, i * cap + p);
        }
        for i in p..len - 1 {
            self.lf
                .copy_within((i + 1) * cap..(i + 1) * cap + p, i * cap);
        }
        self.len -= 1;
        self.refactor_from(p)
    }

    /// Sets the mode of entry `p` (its `Delta` may change) and refactors from `p`.
    pub(crate) fn set_mode(&mut self, p: usize, mode: Mode) -> Result<(), usize> {
        let (old, _) = self.mode[p].regularisation();
        let (new, _) = mode.regularisation();
        self.m[p * self.cap + p] += new - old;
        self.mode[p] = mode;
        self.refactor_from(p)
    }

    /// Recomputes rows `p..len` of `L` and `D` (their columns before `p` do not change
    /// when entry `p` is removed or re-weighted); fails with the entry whose pivot is not
    /// positive.
    fn refactor_from(&mut self, p: usize) -> Result<(), usize> {
        let cap = self.cap;
        for i in p..self.len {
            for j in p..i {
                let mut s = self.m[i * cap + j];
                for t in 0..j {
                    s -= self.lf[i * cap + t] * self.d[t] * self.lf[j * cap + t];
                }
                self.lf[i * cap + j] = s / self.d[j];
            }
            let mut s = self.m[i * cap + i];
            for t in 0..i {
                let l = self.lf[i * cap + t];
                s -= l * l * self.d[t];
            }
            if s.is_nan() || s <= REFACTOR_PIVOT_REL * self.m[i * cap + i].abs().max(1e-300) {
                return Err(i);
            }
            self.d[i] = s;
        }
        Ok(())
    }

    /// Solves `(M_WW + Delta) out = rhs`.
    pub(crate) fn solve(&self, out: &mut [f64]) {
        let (len, cap) = (self.len, self.cap);
        for i in 0..len {
            let mut s = self.rhs[i];
            for t in 0..i {
                s -= self.lf[i * cap + t] * out[t];
            }
            out[i] = s;
        }
        for i in 0..len {
            out[i] /= self.d[i];
        }
        for i in (0..len).rev() {
            let mut s = out[i];
            for t in i + 1..len {
                s -= self.lf[t * cap + i] * out[t];
            }
            out[i] = s;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Adding, removing and re-weighting entries keeps `(M + Delta) lambda = rhs` solved
    /// exactly, against a dense solve.
    #[test]
    fn factor_updates_match_a_dense_solve() {
        let n = 6;
        let mut s = 9u64;
        let mut rnd = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let rows: Vec<Vec<f64>> = (0..5).map(|_| (0..n).map(|_| rnd()).collect()).collect();
        let mut ws = WorkingSet::new(n, 5);
        for (r, mt) in rows.iter().enumerate() {
            let (piv, mrr) = ws.candidate_pivot(mt, 0.0);
            assert!(piv > 0.0);
            ws.push(r, 1.0, Mode::Hard, 0.0, mt, (piv, mrr));
        }
        ws.set_mode(1, Mode::Violated { rho: 1.0, w: 4.0 }).unwrap();
        ws.remove(2).unwrap();
        let rhs: Vec<f64> = (0..4).map(|_| rnd()).collect();
        ws.rhs.copy_from_slice(&rhs);
        let mut out = vec![0.0; 4];
        ws.solve(&mut out);
        let idx = [0usize, 1, 3, 4];
        for a in 0..4 {
            let mut r = -rhs[a];
            for b in 0..4 {
                r += dense::dot(Isa::BASE, &rows[idx[a]], &rows[idx[b]]) * out[b];
            }
            if a == 1 {
                r += out[1] / 4.0;
            }
            assert!(r.abs() < 1e-12, "row {a}: {r}");
        }
        assert_eq!(ws.row, vec![0, 1, 3, 4]);
    }
}

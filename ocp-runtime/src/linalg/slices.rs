//! Whole-slice predicates for the solve path: finiteness and bitwise equality, each one
//! branch-free pass that the compiler vectorises, no allocation.

/// Whether every entry of `s` is finite (no NaN, no infinity).
///
/// `e * 0` is +-0.0 for finite `e` and NaN otherwise: eight independent partial sums of
/// it (they vectorise; one sum would be a serial chain) are all zero exactly when every
/// entry is finite. Branch-free within the slice, no allocation.
pub(crate) fn all_finite(s: &[f64]) -> bool {
    let chunks = s.chunks_exact(8);
    let tail = chunks.remainder().iter().fold(0.0, |a, &e| a + e * 0.0);
    let mut acc = [tail; 8];
    for c in chunks {
        for l in 0..8 {
            acc[l] += c[l] * 0.0;
        }
    }
    acc.iter().all(|&a| a == 0.0)
}

/// Whether `a` and `b` hold the same bits (so `-0.0` differs from `0.0`): one
/// branch-free integer fold over both (it vectorises; the equal case, the one that
/// matters, reads everything anyway).
pub(crate) fn bitwise_equal(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .fold(0u64, |acc, (x, y)| acc | (x.to_bits() ^ y.to_bits()))
            == 0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_finite_finds_any_bad_entry() {
        for len in 0..20 {
            let v: Vec<f64> = (0..len).map(|i| -(i as f64) * 1e300).collect();
            assert!(all_finite(&v), "len {len}");
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                for i in 0..len {
                    let mut w = v.clone();
                    w[i] = bad;
                    assert!(!all_finite(&w), "len {len}, entry {i} = {bad}");
                }
            }
        }
    }

    #[test]
    fn bitwise_equal_compares_bits() {
        let a: Vec<f64> = (0..19).map(|i| i as f64 * 0.25).collect();
        assert!(bitwise_equal(&a, &a.clone()));
        assert!(!bitwise_equal(&a, &a[..18]));
        for i in [0, 7, 8, 15, 16, 18] {
            let mut b = a.clone();
            b[i] += 1e-300;
            assert_eq!(bitwise_equal(&a, &b), b[i] == a[i], "entry {i}");
            b[i] = a[i];
            b[i] = if a[i] == 0.0 {
                -0.0
            } else {
                a[i] * (1.0 + f64::EPSILON)
            };
            assert!(!bitwise_equal(&a, &b), "entry {i}");
        }
        assert!(bitwise_equal(&[], &[]));
    }
}

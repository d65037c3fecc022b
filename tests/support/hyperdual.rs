//! Exact second derivatives by hyper-dual numbers, to check generated Hessians against.

use num_dual::{DualNum, HyperDual64};

/// The Hessian of a scalar function of `M` variables by hyper-dual numbers: entry `(j, k)`
/// is the `eps1 eps2` part of `f(z + eps1 e_j + eps2 e_k)`.
pub fn hyperdual_hessian<const M: usize>(
    f: impl Fn(&[HyperDual64; M]) -> HyperDual64,
    z: &[f64; M],
) -> [[f64; M]; M] {
    let mut h = [[0.0; M]; M];
    for j in 0..M {
        for k in 0..M {
            let zz: [HyperDual64; M] = std::array::from_fn(|i| {
                let e1 = if i == j { 1.0 } else { 0.0 };
                let e2 = if i == k { 1.0 } else { 0.0 };
                HyperDual64::new(z[i], e1, e2, 0.0)
            });
            h[j][k] = f(&zz).eps1eps2;
        }
    }
    h
}

pub fn weighted<T: DualNum<Primitive = f64> + Copy, const R: usize>(
    out: [T; R],
    w: &[f64; R],
) -> T {
    out.iter()
        .zip(w)
        .fold(T::from(0.0), |acc, (&o, &wi)| acc + o * wi)
}

pub fn assert_close<const M: usize>(what: &str, got: &[[f64; M]; M], want: &[[f64; M]; M]) {
    for j in 0..M {
        for k in 0..M {
            let (a, b) = (got[j][k], want[j][k]);
            assert!(
                (a - b).abs() <= 1e-10 * (1.0 + b.abs()),
                "{what} ({j}, {k}): generated {a}, hyper-dual {b}"
            );
        }
    }
}

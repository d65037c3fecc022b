//! Projection of a symmetric matrix onto the matrices with eigenvalues `>= min`: the
//! convexification of an exact-Hessian block (acados's `PROJECT` regularisation).
//!
//! Eigenvalues by cyclic Jacobi rotations (Golub and Van Loan, Matrix Computations, 8.5):
//! each sweep annihilates every off-diagonal pair once; convergence is quadratic, and a
//! handful of sweeps bring the off-diagonal norm below rounding for the sizes of a stage
//! block (tens). Backward stable, allocation-free, `O(n^3)` per sweep.

/// Workspace of [`project_min_eigenvalue`] for matrices up to `n x n`.
#[derive(Debug, Clone)]
pub(crate) struct EigenWorkspace {
    a: Vec<f64>,
    v: Vec<f64>,
}

impl EigenWorkspace {
    pub(crate) fn new(n: usize) -> Self {
        Self {
            a: vec![0.0; n * n],
            v: vec![0.0; n * n],
        }
    }
}

/// Most sweeps; far more than the 6-10 a symmetric matrix of this size needs.
const MAX_SWEEPS: usize = 60;

/// Replaces the symmetric `n x n` matrix `h` (either storage order: it is symmetric) by
/// `V max(D, min) V'` where `h = V D V'`, so its eigenvalues are at least `min`. A matrix
/// whose eigenvalues all are at least `min` is left bit for bit as it was. Returns the
/// smallest eigenvalue found. `h` is symmetrised first (`(h + h') / 2`).
pub(crate) fn project_min_eigenvalue(
    h: &mut [f64],
    n: usize,
    min: f64,
    ws: &mut EigenWorkspace,
) -> f64 {
    if n == 0 {
        return f64::INFINITY;
    }
    let (a, v) = (&mut ws.a[..n * n], &mut ws.v[..n * n]);
    for i in 0..n {
        for j in 0..n {
            a[i * n + j] = 0.5 * (h[i * n + j] + h[j * n + i]);
        }
    }
    v.fill(0.0);
    for i in 0..n {
        v[i * n + i] = 1.0;
    }
    let scale: f64 = a.iter().map(|x| x * x).sum::<f64>();
    for _ in 0..MAX_SWEEPS {
        let mut off = 0.0;
        for p in 0..n {
            for q in p + 1..n {
                off += a[p * n + q] * a[p * n + q];
            }
        }
        if off <= 1e-30 * scale || off == 0.0 {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                let apq = a[p * n + q];
                if apq == 0.0 {
                    continue;
                }
                let theta = (a[q * n + q] - a[p * n + p]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                // A <- J' A J with the rotation J in the (p, q) plane.
                for k in 0..n {
                    let (akp, akq) = (a[k * n + p], a[k * n + q]);
                    a[k * n + p] = c * akp - s * akq;
                    a[k * n + q] = s * akp + c * akq;
                }
                for k in 0..n {
                    let (apk, aqk) = (a[p * n + k], a[q * n + k]);
                    a[p * n + k] = c * apk - s * aqk;
                    a[q * n + k] = s * apk + c * aqk;
                }
                for k in 0..n {
                    let (vkp, vkq) = (v[k * n + p], v[k * n + q]);
                    v[k * n + p] = c * vkp - s * vkq;
                    v[k * n + q] = s * vkp + c * vkq;
                }
            }
        }
    }
    let lowest = (0..n).map(|i| a[i * n + i]).fold(f64::INFINITY, f64::min);
    if lowest >= min {
        return lowest;
    }
    // h = V max(D, min) V'.
    for i in 0..n {
        for j in 0..=i {
            let mut s = 0.0;
            for k in 0..n {
                s += v[i * n + k] * a[k * n + k].max(min) * v[j * n + k];
            }
            h[i * n + j] = s;
            h[j * n + i] = s;
        }
    }
    lowest
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mul(a: &[f64], b: &[f64], n: usize) -> Vec<f64> {
        let mut c = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                c[i * n + j] = (0..n).map(|k| a[i * n + k] * b[k * n + j]).sum();
            }
        }
        c
    }

    #[test]
    fn definite_matrices_are_left_alone() {
        let h = [4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0];
        let mut g = h;
        let mut ws = EigenWorkspace::new(3);
        let low = project_min_eigenvalue(&mut g, 3, 1e-6, &mut ws);
        assert_eq!(g, h);
        assert!(low > 1.0);
    }

    #[test]
    fn indefinite_matrices_get_their_negative_eigenvalues_raised() {
        // Q diag(3, -2, 0.5, -1e-3) Q' with a rotation Q.
        let n = 4;
        let (c, s) = (0.6_f64, 0.8_f64);
        let q = [
            c, -s, 0.0, 0.0, s, c, 0.0, 0.0, 0.0, 0.0, c, s, 0.0, 0.0, -s, c,
        ];
        let d = [3.0, -2.0, 0.5, -1e-3];
        let mut qd = q;
        for i in 0..n {
            for j in 0..n {
                qd[i * n + j] *= d[j];
            }
        }
        let qt: Vec<f64> = (0..n * n).map(|k| q[(k % n) * n + k / n]).collect();
        let mut h = mul(&qd, &qt, n);
        let mut ws = EigenWorkspace::new(n);
        let low = project_min_eigenvalue(&mut h, n, 0.1, &mut ws);
        assert!((low + 2.0).abs() < 1e-12);
        let dp = [3.0, 0.1, 0.5, 0.1];
        let mut qdp = q;
        for i in 0..n {
            for j in 0..n {
                qdp[i * n + j] *= dp[j];
            }
        }
        let want = mul(&qdp, &qt, n);
        for (a, b) in h.iter().zip(&want) {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
    }
}

//! The 58-state arm model of the toolkit's examples, declared in a downstream crate built
//! with the default dev profile (full debug info): large generated bodies must not break a
//! user's build.

include!("../../../src/models/arm14.rs");

/// The model's sizes, so that the generated items are used.
pub fn sizes() -> (usize, usize, usize) {
    (arm58::NX, arm58::NU, arm58::NP)
}

#[cfg(test)]
mod tests {
    use super::arm58;
    use ocp_runtime::OcpModel;

    /// The dense dynamics Jacobians against central differences of the value, and the
    /// non-zeros-only evaluation against the dense one, at a generic point: run with the
    /// default flags and with `-C target-cpu=native`, where products fuse into FMAs.
    #[test]
    fn dense_and_nonzero_jacobians_agree_with_differences() {
        type M = arm58::Model;
        let m = arm58::Model;
        let (nx, nu) = (M::NX, M::NU);
        let x: Vec<f64> = (0..nx).map(|i| ((i as f64) * 0.37 + 0.1).sin()).collect();
        let u: Vec<f64> = (0..nu).map(|i| ((i as f64) * 0.71 + 0.2).cos()).collect();
        let p: Vec<f64> = (0..M::NP)
            .map(|i| ((i as f64) * 0.13).sin() * 0.5)
            .collect();
        let (mut f, mut jx, mut ju) = (vec![0.0; nx], vec![9.0; nx * nx], vec![9.0; nx * nu]);
        m.dynamics_jacobian(&x, &u, &p, &mut f, &mut jx, &mut ju);
        let (mut f2, mut jx2, mut ju2) = (vec![0.0; nx], vec![0.0; nx * nx], vec![0.0; nx * nu]);
        m.dynamics_jacobian_nonzeros(&x, &u, &p, &mut f2, &mut jx2, &mut ju2);
        assert_eq!(f, f2);
        for &(r, c) in M::DYNAMICS_JAC_X.nonzeros {
            assert_eq!(
                jx[r * nx + c].to_bits(),
                jx2[r * nx + c].to_bits(),
                "f_x ({r}, {c})"
            );
        }
        let h = 1e-6;
        let mut worst: f64 = 0.0;
        let fd = |z: &mut Vec<f64>, j: usize, is_x: bool| -> Vec<f64> {
            let (mut fp, mut fm) = (vec![0.0; nx], vec![0.0; nx]);
            z[j] += h;
            if is_x {
                m.dynamics(z, &u, &p, &mut fp);
            } else {
                m.dynamics(&x, z, &p, &mut fp);
            }
            z[j] -= 2.0 * h;
            if is_x {
                m.dynamics(z, &u, &p, &mut fm);
            } else {
                m.dynamics(&x, z, &p, &mut fm);
            }
            z[j] += h;
            fp.iter()
                .zip(&fm)
                .map(|(a, b)| (a - b) / (2.0 * h))
                .collect()
        };
        let mut xz = x.clone();
        for j in 0..nx {
            let d = fd(&mut xz, j, true);
            for i in 0..nx {
                worst = worst.max((jx[i * nx + j] - d[i]).abs() / (1.0 + d[i].abs()));
            }
        }
        let mut uz = u.clone();
        for j in 0..nu {
            let d = fd(&mut uz, j, false);
            for i in 0..nx {
                worst = worst.max((ju[i * nu + j] - d[i]).abs() / (1.0 + d[i].abs()));
            }
        }
        assert!(
            worst < 1e-6,
            "dense Jacobian vs central differences: {worst:e}"
        );
    }
}

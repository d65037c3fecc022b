//! Generated Jacobians of every example model against central finite differences (through
//! the public checker) and against forward-mode dual numbers (num-dual), at many seeded
//! random points; generated values against the user's plain-`f64` functions.

use num_dual::{Dual64, DualNum};
use ocp_runtime::check::{check_model, compare};
use ocp_runtime::OcpModel;
use ocp_toolkit::models::{arm21, arm37, cartpole, pendulum, unicycle};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const POINTS: usize = 40;

fn uniform<const N: usize>(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> [f64; N] {
    std::array::from_fn(|_| rng.random_range(lo..hi))
}

/// `d f / d z` by forward-mode dual numbers, one direction per column, row-major.
fn dual_jacobian<const N: usize, const M: usize>(
    f: impl Fn(&[Dual64; N]) -> [Dual64; M],
    z: &[f64; N],
) -> [[f64; N]; M] {
    let mut jac = [[0.0; N]; M];
    for j in 0..N {
        let zd: [Dual64; N] =
            std::array::from_fn(|k| Dual64::new(z[k], if k == j { 1.0 } else { 0.0 }));
        for (row, v) in jac.iter_mut().zip(f(&zd)) {
            row[j] = v.eps;
        }
    }
    jac
}

/// Splits `[x, u]` columns of a combined Jacobian and compares with the generated pair.
fn assert_matches_dual<const NX: usize, const NU: usize, const N: usize, const M: usize>(
    name: &str,
    dual: &[[f64; N]; M],
    jac_x: &[[f64; NX]; M],
    jac_u: &[[f64; NU]; M],
) {
    let dx: Vec<f64> = dual.iter().flat_map(|r| r[..NX].to_vec()).collect();
    let du: Vec<f64> = dual.iter().flat_map(|r| r[NX..].to_vec()).collect();
    let rx = compare(jac_x.as_flattened(), &dx, M, NX, None);
    let ru = compare(jac_u.as_flattened(), &du, M, NU, None);
    assert!(
        rx.max_mixed_error < 1e-12,
        "{name} d/dx vs dual numbers: {rx}"
    );
    assert!(
        ru.max_mixed_error < 1e-12,
        "{name} d/du vs dual numbers: {ru}"
    );
}

fn concat<const A: usize, const B: usize, const N: usize>(a: &[f64; A], b: &[f64; B]) -> [f64; N] {
    assert_eq!(A + B, N);
    std::array::from_fn(|k| if k < A { a[k] } else { b[k - A] })
}

fn assert_close(name: &str, a: &[f64], b: &[f64]) {
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            (x - y).abs() <= 1e-12 * (1.0 + y.abs()),
            "{name}[{i}]: {x} vs {y}"
        );
    }
}

#[test]
fn cartpole_jacobians() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for _ in 0..POINTS {
        let x: [f64; 4] = uniform(&mut rng, -3.0, 3.0);
        let u: [f64; 1] = uniform(&mut rng, -10.0, 10.0);
        let p = [
            rng.random_range(0.5..2.0),
            rng.random_range(0.05..0.5),
            rng.random_range(0.2..1.0),
            9.81,
        ];
        let report = check_model(&cartpole::Model, &x, &u, &p).unwrap();
        assert!(
            report.within(1e-6),
            "cartpole at x = {x:?}, u = {u:?}:\n{report}"
        );

        let (f, jx, ju) = cartpole::dynamics_jacobian(&x, &u, &p);
        let plain = cartpole::dynamics(
            &cartpole::State::from_array(&x),
            &cartpole::Input::from_array(&u),
            &cartpole::Params::from_array(&p),
        );
        assert_close("cartpole f", &f, &plain.to_array());
        let dual = dual_jacobian(
            |z: &[Dual64; 5]| {
                let (th, v, om, force) = (z[1], z[2], z[3], z[4]);
                let _ = v;
                let (mc, mp, l, g) = (p[0], p[1], p[2], p[3]);
                let (s, c) = (th.sin(), th.cos());
                let den = s * s * mp + mc;
                [
                    z[2],
                    z[3],
                    (force + s * mp * (om * om * l + c * g)) / den,
                    (-force * c - om * om * c * s * (mp * l) - s * ((mc + mp) * g)) / (den * l),
                ]
            },
            &concat::<4, 1, 5>(&x, &u),
        );
        assert_matches_dual::<4, 1, 5, 4>("cartpole", &dual, &jx, &ju);
    }
}

#[test]
fn pendulum_jacobians() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    for _ in 0..POINTS {
        let x: [f64; 2] = uniform(&mut rng, -4.0, 4.0);
        let u: [f64; 1] = uniform(&mut rng, -5.0, 5.0);
        let p = [
            rng.random_range(0.1..3.0),
            rng.random_range(0.2..2.0),
            9.81,
            rng.random_range(0.0..0.5),
        ];
        let report = check_model(&pendulum::Model, &x, &u, &p).unwrap();
        assert!(report.within(1e-6), "pendulum:\n{report}");

        let (y, jx, ju) = pendulum::stage_residual_jacobian(&x, &u, &p);
        let plain = pendulum::stage_residual(
            &pendulum::State::from_array(&x),
            &pendulum::Input::from_array(&u),
            &pendulum::Params::from_array(&p),
        );
        assert_close("pendulum y", &y, &plain);
        let dual = dual_jacobian(
            |z: &[Dual64; 3]| {
                let l = p[1];
                [z[0].sin() * l, -z[0].cos() * l - l, z[1] * 0.1, z[2]]
            },
            &concat::<2, 1, 3>(&x, &u),
        );
        assert_matches_dual::<2, 1, 3, 4>("pendulum stage residual", &dual, &jx, &ju);

        let (_, jx, ju) = pendulum::dynamics_jacobian(&x, &u, &p);
        let dual = dual_jacobian(
            |z: &[Dual64; 3]| {
                let (m, l, g, b) = (p[0], p[1], p[2], p[3]);
                [
                    z[1],
                    (z[2] - z[1] * b - z[0].sin() * (m * g * l)) / (m * l.powi(2)),
                ]
            },
            &concat::<2, 1, 3>(&x, &u),
        );
        assert_matches_dual::<2, 1, 3, 2>("pendulum dynamics", &dual, &jx, &ju);
    }
}

#[test]
fn unicycle_jacobians_without_params() {
    assert_eq!(unicycle::NP, 0);
    assert_eq!(<unicycle::Model as OcpModel>::NH, 3);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for _ in 0..POINTS {
        let x: [f64; 4] = uniform(&mut rng, -5.0, 5.0);
        let u: [f64; 2] = uniform(&mut rng, -2.0, 2.0);
        let report = check_model(&unicycle::Model, &x, &u, &[]).unwrap();
        assert!(report.within(1e-6), "unicycle:\n{report}");

        let (h, jx, ju) = unicycle::constraints_jacobian(&x, &u, &[]);
        let plain = unicycle::constraints(
            &unicycle::State::from_array(&x),
            &unicycle::Input::from_array(&u),
        );
        assert_close("unicycle h", &h, &plain);
        let dual = dual_jacobian(
            |z: &[Dual64; 6]| {
                let r2 = z[0] * z[0] + z[1] * z[1];
                [z[3] * z[5], r2.sqrt(), z[1].atan2(z[0])]
            },
            &concat::<4, 2, 6>(&x, &u),
        );
        assert_matches_dual::<4, 2, 6, 3>("unicycle constraints", &dual, &jx, &ju);
    }
}

fn arm_params37(rng: &mut ChaCha8Rng) -> arm37::Params {
    arm37::Params {
        m_inv: std::array::from_fn(|_| uniform(rng, -1.0, 1.0)),
        coriolis: std::array::from_fn(|_| uniform(rng, -1.0, 1.0)),
        gravity: uniform(rng, -20.0, 20.0),
        w_u: std::array::from_fn(|_| uniform(rng, -1.0, 1.0)),
        w_tau: std::array::from_fn(|_| uniform(rng, -1.0, 1.0)),
        w_0: uniform(rng, -5.0, 5.0),
        q_ref: uniform(rng, -2.0, 2.0),
    }
}

#[test]
#[allow(clippy::needless_range_loop)] // the reference is written with the model's indices
fn arm37_vector_matrix_model_with_loops_and_helpers() {
    assert_eq!(
        (arm37::NX, arm37::NU, arm37::NP),
        (37, 7, 49 + 49 + 7 + 112 + 112 + 16 + 7)
    );
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for _ in 0..8 {
        let prm = arm_params37(&mut rng);
        let p = prm.to_array();
        assert_eq!(arm37::Params::from_array(&p), prm);
        let x: [f64; 37] = uniform(&mut rng, -3.0, 3.0);
        let u: [f64; 7] = uniform(&mut rng, -10.0, 10.0);
        let report = check_model(&arm37::Model, &x, &u, &p).unwrap();
        assert!(report.within(1e-6), "arm37:\n{report}");

        let (f, jx, ju) = arm37::dynamics_jacobian(&x, &u, &p);
        let plain = arm37::dynamics(
            &arm37::State::from_array(&x),
            &arm37::Input::from_array(&u),
            &prm,
        );
        assert_close("arm37 f", &f, &plain.to_array());
        // The Jacobian blocks are the parameters: d qdd / d tau = M^-1,
        // d qdd / d qd = -M^-1 C, d Lambda' / d tau = W_tau, d Lambda' / d u = W_u.
        for i in 0..7 {
            for j in 0..7 {
                assert_close("dqdd/dtau", &[jx[14 + i][j]], &[prm.m_inv[i][j]]);
                let mc: f64 = (0..7).map(|k| prm.m_inv[i][k] * prm.coriolis[k][j]).sum();
                assert_close("dqdd/dqd", &[jx[14 + i][14 + j]], &[-mc]);
                assert_eq!(ju[i][j], if i == j { 1.0 } else { 0.0 });
            }
        }
        for i in 0..16 {
            for j in 0..7 {
                assert_eq!(jx[21 + i][j], prm.w_tau[i][j]);
                assert_eq!(ju[21 + i][j], prm.w_u[i][j]);
            }
        }
        let dual = dual_jacobian(
            |z: &[Dual64; 44]| {
                let (tau, qd, ud) = (&z[0..7], &z[14..21], &z[37..44]);
                let mut out = [Dual64::from_re(0.0); 37];
                for i in 0..7 {
                    out[i] = ud[i];
                    out[7 + i] = qd[i];
                    let mut acc = Dual64::from_re(0.0);
                    for k in 0..7 {
                        let mut cq = Dual64::from_re(0.0);
                        for j in 0..7 {
                            cq += qd[j] * prm.coriolis[k][j];
                        }
                        acc += (tau[k] - cq - prm.gravity[k]) * prm.m_inv[i][k];
                    }
                    out[14 + i] = acc;
                }
                for i in 0..16 {
                    let mut acc = Dual64::from_re(prm.w_0[i]);
                    for j in 0..7 {
                        acc += ud[j] * prm.w_u[i][j] + tau[j] * prm.w_tau[i][j];
                    }
                    out[21 + i] = acc;
                }
                out
            },
            &concat::<37, 7, 44>(&x, &u),
        );
        assert_matches_dual::<37, 7, 44, 37>("arm37 dynamics", &dual, &jx, &ju);
    }
}

#[test]
fn arm_sparsity_drops_structural_zeros() {
    // q' = qd only: rows 7..14 have exactly one non-zero each.
    for i in 7..14 {
        let row: Vec<_> = arm37::DYNAMICS_JAC_X
            .nonzeros
            .iter()
            .filter(|(r, _)| *r == i)
            .collect();
        assert_eq!(row, vec![&(i, i + 7)]);
    }
    // tau' = u: rows 0..7 of d f / d x are structurally zero, of d f / d u the identity.
    assert!(arm37::DYNAMICS_JAC_X.nonzeros.iter().all(|(r, _)| *r >= 7));
    assert_eq!(arm37::DYNAMICS_JAC_U.nnz(), 7 + 16 * 7);
    // qdd depends on tau and qd only; Lambda' on tau only.
    assert_eq!(arm37::DYNAMICS_JAC_X.nnz(), 7 + 7 * 14 + 16 * 7);
    assert_eq!(arm21::DYNAMICS_JAC_X.nnz(), 7 + 7 * 14);
    assert_eq!(arm37::CONSTRAINTS_JAC_X.nnz(), 16);
    assert_eq!(arm37::CONSTRAINTS_JAC_U.nnz(), 0);
}

#[test]
fn arm21_jacobians_match_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..8 {
        let p = arm21::Params {
            m_inv: std::array::from_fn(|_| uniform(&mut rng, -1.0, 1.0)),
            coriolis: std::array::from_fn(|_| uniform(&mut rng, -1.0, 1.0)),
            gravity: uniform(&mut rng, -20.0, 20.0),
            q_ref: uniform(&mut rng, -2.0, 2.0),
        }
        .to_array();
        let x: [f64; 21] = uniform(&mut rng, -3.0, 3.0);
        let u: [f64; 7] = uniform(&mut rng, -10.0, 10.0);
        let report = check_model(&arm21::Model, &x, &u, &p).unwrap();
        assert!(report.within(1e-6), "arm21:\n{report}");
        assert_eq!(<arm21::Model as OcpModel>::NH, 0);
    }
}

#[test]
fn trait_and_free_functions_agree() {
    let x = [0.3, -0.2, 1.1, 0.4];
    let u = [2.0];
    let p = [1.0, 0.3, 0.6, 9.81];
    let (f, jx, ju) = cartpole::dynamics_jacobian(&x, &u, &p);
    let (mut f2, mut jx2, mut ju2) = ([9.0; 4], [9.0; 16], [9.0; 4]);
    cartpole::Model.dynamics_jacobian(&x, &u, &p, &mut f2, &mut jx2, &mut ju2);
    assert_eq!(f, f2);
    assert_eq!(jx.as_flattened(), &jx2[..]);
    assert_eq!(ju.as_flattened(), &ju2[..]);
    let mut f3 = [0.0; 4];
    cartpole::Model.dynamics(&x, &u, &p, &mut f3);
    assert_eq!(f, f3);
    let (yn, jn) = cartpole::terminal_residual_jacobian(&x, &p);
    assert_eq!(yn, x);
    for (i, row) in jn.iter().enumerate() {
        for (j, &v) in row.iter().enumerate() {
            assert_eq!(v, if i == j { 1.0 } else { 0.0 });
        }
    }
}

//! Properties of the rigid-body algorithms at random states, on the shipped iiwa 14 + tray and
//! on a mixed continuous/prismatic/revolute test arm (checks that need no reference library).

use std::path::PathBuf;

use nalgebra::{Isometry3, SMatrix, SVector, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tray_transport::robot::{iiwa14_tray, Chain, FrameId};

const CASES: usize = 40;

fn rpr_arm() -> Chain<3> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/rpr_arm.urdf");
    Chain::from_urdf_file(path, "world", "tip").unwrap()
}

/// Random state inside the position limits (continuous joints in [-pi, pi]).
fn random_state<const N: usize>(
    chain: &Chain<N>,
    rng: &mut ChaCha8Rng,
) -> (SVector<f64, N>, SVector<f64, N>, SVector<f64, N>) {
    let (lo, hi) = (chain.position_lower_limits(), chain.position_upper_limits());
    let q = SVector::from_fn(|i, _| {
        let (l, h) = (
            lo[i].max(-std::f64::consts::PI),
            hi[i].min(std::f64::consts::PI),
        );
        rng.random_range(l..h)
    });
    let qd = SVector::from_fn(|_, _| rng.random_range(-2.0..2.0));
    let qdd = SVector::from_fn(|_, _| rng.random_range(-5.0..5.0));
    (q, qd, qdd)
}

fn max_abs<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> f64 {
    m.iter().fold(0.0, |a, v| a.max(v.abs()))
}

fn check_dynamics<const N: usize>(chain: &Chain<N>, seed: u64) {
    let mut ws = chain.workspace();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let h = 1e-6;
    for case in 0..CASES {
        let (q, qd, qdd) = random_state(chain, &mut rng);
        let m = chain.mass_matrix(&mut ws, &q);
        assert_eq!(m, m.transpose(), "case {case}: M not symmetric");
        let eig = nalgebra::DMatrix::from_column_slice(N, N, m.as_slice())
            .symmetric_eigenvalues()
            .min();
        assert!(
            eig > 1e-6,
            "case {case}: M not positive definite, min eigenvalue {eig}"
        );
        assert!(m.cholesky().is_some(), "case {case}");

        // M-dot by central differences along q-dot; M-dot - 2 C must be skew-symmetric.
        let m_dot = (chain.mass_matrix(&mut ws, &(q + qd * h))
            - chain.mass_matrix(&mut ws, &(q - qd * h)))
            / (2.0 * h);
        let c = chain.coriolis_matrix(&mut ws, &q, &qd);
        let s = m_dot - 2.0 * c;
        let asym = max_abs(&(s + s.transpose()));
        assert!(
            asym < 1e-6 * (1.0 + max_abs(&m_dot)),
            "case {case}: M-dot - 2C not skew ({asym:e})"
        );
        // And M-dot = C + C^T (the Christoffel property).
        let sym = max_abs(&(m_dot - c - c.transpose()));
        assert!(
            sym < 1e-6 * (1.0 + max_abs(&m_dot)),
            "case {case}: M-dot != C + C^T ({sym:e})"
        );

        // RNEA(q, qd, 0) = C qd + n.
        let n = chain.gravity(&mut ws, &q);
        let bias = chain.rnea(&mut ws, &q, &qd, &SVector::zeros());
        let err = (bias - (c * qd + n)).amax();
        assert!(
            err < 1e-10 * (1.0 + bias.amax()),
            "case {case}: RNEA(q, qd, 0) - (C qd + n) = {err:e}"
        );
        assert_eq!(bias, chain.bias_forces(&mut ws, &q, &qd));

        // RNEA(q, qd, qdd) = M qdd + C qd + n, and forward dynamics inverts it.
        let tau = chain.rnea(&mut ws, &q, &qd, &qdd);
        let err = (tau - (m * qdd + c * qd + n)).amax();
        assert!(
            err < 1e-10 * (1.0 + tau.amax()),
            "case {case}: RNEA != M qdd + C qd + n ({err:e})"
        );
        let qdd_fd = chain.forward_dynamics(&mut ws, &q, &qd, &tau).unwrap();
        let err = (qdd_fd - qdd).amax();
        assert!(
            err < 1e-8,
            "case {case}: forward dynamics qdd error {err:e}"
        );
        let tau_back = chain.rnea(&mut ws, &q, &qd, &qdd_fd);
        assert!(
            (tau_back - tau).amax() < 1e-9 * (1.0 + tau.amax()),
            "case {case}: RNEA(FD(tau)) != tau"
        );
    }
}

#[test]
fn iiwa_dynamics_identities() {
    check_dynamics(&iiwa14_tray().unwrap(), 1);
}

#[test]
fn mixed_arm_dynamics_identities() {
    check_dynamics(&rpr_arm(), 2);
}

#[test]
fn gravity_is_configurable_and_linear() {
    let mut chain = iiwa14_tray().unwrap();
    let mut ws = chain.workspace();
    let q = SVector::<f64, 7>::from_column_slice(&[0.3, -0.8, 0.2, 1.1, -0.4, 0.9, 0.1]);
    let n = chain.gravity(&mut ws, &q);
    assert!(n.amax() > 1.0);
    chain.set_gravity_acceleration(Vector3::zeros());
    assert_eq!(chain.gravity(&mut ws, &q), SVector::<f64, 7>::zeros());
    chain.set_gravity_acceleration(Vector3::new(0.0, 0.0, -2.0 * 9.81));
    assert!((chain.gravity(&mut ws, &q) - 2.0 * n).amax() < 1e-12);
    // Potential energy check: n = dV/dq with V = -m g . c summed; compare against a finite
    // difference of the work done by gravity on the total COM height.
    chain.set_gravity_acceleration(Vector3::new(0.0, 0.0, -9.81));
    let potential =
        |chain: &Chain<7>, ws: &mut tray_transport::robot::Workspace<7>, q: &SVector<f64, 7>| {
            let poses = *chain.forward_kinematics(ws, q);
            chain
                .bodies()
                .iter()
                .zip(poses.iter())
                .map(|(b, p)| b.mass * 9.81 * (p * nalgebra::Point3::from(b.com)).z)
                .sum::<f64>()
        };
    let h = 1e-6;
    for k in 0..7 {
        let mut e = SVector::<f64, 7>::zeros();
        e[k] = h;
        let dv = (potential(&chain, &mut ws, &(q + e)) - potential(&chain, &mut ws, &(q - e)))
            / (2.0 * h);
        assert!(
            (dv - n[k]).abs() < 1e-6,
            "joint {k}: dV/dq {dv} vs n {}",
            n[k]
        );
    }
}

#[test]
fn forward_dynamics_rejects_non_finite_state() {
    let chain = iiwa14_tray().unwrap();
    let mut ws = chain.workspace();
    let mut q = SVector::<f64, 7>::zeros();
    q[1] = f64::NAN;
    assert!(chain
        .forward_dynamics(&mut ws, &q, &SVector::zeros(), &SVector::zeros())
        .is_err());
}

/// Angular velocity from two rotations `R(t + h)`, `R(t - h)`: `log(R+ R-^T) / 2h` in world axes.
fn rotation_rate(plus: &Isometry3<f64>, minus: &Isometry3<f64>, h: f64) -> Vector3<f64> {
    (plus.rotation * minus.rotation.inverse()).scaled_axis() / (2.0 * h)
}

fn check_kinematics<const N: usize>(chain: &Chain<N>, frame: FrameId, seed: u64) {
    let mut ws = chain.workspace();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let h = 1e-6;
    for case in 0..CASES {
        let (q, qd, _) = random_state(chain, &mut rng);
        let offset = Isometry3::new(
            Vector3::new(
                rng.random_range(-0.1..0.1),
                rng.random_range(-0.1..0.1),
                rng.random_range(0.0..0.1),
            ),
            Vector3::new(rng.random_range(-1.0..1.0), 0.3, -0.2),
        );
        let j = chain.frame_jacobian(&mut ws, &q, frame, &offset);
        for k in 0..N {
            let mut e = SVector::<f64, N>::zeros();
            e[k] = h;
            let plus = chain.frame_placement(&mut ws, &(q + e), frame, &offset);
            let minus = chain.frame_placement(&mut ws, &(q - e), frame, &offset);
            let v = (plus.translation.vector - minus.translation.vector) / (2.0 * h);
            let w = rotation_rate(&plus, &minus, h);
            let col = j.column(k);
            let err = (col.fixed_rows::<3>(0) - v)
                .amax()
                .max((col.fixed_rows::<3>(3) - w).amax());
            assert!(
                err < 1e-7,
                "case {case}: J column {k} vs finite differences of FK: {err:e}"
            );
        }
        // J-dot against central differences of J along q-dot.
        let jd = chain.frame_jacobian_time_derivative(&mut ws, &q, &qd, frame, &offset);
        let jd_fd = (chain.frame_jacobian(&mut ws, &(q + qd * h), frame, &offset)
            - chain.frame_jacobian(&mut ws, &(q - qd * h), frame, &offset))
            / (2.0 * h);
        let err = max_abs(&(jd - jd_fd));
        assert!(
            err < 1e-6,
            "case {case}: J-dot vs finite differences of J: {err:e}"
        );
        let bias = chain.frame_acceleration_bias(&mut ws, &q, &qd, frame, &offset);
        assert!((bias - jd * qd).amax() < 1e-12);
    }
}

#[test]
fn iiwa_jacobians_match_finite_differences() {
    let chain = iiwa14_tray().unwrap();
    for name in ["tray_surface", "ft_sensor", "link_4", "link_1"] {
        check_kinematics(&chain, chain.frame_id(name).unwrap(), 3);
    }
}

#[test]
fn mixed_arm_jacobians_match_finite_differences() {
    let chain = rpr_arm();
    for name in ["tool", "elbow_housing", "turret"] {
        check_kinematics(&chain, chain.frame_id(name).unwrap(), 4);
    }
    // A frame on the base does not move.
    let mut ws = chain.workspace();
    let base = chain.frame_id("pedestal").unwrap();
    let q = SVector::<f64, 3>::new(0.4, 0.1, -0.3);
    assert_eq!(
        chain.frame_jacobian(&mut ws, &q, base, &Isometry3::identity()),
        SMatrix::<f64, 6, 3>::zeros()
    );
}

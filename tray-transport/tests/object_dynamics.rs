//! The combined dynamics of eq. (2) against robot dynamics plus the object's Newton-Euler
//! wrench, and eq. (8) as printed and as derived, for random robot inputs.

use approx::assert_relative_eq;
use nalgebra::{Matrix3, Rotation3, SMatrix, SVector, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tray_transport::object::{
    standard_gravity, CombinedDynamics, Cuboid, ObjectFrameKinematics, ObjectMotion,
    PaperContactModel, RobotDynamics, SlipCheck,
};

fn mat<const R: usize, const C: usize>(rng: &mut ChaCha8Rng, s: f64) -> SMatrix<f64, R, C> {
    SMatrix::from_fn(|_, _| rng.random_range(-s..s))
}

fn rotation(rng: &mut ChaCha8Rng) -> Rotation3<f64> {
    Rotation3::new(mat::<3, 1>(rng, 3.0))
}

fn spd<const N: usize>(rng: &mut ChaCha8Rng) -> SMatrix<f64, N, N> {
    let a = mat::<N, N>(rng, 1.0);
    a * a.transpose() + SMatrix::identity() * 0.5
}

struct Sample<const N: usize> {
    robot: RobotDynamics<N>,
    frame: ObjectFrameKinematics<N>,
    qdot: SVector<f64, N>,
    qddot: SVector<f64, N>,
}

/// Random robot data; the frame's angular velocity is consistent with J q-dot.
fn sample<const N: usize>(rng: &mut ChaCha8Rng) -> Sample<N> {
    let qdot = mat::<N, 1>(rng, 2.0);
    let jacobian = mat::<6, N>(rng, 1.0);
    let frame = ObjectFrameKinematics {
        rotation: rotation(rng).into_inner(),
        angular_velocity: (jacobian * qdot).fixed_rows::<3>(3).into_owned(),
        jacobian,
        jacobian_dot: mat::<6, N>(rng, 1.0),
    };
    Sample {
        robot: RobotDynamics {
            mass_matrix: spd::<N>(rng),
            coriolis_matrix: mat::<N, N>(rng, 1.0),
            gravity_vector: mat::<N, 1>(rng, 10.0),
        },
        frame,
        qdot,
        qddot: mat::<N, 1>(rng, 3.0),
    }
}

/// A heavier, asymmetric object so the object terms are not negligible next to random M.
fn object() -> Cuboid {
    Cuboid::new(
        Vector3::new(0.1, 0.2, 0.3),
        2.0,
        Matrix3::from_diagonal(&Vector3::new(0.02, 0.03, 0.04)),
        0.3,
    )
    .unwrap()
}

fn combined_equals_robot_plus_object_wrench<const N: usize>(seed: u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let g = standard_gravity();
    let c = object();
    // The object's Newton-Euler wrench, computed in world terms by the slip check.
    let check = SlipCheck::new(&c, &g).unwrap();
    for _ in 0..50 {
        let s = sample::<N>(&mut rng);
        let d = CombinedDynamics::new(&s.robot, &s.frame, &c, &g).unwrap();
        let tau = d.joint_torque(&s.qddot, &s.qdot);
        let motion = ObjectMotion::from_joint_motion(&s.frame, &s.qdot, &s.qddot);
        let f_o = check.required_wrench(&motion);
        let expected = s.robot.mass_matrix * s.qddot
            + s.robot.coriolis_matrix * s.qdot
            + s.robot.gravity_vector
            + d.body_jacobian.transpose() * f_o;
        assert_relative_eq!(tau, expected, epsilon = 1e-9, max_relative = 1e-10);
        assert_relative_eq!(d.object_wrench(&s.qddot, &s.qdot), f_o, epsilon = 1e-10);
        assert_relative_eq!(
            d.object_wrench_at_torque(&tau, &s.qdot),
            f_o,
            epsilon = 1e-8
        );
        // Forward and inverse dynamics are inverse to each other.
        assert_relative_eq!(d.joint_acceleration(&tau, &s.qdot), s.qddot, epsilon = 1e-8);
        // M-tilde is symmetric positive definite.
        assert_relative_eq!(d.mass_matrix, d.mass_matrix.transpose(), epsilon = 1e-12);
        assert!(nalgebra::Cholesky::new(d.mass_matrix).is_some());
    }
}

#[test]
fn combined_dynamics_is_robot_dynamics_plus_jacobian_transpose_times_object_wrench() {
    combined_equals_robot_plus_object_wrench::<7>(7);
    combined_equals_robot_plus_object_wrench::<3>(3);
}

/// M-tilde-dot - 2 C-tilde is skew when M_m-dot - 2 C_m is: along a synthetic motion with
/// M_m(t) = M0 + t M1, C_m = M1 / 2, R(t) = R0 exp(t skew(w0)), J_w(t) = J0 + t J1.
#[test]
fn combined_coriolis_keeps_the_skew_symmetry_property() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let c = object();
    let g = standard_gravity();
    for _ in 0..10 {
        let m0 = spd::<7>(&mut rng);
        let m1 = spd::<7>(&mut rng);
        let (r0, w0) = (rotation(&mut rng), mat::<3, 1>(&mut rng, 2.0));
        let (j0, j1) = (mat::<6, 7>(&mut rng, 1.0), mat::<6, 7>(&mut rng, 1.0));
        let at = |t: f64| {
            let r = r0 * Rotation3::new(w0 * t);
            let robot = RobotDynamics::<7> {
                mass_matrix: m0 + m1 * t,
                coriolis_matrix: m1 * 0.5,
                gravity_vector: SVector::zeros(),
            };
            let frame = ObjectFrameKinematics {
                rotation: r.into_inner(),
                angular_velocity: r * w0,
                jacobian: j0 + j1 * t,
                jacobian_dot: j1,
            };
            CombinedDynamics::new(&robot, &frame, &c, &g).unwrap()
        };
        let h = 1e-6;
        let m_dot = (at(h).mass_matrix - at(-h).mass_matrix) / (2.0 * h);
        let s = m_dot - at(0.0).coriolis_matrix * 2.0;
        assert_relative_eq!(
            s + s.transpose(),
            SMatrix::<f64, 7, 7>::zeros(),
            epsilon = 1e-6
        );
        // And not trivially: C-tilde itself is far from M-tilde-dot / 2.
        assert!((at(0.0).coriolis_matrix - m_dot * 0.5).norm() > 1e-2);
    }
}

/// With the matrices frozen (the paper's assumption), F_o(tau, q-dot) is affine in
/// (tau, q-dot) and moves along tau-dot and q-ddot = M-tilde^-1 (tau - C-tilde q-dot -
/// n-tilde). Its exact time derivative must equal A tau-dot + B tau + C. The derived
/// matrices do; the printed ones of eq. (8) do not (they drop C_o J_o, the C-tilde terms,
/// and carry -2 instead of -1 on n-tilde).
#[test]
fn derived_eq8_is_the_time_derivative_of_the_object_wrench_and_printed_eq8_is_not() {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let c = Cuboid::paper();
    let contacts = PaperContactModel::new(&c).unwrap();
    let g = standard_gravity();
    let mut printed_err_max = 0.0_f64;
    for _ in 0..20 {
        let s = sample::<7>(&mut rng);
        let d = CombinedDynamics::new(&s.robot, &s.frame, &c, &g).unwrap();
        let tau = mat::<7, 1>(&mut rng, 20.0);
        let tau_dot = mat::<7, 1>(&mut rng, 50.0);
        let wrench = |tau: &SVector<f64, 7>, qdot: &SVector<f64, 7>| {
            d.object_wrench(&d.joint_acceleration(tau, qdot), qdot)
        };
        let qddot = d.joint_acceleration(&tau, &s.qdot);
        // F_o is affine in (tau, q-dot): a central difference is exact up to rounding.
        let h = 1e-3;
        let fd = (wrench(&(tau + tau_dot * h), &(s.qdot + qddot * h))
            - wrench(&(tau - tau_dot * h), &(s.qdot - qddot * h)))
            / (2.0 * h);
        let derived = d.contact_rate_matrices_derived(&s.qdot);
        let scale = fd.norm().max(1.0);
        assert_relative_eq!(
            derived.wrench_rate(&tau_dot, &tau),
            fd,
            epsilon = 1e-8 * scale
        );
        assert_relative_eq!(
            derived.lambda_rate(&contacts, &tau_dot, &tau),
            contacts.grasp_edges_pinv() * fd,
            epsilon = 1e-7 * scale
        );
        let printed = d.contact_rate_matrices_printed();
        // Same A (the tau-dot term) ...
        assert_relative_eq!(printed.a, derived.a, epsilon = 1e-14);
        // ... but a different rest.
        let err = (printed.wrench_rate(&tau_dot, &tau) - fd).norm() / scale;
        printed_err_max = printed_err_max.max(err);
    }
    assert!(
        printed_err_max > 1e-2,
        "printed eq. (8) unexpectedly matches: {printed_err_max}"
    );
}

/// Where the printed form and the derivation share their structure (omega = 0 so C_o = 0,
/// and C_m = -J_o^T M_o J_o-dot so C-tilde = 0) the printed B equals the derived B_d, and
/// what is left is the factor on n-tilde: the printed C is exactly twice the derived C_d.
#[test]
fn printed_eq8_carries_twice_the_derived_n_tilde_term() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let mut s = sample::<7>(&mut rng);
    s.frame.angular_velocity = Vector3::zeros();
    let c = Cuboid::paper();
    let jb = s.frame.body_jacobian();
    let jbd = s.frame.body_jacobian_dot();
    s.robot.coriolis_matrix = -(jb.transpose() * c.mass_matrix() * jbd);
    let d = CombinedDynamics::new(&s.robot, &s.frame, &c, &standard_gravity()).unwrap();
    assert!(d.coriolis_matrix.norm() < 1e-12);
    let printed = d.contact_rate_matrices_printed();
    let derived = d.contact_rate_matrices_derived(&s.qdot);
    assert_relative_eq!(printed.b, derived.b, epsilon = 1e-12);
    assert!(derived.c.norm() > 1e-3);
    assert_relative_eq!(printed.c, derived.c * 2.0, epsilon = 1e-12);
}

//! The plant's slip check against the analytic answers: a static tilted tray slides iff
//! tilt > atan(mu), a horizontally accelerating tray iff a > mu g; and consistency with
//! the polyhedral Lambda >= 0 test.

use approx::assert_relative_eq;
use nalgebra::{Matrix3, Rotation3, Unit, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tray_transport::object::{
    standard_gravity, Cuboid, ObjectMotion, PaperContactModel, SlipCheck, SlipStatus,
};

const G: f64 = 9.81;

fn still(rotation: Matrix3<f64>) -> ObjectMotion {
    ObjectMotion {
        rotation,
        angular_velocity: Vector3::zeros(),
        angular_acceleration: Vector3::zeros(),
        linear_acceleration: Vector3::zeros(),
    }
}

#[test]
fn static_tilted_tray_slides_iff_tilt_exceeds_the_friction_angle() {
    let c = Cuboid::paper();
    let (m, mu) = (c.mass(), c.friction_coefficient());
    let mut check = SlipCheck::new(&c, &standard_gravity()).unwrap();
    let friction_angle = mu.atan();
    for axis in [Vector3::x(), Vector3::y()] {
        for tilt in [
            0.0,
            0.1,
            friction_angle - 0.005,
            friction_angle + 0.005,
            0.3,
            0.5,
        ] {
            let r = Rotation3::from_axis_angle(&Unit::new_normalize(axis), tilt);
            let rep = check.check(&still(r.into_inner()));
            let analytic = m * G * (mu * tilt.cos() - tilt.sin()) / 4.0;
            assert_relative_eq!(rep.margin, analytic, epsilon = 1e-6);
            let expected = if tilt > friction_angle {
                SlipStatus::Slips
            } else {
                SlipStatus::Sticks
            };
            assert_eq!(rep.status, expected, "tilt {tilt} about {axis:?}");
        }
    }
    // Any tilt direction: the verdict only depends on the tilt angle.
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for _ in 0..40 {
        let phi: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        let tilt = friction_angle + rng.random_range(-0.1..0.1);
        let axis = Unit::new_normalize(Vector3::new(phi.cos(), phi.sin(), 0.0));
        let rep = check.check(&still(Rotation3::from_axis_angle(&axis, tilt).into_inner()));
        assert_eq!(
            rep.slips(),
            tilt > friction_angle,
            "tilt {tilt} about {axis:?}"
        );
    }
}

#[test]
fn horizontally_accelerating_tray_slides_iff_acceleration_exceeds_mu_g() {
    let c = Cuboid::paper();
    let (m, mu) = (c.mass(), c.friction_coefficient());
    let mut check = SlipCheck::new(&c, &standard_gravity()).unwrap();
    for dir in [0.0_f64, 0.4, 1.0, 2.5] {
        for a in [0.0, 1.0, mu * G - 0.02, mu * G + 0.02, 3.0, 6.0] {
            let mut motion = still(Matrix3::identity());
            motion.linear_acceleration = Vector3::new(dir.cos() * a, dir.sin() * a, 0.0);
            let rep = check.check(&motion);
            assert_relative_eq!(rep.margin, m * (mu * G - a) / 4.0, epsilon = 1e-6);
            assert_eq!(rep.slips(), a > mu * G, "a = {a} in direction {dir}");
            // The reported forces are a valid distribution: they produce the wrench and
            // each keeps the reported margin.
            let sum: Vector3<f64> = rep.contact_forces.iter().sum();
            assert_relative_eq!(
                sum,
                rep.wrench.fixed_rows::<3>(0).into_owned(),
                epsilon = 1e-6
            );
            for f in &rep.contact_forces {
                assert!(f.xy().norm() + rep.margin <= mu * f.z + 1e-6);
            }
        }
    }
}

#[test]
fn lambda_nonnegative_implies_the_slip_check_sticks() {
    let c = Cuboid::paper();
    let contacts = PaperContactModel::new(&c).unwrap();
    let mut check = SlipCheck::new(&c, &standard_gravity()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let (mut inside, mut outside) = (0, 0);
    for _ in 0..300 {
        let v = |rng: &mut ChaCha8Rng, s: f64| Vector3::from_fn(|_, _| rng.random_range(-s..s));
        let motion = ObjectMotion {
            rotation: Rotation3::new(v(&mut rng, 0.4)).into_inner(),
            angular_velocity: v(&mut rng, 2.0),
            angular_acceleration: v(&mut rng, 10.0),
            linear_acceleration: v(&mut rng, 3.0),
        };
        let rep = check.check(&motion);
        let lambda = contacts.lambda_from_wrench(&rep.wrench);
        if lambda.min() >= 0.0 {
            inside += 1;
            assert!(rep.margin >= -1e-7, "Lambda >= 0 but margin {}", rep.margin);
        } else {
            outside += 1;
        }
        assert!(!matches!(rep.status, SlipStatus::SolverFailed(_)));
    }
    // The sample exercises both sides.
    assert!(
        inside > 10 && outside > 10,
        "inside {inside}, outside {outside}"
    );
}

/// A tall, narrow, grippy object tips (the rear contacts would need to pull) long before
/// it could slide: for a > g (w / 2) / (h / 2) the margin is negative although a < mu g.
#[test]
fn tall_object_lifts_off_before_it_slides() {
    let size = Vector3::new(0.02, 0.02, 0.2);
    let c = Cuboid::new(size, 0.5, Cuboid::solid_inertia(&size, 0.5), 1.0).unwrap();
    let mut check = SlipCheck::new(&c, &standard_gravity()).unwrap();
    let tip = G * size.x / size.z;
    for (a, slips) in [
        (0.5 * tip, false),
        (0.9 * tip, false),
        (1.1 * tip, true),
        (3.0, true),
    ] {
        let mut motion = still(Matrix3::identity());
        motion.linear_acceleration = Vector3::new(a, 0.0, 0.0);
        let rep = check.check(&motion);
        assert!(a < c.friction_coefficient() * G);
        assert_eq!(
            rep.slips(),
            slips,
            "a = {a}, tipping at {tip}, margin {}",
            rep.margin
        );
    }
}

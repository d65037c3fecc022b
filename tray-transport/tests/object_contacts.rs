//! Contact-model checks: Lambda at rest and on a tilted tray, the grasp map,
//! and the inscribed polyhedral cones for k = 4 and k = 8.

use approx::assert_relative_eq;
use nalgebra::{Rotation3, SVector, Vector3, Vector6};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tray_transport::object::{
    standard_gravity, ContactModel, ContactModel8, Cuboid, ObjectDynamics, PaperContactModel,
};

/// The wrench the tray must exert on the resting object when the tray (and object) has
/// orientation `r` in world: n_o of the object dynamics.
fn resting_wrench(c: &Cuboid, r: &Rotation3<f64>) -> Vector6<f64> {
    ObjectDynamics::new(c, r.matrix(), &Vector3::zeros(), &standard_gravity()).gravity_vector
}

fn at_rest_on_level_tray<const K: usize, const NL: usize>() {
    let c = Cuboid::paper();
    let m = ContactModel::<K, NL>::new(&c).unwrap();
    let lambda = m.lambda_from_wrench(&resting_wrench(&c, &Rotation3::identity()));
    assert!(lambda.min() > 0.0, "K = {K}: Lambda = {lambda}");
    let forces = m.contact_forces(&lambda);
    let fz: f64 = (0..4).map(|i| forces[3 * i + 2]).sum();
    assert_relative_eq!(fz, c.mass() * 9.81, max_relative = 1e-12);
    // Symmetric object at rest: every contact carries a quarter of the weight, no friction.
    for i in 0..4 {
        assert_relative_eq!(
            forces[3 * i + 2],
            c.mass() * 9.81 / 4.0,
            max_relative = 1e-10
        );
        assert!(forces.fixed_rows::<2>(3 * i).norm() < 1e-12);
    }
}

#[test]
fn object_at_rest_on_a_level_tray_has_positive_lambda_carrying_its_weight() {
    at_rest_on_level_tray::<4, 16>();
    at_rest_on_level_tray::<8, 32>();
    at_rest_on_level_tray::<3, 12>();
}

fn tilted<const K: usize, const NL: usize>(tilt: f64, axis: Vector3<f64>) -> SVector<f64, NL> {
    let c = Cuboid::paper();
    let m = ContactModel::<K, NL>::new(&c).unwrap();
    let r = Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), tilt);
    m.lambda_from_wrench(&resting_wrench(&c, &r))
}

#[test]
fn tray_tilted_beyond_the_friction_angle_needs_negative_lambda() {
    let friction_angle = 0.2_f64.atan();
    for axis in [
        Vector3::x(),
        Vector3::y(),
        Vector3::new(1.0, 1.0, 0.0),
        Vector3::new(-0.3, 1.0, 0.0),
    ] {
        for tilt in [friction_angle + 0.01, 0.3, 0.5] {
            assert!(
                tilted::<4, 16>(tilt, axis).min() < 0.0,
                "k=4 tilt {tilt} about {axis:?}"
            );
            assert!(
                tilted::<8, 32>(tilt, axis).min() < 0.0,
                "k=8 tilt {tilt} about {axis:?}"
            );
        }
        // A small tilt stays inside the pyramid (this minimum-norm Lambda is non-negative).
        assert!(tilted::<4, 16>(0.05, axis).min() > 0.0);
        assert!(tilted::<8, 32>(0.05, axis).min() > 0.0);
    }
}

#[test]
fn grasp_map_of_lambda_reproduces_any_wrench() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let m4 = PaperContactModel::new(&Cuboid::paper()).unwrap();
    let m8 = ContactModel8::new(&Cuboid::paper().placed_at(0.02, -0.01, 0.4).unwrap()).unwrap();
    for _ in 0..100 {
        let w = Vector6::from_fn(|_, _| rng.random_range(-5.0..5.0));
        assert_relative_eq!(
            m4.wrench_from_lambda(&m4.lambda_from_wrench(&w)),
            w,
            epsilon = 1e-10
        );
        assert_relative_eq!(
            m8.wrench_from_lambda(&m8.lambda_from_wrench(&w)),
            w,
            epsilon = 1e-10
        );
        // G F-hat_c Lambda equals G F_c with F_c = F-hat_c Lambda (eq. 3).
        let l = m4.lambda_from_wrench(&w);
        assert_relative_eq!(
            m4.grasp_matrix() * m4.contact_forces(&l),
            w,
            epsilon = 1e-10
        );
    }
}

/// Any Lambda >= 0 gives contact forces inside the circular cones, and the pyramid is the
/// inscribed one: its edges touch the circle, its facets lie inside at mu cos(pi / k).
fn polyhedral_inside_circular<const K: usize, const NL: usize>(seed: u64) {
    let mu = 0.2;
    let c = Cuboid::paper();
    let m = ContactModel::<K, NL>::new(&c).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for _ in 0..2000 {
        let mut lambda = SVector::<f64, NL>::from_fn(|_, _| rng.random_range(0.0..1.0));
        // Also the sparse extremes: a single edge, or two neighbouring edges.
        if rng.random_bool(0.3) {
            let j = rng.random_range(0..NL);
            lambda = SVector::zeros();
            lambda[j] = 1.0;
            if rng.random_bool(0.5) {
                lambda[(j / K) * K + (j % K + 1) % K] = rng.random_range(0.0..1.0);
            }
        }
        let f = m.contact_forces(&lambda);
        for i in 0..4 {
            let fi = f.fixed_rows::<3>(3 * i);
            assert!(fi.xy().norm() <= mu * fi.z * (1.0 + 1e-12), "K={K}: {fi:?}");
        }
    }
    let e = m.friction_cone_edges();
    for j in 0..K {
        let edge = e.fixed_view::<3, 1>(0, j);
        assert_relative_eq!(edge.xy().norm(), mu * edge.z, epsilon = 1e-14);
        let mid = edge + e.fixed_view::<3, 1>(0, (j + 1) % K);
        let expected = mu * (std::f64::consts::PI / K as f64).cos();
        assert_relative_eq!(mid.xy().norm() / mid.z, expected, epsilon = 1e-13);
    }
}

#[test]
fn polyhedral_cones_with_4_and_8_edges_are_inside_the_circular_cones() {
    polyhedral_inside_circular::<4, 16>(1);
    polyhedral_inside_circular::<8, 32>(2);
    polyhedral_inside_circular::<3, 12>(3);
}

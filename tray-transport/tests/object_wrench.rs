//! Lambda from an F/T reading: the sensor wrench is synthesised from the momentum balance
//! of tray + object written in world coordinates, and the object's wrench recovered.

use approx::assert_relative_eq;
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tray_transport::object::{
    measured_object_wrench, standard_gravity, Cuboid, FtMeasurement, ObjectMotion,
    PaperContactModel, SlipCheck, TrayInertia, TrayMotion,
};

fn v3(rng: &mut ChaCha8Rng, s: f64) -> Vector3<f64> {
    Vector3::from_fn(|_, _| rng.random_range(-s..s))
}

#[test]
fn object_wrench_is_recovered_from_the_sensor_during_arbitrary_motion() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let g = standard_gravity();
    let c = Cuboid::paper().placed_at(0.03, -0.02, 0.7).unwrap();
    let check = SlipCheck::new(&c, &g).unwrap();
    // Sensor frame {S} -> tray surface frame {T}: 4 cm above the sensor, turned a little.
    let s_t = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, 0.04),
        UnitQuaternion::from_euler_angles(0.0, 0.0, 0.2),
    );
    let s_o = s_t * c.pose_on_tray();
    let tray = TrayInertia::new(
        0.9,
        Vector3::new(0.005, -0.003, 0.02),
        Matrix3::new(4e-3, 1e-4, 0.0, 1e-4, 5e-3, -2e-4, 0.0, -2e-4, 8e-3),
    )
    .unwrap();
    for _ in 0..50 {
        let r_ws = Rotation3::new(v3(&mut rng, 1.0));
        let (w, alpha, a) = (v3(&mut rng, 3.0), v3(&mut rng, 10.0), v3(&mut rng, 5.0));
        // World-frame kinematics of the two bodies' reference points.
        let arm = |p_s: &Vector3<f64>| {
            let r = r_ws * p_s;
            (r, a + alpha.cross(&r) + w.cross(&w.cross(&r)))
        };
        let (r_t, a_t) = arm(&tray.com());
        let (r_o, a_o) = arm(&s_o.translation.vector);
        let r_wo = r_ws * s_o.rotation.to_rotation_matrix();
        let i_t = r_ws * tray.inertia() * r_ws.transpose();
        let i_o = r_wo * c.inertia() * r_wo.transpose();
        let m_o = c.mass();
        // Momentum balance of tray + object about the sensor origin, in world.
        let f_w = tray.mass() * (a_t - g) + m_o * (a_o - g);
        let tau_w = r_t.cross(&(tray.mass() * (a_t - g)))
            + r_o.cross(&(m_o * (a_o - g)))
            + i_t * alpha
            + w.cross(&(i_t * w))
            + i_o * alpha
            + w.cross(&(i_o * w));
        let meas = FtMeasurement {
            force: r_ws.transpose() * f_w,
            torque: r_ws.transpose() * tau_w,
        };
        let motion = TrayMotion {
            rotation: r_ws.into_inner(),
            angular_velocity: w,
            angular_acceleration: alpha,
            linear_acceleration: a,
        };
        let measured = measured_object_wrench(&meas, &tray, &motion, &s_o, &g);
        let needed = check.required_wrench(&ObjectMotion {
            rotation: r_wo.into_inner(),
            angular_velocity: w,
            angular_acceleration: alpha,
            linear_acceleration: a_o,
        });
        assert_relative_eq!(measured, needed, epsilon = 1e-10, max_relative = 1e-10);
        let contacts = PaperContactModel::new(&c).unwrap();
        let lambda = contacts.lambda_from_measurement(&meas, &tray, &motion, &s_o, &g);
        assert_relative_eq!(contacts.wrench_from_lambda(&lambda), needed, epsilon = 1e-9);
    }
}

#[test]
fn resting_level_tray_feeds_back_positive_lambda_with_the_object_weight() {
    let g = standard_gravity();
    let c = Cuboid::paper();
    let tray = TrayInertia::new(
        0.9,
        Vector3::new(0.0, 0.0, 0.02),
        Matrix3::identity() * 4e-3,
    )
    .unwrap();
    let s_o = Isometry3::translation(0.0, 0.0, 0.04) * c.pose_on_tray();
    let p = s_o.translation.vector;
    let meas = FtMeasurement {
        force: Vector3::new(0.0, 0.0, (0.9 + c.mass()) * 9.81),
        torque: -(tray.com().cross(&(0.9 * g)) + p.cross(&(c.mass() * g))),
    };
    let motion = TrayMotion {
        rotation: Matrix3::identity(),
        angular_velocity: Vector3::zeros(),
        angular_acceleration: Vector3::zeros(),
        linear_acceleration: Vector3::zeros(),
    };
    let contacts = PaperContactModel::new(&c).unwrap();
    let lambda = contacts.lambda_from_measurement(&meas, &tray, &motion, &s_o, &g);
    assert!(lambda.min() > 0.0);
    let f = contacts.contact_forces(&lambda);
    assert_relative_eq!(
        f[2] + f[5] + f[8] + f[11],
        c.mass() * 9.81,
        max_relative = 1e-12
    );
}

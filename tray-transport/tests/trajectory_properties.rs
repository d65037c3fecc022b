//! Property tests over random trajectory parameters: rest at both ends, duration, peak
//! speed of the rectangle, waypoints interpolated exactly, speed-factor laws.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use proptest::prelude::*;
use tray_transport::trajectory::{
    required_friction, CornerMode, Lemniscate, LemniscateParams, Rectangle, RectangleParams,
    TimeLaw, TimeScaled, Trajectory, WaypointTrajectory, GRAVITY,
};

/// 64 cases from a fixed seed (`PROPTEST_RNG_SEED=<u64>` or `random`, `PROPTEST_CASES=<n>`
/// widen it; see `tools/property_tests.sh`).
fn config() -> ProptestConfig {
    use proptest::test_runner::RngSeed;
    let rng_seed = match std::env::var("PROPTEST_RNG_SEED").ok().as_deref() {
        None => RngSeed::Fixed(20_261_219),
        Some("random") => RngSeed::Random,
        Some(s) => s
            .parse()
            .map(RngSeed::Fixed)
            .unwrap_or(RngSeed::Fixed(20_261_219)),
    };
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(64);
    ProptestConfig {
        cases,
        rng_seed,
        ..ProptestConfig::default()
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn random_rectangles_rest_at_ends_and_peak_at_cruise_speed(
        a in 0.1..0.8f64, b in 0.1..0.8f64, yaw in -3.0..3.0f64,
        duration in 3.0..8.0f64, ta in 0.05..0.3f64, blended in any::<bool>(),
        x in -1.0..1.0f64, z in 0.2..1.2f64,
    ) {
        let mode = if blended { CornerMode::Blended } else { CornerMode::RestToRest };
        let start = Isometry3::from_parts(Translation3::new(x, 0.1, z), UnitQuaternion::identity());
        let built = Rectangle::new(RectangleParams {
            start, side_a: a, side_b: b, yaw, duration, acceleration_time: ta, corner_mode: mode,
        });
        // Refused exactly when a side is too short to reach the common cruise speed.
        let ramps = if blended { 1.0 } else { 4.0 };
        let v = 2.0 * (a + b) / (duration - ramps * ta);
        prop_assert_eq!(built.is_ok(), a.min(b) >= v * ta);
        prop_assume!(built.is_ok());
        let r = built.unwrap();
        prop_assert_eq!(r.duration(), duration);
        let (s0, s1) = (r.sample(0.0), r.sample(duration));
        prop_assert!(s0.velocity.norm() < 1e-12 && s1.velocity.norm() < 1e-12);
        prop_assert!((s1.position - start.translation.vector).norm() < 1e-12);
        let vmax = (0..=4000)
            .map(|k| r.sample(duration * k as f64 / 4000.0).velocity.norm())
            .fold(0.0, f64::max);
        prop_assert!(vmax <= r.cruise_speed() * (1.0 + 1e-12));
        prop_assert!(vmax > r.cruise_speed() * (1.0 - 1e-9));
        // Side timing fills the duration exactly.
        let t = r.side_timing();
        prop_assert!((t[3].0 + t[3].1 - duration).abs() < 1e-9);
    }

    #[test]
    fn random_waypoints_are_hit_and_derivatives_agree(
        steps in proptest::collection::vec((0.1..1.5f64, -0.5..0.5f64, -0.5..0.5f64, -0.5..0.5f64), 2..8),
    ) {
        let mut text = String::from("t,x,y,z\n");
        let mut t = 0.3;
        for (dt, x, y, z) in &steps {
            text.push_str(&format!("{t},{x},{y},{z}\n"));
            t += dt;
        }
        let w = WaypointTrajectory::from_csv_reader(text.as_bytes(), "prop.csv").unwrap();
        for (ti, (_, x, y, z)) in w.times().iter().zip(&steps) {
            prop_assert!((w.sample(*ti).position - Vector3::new(*x, *y, *z)).norm() < 1e-9);
        }
        let h = 1e-6;
        let d = w.duration();
        for k in 1..20 {
            let t = d * k as f64 / 20.0 + 1e-4;
            let (a, c, b) = (w.sample(t - h), w.sample(t), w.sample(t + h));
            prop_assert!((c.velocity - (b.position - a.position) / (2.0 * h)).norm() < 1e-5);
            prop_assert!((c.acceleration - (b.velocity - a.velocity) / (2.0 * h)).norm() < 1e-3);
        }
        prop_assert!(w.sample(0.0).velocity.norm() < 1e-12 && w.sample(d).velocity.norm() < 1e-12);
    }

    #[test]
    fn speed_factor_laws_hold_for_random_factors(f in 0.25..4.0f64, t in 0.0..1.0f64) {
        let l = Lemniscate::new(LemniscateParams {
            centre: Point3::new(0.4, 0.0, 0.7),
            ..LemniscateParams::default()
        }).unwrap();
        let s = TimeScaled::new(l.clone(), f).unwrap();
        prop_assert!((s.duration() * f - l.duration()).abs() < 1e-12);
        let tt = t * l.duration();
        let (a, b) = (l.sample(tt), s.sample(tt / f));
        prop_assert!((b.position - a.position).norm() < 1e-12);
        prop_assert!((b.velocity - a.velocity * f).norm() < 1e-9);
        prop_assert!((b.acceleration - a.acceleration * f * f).norm() < 1e-9);
    }
}

#[test]
fn required_friction_of_the_level_rectangle_is_peak_acceleration_over_g() {
    let r = Rectangle::new(RectangleParams::default()).unwrap();
    let mu = required_friction(&r, 9000);
    let peak = 2.0_f64.sqrt() * r.cruise_speed() / 0.2;
    assert!((mu - peak / GRAVITY).abs() < 1e-9, "{mu}");
    // Quadratic in the speed factor (horizontal path, level tray).
    let fast = TimeScaled::new(r, 1.5).unwrap();
    assert!((required_friction(&fast, 9000) - 2.25 * mu).abs() < 1e-9);
}

#[test]
fn required_friction_sees_vertical_acceleration_and_tilt() {
    // Falling faster than g: the object lifts off.
    let w = WaypointTrajectory::new(
        vec![0.0, 0.3],
        vec![Vector3::zeros(), Vector3::new(0.0, 0.0, -1.0)],
        None,
    )
    .unwrap();
    assert_eq!(required_friction(&w, 1000), f64::INFINITY);
    // A tray tilted by 10 deg at rest needs tan(10 deg).
    let tilt = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 10f64.to_radians());
    let l = Lemniscate::new(LemniscateParams {
        orientation: tilt,
        width: 1e-6,
        height: 1e-6,
        duration: 100.0,
        time_law: TimeLaw::Quintic,
        ..LemniscateParams::default()
    })
    .unwrap();
    assert!((required_friction(&l, 100) - 10f64.to_radians().tan()).abs() < 1e-6);
}

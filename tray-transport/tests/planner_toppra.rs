//! The time-optimal planner against the `toppra` package (Pham and Pham's reference
//! implementation, with Pinocchio's dynamics and its own contact model; see
//! `tools/toppra_reference.py`) on the rectangle's joint path, in every contact model, and
//! against the closed-form answer on a straight line.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use tray_transport::controller::{JointVector, TraySystem};
use tray_transport::object::{Cuboid, PaperContactModel};
use tray_transport::path::{JointPath, PathGeometry, TrayPath};
use tray_transport::planner::{
    plan, ArmLimits, ContactCondition, PlannerSettings, TimeOptimalProfile, WrenchCone,
};
use tray_transport::sim::{start_configuration, Scenario, TrajectoryKind};
use tray_transport::trajectory::{Trajectory, WaypointTrajectory};

fn fixture() -> serde_json::Value {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/toppra_rectangle.json"
    ))
    .unwrap();
    serde_json::from_str(&text).unwrap()
}

fn vectors(v: &serde_json::Value) -> Vec<JointVector> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|row| {
            let r: Vec<f64> = row
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect();
            JointVector::from_column_slice(&r)
        })
        .collect()
}

fn physical_limits(system: &TraySystem) -> ArmLimits {
    let chain = system.chain();
    ArmLimits {
        velocity: chain.velocity_limits(),
        torque: chain.effort_limits(),
        damping: chain.damping(),
    }
}

fn planned(
    system: &TraySystem,
    path: &TrayPath,
    condition: ContactCondition,
) -> TimeOptimalProfile {
    let contacts = PaperContactModel::new(system.cuboid()).unwrap();
    let rows = condition.rows(&contacts).unwrap();
    plan(
        path,
        &physical_limits(system),
        rows.as_ref(),
        &PlannerSettings::default(),
    )
    .unwrap()
}

#[test]
fn durations_and_profiles_match_toppra() {
    let fx = fixture();
    let system = TraySystem::iiwa14(Cuboid::paper()).unwrap();
    let s: Vec<f64> = fx["s"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let h = s[1] - s[0];
    let joints = JointPath::from_samples(
        h,
        vectors(&fx["q"]),
        vectors(&fx["dq"]),
        vectors(&fx["ddq"]),
    )
    .unwrap();
    let nominal = Scenario::new(&system, &TrajectoryKind::Rectangle)
        .unwrap()
        .nominal;
    let geometry = PathGeometry::new(&nominal, joints.length(), 0.002);
    let path = TrayPath::from_parts(&system, joints, geometry, &JointVector::zeros()).unwrap();
    // The cone's faces: the same count as the brute-force enumeration of the script.
    let contacts = PaperContactModel::new(system.cuboid()).unwrap();
    let gens: Vec<_> = contacts
        .grasp_edges()
        .column_iter()
        .map(|c| c.into_owned())
        .collect();
    let cone = WrenchCone::from_generators(&gens).unwrap();
    assert_eq!(cone.facets().len() as u64, fx["faces"].as_u64().unwrap());
    for (name, condition) in [
        ("arm_limits", ContactCondition::None),
        (
            "minimum_norm",
            ContactCondition::MinimumNorm { margin: 0.0 },
        ),
        ("cone", ContactCondition::ConeExists { margin: 0.0 }),
    ] {
        let reference = &fx["cases"][name];
        let t_ref = reference["duration_s"].as_f64().unwrap();
        let sd_ref: Vec<f64> = reference["s_dot"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let p = planned(&system, &path, condition);
        let t = p.duration();
        assert!(
            (t - t_ref).abs() < 1e-4 * t_ref,
            "{name}: T {t} vs toppra's {t_ref}"
        );
        // Profiles point by point, away from the path's ends (where q' -> 0 and both
        // planners ride their s-dot caps).
        let sd = p.speeds();
        assert_eq!(sd.len(), sd_ref.len());
        let n = sd.len();
        let worst = (10..n - 10)
            .map(|i| (sd[i] - sd_ref[i]).abs() / sd_ref[i].max(0.1))
            .fold(0.0, f64::max);
        assert!(
            worst < 0.005,
            "{name}: s-dot differs by {:.2} % at most",
            100.0 * worst
        );
    }
}

/// A straight horizontal line at rest-to-rest with the tray level, slow enough that the arm
/// never binds: the fastest traversal accelerates at the friction limit and brakes at it,
/// T = 2 sqrt(L / a_max). With the true pyramids (some Lambda >= 0) along an edge direction
/// a_max = mu g; with the paper's minimum-norm distribution it is less (the minimum-norm
/// Lambda of the needed wrench goes negative first).
#[test]
fn a_straight_line_takes_the_bang_bang_time_of_the_friction_limit() {
    let system = TraySystem::iiwa14(Cuboid::paper()).unwrap();
    let kind = TrajectoryKind::Rectangle;
    let q0 = start_configuration(&system, &kind).unwrap();
    let start = system.object_pose(&mut system.workspace(), &q0);
    // 0.1 m along world +y (the pyramid's edge direction: {O} is aligned with the world),
    // a slow nominal timing; the planner finds the time.
    let (l, duration) = (0.1, 2.0);
    let p0 = start.translation.vector;
    let times: Vec<f64> = (0..=40).map(|i| i as f64 * duration / 40.0).collect();
    let positions: Vec<Vector3<f64>> = times
        .iter()
        .map(|t| {
            let u = t / duration;
            let smooth = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
            p0 + Vector3::new(0.0, l * smooth, 0.0)
        })
        .collect();
    let line = WaypointTrajectory::new(times, positions, None).unwrap();
    assert!((line.sample(duration).position - p0 - Vector3::new(0.0, l, 0.0)).norm() < 1e-12);
    let level = Isometry3::from_parts(Translation3::from(p0), UnitQuaternion::identity());
    assert!((start.rotation.angle_to(&level.rotation)).abs() < 1e-9);
    let path = TrayPath::new(&system, &line, &q0, 0.002, &system.chain().damping()).unwrap();
    let g = 9.81;
    let cone = planned(&system, &path, ContactCondition::ConeExists { margin: 0.0 });
    let t_bang = 2.0 * (l / (0.2 * g)).sqrt();
    assert!(
        (cone.duration() - t_bang).abs() < 0.01 * t_bang,
        "cone: T {} vs 2 sqrt(L / (mu g)) = {t_bang}",
        cone.duration()
    );
    let arm = planned(&system, &path, ContactCondition::None);
    assert!(
        arm.duration() < 0.5 * t_bang,
        "the arm alone must be much faster"
    );
    // The minimum-norm distribution: about 0.9 m/s^2 along a straight line (45 % of mu g).
    let min_norm = planned(
        &system,
        &path,
        ContactCondition::MinimumNorm { margin: 0.0 },
    );
    let a_eff = 4.0 * l / (min_norm.duration() * min_norm.duration());
    assert!(
        a_eff > 0.4 * 0.2 * g && a_eff < 0.5 * 0.2 * g,
        "minimum-norm: effective acceleration {a_eff} m/s^2"
    );
    // The tilting bound: the force within theta + atan(mu) of the normal, so the line's
    // bang-bang acceleration is g tan(theta + atan mu); at theta = 0 the circular cone's
    // force condition, which along a pyramid edge is the pyramid's.
    for theta_deg in [0.0_f64, 10.0] {
        let tilt = planned(
            &system,
            &path,
            ContactCondition::Tilting {
                max_tilt: theta_deg.to_radians(),
            },
        );
        let a = g * (theta_deg.to_radians() + 0.2_f64.atan()).tan();
        let t = 2.0 * (l / a).sqrt();
        assert!(
            (tilt.duration() - t).abs() < 0.01 * t,
            "tilt {theta_deg} deg: T {} vs 2 sqrt(L / (g tan(theta + atan mu))) = {t}",
            tilt.duration()
        );
    }
}

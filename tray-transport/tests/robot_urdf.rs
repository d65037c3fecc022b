//! URDF loading: the shipped model, a mixed-joint test arm, and one broken file per error case.

use std::path::PathBuf;

use nalgebra::{Isometry3, Matrix3, Vector3};
use tray_transport::robot::{
    iiwa14_tray, Chain, ChainError, FrameParent, JointKind, IIWA14_TRAY_URDF,
};

fn path(dir: &str, name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests")
        .join(dir)
        .join(name)
}

fn load_broken<const N: usize>(name: &str, base: &str, tip: &str) -> ChainError {
    match Chain::<N>::from_urdf_file(path("urdf_errors", name), base, tip) {
        Ok(_) => panic!("{name} loaded, but it is broken"),
        Err(e) => e,
    }
}

#[test]
fn shipped_model_has_the_reference_limits_and_frames() {
    let chain = iiwa14_tray().unwrap();
    let names: Vec<&str> = chain.joints().iter().map(|j| j.name.as_str()).collect();
    assert_eq!(
        names,
        ["joint_1", "joint_2", "joint_3", "joint_4", "joint_5", "joint_6", "joint_7"]
    );
    assert!(chain
        .joints()
        .iter()
        .all(|j| j.kind == JointKind::Revolute && j.damping == 0.5));
    let deg = std::f64::consts::PI / 180.0;
    let upper = [170.0, 120.0, 170.0, 120.0, 170.0, 120.0, 175.0];
    let velocity = [1.4835, 1.4835, 1.7453, 1.3090, 2.2689, 2.3562, 2.3562];
    let effort = [320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0];
    for k in 0..7 {
        assert!((chain.position_upper_limits()[k] - upper[k] * deg).abs() < 1e-12);
        assert!((chain.position_lower_limits()[k] + upper[k] * deg).abs() < 1e-12);
        assert_eq!(chain.velocity_limits()[k], velocity[k]);
        assert_eq!(chain.effort_limits()[k], effort[k]);
    }
    // link_7 (1.2 kg) carries the 1 kg tray; the massless frames add nothing.
    let last = chain.bodies()[6];
    assert!((last.mass - 2.2).abs() < 1e-12);
    // COM: (1.2 * 0.02 + 1.0 * (0.045 + 0.035 + 0.008)) / 2.2 along link_7's z.
    assert!((last.com - Vector3::new(0.0, 0.0, (1.2 * 0.02 + 0.088) / 2.2)).norm() < 1e-12);
    for (name, z) in [
        ("flange", 0.045),
        ("ft_sensor", 0.08),
        ("tray", 0.08),
        ("tray_surface", 0.096),
    ] {
        let f = chain.frame(chain.frame_id(name).unwrap());
        assert_eq!(f.parent, FrameParent::Body(6), "{name}");
        assert!(
            (f.placement.translation.vector - Vector3::new(0.0, 0.0, z)).norm() < 1e-15,
            "{name}"
        );
    }
    assert_eq!(
        chain.frame(chain.frame_id("link_0").unwrap()).parent,
        FrameParent::Base
    );

    // What the F/T sensor carries: the tray alone, 1 kg with its COM 8 mm above the sensor face.
    let carried = chain.rigid_subtree_inertia(chain.frame_id("ft_sensor").unwrap());
    assert_eq!(carried.mass, 1.0);
    assert!((carried.com - Vector3::new(0.0, 0.0, 0.008)).norm() < 1e-15);
    let (ixx, izz) = ((0.2f64.powi(2) + 0.016f64.powi(2)) / 12.0, 0.08 / 12.0);
    assert!(
        (carried.inertia - Matrix3::from_diagonal(&Vector3::new(ixx, ixx, izz))).amax() < 1e-15
    );
    // Everything fixed to link_7 is body 7.
    let body7 = chain.rigid_subtree_inertia(chain.frame_id("link_7").unwrap());
    assert!((body7.mass - last.mass).abs() < 1e-15 && (body7.com - last.com).norm() < 1e-15);
    assert!((body7.inertia - last.inertia).amax() < 1e-15);
    // Nothing is carried beyond the tray surface.
    assert_eq!(
        chain
            .rigid_subtree_inertia(chain.frame_id("tray_surface").unwrap())
            .mass,
        0.0
    );
    assert!(matches!(
        chain.frame_id("gripper"),
        Err(ChainError::UnknownFrame { .. })
    ));
}

#[test]
fn shipped_model_loads_from_string_and_sub_chains() {
    // A sub-chain ending at the flange: the tray beyond it is still carried by link_7.
    let to_flange = Chain::<7>::from_urdf_str(IIWA14_TRAY_URDF, "base", "flange").unwrap();
    assert!((to_flange.bodies()[6].mass - 2.2).abs() < 1e-12);
    // From link_2 to link_5: joints 3, 4, 5.
    let middle = Chain::<3>::from_urdf_str(IIWA14_TRAY_URDF, "link_2", "link_5").unwrap();
    let names: Vec<&str> = middle.joints().iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["joint_3", "joint_4", "joint_5"]);
}

#[test]
fn mixed_joint_arm_merges_fixed_links_and_ignores_moving_branches() {
    let chain =
        Chain::<3>::from_urdf_file(path("fixtures", "rpr_arm.urdf"), "world", "tip").unwrap();
    let j = chain.joints();
    assert_eq!(
        (j[0].kind, j[1].kind, j[2].kind),
        (
            JointKind::Revolute,
            JointKind::Prismatic,
            JointKind::Revolute
        )
    );
    // continuous: no position limits, no velocity/effort limits given.
    assert_eq!(j[0].limits.lower, f64::NEG_INFINITY);
    assert_eq!(j[0].limits.upper, f64::INFINITY);
    assert_eq!(j[0].limits.velocity, f64::INFINITY);
    assert_eq!(j[0].damping, 0.2);
    assert!((j[1].axis.into_inner() - Vector3::new(0.6, 0.0, 0.8)).norm() < 1e-15);
    assert_eq!((j[1].limits.lower, j[1].limits.upper), (-0.2, 0.3));
    // turret 3 + rail 1 | carriage 0 + elbow housing 0.8 | forearm 1.5 + tool 0.5 (finger ignored).
    let masses: Vec<f64> = chain.bodies().iter().map(|b| b.mass).collect();
    assert!(
        (masses[0] - 4.0).abs() < 1e-12
            && (masses[1] - 0.8).abs() < 1e-12
            && (masses[2] - 2.0).abs() < 1e-12
    );
    // The slide's placement folds in the fixed turret->rail joint.
    let expected = Isometry3::translation(0.0, 0.05, 0.2)
        * Isometry3::rotation(Vector3::new(0.0, 0.4, 0.0))
        * Isometry3::translation(0.0, 0.0, 0.1);
    assert!((j[1].placement.to_homogeneous() - expected.to_homogeneous()).norm() < 1e-14);
    assert_eq!(
        chain.frame(chain.frame_id("tool").unwrap()).parent,
        FrameParent::Body(2)
    );
    assert_eq!(
        chain.frame(chain.frame_id("pedestal").unwrap()).parent,
        FrameParent::Base
    );
    assert!(chain.frame_id("finger_link").is_err());
}

#[test]
fn wrong_degrees_of_freedom() {
    let e = Chain::<6>::from_urdf_str(IIWA14_TRAY_URDF, "base", "tray_surface").unwrap_err();
    assert!(
        matches!(
            e,
            ChainError::DofMismatch {
                expected: 6,
                found: 7,
                ..
            }
        ),
        "{e}"
    );
    assert!(
        e.to_string()
            .contains("has 7 moving joints, the chain expects 6"),
        "{e}"
    );
}

#[test]
fn unknown_base_or_tip() {
    let e = Chain::<7>::from_urdf_str(IIWA14_TRAY_URDF, "world", "tray_surface").unwrap_err();
    assert!(
        matches!(&e, ChainError::UnknownLink { role: "base", link } if link == "world"),
        "{e}"
    );
    let e = Chain::<7>::from_urdf_str(IIWA14_TRAY_URDF, "base", "gripper").unwrap_err();
    assert!(
        matches!(&e, ChainError::UnknownLink { role: "tip", link } if link == "gripper"),
        "{e}"
    );
}

#[test]
fn not_xml() {
    let e = load_broken::<2>("not_xml.urdf", "base", "link_2");
    assert!(matches!(e, ChainError::Parse(_)), "{e}");
}

#[test]
fn missing_link() {
    let e = load_broken::<2>("missing_link.urdf", "base", "link_2");
    assert!(
        matches!(&e, ChainError::MissingLink { joint, role: "child", link } if joint == "joint_2" && link == "link_9"),
        "{e}"
    );
    assert!(e.to_string().contains("joint `joint_2`"), "{e}");
}

#[test]
fn loop_with_two_parents() {
    let e = load_broken::<2>("loop_two_parents.urdf", "base", "link_2");
    assert!(
        matches!(&e, ChainError::KinematicLoop { link, .. } if link == "link_2"),
        "{e}"
    );
    assert!(
        e.to_string().contains("`joint_2`") && e.to_string().contains("`joint_3`"),
        "{e}"
    );
}

#[test]
fn loop_as_cycle_of_parents() {
    let e = load_broken::<2>("loop_cycle.urdf", "base", "link_2");
    assert!(
        matches!(&e, ChainError::KinematicLoop { link, .. } if link == "link_2"),
        "{e}"
    );
}

#[test]
fn branching_path() {
    let e = load_broken::<2>("branching_path.urdf", "arm_a", "arm_b");
    assert!(
        matches!(&e, ChainError::BranchingPath { junction, .. } if junction == "base"),
        "{e}"
    );
}

#[test]
fn no_path() {
    let e = load_broken::<2>("no_path.urdf", "base", "link_2");
    assert!(
        matches!(&e, ChainError::NoPath { tip, .. } if tip == "link_2"),
        "{e}"
    );
}

#[test]
fn unsupported_floating_joint() {
    let e = load_broken::<2>("unsupported_floating.urdf", "base", "link_2");
    assert!(
        matches!(&e, ChainError::UnsupportedJoint { joint, kind } if joint == "joint_2" && kind == "floating"),
        "{e}"
    );
}

#[test]
fn unsupported_planar_joint() {
    let e = load_broken::<2>("unsupported_planar.urdf", "base", "link_2");
    assert!(
        matches!(&e, ChainError::UnsupportedJoint { joint, kind } if joint == "joint_1" && kind == "planar"),
        "{e}"
    );
}

#[test]
fn zero_mass() {
    let e = load_broken::<2>("zero_mass.urdf", "base", "link_2");
    assert!(
        matches!(&e, ChainError::NonPositiveMass { link, mass } if link == "link_2" && *mass == 0.0),
        "{e}"
    );
}

#[test]
fn negative_mass() {
    let e = load_broken::<2>("negative_mass.urdf", "base", "link_2");
    assert!(
        matches!(&e, ChainError::NonPositiveMass { link, mass } if link == "link_1" && *mass == -2.0),
        "{e}"
    );
}

#[test]
fn inertia_not_positive_definite() {
    let e = load_broken::<2>("inertia_not_positive_definite.urdf", "base", "link_2");
    assert!(
        matches!(&e, ChainError::InertiaNotPositiveDefinite { link, min_eigenvalue }
            if link == "link_2" && (*min_eigenvalue + 0.09).abs() < 1e-12),
        "{e}"
    );
}

#[test]
fn limits_reversed() {
    let e = load_broken::<2>("limits_reversed.urdf", "base", "link_2");
    assert!(
        matches!(&e, ChainError::BadLimits { joint, .. } if joint == "joint_2"),
        "{e}"
    );
    assert!(
        e.to_string()
            .contains("lower position limit 1.5 is not below upper -1.5"),
        "{e}"
    );
}

#[test]
fn limits_negative_velocity() {
    let e = load_broken::<2>("limits_velocity.urdf", "base", "link_2");
    assert!(
        matches!(&e, ChainError::BadLimits { joint, .. } if joint == "joint_1"),
        "{e}"
    );
    assert!(
        e.to_string().contains("velocity limit must be positive"),
        "{e}"
    );
}

#[test]
fn limits_missing_on_prismatic_joint() {
    let e = load_broken::<2>("limits_missing.urdf", "base", "link_2");
    assert!(
        matches!(&e, ChainError::BadLimits { joint, .. } if joint == "joint_2"),
        "{e}"
    );
}

#[test]
fn zero_axis() {
    let e = load_broken::<2>("bad_axis.urdf", "base", "link_2");
    assert!(
        matches!(&e, ChainError::BadAxis { joint, .. } if joint == "joint_2"),
        "{e}"
    );
}

#[test]
fn joint_moving_no_mass() {
    let e = load_broken::<2>("massless_subtree.urdf", "base", "link_2");
    assert!(
        matches!(&e, ChainError::MasslessSubtree { joint } if joint == "joint_2"),
        "{e}"
    );
}

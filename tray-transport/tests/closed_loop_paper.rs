//! The paper's experiments in closed loop (torque mode, the paper's fixed-time tracking):
//! the rectangle (Fig. 4) and the lemniscate (Fig. 5) with the non-sliding MPC, and the
//! baseline without Lambda >= 0 at the speed factor where it slides.

mod common;

use common::{assert_joint_limits, assert_no_slip, fixed_time, simulate, SLIDING_SPEED};
use tray_transport::controller::{ControllerSettings, TraySystem};
use tray_transport::ik::level_start_configuration;
use tray_transport::object::Cuboid;
use tray_transport::sim::{SimulationSettings, TrajectoryKind};

#[test]
fn rectangle_keeps_the_object_in_place_and_tracks() {
    let (system, r) = simulate(
        TrajectoryKind::Rectangle,
        1.0,
        fixed_time(),
        SimulationSettings::default(),
    );
    assert_no_slip(&r);
    assert_joint_limits(&system, &r.rows);
    let s = &r.summary;
    assert_eq!(s.outcome.safety_final, "nominal", "{s:?}");
    // The constraint binds at the blended corners (Lambda -> 0, the error rises, as in
    // Fig. 4) and the error recovers on the straight sides.
    assert!(s.e_p_max_mm < 30.0 && s.e_p_rms_mm < 10.0, "{s:?}");
    assert!(s.e_o_max_deg < 3.0, "{s:?}");
    assert!(
        s.e_p_max_mm > 1.0,
        "the friction limit must bind on the rectangle"
    );
    // Pulling the nearly stretched arm in binds the elbow's velocity bound (as in Fig. 4).
    assert!(s.velocity_bound_active_share > 0.03, "{s:?}");
    let end = r.rows.last().unwrap();
    assert!(end.e_p < 1e-3, "end error {} m", end.e_p);
    assert!(s.slack_max < 1e-6, "slack {}", s.slack_max);
    // Lambda of the measured wrench in the true pyramids (the plant's Lambda): the
    // controller's Lambda margin absorbs its one-step prediction error at the corners.
    assert!(
        r.lambda_min_measured >= -1e-6,
        "plant Lambda {}",
        r.lambda_min_measured
    );
}

#[test]
fn lemniscate_binds_the_velocity_limits_without_slip() {
    let (system, r) = simulate(
        TrajectoryKind::Lemniscate,
        1.0,
        fixed_time(),
        SimulationSettings::default(),
    );
    assert_no_slip(&r);
    assert_joint_limits(&system, &r.rows);
    let s = &r.summary;
    assert!(s.velocity_bound_active_share > 0.05, "{s:?}");
    // No chattering while the bound binds (about 17 N/s with the bound at node 1).
    assert!(s.lambda_variation_rate_bound_active < 10.0, "{s:?}");
    assert!(s.e_p_max_mm < 20.0 && s.e_p_rms_mm < 5.0, "{s:?}");
    // Lambda of the measured wrench in the true pyramids (the plant's Lambda).
    assert!(
        r.lambda_min_measured >= -1e-6,
        "plant Lambda {}",
        r.lambda_min_measured
    );
}

/// The q-dot bound from node 2 on (the relative degree of q-dot to the jerk input) stops
/// the period-2 chattering that a bound at node 1 causes while joint 4 sits at its limit
/// (first binding phase of the lemniscate, 0.72-1.0 s).
#[test]
fn velocity_bound_from_node_two_does_not_chatter() {
    let sim = SimulationSettings {
        max_time: Some(1.1),
        ..SimulationSettings::default()
    };
    let run = |first| {
        let c = ControllerSettings {
            velocity_bound_first_stage: first,
            ..fixed_time()
        };
        simulate(TrajectoryKind::Lemniscate, 1.0, c, sim).1.summary
    };
    let (node1, node2) = (run(1), run(2));
    assert!(node1.velocity_bound_active_share > 0.1 && node2.velocity_bound_active_share > 0.1);
    assert!(
        node2.lambda_variation_rate_bound_active < 0.5 * node1.lambda_variation_rate_bound_active,
        "Lambda variation at the bound: node 2 {} N/s vs node 1 {} N/s",
        node2.lambda_variation_rate_bound_active,
        node1.lambda_variation_rate_bound_active
    );
}

#[test]
fn baseline_slides_where_the_non_sliding_mpc_does_not() {
    let baseline = ControllerSettings {
        non_sliding: false,
        ..fixed_time()
    };
    let (_, b) = simulate(
        TrajectoryKind::Rectangle,
        SLIDING_SPEED,
        baseline,
        SimulationSettings::default(),
    );
    assert!(b.summary.slip_events > 0, "baseline: {:?}", b.summary);
    assert!(b.summary.object_displacement_max_mm > 0.1);
    assert!(b.lambda_min_measured < -0.05);
    let (system, n) = simulate(
        TrajectoryKind::Rectangle,
        SLIDING_SPEED,
        fixed_time(),
        SimulationSettings::default(),
    );
    assert_no_slip(&n);
    assert_joint_limits(&system, &n.rows);
    // Keeping the object costs tracking: the baseline follows the path more closely.
    assert!(n.summary.e_p_max_mm > b.summary.e_p_max_mm);
}

#[test]
fn csv_waypoints_run_in_closed_loop() {
    // Absolute waypoints starting at the CSV start pose (the object in the start
    // configuration): a side step, a move in and up, back.
    let system = TraySystem::iiwa14(Cuboid::paper()).unwrap();
    let q0 = level_start_configuration(&system).unwrap();
    let p = system
        .object_pose(&mut system.workspace(), &q0)
        .translation
        .vector;
    let path = std::env::temp_dir().join(format!("tray_waypoints_{}.csv", std::process::id()));
    let mut text = String::from("t, x, y, z\n");
    for (t, dx, dy, dz) in [
        (0.0, 0.0, 0.0, 0.0),
        (1.0, 0.0, 0.1, 0.0),
        (2.0, -0.06, 0.1, 0.043),
        (3.0, 0.0, 0.0, 0.0),
    ] {
        text += &format!("{t}, {}, {}, {}\n", p.x + dx, p.y + dy, p.z + dz);
    }
    std::fs::write(&path, text).unwrap();
    let (system, r) = simulate(
        TrajectoryKind::Csv(path.clone()),
        1.0,
        fixed_time(),
        SimulationSettings::default(),
    );
    std::fs::remove_file(&path).unwrap();
    assert_no_slip(&r);
    assert_joint_limits(&system, &r.rows);
    assert!(r.summary.e_p_max_mm < 2.0, "{:?}", r.summary);
    // The path's 3 s and the 0.3 s of settling.
    assert_eq!(r.summary.outcome.completion_time_s, Some(3.0));
    let end = r.rows.last().unwrap().time + 0.008;
    assert!((end - 3.3).abs() <= 0.008, "the run ended at {end} s");
}

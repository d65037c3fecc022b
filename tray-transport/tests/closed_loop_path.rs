//! Path following with time scaling in closed loop: at commanded speeds the constraints
//! cannot meet the controller slows down along the path and finishes close to the
//! time-optimal planner's T_min, on the path, the object in place, at rest at the end; at
//! the nominal speed it keeps the nominal timing but where the joint velocities forbid it;
//! sharp corners; and the safety net, which stops a fixed-time run that cannot keep up
//! with the object still on the tray.

mod common;

use common::{assert_joint_limits, assert_no_slip, fixed_time, simulate};
use tray_transport::controller::ControllerSettings;
use tray_transport::sim::{FtDropout, RunResult, SimulationSettings, TrajectoryKind};

/// The shipped CSV path with two sharp corners.
fn zigzag() -> TrajectoryKind {
    TrajectoryKind::Csv(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/paths/zigzag.csv"),
    )
}

/// On the path (20 mm), completed at rest at the path's end.
fn assert_on_path_and_completed(r: &RunResult) {
    let s = &r.summary;
    let o = &s.outcome;
    assert!(o.completed && o.aborted.is_none(), "{o:?}");
    assert!(s.path_deviation_max_mm < 20.0, "{s:?}");
    assert!(
        o.end_position_error_mm < 2.0 && o.end_joint_speed < 0.01,
        "{o:?}"
    );
    assert_eq!(o.safety_final, "nominal", "{o:?}");
    assert_arrived_at_completion(r);
}

/// At the completion time the object is at the end pose (within the default
/// [`tray_transport::sim::Arrival`]'s 2 mm), and the path state crossed the path's end S at
/// speed rather than braking itself to rest before it (beyond S the path is at rest, so a
/// plan need not stop s).
fn assert_arrived_at_completion(r: &RunResult) {
    let t = r.summary.outcome.completion_time_s.unwrap();
    let end = r.rows.last().unwrap().p_o;
    // The row logged at t: the plant's state at the end of the interval that arrived.
    let row = r.rows.iter().find(|row| row.time >= t - 1e-9).unwrap();
    let d = (0..3).map(|i| (row.p_o[i] - end[i]).powi(2)).sum::<f64>();
    assert!(row.s >= r.path_length - 1e-6 && d.sqrt() <= 2e-3, "{row:?}");
    let crossing = r
        .rows
        .iter()
        .find(|row| row.s >= r.path_length - 1e-6)
        .unwrap();
    assert!(
        crossing.s_dot > 0.05,
        "the path state stopped before S: {crossing:?}"
    );
}

fn infeasible_speed_finishes_near_the_time_optimum(kind: TrajectoryKind) {
    let (system, r) = simulate(
        kind,
        3.0,
        ControllerSettings::default(),
        SimulationSettings::default(),
    );
    assert_no_slip(&r);
    assert_joint_limits(&system, &r.rows);
    assert_on_path_and_completed(&r);
    let o = &r.summary.outcome;
    let (t, t_min) = (o.completion_time_s.unwrap(), o.planner_t_min_s.unwrap());
    assert!(
        t > t_min * 0.999,
        "faster than the planner's optimum: {t} vs {t_min}"
    );
    assert!(o.planner_ratio.unwrap() < 1.15, "{o:?}");
    // The commanded speed is far beyond the planner's: the cap binds for most of the run.
    assert!(r.summary.binding_share.speed_cap > 0.5, "{:?}", r.summary);
}

#[test]
fn rectangle_at_three_times_the_speed_finishes_near_the_optimum() {
    infeasible_speed_finishes_near_the_time_optimum(TrajectoryKind::Rectangle);
}

#[test]
fn lemniscate_at_three_times_the_speed_finishes_near_the_optimum() {
    infeasible_speed_finishes_near_the_time_optimum(TrajectoryKind::Lemniscate);
}

/// A horizon of 40 ms (N = 5) sees less of the braking than the default 80 ms, yet every
/// path ends at its end at rest: the predicted path speed near S is bounded by the envelope
/// before the end, not at plans that have already arrived (which alternated with plans
/// stopping short, 4 ms of path time before S, for ever).
#[test]
fn a_short_horizon_still_reaches_the_end_of_every_path() {
    for kind in [
        TrajectoryKind::Rectangle,
        TrajectoryKind::Lemniscate,
        zigzag(),
    ] {
        let (_, r) = simulate(
            kind.clone(),
            2.0,
            ControllerSettings {
                horizon: 5,
                ..ControllerSettings::default()
            },
            SimulationSettings::default(),
        );
        assert_no_slip(&r);
        let o = &r.summary.outcome;
        assert!(o.completed, "{kind:?}: {o:?}");
        assert!(o.planner_ratio.unwrap() < 1.2, "{kind:?}: {o:?}");
        // The 40 ms horizon tracks more loosely (up to 29 mm from the path at corners, the
        // safety net slowing it): the arm is within 2 mm of the end pose and settling.
        assert!(
            o.end_position_error_mm < 2.0 && o.end_joint_speed < 0.05,
            "{kind:?}: {o:?}"
        );
    }
}

/// A CSV path is followed from its first waypoint, whatever the object: the arm starts
/// where the object's centre of mass is there. (A path shifted away from the shipped start,
/// or a taller object, whose centre of mass sits higher above the tray, used to start the
/// run off the path and fire the safety net at once.)
#[test]
fn a_csv_path_starts_at_its_first_waypoint() {
    use tray_transport::sim::Scenario;
    let dir = std::env::temp_dir().join(format!("tray-csv-start-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let shifted = dir.join("shifted.csv");
    let mut text = String::from("t, x, y, z\n");
    for i in 0..=20 {
        let t = 0.1 * i as f64;
        let u = t / 2.0;
        let smooth = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
        text += &format!("{t}, {}, {}, 0.90\n", 0.62, -0.05 + 0.1 * smooth);
    }
    std::fs::write(&shifted, text).unwrap();
    let size = nalgebra::Vector3::new(0.04, 0.04, 0.25);
    let tall = tray_transport::object::Cuboid::new(
        size,
        0.236,
        tray_transport::object::Cuboid::solid_inertia(&size, 0.236),
        0.2,
    )
    .unwrap();
    for (object, kind) in [
        (
            tray_transport::object::Cuboid::paper(),
            TrajectoryKind::Csv(shifted.clone()),
        ),
        (tall, zigzag()),
    ] {
        let system = tray_transport::controller::TraySystem::iiwa14(object).unwrap();
        let scenario = Scenario::new(&system, &kind).unwrap();
        let at = system.object_pose(&mut system.workspace(), &scenario.q_start);
        let first = tray_transport::trajectory::Trajectory::sample(&scenario.nominal, 0.0);
        assert!(
            (at.translation.vector - first.position).norm() < 1e-7,
            "{kind:?}: the object starts at {:?}, the path at {:?}",
            at.translation.vector,
            first.position
        );
        assert!(at.rotation.angle_to(&first.orientation) < 1e-7, "{kind:?}");
    }
    let (_, r) = simulate(
        TrajectoryKind::Csv(shifted),
        2.0,
        ControllerSettings::default(),
        SimulationSettings::default(),
    );
    assert_no_slip(&r);
    assert_on_path_and_completed(&r);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn sharp_corners_are_slowed_down_for() {
    let (system, r) = simulate(
        zigzag(),
        1.0,
        ControllerSettings::default(),
        SimulationSettings::default(),
    );
    assert_no_slip(&r);
    assert_joint_limits(&system, &r.rows);
    assert_on_path_and_completed(&r);
    let o = &r.summary.outcome;
    // The nominal 1.7 s are infeasible at the corners (about 6 m/s^2): the time-optimal
    // timing is longer, and the loop comes close to it.
    assert!(o.planner_t_min_s.unwrap() > 1.7 * 1.2, "{o:?}");
    assert!(o.planner_ratio.unwrap() < 1.15, "{o:?}");
}

/// At the nominal speed the path's timing is kept except where the references ask for
/// more joint velocity than the arm has (the rectangle's radial sides): there the
/// controller slows down, by about the planner's own estimate.
#[test]
fn nominal_speed_keeps_the_timing_where_the_limits_allow() {
    for (kind, nominal) in [
        (TrajectoryKind::Rectangle, 4.5),
        (TrajectoryKind::Lemniscate, 5.5),
    ] {
        let (system, r) = simulate(
            kind.clone(),
            1.0,
            ControllerSettings::default(),
            SimulationSettings::default(),
        );
        assert_no_slip(&r);
        assert_joint_limits(&system, &r.rows);
        assert_on_path_and_completed(&r);
        let o = &r.summary.outcome;
        let (t, commanded) = (o.completion_time_s.unwrap(), o.commanded_time_s.unwrap());
        assert!(t >= nominal && t < nominal * 1.1, "{kind:?}: {o:?}");
        assert!((t / commanded - 1.0).abs() < 0.03, "{kind:?}: {o:?}");
        assert!(r.summary.path_deviation_max_mm < 5.0, "{:?}", r.summary);
    }
}

/// The paper's fixed-time tracking of the lemniscate at 1.2 times its speed loses the
/// object without a safety net (the arm leaves the path and the tray flips): the net slows
/// the path down and brings the arm to rest with the object on the tray.
#[test]
fn the_safety_net_stops_a_fixed_time_run_that_cannot_keep_up() {
    let (_, r) = simulate(
        TrajectoryKind::Lemniscate,
        1.2,
        fixed_time(),
        SimulationSettings::default(),
    );
    assert_no_slip(&r);
    let s = &r.summary;
    let o = &s.outcome;
    assert!(o.aborted.is_none() && !o.object_fell_off, "{o:?}");
    assert!(o.safety_triggers.contains("tracking"), "{o:?}");
    assert!(s.tilt_max_deg < 5.0, "{s:?}");
    if !o.completed {
        assert_eq!(o.safety_final, "stopped", "{o:?}");
        assert!(o.end_joint_speed < 0.01, "{o:?}");
    }
}

/// F/T dropouts longer than the net's limit fire it; it slows down and recovers, and the
/// path is finished with the object in place.
#[test]
fn long_ft_dropouts_slow_down_and_recover() {
    let sim = SimulationSettings {
        ft_dropout: Some(FtDropout {
            period: 1.0,
            steps: 15,
        }),
        ..SimulationSettings::default()
    };
    let (_, r) = simulate(
        TrajectoryKind::Rectangle,
        1.0,
        ControllerSettings::default(),
        sim,
    );
    assert_no_slip(&r);
    let o = &r.summary.outcome;
    assert!(o.ft_dropouts >= 4 * 15, "{o:?}");
    assert!(o.safety_triggers.contains("ft_dropouts"), "{o:?}");
    assert!(o.completed, "{o:?}");
    assert!(
        r.rows.iter().any(|row| row.safety == 1),
        "never slowed down"
    );
}

//! Behaviour of the desired object trajectories: boundary conditions, continuity,
//! derivatives against finite differences, the paper's timing, speed scaling, CSV errors.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use tray_transport::trajectory::{
    CornerMode, DesiredTrajectory, Lemniscate, LemniscateParams, PoseSample, Rectangle,
    RectangleParams, TimeLaw, TimeScaled, Trajectory, TrajectoryError, WaypointTrajectory,
};

fn start_pose() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(0.6, -0.2, 0.8),
        UnitQuaternion::from_euler_angles(0.0, 0.0, 0.3),
    )
}

fn rectangle(mode: CornerMode) -> Rectangle {
    Rectangle::new(RectangleParams {
        start: start_pose(),
        side_a: 0.5,
        side_b: 0.4,
        yaw: 0.4,
        corner_mode: mode,
        ..RectangleParams::default()
    })
    .unwrap()
}

fn lemniscate() -> Lemniscate {
    Lemniscate::new(LemniscateParams {
        centre: Point3::new(0.5, 0.1, 0.9),
        normal: Vector3::new(0.3, 1.0, 0.0),
        ..LemniscateParams::default()
    })
    .unwrap()
}

const CSV: &str = "\
# t, position, orientation
t, x, y, z, qw, qx, qy, qz
0.5, 0.6, 0.0, 0.8, 1, 0, 0, 0
1.5, 0.7, 0.1, 0.8, 0.9950042, 0.0998334, 0, 0
2.0, 0.7, 0.2, 0.9, 0.9800666, 0, 0.1986693, 0
3.5, 0.5, 0.1, 0.8, 1, 0, 0, 0.2
";

fn waypoints() -> WaypointTrajectory {
    WaypointTrajectory::from_csv_reader(CSV.as_bytes(), "test.csv").unwrap()
}

fn all() -> Vec<(&'static str, DesiredTrajectory)> {
    vec![
        (
            "rectangle blended",
            DesiredTrajectory::Rectangle(rectangle(CornerMode::Blended)),
        ),
        (
            "rectangle rest-to-rest",
            DesiredTrajectory::Rectangle(rectangle(CornerMode::RestToRest)),
        ),
        ("lemniscate", DesiredTrajectory::Lemniscate(lemniscate())),
        ("waypoints", DesiredTrajectory::Waypoints(waypoints())),
    ]
}

fn rotation_rate(a: &PoseSample, b: &PoseSample, dt: f64) -> Vector3<f64> {
    (b.orientation * a.orientation.inverse()).scaled_axis() / dt
}

#[test]
fn paper_durations() {
    assert_eq!(rectangle(CornerMode::Blended).duration(), 4.5);
    assert_eq!(lemniscate().duration(), 5.5);
    assert!((waypoints().duration() - 3.0).abs() < 1e-12);
}

#[test]
fn start_and_end_at_rest() {
    for (name, traj) in all() {
        let d = traj.duration();
        for t in [0.0, d, -1.0, d + 1.0] {
            let s = traj.sample(t);
            assert!(s.velocity.norm() < 1e-9, "{name} t={t}: v={}", s.velocity);
            assert!(s.angular_velocity.norm() < 1e-9, "{name} t={t}");
        }
        assert_eq!(
            traj.sample(-1.0).position,
            traj.sample(0.0).position,
            "{name}"
        );
        assert_eq!(
            traj.sample(d + 1.0).position,
            traj.sample(d).position,
            "{name}"
        );
    }
    // Closed paths end where they start.
    for traj in [
        DesiredTrajectory::Rectangle(rectangle(CornerMode::Blended)),
        DesiredTrajectory::Lemniscate(lemniscate()),
    ] {
        let (a, b) = (traj.sample(0.0), traj.sample(traj.duration()));
        assert!((a.position - b.position).norm() < 1e-12);
        assert!(a.orientation.angle_to(&b.orientation) < 1e-12);
    }
    let r = rectangle(CornerMode::Blended);
    assert_eq!(r.sample(0.0).position, start_pose().translation.vector);
    assert!(r.sample(2.0).orientation.angle_to(&start_pose().rotation) < 1e-12);
    let l = lemniscate();
    assert!((l.sample(0.0).position - Vector3::new(0.5, 0.1, 0.9)).norm() < 1e-12);
}

#[test]
fn derivatives_are_finite_differences_and_continuous() {
    let h = 1e-5;
    for (name, traj) in all() {
        let d = traj.duration();
        let n = 600;
        let mut worst_jump = 0.0_f64;
        let mut prev = traj.sample(0.0);
        for k in 1..n {
            let t = d * k as f64 / n as f64 + 1.3e-4;
            let (a, c, b) = (traj.sample(t - h), traj.sample(t), traj.sample(t + h));
            let v_fd = (b.position - a.position) / (2.0 * h);
            let a_fd = (b.velocity - a.velocity) / (2.0 * h);
            let w_fd = rotation_rate(&a, &b, 2.0 * h);
            let al_fd = (b.angular_velocity - a.angular_velocity) / (2.0 * h);
            assert!((c.velocity - v_fd).norm() < 1e-6, "{name} t={t}");
            // The trapezoid's acceleration jumps at ramp ends: allow the one FD step there.
            let a_err = (c.acceleration - a_fd).norm();
            let tol = if a_err > 1e-3 && name.starts_with("rectangle") {
                c.acceleration.norm().max(a.acceleration.norm()) + b.acceleration.norm() + 1e-3
            } else {
                1e-3
            };
            assert!(a_err < tol, "{name} t={t}: {} vs {}", c.acceleration, a_fd);
            assert!((c.angular_velocity - w_fd).norm() < 1e-6, "{name} t={t}");
            assert!(
                (c.angular_acceleration - al_fd).norm() < 1e-3,
                "{name} t={t}"
            );
            // Continuity of position and velocity between consecutive samples.
            let dt = t - prev.time;
            worst_jump = worst_jump.max((c.position - prev.position).norm() / dt);
            assert!(
                (c.velocity - prev.velocity).norm() < 50.0 * dt,
                "{name}: velocity jumps at t={t}"
            );
            prev = c;
        }
        assert!(
            worst_jump < 2.0,
            "{name}: position jumps ({worst_jump} m/s)"
        );
    }
}

#[test]
fn rest_to_rest_rectangle_reaches_every_corner_at_rest() {
    let r = rectangle(CornerMode::RestToRest);
    let timing = r.side_timing();
    for (j, (start, dur)) in timing.iter().enumerate() {
        let s = r.sample(start + dur);
        assert!(
            (s.position - r.corners()[j + 1].coords).norm() < 1e-12,
            "corner {j}"
        );
        assert!(s.velocity.norm() < 1e-12);
    }
    let p = 2.0 * (0.5 + 0.4);
    assert!((r.cruise_speed() - p / (4.5 - 4.0 * 0.2)).abs() < 1e-12);
    // Sides along the yawed axes, tray stays level (constant orientation, horizontal plane).
    let c = r.corners();
    let ea = Vector3::new(0.4_f64.cos(), 0.4_f64.sin(), 0.0);
    assert!((c[1] - c[0] - ea * 0.5).norm() < 1e-12);
    for k in 0..=100 {
        let s = r.sample(4.5 * k as f64 / 100.0);
        assert!((s.position.z - 0.8).abs() < 1e-12);
    }
}

#[test]
fn blended_rectangle_cuts_corners_by_the_predicted_distance() {
    let r = rectangle(CornerMode::Blended);
    let (v, ta) = (r.cruise_speed(), 0.2);
    assert!((v - 1.8 / (4.5 - ta)).abs() < 1e-12);
    let timing = r.side_timing();
    for j in 0..3 {
        // Side j+1 starts t_a before side j ends: the transition lasts exactly t_a.
        assert!((timing[j + 1].0 - (timing[j].0 + timing[j].1 - ta)).abs() < 1e-12);
        let corner = r.corners()[j + 1].coords;
        let closest = (0..=2000)
            .map(|k| timing[j + 1].0 + ta * k as f64 / 2000.0)
            .map(|t| (r.sample(t).position - corner).norm())
            .fold(f64::INFINITY, f64::min);
        let predicted = 2.0_f64.sqrt() * v * ta / 8.0;
        assert!(
            (closest - predicted).abs() < 1e-6,
            "corner {j}: {closest} vs {predicted}"
        );
        // Speed never drops to zero through a via point: minimum v / sqrt(2) mid-transition.
        let mid = r.sample(timing[j + 1].0 + 0.5 * ta).velocity.norm();
        assert!((mid - v / 2.0_f64.sqrt()).abs() < 1e-9);
    }
}

#[test]
fn rectangle_peak_speed_and_acceleration_follow_the_trapezoid() {
    for mode in [CornerMode::Blended, CornerMode::RestToRest] {
        let r = rectangle(mode);
        let (mut vmax, mut amax) = (0.0_f64, 0.0_f64);
        for k in 0..=9000 {
            let s = r.sample(4.5 * k as f64 / 9000.0);
            vmax = vmax.max(s.velocity.norm());
            amax = amax.max(s.acceleration.norm());
        }
        let v = r.cruise_speed();
        assert!((vmax - v).abs() < 1e-9, "{mode:?}: {vmax} vs {v}");
        // Blended corner: both axes ramp at v / t_a simultaneously.
        let expected_a = match mode {
            CornerMode::Blended => 2.0_f64.sqrt() * v / 0.2,
            CornerMode::RestToRest => v / 0.2,
        };
        assert!(
            (amax - expected_a).abs() < 1e-9,
            "{mode:?}: {amax} vs {expected_a}"
        );
        // Peak speed reached on every side (cruise).
        for (start, dur) in r.side_timing() {
            let s = r.sample(start + 0.5 * dur);
            assert!((s.velocity.norm() - v).abs() < 1e-9);
        }
    }
}

#[test]
fn lemniscate_spans_its_size_in_its_plane_and_crosses_the_centre() {
    let l = lemniscate();
    let [eu, ev] = l.plane_axes();
    let n = Vector3::new(0.3, 1.0, 0.0).normalize();
    assert!(eu.dot(&n).abs() < 1e-12 && ev.dot(&n).abs() < 1e-12);
    assert!(eu.z.abs() < 1e-12, "e_u is horizontal");
    assert!(
        (ev - Vector3::z()).norm() < 1e-12,
        "vertical plane: e_v is up"
    );
    let centre = Vector3::new(0.5, 0.1, 0.9);
    let (mut umin, mut umax, mut vmin, mut vmax) = (0.0_f64, 0.0_f64, 0.0_f64, 0.0_f64);
    let mut crossings = 0;
    let mut was_positive = true;
    for k in 0..=20000 {
        let p = l.sample(5.5 * k as f64 / 20000.0).position - centre;
        assert!(p.dot(&n).abs() < 1e-12, "stays in the plane");
        let (u, v) = (p.dot(&eu), p.dot(&ev));
        umin = umin.min(u);
        umax = umax.max(u);
        vmin = vmin.min(v);
        vmax = vmax.max(v);
        // Sign changes of u away from the start and end (both at the centre).
        if (1..20000).contains(&k) && u.abs() > 1e-9 {
            if (u > 0.0) != was_positive {
                crossings += 1;
            }
            was_positive = u > 0.0;
        }
    }
    assert!((umax - umin - 0.6).abs() < 1e-4, "width {}", umax - umin);
    assert!((vmax - vmin - 0.3).abs() < 1e-4, "height {}", vmax - vmin);
    assert!((umax + umin).abs() < 1e-4, "symmetric lobes");
    assert_eq!(
        crossings, 1,
        "a figure-eight crosses the centre once between start and end"
    );
    // Half way along the spline the path is back at the centre.
    let m = tray_transport::trajectory::LEMNISCATE_CONTROL_POINTS as f64;
    assert!((l.point_at_parameter(0.5 * m).coords - centre).norm() < 1e-12);
    // The spline lies inside the convex hull of its control points: |u| <= max control |u|.
    let cp_umax = l
        .control_points()
        .iter()
        .map(|p| (p.coords - centre).dot(&eu).abs())
        .fold(0.0, f64::max);
    assert!(umax < cp_umax);
}

#[test]
fn lemniscate_peak_speed_matches_the_time_law() {
    let l = Lemniscate::new(LemniscateParams {
        time_law: TimeLaw::Quintic,
        ..LemniscateParams::default()
    })
    .unwrap();
    // At the quintic's peak rate (t = T/2) the path is at the centre crossing.
    let mid = l.sample(2.75);
    assert!(mid.position.norm() < 1e-12);
    let a = l.sample(2.75 - 1e-6).position;
    let b = l.sample(2.75 + 1e-6).position;
    assert!((mid.velocity.norm() - (b - a).norm() / 2e-6).abs() < 1e-5);
}

#[test]
fn speed_factor_scales_time_velocity_and_acceleration() {
    for (name, traj) in all() {
        let d = traj.duration();
        let fast = TimeScaled::new(traj.clone(), 2.0).unwrap();
        assert!((fast.duration() - d / 2.0).abs() < 1e-12, "{name}");
        for k in 0..=50 {
            let t = d * k as f64 / 50.0 + 1.7e-4;
            let (s, f) = (traj.sample(t), fast.sample(t / 2.0));
            assert!((s.position - f.position).norm() < 1e-12, "{name}");
            assert!((f.velocity - s.velocity * 2.0).norm() < 1e-12, "{name}");
            assert!(
                (f.acceleration - s.acceleration * 4.0).norm() < 1e-9,
                "{name}"
            );
            assert!((f.jerk - s.jerk * 8.0).norm() < 1e-7, "{name}");
            assert!((f.angular_velocity - s.angular_velocity * 2.0).norm() < 1e-12);
            assert!((f.angular_acceleration - s.angular_acceleration * 4.0).norm() < 1e-9);
            assert!((f.time - s.time / 2.0).abs() < 1e-12);
        }
    }
    assert!(TimeScaled::new(lemniscate(), 0.0).is_err());
    assert!(TimeScaled::new(lemniscate(), f64::NAN).is_err());
}

#[test]
fn waypoints_are_interpolated_through() {
    let w = waypoints();
    assert_eq!(w.times(), &[0.0, 1.0, 1.5, 3.0]);
    let expected = [
        (Vector3::new(0.6, 0.0, 0.8), [1.0, 0.0, 0.0, 0.0]),
        (
            Vector3::new(0.7, 0.1, 0.8),
            [0.9950042, 0.0998334, 0.0, 0.0],
        ),
        (
            Vector3::new(0.7, 0.2, 0.9),
            [0.9800666, 0.0, 0.1986693, 0.0],
        ),
        (Vector3::new(0.5, 0.1, 0.8), [1.0, 0.0, 0.0, 0.2]),
    ];
    for (t, (p, q)) in w.times().iter().zip(expected) {
        let s = w.sample(*t);
        assert!((s.position - p).norm() < 1e-12, "t={t}");
        let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]));
        assert!(s.orientation.angle_to(&q) < 1e-9, "t={t}");
    }
    // Without orientation columns the orientation is the identity.
    let p =
        WaypointTrajectory::from_csv_reader("X,Y,Z,T\n1,2,3,0\n2,2,3,1\n".as_bytes(), "p").unwrap();
    assert_eq!(p.sample(0.5).orientation, UnitQuaternion::identity());
    assert!((p.sample(0.5).position - Vector3::new(1.5, 2.0, 3.0)).norm() < 1e-12);
}

fn csv_err(text: &str) -> String {
    let e = WaypointTrajectory::from_csv_reader(text.as_bytes(), "path.csv").unwrap_err();
    e.to_string()
}

#[test]
fn csv_errors_name_file_line_column_and_problem() {
    let e = csv_err("t,x,y,z\n0,0,0,0\n1,0,abc,0\n");
    assert!(
        e.contains("path.csv:3") && e.contains("column 3 `y`") && e.contains("`abc`"),
        "{e}"
    );
    // Comment lines count: the line number is the file's.
    let e = csv_err("# a comment\nt,x,y,z\n# another\n0,0,0,0\n1,0,abc,0\n");
    assert!(e.contains("path.csv:5"), "{e}");
    let e = csv_err("t,x,y,z\n0,0,0,0\n1,0,,0\n");
    assert!(e.contains("path.csv:3") && e.contains("``"), "{e}");
    let e = csv_err("t,x,y,z\n0,0,0,0\n1,0,0,0\n1,1,0,0\n");
    assert!(
        e.contains("path.csv:4") && e.contains("column 1 `t`") && e.contains("not after"),
        "{e}"
    );
    let e = csv_err("t,x,z\n0,0,0\n1,0,0\n");
    assert!(e.contains("missing column `y`"), "{e}");
    let e = csv_err("t,x,y,z,speed\n0,0,0,0,1\n");
    assert!(e.contains("column 5 `speed`"), "{e}");
    // The header is the first line that is not a comment; a file without one names that line.
    let e = csv_err("# a circle\n\n0,0,0,0\n1,0,1,0\n");
    assert!(
        e.contains("path.csv:3") && e.contains("`0`") && e.contains("is the header"),
        "{e}"
    );
    let e = csv_err("# two\n# comments\nt,x,z\n0,0,0\n1,0,0\n");
    assert!(e.contains("path.csv:3: missing column `y`"), "{e}");
    let e = csv_err("t,x,y,z,qw,qx,qy\n0,0,0,0,1,0,0\n");
    assert!(e.contains("`qz` is missing"), "{e}");
    let e = csv_err("t,x,y,z\n0,0,0,0\n1,0,0\n");
    assert!(
        e.contains("path.csv:3") && e.contains("3 fields") && e.contains("4"),
        "{e}"
    );
    let e = csv_err("t,x,y,z\n0,0,0,0\n");
    assert!(e.contains("1 waypoint"), "{e}");
    let e = csv_err("t,x,y,z,qw,qx,qy,qz\n0,0,0,0,1,0,0,0\n1,0,0,0,0,0,0,0\n");
    assert!(e.contains("path.csv:3") && e.contains("norm"), "{e}");
    let e = csv_err("t,x,y,z\n0,0,0,inf\n1,0,0,0\n");
    assert!(e.contains("`inf`"), "{e}");
    match WaypointTrajectory::from_csv_path("/nonexistent/dir/w.csv") {
        Err(TrajectoryError::Io { source_name, .. }) => assert!(source_name.contains("w.csv")),
        other => panic!("expected an I/O error, got {other:?}"),
    }
}

#[test]
fn waypoint_vectors_must_agree_in_length() {
    let e =
        WaypointTrajectory::new(vec![0.0, 1.0, 2.0], vec![Vector3::zeros(); 2], None).unwrap_err();
    assert!(
        e.to_string()
            .contains("positions: 2 entries, but there are 3"),
        "{e}"
    );
    let e = WaypointTrajectory::new(
        vec![0.0, 1.0],
        vec![Vector3::zeros(); 2],
        Some(vec![UnitQuaternion::identity()]),
    )
    .unwrap_err();
    assert!(e.to_string().contains("orientations: 1 entries"), "{e}");
    let e = WaypointTrajectory::new(vec![0.0, 0.0], vec![Vector3::zeros(); 2], None).unwrap_err();
    assert!(matches!(e, TrajectoryError::NonMonotonicTime { .. }), "{e}");
}

#[test]
fn invalid_parameters_are_rejected() {
    let bad = |p: RectangleParams| Rectangle::new(p).is_err();
    let d = RectangleParams::default();
    assert!(bad(RectangleParams { side_a: 0.0, ..d }));
    assert!(bad(RectangleParams {
        duration: -1.0,
        ..d
    }));
    assert!(bad(RectangleParams {
        acceleration_time: 0.0,
        ..d
    }));
    // Sides too short to reach cruise speed within t_a.
    assert!(bad(RectangleParams { side_b: 0.01, ..d }));
    let l = LemniscateParams::default();
    assert!(Lemniscate::new(LemniscateParams {
        normal: Vector3::zeros(),
        ..l
    })
    .is_err());
    assert!(Lemniscate::new(LemniscateParams {
        height: f64::NAN,
        ..l
    })
    .is_err());
    // A horizontal plane is allowed (normal along z).
    assert!(Lemniscate::new(LemniscateParams {
        normal: Vector3::z(),
        ..l
    })
    .is_ok());
}

//! The tray tilting into the motion (`TrayOrientation::Tilting`): the tilt-limit rows are
//! the linearised tilt of the real kinematics, the tipping angle bounds the planner's
//! tilting condition, and in closed loop a tilting tray finishes the rectangle sooner than
//! the level tray's time-optimal bound allows, the object held and the tray level again at
//! the end.

mod common;

use common::{assert_joint_limits, assert_no_slip, simulate};
use nalgebra::Vector3;
use tray_transport::controller::ocp_reduced::{TiltLimit, TiltRows};
use tray_transport::controller::{
    rti_qp_solver, ContactForces, ControllerSettings, Formulation, JointVector, TrayMpc,
    TrayOrientation, TraySystem,
};
use tray_transport::object::{Cuboid, PaperContactModel};
use tray_transport::sim::{Scenario, SimulationSettings, TrajectoryKind};

/// The tilt vector t = e_z x n of the object frame at `q`.
fn tilt_vector(system: &TraySystem, q: &JointVector) -> [f64; 2] {
    let mut ws = system.workspace();
    let st = system.evaluate(&mut ws, q, &JointVector::zeros()).unwrap();
    let n = st.frame.placement.rotation * Vector3::z();
    [-n.y, n.x]
}

fn rows_at(system: &TraySystem, q: &JointVector) -> TiltRows {
    let mut ws = system.workspace();
    let st = system.evaluate(&mut ws, q, &JointVector::zeros()).unwrap();
    TiltRows::at(&st.frame, &std::array::from_fn(|i| q[i]))
}

#[test]
fn tilt_rows_are_the_linearised_tilt_of_the_kinematics() {
    let system = TraySystem::iiwa14(Cuboid::paper()).unwrap();
    let start = JointVector::from_column_slice(&tray_transport::ik::START_CONFIGURATION);
    // A level configuration and one tilted by turning the wrist.
    let tilted = start + JointVector::from_fn(|i, _| if i == 5 { 0.35 } else { 0.0 });
    for q0 in [start, tilted] {
        let rows = rows_at(&system, &q0);
        let t0 = tilt_vector(&system, &q0);
        let at = rows.tilt_vector(&std::array::from_fn(|i| q0[i]));
        assert!((at[0] - t0[0]).abs() < 1e-12 && (at[1] - t0[1]).abs() < 1e-12);
        for j in 0..7 {
            let h = 1e-6;
            let mut qp = q0;
            qp[j] += h;
            let mut qm = q0;
            qm[j] -= h;
            let (tp, tm) = (tilt_vector(&system, &qp), tilt_vector(&system, &qm));
            let lin_p = rows.tilt_vector(&std::array::from_fn(|i| qp[i]));
            let lin_m = rows.tilt_vector(&std::array::from_fn(|i| qm[i]));
            for r in 0..2 {
                let fd = (tp[r] - tm[r]) / (2.0 * h);
                let lin = (lin_p[r] - lin_m[r]) / (2.0 * h);
                assert!((fd - lin).abs() < 1e-6, "joint {j} row {r}: {fd} vs {lin}");
            }
        }
    }
    assert!(tilt_vector(&system, &tilted)[0].hypot(tilt_vector(&system, &tilted)[1]) > 0.1);

    // The octagon: no direction passes the limit, none is held below cos(pi/8) of it.
    let limit = TiltLimit::new(30f64.to_radians());
    let r = 30f64.to_radians().sin();
    for k in 0..64 {
        let phi = k as f64 * std::f64::consts::TAU / 64.0;
        let (c, s) = (phi.cos(), phi.sin());
        assert!(!limit.contains(&[1.001 * r * c, 1.001 * r * s], 0.0));
        let inner = r * (std::f64::consts::PI / 8.0).cos();
        assert!(limit.contains(&[0.999 * inner * c, 0.999 * inner * s], 0.0));
    }
}

#[test]
fn the_tipping_angle_is_the_support_over_the_height() {
    let paper = Cuboid::paper();
    let c = PaperContactModel::new(&paper).unwrap();
    // 60 x 60 x 70 mm: 30 mm to the edge, 35 mm high.
    assert!((c.tipping_angle() - (0.030f64).atan2(0.035)).abs() < 1e-12);
    let size = Vector3::new(0.040, 0.060, 0.250);
    let tall = Cuboid::new(size, 0.236, Cuboid::solid_inertia(&size, 0.236), 0.2).unwrap();
    let c = PaperContactModel::new(&tall).unwrap();
    assert!((c.tipping_angle() - (0.020f64).atan2(0.125)).abs() < 1e-12);
}

#[test]
fn tilting_needs_the_reduced_ocp_and_a_limit_below_90_degrees() {
    let paper = ControllerSettings {
        orientation: TrayOrientation::tilting(0.5),
        ..ControllerSettings::default()
    };
    assert_eq!(paper.validate().unwrap_err().name, "orientation");
    let flat = ControllerSettings {
        formulation: Formulation::Reduced,
        orientation: TrayOrientation::tilting(1.7),
        ..ControllerSettings::default()
    };
    assert_eq!(flat.validate().unwrap_err().name, "orientation.max_tilt");
    let mut loose = TrayOrientation::tilting(0.5);
    if let TrayOrientation::Tilting(t) = &mut loose {
        t.rest_weight = 0.0;
    }
    let loose = ControllerSettings {
        formulation: Formulation::Reduced,
        orientation: loose,
        ..ControllerSettings::default()
    };
    assert_eq!(
        loose.validate().unwrap_err().name,
        "orientation.rest_weight"
    );
}

/// Rectangle at x3: faster than the level tray's T_min with the same pyramids (the object
/// wrench in the contact wrench cone), the tray tilted by several degrees, never past its
/// limit, no slip, on the path, and level again when the path ends.
#[test]
fn a_tilting_tray_beats_the_level_trays_time_optimum() {
    let level = ControllerSettings {
        formulation: Formulation::Reduced,
        contact_forces: ContactForces::NullSpace,
        ..ControllerSettings::default()
    };
    let max_tilt = 30f64.to_radians();
    let tilting = ControllerSettings {
        orientation: TrayOrientation::tilting(max_tilt),
        ..level
    };
    let (system, r) = simulate(
        TrajectoryKind::Rectangle,
        3.0,
        tilting,
        SimulationSettings::default(),
    );
    assert_no_slip(&r);
    assert_joint_limits(&system, &r.rows);
    let o = &r.summary.outcome;
    assert!(o.completed && !o.object_fell_off, "{o:?}");
    assert_eq!(o.solver_failures, 0);
    let t = o.completion_time_s.unwrap();
    let s = &r.summary;
    assert!(s.path_deviation_max_mm < 20.0, "{s:?}");
    assert!(
        s.tilt_max_deg > 5.0 && s.tilt_max_deg < max_tilt.to_degrees(),
        "{s:?}"
    );
    let end = r.rows.last().unwrap();
    assert!(end.tilt < 5f64.to_radians(), "tilt at the end {}", end.tilt);

    // The level tray's T_min with the true pyramids: the object wrench anywhere in the
    // contact wrench cone, no margin (the controller's own planner keeps its margin inside
    // every face, which is slower).
    let exact = ControllerSettings {
        lambda_margin: 0.0,
        ..level
    };
    let Scenario { q_start, nominal } = Scenario::new(&system, &TrajectoryKind::Rectangle).unwrap();
    let mpc = TrayMpc::along(&system, &nominal, &q_start, exact, rti_qp_solver).unwrap();
    let t_level = mpc.reference().profile().duration();
    assert!(
        t < t_level,
        "{t} s against the level tray's T_min {t_level} s"
    );
}

/// The zigzag at x4: its first corner comes 0.3 s of path after the start, while the path
/// state is still far below its reference. The tilt reference leans into the motion the plan
/// has, not the reference's (which asked for 14 deg at s-dot 0.2, overshot the corner by 36 mm
/// and let the object slip): held, on the path, faster than the level tray.
#[test]
fn a_tilting_tray_takes_the_zigzag_at_four_times_its_speed() {
    let zigzag = TrajectoryKind::Csv(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/paths/zigzag.csv"),
    );
    let tilting = ControllerSettings {
        formulation: Formulation::Reduced,
        contact_forces: ContactForces::NullSpace,
        orientation: TrayOrientation::tilting(30f64.to_radians()),
        ..ControllerSettings::default()
    };
    let (system, r) = simulate(zigzag.clone(), 4.0, tilting, SimulationSettings::default());
    assert_no_slip(&r);
    assert_joint_limits(&system, &r.rows);
    let o = &r.summary.outcome;
    assert!(o.completed && !o.object_fell_off, "{o:?}");
    assert!(r.summary.path_deviation_max_mm < 20.0, "{:?}", r.summary);
    let level = ControllerSettings {
        orientation: TrayOrientation::Level,
        ..tilting
    };
    let (_, l) = simulate(zigzag, 4.0, level, SimulationSettings::default());
    let (t, t_level) = (
        o.completion_time_s.unwrap(),
        l.summary.outcome.completion_time_s.unwrap(),
    );
    assert!(t < t_level, "{t} s tilting against {t_level} s level");
}

/// The tilt reference puts the tray normal along the force the tray applies to the object
/// in the reference motion, n = f / |f| (the tilt vector t = e_z x n, so n_xy = (t_y, -t_x)),
/// level at rest, and never longer than the bound it is given.
#[test]
fn the_tilt_reference_leans_the_normal_along_the_force() {
    let system = TraySystem::iiwa14(Cuboid::paper()).unwrap();
    let settings = ControllerSettings {
        formulation: Formulation::Reduced,
        contact_forces: ContactForces::NullSpace,
        orientation: TrayOrientation::tilting(30f64.to_radians()),
        ..ControllerSettings::default()
    };
    let Scenario { q_start, nominal } =
        Scenario::new(&system, &TrajectoryKind::Lemniscate).unwrap();
    let mpc = TrayMpc::along(&system, &nominal, &q_start, settings, rti_qp_solver).unwrap();
    let reference = mpc.reference();
    let path = reference.path();
    for (s, sd, sdd) in [(0.8, 1.5, 2.0), (2.3, 2.5, -4.0), (5.2, 2.0, -1.0)] {
        let t = reference.tilt_reference(s, sd, sdd, 1.0, 1.0);
        let f_o = path.dynamics().sample(s).wrench(sd, sdd);
        let f = path.geometry().pose(s).rotation * Vector3::new(f_o[0], f_o[1], f_o[2]);
        let n = f / f.norm();
        assert!(
            (t[1] - n.x).abs() < 1e-12 && (-t[0] - n.y).abs() < 1e-12,
            "{t:?} {n:?}"
        );
        // Half the alignment, half the lean; a bound scales it down.
        let h = reference.tilt_reference(s, sd, sdd, 0.5, 1.0);
        assert!((h[0] - 0.5 * t[0]).abs() < 1e-12 && (h[1] - 0.5 * t[1]).abs() < 1e-12);
        let c = reference.tilt_reference(s, sd, sdd, 1.0, 0.01);
        assert!((c[0].hypot(c[1]) - 0.01).abs() < 1e-12, "{c:?}");
    }
    let rest = reference.tilt_reference(2.0, 0.0, 0.0, 1.0, 1.0);
    assert!(rest[0].hypot(rest[1]) < 1e-9, "{rest:?}");
}

/// A path the shipped ones do not resemble: five waypoints with sharp turns every 0.25-0.5 s
/// of nominal time (one of a batch of random paths near the start pose), the tall object,
/// three times the speed. The tilting bound the reference follows does not see the tilted
/// arm's joint speeds; a plan that followed it closely (a path-speed weight of 30) left the
/// path by 36 mm here and let a corner unload. Held, on the path, at the path's end at rest.
#[test]
fn a_tilting_tray_keeps_a_tall_object_on_a_path_with_sharp_turns() {
    let dir = std::env::temp_dir().join(format!("tilt_sharp_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("sharp.csv");
    std::fs::write(
        &csv,
        "t, x, y, z\n\
         0.000, 0.695469, 0.000000, 0.932604\n\
         0.250, 0.681325, 0.036028, 0.915746\n\
         0.535, 0.674506, -0.029674, 0.888995\n\
         0.936, 0.586552, -0.073509, 0.869888\n\
         1.470, 0.512959, -0.184952, 0.867808\n\
         1.720, 0.484231, -0.158121, 0.873217\n",
    )
    .unwrap();
    let settings = ControllerSettings {
        formulation: Formulation::Reduced,
        contact_forces: ContactForces::NullSpace,
        orientation: TrayOrientation::tilting(30f64.to_radians()),
        parameter_mode: tray_transport::controller::ParameterMode::StageVarying,
        ..ControllerSettings::default()
    };
    let (system, r) = common::simulate_object(
        common::tall_object(),
        TrajectoryKind::Csv(csv),
        3.0,
        settings,
        SimulationSettings::default(),
        rti_qp_solver,
    );
    let _ = std::fs::remove_dir_all(&dir);
    assert_no_slip(&r);
    assert_joint_limits(&system, &r.rows);
    let s = &r.summary;
    assert!(
        s.outcome.completed && s.path_deviation_max_mm < 20.0,
        "{s:?}"
    );
}

//! Contact forces free in the null space of G F-hat (`ContactForces::NullSpace`): the
//! contact rows of the reduced OCP are the faces of the contact wrench cone, so a wrench
//! passes exactly when some Lambda >= 0 carries it, whatever its minimum-norm
//! distribution; and in closed loop at three times the nominal speed the controller uses
//! that freedom: faster than the minimum-norm planner's T_min allows, the object held.

mod common;

use common::{assert_joint_limits, assert_no_slip, simulate, simulate_object};
use nalgebra::{SVector, Vector6};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tray_transport::controller::ocp_reduced::{ContactRowMap, RowLayout, NC};
use tray_transport::controller::{ConeEdges, ContactForces, ControllerSettings, Formulation};
use tray_transport::object::{ContactModel8, Cuboid, PaperContactModel};
use tray_transport::sim::{SimulationSettings, TrajectoryKind};

fn contacts() -> PaperContactModel {
    PaperContactModel::new(&Cuboid::paper()).unwrap()
}

#[test]
fn minimum_norm_rows_are_lambda_itself() {
    let c = contacts();
    let rows = ContactRowMap::new(ContactForces::MinimumNorm, ConeEdges::Four, &c, 0.005).unwrap();
    assert_eq!(rows.used(), 16);
    let lambda: [f64; 16] = std::array::from_fn(|i| (i as f64 * 0.7).sin());
    let r = rows.apply(&lambda);
    for i in 0..NC {
        let want = if i < 16 { lambda[i] } else { 0.0 };
        assert_eq!(r[i], want);
        let lb = if i < 16 { 0.005 } else { f64::NEG_INFINITY };
        assert_eq!(rows.lower()[i], lb);
    }
}

/// Row values `R Lambda` of the minimum-norm distribution of `w`.
fn cone_rows(rows: &ContactRowMap, c: &PaperContactModel, w: &Vector6<f64>) -> Vec<f64> {
    let l = c.lambda_from_wrench(w);
    let l: [f64; 16] = std::array::from_fn(|i| l[i]);
    rows.apply(&l)[..rows.used()].to_vec()
}

#[test]
fn cone_rows_pass_exactly_the_wrenches_some_non_negative_lambda_carries() {
    let c = contacts();
    let rows = ContactRowMap::new(ContactForces::NullSpace, ConeEdges::Four, &c, 0.0).unwrap();
    assert!(
        rows.used() > 16 && rows.used() <= NC,
        "{} faces",
        rows.used()
    );
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut min_norm_negative = 0;
    for _ in 0..2000 {
        // A wrench some Lambda >= 0 carries: inside (or on) the cone.
        let lambda: SVector<f64, 16> =
            SVector::from_fn(|_, _| rng.random_range(0.0..1.0_f64).powi(3) * 5.0);
        let w = c.grasp_edges() * lambda;
        let r = cone_rows(&rows, &c, &w);
        let scale = 1.0 + w.norm();
        assert!(
            r.iter().all(|&v| v >= -1e-9 * scale),
            "a carried wrench fails a face: {r:?}"
        );
        if c.lambda_from_wrench(&w).min() < 0.0 {
            min_norm_negative += 1;
        }
    }
    // The freedom is real: many of these wrenches have a negative minimum-norm component,
    // which the paper's condition would reject.
    assert!(min_norm_negative > 200, "{min_norm_negative} of 2000");

    // Wrenches no Lambda >= 0 carries fail a face: pulling the object up, and a horizontal
    // force beyond mu times the weight.
    let weight = Vector6::new(0.0, 0.0, 10.0, 0.0, 0.0, 0.0);
    let up = Vector6::new(0.0, 0.0, -1.0, 0.0, 0.0, 0.0);
    let mu = Cuboid::paper().friction_coefficient();
    let sideways = weight + Vector6::new(2.0 * mu * 10.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for w in [up, sideways] {
        let r = cone_rows(&rows, &c, &w);
        assert!(
            r.iter().any(|&v| v < -1e-6),
            "{w:?} passes every face: {r:?}"
        );
    }
    // The object at rest passes with room on every face.
    let r = cone_rows(&rows, &c, &weight);
    assert!(r.iter().all(|&v| v > 1e-3), "{r:?}");
}

/// The eight-edge pyramids' rows: every wrench the four-edge pyramids carry passes them (the
/// pyramids of four edges lie inside those of eight), every wrench the eight-edge ones carry
/// passes, and some of those fail the four-edge rows: the friction between two edges of four.
#[test]
fn eight_edge_rows_pass_what_eight_edge_pyramids_carry_and_more_than_four() {
    let c = contacts();
    let four = ContactRowMap::new(ContactForces::NullSpace, ConeEdges::Four, &c, 0.0).unwrap();
    let eight = ContactRowMap::new(ContactForces::NullSpace, ConeEdges::Eight, &c, 0.0).unwrap();
    assert_eq!(eight.layout(), RowLayout::EIGHT_EDGES);
    assert!(
        eight.used() > four.used() && eight.used() <= RowLayout::EIGHT_EDGES.nc,
        "{} faces",
        eight.used()
    );
    assert!(eight.lower()[eight.used()..]
        .iter()
        .all(|&v| v == f64::NEG_INFINITY));
    let c8 = ContactModel8::like(&c);
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let mut beyond_four = 0;
    for _ in 0..2000 {
        let l4: SVector<f64, 16> =
            SVector::from_fn(|_, _| rng.random_range(0.0..1.0_f64).powi(3) * 5.0);
        let w = c.grasp_edges() * l4;
        let r = cone_rows(&eight, &c, &w);
        assert!(r.iter().all(|&v| v >= -1e-9 * (1.0 + w.norm())), "{r:?}");
        // Every contact pushing mostly along one edge: a force at the friction limit.
        let edge = rng.random_range(0..8);
        let l8: SVector<f64, 32> = SVector::from_fn(|i, _| {
            let base = if i % 8 == edge { 1.0 } else { 0.0 };
            base + rng.random_range(0.0..0.1_f64)
        });
        let w = c8.grasp_edges() * l8;
        let r = cone_rows(&eight, &c, &w);
        assert!(r.iter().all(|&v| v >= -1e-9 * (1.0 + w.norm())), "{r:?}");
        if cone_rows(&four, &c, &w).iter().any(|&v| v < -1e-9) {
            beyond_four += 1;
        }
    }
    // The edges between the four-edge pyramid's (half of them) leave it.
    assert!(beyond_four > 500, "{beyond_four} of 2000");
    // A horizontal force at mu cos(pi/8) of the weight along a diagonal: beyond the
    // four-edge pyramids' mu cos(pi/4) there, inside the eight-edge ones.
    let mu = Cuboid::paper().friction_coefficient();
    let f = 0.9 * mu * (std::f64::consts::PI / 8.0).cos() * 10.0 / 2f64.sqrt();
    let diagonal = Vector6::new(f, f, 10.0, 0.0, 0.0, 0.0);
    assert!(cone_rows(&eight, &c, &diagonal).iter().all(|&v| v > 0.0));
    assert!(cone_rows(&four, &c, &diagonal).iter().any(|&v| v < 0.0));
    // The minimum-norm rows are the four-edge Lambda: eight edges need the null space.
    assert!(ContactRowMap::new(ContactForces::MinimumNorm, ConeEdges::Eight, &c, 0.0).is_err());
    let bad = ControllerSettings {
        formulation: Formulation::Reduced,
        cone_edges: ConeEdges::Eight,
        ..ControllerSettings::default()
    };
    assert_eq!(bad.validate().unwrap_err().name, "cone_edges");
}

/// With eight-edge pyramids the controller finishes the rectangle at x3 faster than the
/// four-edge controller's own optimum (its T_min with the same margin) allows.
#[test]
fn eight_edge_pyramids_finish_faster_than_four_edge_ones_can() {
    let settings = |cone_edges| ControllerSettings {
        formulation: Formulation::Reduced,
        contact_forces: ContactForces::NullSpace,
        cone_edges,
        ..ControllerSettings::default()
    };
    let run = |edges| {
        simulate(
            TrajectoryKind::Rectangle,
            3.0,
            settings(edges),
            SimulationSettings::default(),
        )
    };
    let (system, r8) = run(ConeEdges::Eight);
    assert_no_slip(&r8);
    assert_joint_limits(&system, &r8.rows);
    let o = &r8.summary.outcome;
    assert!(o.completed && !o.object_fell_off, "{o:?}");
    assert_eq!(o.solver_failures, 0);
    let t = o.completion_time_s.unwrap();
    assert!(t <= 1.15 * o.planner_t_min_s.unwrap(), "{o:?}");
    assert!(r8.summary.path_deviation_max_mm < 20.0, "{:?}", r8.summary);
    let (_, r4) = run(ConeEdges::Four);
    let t_min_four = r4.summary.outcome.planner_t_min_s.unwrap();
    assert!(t < t_min_four, "{t} s, the four-edge T_min {t_min_four} s");
}

#[test]
fn null_space_forces_need_the_reduced_ocp() {
    let bad = ControllerSettings {
        contact_forces: ContactForces::NullSpace,
        formulation: Formulation::Paper,
        ..ControllerSettings::default()
    };
    let err = bad.validate().unwrap_err();
    assert_eq!(err.name, "contact_forces");
    let ok = ControllerSettings {
        contact_forces: ContactForces::NullSpace,
        formulation: Formulation::Reduced,
        ..ControllerSettings::default()
    };
    ok.validate().unwrap();
}

#[test]
fn null_space_forces_finish_faster_than_the_minimum_norm_optimum_allows() {
    let null_space = ControllerSettings {
        formulation: Formulation::Reduced,
        contact_forces: ContactForces::NullSpace,
        ..ControllerSettings::default()
    };
    let (system, r) = simulate(
        TrajectoryKind::Rectangle,
        3.0,
        null_space,
        SimulationSettings::default(),
    );
    assert_no_slip(&r);
    assert_joint_limits(&system, &r.rows);
    let o = &r.summary.outcome;
    assert!(o.completed && !o.object_fell_off, "{o:?}");
    assert_eq!(o.solver_failures, 0);
    let t = o.completion_time_s.unwrap();
    let t_min = o.planner_t_min_s.unwrap();
    assert!(
        t <= 1.15 * t_min,
        "{t} s against the cone's T_min {t_min} s"
    );
    assert!(r.summary.path_deviation_max_mm < 20.0, "{:?}", r.summary);

    // The minimum-norm condition's own optimum is slower than the run.
    let (_, m) = simulate(
        TrajectoryKind::Rectangle,
        3.0,
        ControllerSettings {
            formulation: Formulation::Reduced,
            ..ControllerSettings::default()
        },
        SimulationSettings::default(),
    );
    let t_min_norm = m.summary.outcome.planner_t_min_s.unwrap();
    assert!(t < t_min_norm, "{t} s, minimum-norm T_min {t_min_norm} s");
}

/// A tall object (40 x 40 x 250 mm, the paper's mass): it would tip at a/g = 0.16, before it
/// slides at mu = 0.2, so the cone's moment faces bind, not its force faces. The plant's
/// check on the true cones needs a non-negative normal force at every corner, so a corner
/// lifting is a failed check: no slip event means no tip.
#[test]
fn a_tall_object_does_not_tip() {
    let settings = ControllerSettings {
        formulation: Formulation::Reduced,
        contact_forces: ContactForces::NullSpace,
        ..ControllerSettings::default()
    };
    let (system, r) = simulate_object(
        common::tall_object(),
        TrajectoryKind::Rectangle,
        3.0,
        settings,
        SimulationSettings::default(),
        tray_transport::controller::rti_qp_solver,
    );
    assert_no_slip(&r);
    assert_joint_limits(&system, &r.rows);
    let o = &r.summary.outcome;
    assert!(o.completed && !o.object_fell_off, "{o:?}");
    assert!(r.summary.slip_margin_min > 0.0, "{:?}", r.summary);
    let t = o.completion_time_s.unwrap();
    assert!(t <= 1.15 * o.planner_t_min_s.unwrap(), "{o:?}");
}

//! Agreement with Pinocchio on the shipped iiwa 14 + tray model (fixture written by
//! `tools/pinocchio_reference.py`; no Python needed here).

use nalgebra::{DMatrix, Isometry3, Matrix3, SVector, Vector3};
use serde_json::Value;
use tray_transport::robot::{iiwa14_tray, Chain, Workspace, IIWA14_DOF};

const N: usize = IIWA14_DOF;
const TOL: f64 = 1e-9;
const FIXTURE: &str = include_str!("fixtures/pinocchio_iiwa14.json");

fn vector(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

fn matrix(v: &Value) -> DMatrix<f64> {
    let rows: Vec<Vec<f64>> = v.as_array().expect("rows").iter().map(vector).collect();
    DMatrix::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
}

fn svec(v: &Value) -> SVector<f64, N> {
    SVector::from_column_slice(&vector(v))
}

fn assert_close(what: &str, case: usize, ours: &DMatrix<f64>, reference: &DMatrix<f64>) {
    assert_eq!(ours.shape(), reference.shape(), "{what}: shape");
    let err = (ours - reference).abs().max();
    assert!(
        err <= TOL,
        "case {case}: {what} differs from Pinocchio by {err:e}\nours {ours}\npinocchio {reference}"
    );
}

fn dm<const R: usize, const C: usize>(m: &nalgebra::SMatrix<f64, R, C>) -> DMatrix<f64> {
    DMatrix::from_column_slice(R, C, m.as_slice())
}

fn assert_pose(what: &str, case: usize, ours: &Isometry3<f64>, reference: &Value) {
    let t = Vector3::from_column_slice(&vector(&reference["translation"]));
    let r = matrix(&reference["rotation"]);
    let r = Matrix3::from_fn(|i, j| r[(i, j)]);
    assert_close(
        &format!("{what} translation"),
        case,
        &dm(&ours.translation.vector),
        &dm(&t),
    );
    assert_close(
        &format!("{what} rotation"),
        case,
        &dm(ours.rotation.to_rotation_matrix().matrix()),
        &dm(&r),
    );
}

fn setup() -> (Chain<N>, Workspace<N>, Value) {
    let chain = iiwa14_tray().expect("shipped URDF loads");
    let ws = chain.workspace();
    let fixture: Value = serde_json::from_str(FIXTURE).expect("fixture parses");
    assert_eq!(fixture["cases"].as_array().map(Vec::len), Some(10));
    (chain, ws, fixture)
}

#[test]
fn gravity_matches() {
    let (chain, _, fixture) = setup();
    let g = Vector3::from_column_slice(&vector(&fixture["gravity"]));
    assert_eq!(chain.gravity_acceleration(), g);
}

#[test]
fn kinematics_matches_pinocchio() {
    let (chain, mut ws, fixture) = setup();
    let tray = chain.frame_id("tray_surface").unwrap();
    let offset_v = Vector3::from_column_slice(&vector(&fixture["object_com_offset"]));
    let offset = Isometry3::translation(offset_v.x, offset_v.y, offset_v.z);
    for (c, case) in fixture["cases"].as_array().unwrap().iter().enumerate() {
        let (q, qd) = (svec(&case["q"]), svec(&case["qd"]));
        let poses = *chain.forward_kinematics(&mut ws, &q);
        for (k, reference) in case["joint_placements"]
            .as_array()
            .unwrap()
            .iter()
            .enumerate()
        {
            assert_pose(
                &format!("joint {} placement", k + 1),
                c,
                &poses[k],
                reference,
            );
        }
        for (name, off) in [
            ("tray_surface", Isometry3::identity()),
            ("object_com", offset),
        ] {
            let f = &case["frames"][name];
            let pose = chain.frame_placement(&mut ws, &q, tray, &off);
            assert_pose(&format!("{name} placement"), c, &pose, &f["placement"]);
            let j = chain.frame_jacobian(&mut ws, &q, tray, &off);
            assert_close(
                &format!("{name} jacobian"),
                c,
                &dm(&j),
                &matrix(&f["jacobian"]),
            );
            let jd = chain.frame_jacobian_time_derivative(&mut ws, &q, &qd, tray, &off);
            assert_close(
                &format!("{name} jacobian time derivative"),
                c,
                &dm(&jd),
                &matrix(&f["jacobian_time_derivative"]),
            );
            let bias = chain.frame_acceleration_bias(&mut ws, &q, &qd, tray, &off);
            let reference = nalgebra::Vector6::from_column_slice(&vector(&f["acceleration_bias"]));
            assert_close(
                &format!("{name} J-dot q-dot"),
                c,
                &dm(&bias),
                &dm(&reference),
            );
        }
    }
}

#[test]
fn dynamics_matches_pinocchio() {
    let (chain, mut ws, fixture) = setup();
    for (c, case) in fixture["cases"].as_array().unwrap().iter().enumerate() {
        let (q, qd, qdd) = (svec(&case["q"]), svec(&case["qd"]), svec(&case["qdd"]));
        let m = chain.mass_matrix(&mut ws, &q);
        assert_close("mass matrix", c, &dm(&m), &matrix(&case["mass_matrix"]));
        let n = chain.gravity(&mut ws, &q);
        assert_close("gravity", c, &dm(&n), &dm(&svec(&case["gravity"])));
        let cqd = chain.bias_forces(&mut ws, &q, &qd) - n;
        assert_close(
            "C q-dot",
            c,
            &dm(&cqd),
            &dm(&svec(&case["coriolis_times_velocity"])),
        );
        let cm = chain.coriolis_matrix(&mut ws, &q, &qd);
        assert_close(
            "Coriolis matrix",
            c,
            &dm(&cm),
            &matrix(&case["coriolis_matrix"]),
        );
        let tau = chain.rnea(&mut ws, &q, &qd, &qdd);
        assert_close("rnea", c, &dm(&tau), &dm(&svec(&case["rnea"])));
    }
}

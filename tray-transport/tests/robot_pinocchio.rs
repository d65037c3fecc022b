//! Agreement with Pinocchio (to 1e-9) on the shipped iiwa 14 + tray model and on the mixed-joint
//! test arm (fixtures written by `tools/pinocchio_reference.py`; no Python needed here).

use nalgebra::{DMatrix, Isometry3, Matrix3, SVector, Vector3};
use serde_json::Value;
use tray_transport::robot::{iiwa14_tray, Chain, FrameId, Workspace};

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

fn svec<const N: usize>(v: &Value) -> SVector<f64, N> {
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

const RPR_FIXTURE: &str = include_str!("fixtures/pinocchio_rpr_arm.json");
const RPR_URDF: &str = include_str!("fixtures/rpr_arm.urdf");

fn load(fixture: &str) -> Value {
    let fixture: Value = serde_json::from_str(fixture).expect("fixture parses");
    assert_eq!(fixture["cases"].as_array().map(Vec::len), Some(10));
    fixture
}

/// The frames of the fixture as (name, frame id, offset in the frame).
fn frames<const N: usize>(
    chain: &Chain<N>,
    fixture: &Value,
) -> Vec<(String, FrameId, Isometry3<f64>)> {
    let names = fixture["cases"][0]["frames"]
        .as_object()
        .expect("frames")
        .keys();
    names
        .map(|name| match fixture["offset_frames"].get(name) {
            Some(o) => {
                let t = vector(&o["offset"]);
                let parent = chain.frame_id(o["parent"].as_str().unwrap()).unwrap();
                (
                    name.clone(),
                    parent,
                    Isometry3::translation(t[0], t[1], t[2]),
                )
            }
            None => (
                name.clone(),
                chain.frame_id(name).unwrap(),
                Isometry3::identity(),
            ),
        })
        .collect()
}

fn check_kinematics<const N: usize>(chain: &Chain<N>, fixture: &Value) {
    let mut ws: Workspace<N> = chain.workspace();
    let frames = frames(chain, fixture);
    assert_eq!(frames.len(), 2);
    for (c, case) in fixture["cases"].as_array().unwrap().iter().enumerate() {
        let (q, qd) = (svec::<N>(&case["q"]), svec::<N>(&case["qd"]));
        let poses = *chain.forward_kinematics(&mut ws, &q);
        let placements = case["joint_placements"].as_array().unwrap();
        assert_eq!(placements.len(), N);
        for (k, reference) in placements.iter().enumerate() {
            assert_pose(
                &format!("joint {} placement", k + 1),
                c,
                &poses[k],
                reference,
            );
        }
        for (name, frame, off) in &frames {
            let f = &case["frames"][name.as_str()];
            let pose = chain.frame_placement(&mut ws, &q, *frame, off);
            assert_pose(&format!("{name} placement"), c, &pose, &f["placement"]);
            let j = chain.frame_jacobian(&mut ws, &q, *frame, off);
            assert_close(
                &format!("{name} jacobian"),
                c,
                &dm(&j),
                &matrix(&f["jacobian"]),
            );
            let jd = chain.frame_jacobian_time_derivative(&mut ws, &q, &qd, *frame, off);
            assert_close(
                &format!("{name} jacobian time derivative"),
                c,
                &dm(&jd),
                &matrix(&f["jacobian_time_derivative"]),
            );
            let bias = chain.frame_acceleration_bias(&mut ws, &q, &qd, *frame, off);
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

fn check_dynamics<const N: usize>(chain: &Chain<N>, fixture: &Value) {
    let mut ws: Workspace<N> = chain.workspace();
    let g = Vector3::from_column_slice(&vector(&fixture["gravity"]));
    assert_eq!(chain.gravity_acceleration(), g);
    for (c, case) in fixture["cases"].as_array().unwrap().iter().enumerate() {
        let (q, qd, qdd) = (
            svec::<N>(&case["q"]),
            svec::<N>(&case["qd"]),
            svec::<N>(&case["qdd"]),
        );
        let m = chain.mass_matrix(&mut ws, &q);
        assert_close("mass matrix", c, &dm(&m), &matrix(&case["mass_matrix"]));
        let n = chain.gravity(&mut ws, &q);
        assert_close("gravity", c, &dm(&n), &dm(&svec::<N>(&case["gravity"])));
        let cqd = chain.bias_forces(&mut ws, &q, &qd) - n;
        assert_close(
            "C q-dot",
            c,
            &dm(&cqd),
            &dm(&svec::<N>(&case["coriolis_times_velocity"])),
        );
        let cm = chain.coriolis_matrix(&mut ws, &q, &qd);
        assert_close(
            "Coriolis matrix",
            c,
            &dm(&cm),
            &matrix(&case["coriolis_matrix"]),
        );
        let tau = chain.rnea(&mut ws, &q, &qd, &qdd);
        assert_close("rnea", c, &dm(&tau), &dm(&svec::<N>(&case["rnea"])));
    }
}

#[test]
fn iiwa_kinematics_matches_pinocchio() {
    check_kinematics(&iiwa14_tray().unwrap(), &load(FIXTURE));
}

#[test]
fn iiwa_dynamics_matches_pinocchio() {
    check_dynamics(&iiwa14_tray().unwrap(), &load(FIXTURE));
}

fn rpr_arm() -> Chain<3> {
    Chain::from_urdf_str(RPR_URDF, "world", "tip").unwrap()
}

#[test]
fn mixed_arm_kinematics_matches_pinocchio() {
    check_kinematics(&rpr_arm(), &load(RPR_FIXTURE));
}

#[test]
fn mixed_arm_dynamics_matches_pinocchio() {
    check_dynamics(&rpr_arm(), &load(RPR_FIXTURE));
}

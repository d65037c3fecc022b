//! The hot path of the object model does not touch the heap after construction: Lambda from
//! a wrench or an F/T reading, eq. (2), eq. (8). Counted with a per-thread counting
//! allocator. The slip check's Clarabel solve is counted too, and only bounded (Clarabel's
//! own solve is not guaranteed allocation-free), so a regression to per-call setup shows.

use nalgebra::{Isometry3, Matrix3, SMatrix, SVector, Vector3, Vector6};
use ocp_runtime::alloc_count::{allocations_during as allocations_in, CountingAllocator};
use tray_transport::object::{
    standard_gravity, CombinedDynamics, Cuboid, FtMeasurement, ObjectFrameKinematics, ObjectMotion,
    PaperContactModel, RobotDynamics, SlipCheck, TrayInertia, TrayMotion,
};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn contacts_and_dynamics_do_not_allocate() {
    let g = standard_gravity();
    let c = Cuboid::paper();
    let contacts = PaperContactModel::new(&c).unwrap();
    let tray = TrayInertia::new(0.9, Vector3::zeros(), Matrix3::identity() * 1e-3).unwrap();
    let robot = RobotDynamics::<7> {
        mass_matrix: SMatrix::identity() * 2.0,
        coriolis_matrix: SMatrix::from_fn(|i, j| (i as f64 - j as f64) * 0.1),
        gravity_vector: SVector::from_fn(|i, _| i as f64),
    };
    let frame = ObjectFrameKinematics::<7> {
        rotation: Matrix3::identity(),
        angular_velocity: Vector3::new(0.1, 0.2, 0.3),
        jacobian: SMatrix::from_fn(|i, j| ((i + 2 * j) as f64).sin()),
        jacobian_dot: SMatrix::from_fn(|i, j| ((3 * i + j) as f64).cos()),
    };
    let qdot = SVector::<f64, 7>::repeat(0.3);
    let mut sink = 0.0;
    let n = allocations_in(|| {
        let w = Vector6::new(0.1, 0.0, 2.3, 0.0, 0.01, 0.0);
        sink += contacts.lambda_from_wrench(&w).sum();
        let meas = FtMeasurement {
            force: Vector3::new(0.0, 0.0, 11.0),
            torque: Vector3::zeros(),
        };
        let motion = TrayMotion {
            rotation: Matrix3::identity(),
            angular_velocity: Vector3::zeros(),
            angular_acceleration: Vector3::zeros(),
            linear_acceleration: Vector3::zeros(),
        };
        sink += contacts
            .lambda_from_measurement(&meas, &tray, &motion, &Isometry3::identity(), &g)
            .sum();
        let d = CombinedDynamics::new(&robot, &frame, &c, &g).unwrap();
        let tau = d.joint_torque(&qdot, &qdot);
        sink += d.joint_acceleration(&tau, &qdot).sum();
        let printed = d.contact_rate_matrices_printed();
        let derived = d.contact_rate_matrices_derived(&qdot);
        sink += printed.lambda_rate(&contacts, &tau, &tau).sum();
        sink += derived.lambda_rate(&contacts, &tau, &tau).sum();
    });
    assert!(sink.is_finite());
    assert_eq!(n, 0, "the object model's hot path allocated {n} times");
}

#[test]
fn slip_check_reuses_its_solver() {
    let c = Cuboid::paper();
    let mut check = SlipCheck::new(&c, &standard_gravity()).unwrap();
    let motion = ObjectMotion {
        rotation: Matrix3::identity(),
        angular_velocity: Vector3::new(0.1, -0.2, 0.3),
        angular_acceleration: Vector3::new(1.0, 0.0, -1.0),
        linear_acceleration: Vector3::new(1.0, 0.5, 0.0),
    };
    let setup = allocations_in(|| {
        let _ = SlipCheck::new(&c, &standard_gravity()).unwrap();
    });
    check.check(&motion);
    let mut report = None;
    let per_check = allocations_in(|| report = Some(check.check(&motion)));
    let report = report.unwrap();
    assert!(!report.slips());
    // A check must be far cheaper in heap traffic than building the solver again (measured:
    // 1 allocation inside Clarabel's solve, about 120 at setup).
    assert!(
        per_check <= 4 && per_check * 10 < setup,
        "a slip check allocated {per_check} times, setting up allocates {setup}"
    );
    println!(
        "slip check: {per_check} allocations per check ({} interior-point iterations), {setup} at setup",
        report.iterations
    );
}

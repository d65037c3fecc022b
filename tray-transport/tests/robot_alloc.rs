//! The rigid-body algorithms do not touch the heap once the chain and workspace exist.

use nalgebra::{Isometry3, SVector};
use ocp_runtime::alloc_count::{allocations, CountingAllocator};
use tray_transport::robot::iiwa14_tray;

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn algorithms_do_not_allocate() {
    let chain = iiwa14_tray().unwrap();
    let tray = chain.frame_id("tray_surface").unwrap();
    let mut ws = chain.workspace();
    let offset = Isometry3::translation(0.0, 0.0, 0.035);
    let q = SVector::<f64, 7>::from_column_slice(&[0.1, -0.5, 0.3, 1.2, -0.7, 0.4, 0.2]);
    let qd = SVector::<f64, 7>::from_column_slice(&[0.3, 0.2, -0.1, 0.4, -0.5, 0.6, -0.2]);
    let before = allocations();
    let mut checksum = 0.0;
    for _ in 0..10 {
        checksum += chain.forward_kinematics(&mut ws, &q)[6]
            .translation
            .vector
            .norm();
        checksum += chain
            .frame_placement(&mut ws, &q, tray, &offset)
            .translation
            .vector
            .norm();
        checksum += chain.frame_jacobian(&mut ws, &q, tray, &offset).norm();
        checksum += chain
            .frame_jacobian_time_derivative(&mut ws, &q, &qd, tray, &offset)
            .norm();
        checksum += chain
            .frame_acceleration_bias(&mut ws, &q, &qd, tray, &offset)
            .norm();
        checksum += chain
            .frame_kinematics(&mut ws, &q, &qd, tray, &offset)
            .acceleration_bias
            .norm();
        let m = chain.mass_matrix(&mut ws, &q);
        let c = chain.coriolis_matrix(&mut ws, &q, &qd);
        let n = chain.gravity(&mut ws, &q);
        let tau = chain.rnea(&mut ws, &q, &qd, &SVector::zeros()) + m * qd;
        let qdd = chain.forward_dynamics(&mut ws, &q, &qd, &tau).unwrap();
        checksum += (c * qd + n).norm() + qdd.norm() + chain.bias_forces(&mut ws, &q, &qd).norm();
    }
    assert_eq!(allocations() - before, 0, "the algorithms allocated");
    assert!(checksum.is_finite() && checksum > 0.0);
    // The counter does see heap use on this thread.
    let boxed = std::hint::black_box(Box::new(checksum));
    assert_eq!(allocations() - before, 1);
    assert!(boxed.is_finite());
}

//! Sampling a trajectory never touches the heap (it runs in the control loop).
//!
//! A counting global allocator records allocations made by this thread while sampling.

use nalgebra::{UnitQuaternion, Vector3};
use ocp_runtime::alloc_count::{allocations_during, CountingAllocator};
use tray_transport::trajectory::{
    DesiredTrajectory, Lemniscate, LemniscateParams, OrientationProfile, Rectangle,
    RectangleParams, TimeScaled, Trajectory, WaypointTrajectory, WithOrientation,
};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn sampling_is_allocation_free() {
    let csv = "t,x,y,z,qw,qx,qy,qz\n0,0,0,0,1,0,0,0\n1,0.1,0,0,1,0.1,0,0\n2,0.1,0.2,0,1,0,0.1,0\n";
    let kinds = vec![
        DesiredTrajectory::Rectangle(Rectangle::new(RectangleParams::default()).unwrap()),
        DesiredTrajectory::Lemniscate(Lemniscate::new(LemniscateParams::default()).unwrap()),
        DesiredTrajectory::Waypoints(
            WaypointTrajectory::from_csv_reader(csv.as_bytes(), "alloc.csv").unwrap(),
        ),
    ];
    let scaled: Vec<_> = kinds
        .iter()
        .map(|k| TimeScaled::new(k.clone(), 1.7).unwrap())
        .collect();
    let profile = OrientationProfile::from_waypoints(
        vec![0.0, 2.0, 4.5],
        vec![
            UnitQuaternion::identity(),
            UnitQuaternion::from_scaled_axis(Vector3::new(0.0, 0.1, 0.0)),
            UnitQuaternion::identity(),
        ],
    );
    let oriented = WithOrientation::new(kinds[0].clone(), profile);
    let mut checksum = 0.0;
    let n = allocations_during(|| {
        for k in 0..2000 {
            let t = -0.5 + 6.5 * k as f64 / 2000.0;
            for traj in &kinds {
                checksum += traj.sample(t).position.x;
            }
            for traj in &scaled {
                checksum += traj.sample(t).velocity.y;
            }
            checksum += oriented.sample(t).angular_velocity.y;
        }
    });
    assert_eq!(n, 0, "sampling allocated {n} times");
    assert!(checksum.is_finite());
}

#[test]
fn with_orientation_rates_match_finite_differences() {
    let rect = Rectangle::new(RectangleParams::default()).unwrap();
    let profile = OrientationProfile::from_waypoints(
        vec![0.0, 2.0, 4.5],
        vec![
            UnitQuaternion::identity(),
            UnitQuaternion::from_scaled_axis(Vector3::new(0.0, 0.1, 0.05)),
            UnitQuaternion::identity(),
        ],
    );
    let o = WithOrientation::new(rect.clone(), profile);
    let h = 1e-6;
    for k in 1..45 {
        let t = 0.1 * k as f64 + 1e-3;
        let (a, c, b) = (o.sample(t - h), o.sample(t), o.sample(t + h));
        let w = (b.orientation * a.orientation.inverse()).scaled_axis() / (2.0 * h);
        assert!((c.angular_velocity - w).norm() < 1e-6);
        assert_eq!(c.position, rect.sample(t).position);
    }
    assert_eq!(o.duration(), rect.duration());
    assert!(o.sample(2.0).orientation.angle() > 0.1);
}

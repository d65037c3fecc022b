//! Timing of the object model's per-step work: the plant's slip check (one SOCP, run at
//! every 1 ms plant step), eq. (2) + eq. (8) for N = 7, and Lambda from a wrench.
//! Seeded, reproducible inputs. Run with `cargo bench -p tray-transport --bench object`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{Matrix3, Rotation3, SMatrix, SVector, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tray_transport::object::{
    standard_gravity, CombinedDynamics, Cuboid, ObjectFrameKinematics, ObjectMotion,
    PaperContactModel, RobotDynamics, SlipCheck,
};

fn motions(n: usize) -> Vec<ObjectMotion> {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut v = |s: f64| Vector3::from_fn(|_, _| rng.random_range(-s..s));
    (0..n)
        .map(|_| ObjectMotion {
            rotation: Rotation3::new(v(0.3)).into_inner(),
            angular_velocity: v(2.0),
            angular_acceleration: v(5.0),
            linear_acceleration: v(3.0),
        })
        .collect()
}

fn slip_check(c: &mut Criterion) {
    let cuboid = Cuboid::paper();
    let mut check = SlipCheck::new(&cuboid, &standard_gravity()).unwrap();
    let ms = motions(64);
    let mut i = 0;
    c.bench_function("slip_check_socp", |b| {
        b.iter(|| {
            i = (i + 1) % ms.len();
            black_box(check.check(black_box(&ms[i])).margin)
        })
    });
}

fn dynamics(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut m = |s: f64| SMatrix::<f64, 7, 7>::from_fn(|_, _| rng.random_range(-s..s));
    let a = m(1.0);
    let robot = RobotDynamics::<7> {
        mass_matrix: a * a.transpose() + SMatrix::identity(),
        coriolis_matrix: m(1.0),
        gravity_vector: m(5.0).column(0).into_owned(),
    };
    let j = m(1.0).fixed_rows::<6>(0).into_owned();
    let frame = ObjectFrameKinematics::<7> {
        rotation: Matrix3::identity(),
        angular_velocity: Vector3::new(0.1, 0.2, 0.3),
        jacobian: j,
        jacobian_dot: m(1.0).fixed_rows::<6>(0).into_owned(),
    };
    let cuboid = Cuboid::paper();
    let contacts = PaperContactModel::new(&cuboid).unwrap();
    let g = standard_gravity();
    let qdot = SVector::<f64, 7>::repeat(0.2);
    c.bench_function("eq2_eq8_derived_n7", |b| {
        b.iter(|| {
            let d =
                CombinedDynamics::new(black_box(&robot), black_box(&frame), &cuboid, &g).unwrap();
            black_box(d.contact_rate_matrices_derived(&qdot))
        })
    });
    let w = nalgebra::Vector6::new(0.1, 0.2, 2.3, 0.01, -0.01, 0.0);
    c.bench_function("lambda_from_wrench_k4", |b| {
        b.iter(|| black_box(contacts.lambda_from_wrench(black_box(&w))))
    });
}

criterion_group!(benches, slip_check, dynamics);
criterion_main!(benches);

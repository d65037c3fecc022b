//! Generated value + Jacobian evaluation vs central finite differences vs plain `f`.
//!
//! For the tray-shaped models `arm37` (37 states, 7 inputs, 352 parameters) and `arm21`:
//! value plus dense `d f/d x` and `d f/d u`, the quantity CasADi's generated C computes for
//! the same functions. Inputs are seeded and reproducible.
//!
//! `cargo bench -p ocp-toolkit --bench jacobians`

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use ocp_runtime::OcpModel;
use ocp_toolkit::models::{arm21, arm37};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn uniform<const N: usize>(rng: &mut ChaCha8Rng) -> [f64; N] {
    std::array::from_fn(|_| rng.random_range(-1.0..1.0))
}

/// Central differences of the model's value function over `(x, u)`, dense, row-major,
/// into preallocated storage (2 (NX + NU) evaluations of f).
fn central_differences<M: OcpModel>(
    m: &M,
    x: &mut [f64],
    u: &mut [f64],
    p: &[f64],
    work: &mut [f64],
    jac_x: &mut [f64],
    jac_u: &mut [f64],
) {
    let (nx, nu) = (M::NX, M::NU);
    let (fp, fm) = work.split_at_mut(nx);
    for j in 0..nx {
        let v0 = x[j];
        let h = ocp_runtime::check::step(v0);
        x[j] = v0 + h;
        m.dynamics(x, u, p, fp);
        x[j] = v0 - h;
        m.dynamics(x, u, p, fm);
        x[j] = v0;
        for i in 0..nx {
            jac_x[i * nx + j] = (fp[i] - fm[i]) / (2.0 * h);
        }
    }
    for j in 0..nu {
        let v0 = u[j];
        let h = ocp_runtime::check::step(v0);
        u[j] = v0 + h;
        m.dynamics(x, u, p, fp);
        u[j] = v0 - h;
        m.dynamics(x, u, p, fm);
        u[j] = v0;
        for i in 0..nx {
            jac_u[i * nu + j] = (fp[i] - fm[i]) / (2.0 * h);
        }
    }
}

/// The slice-based evaluations of model `M` at `(x, u, p)` in group `g`: the dense
/// Jacobians through `OcpModel` (every entry written once) and central differences of its
/// generated f.
fn bench_slices<M: OcpModel>(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    m: &M,
    x: &[f64],
    u: &[f64],
    p: &[f64],
) {
    let (nx, nu) = (M::NX, M::NU);
    let (mut f, mut jx, mut ju) = (vec![0.0; nx], vec![0.0; nx * nx], vec![0.0; nx * nu]);
    g.bench_function(
        "generated via OcpModel slices (every entry written once)",
        |b| {
            b.iter(|| {
                m.dynamics_jacobian(
                    black_box(x),
                    black_box(u),
                    black_box(p),
                    &mut f,
                    &mut jx,
                    &mut ju,
                );
                black_box((&f, &jx, &ju));
            })
        },
    );
    let (mut xs, mut us, mut work) = (x.to_vec(), u.to_vec(), vec![0.0; 2 * nx]);
    let name = format!(
        "central finite differences ({} evaluations of f)",
        2 * (nx + nu)
    );
    g.bench_function(name, |b| {
        b.iter(|| {
            central_differences(
                m,
                &mut xs,
                &mut us,
                black_box(p),
                &mut work,
                &mut jx,
                &mut ju,
            );
            black_box((&jx, &ju));
        })
    });
}

fn bench_arm37(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(37);
    let p37 = arm37::Params {
        m_inv: std::array::from_fn(|_| uniform(&mut rng)),
        coriolis: std::array::from_fn(|_| uniform(&mut rng)),
        gravity: uniform(&mut rng),
        w_u: std::array::from_fn(|_| uniform(&mut rng)),
        w_tau: std::array::from_fn(|_| uniform(&mut rng)),
        w_0: uniform(&mut rng),
        q_ref: uniform(&mut rng),
    };
    let p = p37.to_array();
    let x: [f64; arm37::NX] = uniform(&mut rng);
    let u: [f64; arm37::NU] = uniform(&mut rng);
    let mut g = c.benchmark_group("arm37 (37 states, 7 inputs)");
    g.bench_function("generated value + dense jac_x, jac_u", |b| {
        b.iter(|| arm37::dynamics_jacobian(black_box(&x), black_box(&u), black_box(&p)))
    });
    bench_slices(&mut g, &arm37::Model, &x, &u, &p);
    let mut f = [0.0; 37];
    let (xsv, usv) = (arm37::State::from_array(&x), arm37::Input::from_array(&u));
    g.bench_function("plain-Rust f (the user's dynamics)", |b| {
        b.iter(|| arm37::dynamics(black_box(&xsv), black_box(&usv), black_box(&p37)))
    });
    g.bench_function("generated f only", |b| {
        b.iter(|| {
            arm37::Model.dynamics(black_box(&x), black_box(&u), black_box(&p), &mut f);
            black_box(&f);
        })
    });
    g.finish();
}

fn bench_arm21(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let p21 = arm21::Params {
        m_inv: std::array::from_fn(|_| uniform(&mut rng)),
        coriolis: std::array::from_fn(|_| uniform(&mut rng)),
        gravity: uniform(&mut rng),
        q_ref: uniform(&mut rng),
    };
    let p = p21.to_array();
    let x: [f64; arm21::NX] = uniform(&mut rng);
    let u: [f64; arm21::NU] = uniform(&mut rng);
    let mut g = c.benchmark_group("arm21 (21 states, 7 inputs)");
    g.bench_function("generated value + dense jac_x, jac_u", |b| {
        b.iter(|| arm21::dynamics_jacobian(black_box(&x), black_box(&u), black_box(&p)))
    });
    bench_slices(&mut g, &arm21::Model, &x, &u, &p);
    let (xsv, usv) = (arm21::State::from_array(&x), arm21::Input::from_array(&u));
    g.bench_function("plain-Rust f (the user's dynamics)", |b| {
        b.iter(|| arm21::dynamics(black_box(&xsv), black_box(&usv), black_box(&p21)))
    });
    g.finish();
}

criterion_group!(benches, bench_arm37, bench_arm21);
criterion_main!(benches);

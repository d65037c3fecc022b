//! Per-step time of SQP-RTI on the cart-pole swing-up (N = 20, RK4 with 2 substeps):
//! `prepare` (shift, linearisation, QP build) and `feedback` (embed x0, QP solve,
//! update), Riccati interior-point backend vs Clarabel backend, in the same run.
//!
//! Each measured iteration is one sample of a recorded closed-loop swing-up (states in
//! sequence, so warm starts are what a controller sees); at the end of the recording
//! the solver is reset to the hanging-down plan outside the timed region. The mean QP
//! iterations per step of each backend are printed next to the times.
//!
//! `cargo bench --bench mpc_step`

use std::f64::consts::PI;
use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion};
use ocp_runtime::qp::{ClarabelQp, ClarabelSettings, IpmSettings, OcpQp, QpSolver, RiccatiIpm};
use ocp_runtime::{Erk, SqpRti, SqpSettings};
use ocp_toolkit::models::cartpole::{self, Input, Params, State};

const DT: f64 = 0.05;
const N: usize = 20;
const STEPS: usize = 100;

type Mpc<Q> = SqpRti<cartpole::Model, Erk<cartpole::Model>, Q>;

fn params() -> Params {
    Params {
        m_cart: 1.0,
        m_pole: 0.1,
        l: 0.8,
        g: 9.81,
    }
}

fn mpc<Q: QpSolver, E: ocp_runtime::IntoBackendError>(
    make_qp: impl FnOnce(&OcpQp) -> Result<Q, E>,
) -> Mpc<Q> {
    let mut mpc = SqpRti::new(
        cartpole::Model,
        Erk::rk4(DT, 2).unwrap(),
        N,
        &[],
        SqpSettings::default(),
        make_qp,
    )
    .unwrap();
    mpc.set_params_all(&params().to_array()).unwrap();
    mpc.set_reference_all(&[0.0, PI, 0.0, 0.0, 0.0]).unwrap();
    mpc.set_terminal_reference(&[0.0, PI, 0.0, 0.0]).unwrap();
    mpc.set_weight_diag_all(&[2e3, 2e3, 2e-2, 2e-2, 2e-2])
        .unwrap();
    mpc.set_terminal_weight_diag(&[2e3, 2e3, 2e-2, 2e-2])
        .unwrap();
    mpc.set_input_bounds_all(&[-80.0], &[80.0]).unwrap();
    mpc
}

fn riccati(qp: &OcpQp) -> Result<RiccatiIpm, ocp_runtime::qp::SolverError> {
    RiccatiIpm::new(&qp.dims, IpmSettings::default())
}

fn clarabel(qp: &OcpQp) -> Result<ClarabelQp, ocp_runtime::qp::QpError> {
    ClarabelQp::new(&qp.dims, ClarabelSettings::default())
}

/// Plant: the model's dynamics with 20 RK4 substeps.
fn simulate(x: [f64; 4], force: f64) -> [f64; 4] {
    let p = params();
    let u = Input { force };
    let f = |x: &[f64; 4]| cartpole::dynamics(&State::from_array(x), &u, &p).to_array();
    let axpy = |x: &[f64; 4], a: f64, k: &[f64; 4]| std::array::from_fn(|i| x[i] + a * k[i]);
    let h = DT / 20.0;
    let mut x = x;
    for _ in 0..20 {
        let k1 = f(&x);
        let k2 = f(&axpy(&x, h / 2.0, &k1));
        let k3 = f(&axpy(&x, h / 2.0, &k2));
        let k4 = f(&axpy(&x, h, &k3));
        x = std::array::from_fn(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
    }
    x
}

/// The measured states of a closed-loop swing-up with the Riccati backend.
fn record_states() -> Vec<[f64; 4]> {
    let mut m = mpc(riccati);
    let mut x = [0.0; 4];
    let mut xs = Vec::with_capacity(STEPS);
    for _ in 0..STEPS {
        xs.push(x);
        let u = m.step(&x).unwrap().u0[0];
        x = simulate(x, u);
    }
    xs
}

/// Replays the recorded states; times `prepare` or `feedback` only.
fn replay<Q: QpSolver>(
    m: &mut Mpc<Q>,
    xs: &[[f64; 4]],
    i: &mut usize,
    time_prepare: bool,
) -> Duration {
    if *i % xs.len() == 0 {
        m.initialize(&[0.0; 4], &[0.0]).unwrap();
    }
    let x = &xs[*i % xs.len()];
    *i += 1;
    let t0 = Instant::now();
    m.prepare().unwrap();
    let t_prep = t0.elapsed();
    let t1 = Instant::now();
    black_box(m.feedback(x).unwrap().u0[0]);
    let t_fb = t1.elapsed();
    if time_prepare {
        t_prep
    } else {
        t_fb
    }
}

fn mean_qp_iterations<Q: QpSolver>(m: &mut Mpc<Q>, xs: &[[f64; 4]]) -> f64 {
    m.initialize(&[0.0; 4], &[0.0]).unwrap();
    let mut total = 0;
    for x in xs {
        m.step(x).unwrap();
        total += m.stats().qp_iterations;
    }
    total as f64 / xs.len() as f64
}

fn bench_backend<Q: QpSolver>(c: &mut Criterion, name: &str, m: &mut Mpc<Q>, xs: &[[f64; 4]]) {
    eprintln!(
        "cartpole N={N} {name}: mean QP iterations per step over the swing-up: {:.1}",
        mean_qp_iterations(m, xs)
    );
    let mut group = c.benchmark_group(format!("cartpole_n{N}/{name}"));
    for (phase, time_prepare) in [("prepare", true), ("feedback", false)] {
        let mut i = 0;
        group.bench_function(phase, |b| {
            b.iter_custom(|iters| {
                (0..iters)
                    .map(|_| replay(m, xs, &mut i, time_prepare))
                    .sum()
            })
        });
    }
    group.finish();
}

fn mpc_step(c: &mut Criterion) {
    let xs = record_states();
    bench_backend(c, "riccati", &mut mpc(riccati), &xs);
    bench_backend(c, "clarabel", &mut mpc(clarabel), &xs);
}

criterion_group!(benches, mpc_step);
criterion_main!(benches);

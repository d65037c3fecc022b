//! Scaling of the full SQP-RTI step (prepare + feedback, with the Riccati IPM and with the
//! dual active-set QP solver) with the horizon N = 5, 10, 20, 40 and with 7 vs 14 joints'
//! worth of states.
//!
//! Models: the tray-shaped `arm37` (7 joints: 37 states = 7 x 3 + 16 Lambda, 7 inputs) and
//! `arm58` (14 joints: 58 states = 14 x 3 + 16 Lambda, 14 inputs), both with the 16
//! non-sliding rows Lambda >= 0 as soft path constraints (L1 1e3, L2 1e5, as the tray MPC),
//! boxes on tau, q, q-dot and tau-dot, RK4 over 8 ms with the affine Jacobian cache (as the
//! tray MPC). Parameters random but physically shaped (seeded): M^-1 symmetric positive
//! definite with eigenvalues in 0.3..3 (kg m^2)^-1, a small Coriolis matrix, gravity torques
//! of tens of N m, contact maps such that Lambda is stationary at tau = n (w_0 = -W_tau n).
//!
//! Each case runs 240 steps of a closed loop on the model itself (the plant is the same RK4
//! map; q_ref a slow sinusoid per joint, set every step so the parameters change every step
//! as in the tray MPC), the first 40 untimed; it reports the median and p99 of
//! prepare + feedback and the mean/max QP iterations. Criterion also measures N = 10 for
//! both models on a fixed state. The table is printed at the end.
//!
//! `cargo bench -p ocp-toolkit --bench scaling`

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use ocp_runtime::integrator::AffineErk;
use ocp_runtime::qp::{DasSettings, DualActiveSet, IpmSettings, QpSolver, RiccatiIpm};
use ocp_runtime::sqp_rti::{ConstraintRow, SoftConstraint};
use ocp_runtime::{DiscreteDynamics, Erk, OcpModel, SqpRti, SqpSettings};
use ocp_toolkit::models::{arm37, arm58};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const DT: f64 = 0.008;
const NL: usize = 16;
const HORIZONS: [usize; 4] = [5, 10, 20, 40];
const WARMUP: usize = 40;
const STEPS: usize = 200;

type Mpc<M, Q> = SqpRti<M, AffineErk<M>, Q>;

/// Which QP solver the SQP-RTI uses.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Solver {
    Riccati,
    DualActiveSet,
}

/// Physically shaped random data of a `nj`-joint tray model (the parameter layout of
/// `arm37` / `arm58`: M^-1, C, n, W_u, W_tau, w_0, q_ref).
struct ArmData {
    nj: usize,
    p: Vec<f64>,
    gravity: Vec<f64>,
}

impl ArmData {
    fn new(nj: usize, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        // M^-1 = Q diag(e) Q^T with Q from Gram-Schmidt of a random matrix.
        let a = nalgebra::DMatrix::<f64>::from_fn(nj, nj, |_, _| rng.random_range(-1.0..1.0));
        let q = a.qr().q();
        let e = nalgebra::DVector::<f64>::from_fn(nj, |_, _| rng.random_range(0.3..3.0));
        let minv = &q * nalgebra::DMatrix::from_diagonal(&e) * q.transpose();
        let mut p = Vec::with_capacity(2 * nj * nj + nj + 2 * NL * nj + NL + nj);
        for i in 0..nj {
            for j in 0..nj {
                p.push(0.5 * (minv[(i, j)] + minv[(j, i)]));
            }
        }
        for _ in 0..nj * nj {
            p.push(rng.random_range(-0.2..0.2));
        }
        let gravity: Vec<f64> = (0..nj).map(|_| rng.random_range(-40.0..40.0)).collect();
        p.extend_from_slice(&gravity);
        for _ in 0..NL * nj {
            p.push(rng.random_range(-0.01..0.01));
        }
        let w_tau: Vec<f64> = (0..NL * nj)
            .map(|_| rng.random_range(-0.05..0.05))
            .collect();
        p.extend_from_slice(&w_tau);
        for i in 0..NL {
            let s: f64 = (0..nj).map(|j| w_tau[i * nj + j] * gravity[j]).sum();
            p.push(-s);
        }
        p.extend(std::iter::repeat_n(0.0, nj));
        Self { nj, p, gravity }
    }

    /// Sets q_ref(t) = 0.4 sin(2 pi 0.5 t + j) in the parameters.
    fn set_reference_time(&mut self, t: f64) {
        let nj = self.nj;
        let off = self.p.len() - nj;
        for j in 0..nj {
            self.p[off + j] = 0.4 * (std::f64::consts::PI * t + j as f64).sin();
        }
    }

    /// x = (tau = n, q = 0, q-dot = 0, Lambda = 0.3 N): at rest, Lambda stationary.
    fn rest_state(&self) -> Vec<f64> {
        let mut x = self.gravity.clone();
        x.extend(std::iter::repeat_n(0.0, 2 * self.nj));
        x.extend(std::iter::repeat_n(0.3, NL));
        x
    }
}

fn mpc<M: OcpModel, Q: QpSolver, E: ocp_runtime::IntoBackendError>(
    model: M,
    data: &ArmData,
    n: usize,
    make_qp: impl FnOnce(&ocp_runtime::qp::OcpQp) -> Result<Q, E>,
) -> Mpc<M, Q> {
    let nj = data.nj;
    let soft: Vec<SoftConstraint> = (0..NL)
        .map(|i| SoftConstraint::new(ConstraintRow::Path(i), 1e3, 1e5))
        .collect();
    let mut m = SqpRti::new(
        model,
        AffineErk::new(Erk::rk4(DT, 1).unwrap()),
        n,
        &soft,
        SqpSettings::default(),
        make_qp,
    )
    .unwrap();
    m.set_params_all(&data.p).unwrap();
    let w: Vec<f64> = (0..3 * nj)
        .map(|i| match i / nj {
            0 => 1e3,
            1 => 1.0,
            _ => 1e-6,
        })
        .collect();
    m.set_weight_diag_all(&w).unwrap();
    let wn: Vec<f64> = w[..2 * nj].iter().map(|v| 10.0 * v).collect();
    m.set_terminal_weight_diag(&wn).unwrap();
    m.set_reference_all(&vec![0.0; 3 * nj]).unwrap();
    m.set_terminal_reference(&vec![0.0; 2 * nj]).unwrap();
    let mut lb = vec![-150.0; nj];
    lb.extend(std::iter::repeat_n(-2.9, nj));
    lb.extend(std::iter::repeat_n(-1.0, nj));
    lb.extend(std::iter::repeat_n(f64::NEG_INFINITY, NL));
    let ub: Vec<f64> = lb.iter().map(|v| -v).collect();
    m.set_state_bounds_all(&lb, &ub).unwrap();
    m.set_input_bounds_all(&vec![-3000.0; nj], &vec![3000.0; nj])
        .unwrap();
    m.set_path_bounds_all(&[0.0; NL], &[f64::INFINITY; NL])
        .unwrap();
    let x0 = data.rest_state();
    m.initialize(&x0, &vec![0.0; nj]).unwrap();
    m
}

fn riccati(qp: &ocp_runtime::qp::OcpQp) -> Result<RiccatiIpm, ocp_runtime::qp::SolverError> {
    RiccatiIpm::new(
        &qp.dims,
        IpmSettings {
            warm_start_defect_ratio: 1.0,
            ..Default::default()
        },
    )
}

fn dual_active_set(
    qp: &ocp_runtime::qp::OcpQp,
) -> Result<DualActiveSet, ocp_runtime::qp::SolverError> {
    DualActiveSet::new(&qp.dims, DasSettings::default())
}

/// One row of the table.
struct Row {
    solver: Solver,
    joints: usize,
    nx: usize,
    n: usize,
    median_us: f64,
    p99_us: f64,
    iterations_mean: f64,
    iterations_max: usize,
    active_mean: f64,
}

/// Median and p99 of `v` (sorted in place).
fn median_p99(v: &mut [f64]) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    (at(0.5), at(0.99))
}

/// The closed loop of the module docs for `model` with `nj` joints and horizon `n`.
fn sweep<M: OcpModel + Copy>(model: M, nj: usize, n: usize, solver: Solver) -> Row {
    match solver {
        Solver::Riccati => {
            let data = ArmData::new(nj, 6);
            sweep_with(model, nj, n, solver, mpc(model, &data, n, riccati))
        }
        Solver::DualActiveSet => {
            let data = ArmData::new(nj, 6);
            sweep_with(model, nj, n, solver, mpc(model, &data, n, dual_active_set))
        }
    }
}

fn sweep_with<M: OcpModel + Copy, Q: QpSolver>(
    model: M,
    nj: usize,
    n: usize,
    solver: Solver,
    mut m: Mpc<M, Q>,
) -> Row {
    let mut data = ArmData::new(nj, 6);
    let mut plant = Erk::<M>::rk4(DT, 4).unwrap();
    let mut x = data.rest_state();
    let mut x_next = x.clone();
    let (mut times, mut iters) = (Vec::with_capacity(STEPS), Vec::with_capacity(STEPS));
    let mut active = 0;
    for i in 0..WARMUP + STEPS {
        data.set_reference_time(i as f64 * DT);
        m.set_params_all(&data.p).unwrap();
        let out = m.step(&x).unwrap();
        assert!(
            out.status.is_success(),
            "{nj} joints, N = {n}, step {i}: {:?}",
            out.status
        );
        let u = out.u0.to_vec();
        if i >= WARMUP {
            let st = m.stats();
            times.push((st.time_prepare + st.time_feedback) * 1e6);
            iters.push(st.qp_iterations);
            let sol = m.qp_solution();
            active += sol
                .lam_lower
                .iter()
                .chain(&sol.lam_upper)
                .flat_map(|v| v.iter())
                .filter(|l| **l > 1e-3)
                .count();
        }
        plant.simulate(&model, &x, &u, &data.p, &mut x_next);
        std::mem::swap(&mut x, &mut x_next);
    }
    let (median_us, p99_us) = median_p99(&mut times);
    Row {
        solver,
        joints: nj,
        nx: M::NX,
        n,
        median_us,
        p99_us,
        iterations_mean: iters.iter().sum::<usize>() as f64 / iters.len() as f64,
        iterations_max: iters.iter().copied().max().unwrap_or(0),
        active_mean: active as f64 / STEPS as f64,
    }
}

/// Criterion: the N = 10 step of `model` repeated at the rest state.
fn bench_step<M: OcpModel>(c: &mut Criterion, name: &str, model: M, nj: usize) {
    let data = ArmData::new(nj, 6);
    let x0 = data.rest_state();
    let mut m = mpc(model, &data, 10, riccati);
    c.bench_function(name, |b| {
        b.iter(|| black_box(m.step(black_box(&x0)).unwrap().u0[0]))
    });
}

fn bench(c: &mut Criterion) {
    if std::env::var_os("SCALING_TABLE_ONLY").is_none() {
        bench_step(c, "arm37_n10_step", arm37::Model, 7);
        bench_step(c, "arm58_n10_step", arm58::Model, 14);
    }
    let mut rows = Vec::new();
    for n in HORIZONS {
        for solver in [Solver::Riccati, Solver::DualActiveSet] {
            rows.push(sweep(arm37::Model, 7, n, solver));
            rows.push(sweep(arm58::Model, 14, n, solver));
        }
    }
    println!("\nSQP-RTI step (prepare + feedback), {STEPS} closed-loop steps per case:");
    println!("| QP solver | joints | states | N | median [us] | p99 [us] | QP iterations mean / max | median / N [us] | active rows per QP (mean) |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for r in &rows {
        println!(
            "| {:?} | {} | {} | {} | {:.0} | {:.0} | {:.1} / {} | {:.1} | {:.1} |",
            r.solver,
            r.joints,
            r.nx,
            r.n,
            r.median_us,
            r.p99_us,
            r.iterations_mean,
            r.iterations_max,
            r.median_us / r.n as f64,
            r.active_mean
        );
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .measurement_time(Duration::from_secs(2))
        .warm_up_time(Duration::from_millis(500))
        .sample_size(20);
    targets = bench
}
criterion_main!(benches);

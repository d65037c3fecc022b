//! QP solver benchmarks: the tray-shaped QPs of `benches/data/` and a random
//! QP of the tray's shape, Riccati interior point vs the Clarabel backend.
//!
//! For each of `qp_tray_A.json` (37 states, 7 inputs, N = 10, all boxed) and
//! `qp_tray_B.json` (21 states, 16 general rows per stage):
//! 1. accuracy: the first initial state, solved cold with all tolerances at 1e-8, is
//!    compared with the stored HPIPM solution (must be within 1e-6 relative, else the
//!    bench panics); the deviation at the plain 1e-6 tolerances is printed too;
//! 2. statistics: the 200 initial states solved in sequence (warm: each from the previous
//!    solution; cold: from scratch), tolerance 1e-6 (and, warm, with the complementarity
//!    at 5e-8, the setting that matches HPIPM's solution to 1e-6), 5 passes (Clarabel: 1): median and
//!    p99 of the per-solve wall time over all solves and of the best-of-passes time per
//!    state (robust to preemption on a shared machine), and the iterations per solve;
//! 3. criterion: one pass over the 200 states per iteration (time per solve = / 200).
//!
//! Run with `cargo bench -p ocp-runtime --bench qp`.

#[path = "../tests/qp_common/tray.rs"]
mod tray;

use std::hint::black_box;
use std::time::Instant;

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{DMatrix, DVector};
use ocp_runtime::qp::{
    ClarabelQp, ClarabelSettings, DasSettings, DualActiveSet, IpmSettings, OcpQp, QpDims,
    QpSolution, QpSolver, QpStatus, RiccatiIpm,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const PASSES: usize = 5;

fn accurate() -> IpmSettings {
    IpmSettings {
        tol_stationarity: 1e-8,
        tol_equality: 1e-8,
        tol_inequality: 1e-8,
        tol_complementarity: 1e-8,
        ..IpmSettings::default()
    }
}

/// The 1e-6 tolerances with the complementarity at 5e-8: a setting whose solution of the
/// first state is within 1e-6 of HPIPM's stored one with some margin (at 1e-6 everywhere
/// it is 5.7e-6 off on A; with the complementarity at 1e-7 1.1e-6, 7e-8 9.5e-7, 5e-8
/// 8.6e-7 on A and 3.1e-7 on B, the same 16 / 11 iterations from a cold start: the
/// complementarity tolerance sets the centring target of the last iterations).
fn matching() -> IpmSettings {
    IpmSettings {
        tol_complementarity: 5e-8,
        ..IpmSettings::default()
    }
}

/// The defaults plus the active-set phase of warm starts (six guesses).
fn with_active_set() -> IpmSettings {
    IpmSettings {
        active_set_iterations: 6,
        ..IpmSettings::default()
    }
}

/// Per-solve wall times (s) and iterations over `PASSES` passes of the sequence.
fn sequence_stats(
    solver: &mut dyn QpSolver,
    t: &tray::TrayQp,
    warm: bool,
    passes: usize,
) -> (Vec<f64>, Vec<usize>, usize) {
    let mut qp = t.qp.clone();
    let mut sol = QpSolution::new(&qp.dims);
    let mut times = Vec::with_capacity(passes * t.x0seq.len());
    let mut iters = Vec::with_capacity(passes * t.x0seq.len());
    let mut failures = 0;
    for _ in 0..passes {
        for (i, x0) in t.x0seq.iter().enumerate() {
            qp.x0.copy_from(x0);
            let start = Instant::now();
            let info = solver.solve(&qp, &mut sol, warm && i > 0);
            times.push(start.elapsed().as_secs_f64());
            iters.push(info.iterations);
            if info.status != QpStatus::Solved {
                failures += 1;
            }
        }
    }
    (times, iters, failures)
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    let idx = ((sorted.len() as f64 - 1.0) * p).round() as usize;
    sorted[idx]
}

fn report(label: &str, (times, iters, failures): (Vec<f64>, Vec<usize>, usize), states: usize) {
    let mean_it = iters.iter().sum::<usize>() as f64 / iters.len() as f64;
    let max_it = iters.iter().copied().max().unwrap_or(0);
    // Per state, the fastest of the passes: the machine is shared, and preemption
    // otherwise dominates the tail.
    let passes = times.len() / states;
    let mut best: Vec<f64> = (0..states)
        .map(|i| {
            (0..passes)
                .map(|p| times[p * states + i])
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    let mut all = times;
    all.sort_by(f64::total_cmp);
    best.sort_by(f64::total_cmp);
    println!(
        "{label:<30} wall: median {:>7.3} ms p99 {:>7.3} ms | best of {passes}: median {:>7.3} ms p99 {:>7.3} ms | iterations mean {:>4.1} max {:>3} | not solved {}",
        1e3 * percentile(&all, 0.5),
        1e3 * percentile(&all, 0.99),
        1e3 * percentile(&best, 0.5),
        1e3 * percentile(&best, 0.99),
        mean_it,
        max_it,
        failures
    );
}

fn accuracy(name: &str, t: &tray::TrayQp) {
    let dims = &t.qp.dims;
    let mut sol = QpSolution::new(dims);
    let mut ipm = RiccatiIpm::new(dims, accurate()).expect("valid dims");
    let info = ipm.solve(&t.qp, &mut sol, false);
    let dev = tray::deviation_from_hpipm(t, &sol);
    let rel_obj = (info.objective - t.hpipm_obj).abs() / t.hpipm_obj.abs();
    println!(
        "{name}: riccati (tol 1e-8) {:?} in {} iterations, deviation from HPIPM {dev:.2e}, objective {:.2e} rel",
        info.status, info.iterations, rel_obj
    );
    assert!(
        dev < 1e-6 && rel_obj < 1e-6,
        "{name}: riccati does not match HPIPM"
    );
    let mut ipm6 = RiccatiIpm::new(dims, IpmSettings::default()).expect("valid dims");
    let info6 = ipm6.solve(&t.qp, &mut sol, false);
    println!(
        "{name}: riccati (tol 1e-6) {:?} in {} iterations, deviation from HPIPM {:.2e}",
        info6.status,
        info6.iterations,
        tray::deviation_from_hpipm(t, &sol)
    );
    let mut ipm7 = RiccatiIpm::new(dims, matching()).expect("valid dims");
    let info7 = ipm7.solve(&t.qp, &mut sol, false);
    let dev7 = tray::deviation_from_hpipm(t, &sol);
    println!(
        "{name}: riccati (tol 1e-6, complementarity 5e-8) {:?} in {} iterations, deviation from HPIPM {dev7:.2e}",
        info7.status, info7.iterations
    );
    assert!(
        dev7 < 1e-6,
        "{name}: riccati at complementarity 5e-8 does not match HPIPM"
    );
    let mut das = DualActiveSet::new(dims, DasSettings::default()).expect("valid dims");
    let id = das.solve(&t.qp, &mut sol, false);
    let dev_das = tray::deviation_from_hpipm(t, &sol);
    println!(
        "{name}: dual active set {:?} in {} working-set changes, deviation from HPIPM {dev_das:.2e}",
        id.status, id.iterations
    );
    assert!(
        dev_das < 1e-6,
        "{name}: the dual active-set solver does not match HPIPM"
    );
    let mut cl = ClarabelQp::new(dims, ClarabelSettings::default()).expect("valid dims");
    let ic = cl.solve(&t.qp, &mut sol, false);
    let dev = tray::deviation_from_hpipm(t, &sol);
    println!(
        "{name}: clarabel {:?} in {} iterations, deviation from HPIPM {dev:.2e}",
        ic.status, ic.iterations
    );
    assert!(dev < 1e-6, "{name}: clarabel does not match HPIPM");
}

/// A random QP of the tray's shape: 37 states, 7 inputs, N = 10, every state and input
/// boxed (dense random dynamics, diagonal cost, bounds around a simulated trajectory).
fn random_tray_shaped() -> OcpQp {
    let (n, nx, nu) = (10, 37, 7);
    let mut rng = ChaCha8Rng::seed_from_u64(37);
    let mut qp = OcpQp::new(QpDims::new(n, nx, nu)).expect("valid dims");
    let mut r = |s: f64| s * (rng.random::<f64>() - 0.5);
    qp.x0 = DVector::from_fn(nx, |_, _| r(2.0));
    for k in 0..n {
        qp.a[k] = DMatrix::identity(nx, nx) + DMatrix::from_fn(nx, nx, |_, _| r(0.1));
        qp.b[k] = DMatrix::from_fn(nx, nu, |_, _| r(0.5));
        qp.r_hess[k] = DMatrix::identity(nu, nu) * 0.1;
        qp.r_grad[k] = DVector::from_fn(nu, |_, _| r(1.0));
        qp.lbu[k].fill(-1.0);
        qp.ubu[k].fill(1.0);
    }
    for k in 0..=n {
        qp.q_hess[k] = DMatrix::identity(nx, nx);
        qp.q_grad[k] = DVector::from_fn(nx, |_, _| r(4.0));
        if k > 0 {
            qp.lbx[k].fill(-2.0);
            qp.ubx[k].fill(2.0);
        }
    }
    qp
}

/// With `QP_BENCH_PROFILE=A` (or `B`, or `A-cold`, `B-cold`): only the warm-started (or
/// cold) riccati sequence of that tray QP, `PASSES` times, then exit (a short run for
/// `valgrind --tool=callgrind` or `perf`).
fn profile_only() -> bool {
    let Ok(which) = std::env::var("QP_BENCH_PROFILE") else {
        return false;
    };
    let (case, warm) = match which.strip_suffix("-cold") {
        Some(case) => (case.to_string(), false),
        None => (which, true),
    };
    let t = tray::load(&format!("qp_tray_{case}.json"));
    let mut ipm = RiccatiIpm::new(&t.qp.dims, IpmSettings::default()).expect("valid dims");
    let label = format!("{case} riccati {}", if warm { "warm" } else { "cold" });
    report(
        &label,
        sequence_stats(&mut ipm, &t, warm, PASSES),
        t.x0seq.len(),
    );
    true
}

fn benches(c: &mut Criterion) {
    if profile_only() {
        return;
    }
    let mut group = c.benchmark_group("qp");
    group.sample_size(10);
    group.warm_up_time(std::time::Duration::from_secs(1));
    group.measurement_time(std::time::Duration::from_secs(4));
    for (name, file) in [("A", "qp_tray_A.json"), ("B", "qp_tray_B.json")] {
        let t = tray::load(file);
        accuracy(name, &t);
        let dims = t.qp.dims.clone();
        let mut ipm = RiccatiIpm::new(&dims, IpmSettings::default()).expect("valid dims");
        let mut cl = ClarabelQp::new(&dims, ClarabelSettings::default()).expect("valid dims");
        report(
            &format!("{name} riccati warm"),
            sequence_stats(&mut ipm, &t, true, PASSES),
            t.x0seq.len(),
        );
        report(
            &format!("{name} riccati cold"),
            sequence_stats(&mut ipm, &t, false, PASSES),
            t.x0seq.len(),
        );
        let mut ipm7 = RiccatiIpm::new(&dims, matching()).expect("valid dims");
        report(
            &format!("{name} riccati warm comp 5e-8"),
            sequence_stats(&mut ipm7, &t, true, PASSES),
            t.x0seq.len(),
        );
        let mut ipm_as = RiccatiIpm::new(&dims, with_active_set()).expect("valid dims");
        report(
            &format!("{name} riccati warm + active set"),
            sequence_stats(&mut ipm_as, &t, true, PASSES),
            t.x0seq.len(),
        );
        println!(
            "{:<30} phase finished {} warm solves, gave up on {}",
            "",
            ipm_as.active_set_solves(),
            ipm_as.active_set_fallbacks()
        );
        let mut das = DualActiveSet::new(&dims, DasSettings::default()).expect("valid dims");
        report(
            &format!("{name} dual active set warm"),
            sequence_stats(&mut das, &t, true, PASSES),
            t.x0seq.len(),
        );
        report(
            &format!("{name} dual active set cold"),
            sequence_stats(&mut das, &t, false, PASSES),
            t.x0seq.len(),
        );
        report(
            &format!("{name} clarabel (no warm start)"),
            sequence_stats(&mut cl, &t, false, 1), // Clarabel is ~50x slower: one pass
            t.x0seq.len(),
        );
        for (label, warm) in [("riccati_warm", true), ("riccati_cold", false)] {
            let mut qp = t.qp.clone();
            let mut sol = QpSolution::new(&dims);
            group.bench_function(format!("tray_{name}/{label}/200_states"), |b| {
                b.iter(|| {
                    for (i, x0) in t.x0seq.iter().enumerate() {
                        qp.x0.copy_from(x0);
                        black_box(ipm.solve(&qp, &mut sol, warm && i > 0));
                    }
                })
            });
        }
        let mut qp = t.qp.clone();
        let mut sol = QpSolution::new(&dims);
        group.bench_function(format!("tray_{name}/clarabel/200_states"), |b| {
            b.iter(|| {
                for x0 in &t.x0seq {
                    qp.x0.copy_from(x0);
                    black_box(cl.solve(&qp, &mut sol, false));
                }
            })
        });
    }
    let qp = random_tray_shaped();
    let mut ipm = RiccatiIpm::new(&qp.dims, IpmSettings::default()).expect("valid dims");
    let mut cl = ClarabelQp::new(&qp.dims, ClarabelSettings::default()).expect("valid dims");
    let mut sol = QpSolution::new(&qp.dims);
    let ir = ipm.solve(&qp, &mut sol, false);
    let ic = cl.solve(&qp, &mut sol, false);
    println!(
        "random tray-shaped QP: riccati {:?} {} iterations, clarabel {:?} {} iterations, objectives {:.9e} / {:.9e}",
        ir.status, ir.iterations, ic.status, ic.iterations, ir.objective, ic.objective
    );
    group.bench_function("random_tray_shaped/riccati_cold", |b| {
        b.iter(|| black_box(ipm.solve(&qp, &mut sol, false)))
    });
    group.bench_function("random_tray_shaped/clarabel", |b| {
        b.iter(|| black_box(cl.solve(&qp, &mut sol, false)))
    });
    group.finish();
}

criterion_group!(qp_benches, benches);
criterion_main!(qp_benches);

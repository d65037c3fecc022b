//! ocp-derive's generated Jacobians of the tray OCPs against CasADi's generated C, same
//! machine, same arguments, one run: the paper formulation's dynamics (40 states incl. the
//! path state; 37 arm states) and stage residual, the reduced formulation's dynamics (24;
//! 21 arm states), residual and contact rows: dense row-major Jacobians (every entry), and
//! the structural non-zeros only (ocp-derive's `*_nonzeros`, CasADi's sparse outputs).
//!
//! `cargo bench -p bench-casadi` (CasADi's C at `-O3`, the Rust at the release profile), and
//! `RUSTFLAGS="-C target-cpu=native" cargo bench -p bench-casadi` (both with native CPU
//! flags: the build script adds `-march=native` to the C). Besides criterion's report, a
//! table of the median time per call and the ratio Rust / C is printed.

use std::hint::black_box;
use std::time::{Duration, Instant};

use bench_casadi::{cases, point, CasadiJacobian, C_FLAGS, NU};
use criterion::{criterion_group, criterion_main, Criterion};

/// Median over `samples` batches of the time per call of `f` (ns).
fn median_ns(mut f: impl FnMut(), samples: usize, batch: usize) -> f64 {
    let mut t: Vec<f64> = (0..samples)
        .map(|_| {
            let t0 = Instant::now();
            for _ in 0..batch {
                f();
            }
            t0.elapsed().as_secs_f64() * 1e9 / batch as f64
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[samples / 2]
}

/// Best of five interleaved rounds of the median time per call, ocp-derive and CasADi.
fn compare(mut ours: impl FnMut(), mut theirs: impl FnMut()) -> (f64, f64) {
    // Interleaved rounds, so that a slow phase of the machine hits both alike.
    let (mut a, mut b) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..5 {
        a = a.min(median_ns(&mut ours, 31, 2000));
        b = b.min(median_ns(&mut theirs, 31, 2000));
    }
    (a, b)
}

fn table() {
    println!(
        "\nocp-derive vs CasADi C ({C_FLAGS}), median ns per call of the value and both Jacobians:"
    );
    println!("| function | dense: ocp-derive [ns] | dense: CasADi [ns] | ratio | non-zeros only: ocp-derive [ns] | non-zeros only: CasADi [ns] | ratio |");
    println!("|---|---|---|---|---|---|---|");
    for c in cases() {
        let (x, u, p) = (point(c.nx, 0.37), point(NU, 0.29), point(c.np, 0.11));
        let (mut v, mut jx, mut ju) = (
            vec![0.0; c.rows],
            vec![0.0; c.rows * c.nx],
            vec![0.0; c.rows * NU],
        );
        let (mut v2, mut jx2, mut ju2) = (v.clone(), jx.clone(), ju.clone());
        let mut cas = CasadiJacobian::new(c.dense);
        let (dr, dc) = compare(
            || {
                (c.ours)(
                    black_box(&x),
                    black_box(&u),
                    black_box(&p),
                    &mut v,
                    &mut jx,
                    &mut ju,
                )
            },
            // SAFETY: the buffers have the function's sizes.
            || unsafe {
                cas.eval(
                    black_box(&x),
                    black_box(&u),
                    black_box(&p),
                    &mut v2,
                    &mut jx2,
                    &mut ju2,
                )
            },
        );
        let mut sparse = CasadiJacobian::new(c.sparse);
        let (mut sv, mut sx, mut su) = (
            vec![0.0; sparse.output_len(0)],
            vec![0.0; sparse.output_len(1)],
            vec![0.0; sparse.output_len(2)],
        );
        let (sr, sc) = compare(
            || {
                (c.ours_nonzeros)(
                    black_box(&x),
                    black_box(&u),
                    black_box(&p),
                    &mut v,
                    &mut jx,
                    &mut ju,
                )
            },
            // SAFETY: the buffers have the sparse function's output sizes.
            || unsafe {
                sparse.eval(
                    black_box(&x),
                    black_box(&u),
                    black_box(&p),
                    &mut sv,
                    &mut sx,
                    &mut su,
                )
            },
        );
        println!(
            "| {} | {dr:.0} | {dc:.0} | {:.2} | {sr:.0} | {sc:.0} | {:.2} |",
            c.name,
            dr / dc,
            sr / sc
        );
    }
}

fn benches(cr: &mut Criterion) {
    table();
    for c in cases() {
        let (x, u, p) = (point(c.nx, 0.37), point(NU, 0.29), point(c.np, 0.11));
        let (mut v, mut jx, mut ju) = (
            vec![0.0; c.rows],
            vec![0.0; c.rows * c.nx],
            vec![0.0; c.rows * NU],
        );
        let mut cas = CasadiJacobian::new(c.dense);
        cr.bench_function(&format!("ocp-derive {}", c.name), |b| {
            b.iter(|| {
                (c.ours)(
                    black_box(&x),
                    black_box(&u),
                    black_box(&p),
                    &mut v,
                    &mut jx,
                    &mut ju,
                )
            })
        });
        cr.bench_function(&format!("casadi {}", c.name), |b| {
            // SAFETY: the buffers have the function's sizes.
            b.iter(|| unsafe {
                cas.eval(
                    black_box(&x),
                    black_box(&u),
                    black_box(&p),
                    &mut v,
                    &mut jx,
                    &mut ju,
                )
            })
        });
    }
}

criterion_group! {
    name = group;
    config = Criterion::default().measurement_time(Duration::from_secs(2)).warm_up_time(Duration::from_millis(500));
    targets = benches
}
criterion_main!(group);

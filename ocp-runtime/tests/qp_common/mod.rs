//! Random OCP QPs for the solver tests: seeded, feasible by construction unless asked
//! otherwise.
//!
//! A reference trajectory `(x*, u*)` is simulated first; every finite bound is placed
//! around it (`lb <= g(x*, u*) <= ub`), so the QP is feasible. Gradients pull the optimum
//! away from `x*`, which makes random subsets of the bounds active. Kinds:
//! - `Regular`: bounds of width 0.1..2 around the reference, about half of them finite.
//! - `Degenerate`: singular state Hessians (Q = 0 on some stages), duplicated rows (a
//!   general row equal to an input bound), equality-like bounds (`ub - lb = 1e-6`).
//! - `NearlyInfeasible`: many bounds of width 1e-4 around the reference.
//! - `Infeasible`: hard, finite input bounds and a state bound of stage 1 out of reach.
#![allow(dead_code, clippy::needless_range_loop)]

use nalgebra::{DMatrix, DVector};
use ocp_runtime::qp::{OcpQp, QpDims};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Which family of QP to draw.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Regular,
    Degenerate,
    NearlyInfeasible,
    Infeasible,
}

/// Shape of one random QP.
#[derive(Debug, Clone, Copy)]
pub struct Shape {
    pub n: usize,
    pub nx: usize,
    pub nu: usize,
    pub ng: usize,
    pub soft: bool,
    pub kind: Kind,
    pub seed: u64,
}

fn randn(rng: &mut ChaCha8Rng) -> f64 {
    // Sum of uniforms: cheap, symmetric, unit-ish variance.
    (0..4).map(|_| rng.random::<f64>() - 0.5).sum::<f64>() * 1.7
}

fn mat(rng: &mut ChaCha8Rng, r: usize, c: usize, s: f64) -> DMatrix<f64> {
    DMatrix::from_fn(r, c, |_, _| s * randn(rng))
}

fn vecr(rng: &mut ChaCha8Rng, r: usize, s: f64) -> DVector<f64> {
    DVector::from_fn(r, |_, _| s * randn(rng))
}

/// Shapes for the property tests: five in six small (N <= 8, nx <= 8, nu <= 4, ng <= 3),
/// one in six up to `large` = (N, nx, nu, ng) from (8, 8, 3, 0) on; soft rows or not; any seed.
pub fn shapes(
    kind: Kind,
    large: (usize, usize, usize, usize),
) -> impl proptest::strategy::Strategy<Value = Shape> {
    use proptest::prelude::*;
    let small = (1usize..=8, 1usize..=8, 1usize..=4, 0usize..=3);
    let big = (8..=large.0, 8..=large.1, 3..=large.2, 0..=large.3);
    let sizes = prop_oneof![5 => small, 1 => big];
    (sizes, any::<bool>(), any::<u64>()).prop_map(move |((n, nx, nu, ng), soft, seed)| Shape {
        n,
        nx,
        nu,
        ng,
        soft,
        kind,
        seed,
    })
}

/// Draws a QP of the given shape; also returns whether it is strictly convex (unique
/// primal solution).
pub fn random_qp(sh: &Shape) -> (OcpQp, bool) {
    let mut rng = ChaCha8Rng::seed_from_u64(sh.seed);
    let (n, nx, nu, ng) = (sh.n, sh.nx, sh.nu, sh.ng);
    let mut dims = QpDims::new(n, nx, nu);
    dims.ng = vec![ng; n + 1];
    if sh.soft {
        for k in 0..=n {
            let rows = dims.rows_at(k);
            let mut idx: Vec<usize> = (0..rows).filter(|_| rng.random::<f64>() < 0.3).collect();
            if sh.kind == Kind::Infeasible && k <= 1 {
                idx.retain(|&i| i >= dims.nu_at(k) + nx || k == 0 && i >= nu);
                // Keep the input bounds of stage 0 and the state bounds of stage 1 hard.
                if k == 0 {
                    idx.retain(|&i| i >= nu);
                }
            }
            dims.soft_idx[k] = idx;
        }
    }
    let mut qp = OcpQp::new(dims.clone()).expect("valid dims");
    let degenerate = sh.kind == Kind::Degenerate;
    let mut strictly_convex = !degenerate;
    qp.x0 = vecr(&mut rng, nx, 1.0);
    for k in 0..n {
        qp.a[k] = DMatrix::identity(nx, nx) * 0.9 + mat(&mut rng, nx, nx, 0.3 / (nx as f64).sqrt());
        qp.b[k] = mat(&mut rng, nx, nu, 1.0 / (nu as f64).sqrt());
        qp.b_offset[k] = vecr(&mut rng, nx, 0.1);
    }
    // Half of the QPs get integrator-chain structure, the column classes the Riccati
    // kernels special-case: unit columns e_r (mostly on the diagonal, some elsewhere, some
    // in B) and zero columns. Drawn from a stream of its own, so the rest of the QP is the
    // same as without it.
    let mut srng = ChaCha8Rng::seed_from_u64(sh.seed ^ 0x05ee_dc01_u64);
    if srng.random::<f64>() < 0.5 {
        for k in 0..n {
            for j in 0..nx {
                let p = srng.random::<f64>();
                if p < 0.3 {
                    let r = if srng.random::<f64>() < 0.8 {
                        j
                    } else {
                        srng.random_range(0..nx)
                    };
                    qp.a[k].column_mut(j).fill(0.0);
                    qp.a[k][(r, j)] = 1.0;
                } else if p < 0.4 {
                    qp.a[k].column_mut(j).fill(0.0);
                }
            }
            for j in 0..nu {
                if srng.random::<f64>() < 0.2 {
                    let r = srng.random_range(0..nx);
                    qp.b[k].column_mut(j).fill(0.0);
                    qp.b[k][(r, j)] = 1.0;
                }
            }
        }
    }
    for k in 0..=n {
        let nuk = dims.nu_at(k);
        let nv = nx + nuk;
        let g = mat(&mut rng, nv, nv, 1.0);
        let mut h = &g * g.transpose() / nv as f64;
        let singular_q = degenerate && rng.random::<f64>() < 0.5;
        for i in 0..nv {
            h[(i, i)] += if i < nuk {
                0.1
            } else if singular_q {
                0.0
            } else {
                0.05
            };
        }
        if singular_q {
            // Zero the state block and the cross terms: Q_k = 0, S_k = 0.
            for i in nuk..nv {
                for j in 0..nv {
                    h[(i, j)] = 0.0;
                    h[(j, i)] = 0.0;
                }
            }
        }
        qp.q_hess[k] = h.view((nuk, nuk), (nx, nx)).into_owned();
        qp.q_grad[k] = vecr(&mut rng, nx, 2.0);
        if k < n {
            qp.r_hess[k] = h.view((0, 0), (nuk, nuk)).into_owned();
            qp.s_cross[k] = h.view((0, nuk), (nuk, nx)).into_owned();
            qp.r_grad[k] = vecr(&mut rng, nu, 2.0);
        }
        qp.c[k] = mat(&mut rng, ng, nx, 1.0 / (nx as f64).sqrt());
        if nuk > 0 {
            qp.d[k] = mat(&mut rng, ng, nuk, 1.0 / (nuk as f64).sqrt());
        }
        if degenerate && ng > 0 && nuk > 0 {
            // General row 0 duplicates the bound on u_0.
            qp.c[k].row_mut(0).fill(0.0);
            qp.d[k].row_mut(0).fill(0.0);
            qp.d[k][(0, 0)] = 1.0;
        }
    }
    // Reference trajectory.
    let mut xs = vec![qp.x0.clone()];
    let mut us = Vec::new();
    for k in 0..n {
        let u = vecr(&mut rng, nu, 0.5);
        let x = &qp.a[k] * &xs[k] + &qp.b[k] * &u + &qp.b_offset[k];
        us.push(u);
        xs.push(x);
    }
    let width = |rng: &mut ChaCha8Rng| match sh.kind {
        Kind::NearlyInfeasible if rng.random::<f64>() < 0.6 => 1e-4,
        _ => rng.random_range(0.1..2.0),
    };
    for k in 0..=n {
        let nuk = dims.nu_at(k);
        for i in 0..dims.rows_at(k) {
            let gref = if i < nuk {
                us[k][i]
            } else if i < nuk + nx {
                xs[k][i - nuk]
            } else {
                let r = i - nuk - nx;
                let mut v = (qp.c[k].row(r) * &xs[k])[0];
                if nuk > 0 {
                    v += (qp.d[k].row(r) * &us[k])[0];
                }
                v
            };
            let p = rng.random::<f64>();
            let (mut lb, mut ub) = (f64::NEG_INFINITY, f64::INFINITY);
            if p < 0.35 {
                lb = gref - width(&mut rng);
                ub = gref + width(&mut rng);
            } else if p < 0.5 {
                lb = gref - width(&mut rng);
            } else if p < 0.65 {
                ub = gref + width(&mut rng);
            }
            if degenerate && rng.random::<f64>() < 0.1 {
                // Equality-like: a box of width 1e-6 (an exact lb = ub has an empty
                // interior; see the solver's docs for how far that converges).
                lb = gref - 5e-7;
                ub = gref + 5e-7;
            }
            set_row_bounds(&mut qp, k, i, lb, ub);
        }
        for j in 0..dims.soft_idx[k].len() {
            qp.zl[k][j] = rng.random_range(0.1..10.0);
            qp.zu[k][j] = rng.random_range(0.1..10.0);
            qp.zl2[k][j] = if rng.random::<f64>() < 0.5 {
                0.0
            } else {
                rng.random_range(0.1..5.0)
            };
            qp.zu2[k][j] = if rng.random::<f64>() < 0.5 {
                0.0
            } else {
                rng.random_range(0.1..5.0)
            };
        }
    }
    if degenerate {
        // L1-only soft rows make slacks non-unique at zero penalty margin; keep it simple.
        strictly_convex = false;
    }
    if sh.kind == Kind::Infeasible {
        let w = 0.3;
        for i in 0..nu {
            qp.lbu[0][i] = us[0][i] - w;
            qp.ubu[0][i] = us[0][i] + w;
        }
        let reach: f64 = (0..nu).map(|j| qp.b[0][(0, j)].abs() * 2.0 * w).sum();
        qp.lbx[1][0] = xs[1][0] + reach + 1.0;
        qp.ubx[1][0] = f64::INFINITY;
    }
    (qp, strictly_convex)
}

/// Sets the bounds of constraint row `i` of stage `k` (HPIPM numbering).
pub fn set_row_bounds(qp: &mut OcpQp, k: usize, i: usize, lb: f64, ub: f64) {
    let nu = qp.dims.nu_at(k);
    let nx = qp.dims.nx;
    if i < nu {
        qp.lbu[k][i] = lb;
        qp.ubu[k][i] = ub;
    } else if i < nu + nx {
        qp.lbx[k][i - nu] = lb;
        qp.ubx[k][i - nu] = ub;
    } else {
        qp.lg[k][i - nu - nx] = lb;
        qp.ug[k][i - nu - nx] = ub;
    }
}

/// Relative difference of two solutions' stacked states and inputs `z = (x, u)`:
/// `|z_a - z_b|_2 / max(1, |z_b|_2)`.
pub fn primal_rel_diff(a: &ocp_runtime::qp::QpSolution, b: &ocp_runtime::qp::QpSolution) -> f64 {
    let mut norm = 0.0_f64;
    let mut diff = 0.0_f64;
    for (x, y) in a.x.iter().zip(&b.x).chain(a.u.iter().zip(&b.u)) {
        for (p, q) in x.iter().zip(y.iter()) {
            norm += q * q;
            diff += (p - q) * (p - q);
        }
    }
    diff.sqrt() / norm.sqrt().max(1.0)
}

/// Smallest `max(multiplier, constraint slack)` over the finite constraint sides of `sol`
/// (0 when a row is weakly active: both zero). Large means strictly complementary.
pub fn strict_complementarity_margin(qp: &OcpQp, sol: &ocp_runtime::qp::QpSolution) -> f64 {
    let d = &qp.dims;
    let mut margin = f64::INFINITY;
    for k in 0..=d.n {
        let nu = d.nu_at(k);
        for i in 0..d.rows_at(k) {
            if k == 0 && i >= nu && i < nu + d.nx {
                continue;
            }
            let g = if i < nu {
                sol.u[k][i]
            } else if i < nu + d.nx {
                sol.x[k][i - nu]
            } else {
                let r = i - nu - d.nx;
                let mut v = (qp.c[k].row(r) * &sol.x[k])[0];
                if nu > 0 {
                    v += (qp.d[k].row(r) * &sol.u[k])[0];
                }
                v
            };
            let (sl, su) = match d.soft_idx[k].iter().position(|&s| s == i) {
                Some(j) => (sol.sl[k][j], sol.su[k][j]),
                None => (0.0, 0.0),
            };
            let (lb, ub) = qp.row_bounds(k, i);
            if lb.is_finite() {
                margin = margin.min(sol.lam_lower[k][i].max(g - lb + sl));
            }
            if ub.is_finite() {
                margin = margin.min(sol.lam_upper[k][i].max(ub - g + su));
            }
        }
    }
    margin
}

/// Time step of [`soft_pendulum`] (s).
const DT: f64 = 0.05;

/// Pendulum `theta'' = -g/l sin(theta) - d omega + u`, linearised at the bottom and
/// discretised with explicit Euler; `|u| <= 1`, `|omega| <= 1` soft (both sides, L1 `z1`,
/// L2 `z2`) at stages 1..N, `x0 = (0, 4)`: the upper bound is violated by about 3 at
/// `x_1` and needs slack for several stages.
pub fn soft_pendulum(n: usize, z1: f64, z2: f64) -> OcpQp {
    let mut dims = QpDims::new(n, 2, 1);
    for k in 1..=n {
        // Row numbering: input bounds (nu), then state bounds; omega is state 1.
        dims.soft_idx[k] = vec![dims.nu_at(k) + 1];
    }
    let mut qp = OcpQp::new(dims).unwrap();
    let (g_l, damping) = (9.81, 0.1);
    for k in 0..n {
        qp.a[k] = DMatrix::from_row_slice(2, 2, &[1.0, DT, -g_l * DT, 1.0 - damping * DT]);
        qp.b[k] = DMatrix::from_row_slice(2, 1, &[0.0, DT]);
        qp.r_hess[k][(0, 0)] = 0.01;
        qp.lbu[k].fill(-1.0);
        qp.ubu[k].fill(1.0);
    }
    for k in 0..=n {
        qp.q_hess[k] = DMatrix::from_diagonal(&DVector::from_row_slice(&[1.0, 0.1]));
        if k > 0 {
            qp.lbx[k][1] = -1.0;
            qp.ubx[k][1] = 1.0;
            qp.zl[k].fill(z1);
            qp.zu[k].fill(z1);
            qp.zl2[k].fill(z2);
            qp.zu2[k].fill(z2);
        }
    }
    qp.x0 = DVector::from_row_slice(&[0.0, 4.0]);
    qp
}

/// The property tests' configuration: `cases` cases from a fixed seed, so that every run
/// (CI's included) draws the same QPs. `PROPTEST_RNG_SEED=<u64>` picks another seed,
/// `PROPTEST_RNG_SEED=random` a fresh one each run, `PROPTEST_CASES=<n>` another number of
/// cases (the wider check: `tools/property_tests.sh`).
pub fn proptest_config(cases: u32) -> proptest::test_runner::Config {
    use proptest::test_runner::{Config, RngSeed};
    let env = |k: &str| std::env::var(k).ok();
    let rng_seed = match env("PROPTEST_RNG_SEED").as_deref() {
        None => RngSeed::Fixed(FIXED_SEED),
        Some("random") => RngSeed::Random,
        Some(s) => s
            .parse()
            .map(RngSeed::Fixed)
            .unwrap_or(RngSeed::Fixed(FIXED_SEED)),
    };
    let cases = env("PROPTEST_CASES")
        .and_then(|s| s.parse().ok())
        .unwrap_or(cases);
    Config {
        cases,
        rng_seed,
        ..Config::default()
    }
}

/// The property tests' seed unless `PROPTEST_RNG_SEED` says otherwise.
pub const FIXED_SEED: u64 = 20_261_219;

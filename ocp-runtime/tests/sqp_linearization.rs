//! The QP that `SqpRti::prepare` builds, checked entry by entry.
//!
//! - With [`AffineErk`] (the Jacobian cache: stages after the first copy the previous
//!   stage's `A_k`, `B_k`) the QP is bit for bit the one plain [`Erk`] builds, for held and
//!   for stage-varying parameters.
//! - The Gauss-Newton blocks `Q_k`, `S_k`, `R_k` (written at the Hessian's structural
//!   non-zeros for a diagonal weight, in full for a general one) equal `J' W J + lm I`
//!   formed densely from the model's Jacobians, also after switching a stage from a
//!   general weight back to a diagonal one (no stale entries).

use ocp_runtime::integrator::AffineErk;
use ocp_runtime::qp::{IpmSettings, OcpQp, RiccatiIpm};
use ocp_runtime::{DiscreteDynamics, Erk, OcpModel, SqpRti, SqpSettings};

/// Two masses on springs with parameter-dependent stiffness and damping: affine in
/// `(x, u)` at fixed parameters. The residual couples the positions (an off-diagonal
/// Hessian block) and mixes a state with the input.
#[ocp_derive::ocp]
pub mod springs {
    pub struct State {
        pub q: [f64; 2],
        pub v: [f64; 2],
    }
    pub struct Input {
        pub f: [f64; 2],
    }
    pub struct Params {
        pub k: f64,
        pub c: f64,
        pub bias: f64,
    }
    pub fn dynamics(x: &State, u: &Input, p: &Params) -> State {
        State {
            q: [x.v[0], x.v[1]],
            v: [
                -p.k * x.q[0] + p.k * (x.q[1] - x.q[0]) - p.c * x.v[0] + u.f[0] + p.bias,
                -p.k * (x.q[1] - x.q[0]) - p.c * x.v[1] + u.f[1],
            ],
        }
    }
    pub fn stage_residual(x: &State, u: &Input, _p: &Params) -> [f64; 5] {
        [
            x.q[0] - x.q[1],
            x.q[0] + 2.0 * x.q[1],
            x.v[0],
            u.f[0] + 0.5 * x.v[1],
            u.f[1],
        ]
    }
    pub fn terminal_residual(x: &State, _p: &Params) -> [f64; 3] {
        [x.q[0] - x.q[1], x.q[1], x.v[0] + x.v[1]]
    }
    pub fn constraints(x: &State, u: &Input, _p: &Params) -> [f64; 1] {
        [x.q[0] + u.f[1]]
    }
}

type M = springs::Model;
const N: usize = 6;
const DT: f64 = 0.1;

fn solver<D: DiscreteDynamics<M>>(dynamics: D, lm: f64) -> SqpRti<M, D, RiccatiIpm> {
    let settings = SqpSettings {
        levenberg_marquardt: lm,
        ..SqpSettings::default()
    };
    let mut sqp = SqpRti::new(springs::Model, dynamics, N, &[], settings, |qp: &OcpQp| {
        RiccatiIpm::new(&qp.dims, IpmSettings::default())
    })
    .unwrap();
    sqp.set_weight_diag_all(&[4.0, 1.0, 0.5, 2.0, 0.1]).unwrap();
    sqp.set_terminal_weight_diag(&[10.0, 3.0, 1.0]).unwrap();
    sqp.set_input_bounds_all(&[-5.0, -5.0], &[5.0, 5.0])
        .unwrap();
    sqp.set_path_bounds_all(&[-2.0], &[2.0]).unwrap();
    sqp.set_params_all(&[3.0, 0.4, 0.2]).unwrap();
    for k in 0..N {
        let t = k as f64;
        sqp.set_reference(k, &[0.1 * t, 0.5, -0.2, 0.0, 0.1])
            .unwrap();
    }
    sqp
}

/// Every matrix and vector of the two QPs, bitwise.
fn assert_same_qp(a: &OcpQp, b: &OcpQp, when: &str) {
    let mats = |q: &OcpQp| {
        let mut v: Vec<(String, Vec<f64>)> = Vec::new();
        for (name, list) in [
            ("A", &q.a),
            ("B", &q.b),
            ("Q", &q.q_hess),
            ("R", &q.r_hess),
            ("S", &q.s_cross),
            ("C", &q.c),
            ("D", &q.d),
        ] {
            for (k, m) in list.iter().enumerate() {
                v.push((format!("{name}[{k}]"), m.as_slice().to_vec()));
            }
        }
        for (name, list) in [
            ("b", &q.b_offset),
            ("q", &q.q_grad),
            ("r", &q.r_grad),
            ("lbu", &q.lbu),
            ("ubu", &q.ubu),
            ("lbx", &q.lbx),
            ("ubx", &q.ubx),
            ("lg", &q.lg),
            ("ug", &q.ug),
        ] {
            for (k, m) in list.iter().enumerate() {
                v.push((format!("{name}[{k}]"), m.as_slice().to_vec()));
            }
        }
        v
    };
    for ((name, x), (_, y)) in mats(a).iter().zip(mats(b).iter()) {
        let xb: Vec<u64> = x.iter().map(|e| e.to_bits()).collect();
        let yb: Vec<u64> = y.iter().map(|e| e.to_bits()).collect();
        assert_eq!(xb, yb, "{when}: {name} differs");
    }
}

/// `J' W J + lm I` and `J' W r` formed densely from the model, against the QP's blocks.
fn assert_gauss_newton_blocks(sqp: &SqpRti<M, AffineErk<M>, RiccatiIpm>, w: &[Vec<f64>], lm: f64) {
    let (nx, nu, ny) = (M::NX, M::NU, M::NY);
    let nv = nx + nu;
    let m = sqp.model();
    let qp = sqp.qp();
    let p = [0.0; 3]; // the residual does not depend on p
    for (k, wk) in w.iter().enumerate() {
        let (x, u) = (sqp.state_plan(k), sqp.input_plan(k));
        let (mut y, mut jx, mut ju) = (vec![0.0; ny], vec![0.0; ny * nx], vec![0.0; ny * nu]);
        m.stage_residual_jacobian(x, u, &p, &mut y, &mut jx, &mut ju);
        let j = |r: usize, c: usize| {
            if c < nx {
                jx[r * nx + c]
            } else {
                ju[r * nu + c - nx]
            }
        };
        for a in 0..nv {
            for b in 0..nv {
                let mut h: f64 = (0..ny)
                    .flat_map(|r| (0..ny).map(move |s| (r, s)))
                    .map(|(r, s)| j(r, a) * wk[r * ny + s] * j(s, b))
                    .sum();
                if a == b {
                    h += lm;
                }
                let got = match (a < nx, b < nx) {
                    (true, true) => qp.q_hess[k][(a, b)],
                    (false, false) => qp.r_hess[k][(a - nx, b - nx)],
                    (false, true) => qp.s_cross[k][(a - nx, b)],
                    (true, false) => qp.s_cross[k][(b - nx, a)],
                };
                assert!(
                    (got - h).abs() < 1e-12,
                    "stage {k} Hessian ({a}, {b}): {got} vs {h}"
                );
            }
        }
    }
}

#[test]
fn affine_cache_builds_the_same_qp_as_plain_erk() {
    let erk = || Erk::<M>::rk4(DT, 2).unwrap();
    let mut plain = solver(erk(), 1e-3);
    let mut cached = solver(AffineErk::new(erk()), 1e-3);
    let x0 = [0.4, -0.3, 0.0, 0.2];
    for step in 0..8 {
        if step == 4 {
            // Stage-varying parameters: a cache miss at every stage.
            for k in 0..=N {
                let p = [3.0 + 0.1 * k as f64, 0.4, 0.2 - 0.05 * k as f64];
                plain.set_params(k, &p).unwrap();
                cached.set_params(k, &p).unwrap();
            }
        }
        plain.prepare().unwrap();
        cached.prepare().unwrap();
        assert_same_qp(plain.qp(), cached.qp(), &format!("step {step}"));
        let a = plain.feedback(&x0).unwrap().u0.to_vec();
        let b = cached.feedback(&x0).unwrap().u0.to_vec();
        assert_eq!(a, b, "step {step}");
    }
    // Held parameters: one sensitivity integration per step (8 steps, then 7 stages of
    // misses in 4 of them).
    assert!(cached.dynamics().sensitivity_evaluations() < 8 * N);
}

#[test]
fn gauss_newton_blocks_match_dense_products_across_weight_changes() {
    let lm = 1e-2;
    let mut sqp = solver(AffineErk::new(Erk::rk4(DT, 1).unwrap()), lm);
    let ny = M::NY;
    let diag = |d: &[f64]| {
        let mut w = vec![0.0; ny * ny];
        for (i, v) in d.iter().enumerate() {
            w[i * ny + i] = *v;
        }
        w
    };
    let mut w = vec![diag(&[4.0, 1.0, 0.5, 2.0, 0.1]); N];
    let x0 = [0.4, -0.3, 0.0, 0.2];
    // A general (symmetric, positive definite) weight on stage 2.
    let mut full = diag(&[2.0, 2.0, 1.0, 1.0, 1.0]);
    full[1] = 0.7;
    full[ny] = 0.7;
    full[3 * ny + 4] = -0.3;
    full[4 * ny + 3] = -0.3;
    for step in 0..3 {
        match step {
            1 => {
                sqp.set_weight(2, &full).unwrap();
                w[2] = full.clone();
            }
            2 => {
                sqp.set_weight_diag(2, &[1.0, 3.0, 0.5, 0.25, 2.0]).unwrap();
                w[2] = diag(&[1.0, 3.0, 0.5, 0.25, 2.0]);
            }
            _ => {}
        }
        sqp.prepare().unwrap();
        assert_gauss_newton_blocks(&sqp, &w, lm);
        sqp.feedback(&x0).unwrap();
    }
}

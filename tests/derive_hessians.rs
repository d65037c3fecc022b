//! Second derivatives through the macro (`#[ocp(hessians)]`, `stage_cost`, `terminal_cost`):
//! a planar quadrotor with an obstacle, a general (not least-squares) cost and terminal
//! constraints. Every weighted Hessian and every cost derivative is compared with the same
//! functions written in plain Rust over hyper-dual numbers (exact second derivatives, one
//! pair of directions at a time) at random points with random weights, and with central
//! differences of the generated first derivatives (`check_hessians`); the declared sparsity
//! is checked on the way.

// Index loops: the same indices address several matrices and the hyper-dual directions.
#![allow(clippy::needless_range_loop)]

#[path = "support/hyperdual.rs"]
mod hyperdual;

use hyperdual::{assert_close, hyperdual_hessian, weighted};
use num_dual::{DualNum, HyperDual64};
use ocp_runtime::{check_hessians, OcpModel};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[ocp_derive::ocp(hessians)]
pub mod quad {
    pub struct State {
        pub p: [f64; 2],
        pub theta: f64,
        pub v: [f64; 2],
        pub omega: f64,
    }
    pub struct Input {
        pub thrust: [f64; 2],
    }
    pub struct Params {
        pub mass: f64,
        pub obstacle: [f64; 2],
        pub radius: f64,
    }

    const G: f64 = 9.81;
    const ARM: f64 = 0.2;
    const INERTIA: f64 = 0.02;

    pub fn dynamics(x: &State, u: &Input, p: &Params) -> State {
        let total = u.thrust[0] + u.thrust[1];
        State {
            p: x.v,
            theta: x.omega,
            v: [
                -total * x.theta.sin() / p.mass,
                total * x.theta.cos() / p.mass - G,
            ],
            omega: (u.thrust[1] - u.thrust[0]) * ARM / INERTIA,
        }
    }

    pub fn stage_residual(x: &State, u: &Input) -> [f64; 4] {
        [
            x.p[0] - 1.0,
            x.p[1] - 1.0,
            x.theta.sin(),
            u.thrust[0] * u.thrust[1],
        ]
    }

    pub fn terminal_residual(x: &State) -> [f64; 2] {
        [x.omega * x.theta, x.v[0].atan2(1.0 + x.v[1] * x.v[1])]
    }

    fn squared_distance(a: [f64; 2], b: [f64; 2]) -> f64 {
        (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)
    }

    pub fn constraints(x: &State, u: &Input, p: &Params) -> [f64; 2] {
        [
            squared_distance(x.p, p.obstacle) - p.radius * p.radius,
            (u.thrust[0] - u.thrust[1]) * x.theta.cos(),
        ]
    }

    pub fn terminal_constraints(x: &State) -> [f64; 1] {
        [x.v[0] * x.v[0] + x.v[1] * x.v[1] * x.theta.cos()]
    }

    /// Thrust effort about hover, a smooth speed penalty and an exp-barrier near the obstacle.
    pub fn stage_cost(x: &State, u: &Input, p: &Params) -> f64 {
        let hover = p.mass * G / 2.0;
        let effort = (u.thrust[0] - hover).powi(2) + (u.thrust[1] - hover).powi(2);
        let speed = (1.0 + x.v[0] * x.v[0] + x.v[1] * x.v[1]).sqrt();
        let near = (-(squared_distance(x.p, p.obstacle) / (p.radius * p.radius))).exp();
        0.01 * effort + 0.1 * speed + near * (1.0 + x.omega * x.omega).ln()
    }

    pub fn terminal_cost(x: &State, p: &Params) -> f64 {
        10.0 * squared_distance(x.p, [1.0, 1.0]) + x.theta.cos() * (0.3 * x.omega).exp() / p.mass
    }
}

const NX: usize = quad::NX;
const NU: usize = quad::NU;
const N: usize = NX + NU;

/// The model's functions in plain Rust, generic over the number type: `z = (x, u)`,
/// `par = (mass, obstacle x, obstacle y, radius)`.
fn dynamics<T: DualNum<Primitive = f64> + Copy>(z: &[T; N], par: &[f64; 4]) -> [T; NX] {
    let total = z[6] + z[7];
    [
        z[3],
        z[4],
        z[5],
        -total * z[2].sin() / par[0],
        total * z[2].cos() / par[0] - 9.81,
        (z[7] - z[6]) * (0.2 / 0.02),
    ]
}

fn stage_residual<T: DualNum<Primitive = f64> + Copy>(z: &[T; N]) -> [T; 4] {
    [z[0] - 1.0, z[1] - 1.0, z[2].sin(), z[6] * z[7]]
}

fn terminal_residual<T: DualNum<Primitive = f64> + Copy>(z: &[T; NX]) -> [T; 2] {
    [z[5] * z[2], z[3].atan2(z[4] * z[4] + 1.0)]
}

fn squared_distance<T: DualNum<Primitive = f64> + Copy>(px: T, py: T, ox: f64, oy: f64) -> T {
    (px - ox).powi(2) + (py - oy).powi(2)
}

fn constraints<T: DualNum<Primitive = f64> + Copy>(z: &[T; N], par: &[f64; 4]) -> [T; 2] {
    [
        squared_distance(z[0], z[1], par[1], par[2]) - par[3] * par[3],
        (z[6] - z[7]) * z[2].cos(),
    ]
}

fn terminal_constraints<T: DualNum<Primitive = f64> + Copy>(z: &[T; NX]) -> [T; 1] {
    [z[3] * z[3] + z[4] * z[4] * z[2].cos()]
}

fn stage_cost<T: DualNum<Primitive = f64> + Copy>(z: &[T; N], par: &[f64; 4]) -> T {
    let hover = par[0] * 9.81 / 2.0;
    let effort = (z[6] - hover).powi(2) + (z[7] - hover).powi(2);
    let speed = (z[3] * z[3] + z[4] * z[4] + 1.0).sqrt();
    let near = (-(squared_distance(z[0], z[1], par[1], par[2]) / (par[3] * par[3]))).exp();
    effort * 0.01 + speed * 0.1 + near * (z[5] * z[5] + 1.0).ln()
}

fn terminal_cost<T: DualNum<Primitive = f64> + Copy>(z: &[T; NX], par: &[f64; 4]) -> T {
    squared_distance(z[0], z[1], 1.0, 1.0) * 10.0 + z[2].cos() * (z[5] * 0.3).exp() / par[0]
}

struct Point {
    x: [f64; NX],
    u: [f64; NU],
    par: [f64; 4],
}

fn random_point(rng: &mut ChaCha8Rng) -> Point {
    Point {
        x: std::array::from_fn(|_| rng.random_range(-2.0..2.0)),
        u: std::array::from_fn(|_| rng.random_range(0.0..8.0)),
        par: [
            rng.random_range(0.5..1.5),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(0.2..0.8),
        ],
    }
}

fn random_weights<const R: usize>(rng: &mut ChaCha8Rng) -> [f64; R] {
    std::array::from_fn(|_| rng.random_range(-3.0..3.0))
}

#[test]
fn weighted_hessians_match_hyper_duals() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for _ in 0..100 {
        let Point { x, u, par } = random_point(&mut rng);
        let z: [f64; N] = std::array::from_fn(|i| if i < NX { x[i] } else { u[i - NX] });
        let params = quad::Params {
            mass: par[0],
            obstacle: [par[1], par[2]],
            radius: par[3],
        }
        .to_array();

        let w: [f64; NX] = random_weights(&mut rng);
        let want = hyperdual_hessian(|z| weighted(dynamics(z, &par), &w), &z);
        assert_close(
            "dynamics",
            &quad::dynamics_hessian(&x, &u, &params, &w),
            &want,
        );

        let w: [f64; 4] = random_weights(&mut rng);
        let want = hyperdual_hessian(|z| weighted(stage_residual(z), &w), &z);
        let got = quad::stage_residual_hessian(&x, &u, &params, &w);
        assert_close("stage residual", &got, &want);

        let w: [f64; 2] = random_weights(&mut rng);
        let want = hyperdual_hessian(|z| weighted(constraints(z, &par), &w), &z);
        assert_close(
            "constraints",
            &quad::constraints_hessian(&x, &u, &params, &w),
            &want,
        );

        let w: [f64; 2] = random_weights(&mut rng);
        let want = hyperdual_hessian(|z| weighted(terminal_residual(z), &w), &x);
        let got = quad::terminal_residual_hessian(&x, &params, &w);
        assert_close("terminal residual", &got, &want);

        let w: [f64; 1] = random_weights(&mut rng);
        let want = hyperdual_hessian(|z| weighted(terminal_constraints(z), &w), &x);
        let got = quad::terminal_constraints_hessian(&x, &params, &w);
        assert_close("terminal constraints", &got, &want);
    }
}

#[test]
fn cost_derivatives_match_hyper_duals() {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    for _ in 0..100 {
        let Point { x, u, par } = random_point(&mut rng);
        let z: [f64; N] = std::array::from_fn(|i| if i < NX { x[i] } else { u[i - NX] });
        let params = quad::Params {
            mass: par[0],
            obstacle: [par[1], par[2]],
            radius: par[3],
        }
        .to_array();

        let (value, grad, hess) = quad::stage_cost_derivatives(&x, &u, &params);
        let want = hyperdual_hessian(|z| stage_cost(z, &par), &z);
        assert_close("stage cost", &hess, &want);
        let zz: [HyperDual64; N] = std::array::from_fn(|i| HyperDual64::from_re(z[i]));
        assert!((value - stage_cost(&zz, &par).re).abs() <= 1e-12 * (1.0 + value.abs()));
        assert_eq!(quad::Model.stage_cost(&x, &u, &params), value);
        for j in 0..N {
            let dz: [HyperDual64; N] = std::array::from_fn(|i| {
                HyperDual64::new(z[i], if i == j { 1.0 } else { 0.0 }, 0.0, 0.0)
            });
            let d = stage_cost(&dz, &par).eps1;
            assert!((grad[j] - d).abs() <= 1e-10 * (1.0 + d.abs()), "grad {j}");
        }

        let (value, grad, hess) = quad::terminal_cost_derivatives(&x, &params);
        let want = hyperdual_hessian(|z| terminal_cost(z, &par), &x);
        assert_close("terminal cost", &hess, &want);
        assert_eq!(quad::Model.terminal_cost(&x, &params), value);
        for j in 0..NX {
            let dz: [HyperDual64; NX] = std::array::from_fn(|i| {
                HyperDual64::new(x[i], if i == j { 1.0 } else { 0.0 }, 0.0, 0.0)
            });
            let d = terminal_cost(&dz, &par).eps1;
            assert!(
                (grad[j] - d).abs() <= 1e-10 * (1.0 + d.abs()),
                "terminal grad {j}"
            );
        }
    }
}

#[test]
fn hessians_match_finite_differences_of_the_jacobians() {
    const { assert!(quad::Model::HAS_HESSIANS) };
    const { assert!(quad::Model::HAS_STAGE_COST && quad::Model::HAS_TERMINAL_COST) };
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    for _ in 0..50 {
        let Point { x, u, par } = random_point(&mut rng);
        let params = quad::Params {
            mass: par[0],
            obstacle: [par[1], par[2]],
            radius: par[3],
        }
        .to_array();
        let report = check_hessians(&quad::Model, &x, &u, &params).unwrap();
        assert!(report.within(1e-6), "{report}");
        // Nothing is compared vacuously.
        assert_eq!(report.dynamics.rows, N);
        assert_eq!(report.terminal_constraints.rows, NX);
    }
}

#[test]
fn hessian_sparsity_is_structural() {
    // The dynamics are linear in the velocities and affine in the thrusts given theta:
    // second derivatives only couple theta with itself and with the thrusts.
    let mut nz: Vec<(usize, usize)> = quad::DYNAMICS_HESS.nonzeros.to_vec();
    nz.sort_unstable();
    assert_eq!(nz, vec![(2, 2), (2, 6), (2, 7), (6, 2), (7, 2)]);
    // The stage residual's only curvature: sin(theta) and thrust[0] * thrust[1].
    let mut nz: Vec<(usize, usize)> = quad::STAGE_RESIDUAL_HESS.nonzeros.to_vec();
    nz.sort_unstable();
    assert_eq!(nz, vec![(2, 2), (6, 7), (7, 6)]);
    // Symmetric patterns.
    for s in [
        quad::DYNAMICS_HESS,
        quad::CONSTRAINTS_HESS,
        quad::STAGE_COST_HESS,
        quad::TERMINAL_COST_HESS,
        quad::TERMINAL_RESIDUAL_HESS,
    ] {
        for &(j, k) in s.nonzeros {
            assert!(s.contains(k, j), "({j}, {k}) without its mirror");
        }
    }
}

/// A model without `hessians` has none, and its trait defaults say so loudly (NaN), while
/// an undeclared cost is zero.
#[ocp_derive::ocp]
pub mod plain {
    pub struct State {
        pub a: f64,
    }
    pub struct Input {
        pub b: f64,
    }
    pub fn dynamics(x: &State, u: &Input) -> State {
        State { a: x.a * u.b }
    }
}

#[test]
fn models_without_hessians_say_so() {
    const { assert!(!plain::Model::HAS_HESSIANS && !plain::Model::HAS_STAGE_COST) };
    let mut h = [0.0; 4];
    plain::Model.dynamics_hessian(&[1.0], &[2.0], &[], &[1.0], &mut h);
    assert!(h.iter().all(|v| v.is_nan()));
    let (mut g, mut h) = ([1.0; 2], [1.0; 4]);
    assert_eq!(
        plain::Model.stage_cost_derivatives(&[1.0], &[2.0], &[], &mut g, &mut h),
        0.0
    );
    assert_eq!((g, h), ([0.0; 2], [0.0; 4]));
}

//! The second derivatives of the example models declared with `#[ocp(hessians)]`
//! (`quadrotor`, `cartpole_energy`, `vanderpol`, `two_link`, `parking`): every weighted
//! Hessian and every cost derivative
//! against the same functions over hyper-dual numbers at random points with random
//! weights, and against central differences of the generated first derivatives
//! (`check_hessians`).

#![allow(clippy::needless_range_loop)]

#[path = "support/hyperdual.rs"]
mod hyperdual;

use hyperdual::{assert_close, hyperdual_hessian, weighted};
use num_dual::{DualNum, HyperDual64};
use ocp_runtime::{check_hessians, OcpModel};
use ocp_toolkit::models::{
    cartpole_energy as cp, parking as park, quadrotor as quad, two_link as arm, vanderpol as vdp,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const G: f64 = 9.81;

mod quad_dual {
    use super::*;
    pub const N: usize = 8;
    /// `z = (p, theta, v, omega, thrust)`, `par = (mass, target, obstacle, radius)`.
    pub fn dynamics<T: DualNum<Primitive = f64> + Copy>(z: &[T; N], par: &[f64; 6]) -> [T; 6] {
        let total = z[6] + z[7];
        [
            z[3],
            z[4],
            z[5],
            -total * z[2].sin() / par[0],
            total * z[2].cos() / par[0] - G,
            (z[7] - z[6]) * (0.2 / 0.02),
        ]
    }
    pub fn stage_residual<T: DualNum<Primitive = f64> + Copy>(
        z: &[T; N],
        par: &[f64; 6],
    ) -> [T; 8] {
        let hover = par[0] * G / 2.0;
        [
            z[0] - par[1],
            z[1] - par[2],
            z[2],
            z[3],
            z[4],
            z[5],
            z[6] - hover,
            z[7] - hover,
        ]
    }
    pub fn constraints<T: DualNum<Primitive = f64> + Copy>(z: &[T; N], par: &[f64; 6]) -> [T; 1] {
        [(z[0] - par[3]).powi(2) + (z[1] - par[4]).powi(2) - par[5] * par[5]]
    }
}

#[test]
fn quadrotor_hessians_match_hyper_duals_and_differences() {
    use quad_dual::N;
    const { assert!(quad::Model::HAS_HESSIANS) };
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    for _ in 0..100 {
        let x: [f64; 6] = std::array::from_fn(|_| rng.random_range(-2.0..2.0));
        let u: [f64; 2] = std::array::from_fn(|_| rng.random_range(0.0..6.0));
        let par: [f64; 6] = [
            rng.random_range(0.3..1.5),
            rng.random_range(-2.0..2.0),
            rng.random_range(-2.0..2.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(0.2..0.8),
        ];
        let params = quad::Params {
            mass: par[0],
            target: [par[1], par[2]],
            obstacle: [par[3], par[4]],
            radius: par[5],
        }
        .to_array();
        let z: [f64; N] = std::array::from_fn(|i| if i < 6 { x[i] } else { u[i - 6] });

        let w: [f64; 6] = std::array::from_fn(|_| rng.random_range(-3.0..3.0));
        let want = hyperdual_hessian(|z| weighted(quad_dual::dynamics(z, &par), &w), &z);
        assert_close(
            "quadrotor dynamics",
            &quad::dynamics_hessian(&x, &u, &params, &w),
            &want,
        );

        let w: [f64; 8] = std::array::from_fn(|_| rng.random_range(-3.0..3.0));
        let want = hyperdual_hessian(|z| weighted(quad_dual::stage_residual(z, &par), &w), &z);
        let got = quad::stage_residual_hessian(&x, &u, &params, &w);
        assert_close("quadrotor stage residual", &got, &want);

        let w: [f64; 1] = [rng.random_range(-3.0..3.0)];
        let want = hyperdual_hessian(|z| weighted(quad_dual::constraints(z, &par), &w), &z);
        let got = quad::constraints_hessian(&x, &u, &params, &w);
        assert_close("quadrotor constraints", &got, &want);

        let report = check_hessians(&quad::Model, &x, &u, &params).unwrap();
        assert!(report.within(1e-6), "{report}");
    }
}

mod cart_dual {
    use super::*;
    pub const N: usize = 5;
    /// `z = (p, theta, v, omega, force)`, `par = (m_cart, m_pole, l, g, w_up, w_p, w_v, w_f)`.
    pub fn dynamics<T: DualNum<Primitive = f64> + Copy>(z: &[T; N], par: &[f64; 8]) -> [T; 4] {
        let (mc, mp, l, g) = (par[0], par[1], par[2], par[3]);
        let (s, c) = (z[1].sin(), z[1].cos());
        let den = s * s * mp + mc;
        [
            z[2],
            z[3],
            (z[4] + s * mp * (z[3] * z[3] * l + c * g)) / den,
            (-z[4] * c - z[3] * z[3] * c * s * (mp * l) - s * ((mc + mp) * g)) / (den * l),
        ]
    }
    pub fn stage_cost<T: DualNum<Primitive = f64> + Copy>(z: &[T; N], par: &[f64; 8]) -> T {
        (z[1].cos() + 1.0) * par[4]
            + z[0] * z[0] * par[5]
            + (z[2] * z[2] + z[3] * z[3]) * par[6]
            + z[4] * z[4] * par[7]
    }
    pub fn terminal_cost<T: DualNum<Primitive = f64> + Copy>(z: &[T; 4], par: &[f64; 8]) -> T {
        ((z[1].cos() + 1.0) * par[4] + z[0] * z[0] * par[5] + (z[2] * z[2] + z[3] * z[3]) * par[6])
            * 10.0
    }
}

#[test]
fn cartpole_energy_derivatives_match_hyper_duals_and_differences() {
    use cart_dual::N;
    const { assert!(cp::Model::HAS_HESSIANS && cp::Model::HAS_STAGE_COST) };
    const { assert!(cp::Model::HAS_TERMINAL_COST) };
    let mut rng = ChaCha8Rng::seed_from_u64(22);
    for _ in 0..100 {
        let x: [f64; 4] = std::array::from_fn(|_| rng.random_range(-4.0..4.0));
        let u = [rng.random_range(-40.0..40.0)];
        let par: [f64; 8] = [
            rng.random_range(0.5..2.0),
            rng.random_range(0.05..0.5),
            rng.random_range(0.3..1.2),
            9.81,
            rng.random_range(1.0..20.0),
            rng.random_range(0.1..2.0),
            rng.random_range(0.01..1.0),
            rng.random_range(1e-4..1e-2),
        ];
        let params = cp::Params {
            m_cart: par[0],
            m_pole: par[1],
            l: par[2],
            g: par[3],
            w_up: par[4],
            w_p: par[5],
            w_v: par[6],
            w_f: par[7],
        }
        .to_array();
        let z: [f64; N] = std::array::from_fn(|i| if i < 4 { x[i] } else { u[0] });

        let w: [f64; 4] = std::array::from_fn(|_| rng.random_range(-3.0..3.0));
        let want = hyperdual_hessian(|z| weighted(cart_dual::dynamics(z, &par), &w), &z);
        assert_close(
            "cart-pole dynamics",
            &cp::dynamics_hessian(&x, &u, &params, &w),
            &want,
        );

        let (value, grad, hess) = cp::stage_cost_derivatives(&x, &u, &params);
        assert_close(
            "stage cost",
            &hess,
            &hyperdual_hessian(|z| cart_dual::stage_cost(z, &par), &z),
        );
        let re: [HyperDual64; N] = std::array::from_fn(|i| HyperDual64::from_re(z[i]));
        let v = cart_dual::stage_cost(&re, &par).re;
        assert!((value - v).abs() <= 1e-12 * (1.0 + v.abs()));
        for j in 0..N {
            let dz: [HyperDual64; N] = std::array::from_fn(|i| {
                HyperDual64::new(z[i], if i == j { 1.0 } else { 0.0 }, 0.0, 0.0)
            });
            let d = cart_dual::stage_cost(&dz, &par).eps1;
            assert!(
                (grad[j] - d).abs() <= 1e-10 * (1.0 + d.abs()),
                "stage cost gradient {j}"
            );
        }

        let (_, grad, hess) = cp::terminal_cost_derivatives(&x, &params);
        assert_close(
            "terminal cost",
            &hess,
            &hyperdual_hessian(|z| cart_dual::terminal_cost(z, &par), &x),
        );
        for j in 0..4 {
            let dz: [HyperDual64; 4] = std::array::from_fn(|i| {
                HyperDual64::new(x[i], if i == j { 1.0 } else { 0.0 }, 0.0, 0.0)
            });
            let d = cart_dual::terminal_cost(&dz, &par).eps1;
            assert!(
                (grad[j] - d).abs() <= 1e-10 * (1.0 + d.abs()),
                "terminal cost gradient {j}"
            );
        }

        let report = check_hessians(&cp::Model, &x, &u, &params).unwrap();
        assert!(report.within(1e-6), "{report}");
    }
}

/// `d out / d z_j` of `f` at `z` by hyper-dual numbers (the first derivative).
fn hyperdual_gradient<const M: usize>(
    f: impl Fn(&[HyperDual64; M]) -> HyperDual64,
    z: &[f64; M],
) -> [f64; M] {
    std::array::from_fn(|j| {
        let dz: [HyperDual64; M] = std::array::from_fn(|i| {
            HyperDual64::new(z[i], if i == j { 1.0 } else { 0.0 }, 0.0, 0.0)
        });
        f(&dz).eps1
    })
}

#[test]
fn vanderpol_hessians_match_hyper_duals_and_differences() {
    const { assert!(vdp::Model::HAS_HESSIANS) };
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    let params: [f64; 0] = [];
    for _ in 0..100 {
        let x: [f64; 2] = std::array::from_fn(|_| rng.random_range(-3.0..3.0));
        let u = [rng.random_range(-1.0..1.0)];
        let z = [x[0], x[1], u[0]];
        let w: [f64; 2] = std::array::from_fn(|_| rng.random_range(-3.0..3.0));
        let want = hyperdual_hessian(
            |z| {
                let f = [(-z[1] * z[1] + 1.0) * z[0] - z[1] + z[2], z[0]];
                weighted(f, &w)
            },
            &z,
        );
        assert_close(
            "Van der Pol dynamics",
            &vdp::dynamics_hessian(&x, &u, &params, &w),
            &want,
        );
        // The residuals and rows are linear: zero Hessians.
        let w3: [f64; 3] = std::array::from_fn(|_| rng.random_range(-3.0..3.0));
        assert_close(
            "Van der Pol stage residual",
            &vdp::stage_residual_hessian(&x, &u, &params, &w3),
            &[[0.0; 3]; 3],
        );
        let w1 = [rng.random_range(-3.0..3.0)];
        assert_close(
            "Van der Pol constraints",
            &vdp::constraints_hessian(&x, &u, &params, &w1),
            &[[0.0; 3]; 3],
        );
        assert_close(
            "Van der Pol terminal constraints",
            &vdp::terminal_constraints_hessian(&x, &params, &w1),
            &[[0.0; 2]; 2],
        );
        let report = check_hessians(&vdp::Model, &x, &u, &params).unwrap();
        assert!(report.within(1e-6), "{report}");
    }
}

mod arm_dual {
    use super::*;
    pub const N: usize = 6;
    /// `z = (q, qd, tau)`, `par = (m1, m2, l1, l2, g, q_ref1, q_ref2)`: the two-link arm's
    /// `qdd = M(q)^-1 (tau - c - g)` written out again.
    pub fn dynamics<T: DualNum<Primitive = f64> + Copy>(z: &[T; N], par: &[f64; 7]) -> [T; 4] {
        let (m1, m2, l1, l2, g) = (par[0], par[1], par[2], par[3], par[4]);
        let (lc1, lc2) = (0.5 * l1, 0.5 * l2);
        let (i1, i2) = (m1 * l1 * l1 / 12.0, m2 * l2 * l2 / 12.0);
        let (c2, s2) = (z[1].cos(), z[1].sin());
        let coupling = m2 * l1 * lc2;
        let m11 = c2 * (2.0 * coupling) + (i1 + i2 + m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2));
        let m12 = c2 * coupling + (i2 + m2 * lc2 * lc2);
        let m22 = i2 + m2 * lc2 * lc2;
        let cor1 = -s2 * coupling * (z[2] * z[3] * 2.0 + z[3] * z[3]);
        let cor2 = s2 * coupling * z[2] * z[2];
        let cos1 = z[0].cos();
        let cos12 = (z[0] + z[1]).cos();
        let g1 = cos1 * ((m1 * lc1 + m2 * l1) * g) + cos12 * (m2 * lc2 * g);
        let g2 = cos12 * (m2 * lc2 * g);
        let r1 = z[4] - cor1 - g1;
        let r2 = z[5] - cor2 - g2;
        let det = m11 * m22 - m12 * m12;
        [
            z[2],
            z[3],
            (r1 * m22 - m12 * r2) / det,
            (m11 * r2 - m12 * r1) / det,
        ]
    }
}

#[test]
fn two_link_hessians_match_hyper_duals_and_differences() {
    use arm_dual::N;
    const { assert!(arm::Model::HAS_HESSIANS) };
    let mut rng = ChaCha8Rng::seed_from_u64(24);
    for _ in 0..100 {
        let x: [f64; 4] = std::array::from_fn(|_| rng.random_range(-3.0..3.0));
        let u: [f64; 2] = std::array::from_fn(|_| rng.random_range(-15.0..15.0));
        let par: [f64; 7] = [
            rng.random_range(0.5..2.0),
            rng.random_range(0.5..2.0),
            rng.random_range(0.5..1.5),
            rng.random_range(0.5..1.5),
            9.81,
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        ];
        let params = arm::Params {
            m: [par[0], par[1]],
            l: [par[2], par[3]],
            g: par[4],
            q_ref: [par[5], par[6]],
        }
        .to_array();
        let z: [f64; N] = std::array::from_fn(|i| if i < 4 { x[i] } else { u[i - 4] });
        let w: [f64; 4] = std::array::from_fn(|_| rng.random_range(-3.0..3.0));
        let want = hyperdual_hessian(|z| weighted(arm_dual::dynamics(z, &par), &w), &z);
        assert_close(
            "two-link dynamics",
            &arm::dynamics_hessian(&x, &u, &params, &w),
            &want,
        );
        let w6: [f64; 6] = std::array::from_fn(|_| rng.random_range(-3.0..3.0));
        assert_close(
            "two-link stage residual",
            &arm::stage_residual_hessian(&x, &u, &params, &w6),
            &[[0.0; N]; N],
        );
        let report = check_hessians(&arm::Model, &x, &u, &params).unwrap();
        assert!(report.within(1e-6), "{report}");
    }
}

#[test]
fn parking_derivatives_match_hyper_duals_and_differences() {
    const N: usize = 6;
    const { assert!(park::Model::HAS_HESSIANS && park::Model::HAS_STAGE_COST) };
    let mut rng = ChaCha8Rng::seed_from_u64(25);
    for _ in 0..100 {
        let x: [f64; 4] = std::array::from_fn(|_| rng.random_range(-3.0..3.0));
        let u: [f64; 2] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
        // (w_a, w_omega, w_bump, centre, sigma, goal, goal_theta)
        let par: [f64; 9] = [
            rng.random_range(0.01..1.0),
            rng.random_range(0.01..1.0),
            rng.random_range(0.0..2.0),
            rng.random_range(-2.0..2.0),
            rng.random_range(-2.0..2.0),
            rng.random_range(0.3..1.5),
            rng.random_range(-4.0..4.0),
            rng.random_range(-4.0..4.0),
            rng.random_range(-1.0..1.0),
        ];
        let params = park::Params {
            w_a: par[0],
            w_omega: par[1],
            w_bump: par[2],
            centre: [par[3], par[4]],
            sigma: par[5],
            goal: [par[6], par[7]],
            goal_theta: par[8],
        }
        .to_array();
        let z: [f64; N] = std::array::from_fn(|i| if i < 4 { x[i] } else { u[i - 4] });
        let w: [f64; 4] = std::array::from_fn(|_| rng.random_range(-3.0..3.0));
        let want = hyperdual_hessian(
            |z| weighted([z[3] * z[2].cos(), z[3] * z[2].sin(), z[5], z[4]], &w),
            &z,
        );
        assert_close(
            "parking dynamics",
            &park::dynamics_hessian(&x, &u, &params, &w),
            &want,
        );
        let cost = |z: &[HyperDual64; N]| {
            let d2 = (z[0] - par[3]).powi(2) + (z[1] - par[4]).powi(2);
            z[4] * z[4] * par[0]
                + z[5] * z[5] * par[1]
                + (-d2 / (2.0 * par[5] * par[5])).exp() * par[2]
        };
        let (value, grad, hess) = park::stage_cost_derivatives(&x, &u, &params);
        assert_close("parking stage cost", &hess, &hyperdual_hessian(cost, &z));
        let re: [HyperDual64; N] = std::array::from_fn(|i| HyperDual64::from_re(z[i]));
        let v = cost(&re).re;
        assert!((value - v).abs() <= 1e-12 * (1.0 + v.abs()));
        let g = hyperdual_gradient(cost, &z);
        for j in 0..N {
            assert!(
                (grad[j] - g[j]).abs() <= 1e-10 * (1.0 + g[j].abs()),
                "parking stage cost gradient {j}"
            );
        }
        let w1 = [rng.random_range(-3.0..3.0)];
        let want = hyperdual_hessian(|z| weighted([z[3] * z[5]], &w1), &z);
        assert_close(
            "parking lateral row",
            &park::constraints_hessian(&x, &u, &params, &w1),
            &want,
        );
        assert_close(
            "parking terminal rows",
            &park::terminal_constraints_hessian(&x, &params, &w),
            &[[0.0; 4]; 4],
        );
        let report = check_hessians(&park::Model, &x, &u, &params).unwrap();
        assert!(report.within(1e-6), "{report}");
    }
}

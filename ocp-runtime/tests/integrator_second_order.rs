//! Second derivatives of the ERK map (`DiscreteDynamics::weighted_hessian`) against central
//! differences of its exact first derivatives: `d/dz (w' dF/dz)` column by column, for
//! Euler, RK4 and several substeps, at random points with random weights. Maps without
//! second derivatives say so.

use ocp_runtime::{DiscreteDynamics, Erk, ErkMethod, OcpModel};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A pendulum on a cart with a nonlinear drag: every entry of the dynamics' Hessian couples
/// states and the input.
#[ocp_runtime::ocp(hessians)]
pub mod cart {
    pub struct State {
        pub pos: f64,
        pub theta: f64,
        pub vel: f64,
        pub omega: f64,
    }
    pub struct Input {
        pub force: f64,
    }
    pub struct Params {
        pub drag: f64,
    }
    pub fn dynamics(x: &State, u: &Input, p: &Params) -> State {
        let s = x.theta.sin();
        let c = x.theta.cos();
        let den = 1.0 + s * s;
        let acc = (u.force * c - p.drag * x.vel * x.vel.abs().sqrt() + x.omega * x.omega * s) / den;
        State {
            pos: x.vel,
            theta: x.omega,
            vel: acc,
            omega: -9.81 * s - acc * c * u.force.tanh(),
        }
    }
    pub fn stage_residual(x: &State, u: &Input) -> [f64; 2] {
        [x.pos, u.force]
    }
}

const NX: usize = cart::NX;
const NV: usize = cart::NX + cart::NU;

/// `w' dF/d(x, u)` of `erk` at (x, u): the exact first derivatives contracted with `w`.
fn weighted_gradient(erk: &mut Erk<cart::Model>, z: &[f64], p: &[f64], w: &[f64]) -> [f64; NV] {
    let model = cart::Model;
    let (mut f, mut a, mut b) = ([0.0; NX], [0.0; NX * NX], [0.0; NX]);
    erk.simulate_with_sensitivities(&model, &z[..NX], &z[NX..], p, &mut f, &mut a, &mut b);
    let mut g = [0.0; NV];
    for i in 0..NX {
        for j in 0..NX {
            g[j] += w[i] * a[i * NX + j];
        }
        g[NX] += w[i] * b[i];
    }
    g
}

fn max_hessian_error(method: ErkMethod, dt: f64, steps: usize, seed: u64) -> f64 {
    let model = cart::Model;
    let mut erk = Erk::<cart::Model>::new(method, dt, steps).unwrap();
    assert!(erk.has_hessian(&model));
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut worst: f64 = 0.0;
    for _ in 0..20 {
        let z: Vec<f64> = (0..NV).map(|_| rng.random_range(-1.5..1.5)).collect();
        // Keep the velocity away from the kink of |v|^(3/2)'s second derivative.
        let mut z = z;
        z[2] = 0.3 + rng.random_range(0.0..1.0);
        let p = [rng.random_range(0.1..0.5)];
        let w: Vec<f64> = (0..NX).map(|_| rng.random_range(-2.0..2.0)).collect();
        let mut hess = [0.0; NV * NV];
        erk.weighted_hessian(&model, &z[..NX], &z[NX..], &p, &w, &mut hess);
        let h = 1e-6;
        for j in 0..NV {
            let (mut zp, mut zm) = (z.clone(), z.clone());
            zp[j] += h;
            zm[j] -= h;
            let gp = weighted_gradient(&mut erk, &zp, &p, &w);
            let gm = weighted_gradient(&mut erk, &zm, &p, &w);
            for i in 0..NV {
                let fd = (gp[i] - gm[i]) / (2.0 * h);
                let an = hess[i * NV + j];
                assert!(an.is_finite(), "Hessian entry ({i}, {j}) is not finite");
                worst = worst.max((fd - an).abs() / an.abs().max(1.0));
            }
        }
        for i in 0..NV {
            for j in 0..i {
                assert_eq!(hess[i * NV + j], hess[j * NV + i], "Hessian not symmetric");
            }
        }
    }
    worst
}

#[test]
fn euler_hessian_matches_differences_of_its_jacobian() {
    let err = max_hessian_error(ErkMethod::Euler, 0.05, 1, 1);
    assert!(err < 1e-6, "Euler: {err:e}");
}

#[test]
fn rk4_hessian_matches_differences_of_its_jacobian() {
    let err = max_hessian_error(ErkMethod::Rk4, 0.1, 1, 2);
    assert!(err < 1e-6, "RK4: {err:e}");
}

#[test]
fn rk4_with_substeps_hessian_matches_differences_of_its_jacobian() {
    let err = max_hessian_error(ErkMethod::Rk4, 0.2, 3, 3);
    assert!(err < 1e-6, "RK4 x 3: {err:e}");
}

/// A model declared without `hessians`: its maps say they have none, and the default fills
/// NaN rather than a plausible-looking zero.
#[ocp_runtime::ocp]
pub mod plain {
    pub struct State {
        pub x: f64,
    }
    pub struct Input {
        pub u: f64,
    }
    pub fn dynamics(x: &State, u: &Input) -> State {
        State { x: x.x.sin() * u.u }
    }
    pub fn stage_residual(x: &State, u: &Input) -> [f64; 2] {
        [x.x, u.u]
    }
}

#[test]
fn maps_without_second_derivatives_say_so() {
    let model = plain::Model;
    let mut erk = Erk::<plain::Model>::rk4(0.1, 1).unwrap();
    const { assert!(!<plain::Model as OcpModel>::HAS_HESSIANS) };
    assert!(!erk.has_hessian(&model));
    let mut hess = [0.0; 4];
    erk.weighted_hessian(&model, &[0.3], &[0.2], &[], &[1.0], &mut hess);
    assert!(hess.iter().all(|v| v.is_nan()));
}

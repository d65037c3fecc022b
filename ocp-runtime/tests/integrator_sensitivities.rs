//! The ERK integrators' sensitivities against central finite differences of the
//! discrete map itself, their convergence order, and construction errors.

#[path = "sqp_models/mod.rs"]
mod sqp_models;

use ocp_runtime::{DiscreteDynamics, Erk, ErkMethod, Error, OcpModel};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sqp_models::{CartPole, Pendulum, CARTPOLE_PARAMS};

/// Max abs error of the analytic `dF/dx, dF/du` of `erk` against central differences of
/// `F`, relative to `max(1, |entry|)`.
fn max_sensitivity_error<M: OcpModel>(
    model: &M,
    erk: &mut Erk<M>,
    x: &[f64],
    u: &[f64],
    p: &[f64],
) -> f64 {
    let (nx, nu) = (M::NX, M::NU);
    let mut f = vec![0.0; nx];
    let mut a = vec![0.0; nx * nx];
    let mut b = vec![0.0; nx * nu];
    erk.simulate_with_sensitivities(model, x, u, p, &mut f, &mut a, &mut b);
    let mut f0 = vec![0.0; nx];
    erk.simulate(model, x, u, p, &mut f0);
    for i in 0..nx {
        assert!(
            (f0[i] - f[i]).abs() <= 1e-14 * f[i].abs().max(1.0),
            "simulate and simulate_with_sensitivities disagree on F"
        );
    }
    let (mut fp, mut fm) = (vec![0.0; nx], vec![0.0; nx]);
    let mut err: f64 = 0.0;
    let h = 1e-6;
    for j in 0..nx + nu {
        let (mut xp, mut xm, mut up, mut um) = (x.to_vec(), x.to_vec(), u.to_vec(), u.to_vec());
        if j < nx {
            xp[j] += h;
            xm[j] -= h;
        } else {
            up[j - nx] += h;
            um[j - nx] -= h;
        }
        erk.simulate(model, &xp, &up, p, &mut fp);
        erk.simulate(model, &xm, &um, p, &mut fm);
        for i in 0..nx {
            let fd = (fp[i] - fm[i]) / (2.0 * h);
            let an = if j < nx {
                a[i * nx + j]
            } else {
                b[i * nu + j - nx]
            };
            err = err.max((fd - an).abs() / an.abs().max(1.0));
        }
    }
    err
}

#[test]
fn erk_sensitivities_match_finite_differences_of_f() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for method in [ErkMethod::Euler, ErkMethod::Rk4] {
        for steps in [1, 3] {
            let mut erk_p = Erk::<Pendulum>::new(method, 0.1, steps).unwrap();
            let mut erk_c = Erk::<CartPole>::new(method, 0.05, steps).unwrap();
            for _ in 0..50 {
                let x: Vec<f64> = (0..2).map(|_| rng.random_range(-3.0..3.0)).collect();
                let u = [rng.random_range(-5.0..5.0)];
                let e = max_sensitivity_error(&Pendulum, &mut erk_p, &x, &u, &[]);
                assert!(e < 1e-7, "pendulum {method:?} x{steps}: error {e:e}");
                let x: Vec<f64> = (0..4).map(|_| rng.random_range(-3.0..3.0)).collect();
                let u = [rng.random_range(-20.0..20.0)];
                let e = max_sensitivity_error(&CartPole, &mut erk_c, &x, &u, &CARTPOLE_PARAMS);
                assert!(e < 1e-6, "cart-pole {method:?} x{steps}: error {e:e}");
            }
        }
    }
}

#[test]
fn hand_written_model_jacobians_match_finite_differences() {
    // The test models' own Jacobians, so that the tests above test the integrator.
    fn check<M: OcpModel>(m: &M, x: &[f64], u: &[f64], p: &[f64]) {
        let (nx, nu) = (M::NX, M::NU);
        let (mut f, mut jx, mut ju) = (vec![0.0; nx], vec![0.0; nx * nx], vec![0.0; nx * nu]);
        m.dynamics_jacobian(x, u, p, &mut f, &mut jx, &mut ju);
        let h = 1e-6;
        let (mut fp, mut fm) = (vec![0.0; nx], vec![0.0; nx]);
        for j in 0..nx + nu {
            let (mut xp, mut xm, mut up, mut um) = (x.to_vec(), x.to_vec(), u.to_vec(), u.to_vec());
            if j < nx {
                xp[j] += h;
                xm[j] -= h;
            } else {
                up[j - nx] += h;
                um[j - nx] -= h;
            }
            m.dynamics(&xp, &up, p, &mut fp);
            m.dynamics(&xm, &um, p, &mut fm);
            for i in 0..nx {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                let an = if j < nx {
                    jx[i * nx + j]
                } else {
                    ju[i * nu + j - nx]
                };
                assert!(
                    (fd - an).abs() < 1e-6 * an.abs().max(1.0),
                    "d f_{i} / d v_{j}: {an} vs {fd}"
                );
                let structural = if j < nx {
                    M::DYNAMICS_JAC_X.contains(i, j)
                } else {
                    M::DYNAMICS_JAC_U.contains(i, j - nx)
                };
                assert!(
                    structural || an == 0.0,
                    "entry ({i}, {j}) outside the sparsity"
                );
            }
        }
    }
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for _ in 0..20 {
        let x: Vec<f64> = (0..4).map(|_| rng.random_range(-3.0..3.0)).collect();
        check(
            &CartPole,
            &x,
            &[rng.random_range(-10.0..10.0)],
            &CARTPOLE_PARAMS,
        );
        check(&Pendulum, &x[..2], &[rng.random_range(-10.0..10.0)], &[]);
    }
}

#[test]
fn rk4_is_fourth_order_and_euler_first_order() {
    let x = [2.0, -1.0];
    let u = [0.7];
    let dt = 0.4;
    let mut reference = [0.0; 2];
    Erk::<Pendulum>::rk4(dt, 4096)
        .unwrap()
        .simulate(&Pendulum, &x, &u, &[], &mut reference);
    let err = |method: ErkMethod, steps: usize| {
        let mut out = [0.0; 2];
        Erk::<Pendulum>::new(method, dt, steps)
            .unwrap()
            .simulate(&Pendulum, &x, &u, &[], &mut out);
        ((out[0] - reference[0]).powi(2) + (out[1] - reference[1]).powi(2)).sqrt()
    };
    let r4 = err(ErkMethod::Rk4, 4) / err(ErkMethod::Rk4, 8);
    assert!(
        (13.0..19.0).contains(&r4),
        "RK4 error ratio on halving h: {r4}"
    );
    let r1 = err(ErkMethod::Euler, 64) / err(ErkMethod::Euler, 128);
    assert!(
        (1.8..2.2).contains(&r1),
        "Euler error ratio on halving h: {r1}"
    );
}

#[test]
fn bad_integrator_settings_are_rejected() {
    for dt in [0.0, -0.1, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            Erk::<Pendulum>::rk4(dt, 1),
            Err(Error::InvalidSetting { name: "dt", .. })
        ));
    }
    assert!(matches!(
        Erk::<Pendulum>::euler(0.1, 0),
        Err(Error::InvalidSetting {
            name: "num_steps",
            ..
        })
    ));
}

/// A spring whose residual tracks a target: `target` is a parameter of the costs only.
#[ocp_derive::ocp]
pub mod tracked_spring {
    pub struct State {
        pub x: f64,
        pub v: f64,
    }
    pub struct Input {
        pub a: f64,
    }
    pub struct Params {
        pub target: f64,
        pub k: f64,
    }
    pub fn dynamics(x: &State, u: &Input, p: &Params) -> State {
        State {
            x: x.v,
            v: -p.k * x.x + u.a,
        }
    }
    pub fn stage_residual(x: &State, u: &Input, p: &Params) -> [f64; 2] {
        [x.x - p.target, u.a]
    }
    pub fn terminal_residual(x: &State, p: &Params) -> [f64; 1] {
        [x.x - p.target]
    }
}

/// The generated `DYNAMICS_PARAMS` names the parameters the dynamics read, and the
/// affine integrator's Jacobian cache keys on them only: a new cost parameter hits, a new
/// dynamics parameter misses, and the Jacobians stay those of a plain integration.
#[test]
fn affine_cache_ignores_parameters_the_dynamics_do_not_read() {
    use ocp_runtime::integrator::AffineErk;
    let model = tracked_spring::Model;
    assert_eq!(tracked_spring::DYNAMICS_PARAMS, &[1]);
    assert_eq!(
        <tracked_spring::Model as OcpModel>::DYNAMICS_PARAMS,
        Some(&[1usize][..])
    );
    let erk = Erk::rk4(0.05, 2).unwrap();
    let mut cached = AffineErk::new(erk.clone());
    let mut plain = erk;
    let (x, u) = ([0.3, -0.2], [0.7]);
    let (mut f, mut a, mut b) = ([0.0; 2], [0.0; 4], [0.0; 2]);
    let (mut fr, mut ar, mut br) = ([0.0; 2], [0.0; 4], [0.0; 2]);
    cached.simulate_with_sensitivities(&model, &x, &u, &[0.0, 4.0], &mut f, &mut a, &mut b);
    cached.simulate_with_sensitivities(&model, &x, &u, &[1.5, 4.0], &mut f, &mut a, &mut b);
    assert_eq!(
        cached.sensitivity_evaluations(),
        1,
        "a cost parameter must not miss"
    );
    assert!(cached.sensitivities_repeat(&[-3.0, 4.0]));
    plain.simulate_with_sensitivities(&model, &x, &u, &[1.5, 4.0], &mut fr, &mut ar, &mut br);
    assert_eq!((f, a, b), (fr, ar, br));
    cached.simulate_with_sensitivities(&model, &x, &u, &[1.5, 9.0], &mut f, &mut a, &mut b);
    assert_eq!(
        cached.sensitivity_evaluations(),
        2,
        "a dynamics parameter must miss"
    );
    assert!(!cached.sensitivities_repeat(&[1.5, 4.0]));
    plain.simulate_with_sensitivities(&model, &x, &u, &[1.5, 9.0], &mut fr, &mut ar, &mut br);
    assert_eq!((f, a, b), (fr, ar, br));
}

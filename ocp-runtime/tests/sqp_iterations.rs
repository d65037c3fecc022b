//! SQP-RTI mechanics: the prepare/feedback split, shifting, full SQP convergence, the
//! Gauss-Newton QP with full weights and stage-varying parameters, and a user-supplied
//! discrete map.

#[path = "sqp_models/mod.rs"]
mod sqp_models;

use std::f64::consts::PI;

use ocp_runtime::qp::{ClarabelQp, ClarabelSettings, IpmSettings, OcpQp, RiccatiIpm};
use ocp_runtime::sqp_rti::ShiftMode;
use ocp_runtime::{DiscreteDynamics, Erk, OcpModel, Sparsity, SqpRti, SqpSettings, SqpStatus};
use sqp_models::{simulate_plant, CartPole, Pendulum, CARTPOLE_PARAMS};

fn riccati(qp: &OcpQp) -> Result<RiccatiIpm, ocp_runtime::qp::SolverError> {
    RiccatiIpm::new(&qp.dims, IpmSettings::default())
}

fn clarabel(qp: &OcpQp) -> Result<ClarabelQp, ocp_runtime::qp::QpError> {
    ClarabelQp::new(&qp.dims, ClarabelSettings::default())
}

fn cartpole(settings: SqpSettings) -> SqpRti<CartPole, Erk<CartPole>, RiccatiIpm> {
    let mut mpc = SqpRti::new(
        CartPole,
        Erk::rk4(0.05, 2).unwrap(),
        20,
        &[],
        settings,
        riccati,
    )
    .unwrap();
    mpc.set_params_all(&CARTPOLE_PARAMS).unwrap();
    mpc.set_reference_all(&[0.0, PI, 0.0, 0.0, 0.0]).unwrap();
    mpc.set_terminal_reference(&[0.0, PI, 0.0, 0.0]).unwrap();
    mpc.set_weight_diag_all(&[2e3, 2e3, 2e-2, 2e-2, 2e-2])
        .unwrap();
    mpc.set_terminal_weight_diag(&[2e3, 2e3, 2e-2, 2e-2])
        .unwrap();
    mpc.set_input_bounds_all(&[-80.0], &[80.0]).unwrap();
    mpc
}

#[test]
fn prepare_then_feedback_is_step_and_feedback_alone_linearises() {
    let mut a = cartpole(SqpSettings::default());
    let mut b = cartpole(SqpSettings::default());
    let mut c = cartpole(SqpSettings::default());
    let mut x = [0.0; 4];
    for t in 0..30 {
        let ua = a.step(&x).unwrap().u0[0];
        b.prepare().unwrap();
        let ub = b.feedback(&x).unwrap().u0[0];
        assert_eq!(ua.to_bits(), ub.to_bits(), "step {t}: {ua} vs {ub}");
        // `feedback` alone does the preparation (shift included) itself.
        let uc = c.feedback(&x).unwrap().u0[0];
        assert_eq!(ua.to_bits(), uc.to_bits(), "step {t}: {ua} vs {uc}");
        simulate_plant(&CartPole, &mut x, &[ua], &CARTPOLE_PARAMS, 0.05);
    }
}

#[test]
fn prepare_shifts_the_plan_one_stage() {
    let mut mpc = cartpole(SqpSettings::default());
    let x0 = [0.0, 0.5, 0.0, 0.0];
    mpc.step(&x0).unwrap();
    let n = mpc.horizon();
    let xs: Vec<Vec<f64>> = (0..=n).map(|k| mpc.state_plan(k).to_vec()).collect();
    let us: Vec<Vec<f64>> = (0..n).map(|k| mpc.input_plan(k).to_vec()).collect();
    mpc.prepare().unwrap();
    for k in 0..n {
        assert_eq!(mpc.state_plan(k), &xs[k + 1][..]);
    }
    for k in 0..n - 1 {
        assert_eq!(mpc.input_plan(k), &us[k + 1][..]);
    }
    assert_eq!(mpc.input_plan(n - 1), &us[n - 1][..]);
    // The appended state is the simulated last interval.
    let mut erk = Erk::<CartPole>::rk4(0.05, 2).unwrap();
    let mut x_n = [0.0; 4];
    erk.simulate(&CartPole, &xs[n], &us[n - 1], &CARTPOLE_PARAMS, &mut x_n);
    assert_eq!(mpc.state_plan(n), &x_n[..]);
    // A second prepare without feedback does not shift again.
    mpc.prepare().unwrap();
    assert_eq!(mpc.state_plan(0), &xs[1][..]);

    // ShiftMode::Keep leaves the plan in place.
    let mut keep = cartpole(SqpSettings {
        shift: ShiftMode::Keep,
        ..Default::default()
    });
    keep.step(&x0).unwrap();
    let x1 = keep.state_plan(1).to_vec();
    keep.prepare().unwrap();
    assert_eq!(keep.state_plan(1), &x1[..]);
}

#[test]
fn full_sqp_converges_to_the_fixed_point_of_repeated_rti() {
    // Pendulum from 2.5 rad to upright with inactive bounds: a smooth problem where
    // Gauss-Newton converges.
    let make = |settings: SqpSettings| {
        let mut m = SqpRti::new(
            Pendulum,
            Erk::rk4(0.05, 1).unwrap(),
            30,
            &[],
            settings,
            clarabel,
        )
        .unwrap();
        m.set_reference_all(&[PI, 0.0, 0.0]).unwrap();
        m.set_terminal_reference(&[PI, 0.0]).unwrap();
        m.set_weight_diag_all(&[10.0, 0.1, 0.01]).unwrap();
        m.set_terminal_weight_diag(&[100.0, 10.0]).unwrap();
        m.initialize(&[2.5, 0.0], &[0.0]).unwrap();
        m
    };
    let x0 = [2.5, 0.0];
    let mut full = make(SqpSettings {
        max_iterations: 50,
        step_tolerance: 1e-10,
        ..SqpSettings::full_sqp(50)
    });
    let out = full.step(&x0).unwrap();
    assert_eq!(out.status, SqpStatus::Solved);
    let its = full.stats().sqp_iterations;
    assert!(its > 2 && its < 50, "{its} SQP iterations");
    assert!(full.stats().step_norm <= 1e-10);

    // Solving again from the same x0 starts at the converged plan (full SQP keeps it):
    // one iteration, a step below the tolerance.
    let plan = full.state_trajectory().to_vec();
    assert_eq!(plan.len(), 31 * 2);
    assert_eq!(full.input_trajectory().len(), 30);
    assert_eq!(full.step(&x0).unwrap().status, SqpStatus::Solved);
    assert_eq!(full.stats().sqp_iterations, 1);
    assert!(full.stats().step_norm <= 1e-9, "{}", full.stats().step_norm);

    // The converged plan is continuous (zero defects) and x_0 = x0.
    full.prepare().unwrap();
    assert!(
        full.stats().dynamics_defect < 1e-9,
        "{}",
        full.stats().dynamics_defect
    );
    assert_eq!(full.state_plan(0), &x0[..]);

    // RTI repeated on the same x0 without shifting reaches the same point.
    let mut rti = make(SqpSettings {
        shift: ShiftMode::Keep,
        ..Default::default()
    });
    for _ in 0..its + 5 {
        rti.step(&x0).unwrap();
    }
    for k in 0..30 {
        let (a, b) = (full.input_plan(k)[0], rti.input_plan(k)[0]);
        assert!((a - b).abs() < 1e-7, "u_{k}: {a} vs {b}");
    }

    // A fixed step length (acados's fixed-step globalisation) slows it down.
    let mut damped = make(SqpSettings {
        step_length: 0.5,
        step_tolerance: 1e-10,
        ..SqpSettings::full_sqp(10)
    });
    assert_eq!(damped.step(&x0).unwrap().status, SqpStatus::MaxIterations);
    assert_eq!(damped.stats().sqp_iterations, 10);
}

#[test]
fn gauss_newton_qp_with_full_weight_and_stage_parameters() {
    let mut mpc = SqpRti::new(
        CartPole,
        Erk::rk4(0.05, 1).unwrap(),
        4,
        &[],
        SqpSettings {
            levenberg_marquardt: 0.25,
            ..Default::default()
        },
        clarabel,
    )
    .unwrap();
    // A symmetric positive-definite, non-diagonal W (5 x 5): L L' + I.
    let l: [f64; 25] = std::array::from_fn(|i| ((i * 7 % 11) as f64 - 5.0) / 5.0);
    let mut w = [0.0; 25];
    for i in 0..5 {
        for j in 0..5 {
            w[i * 5 + j] = (0..5).map(|m| l[i * 5 + m] * l[j * 5 + m]).sum::<f64>()
                + if i == j { 1.0 } else { 0.0 };
        }
    }
    for k in 0..4 {
        mpc.set_weight(k, &w).unwrap();
        let mut p = CARTPOLE_PARAMS;
        p[2] = 0.5 + 0.1 * k as f64; // stage-varying pole length
        mpc.set_params(k, &p).unwrap();
        mpc.set_reference(k, &[0.1, 3.0, 0.0, -0.2, 1.0]).unwrap();
    }
    mpc.set_params(4, &CARTPOLE_PARAMS).unwrap();
    let x = [0.3, 0.4, -0.5, 0.6];
    let u = [2.0];
    mpc.initialize(&x, &u).unwrap();
    mpc.prepare().unwrap();
    let qp = mpc.qp();
    let y = [x[0], x[1], x[2], x[3], u[0]];
    let r: Vec<f64> = y
        .iter()
        .zip([0.1, 3.0, 0.0, -0.2, 1.0])
        .map(|(a, b)| a - b)
        .collect();
    for k in 0..4 {
        // J = I (5 x 5) for this residual: Q = W_xx + lm I, S = W_ux, R = W_uu + lm,
        // q = (W r)_x, r = (W r)_u.
        for i in 0..4 {
            for j in 0..4 {
                let expect = w[i * 5 + j] + if i == j { 0.25 } else { 0.0 };
                assert!((qp.q_hess[k][(i, j)] - expect).abs() < 1e-12);
            }
            assert!((qp.s_cross[k][(0, i)] - w[20 + i]).abs() < 1e-12);
            let g: f64 = (0..5).map(|m| w[i * 5 + m] * r[m]).sum();
            assert!((qp.q_grad[k][i] - g).abs() < 1e-12);
        }
        assert!((qp.r_hess[k][(0, 0)] - w[24] - 0.25).abs() < 1e-12);
        // A_k, B_k from the integrator at this stage's parameters.
        let mut p = CARTPOLE_PARAMS;
        p[2] = 0.5 + 0.1 * k as f64;
        let (mut f, mut a, mut b) = ([0.0; 4], [0.0; 16], [0.0; 4]);
        Erk::<CartPole>::rk4(0.05, 1)
            .unwrap()
            .simulate_with_sensitivities(&CartPole, &x, &u, &p, &mut f, &mut a, &mut b);
        for i in 0..4 {
            for j in 0..4 {
                assert_eq!(qp.a[k][(i, j)], a[i * 4 + j]);
            }
            assert_eq!(qp.b[k][(i, 0)], b[i]);
            assert_eq!(qp.b_offset[k][i], f[i] - x[i]);
        }
    }
    // The GN cost at the plan: sum_k 1/2 r' W r + 1/2 |x|^2 (identity W_N, zero ref).
    let rwr: f64 = (0..5)
        .map(|i| (0..5).map(|j| r[i] * w[i * 5 + j] * r[j]).sum::<f64>())
        .sum();
    let terminal: f64 = 0.5 * x.iter().map(|v| v * v).sum::<f64>();
    assert!((mpc.stats().cost - (2.0 * rwr + terminal)).abs() < 1e-10);
}

/// Double integrator `p'' = u` with the residuals of a regulator.
#[derive(Debug, Clone, Copy)]
struct DoubleIntegrator;

impl OcpModel for DoubleIntegrator {
    const NX: usize = 2;
    const NU: usize = 1;
    const NP: usize = 0;
    const NY: usize = 3;
    const NYN: usize = 2;
    const NH: usize = 0;
    const DYNAMICS_JAC_X: Sparsity = Sparsity::new(2, 2, &[(0, 1)]);
    const DYNAMICS_JAC_U: Sparsity = Sparsity::new(2, 1, &[(1, 0)]);
    const STAGE_RESIDUAL_JAC_X: Sparsity = Sparsity::new(3, 2, &[(0, 0), (1, 1)]);
    const STAGE_RESIDUAL_JAC_U: Sparsity = Sparsity::new(3, 1, &[(2, 0)]);
    const TERMINAL_RESIDUAL_JAC_X: Sparsity = Sparsity::new(2, 2, &[(0, 0), (1, 1)]);
    const CONSTRAINTS_JAC_X: Sparsity = Sparsity::new(0, 2, &[]);
    const CONSTRAINTS_JAC_U: Sparsity = Sparsity::new(0, 1, &[]);
    fn dynamics(&self, x: &[f64], u: &[f64], _p: &[f64], f: &mut [f64]) {
        f.copy_from_slice(&[x[1], u[0]]);
    }
    fn dynamics_jacobian(
        &self,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        f: &mut [f64],
        jx: &mut [f64],
        ju: &mut [f64],
    ) {
        self.dynamics(x, u, p, f);
        jx.copy_from_slice(&[0.0, 1.0, 0.0, 0.0]);
        ju.copy_from_slice(&[0.0, 1.0]);
    }
    fn stage_residual(&self, x: &[f64], u: &[f64], _p: &[f64], y: &mut [f64]) {
        y.copy_from_slice(&[x[0], x[1], u[0]]);
    }
    fn stage_residual_jacobian(
        &self,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        y: &mut [f64],
        jx: &mut [f64],
        ju: &mut [f64],
    ) {
        self.stage_residual(x, u, p, y);
        jx.copy_from_slice(&[1.0, 0.0, 0.0, 1.0, 0.0, 0.0]);
        ju.copy_from_slice(&[0.0, 0.0, 1.0]);
    }
    fn terminal_residual(&self, x: &[f64], _p: &[f64], y: &mut [f64]) {
        y.copy_from_slice(x);
    }
    fn terminal_residual_jacobian(&self, x: &[f64], p: &[f64], y: &mut [f64], jx: &mut [f64]) {
        self.terminal_residual(x, p, y);
        jx.copy_from_slice(&[1.0, 0.0, 0.0, 1.0]);
    }
    fn constraints(&self, _x: &[f64], _u: &[f64], _p: &[f64], _h: &mut [f64]) {}
    fn constraints_jacobian(
        &self,
        _x: &[f64],
        _u: &[f64],
        _p: &[f64],
        _h: &mut [f64],
        _jx: &mut [f64],
        _ju: &mut [f64],
    ) {
    }
}

/// A user-supplied discrete map: the exact zero-order-hold discretisation over `dt`,
/// scaled by a "gain" on the input that no integrator of the ODE would produce, so the
/// test can tell which map the solver used.
struct ScaledExactMap {
    dt: f64,
    gain: f64,
}

impl DiscreteDynamics<DoubleIntegrator> for ScaledExactMap {
    fn simulate(
        &mut self,
        _m: &DoubleIntegrator,
        x: &[f64],
        u: &[f64],
        _p: &[f64],
        x_next: &mut [f64],
    ) {
        let (dt, g) = (self.dt, self.gain);
        x_next[0] = x[0] + dt * x[1] + 0.5 * dt * dt * g * u[0];
        x_next[1] = x[1] + dt * g * u[0];
    }
    fn simulate_with_sensitivities(
        &mut self,
        m: &DoubleIntegrator,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        x_next: &mut [f64],
        jac_x: &mut [f64],
        jac_u: &mut [f64],
    ) {
        self.simulate(m, x, u, p, x_next);
        let (dt, g) = (self.dt, self.gain);
        jac_x.copy_from_slice(&[1.0, dt, 0.0, 1.0]);
        jac_u.copy_from_slice(&[0.5 * dt * dt * g, dt * g]);
    }
}

#[test]
fn user_supplied_discrete_map_is_what_the_plan_follows() {
    let dt = 0.1;
    let mut user = SqpRti::new(
        DoubleIntegrator,
        ScaledExactMap { dt, gain: 2.0 },
        15,
        &[],
        SqpSettings::default(),
        riccati,
    )
    .unwrap();
    let mut erk = SqpRti::new(
        DoubleIntegrator,
        Erk::rk4(dt, 1).unwrap(),
        15,
        &[],
        SqpSettings::default(),
        riccati,
    )
    .unwrap();
    let x0 = [1.0, -0.5];
    let uu = user.step(&x0).unwrap().u0[0];
    let ue = erk.step(&x0).unwrap().u0[0];
    // A linear map: one Gauss-Newton step solves the problem, the plan follows the map.
    let mut map = ScaledExactMap { dt, gain: 2.0 };
    let mut next = [0.0; 2];
    for k in 0..15 {
        map.simulate(
            &DoubleIntegrator,
            user.state_plan(k),
            user.input_plan(k),
            &[],
            &mut next,
        );
        for (a, b) in next.iter().zip(user.state_plan(k + 1)) {
            // To the QP tolerance (Riccati IPM: equality residual <= 1e-6).
            assert!((a - b).abs() < 1e-6, "stage {k}: defect {:e}", a - b);
        }
    }
    // With twice the input gain the optimal force is different.
    assert!(
        (uu - ue).abs() > 1e-3,
        "the user map was not used: {uu} vs {ue}"
    );
    // RK4 is exact for the double integrator under zero-order hold: gain 1 agrees.
    let mut exact = SqpRti::new(
        DoubleIntegrator,
        ScaledExactMap { dt, gain: 1.0 },
        15,
        &[],
        SqpSettings::default(),
        riccati,
    )
    .unwrap();
    let ux = exact.step(&x0).unwrap().u0[0];
    assert!((ux - ue).abs() < 1e-6, "{ux} vs {ue}");
}

#[test]
fn horizon_one_converges_to_the_brute_force_minimiser() {
    let settings = SqpSettings {
        shift: ShiftMode::Keep,
        ..Default::default()
    };
    let mut mpc = SqpRti::new(
        Pendulum,
        Erk::rk4(0.1, 1).unwrap(),
        1,
        &[],
        settings,
        clarabel,
    )
    .unwrap();
    mpc.set_input_bounds_all(&[-1.0], &[1.0]).unwrap();
    mpc.set_terminal_weight_diag(&[10.0, 1.0]).unwrap();
    let x0 = [0.5, 0.0];
    let mut u0 = 0.0;
    for _ in 0..8 {
        let out = mpc.step(&x0).unwrap();
        assert_eq!(out.status, SqpStatus::Solved);
        u0 = out.u0[0];
    }
    // J(u) = 1/2 (theta0^2 + omega0^2 + u^2) + 1/2 (10 theta1^2 + omega1^2).
    let mut erk = Erk::<Pendulum>::rk4(0.1, 1).unwrap();
    let mut cost = |u: f64| {
        let mut x1 = [0.0; 2];
        erk.simulate(&Pendulum, &x0, &[u], &[], &mut x1);
        0.5 * (x0[0] * x0[0] + u * u) + 0.5 * (10.0 * x1[0] * x1[0] + x1[1] * x1[1])
    };
    let best = (0..=20000)
        .map(|i| -1.0 + i as f64 * 1e-4)
        .min_by(|a, b| cost(*a).total_cmp(&cost(*b)))
        .unwrap();
    assert!((u0 - best).abs() < 2e-4, "SQP {u0} vs grid {best}");
}

//! Full SQP with the exact Hessian (`Hessian::Exact`) and the merit line search
//! (`Globalization::MeritBacktracking`) on the example models declared with
//! `#[ocp(hessians)]`: the same optimum as Gauss-Newton, reached in a fraction of the
//! iterations; quadratic convergence near it (the convexification keeps the Newton step);
//! a start where pure steps fail and the line search converges; and a model without
//! second derivatives refused.

#[path = "support/full_sqp.rs"]
mod full_sqp;

use full_sqp::{settings, tight_ipm, KKT_TOL};

use std::f64::consts::PI;

use ocp_runtime::qp::{IpmSettings, RiccatiIpm};
use ocp_runtime::{Erk, Error, Globalization, Hessian, SqpRti, SqpSettings, SqpStatus};
use ocp_toolkit::models::problems::{cartpole_swing_up, quadrotor_obstacle};
use ocp_toolkit::models::{cartpole, cartpole_energy, quadrotor};

type Quad = SqpRti<quadrotor::Model, Erk<quadrotor::Model>, RiccatiIpm>;

const QUAD_X0: [f64; 6] = quadrotor_obstacle::X0;

/// The planar quadrotor of `examples/exact_newton.rs` ([`quadrotor_obstacle`]), initialised
/// hovering at the start.
fn quadrotor_solver(settings: SqpSettings) -> Quad {
    let mut sqp = SqpRti::new(
        quadrotor::Model,
        quadrotor_obstacle::integrator().unwrap(),
        quadrotor_obstacle::N,
        &[],
        settings,
        |qp| RiccatiIpm::new(&qp.dims, tight_ipm()),
    )
    .unwrap();
    quadrotor_obstacle::configure(&mut sqp, quadrotor_obstacle::hover_thrust()).unwrap();
    sqp
}

/// `(status, iterations, cost, KKT dual residual)` of one full-SQP solve.
fn solve<M, D, Q>(sqp: &mut SqpRti<M, D, Q>, x0: &[f64]) -> (SqpStatus, usize, f64, f64)
where
    M: ocp_runtime::OcpModel,
    D: ocp_runtime::DiscreteDynamics<M>,
    Q: ocp_runtime::qp::QpSolver,
{
    let status = sqp.feedback(x0).unwrap().status;
    let st = sqp.stats();
    (
        status,
        st.sqp_iterations,
        st.cost,
        st.kkt
            .map_or(f64::NAN, |k| k.dual.max(k.primal).max(k.complementarity)),
    )
}

/// The example's guess along a path past the obstacle on one side.
fn guess_around(sqp: &mut Quad, side: f64) {
    for k in 0..=quadrotor_obstacle::N {
        sqp.set_state_guess(k, &quadrotor_obstacle::path_guess(k, side))
            .unwrap();
    }
}

/// From a path guess on either side of the obstacle the exact Hessian converges in at most
/// 10 iterations, to the optimum Gauss-Newton reaches from the same guess (each side its
/// own local optimum: above the obstacle 629.9, below 663.8).
#[test]
fn from_a_path_guess_the_exact_hessian_converges_in_ten_iterations() {
    let mut optima = Vec::new();
    for side in [-0.6, 0.6] {
        let mut gn = quadrotor_solver(settings(
            Hessian::GaussNewton,
            Globalization::MeritBacktracking,
            400,
        ));
        guess_around(&mut gn, side);
        let (gn_status, gn_it, gn_cost, _) = solve(&mut gn, &QUAD_X0);
        assert_eq!(gn_status, SqpStatus::Solved, "side {side}: GN {gn_it}");
        // The cap above 10: the KKT test that ends a solve follows the last step.
        let mut exact = quadrotor_solver(SqpSettings {
            step_tolerance: 0.0,
            ..SqpSettings::exact_newton(20, KKT_TOL)
        });
        guess_around(&mut exact, side);
        let (status, it, cost, kkt) = solve(&mut exact, &QUAD_X0);
        assert_eq!(
            status,
            SqpStatus::Solved,
            "side {side}: exact {it} iterations"
        );
        assert!(
            it <= 10 && kkt <= KKT_TOL,
            "side {side}: {it} iterations, KKT {kkt:e}"
        );
        assert!(
            (cost - gn_cost).abs() <= 1e-9 * gn_cost,
            "side {side}: optima differ: {cost} vs {gn_cost}"
        );
        optima.push(cost);
    }
    // Two different local optima, the one above the obstacle the better.
    assert!(optima[1] < optima[0] - 10.0, "{optima:?}");
}

#[test]
fn exact_hessian_reaches_the_gauss_newton_optimum_in_a_fraction_of_the_iterations() {
    let mut gn = quadrotor_solver(settings(
        Hessian::GaussNewton,
        Globalization::MeritBacktracking,
        400,
    ));
    let (gn_status, gn_it, gn_cost, gn_kkt) = solve(&mut gn, &QUAD_X0);
    assert_eq!(
        gn_status,
        SqpStatus::Solved,
        "Gauss-Newton: {gn_it} iterations"
    );
    assert!(gn_kkt <= KKT_TOL);

    let mut exact = quadrotor_solver(SqpSettings {
        step_tolerance: 0.0,
        ..SqpSettings::exact_newton(60, KKT_TOL)
    });
    let (status, it, cost, kkt) = solve(&mut exact, &QUAD_X0);
    assert_eq!(status, SqpStatus::Solved, "exact: {it} iterations");
    assert!(kkt <= KKT_TOL, "KKT {kkt:e}");
    assert!(
        (cost - gn_cost).abs() <= 1e-9 * gn_cost,
        "optima differ: {cost} vs {gn_cost}"
    );
    // The same plan.
    for k in 0..=30 {
        for (a, b) in exact.state_plan(k).iter().zip(gn.state_plan(k)) {
            assert!((a - b).abs() <= 1e-6, "stage {k}: {a} vs {b}");
        }
    }
    assert!(
        4 * it <= gn_it,
        "exact Hessian {it} iterations, Gauss-Newton {gn_it}"
    );
}

#[test]
fn near_the_optimum_the_exact_newton_step_converges_quadratically() {
    // Gauss-Newton brings the plan close; then one exact iteration at a time.
    let gn = settings(Hessian::GaussNewton, Globalization::FixedStep, 25);
    let mut sqp = quadrotor_solver(gn);
    sqp.feedback(&QUAD_X0).unwrap();
    let one = SqpSettings {
        hessian: Hessian::Exact,
        ..SqpSettings::full_sqp(1)
    };
    sqp.set_settings(one).unwrap();
    let mut steps = Vec::new();
    for _ in 0..4 {
        sqp.feedback(&QUAD_X0).unwrap();
        steps.push(sqp.stats().step_norm);
    }
    assert!(
        steps[0] > 1e-4,
        "the Gauss-Newton phase went too far: {steps:?}"
    );
    // Quadratic: each step at most a modest multiple of the previous one squared, down to
    // rounding.
    for w in steps.windows(2) {
        assert!(
            w[1] <= 50.0 * w[0] * w[0] + 1e-12,
            "not quadratic: {steps:?}"
        );
    }
    assert!(steps[3] <= 1e-11, "{steps:?}");
}

type Cart = SqpRti<cartpole_energy::Model, Erk<cartpole_energy::Model>, RiccatiIpm>;

/// The swing-up of `examples/exact_newton.rs` ([`cartpole_swing_up`]: general cost
/// 1 + cos theta + ...), with the pole guessed turning from down to `turn` along the horizon.
fn cartpole_solver(settings: SqpSettings, turn: f64) -> Cart {
    let mut sqp = SqpRti::new(
        cartpole_energy::Model,
        cartpole_swing_up::integrator().unwrap(),
        cartpole_swing_up::N,
        &[],
        settings,
        |qp| RiccatiIpm::new(&qp.dims, tight_ipm()),
    )
    .unwrap();
    cartpole_swing_up::configure(&mut sqp, turn).unwrap();
    sqp
}

#[test]
fn the_line_search_converges_where_full_steps_fail() {
    // A guess that turns the pole only to the horizontal: Gauss-Newton's full steps blow
    // up, the exact Hessian's full steps end in another, worse stationary point.
    let x0 = [0.0; 4];
    let mut full = cartpole_solver(
        settings(Hessian::GaussNewton, Globalization::FixedStep, 300),
        0.5 * PI,
    );
    let (full_status, _, full_cost, _) = solve(&mut full, &x0);

    let mut reference = cartpole_solver(
        settings(Hessian::GaussNewton, Globalization::MeritBacktracking, 300),
        PI,
    );
    let (status, _, best, _) = solve(&mut reference, &x0);
    assert_eq!(status, SqpStatus::Solved);
    assert!(
        full_status != SqpStatus::Solved || full_cost > best * 1.5,
        "full steps did not fail: {full_status:?}, cost {full_cost} (optimum {best})"
    );

    for hessian in [Hessian::GaussNewton, Hessian::Exact] {
        let mut ls = cartpole_solver(
            settings(hessian, Globalization::MeritBacktracking, 300),
            0.5 * PI,
        );
        let (status, it, cost, kkt) = solve(&mut ls, &x0);
        assert_eq!(status, SqpStatus::Solved, "{hessian:?}: {it} iterations");
        assert!(kkt <= KKT_TOL, "{hessian:?}: KKT {kkt:e}");
        assert!(
            (cost - best).abs() <= 1e-8 * best,
            "{hessian:?}: cost {cost}, optimum {best}"
        );
        // The pole ends up (theta = pi modulo 2 pi), at rest.
        let xn = ls.state_plan(40);
        let up = (xn[1] - PI).rem_euclid(2.0 * PI);
        assert!(
            up.min(2.0 * PI - up) < 0.05,
            "{hessian:?}: theta_N = {}",
            xn[1]
        );
    }
}

#[test]
fn a_model_without_second_derivatives_refuses_the_exact_hessian() {
    let exact = SqpSettings::exact_newton(10, 1e-8);
    let err = SqpRti::new(
        cartpole::Model,
        Erk::rk4(0.05, 1).unwrap(),
        10,
        &[],
        exact,
        |qp| RiccatiIpm::new(&qp.dims, IpmSettings::default()),
    )
    .err()
    .expect("Hessian::Exact accepted for a model without hessians");
    match err {
        Error::InvalidSetting { name, .. } => assert_eq!(name, "hessian"),
        other => panic!("unexpected error {other:?}"),
    }
    // Switching to it later is refused too, and the solver keeps working.
    let mut sqp = SqpRti::new(
        cartpole::Model,
        Erk::rk4(0.05, 1).unwrap(),
        10,
        &[],
        SqpSettings::default(),
        |qp| RiccatiIpm::new(&qp.dims, IpmSettings::default()),
    )
    .unwrap();
    assert!(sqp.set_settings(exact).is_err());
    assert!(sqp.step(&[0.0, 0.1, 0.0, 0.0]).is_ok());
}

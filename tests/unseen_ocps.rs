//! Full SQP against IPOPT on three OCPs declared only for this check (models in
//! `src/models/vanderpol.rs`, `two_link.rs`, `parking.rs`):
//!
//! - the Van der Pol oscillator (N = 20, RK4 with 4 substeps, least-squares cost, the
//!   input bounded, `x1 >= -0.25` as a path and a terminal constraint, active);
//! - a two-link arm in a vertical plane swinging up from hanging at rest (N = 40, RK4 with
//!   2 substeps, nonlinear mass matrix and gravity, least-squares cost, torque bounds
//!   active over the first half);
//! - a unicycle driving around a Gaussian bump in a general cost to a pose where it
//!   stops, a terminal equality constraint (N = 50, RK4 with 2 substeps, a lateral
//!   acceleration limit `|v omega| <= 0.5` that reads the input and so holds at stage 0).
//!
//! IPOPT's optima of the identically discretised NLPs, from the same initial guesses, are
//! in `tests/fixtures/unseen_ocps_ipopt.json`, written by `tools/unseen_ocps_ipopt.py`
//! (no Python needed here). The fixture also holds each problem's data; the first test
//! checks that they are the ones solved here.

#[path = "support/full_sqp.rs"]
mod full_sqp;

use full_sqp::{settings, tight_ipm, KKT_TOL};

use ocp_runtime::qp::{DasSettings, DualActiveSet, IpmSettings, QpSolver, RiccatiIpm};
use ocp_runtime::{
    DiscreteDynamics, Erk, Globalization, Hessian, OcpModel, SqpRti, SqpSettings, SqpStatus,
};
use ocp_toolkit::models::{parking, two_link, vanderpol};
use serde_json::Value;

const FIXTURE: &str = include_str!("fixtures/unseen_ocps_ipopt.json");

fn fixture() -> Value {
    serde_json::from_str(FIXTURE).expect("fixture is JSON")
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|e| e.as_f64().expect("number"))
        .collect()
}

fn rows(v: &Value) -> Vec<Vec<f64>> {
    v.as_array().expect("array").iter().map(floats).collect()
}

// --- The instances ----------------------------------------------------------------------

/// Van der Pol: `T = 10` in 20 stages, from `(0, 1)`; the cost
/// `sum_k dt (x1^2 + x2^2 + u^2) + x1_N^2 + x2_N^2` is the residuals' `1/2 |y|^2_W` with
/// `W = 2 dt I`, `W_N = 2 I`.
mod vdp {
    pub const N: usize = 20;
    pub const DT: f64 = 0.5;
    pub const SUBSTEPS: usize = 4;
    pub const X0: [f64; 2] = [0.0, 1.0];
    pub const W: [f64; 3] = [2.0 * DT; 3];
    pub const W_N: [f64; 2] = [2.0; 2];
    pub const U_BOUNDS: ([f64; 1], [f64; 1]) = ([-1.0], [1.0]);
    pub const X1_LOWER: f64 = -0.25;
}

/// Two-link arm: links of 1 kg and lengths 1 m and 0.8 m, from hanging at rest to
/// `q = (pi/4, pi/3)`, shoulder torque in [-15, 15], elbow in [-6, 6] N m, `T = 2`.
mod arm {
    use std::f64::consts::PI;
    pub const N: usize = 40;
    pub const DT: f64 = 0.05;
    pub const SUBSTEPS: usize = 2;
    pub const X0: [f64; 4] = [-PI / 2.0, 0.0, 0.0, 0.0];
    pub const W: [f64; 6] = [10.0, 10.0, 0.1, 0.1, 1e-3, 1e-3];
    pub const W_N: [f64; 4] = [100.0, 100.0, 10.0, 10.0];
    pub const U_BOUNDS: ([f64; 2], [f64; 2]) = ([-15.0, -6.0], [15.0, 6.0]);
    pub fn params() -> ocp_toolkit::models::two_link::Params {
        ocp_toolkit::models::two_link::Params {
            m: [1.0, 1.0],
            l: [1.0, 0.8],
            g: 9.81,
            q_ref: [PI / 4.0, PI / 3.0],
        }
    }
}

/// Parking: from rest at the origin to rest at `(4, 0)` heading 0 in `T = 5`, a bump of
/// height 10 (times dt) and width 0.5 m at `(2, 0.1)`, just off the straight line.
mod park {
    pub const N: usize = 50;
    pub const DT: f64 = 0.1;
    pub const SUBSTEPS: usize = 2;
    pub const X0: [f64; 4] = [0.0; 4];
    pub const U_BOUNDS: ([f64; 2], [f64; 2]) = ([-1.0, -1.0], [1.0, 1.0]);
    pub const LATERAL: f64 = 0.5;
    /// The guess: the straight line to the goal at this speed.
    pub const GUESS_SPEED: f64 = 0.8;
    pub fn params() -> ocp_toolkit::models::parking::Params {
        ocp_toolkit::models::parking::Params {
            w_a: 0.1,
            w_omega: 0.1,
            w_bump: 1.0,
            centre: [2.0, 0.1],
            sigma: 0.5,
            goal: [4.0, 0.0],
            goal_theta: 0.0,
        }
    }
}

// --- Solving ----------------------------------------------------------------------------

#[derive(Clone, Copy, Debug, PartialEq)]
enum Qp {
    Ipm,
    IpmDefault,
    Das,
}

/// How one solve ended, and its plan.
#[derive(Debug)]
struct Outcome {
    status: SqpStatus,
    iterations: usize,
    cost: f64,
    kkt: f64,
    x: Vec<f64>,
    u: Vec<f64>,
}

/// A plan: states `0..=N` and inputs `0..N`, one row per stage.
type Plan = (Vec<Vec<f64>>, Vec<Vec<f64>>);

/// Sets up the solver for problem `name` with `settings` and QP backend `qp`, then solves
/// from the problem's initial guess.
fn solve(name: &str, settings: SqpSettings, qp: Qp) -> Outcome {
    solve_from(name, settings, qp, None)
}

/// [`solve`], from the plan `start` instead of the problem's guess when given.
fn solve_from(name: &str, settings: SqpSettings, qp: Qp, start: Option<&Plan>) -> Outcome {
    match qp {
        Qp::Ipm => solve_with(name, settings, start, |d| RiccatiIpm::new(d, tight_ipm())),
        Qp::IpmDefault => solve_with(name, settings, start, |d| {
            RiccatiIpm::new(d, IpmSettings::default())
        }),
        Qp::Das => solve_with(name, settings, start, |d| {
            DualActiveSet::new(d, DasSettings::default())
        }),
    }
}

fn solve_with<Q: QpSolver, E: ocp_runtime::IntoBackendError>(
    name: &str,
    settings: SqpSettings,
    start: Option<&Plan>,
    make: impl Fn(&ocp_runtime::qp::QpDims) -> Result<Q, E> + Copy,
) -> Outcome {
    match name {
        "vanderpol" => {
            let mut sqp = SqpRti::new(
                vanderpol::Model,
                Erk::rk4(vdp::DT, vdp::SUBSTEPS).unwrap(),
                vdp::N,
                &[],
                settings,
                |qp| make(&qp.dims),
            )
            .unwrap();
            sqp.set_weight_diag_all(&vdp::W).unwrap();
            sqp.set_terminal_weight_diag(&vdp::W_N).unwrap();
            sqp.set_input_bounds_all(&vdp::U_BOUNDS.0, &vdp::U_BOUNDS.1)
                .unwrap();
            sqp.set_path_bounds_all(&[vdp::X1_LOWER], &[f64::INFINITY])
                .unwrap();
            sqp.set_terminal_path_bounds(&[vdp::X1_LOWER], &[f64::INFINITY])
                .unwrap();
            sqp.initialize(&vdp::X0, &[0.0]).unwrap();
            run(&mut sqp, &vdp::X0, start)
        }
        "two_link" => {
            let mut sqp = SqpRti::new(
                two_link::Model,
                Erk::rk4(arm::DT, arm::SUBSTEPS).unwrap(),
                arm::N,
                &[],
                settings,
                |qp| make(&qp.dims),
            )
            .unwrap();
            sqp.set_params_all(&arm::params().to_array()).unwrap();
            sqp.set_weight_diag_all(&arm::W).unwrap();
            sqp.set_terminal_weight_diag(&arm::W_N).unwrap();
            sqp.set_input_bounds_all(&arm::U_BOUNDS.0, &arm::U_BOUNDS.1)
                .unwrap();
            sqp.initialize(&arm::X0, &[0.0, 0.0]).unwrap();
            run(&mut sqp, &arm::X0, start)
        }
        "parking" => {
            let mut sqp = SqpRti::new(
                parking::Model,
                Erk::rk4(park::DT, park::SUBSTEPS).unwrap(),
                park::N,
                &[],
                settings,
                |qp| make(&qp.dims),
            )
            .unwrap();
            let p = park::params();
            sqp.set_params_all(&p.to_array()).unwrap();
            sqp.set_input_bounds_all(&park::U_BOUNDS.0, &park::U_BOUNDS.1)
                .unwrap();
            sqp.set_path_bounds_all(&[-park::LATERAL], &[park::LATERAL])
                .unwrap();
            sqp.set_terminal_path_bounds(&[0.0; 4], &[0.0; 4]).unwrap();
            sqp.initialize(&park::X0, &[0.0, 0.0]).unwrap();
            for k in 1..=park::N {
                let a = k as f64 / park::N as f64;
                sqp.set_state_guess(k, &[p.goal[0] * a, 0.0, 0.0, park::GUESS_SPEED])
                    .unwrap();
            }
            run(&mut sqp, &park::X0, start)
        }
        other => panic!("no problem {other}"),
    }
}

/// Solves from the plan set up, or from `start`.
fn run<M: OcpModel, D: DiscreteDynamics<M>, Q: QpSolver>(
    sqp: &mut SqpRti<M, D, Q>,
    x0: &[f64],
    start: Option<&Plan>,
) -> Outcome {
    if let Some((x, u)) = start {
        for (k, xk) in x.iter().enumerate() {
            sqp.set_state_guess(k, xk).unwrap();
        }
        for (k, uk) in u.iter().enumerate() {
            sqp.set_input_guess(k, uk).unwrap();
        }
    }
    let status = sqp.feedback(x0).unwrap().status;
    let st = sqp.stats();
    Outcome {
        status,
        iterations: st.sqp_iterations,
        cost: st.cost,
        kkt: st
            .kkt
            .map_or(f64::NAN, |k| k.dual.max(k.primal).max(k.complementarity)),
        x: sqp.state_trajectory().to_vec(),
        u: sqp.input_trajectory().to_vec(),
    }
}

/// `(relative objective difference, largest state difference, largest input difference)`
/// of a solve to IPOPT's optimum in the fixture.
fn difference(r: &Outcome, ipopt: &Value) -> (f64, f64, f64) {
    let objective = ipopt["objective"].as_f64().unwrap();
    let dx = rows(&ipopt["x"])
        .concat()
        .iter()
        .zip(&r.x)
        .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()));
    let du = rows(&ipopt["u"])
        .concat()
        .iter()
        .zip(&r.u)
        .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()));
    ((r.cost - objective).abs() / objective.abs(), dx, du)
}

const PROBLEMS: [&str; 3] = ["vanderpol", "two_link", "parking"];

#[test]
fn the_fixture_holds_the_problems_solved_here() {
    let fx = fixture();
    let check = |name: &str, n: usize, dt: f64, substeps: usize, x0: &[f64]| {
        let p = &fx[name]["problem"];
        assert_eq!(p["n"].as_u64(), Some(n as u64), "{name}: N");
        assert_eq!(p["dt"].as_f64(), Some(dt), "{name}: dt");
        assert_eq!(
            p["substeps"].as_u64(),
            Some(substeps as u64),
            "{name}: substeps"
        );
        assert_eq!(floats(&p["x0"]), x0, "{name}: x0");
        assert_eq!(rows(&fx[name]["x"]).len(), n + 1, "{name}: states");
        assert_eq!(rows(&fx[name]["u"]).len(), n, "{name}: inputs");
    };
    check("vanderpol", vdp::N, vdp::DT, vdp::SUBSTEPS, &vdp::X0);
    check("two_link", arm::N, arm::DT, arm::SUBSTEPS, &arm::X0);
    check("parking", park::N, park::DT, park::SUBSTEPS, &park::X0);

    let p = &fx["vanderpol"]["problem"];
    assert_eq!(floats(&p["w"]), vdp::W);
    assert_eq!(floats(&p["w_n"]), vdp::W_N);
    assert_eq!(rows(&p["u_bounds"]), [vdp::U_BOUNDS.0, vdp::U_BOUNDS.1]);
    assert_eq!(p["x1_lower"].as_f64(), Some(vdp::X1_LOWER));

    let p = &fx["two_link"]["problem"];
    assert_eq!(floats(&p["params"]), arm::params().to_array());
    assert_eq!(floats(&p["w"]), arm::W);
    assert_eq!(floats(&p["w_n"]), arm::W_N);
    assert_eq!(
        rows(&p["u_bounds"]),
        [arm::U_BOUNDS.0.to_vec(), arm::U_BOUNDS.1.to_vec()]
    );

    let p = &fx["parking"]["problem"];
    assert_eq!(floats(&p["params"]), park::params().to_array());
    assert_eq!(
        rows(&p["u_bounds"]),
        [park::U_BOUNDS.0.to_vec(), park::U_BOUNDS.1.to_vec()]
    );
    assert_eq!(p["lateral"].as_f64(), Some(park::LATERAL));
    assert_eq!(p["guess_speed"].as_f64(), Some(park::GUESS_SPEED));
    for name in PROBLEMS {
        assert_eq!(fx[name]["ipopt_status"], "Solve_Succeeded", "{name}");
    }
}

/// Both solvers stop at KKT residuals of at most 1e-8 (IPOPT at 1e-10, its bounds not
/// relaxed), at the same strict local optimum: the objective is stationary there, so its
/// difference is of the order of the residuals times the multipliers (observed below
/// 1e-10 relative), and the plans differ by the residuals over the curvature (observed
/// below 2e-8 in the states and 2e-7 in the inputs, the parking inputs the least
/// determined: their weights are 0.1 and the bump's curvature is small).
const OBJECTIVE_TOL: f64 = 1e-9;
const STATE_TOL: f64 = 1e-6;
const INPUT_TOL: f64 = 1e-5;

/// Solves `name` with `hessian` and the merit line search on `qp` and checks the
/// result against IPOPT's; returns the SQP iterations.
fn agrees_with_ipopt(name: &str, hessian: Hessian, qp: Qp) -> usize {
    let fx = fixture();
    let ipopt = &fx[name];
    let r = solve(
        name,
        settings(hessian, Globalization::MeritBacktracking, 200),
        qp,
    );
    let (dj, dx, du) = difference(&r, ipopt);
    println!(
        "{name}, {hessian:?} + line search, {qp:?}: {} iterations (IPOPT {}), cost {:.12e} \
         (IPOPT {:.12e}), KKT {:.1e}, relative objective difference {dj:.1e}, \
         states {dx:.1e}, inputs {du:.1e}",
        r.iterations,
        ipopt["ipopt_iterations"],
        r.cost,
        ipopt["objective"].as_f64().unwrap(),
        r.kkt
    );
    assert_eq!(
        r.status,
        SqpStatus::Solved,
        "{name} {hessian:?} {qp:?}: {r:?}"
    );
    assert!(
        r.kkt <= KKT_TOL,
        "{name} {hessian:?} {qp:?}: KKT {:e}",
        r.kkt
    );
    assert!(
        dj <= OBJECTIVE_TOL,
        "{name} {hessian:?} {qp:?}: objective {dj:e}"
    );
    assert!(dx <= STATE_TOL, "{name} {hessian:?} {qp:?}: states {dx:e}");
    assert!(du <= INPUT_TOL, "{name} {hessian:?} {qp:?}: inputs {du:e}");
    r.iterations
}

#[test]
fn vanderpol_reaches_ipopts_optimum() {
    for qp in [Qp::Ipm, Qp::Das] {
        // Observed: 4 (exact) and 5 (Gauss-Newton) iterations; IPOPT 10.
        assert!(agrees_with_ipopt("vanderpol", Hessian::Exact, qp) <= 10);
        assert!(agrees_with_ipopt("vanderpol", Hessian::GaussNewton, qp) <= 15);
    }
}

#[test]
fn two_link_arm_reaches_ipopts_optimum() {
    for qp in [Qp::Ipm, Qp::Das] {
        // Observed: 35 (exact: short steps while the swing-up's Hessian is indefinite)
        // and 16 (Gauss-Newton) iterations; IPOPT 30.
        assert!(agrees_with_ipopt("two_link", Hessian::Exact, qp) <= 60);
        assert!(agrees_with_ipopt("two_link", Hessian::GaussNewton, qp) <= 40);
    }
}

/// The terminal equalities with either QP solver (the interior point solves them in a band,
/// see `the_interior_point_solves_a_qp_with_terminal_equalities`).
#[test]
fn parking_reaches_ipopts_optimum() {
    for qp in [Qp::Ipm, Qp::Das] {
        // Observed: 10 (exact) and 30 (Gauss-Newton) iterations; IPOPT 17.
        assert!(agrees_with_ipopt("parking", Hessian::Exact, qp) <= 20);
        assert!(agrees_with_ipopt("parking", Hessian::GaussNewton, qp) <= 60);
    }
}

/// The interior point at its default settings (tolerances 1e-6): full SQP asks it for its
/// KKT tolerance (`QpSolver::require_accuracy`, a tenth of it), so the KKT test at 1e-8 is
/// met and the optimum is IPOPT's (observed: objectives within 4.4e-10 relative, plans
/// within 5e-8). Without the request every solve ran to its iteration cap with the KKT
/// residuals near 1e-7.
#[test]
fn the_interior_points_default_settings_serve_a_kkt_tolerance() {
    let fx = fixture();
    for name in PROBLEMS {
        let ipopt = &fx[name];
        for hessian in [Hessian::Exact, Hessian::GaussNewton] {
            let r = solve(
                name,
                settings(hessian, Globalization::MeritBacktracking, 200),
                Qp::IpmDefault,
            );
            let (dj, dx, du) = difference(&r, ipopt);
            assert_eq!(r.status, SqpStatus::Solved, "{name} {hessian:?}: {r:?}");
            assert!(r.kkt <= KKT_TOL, "{name} {hessian:?}: KKT {:e}", r.kkt);
            assert!(r.iterations <= 60, "{name} {hessian:?}: {}", r.iterations);
            assert!(
                dj <= 1e-8 && dx <= STATE_TOL && du <= INPUT_TOL,
                "{name} {hessian:?}: {dj:e} {dx:e} {du:e}"
            );
        }
    }
}

/// A step below the step tolerance before the KKT residuals meet theirs is `MinStep`,
/// not `Solved`, with the residuals of the last iterate in the stats.
#[test]
fn a_small_step_short_of_the_kkt_tolerance_is_min_step() {
    let lenient = SqpSettings {
        step_tolerance: 1e-2,
        kkt_tolerance: 1e-15,
        ..settings(Hessian::Exact, Globalization::MeritBacktracking, 50)
    };
    let r = solve("vanderpol", lenient, Qp::Das);
    assert_eq!(r.status, SqpStatus::MinStep, "{r:?}");
    assert!(r.kkt.is_finite() && r.kkt > 1e-15, "{r:?}");
    assert!(r.status.is_success());
    assert!(r.iterations < 50, "{r:?}");
}

/// Started at IPOPT's optimum (the multipliers at zero), the exact-Hessian SQP confirms
/// it: a few iterations, none of which moves the plan further than the tolerances.
#[test]
fn started_at_ipopts_optimum_the_sqp_stays_there() {
    let fx = fixture();
    for name in PROBLEMS {
        let ipopt = &fx[name];
        let start = (rows(&ipopt["x"]), rows(&ipopt["u"]));
        let qp = Qp::Ipm;
        let exact = settings(Hessian::Exact, Globalization::MeritBacktracking, 20);
        let r = solve_from(name, exact, qp, Some(&start));
        let (dj, dx, du) = difference(&r, ipopt);
        println!("{name}: from IPOPT's optimum, {} iterations", r.iterations);
        assert_eq!(r.status, SqpStatus::Solved, "{name}: {r:?}");
        assert!(r.iterations <= 3, "{name}: {} iterations", r.iterations);
        assert!(
            dj <= OBJECTIVE_TOL && dx <= STATE_TOL && du <= INPUT_TOL,
            "{name}: {dj:e} {dx:e} {du:e}"
        );
    }
}

/// The first QP of the parking problem shortened to N = 5 stages of 1 s, without the bump
/// or the lateral limit (so: the unicycle linearised about the straight line at 0.8 m/s,
/// the inputs' costs, their bounds, and the four terminal equalities `lg = ug`): the dual
/// active set solves it, and so does the interior point at tolerances down to 1e-12. Its
/// equality rows are solved in a band of a tenth of the inequality tolerance; kept exact,
/// two barrier terms on one row (an equality has no interior) made the factorisation fail
/// from 1e-11 on (1e-9 on the full N = 50 problem): both slacks go to zero together and the
/// weights `lam / t` grow past what the Riccati recursion's cancellations leave of H_bar_uu.
#[test]
fn the_interior_point_solves_a_qp_with_terminal_equalities() {
    let n = 5;
    let p = parking::Params {
        w_bump: 0.0,
        ..park::params()
    };
    let mut sqp = SqpRti::new(
        parking::Model,
        Erk::rk4(5.0 / n as f64, park::SUBSTEPS).unwrap(),
        n,
        &[],
        SqpSettings::full_sqp(1),
        |qp| DualActiveSet::new(&qp.dims, DasSettings::default()),
    )
    .unwrap();
    sqp.set_params_all(&p.to_array()).unwrap();
    sqp.set_input_bounds_all(&park::U_BOUNDS.0, &park::U_BOUNDS.1)
        .unwrap();
    sqp.set_terminal_path_bounds(&[0.0; 4], &[0.0; 4]).unwrap();
    sqp.initialize(&park::X0, &[0.0, 0.0]).unwrap();
    for k in 1..=n {
        let a = k as f64 / n as f64;
        sqp.set_state_guess(k, &[p.goal[0] * a, 0.0, 0.0, park::GUESS_SPEED])
            .unwrap();
    }
    sqp.prepare().unwrap();
    let mut qp = sqp.qp().clone();
    qp.x0.fill(0.0); // the guess starts at x0

    let mut das = DualActiveSet::new(&qp.dims, DasSettings::default()).unwrap();
    let mut sol = ocp_runtime::qp::QpSolution::new(&qp.dims);
    assert_eq!(
        das.solve(&qp, &mut sol, false).status,
        ocp_runtime::qp::QpStatus::Solved
    );
    let reference = sol.clone();
    for tol in [1e-8, 1e-10, 1e-12] {
        let tight = IpmSettings {
            max_iter: 100,
            ..IpmSettings::with_tolerance(tol)
        };
        let mut ipm = RiccatiIpm::new(&qp.dims, tight).unwrap();
        let mut sol = ocp_runtime::qp::QpSolution::new(&qp.dims);
        let info = ipm.solve(&qp, &mut sol, false);
        assert_eq!(
            info.status,
            ocp_runtime::qp::QpStatus::Solved,
            "{tol:e}: {info:?}"
        );
        assert!(info.iterations <= 10, "{tol:e}: {info:?}");
        // The same solution as the active set's, and the equalities met to the band.
        for k in 0..=n {
            for (a, b) in sol.x[k].iter().zip(reference.x[k].iter()) {
                assert!((a - b).abs() < 1e-6, "{tol:e}: stage {k}: {a} vs {b}");
            }
        }
        let xn = &sol.x[n];
        for (r, (&lg, &ug)) in qp.lg[n].iter().zip(qp.ug[n].iter()).enumerate() {
            let g: f64 = (0..qp.dims.nx).map(|j| qp.c[n][(r, j)] * xn[j]).sum();
            assert!(
                g >= lg - 1.1 * tol - 1e-15 && g <= ug + 1.1 * tol + 1e-15,
                "{tol:e}: row {r}: {g}"
            );
        }
    }
}

/// Every configuration on every problem, against IPOPT, as a table:
/// `cargo test --release -p ocp-toolkit --test unseen_ocps -- --ignored --nocapture`.
/// `IpmDefault` is the interior point at its default tolerances (1e-6), which full SQP
/// lowers to a tenth of its KKT tolerance.
#[test]
#[ignore = "prints a report"]
fn report() {
    let fx = fixture();
    for name in PROBLEMS {
        let ipopt = &fx[name];
        println!(
            "{name}: IPOPT {} iterations, objective {:.12e}",
            ipopt["ipopt_iterations"],
            ipopt["objective"].as_f64().unwrap()
        );
        for (label, hessian, glob) in [
            (
                "GN, full steps",
                Hessian::GaussNewton,
                Globalization::FixedStep,
            ),
            (
                "GN, line search",
                Hessian::GaussNewton,
                Globalization::MeritBacktracking,
            ),
            (
                "exact, full steps",
                Hessian::Exact,
                Globalization::FixedStep,
            ),
            (
                "exact, line search",
                Hessian::Exact,
                Globalization::MeritBacktracking,
            ),
        ] {
            for qp in [Qp::Ipm, Qp::IpmDefault, Qp::Das] {
                let r = solve(name, settings(hessian, glob, 500), qp);
                let (dj, dx, du) = difference(&r, ipopt);
                println!(
                    "  {label:<20} {qp:<10?}: {:>4} it, {:<28} cost {:.12e}, KKT {:.1e}, \
                     rel obj diff {dj:.1e}, max dx {dx:.1e}, max du {du:.1e}",
                    r.iterations,
                    format!("{:?}", r.status),
                    r.cost,
                    r.kkt
                );
            }
        }
    }
}

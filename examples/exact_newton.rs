//! Full SQP with the exact Hessian against Gauss-Newton, and the merit line search
//! against full steps, on two OCPs declared with `#[ocp(hessians)]`:
//!
//! - a planar quadrotor flying past a circular obstacle (N = 30, RK4, thrust bounds, the
//!   obstacle as a path constraint, least-squares cost), from four guesses: at the start
//!   hovering or falling, and a path past the obstacle below or above it (two local optima);
//! - a cart-pole swing-up with a general, nonconvex stage cost `1 + cos theta + ...`
//!   (N = 40, RK4, force bounds).
//!
//! For each it prints the SQP iterations, the objective and the KKT residuals each solver
//! configuration ends with. `cargo run --release --example exact_newton`

use std::f64::consts::PI;

use ocp_runtime::qp::{IpmSettings, QpSolver, RiccatiIpm};
use ocp_runtime::{
    DiscreteDynamics, Globalization, Hessian, OcpModel, SqpRti, SqpSettings, SqpStatus,
};
use ocp_toolkit::models::problems::{cartpole_swing_up, quadrotor_obstacle};
use ocp_toolkit::models::{cartpole_energy, quadrotor};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!("planar quadrotor past an obstacle (N = 30)");
    for (name, settings) in configurations(200) {
        let r = quadrotor_solve(settings, Start::Hover)?;
        println!("  {name:<34} {r}");
    }
    println!("  from a cold start (thrusts zero):");
    for (name, settings) in configurations(200) {
        let r = quadrotor_solve(settings, Start::Cold)?;
        println!("  {name:<34} {r}");
    }
    for (side, what) in [(-0.6, "below"), (0.6, "above")] {
        println!("  guess: a path {what} the obstacle (y = {side} sin(pi t / T), hover thrust):");
        for (name, settings) in configurations(200) {
            let r = quadrotor_solve(settings, Start::Around(side))?;
            println!("  {name:<34} {r}");
        }
    }
    println!("cart-pole swing-up, general cost (N = 40), guess: the pole turning up to pi");
    for (name, settings) in configurations(300) {
        let r = cartpole_solve(settings, PI)?;
        println!("  {name:<34} {r}");
    }
    println!("  guess: the pole turning to pi / 2 only:");
    for (name, settings) in configurations(300) {
        let r = cartpole_solve(settings, 0.5 * PI)?;
        println!("  {name:<34} {r}");
    }
    Ok(())
}

/// The four solver configurations compared.
fn configurations(max_iterations: usize) -> [(&'static str, SqpSettings); 4] {
    let tol = 1e-8;
    let gn = SqpSettings {
        kkt_tolerance: tol,
        step_tolerance: 0.0,
        ..SqpSettings::full_sqp(max_iterations)
    };
    [
        ("Gauss-Newton, full steps", gn),
        (
            "Gauss-Newton, line search",
            SqpSettings {
                globalization: Globalization::MeritBacktracking,
                ..gn
            },
        ),
        (
            "exact Hessian, full steps",
            SqpSettings {
                hessian: Hessian::Exact,
                ..gn
            },
        ),
        (
            "exact Hessian, line search",
            SqpSettings {
                step_tolerance: 0.0,
                ..SqpSettings::exact_newton(max_iterations, tol)
            },
        ),
    ]
}

/// QP solves converged well below the SQP's KKT tolerance, so that the SQP's complementarity
/// residual measures the NLP, not the QP solver's stopping point.
fn tight_ipm() -> IpmSettings {
    IpmSettings {
        max_iter: 100,
        ..IpmSettings::with_tolerance(1e-11)
    }
}

/// One full-SQP solve from `x0` and how it ended.
fn solve<M: OcpModel, D: DiscreteDynamics<M>, Q: QpSolver>(
    sqp: &mut SqpRti<M, D, Q>,
    x0: &[f64],
) -> Result<Outcome, Box<dyn std::error::Error>> {
    let status = sqp.feedback(x0)?.status;
    let stats = sqp.stats();
    Ok(Outcome {
        status,
        iterations: stats.sqp_iterations,
        cost: stats.cost,
        kkt: stats.kkt,
    })
}

/// How one solve ended.
struct Outcome {
    status: SqpStatus,
    iterations: usize,
    cost: f64,
    kkt: Option<ocp_runtime::qp::KktResiduals>,
}

impl std::fmt::Display for Outcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{:>4} iterations, {:<18} cost {:.10e}",
            self.iterations,
            format!("{:?}", self.status),
            self.cost
        )?;
        if let Some(k) = self.kkt {
            write!(
                f,
                ", KKT stat {:.1e} feas {:.1e} comp {:.1e}",
                k.dual, k.primal, k.complementarity
            )?;
        }
        Ok(())
    }
}

/// Initial guesses of the quadrotor problem.
#[derive(Clone, Copy)]
enum Start {
    /// Hovering at the start position with hover thrust.
    Hover,
    /// Every state at the start position, thrusts zero (a falling, not a hovering, guess).
    Cold,
    /// A path past the obstacle on one side, `y = side sin(pi t / T)` from the start to the
    /// target with the velocities that path has, hover thrust: the usual guess for an
    /// obstacle (which side is the user's choice; each leads to its own local optimum).
    Around(f64),
}

fn quadrotor_solve(
    settings: SqpSettings,
    start: Start,
) -> Result<Outcome, Box<dyn std::error::Error>> {
    use quadrotor_obstacle as problem;
    let mut sqp = SqpRti::new(
        quadrotor::Model,
        problem::integrator()?,
        problem::N,
        &[],
        settings,
        |qp| RiccatiIpm::new(&qp.dims, tight_ipm()),
    )?;
    let thrust = match start {
        Start::Hover | Start::Around(_) => problem::hover_thrust(),
        Start::Cold => 0.0,
    };
    problem::configure(&mut sqp, thrust)?;
    if let Start::Around(side) = start {
        for k in 0..=problem::N {
            sqp.set_state_guess(k, &problem::path_guess(k, side))?;
        }
    }
    solve(&mut sqp, &problem::X0)
}

fn cartpole_solve(
    settings: SqpSettings,
    guess_turn: f64,
) -> Result<Outcome, Box<dyn std::error::Error>> {
    use cartpole_swing_up as problem;
    let mut sqp = SqpRti::new(
        cartpole_energy::Model,
        problem::integrator()?,
        problem::N,
        &[],
        settings,
        |qp| RiccatiIpm::new(&qp.dims, tight_ipm()),
    )?;
    problem::configure(&mut sqp, guess_turn)?;
    solve(&mut sqp, &problem::X0)
}

//! Cart-pole swing-up with SQP-RTI: from hanging down to upright under a force limit.
//!
//! The model is the macro-declared `ocp_toolkit::models::cartpole` (theta = 0 hanging
//! down, theta = pi upright). The controller runs RTI (one QP per 50 ms sample, N = 20,
//! RK4 with 2 substeps) with the Riccati interior-point backend, or the dual active set
//! on the condensed QP (its condensing and Cholesky factorisation in the preparation
//! phase); the plant is the same ODE integrated finely. Prints the trajectory, the
//! per-step timing, and fails (exit code 1) unless the pole ends upright and stays there.
//!
//! `cargo run --release --example cartpole_swingup [-- riccati | dual-active-set]`

use std::f64::consts::PI;
use std::process::ExitCode;

use ocp_runtime::qp::{DasSettings, DualActiveSet, IpmSettings, QpSolver, RiccatiIpm};
use ocp_runtime::{Erk, SqpRti, SqpSettings};
use ocp_toolkit::models::cartpole::{self, Input, Params, State};

const DT: f64 = 0.05;
const N: usize = 20;
const F_MAX: f64 = 80.0;
const STEPS: usize = 120;

fn main() -> Result<ExitCode, Box<dyn std::error::Error>> {
    let qp = std::env::args().nth(1).unwrap_or_else(|| "riccati".into());
    match qp.as_str() {
        "riccati" => swing_up(|qp| RiccatiIpm::new(&qp.dims, IpmSettings::default())),
        "dual-active-set" => swing_up(|qp| DualActiveSet::new(&qp.dims, DasSettings::default())),
        other => Err(format!("unknown QP solver `{other}` (riccati, dual-active-set)").into()),
    }
}

/// The swing-up with the QP solver `make` builds.
fn swing_up<Q: QpSolver, E: ocp_runtime::IntoBackendError>(
    make: impl FnOnce(&ocp_runtime::qp::OcpQp) -> Result<Q, E>,
) -> Result<ExitCode, Box<dyn std::error::Error>> {
    let params = Params {
        m_cart: 1.0,
        m_pole: 0.1,
        l: 0.8,
        g: 9.81,
    };

    // The MPC loop a user writes.
    let mut mpc = SqpRti::new(
        cartpole::Model,
        Erk::rk4(DT, 2)?,
        N,
        &[],
        SqpSettings::default(),
        make,
    )?;
    mpc.set_params_all(&params.to_array())?;
    mpc.set_reference_all(&[0.0, PI, 0.0, 0.0, 0.0])?;
    mpc.set_terminal_reference(&[0.0, PI, 0.0, 0.0])?;
    mpc.set_weight_diag_all(&[2e3, 2e3, 2e-2, 2e-2, 2e-2])?;
    mpc.set_terminal_weight_diag(&[2e3, 2e3, 2e-2, 2e-2])?;
    mpc.set_input_bounds_all(&[-F_MAX], &[F_MAX])?;

    let mut x = State {
        p: 0.0,
        theta: 0.0,
        v: 0.0,
        omega: 0.0,
    };
    let mut theta = Vec::with_capacity(STEPS);
    let (mut t_prep, mut t_fb, mut qp_it) = (Vec::new(), Vec::new(), Vec::new());
    let mut t_fb_outside_qp = Vec::new();
    println!("   t [s]    p [m]  theta [rad]   force [N]  status");
    for k in 0..STEPS {
        let out = mpc.step(&x.to_array())?;
        let (force, status) = (out.u0[0], out.status);
        let stats = mpc.stats();
        t_prep.push(stats.time_prepare);
        t_fb.push(stats.time_feedback);
        t_fb_outside_qp.push(stats.time_feedback - stats.time_qp);
        qp_it.push(stats.qp_iterations as f64);
        if k % 5 == 0 {
            println!(
                "{:8.2} {:8.3} {:12.3} {:11.2}  {status:?}",
                k as f64 * DT,
                x.p,
                x.theta,
                force
            );
        }
        x = simulate(&x, &Input { force }, &params, DT);
        theta.push(x.theta);
    }

    println!(
        "prepare: median {:.1} us, max {:.1} us | feedback: median {:.1} us, max {:.1} us | QP iterations: median {:.0}, max {:.0}",
        1e6 * median(&mut t_prep),
        1e6 * max(&t_prep),
        1e6 * median(&mut t_fb),
        1e6 * max(&t_fb),
        median(&mut qp_it),
        max(&qp_it),
    );
    println!(
        "feedback outside the QP solve (embedding, update, stats): median {:.2} us",
        1e6 * median(&mut t_fb_outside_qp)
    );
    // Upright from 4 s on (the swing-up takes about 1 s).
    let worst = theta[80..]
        .iter()
        .map(|t| (t - PI).abs())
        .fold(0.0, f64::max);
    println!("largest |theta - pi| over the last 2 s: {worst:.2e} rad");
    if worst < 0.1 {
        println!("the pole is upright and stays there");
        Ok(ExitCode::SUCCESS)
    } else {
        println!("FAILED: the pole did not stay upright");
        Ok(ExitCode::FAILURE)
    }
}

/// The plant: the model's own `dynamics`, integrated with 20 RK4 substeps.
fn simulate(x: &State, u: &Input, p: &Params, dt: f64) -> State {
    let h = dt / 20.0;
    let mut x = x.to_array();
    let f = |x: &[f64; 4]| cartpole::dynamics(&State::from_array(x), u, p).to_array();
    let axpy = |x: &[f64; 4], a: f64, k: &[f64; 4]| std::array::from_fn(|i| x[i] + a * k[i]);
    for _ in 0..20 {
        let k1 = f(&x);
        let k2 = f(&axpy(&x, h / 2.0, &k1));
        let k3 = f(&axpy(&x, h / 2.0, &k2));
        let k4 = f(&axpy(&x, h, &k3));
        x = std::array::from_fn(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
    }
    State::from_array(&x)
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn max(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::NEG_INFINITY, f64::max)
}

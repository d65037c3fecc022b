//! Pendulum swing-up under torque and power limits with SQP-RTI, the model declared with
//! `#[ocp_derive::ocp]` right here.
//!
//! The torque limit (5 N m) is about half of `m g l`, so the pendulum cannot be lifted
//! straight up: the controller has to pump energy in over several swings, and the power
//! limit `|tau omega| <= 12 W` (a nonlinear path constraint `h`) caps how fast. Fails
//! (exit code 1) unless the pendulum ends upright and both limits held at every sample.
//!
//! `cargo run --release --example pendulum_mpc`

use std::f64::consts::PI;
use std::process::ExitCode;

use ocp_runtime::qp::{IpmSettings, RiccatiIpm};
use ocp_runtime::{Erk, SqpRti, SqpSettings};

/// Damped pendulum, `theta = 0` hanging down.
#[ocp_derive::ocp]
pub mod pendulum {
    /// Angle from hanging down (rad) and angular rate (rad/s).
    pub struct State {
        /// Angle (rad).
        pub theta: f64,
        /// Angular rate (rad/s).
        pub omega: f64,
    }

    /// Torque at the pivot (N m).
    pub struct Input {
        /// Torque (N m).
        pub torque: f64,
    }

    /// Physical constants.
    pub struct Params {
        /// Mass at the tip (kg).
        pub m: f64,
        /// Length (m).
        pub l: f64,
        /// Gravity (m/s^2).
        pub g: f64,
        /// Viscous damping (1/s).
        pub d: f64,
    }

    /// `theta' = omega`, `omega' = -(g / l) sin(theta) - d omega + tau / (m l^2)`.
    pub fn dynamics(x: &State, u: &Input, p: &Params) -> State {
        State {
            theta: x.omega,
            omega: -(p.g / p.l) * x.theta.sin() - p.d * x.omega + u.torque / (p.m * p.l * p.l),
        }
    }

    /// Angle, rate and torque, weighted against their references.
    pub fn stage_residual(x: &State, u: &Input, _p: &Params) -> [f64; 3] {
        [x.theta, x.omega, u.torque]
    }

    /// Angle and rate at the end of the horizon.
    pub fn terminal_residual(x: &State, _p: &Params) -> [f64; 2] {
        [x.theta, x.omega]
    }

    /// Mechanical power delivered by the motor (W).
    pub fn constraints(x: &State, u: &Input, _p: &Params) -> [f64; 1] {
        [u.torque * x.omega]
    }
}

use pendulum::{Input, Params, State};

const DT: f64 = 0.05;
const N: usize = 60;
const TAU_MAX: f64 = 5.0;
const P_MAX: f64 = 12.0;
const STEPS: usize = 200;

fn main() -> Result<ExitCode, Box<dyn std::error::Error>> {
    let params = Params {
        m: 1.0,
        l: 1.0,
        g: 9.81,
        d: 0.1,
    };

    let mut mpc = SqpRti::new(
        pendulum::Model,
        Erk::rk4(DT, 1)?,
        N,
        &[],
        SqpSettings::default(),
        |qp| RiccatiIpm::new(&qp.dims, IpmSettings::default()),
    )?;
    mpc.set_params_all(&params.to_array())?;
    mpc.set_reference_all(&[PI, 0.0, 0.0])?;
    mpc.set_terminal_reference(&[PI, 0.0])?;
    mpc.set_weight_diag_all(&[10.0, 0.1, 0.01])?;
    mpc.set_terminal_weight_diag(&[100.0, 10.0])?;
    mpc.set_input_bounds_all(&[-TAU_MAX], &[TAU_MAX])?;
    mpc.set_path_bounds_all(&[-P_MAX], &[P_MAX])?;

    let mut x = State {
        theta: 0.0,
        omega: 0.0,
    };
    let mut limits_held = true;
    let mut t_step = Vec::with_capacity(STEPS);
    println!("   t [s]  theta [rad]  omega [rad/s]  torque [N m]  power [W]");
    for k in 0..STEPS {
        let out = mpc.step(&x.to_array())?;
        let torque = out.u0[0];
        let stats = mpc.stats();
        t_step.push(stats.time_prepare + stats.time_feedback);
        let power = torque * x.omega;
        limits_held &= torque.abs() <= TAU_MAX + 1e-6 && power.abs() <= P_MAX + 1e-6;
        if k % 10 == 0 {
            println!(
                "{:8.2} {:12.3} {:14.3} {:13.3} {:10.3}",
                k as f64 * DT,
                x.theta,
                x.omega,
                torque,
                power
            );
        }
        x = simulate(&x, &Input { torque }, &params, DT);
    }
    t_step.sort_by(f64::total_cmp);
    println!(
        "step time (prepare + feedback): median {:.1} us, p99 {:.1} us",
        1e6 * t_step[t_step.len() / 2],
        1e6 * t_step[t_step.len() * 99 / 100]
    );
    let upright = (x.theta - PI).abs() < 0.01 && x.omega.abs() < 0.05;
    println!(
        "final theta = {:.4} rad, omega = {:.4} rad/s; limits held: {limits_held}",
        x.theta, x.omega
    );
    Ok(if upright && limits_held {
        ExitCode::SUCCESS
    } else {
        println!("FAILED");
        ExitCode::FAILURE
    })
}

/// The plant: the model's own `dynamics`, integrated with 20 RK4 substeps.
fn simulate(x: &State, u: &Input, p: &Params, dt: f64) -> State {
    let h = dt / 20.0;
    let mut x = x.to_array();
    let f = |x: &[f64; 2]| pendulum::dynamics(&State::from_array(x), u, p).to_array();
    let axpy = |x: &[f64; 2], a: f64, k: &[f64; 2]| std::array::from_fn(|i| x[i] + a * k[i]);
    for _ in 0..20 {
        let k1 = f(&x);
        let k2 = f(&axpy(&x, h / 2.0, &k1));
        let k3 = f(&axpy(&x, h / 2.0, &k2));
        let k4 = f(&axpy(&x, h, &k3));
        x = std::array::from_fn(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
    }
    State::from_array(&x)
}

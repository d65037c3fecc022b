//! The OCP instances that `examples/exact_newton.rs` and `tests/exact_newton.rs` solve: the
//! models' parameters, weights, bounds, discretisation and initial guesses, in one place.

use ocp_runtime::qp::QpSolver;
use ocp_runtime::{DiscreteDynamics, Erk, Error, SqpRti};

use super::{cartpole_energy, quadrotor};

/// The planar quadrotor from (-2, 0) to (2, 0) m past a disc of radius 0.5 m centred just
/// above the straight line, thrusts in [0, 6] N, N = 30 stages of 0.1 s (RK4, 2 substeps).
pub mod quadrotor_obstacle {
    use super::*;

    /// Horizon.
    pub const N: usize = 30;
    /// Stage length (s).
    pub const DT: f64 = 0.1;
    /// The initial state: at rest at (-2, 0).
    pub const X0: [f64; 6] = [-2.0, 0.0, 0.0, 0.0, 0.0, 0.0];

    /// Mass, target and obstacle.
    pub fn params() -> quadrotor::Params {
        quadrotor::Params {
            mass: 0.5,
            target: [2.0, 0.0],
            obstacle: [0.0, 0.05],
            radius: 0.5,
        }
    }

    /// The thrust of each rotor that holds the quadrotor up.
    pub fn hover_thrust() -> f64 {
        params().mass * 9.81 / 2.0
    }

    /// The discretisation: RK4 with 2 substeps per stage.
    pub fn integrator() -> Result<Erk<quadrotor::Model>, Error> {
        Erk::rk4(DT, 2)
    }

    /// Sets parameters, references, weights and bounds, and initialises every stage at
    /// [`X0`] with both thrusts at `thrust`.
    pub fn configure<D, Q>(
        sqp: &mut SqpRti<quadrotor::Model, D, Q>,
        thrust: f64,
    ) -> Result<(), Error>
    where
        D: DiscreteDynamics<quadrotor::Model>,
        Q: QpSolver,
    {
        sqp.set_params_all(&params().to_array())?;
        sqp.set_reference_all(&[0.0; 8])?;
        sqp.set_terminal_reference(&[0.0; 6])?;
        sqp.set_weight_diag_all(&[10.0, 10.0, 1.0, 1.0, 1.0, 1.0, 0.1, 0.1])?;
        sqp.set_terminal_weight_diag(&[100.0; 6])?;
        sqp.set_input_bounds_all(&[0.0, 0.0], &[6.0, 6.0])?;
        sqp.set_path_bounds_all(&[0.0], &[f64::INFINITY])?;
        sqp.initialize(&X0, &[thrust, thrust])
    }

    /// State guess of stage `k` on a path past the obstacle on one side,
    /// `y = side sin(pi t / T)` from the start to the target, with that path's velocities:
    /// the usual guess for an obstacle (each side leads to its own local optimum).
    pub fn path_guess(k: usize, side: f64) -> [f64; 6] {
        let duration = N as f64 * DT;
        let a = k as f64 / N as f64;
        let (s, c) = (std::f64::consts::PI * a).sin_cos();
        let vy = side * std::f64::consts::PI * c / duration;
        [-2.0 + 4.0 * a, side * s, 0.0, 4.0 / duration, vy, 0.0]
    }
}

/// The cart-pole swing-up with the general stage cost of `cartpole_energy`, the force in
/// [-40, 40] N, N = 40 stages of 0.05 s (RK4, 2 substeps), from hanging at rest.
pub mod cartpole_swing_up {
    use super::*;

    /// Horizon.
    pub const N: usize = 40;
    /// Stage length (s).
    pub const DT: f64 = 0.05;
    /// The initial state: hanging down at rest.
    pub const X0: [f64; 4] = [0.0; 4];

    /// Masses, length, gravity and cost weights.
    pub fn params() -> cartpole_energy::Params {
        cartpole_energy::Params {
            m_cart: 1.0,
            m_pole: 0.1,
            l: 0.8,
            g: 9.81,
            w_up: 10.0,
            w_p: 1.0,
            w_v: 0.1,
            w_f: 1e-3,
        }
    }

    /// The discretisation: RK4 with 2 substeps per stage.
    pub fn integrator() -> Result<Erk<cartpole_energy::Model>, Error> {
        Erk::rk4(DT, 2)
    }

    /// Sets parameters and bounds, initialises at [`X0`] with zero force, and guesses the
    /// pole turning linearly from down to `turn` along the horizon.
    pub fn configure<D, Q>(
        sqp: &mut SqpRti<cartpole_energy::Model, D, Q>,
        turn: f64,
    ) -> Result<(), Error>
    where
        D: DiscreteDynamics<cartpole_energy::Model>,
        Q: QpSolver,
    {
        sqp.set_params_all(&params().to_array())?;
        sqp.set_input_bounds_all(&[-40.0], &[40.0])?;
        sqp.initialize(&X0, &[0.0])?;
        for k in 0..=N {
            sqp.set_state_guess(k, &[0.0, turn * k as f64 / N as f64, 0.0, 0.0])?;
        }
        Ok(())
    }
}

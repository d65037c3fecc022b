//! Closed-loop simulation: the plant (full nonlinear arm + object), slip and sliding, the
//! F/T sensor, the actuation modes and the MPC loop.
//!
//! - [`plant`]: RK4 of the configuration-dependent dynamics (2) with joint damping;
//! - [`sliding`]: the object's Coulomb sliding on the tray when the slip check fails;
//! - [`ft`]: the simulated F/T reading (with optional noise);
//! - [`scenario`]: the paper's trajectories placed in the iiwa's workspace;
//! - [`closed_loop`]: the loop, its settings and its log.

pub mod closed_loop;
pub mod ft;
pub mod plant;
pub mod scenario;
pub mod sliding;

pub use closed_loop::{
    run, ActuationMode, Arrival, FtDropout, RunResult, SimError, SimulationSettings,
};
pub use ft::{FtSensor, WrenchNoise};
pub use plant::{PdGains, Plant};
pub use scenario::{
    desired_trajectory, start_configuration, Scenario, ScenarioError, TrajectoryKind,
};
pub use sliding::SlidingObject;

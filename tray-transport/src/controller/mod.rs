//! The model-predictive non-sliding manipulation controller (paper section II.B).
//!
//! - [`system`]: the robot + tray + object bundle (FK, J, J-dot, eq. (2)) at one state;
//! - [`ocp`]: the OCP (6)-(7) declared with `#[ocp_derive::ocp]` (37 states, 7 inputs);
//! - [`ocp_reduced`]: the same task with Lambda eliminated (21 states, Lambda(x) >= 0 as
//!   general constraints, [`Formulation::Reduced`]);
//! - [`params`]: its parameters (the matrices of (2), (8)) from a measured or predicted state;
//! - [`reference`](mod@reference): x* = (tau*, q*, q-dot*, Lambda*) along the trajectory;
//! - [`settings`]: weights, bounds, options, each with its default;
//! - [`mpc`]: [`TrayMpc`], SQP-RTI over all of it.

pub mod mpc;
pub mod ocp;
pub mod ocp_reduced;
pub mod params;
pub mod reference;
pub mod settings;
pub mod system;

pub use mpc::{MpcError, MpcStep, ReducedDynamics, ReducedModel, TrayDynamics, TrayModel, TrayMpc};
pub use params::ParameterBuilder;
pub use reference::StateReference;
pub use settings::{
    rti_das_settings, rti_qp_settings, rti_qp_solver, ContactRates, ControllerSettings,
    Formulation, ParameterMode, SettingsError, TrayQpSolver, Weights,
};
pub use system::{JointMatrix, JointVector, SystemError, SystemState, TraySystem, NQ};

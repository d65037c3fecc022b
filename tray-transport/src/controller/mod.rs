//! The model-predictive non-sliding manipulation controller (paper section II.B), following
//! a path with time scaling.
//!
//! - [`system`]: the robot + tray + object bundle (FK, J, J-dot, eq. (2)) at one state;
//! - [`ocp`]: the OCP (6)-(7) with the path coordinate, declared with `#[ocp_derive::ocp]`
//!   (40 states, 8 inputs);
//! - [`ocp_reduced`]: the same task with Lambda eliminated (24 states, Lambda(x) >= 0 as
//!   general constraints, [`Formulation::Reduced`]);
//! - [`params`]: its parameters (the matrices of (2), (8)) from a measured or predicted state;
//! - [`reference`](mod@reference): the path reference of each stage and the speed cap;
//! - [`safety`]: the safety net (slow down, stop);
//! - [`settings`]: weights, bounds, options, each with its default;
//! - [`mpc`]: [`TrayMpc`], SQP-RTI over all of it.

mod formulation;
pub mod mpc;
pub mod ocp;
pub mod ocp_reduced;
pub mod params;
pub mod reference;
pub mod safety;
pub mod settings;
mod solver;
pub mod system;

pub use mpc::{
    MpcError, MpcStep, ReducedDynamics, ReducedModel, ReducedModelK8, TrayDynamics, TrayModel,
    TrayMpc,
};
pub use params::ParameterBuilder;
pub use reference::PathReference;
pub use safety::{SafetyMonitors, SafetyNet, SafetySettings, SafetyState, SafetyTriggers};
pub use settings::{
    dual_active_set_qp_solver, rti_qp_solver, ConeEdges, ContactForces, ContactRates,
    ControllerSettings, Formulation, ParameterMode, PathMode, SettingsError, TiltSettings,
    TrayOrientation, TrayQpSolver, Weights,
};
pub use system::{JointMatrix, JointVector, SystemError, SystemState, TraySystem, NQ};

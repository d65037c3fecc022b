//! Model-predictive non-sliding manipulation control: a 7-DoF arm carries an object on a
//! tray along a path without letting it slide (Selvaggio, Ruggiero, Siciliano), at any
//! commanded speed.
//!
//! - [`robot`]: URDF loading and the rigid-body algorithms of the arm;
//! - [`object`]: the object, its contacts and friction pyramids, the combined dynamics;
//! - [`trajectory`], [`ik`], [`path`]: the desired paths and their joint-space image;
//! - [`planner`]: the time-optimal path parameterisation (TOPP-RA);
//! - [`controller`]: the MPC, [`controller::TrayMpc`];
//! - [`sim`], [`report`]: the plant simulation and its logs, summaries and figures.
//!
//! How fast can the paper's rectangle be carried with the paper's non-sliding condition?
//!
//! ```
//! use tray_transport::controller::TraySystem;
//! use tray_transport::object::{Cuboid, PaperContactModel};
//! use tray_transport::path::TrayPath;
//! use tray_transport::planner::{plan, ArmLimits, ContactCondition, PlannerSettings};
//! use tray_transport::sim::{Scenario, TrajectoryKind};
//!
//! let system = TraySystem::iiwa14(Cuboid::paper())?;
//! // The start configuration and the rectangle (4.5 s at speed 1) from the object's pose there.
//! let Scenario { q_start: q0, nominal } = Scenario::new(&system, &TrajectoryKind::Rectangle)?;
//! let chain = system.chain();
//! let path = TrayPath::new(&system, &nominal, &q0, 0.008, &chain.damping())?;
//! let limits = ArmLimits {
//!     velocity: chain.velocity_limits(),
//!     torque: chain.effort_limits(),
//!     damping: chain.damping(),
//! };
//! let contacts = PaperContactModel::new(system.cuboid())?;
//! let minimum_norm = ContactCondition::MinimumNorm { margin: 0.0 }.rows(&contacts)?;
//! let profile = plan(&path, &limits, minimum_norm.as_ref(), &PlannerSettings::default())?;
//! assert!((profile.duration() - 3.87).abs() < 0.02, "T_min {}", profile.duration());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![deny(missing_docs)]

pub mod controller;
pub mod ik;
pub mod object;
pub mod path;
pub mod planner;
pub mod report;
pub mod robot;
pub mod sim;
pub mod trajectory;

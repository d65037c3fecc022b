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
//! use tray_transport::sim::{desired_trajectory, start_configuration, TrajectoryKind};
//!
//! let system = TraySystem::iiwa14(Cuboid::paper())?;
//! let kind = TrajectoryKind::Rectangle;
//! let q0 = start_configuration(&system, &kind)?;
//! let start = system.object_pose(&mut system.workspace(), &q0);
//! let nominal = desired_trajectory(&kind, &start, 1.0)?;   // 4.5 s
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

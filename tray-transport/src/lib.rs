//! Model-predictive non-sliding manipulation control: a 7-DoF arm carries an object on a
//! tray along a trajectory without letting it slide (Selvaggio, Ruggiero, Siciliano).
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

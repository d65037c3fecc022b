//! Model-predictive non-sliding manipulation control: a 7-DoF arm carries an object on a
//! tray along a trajectory without letting it slide (Selvaggio, Ruggiero, Siciliano).
#![deny(missing_docs)]

pub mod object;
pub mod report;
pub mod robot;
pub mod trajectory;

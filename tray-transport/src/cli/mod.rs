//! The commands of the `tray-transport` binary.

pub mod args;
pub mod plan;
pub mod replay;
pub mod simulate;

//! Examples and cross-crate tests of the ocp-derive / ocp-runtime / tray-transport toolkit.
//!
//! The package's library holds only the example models in [`models`], so that an example,
//! a test and a benchmark use the same model without copying it.
#![deny(missing_docs)]

pub mod models;

#![doc = include_str!("../README.md")]
//!
//! # This crate
//!
//! The workspace's root package: the README above (its code blocks run as this crate's
//! doctests), the example models in [`models`] shared by `examples/`, `tests/` and
//! `benches/`, and the cross-crate tests.
#![deny(missing_docs)]

pub mod models;

//! The 58-state arm model of the toolkit's examples, declared in a downstream crate built
//! with the default dev profile (full debug info): large generated bodies must not break a
//! user's build.

include!("../../../src/models/arm14.rs");

/// The model's sizes, so that the generated items are used.
pub fn sizes() -> (usize, usize, usize) {
    (arm58::NX, arm58::NU, arm58::NP)
}

//! Example models, shared by `examples/`, `tests/` and `benches/`.
//!
//! Each file holds one `#[ocp_derive::ocp]` module exactly as a user writes it; they are
//! included here so that the module path is `ocp_toolkit::models::<name>`.

include!("cartpole.rs");

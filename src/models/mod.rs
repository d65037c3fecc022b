//! Example models, shared by `examples/`, `tests/` and `benches/`.
//!
//! Each file holds `#[ocp_derive::ocp]` modules exactly as a user writes them; they are
//! included here so that the module path is `ocp_toolkit::models::<name>`.

include!("pendulum.rs");
include!("cartpole.rs");
include!("unicycle.rs");
include!("arm.rs");
include!("arm14.rs");
include!("quadrotor.rs");
include!("vanderpol.rs");
include!("two_link.rs");
include!("parking.rs");
pub mod problems;

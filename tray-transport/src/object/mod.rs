//! The transported object, its contacts with the tray, and the physics of eq. (2)-(8).
//!
//! - [`cuboid`]: the object (size, mass, inertia, friction, pose on the tray; the paper's
//!   60 x 60 x 70 mm, 0.236 kg steel cuboid by default) and the frames {T} and {O}.
//! - [`contacts`]: the n_c = 4 bottom-vertex contacts, inscribed K-edge friction pyramids,
//!   F-hat_c (eq. 4), the grasp matrix G and the minimum-norm map (G F-hat_c)^+.
//! - [`dynamics`]: M_o, C_o, n_o in the body frame {O}, the combined M-tilde, C-tilde,
//!   n-tilde of eq. (2) from the robot's M, C, n and the object frame's Jacobian, and A, B,
//!   C of eq. (8) (as printed and as derived).
//! - [`wrench`]: Lambda from a measured F/T-sensor wrench, as the paper feeds it back.
//! - [`slip`]: the plant check: does the wrench the object needs lie inside the true
//!   circular friction cones, and with which margin (a small SOCP solved with Clarabel).
//!
//! Nothing here allocates after construction except inside Clarabel's solve (the slip
//! check's SOCP is set up once and only its right-hand side is updated per call).
//! Nothing panics on data: bad data is an [`ObjectError`].

pub mod contacts;
pub mod cuboid;
pub mod dynamics;
mod error;
pub mod slip;
pub mod wrench;

pub use contacts::{
    friction_cone_edges, ContactModel, ContactModel8, PaperContactModel, NUM_FORCE_COMPONENTS,
};
pub use cuboid::{Cuboid, NUM_CONTACTS};
pub use dynamics::{
    CombinedDynamics, ContactRateMatrices, ObjectDynamics, ObjectFrameKinematics, RobotDynamics,
};
pub use error::ObjectError;
pub use slip::{ObjectMotion, SlipCheck, SlipReport, SlipStatus};
pub use wrench::{measured_object_wrench, FtMeasurement, TrayInertia, TrayMotion};

/// Standard gravity in the world frame {W} (z up), m/s^2.
pub fn standard_gravity() -> nalgebra::Vector3<f64> {
    nalgebra::Vector3::new(0.0, 0.0, -9.81)
}

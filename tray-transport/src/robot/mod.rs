//! The manipulator: the serial kinematic chain and its rigid-body algorithms (the
//! [`robot_dynamics`] crate, re-exported here), and the shipped model of the paper's robot.
//!
//! This is the robot part of the paper's model (section II.A, equation (1)):
//! `M(q) q-ddot + C(q, q-dot) q-dot + n(q) = tau`, plus the kinematics of the tray frame that
//! carries the object (`J_o`, `J_o-dot`). The shipped model is the KUKA LBR iiwa 14 R820 with a
//! force/torque sensor and a tray, [`IIWA14_TRAY_URDF`], loaded by [`iiwa14_tray`].
//!
//! ```
//! use tray_transport::robot::{iiwa14_tray, IIWA14_TIP_LINK};
//!
//! let chain = iiwa14_tray()?;
//! let mut ws = chain.workspace();
//! let q = nalgebra::SVector::<f64, 7>::zeros();
//! let n = chain.gravity(&mut ws, &q);
//! assert!(chain.frame_id(IIWA14_TIP_LINK).is_ok() && n.iter().all(|v| v.is_finite()));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub use robot_dynamics::*;

/// The shipped URDF of the KUKA LBR iiwa 14 R820 with flange, F/T sensor and tray.
///
/// Embedded at compile time (`include_str!`), so a binary works from any directory. Links
/// `base`, `link_0` ... `link_7`, `flange`, `ft_sensor`, `tray`, `tray_surface`; see the comment at
/// the top of `tray-transport/assets/iiwa14_tray.urdf` for the sources of every number.
pub const IIWA14_TRAY_URDF: &str = include_str!("../../assets/iiwa14_tray.urdf");

/// Name of the base link of the shipped model (the world frame).
pub const IIWA14_BASE_LINK: &str = "base";

/// Name of the tip link of the shipped model: the centre of the tray's top face, z along its normal.
pub const IIWA14_TIP_LINK: &str = "tray_surface";

/// Name of the frame of the force/torque sensor between flange and tray in the shipped model.
pub const IIWA14_FT_SENSOR_FRAME: &str = "ft_sensor";

/// Degrees of freedom of the iiwa 14.
pub const IIWA14_DOF: usize = 7;

/// Load the shipped iiwa 14 + tray model as a 7-DoF chain from `base` to `tray_surface`.
///
/// Allocates the chain's names and frame list (heap, once). Fails only if the embedded file were
/// edited into an invalid one; the crate's tests make sure it is not.
pub fn iiwa14_tray() -> Result<Chain<IIWA14_DOF>, ChainError> {
    Chain::from_urdf_str(IIWA14_TRAY_URDF, IIWA14_BASE_LINK, IIWA14_TIP_LINK)
}

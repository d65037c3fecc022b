//! The manipulator: URDF loading, the serial kinematic chain and its rigid-body algorithms.
//!
//! This is the robot part of the paper's model (section II.A, equation (1)):
//! `M(q) q-ddot + C(q, q-dot) q-dot + n(q) = tau`, plus the kinematics of the tray frame that
//! carries the object (`J_o`, `J_o-dot`).
//!
//! - [`urdf`] reads a URDF with `urdf-rs`, extracts the serial path between a named base and tip
//!   link, merges fixed joints and validates everything ([`ChainError`] says which element is wrong).
//! - [`Chain`] holds the result with the number of degrees of freedom `N` as a const generic, so
//!   every vector and matrix of the algorithms is a fixed-size nalgebra type on the stack.
//! - [`kinematics`] and [`dynamics`] implement forward kinematics, the frame Jacobian and its time
//!   derivative, CRBA, RNEA, the gravity vector and the Christoffel-consistent Coriolis matrix.
//!   They allocate nothing: scratch space lives in a [`Workspace`] created once.
//!
//! Conventions (the same as Pinocchio's, against which the shipped model is tested):
//! spatial motion vectors are `[linear; angular]`, force vectors `[force; moment]`, world-frame
//! quantities are expressed in the base link's frame, SI units throughout (m, rad, kg, N, N m, s).
//!
//! The shipped model is the KUKA LBR iiwa 14 R820 with a force/torque sensor and a tray,
//! [`IIWA14_TRAY_URDF`], loaded by [`iiwa14_tray`].
//!
//! ```
//! use nalgebra::{Isometry3, SVector};
//! use tray_transport::robot::{iiwa14_tray, IIWA14_TIP_LINK};
//!
//! let chain = iiwa14_tray()?;
//! let mut ws = chain.workspace(); // scratch space, created once
//! let tray = chain.frame_id(IIWA14_TIP_LINK)?;
//! // The paper's object: its centre of mass 35 mm above the tray surface.
//! let object_com = Isometry3::translation(0.0, 0.0, 0.035);
//! let q = SVector::<f64, 7>::from_column_slice(&[0.0, 0.5, 0.0, -1.2, 0.0, 1.4, 0.0]);
//! let qd = SVector::<f64, 7>::repeat(0.1);
//!
//! let m = chain.mass_matrix(&mut ws, &q); // M(q)
//! let c = chain.coriolis_matrix(&mut ws, &q, &qd); // C(q, q-dot)
//! let n = chain.gravity(&mut ws, &q); // n(q)
//! let object = chain.frame_kinematics(&mut ws, &q, &qd, tray, &object_com); // J_o, J_o-dot
//! let tau = m * SVector::repeat(0.2) + c * qd + n;
//! assert!((chain.rnea(&mut ws, &q, &qd, &SVector::repeat(0.2)) - tau).amax() < 1e-9);
//! assert!(object.placement.translation.z > 0.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod chain;
pub mod dynamics;
pub mod kinematics;
mod spatial;
pub mod urdf;

pub use chain::{
    Chain, FrameId, FrameParent, Joint, JointKind, JointLimits, NamedFrame, RigidBodyInertia,
    Workspace,
};
pub use dynamics::DynamicsError;
pub use kinematics::FrameKinematics;
pub use urdf::ChainError;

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

//! Serial manipulators from URDF and their rigid-body algorithms, allocation-free.
//!
//! The equation of motion `M(q) q-ddot + C(q, q-dot) q-dot + n(q) = tau` and the kinematics of any
//! frame on the chain (its placement, velocity, Jacobian `J` and `J-dot`).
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
//! ```
//! use nalgebra::{Isometry3, SVector};
//! use robot_dynamics::Chain;
//!
//! // Two revolute joints about y, 0.5 m links, 1 kg at each link's end.
//! let link = |name: &str, z: f64| format!(
//!     r#"<link name="{name}"><inertial><origin xyz="0 0 {z}"/><mass value="1"/>
//!        <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>"#);
//! let joint = |name: &str, parent: &str, child: &str, z: f64| format!(
//!     r#"<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>
//!        <origin xyz="0 0 {z}"/><axis xyz="0 1 0"/>
//!        <limit lower="-3" upper="3" effort="100" velocity="2"/></joint>"#);
//! let urdf = format!(
//!     r#"<robot name="arm"><link name="base"/>{}{}{}{}</robot>"#,
//!     link("l1", 0.5), link("l2", 0.5),
//!     joint("j1", "base", "l1", 0.0), joint("j2", "l1", "l2", 0.5));
//! let chain = Chain::<2>::from_urdf_str(&urdf, "base", "l2")?;
//! let mut ws = chain.workspace(); // scratch space, created once
//! let tip = chain.frame_id("l2")?;
//! let q = SVector::<f64, 2>::new(0.3, -0.6);
//! let qd = SVector::<f64, 2>::new(0.1, 0.2);
//!
//! let m = chain.mass_matrix(&mut ws, &q); // M(q)
//! let c = chain.coriolis_matrix(&mut ws, &q, &qd); // C(q, q-dot)
//! let n = chain.gravity(&mut ws, &q); // n(q)
//! let end = Isometry3::translation(0.0, 0.0, 0.5); // the second link's end
//! let frame = chain.frame_kinematics(&mut ws, &q, &qd, tip, &end); // J, J-dot
//! let tau = m * SVector::repeat(0.2) + c * qd + n;
//! assert!((chain.rnea(&mut ws, &q, &qd, &SVector::repeat(0.2)) - tau).amax() < 1e-9);
//! assert!(frame.placement.translation.z > 0.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![deny(missing_docs)]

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

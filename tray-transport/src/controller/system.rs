//! The robot + tray + object bundle every part of the controller and the plant evaluates.
//!
//! Holds the 7-DoF chain of the shipped iiwa 14 + tray model, the id of the tray surface
//! frame {T}, the object (a [`Cuboid`] placed on the tray) and gravity. Evaluating it gives
//! the object frame's kinematics and the combined dynamics of eq. (2) at one `(q, q-dot)`,
//! allocation-free (scratch in a [`Workspace`] the caller owns).

use nalgebra::{Isometry3, SMatrix, SVector, Vector3};

use crate::object::{CombinedDynamics, Cuboid, ObjectError, ObjectFrameKinematics, RobotDynamics};
use crate::robot::{
    iiwa14_tray, Chain, ChainError, FrameId, FrameKinematics, Workspace, IIWA14_DOF,
    IIWA14_TIP_LINK,
};

/// Number of joints n of the controlled arm.
pub const NQ: usize = IIWA14_DOF;

/// Joint-space vector (n = 7).
pub type JointVector = SVector<f64, NQ>;

/// Joint-space matrix (7 x 7).
pub type JointMatrix = SMatrix<f64, NQ, NQ>;

/// Why the robot/object bundle could not be built or evaluated.
#[derive(Debug, thiserror::Error)]
pub enum SystemError {
    /// The robot model could not be loaded.
    #[error("robot model: {0}")]
    Chain(#[from] ChainError),
    /// The object model rejected its data (e.g. M-tilde not positive definite).
    #[error("object model: {0}")]
    Object(#[from] ObjectError),
}

/// The arm, its tray and the object on it.
///
/// Construction allocates the chain (names, frames) once; every evaluation is on the stack.
#[derive(Debug, Clone)]
pub struct TraySystem {
    chain: Chain<NQ>,
    tray: FrameId,
    cuboid: Cuboid,
    gravity: Vector3<f64>,
}

/// Everything about the object frame {O} and the combined dynamics at one `(q, q-dot)`.
#[derive(Debug, Clone, Copy)]
pub struct SystemState {
    /// Kinematics of {O} in world axes (placement, J, J-dot, velocity, J-dot q-dot).
    pub frame: FrameKinematics<NQ>,
    /// The same in the object module's form (rotation, omega, J, J-dot).
    pub object_frame: ObjectFrameKinematics<NQ>,
    /// M-tilde, C-tilde, n-tilde of eq. (2) and the object's body dynamics.
    pub combined: CombinedDynamics<NQ>,
}

impl TraySystem {
    /// The shipped iiwa 14 + tray model carrying `cuboid`, in standard gravity (z up).
    pub fn iiwa14(cuboid: Cuboid) -> Result<Self, SystemError> {
        let chain = iiwa14_tray()?;
        let tray = chain.frame_id(IIWA14_TIP_LINK)?;
        Ok(Self {
            chain,
            tray,
            cuboid,
            gravity: crate::object::standard_gravity(),
        })
    }

    /// The kinematic/dynamic chain (limits and damping come from its URDF).
    pub fn chain(&self) -> &Chain<NQ> {
        &self.chain
    }

    /// The object on the tray.
    pub fn cuboid(&self) -> &Cuboid {
        &self.cuboid
    }

    /// The same system with another object (e.g. a heavier plant object).
    pub fn with_cuboid(&self, cuboid: Cuboid) -> Self {
        Self {
            cuboid,
            ..self.clone()
        }
    }

    /// Gravity in world (m/s^2).
    pub fn gravity(&self) -> Vector3<f64> {
        self.gravity
    }

    /// Id of the tray surface frame {T}.
    pub fn tray_frame(&self) -> FrameId {
        self.tray
    }

    /// A scratch workspace for the chain's algorithms (stack only).
    pub fn workspace(&self) -> Workspace<NQ> {
        self.chain.workspace()
    }

    /// Pose of the object frame {O} (centre of mass) in world.
    pub fn object_pose(&self, ws: &mut Workspace<NQ>, q: &JointVector) -> Isometry3<f64> {
        self.chain
            .frame_placement(ws, q, self.tray, &self.cuboid.pose_on_tray())
    }

    /// Kinematics of {O}: placement, J, J-dot (world axes).
    pub fn object_kinematics(
        &self,
        ws: &mut Workspace<NQ>,
        q: &JointVector,
        qd: &JointVector,
    ) -> FrameKinematics<NQ> {
        self.chain
            .frame_kinematics(ws, q, qd, self.tray, &self.cuboid.pose_on_tray())
    }

    /// Kinematics of {O} and the combined dynamics of eq. (2) at `(q, q-dot)`.
    ///
    /// Errors only when M-tilde is not positive definite (never for the shipped model).
    pub fn evaluate(
        &self,
        ws: &mut Workspace<NQ>,
        q: &JointVector,
        qd: &JointVector,
    ) -> Result<SystemState, SystemError> {
        let frame = self.object_kinematics(ws, q, qd);
        let robot = RobotDynamics {
            mass_matrix: self.chain.mass_matrix(ws, q),
            coriolis_matrix: self.chain.coriolis_matrix(ws, q, qd),
            gravity_vector: self.chain.gravity(ws, q),
        };
        let object_frame = ObjectFrameKinematics {
            rotation: frame.placement.rotation.to_rotation_matrix().into_inner(),
            angular_velocity: frame.velocity.fixed_rows::<3>(3).into_owned(),
            jacobian: frame.jacobian,
            jacobian_dot: frame.jacobian_time_derivative,
        };
        let combined = CombinedDynamics::new(&robot, &object_frame, &self.cuboid, &self.gravity)?;
        Ok(SystemState {
            frame,
            object_frame,
            combined,
        })
    }
}

//! The serial kinematic chain: joints, merged body inertias, named frames and the workspace.

use nalgebra::{
    Isometry3, Matrix3, Matrix6, SVector, Translation3, Unit, UnitQuaternion, Vector3, Vector6,
};

use super::urdf::ChainError;

/// Kind of a moving joint (fixed joints are merged away at loading).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about the axis, `q` in rad (URDF `revolute` and `continuous`).
    Revolute,
    /// Translation along the axis, `q` in m (URDF `prismatic`).
    Prismatic,
}

/// Limits of one joint as given in the URDF `<limit>` element.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// Lower position limit (rad or m); `-inf` for a continuous joint.
    pub lower: f64,
    /// Upper position limit (rad or m); `+inf` for a continuous joint.
    pub upper: f64,
    /// Velocity limit, magnitude (rad/s or m/s); `+inf` if the URDF gives none.
    pub velocity: f64,
    /// Effort limit, magnitude (N m or N); `+inf` if the URDF gives none.
    pub effort: f64,
}

/// One moving joint of the chain.
#[derive(Debug, Clone)]
pub struct Joint {
    /// URDF joint name.
    pub name: String,
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// Unit axis in the joint frame (which is the child body's frame).
    pub axis: Unit<Vector3<f64>>,
    /// Pose of the joint frame at `q = 0` in the parent body's frame (the base frame for the first
    /// joint); fixed joints between the two bodies are folded in.
    pub placement: Isometry3<f64>,
    /// Position, velocity and effort limits.
    pub limits: JointLimits,
    /// Viscous damping from `<dynamics damping>` (N m s/rad or N s/m); not part of the rigid-body
    /// algorithms, a plant may add `-damping * q-dot`.
    pub damping: f64,
    /// Coulomb friction from `<dynamics friction>` (N m or N); not used by the algorithms.
    pub friction: f64,
}

impl Joint {
    /// Pose of the child body in the parent body's frame at joint position `q`.
    #[inline]
    pub fn transform(&self, q: f64) -> Isometry3<f64> {
        match self.kind {
            JointKind::Revolute => self.placement * UnitQuaternion::from_axis_angle(&self.axis, q),
            JointKind::Prismatic => self.placement * Translation3::from(self.axis.into_inner() * q),
        }
    }
}

/// Mass, centre of mass and rotational inertia of a rigid body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidBodyInertia {
    /// Mass (kg).
    pub mass: f64,
    /// Centre of mass in the body frame (m).
    pub com: Vector3<f64>,
    /// Rotational inertia about the centre of mass, body axes (kg m^2), symmetric.
    pub inertia: Matrix3<f64>,
}

impl RigidBodyInertia {
    /// A massless body.
    pub fn zero() -> Self {
        Self {
            mass: 0.0,
            com: Vector3::zeros(),
            inertia: Matrix3::zeros(),
        }
    }

    /// The combined inertia of `self` and `other`, `other` given in a frame at `placement` in
    /// `self`'s frame (parallel-axis theorem); the result is expressed in `self`'s frame.
    pub fn merged(&self, other: &RigidBodyInertia, placement: &Isometry3<f64>) -> Self {
        let mass = self.mass + other.mass;
        if mass <= 0.0 {
            return *self;
        }
        let r = placement.rotation.to_rotation_matrix();
        let c_other = placement * nalgebra::Point3::from(other.com);
        let com = (self.mass * self.com + other.mass * c_other.coords) / mass;
        // Rotational inertia of a point mass m at offset d: m (|d|^2 I - d d^T).
        let shift = |m: f64, d: Vector3<f64>| {
            m * (Matrix3::identity() * d.norm_squared() - d * d.transpose())
        };
        let inertia = self.inertia
            + shift(self.mass, self.com - com)
            + r.matrix() * other.inertia * r.matrix().transpose()
            + shift(other.mass, c_other.coords - com);
        Self {
            mass,
            com,
            inertia: 0.5 * (inertia + inertia.transpose()),
        }
    }
}

/// What a named frame is attached to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameParent {
    /// The base link (the world frame of the chain).
    Base,
    /// Moving body `k` (0-based), the child of joint `k`.
    Body(usize),
}

/// A named frame fixed on the base or on one body: every link of the URDF kept by the loader.
#[derive(Debug, Clone)]
pub struct NamedFrame {
    /// URDF link name.
    pub name: String,
    /// The body it is fixed to.
    pub parent: FrameParent,
    /// Pose of the frame in the parent body's frame.
    pub placement: Isometry3<f64>,
    /// The frame of the URDF parent link (`None` for the base).
    pub parent_frame: Option<FrameId>,
    /// The link's own `<inertial>`, in the link's frame (already merged into the body as well).
    pub inertia: RigidBodyInertia,
}

/// Index of a named frame of a [`Chain`], obtained with [`Chain::frame_id`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct FrameId(pub(crate) usize);

/// A serial kinematic chain with `N` moving joints and its inertial parameters.
///
/// Body `k` is the rigid body moved by joint `k` (with everything fixed to it merged in); its frame
/// is the URDF frame of joint `k`'s child link. Heap is used only for names and the frame list, at
/// construction; the algorithms in [`super::kinematics`] and [`super::dynamics`] work on
/// fixed-size types and a [`Workspace`].
#[derive(Debug, Clone)]
pub struct Chain<const N: usize> {
    pub(crate) base_name: String,
    pub(crate) tip_name: String,
    pub(crate) joints: [Joint; N],
    pub(crate) bodies: [RigidBodyInertia; N],
    pub(crate) frames: Vec<NamedFrame>,
    pub(crate) gravity: Vector3<f64>,
}

impl<const N: usize> Chain<N> {
    /// Build a chain from its parts (normally done by the URDF loader).
    ///
    /// Joint `k` moves body `k`; `frames` must name bodies `< N` and parent frames inside the list.
    /// Gravity starts at `[0, 0, -9.81]` m/s^2 in the base frame. Unlike the URDF loader this
    /// checks only the indices (masses and inertias are taken as given). Fails with
    /// [`ChainError::UnknownFrame`] naming the first frame with an index out of range.
    pub fn from_parts(
        base_name: String,
        tip_name: String,
        joints: [Joint; N],
        bodies: [RigidBodyInertia; N],
        frames: Vec<NamedFrame>,
    ) -> Result<Self, ChainError> {
        for f in &frames {
            let bad_parent = f.parent_frame.is_some_and(|p| p.0 >= frames.len());
            if bad_parent {
                return Err(ChainError::UnknownFrame {
                    name: f.name.clone(),
                });
            }
            if let FrameParent::Body(k) = f.parent {
                if k >= N {
                    return Err(ChainError::UnknownFrame {
                        name: f.name.clone(),
                    });
                }
            }
        }
        Ok(Self {
            base_name,
            tip_name,
            joints,
            bodies,
            frames,
            gravity: Vector3::new(0.0, 0.0, -9.81),
        })
    }

    /// Name of the base link.
    pub fn base_name(&self) -> &str {
        &self.base_name
    }

    /// Name of the tip link.
    pub fn tip_name(&self) -> &str {
        &self.tip_name
    }

    /// The moving joints, base to tip.
    pub fn joints(&self) -> &[Joint; N] {
        &self.joints
    }

    /// The merged inertia of every body, each in its own body frame.
    pub fn bodies(&self) -> &[RigidBodyInertia; N] {
        &self.bodies
    }

    /// Every named frame (all links kept by the loader, base and tip included).
    pub fn frames(&self) -> &[NamedFrame] {
        &self.frames
    }

    /// Look a named frame up by its URDF link name.
    pub fn frame_id(&self, name: &str) -> Result<FrameId, ChainError> {
        self.frames
            .iter()
            .position(|f| f.name == name)
            .map(FrameId)
            .ok_or_else(|| ChainError::UnknownFrame {
                name: name.to_owned(),
            })
    }

    /// The frame behind an id.
    ///
    /// Ids are valid only for the chain that issued them; an id from another chain with more
    /// frames panics here and in every algorithm taking a [`FrameId`] (a programming error, not a
    /// data error).
    pub fn frame(&self, id: FrameId) -> &NamedFrame {
        &self.frames[id.0]
    }

    /// Inertia of a frame's link and of everything fixed to it beyond it, in that frame.
    ///
    /// The links whose parent-frame chain reaches `frame` without crossing a moving joint: for the
    /// shipped model, `ft_sensor` gives the tray (what the F/T sensor carries), `link_7` gives
    /// everything merged into body 7. Allocates nothing.
    pub fn rigid_subtree_inertia(&self, frame: FrameId) -> RigidBodyInertia {
        let root = &self.frames[frame.0];
        let to_root = root.placement.inverse();
        let mut total = RigidBodyInertia::zero();
        for (i, f) in self.frames.iter().enumerate() {
            if f.parent != root.parent || !self.is_fixed_descendant(FrameId(i), frame) {
                continue;
            }
            total = total.merged(&f.inertia, &(to_root * f.placement));
        }
        total
    }

    /// Whether `frame` is `ancestor` or below it on the same body.
    fn is_fixed_descendant(&self, frame: FrameId, ancestor: FrameId) -> bool {
        let mut current = Some(frame);
        // At most one step per frame, so that a cyclic list from `from_parts` cannot hang.
        for _ in 0..=self.frames.len() {
            let Some(id) = current else { break };
            if id == ancestor {
                return true;
            }
            if self.frames[id.0].parent != self.frames[ancestor.0].parent {
                return false;
            }
            current = self.frames[id.0].parent_frame;
        }
        false
    }

    /// Gravitational acceleration in the base frame (m/s^2); default `[0, 0, -9.81]`.
    pub fn gravity_acceleration(&self) -> Vector3<f64> {
        self.gravity
    }

    /// Set the gravitational acceleration in the base frame (m/s^2).
    pub fn set_gravity_acceleration(&mut self, g: Vector3<f64>) {
        self.gravity = g;
    }

    /// Lower position limits (rad or m).
    pub fn position_lower_limits(&self) -> SVector<f64, N> {
        SVector::from_fn(|i, _| self.joints[i].limits.lower)
    }

    /// Upper position limits (rad or m).
    pub fn position_upper_limits(&self) -> SVector<f64, N> {
        SVector::from_fn(|i, _| self.joints[i].limits.upper)
    }

    /// Velocity limits, magnitudes (rad/s or m/s).
    pub fn velocity_limits(&self) -> SVector<f64, N> {
        SVector::from_fn(|i, _| self.joints[i].limits.velocity)
    }

    /// Effort limits, magnitudes (N m or N).
    pub fn effort_limits(&self) -> SVector<f64, N> {
        SVector::from_fn(|i, _| self.joints[i].limits.effort)
    }

    /// Viscous joint damping coefficients from the URDF (N m s/rad or N s/m).
    pub fn damping(&self) -> SVector<f64, N> {
        SVector::from_fn(|i, _| self.joints[i].damping)
    }

    /// A workspace sized for this chain.
    pub fn workspace(&self) -> Workspace<N> {
        Workspace::new()
    }
}

/// Scratch space of the rigid-body algorithms, allocated once (on the stack or wherever the caller
/// keeps it), reused by every call. All entries are world-frame quantities.
#[derive(Debug, Clone)]
pub struct Workspace<const N: usize> {
    /// World pose of each body.
    pub(crate) pose: [Isometry3<f64>; N],
    /// Joint motion subspace `S_k` in the world frame (spatial, reference point at the origin).
    pub(crate) motion: [Vector6<f64>; N],
    /// Spatial velocity of each body.
    pub(crate) velocity: [Vector6<f64>; N],
    /// `S-dot_k = v_k x S_k`.
    pub(crate) motion_rate: [Vector6<f64>; N],
    /// Spatial acceleration of each body.
    pub(crate) acceleration: [Vector6<f64>; N],
    /// Spatial force of each body, composite after the backward pass.
    pub(crate) force: [Vector6<f64>; N],
    /// Spatial inertia of each body, composite after the backward pass.
    pub(crate) inertia: [Matrix6<f64>; N],
    /// Coriolis factor `B` of each body, composite after the backward pass.
    pub(crate) coriolis: [Matrix6<f64>; N],
    /// `I^c_k S-dot_k + B^c_k S_k`, the columns of the upper triangle of `C`.
    pub(crate) coriolis_column: [Vector6<f64>; N],
    /// `B^c_k^T S_k`, for the rows of the lower triangle of `C`.
    pub(crate) coriolis_row: [Vector6<f64>; N],
}

impl<const N: usize> Workspace<N> {
    /// A zeroed workspace: about 1 kB per joint, held by value, no heap.
    pub fn new() -> Self {
        Self {
            pose: [Isometry3::identity(); N],
            motion: [Vector6::zeros(); N],
            velocity: [Vector6::zeros(); N],
            motion_rate: [Vector6::zeros(); N],
            acceleration: [Vector6::zeros(); N],
            force: [Vector6::zeros(); N],
            inertia: [Matrix6::zeros(); N],
            coriolis: [Matrix6::zeros(); N],
            coriolis_column: [Vector6::zeros(); N],
            coriolis_row: [Vector6::zeros(); N],
        }
    }

    /// World poses of the bodies from the last forward-kinematics pass.
    pub fn body_placements(&self) -> &[Isometry3<f64>; N] {
        &self.pose
    }
}

impl<const N: usize> Default for Workspace<N> {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn merged_inertia_of_two_point_masses() {
        let a = RigidBodyInertia {
            mass: 1.0,
            com: Vector3::zeros(),
            inertia: Matrix3::zeros(),
        };
        let b = a;
        let placement = Isometry3::translation(0.0, 0.0, 2.0);
        let c = a.merged(&b, &placement);
        assert_eq!(c.mass, 2.0);
        assert!((c.com - Vector3::new(0.0, 0.0, 1.0)).norm() < 1e-15);
        // Two unit masses at +-1 m from the COM along z: Ixx = Iyy = 2, Izz = 0.
        let expected = Matrix3::from_diagonal(&Vector3::new(2.0, 2.0, 0.0));
        assert!((c.inertia - expected).norm() < 1e-14);
    }

    #[test]
    fn merged_inertia_rotates_the_child_inertia() {
        let a = RigidBodyInertia::zero();
        let b = RigidBodyInertia {
            mass: 1.0,
            com: Vector3::zeros(),
            inertia: Matrix3::from_diagonal(&Vector3::new(1.0, 2.0, 3.0)),
        };
        let rot = Isometry3::rotation(Vector3::new(0.0, 0.0, std::f64::consts::FRAC_PI_2));
        let c = a.merged(&b, &rot);
        let expected = Matrix3::from_diagonal(&Vector3::new(2.0, 1.0, 3.0));
        assert!((c.inertia - expected).norm() < 1e-14);
    }
}

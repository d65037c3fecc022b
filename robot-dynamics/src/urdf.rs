//! URDF loading and validation: the serial path between a base and a tip link as a [`Chain`].
//!
//! What is read:
//! - the path of joints from the base link down to the tip link (each link has one parent joint in
//!   a URDF tree, so the path is found by walking up from the tip);
//! - `revolute`, `continuous` (a revolute joint without position limits) and `prismatic` joints
//!   become the chain's degrees of freedom; `fixed` joints are merged: the child link's inertia is
//!   added to the moving body it is rigidly attached to (parallel-axis theorem) and the link is kept
//!   as a named frame;
//! - subtrees hanging off a body of the path through fixed joints only (sensors, tools, links beyond
//!   the tip) are merged the same way, since the arm carries them. Subtrees that start with a moving
//!   joint off the path (another branch of the tree) are ignored, as are links fixed to the base
//!   (they do not move). `<mimic>`, `<calibration>` and `<safety_controller>` are ignored.
//!
//! Inertia: urdf-rs reads a missing `<inertial>` as mass 0 with a zero inertia matrix, so that
//! combination is accepted as "massless link". Any other zero or negative mass, or a rotational
//! inertia that is not symmetric positive definite, is an error. A moving joint whose subtree has no
//! mass at all is an error too (its column of the mass matrix would vanish).

use std::collections::{HashMap, HashSet};
use std::path::Path;

use nalgebra::{Isometry3, Matrix3, SymmetricEigen, Translation3, Unit, UnitQuaternion, Vector3};
use thiserror::Error;

use super::chain::{
    Chain, FrameId, FrameParent, Joint, JointKind, JointLimits, NamedFrame, RigidBodyInertia,
};

/// Why a URDF could not be turned into a [`Chain`]; every variant names the offending element.
#[derive(Debug, Error)]
pub enum ChainError {
    /// The file could not be read or is not well-formed URDF.
    #[error("cannot read URDF: {0}")]
    Parse(#[from] urdf_rs::UrdfError),
    /// Two `<link>` elements share a name.
    #[error("link `{link}` is declared twice")]
    DuplicateLink {
        /// The repeated name.
        link: String,
    },
    /// A joint refers to a link that is not declared.
    #[error("joint `{joint}` refers to {role} link `{link}`, which is not declared")]
    MissingLink {
        /// The joint.
        joint: String,
        /// `parent` or `child`.
        role: &'static str,
        /// The undeclared link name.
        link: String,
    },
    /// The requested base or tip link does not exist.
    #[error("{role} link `{link}` is not declared in the URDF")]
    UnknownLink {
        /// `base` or `tip`.
        role: &'static str,
        /// The requested name.
        link: String,
    },
    /// The joints form a closed loop: a link is the child of two joints, or a chain of parents
    /// returns to itself.
    #[error("kinematic loop at link `{link}`: {detail}")]
    KinematicLoop {
        /// A link on the loop.
        link: String,
        /// Which joints close it.
        detail: String,
    },
    /// The tip is not below the base: the path between them goes up to `junction` and down another
    /// branch, so it is not a serial chain from the base.
    #[error(
        "path from base `{base}` to tip `{tip}` branches at link `{junction}`: the tip is not a \
         descendant of the base"
    )]
    BranchingPath {
        /// Base link.
        base: String,
        /// Tip link.
        tip: String,
        /// The common ancestor where the path branches.
        junction: String,
    },
    /// Base and tip are in different trees.
    #[error("no path from base `{base}` to tip `{tip}`: they are not connected")]
    NoPath {
        /// Base link.
        base: String,
        /// Tip link.
        tip: String,
    },
    /// A joint type the chain does not support is on the path.
    #[error("joint `{joint}` has unsupported type `{kind}` (supported: revolute, continuous, prismatic, fixed)")]
    UnsupportedJoint {
        /// The joint.
        joint: String,
        /// Its URDF type.
        kind: String,
    },
    /// A joint axis of zero or non-finite length.
    #[error("joint `{joint}` has an invalid axis {axis:?}")]
    BadAxis {
        /// The joint.
        joint: String,
        /// The axis as written.
        axis: [f64; 3],
    },
    /// Inconsistent or missing joint limits.
    #[error("joint `{joint}` has bad limits: {reason}")]
    BadLimits {
        /// The joint.
        joint: String,
        /// What is wrong.
        reason: String,
    },
    /// Zero (with a non-zero inertia) or negative mass.
    #[error("link `{link}` has non-positive mass {mass} kg")]
    NonPositiveMass {
        /// The link.
        link: String,
        /// The mass as written (kg).
        mass: f64,
    },
    /// Rotational inertia that is not symmetric positive definite.
    #[error("link `{link}` has an inertia matrix that is not positive definite (smallest eigenvalue {min_eigenvalue} kg m^2)")]
    InertiaNotPositiveDefinite {
        /// The link.
        link: String,
        /// Smallest eigenvalue (kg m^2).
        min_eigenvalue: f64,
    },
    /// A moving joint that moves no mass at all.
    #[error("joint `{joint}` moves no mass: every link after it is massless")]
    MasslessSubtree {
        /// The joint.
        joint: String,
    },
    /// A number that is NaN or infinite where a finite one is required.
    #[error("{element} has a non-finite value in `{field}`")]
    NonFinite {
        /// `joint `name`` or `link `name``.
        element: String,
        /// The attribute.
        field: &'static str,
    },
    /// The path has a different number of degrees of freedom than the chain type.
    #[error(
        "path from `{base}` to `{tip}` has {found} moving joints, the chain expects {expected}"
    )]
    DofMismatch {
        /// Base link.
        base: String,
        /// Tip link.
        tip: String,
        /// `N` of `Chain<N>`.
        expected: usize,
        /// Moving joints on the path.
        found: usize,
    },
    /// No frame of that name on the chain.
    #[error("no frame named `{name}` on the chain")]
    UnknownFrame {
        /// The requested name.
        name: String,
    },
}

impl<const N: usize> Chain<N> {
    /// Load the serial chain from link `base` to link `tip` of a URDF given as a string.
    ///
    /// Allocates the names and the frame list. See the [module docs](self) for what is merged,
    /// ignored and rejected. The base link's frame is the world frame of the chain; gravity
    /// defaults to `[0, 0, -9.81]` m/s^2 in it ([`Chain::set_gravity_acceleration`] changes it).
    pub fn from_urdf_str(xml: &str, base: &str, tip: &str) -> Result<Self, ChainError> {
        let robot = urdf_rs::read_from_string(xml)?;
        build(&robot, base, tip)
    }

    /// Load the serial chain from link `base` to link `tip` of a URDF file.
    pub fn from_urdf_file(
        path: impl AsRef<Path>,
        base: &str,
        tip: &str,
    ) -> Result<Self, ChainError> {
        let robot = urdf_rs::read_file(path)?;
        build(&robot, base, tip)
    }
}

fn pose(p: &urdf_rs::Pose, element: &str) -> Result<Isometry3<f64>, ChainError> {
    if p.xyz.iter().chain(p.rpy.iter()).any(|v| !v.is_finite()) {
        return Err(ChainError::NonFinite {
            element: element.to_owned(),
            field: "origin",
        });
    }
    Ok(Isometry3::from_parts(
        Translation3::new(p.xyz[0], p.xyz[1], p.xyz[2]),
        UnitQuaternion::from_euler_angles(p.rpy[0], p.rpy[1], p.rpy[2]),
    ))
}

/// Validate a link's `<inertial>` and return it in the link frame.
fn link_inertia(link: &urdf_rs::Link) -> Result<RigidBodyInertia, ChainError> {
    let element = format!("link `{}`", link.name);
    let i = &link.inertial.inertia;
    let mass = link.inertial.mass.value;
    let values = [mass, i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz];
    if values.iter().any(|v| !v.is_finite()) {
        return Err(ChainError::NonFinite {
            element,
            field: "inertial",
        });
    }
    let inertia = Matrix3::new(
        i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
    );
    if mass == 0.0 && inertia == Matrix3::zeros() {
        return Ok(RigidBodyInertia::zero());
    }
    if mass <= 0.0 {
        return Err(ChainError::NonPositiveMass {
            link: link.name.clone(),
            mass,
        });
    }
    let min_eigenvalue = SymmetricEigen::new(inertia).eigenvalues.min();
    if min_eigenvalue <= 0.0 {
        return Err(ChainError::InertiaNotPositiveDefinite {
            link: link.name.clone(),
            min_eigenvalue,
        });
    }
    // Rotate the inertia of the `<inertial><origin>` frame into the link frame.
    let origin = pose(&link.inertial.origin, &element)?;
    let r = origin.rotation.to_rotation_matrix();
    Ok(RigidBodyInertia {
        mass,
        com: origin.translation.vector,
        inertia: r.matrix() * inertia * r.matrix().transpose(),
    })
}

fn limits(joint: &urdf_rs::Joint, continuous: bool) -> Result<JointLimits, ChainError> {
    let bad = |reason: String| ChainError::BadLimits {
        joint: joint.name.clone(),
        reason,
    };
    let l = &joint.limit;
    let magnitude = |v: f64, what: &str| -> Result<f64, ChainError> {
        if v.is_nan() || v < 0.0 || (v == 0.0 && !continuous) {
            Err(bad(format!("{what} limit must be positive, got {v}")))
        } else if v == 0.0 {
            // A continuous joint without a <limit> element: urdf-rs reads 0, meaning "none".
            Ok(f64::INFINITY)
        } else {
            Ok(v)
        }
    };
    let velocity = magnitude(l.velocity, "velocity")?;
    let effort = magnitude(l.effort, "effort")?;
    if continuous {
        return Ok(JointLimits {
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
            velocity,
            effort,
        });
    }
    if !(l.lower.is_finite() && l.upper.is_finite()) {
        return Err(bad(format!(
            "position limits must be finite, got [{}, {}]",
            l.lower, l.upper
        )));
    }
    if l.lower >= l.upper {
        return Err(bad(format!(
            "lower position limit {} is not below upper {}",
            l.lower, l.upper
        )));
    }
    Ok(JointLimits {
        lower: l.lower,
        upper: l.upper,
        velocity,
        effort,
    })
}

fn joint_kind_name(kind: &urdf_rs::JointType) -> &'static str {
    use urdf_rs::JointType as T;
    match kind {
        T::Revolute => "revolute",
        T::Continuous => "continuous",
        T::Prismatic => "prismatic",
        T::Fixed => "fixed",
        T::Floating => "floating",
        T::Planar => "planar",
        T::Spherical => "spherical",
    }
}

struct Tree<'a> {
    links: HashMap<&'a str, &'a urdf_rs::Link>,
    /// Child link -> index of its parent joint.
    parent_joint: HashMap<&'a str, usize>,
    /// Parent link -> indices of its child joints, in file order.
    child_joints: HashMap<&'a str, Vec<usize>>,
    joints: &'a [urdf_rs::Joint],
}

impl<'a> Tree<'a> {
    fn new(robot: &'a urdf_rs::Robot) -> Result<Self, ChainError> {
        let mut links = HashMap::new();
        for link in &robot.links {
            if links.insert(link.name.as_str(), link).is_some() {
                return Err(ChainError::DuplicateLink {
                    link: link.name.clone(),
                });
            }
        }
        let mut parent_joint: HashMap<&str, usize> = HashMap::new();
        let mut child_joints: HashMap<&str, Vec<usize>> = HashMap::new();
        for (j, joint) in robot.joints.iter().enumerate() {
            for (role, link) in [("parent", &joint.parent.link), ("child", &joint.child.link)] {
                if !links.contains_key(link.as_str()) {
                    return Err(ChainError::MissingLink {
                        joint: joint.name.clone(),
                        role,
                        link: link.clone(),
                    });
                }
            }
            if let Some(&other) = parent_joint.get(joint.child.link.as_str()) {
                return Err(ChainError::KinematicLoop {
                    link: joint.child.link.clone(),
                    detail: format!(
                        "it is the child of both joint `{}` and joint `{}`",
                        robot.joints[other].name, joint.name
                    ),
                });
            }
            parent_joint.insert(joint.child.link.as_str(), j);
            child_joints
                .entry(joint.parent.link.as_str())
                .or_default()
                .push(j);
        }
        Ok(Self {
            links,
            parent_joint,
            child_joints,
            joints: &robot.joints,
        })
    }

    /// Ancestors of `link` (itself first) up to the root, with loop detection.
    fn ancestors(&self, link: &'a str) -> Result<Vec<&'a str>, ChainError> {
        let mut seen = HashSet::new();
        let mut out = vec![link];
        seen.insert(link);
        let mut current = link;
        while let Some(&j) = self.parent_joint.get(current) {
            let parent = self.joints[j].parent.link.as_str();
            if !seen.insert(parent) {
                return Err(ChainError::KinematicLoop {
                    link: parent.to_owned(),
                    detail: format!(
                        "following parent joints from it returns to it through joint `{}`",
                        self.joints[j].name
                    ),
                });
            }
            out.push(parent);
            current = parent;
        }
        Ok(out)
    }
}

/// Accumulates bodies and frames while walking the path.
struct Builder<'a> {
    tree: &'a Tree<'a>,
    bodies: Vec<RigidBodyInertia>,
    frames: Vec<NamedFrame>,
}

impl Builder<'_> {
    fn current(&self) -> FrameParent {
        match self.bodies.len() {
            0 => FrameParent::Base,
            n => FrameParent::Body(n - 1),
        }
    }

    /// Keep `link` (at `placement` in the current body) as a frame and merge its inertia.
    /// Returns the new frame's index.
    fn attach(
        &mut self,
        link: &urdf_rs::Link,
        placement: Isometry3<f64>,
        parent_frame: usize,
    ) -> Result<usize, ChainError> {
        let inertia = link_inertia(link)?;
        if let Some(body) = self.bodies.last_mut() {
            *body = body.merged(&inertia, &placement);
        }
        self.frames.push(NamedFrame {
            name: link.name.clone(),
            parent: self.current(),
            placement,
            parent_frame: Some(FrameId(parent_frame)),
            inertia,
        });
        Ok(self.frames.len() - 1)
    }

    /// Merge the fixed-joint subtrees of `link` that are not on the path.
    fn attach_fixed_subtrees(
        &mut self,
        link: &str,
        frame: usize,
        placement: Isometry3<f64>,
        on_path: &HashSet<&str>,
    ) -> Result<(), ChainError> {
        let Some(children) = self.tree.child_joints.get(link) else {
            return Ok(());
        };
        for &j in children {
            let joint = &self.tree.joints[j];
            let child = joint.child.link.as_str();
            if on_path.contains(child) || joint.joint_type != urdf_rs::JointType::Fixed {
                continue;
            }
            let at = placement * pose(&joint.origin, &format!("joint `{}`", joint.name))?;
            let child_frame = self.attach(self.tree.links[child], at, frame)?;
            self.attach_fixed_subtrees(child, child_frame, at, on_path)?;
        }
        Ok(())
    }
}

fn build<const N: usize>(
    robot: &urdf_rs::Robot,
    base: &str,
    tip: &str,
) -> Result<Chain<N>, ChainError> {
    let tree = Tree::new(robot)?;
    for (role, link) in [("base", base), ("tip", tip)] {
        if !tree.links.contains_key(link) {
            return Err(ChainError::UnknownLink {
                role,
                link: link.to_owned(),
            });
        }
    }
    let up_from_tip = tree.ancestors(tip)?;
    let Some(base_pos) = up_from_tip.iter().position(|&l| l == base) else {
        let up_from_base = tree.ancestors(base)?;
        return Err(
            match up_from_base.iter().find(|l| up_from_tip.contains(l)) {
                Some(junction) => ChainError::BranchingPath {
                    base: base.to_owned(),
                    tip: tip.to_owned(),
                    junction: (*junction).to_owned(),
                },
                None => ChainError::NoPath {
                    base: base.to_owned(),
                    tip: tip.to_owned(),
                },
            },
        );
    };
    // Links base..=tip, base first.
    let path: Vec<&str> = up_from_tip[..=base_pos].iter().rev().copied().collect();
    let on_path: HashSet<&str> = path.iter().copied().collect();

    let mut builder = Builder {
        tree: &tree,
        bodies: Vec::new(),
        frames: Vec::new(),
    };
    let mut joints: Vec<Joint> = Vec::new();
    builder.frames.push(NamedFrame {
        name: base.to_owned(),
        parent: FrameParent::Base,
        placement: Isometry3::identity(),
        parent_frame: None,
        inertia: RigidBodyInertia::zero(),
    });
    let mut previous_frame = 0;
    // Pose of the current link in the current body's frame.
    let mut placement = Isometry3::identity();
    for &link in &path[1..] {
        let joint = &tree.joints[tree.parent_joint[link]];
        let element = format!("joint `{}`", joint.name);
        let origin = pose(&joint.origin, &element)?;
        use urdf_rs::JointType as T;
        let kind = match joint.joint_type {
            T::Fixed => None,
            T::Revolute | T::Continuous => Some(JointKind::Revolute),
            T::Prismatic => Some(JointKind::Prismatic),
            T::Floating | T::Planar | T::Spherical => {
                return Err(ChainError::UnsupportedJoint {
                    joint: joint.name.clone(),
                    kind: joint_kind_name(&joint.joint_type).to_owned(),
                })
            }
        };
        match kind {
            None => placement *= origin,
            Some(kind) => {
                let a = Vector3::new(joint.axis.xyz[0], joint.axis.xyz[1], joint.axis.xyz[2]);
                let axis = Unit::try_new(a, 1e-12)
                    .filter(|_| a.iter().all(|v| v.is_finite()))
                    .ok_or_else(|| ChainError::BadAxis {
                        joint: joint.name.clone(),
                        axis: a.into(),
                    })?;
                let (damping, friction) = joint
                    .dynamics
                    .as_ref()
                    .map_or((0.0, 0.0), |d| (d.damping, d.friction));
                if !(damping.is_finite() && friction.is_finite()) {
                    return Err(ChainError::NonFinite {
                        element,
                        field: "dynamics",
                    });
                }
                joints.push(Joint {
                    name: joint.name.clone(),
                    kind,
                    axis,
                    placement: placement * origin,
                    limits: limits(joint, joint.joint_type == T::Continuous)?,
                    damping,
                    friction,
                });
                builder.bodies.push(RigidBodyInertia::zero());
                placement = Isometry3::identity();
            }
        }
        previous_frame = builder.attach(tree.links[link], placement, previous_frame)?;
        builder.attach_fixed_subtrees(link, previous_frame, placement, &on_path)?;
    }

    // A joint moves the bodies from its own to the tip; all of them massless is an error.
    let mut moved = 0.0;
    for (joint, body) in joints.iter().zip(&builder.bodies).rev() {
        moved += body.mass;
        if moved <= 0.0 {
            return Err(ChainError::MasslessSubtree {
                joint: joint.name.clone(),
            });
        }
    }
    let dof_error = |found| ChainError::DofMismatch {
        base: base.to_owned(),
        tip: tip.to_owned(),
        expected: N,
        found,
    };
    let found = joints.len();
    let joints: [Joint; N] = joints.try_into().map_err(|_| dof_error(found))?;
    let bodies: [RigidBodyInertia; N] = builder.bodies.try_into().map_err(|_| dof_error(found))?;
    Chain::from_parts(
        base.to_owned(),
        tip.to_owned(),
        joints,
        bodies,
        builder.frames,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const ARM: &str = r#"<robot name="t">
      <link name="a"/>
      <link name="b">
        <inertial>
          <origin xyz="0.1 0.2 0.3" rpy="0 0 1.5707963267948966"/>
          <mass value="2"/>
          <inertia ixx="1" ixy="0" ixz="0" iyy="2" iyz="0" izz="3"/>
        </inertial>
      </link>
      <joint name="j" type="continuous">
        <parent link="a"/><child link="b"/>
        <axis xyz="0 0 2"/>
        <limit velocity="3" effort="4"/>
      </joint>
    </robot>"#;

    #[test]
    fn inertial_origin_rotation_is_applied() {
        let chain = Chain::<1>::from_urdf_str(ARM, "a", "b").unwrap();
        let body = chain.bodies()[0];
        assert_eq!(body.mass, 2.0);
        assert!((body.com - Vector3::new(0.1, 0.2, 0.3)).norm() < 1e-15);
        // Rotated by 90 degrees about z: ixx and iyy swap.
        let expected = Matrix3::from_diagonal(&Vector3::new(2.0, 1.0, 3.0));
        assert!((body.inertia - expected).amax() < 1e-15);
    }

    #[test]
    fn continuous_joint_keeps_velocity_and_effort_and_normalises_axis() {
        let chain = Chain::<1>::from_urdf_str(ARM, "a", "b").unwrap();
        let j = &chain.joints()[0];
        assert_eq!(
            j.limits,
            JointLimits {
                lower: f64::NEG_INFINITY,
                upper: f64::INFINITY,
                velocity: 3.0,
                effort: 4.0
            }
        );
        assert_eq!(j.axis.into_inner(), Vector3::z());
    }

    #[test]
    fn error_messages_name_the_element() {
        let bad = ARM.replace(r#"<mass value="2"/>"#, r#"<mass value="-1"/>"#);
        let e = Chain::<1>::from_urdf_str(&bad, "a", "b").unwrap_err();
        assert_eq!(e.to_string(), "link `b` has non-positive mass -1 kg");
        let bad = ARM.replace("continuous", "spherical");
        let e = Chain::<1>::from_urdf_str(&bad, "a", "b").unwrap_err();
        assert_eq!(
            e.to_string(),
            "joint `j` has unsupported type `spherical` (supported: revolute, continuous, prismatic, fixed)"
        );
    }
}

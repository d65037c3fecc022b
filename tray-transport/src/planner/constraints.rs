//! The planner's constraints at one grid point as half-planes in (u, x) = (s-ddot, s-dot^2).
//!
//! Joint velocity |q'_j| s-dot <= v_j is first order: x <= (v_j / q'_j)^2. Joint torque and
//! the contact condition are second order, linear in (u, x) through the path dynamics
//! ([`crate::path::PathDynamics`]): tau = a u + b x + c (+ d s-dot) and F_o = A u + B x + C.
//! The viscous damping d s-dot = D q' s-dot is not of that form; since |q'_j s-dot| <= v_j
//! it is bounded by D_j v_j, which is taken off the torque limit (the iiwa's damping is
//! a few N m s/rad against limits of 40-320 N m).

use nalgebra::Vector6;

use super::polygon::HalfPlane;
use crate::controller::system::{JointVector, NQ};
use crate::path::{JointPathSample, PathDynamicsSample};

/// A family of constraints, for reporting which one binds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ConstraintFamily {
    /// A joint velocity limit.
    Velocity,
    /// A joint torque limit.
    Torque,
    /// The contact condition (non-sliding).
    Contact,
    /// The planner's cap on the path speed.
    PathSpeed,
}

/// One constraint row with its family and index (joint or contact row).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConstraintRow {
    /// The half-plane.
    pub plane: HalfPlane,
    /// Its family.
    pub family: ConstraintFamily,
    /// Joint (velocity, torque) or contact row index.
    pub index: usize,
}

/// The contact condition as rows on the object wrench: w_r . F_o >= bound_r.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactRows {
    /// Row vectors w_r (in {O}).
    pub rows: Vec<Vector6<f64>>,
    /// Lower bounds (N or wrench units).
    pub bounds: Vec<f64>,
}

/// The arm's limits the planner uses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmLimits {
    /// Joint velocity limits v_j (rad/s).
    pub velocity: JointVector,
    /// Joint torque limits tau_max_j (N m), symmetric.
    pub torque: JointVector,
    /// Joint viscous damping D_j (N m s/rad), taken off the torque limits as D_j v_j.
    pub damping: JointVector,
}

/// The rows at one grid point.
pub(super) fn rows_at(
    joint: &JointPathSample,
    dynamics: &PathDynamicsSample,
    limits: &ArmLimits,
    contact: Option<&ContactRows>,
    max_path_speed: f64,
    out: &mut Vec<ConstraintRow>,
) {
    out.clear();
    for j in 0..NQ {
        let dq = joint.dq[j];
        if dq.abs() > 1e-12 {
            out.push(ConstraintRow {
                plane: HalfPlane::new(0.0, dq * dq, limits.velocity[j] * limits.velocity[j]),
                family: ConstraintFamily::Velocity,
                index: j,
            });
        }
        let (a, b, c) = (
            dynamics.torque_a[j],
            dynamics.torque_b[j],
            dynamics.torque_c[j],
        );
        let room = limits.torque[j] - limits.damping[j].abs() * limits.velocity[j];
        for sign in [1.0, -1.0] {
            out.push(ConstraintRow {
                plane: HalfPlane::new(sign * a, sign * b, room - sign * c),
                family: ConstraintFamily::Torque,
                index: j,
            });
        }
    }
    if let Some(contact) = contact {
        for (r, (w, bound)) in contact.rows.iter().zip(&contact.bounds).enumerate() {
            let (wa, wb, wc) = (
                w.dot(&dynamics.wrench_a),
                w.dot(&dynamics.wrench_b),
                w.dot(&dynamics.wrench_c),
            );
            out.push(ConstraintRow {
                plane: HalfPlane::new(-wa, -wb, wc - bound),
                family: ConstraintFamily::Contact,
                index: r,
            });
        }
    }
    out.push(ConstraintRow {
        plane: HalfPlane::new(0.0, 1.0, max_path_speed * max_path_speed),
        family: ConstraintFamily::PathSpeed,
        index: 0,
    });
}

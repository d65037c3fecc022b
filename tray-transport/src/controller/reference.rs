//! The reference extended state x* = (tau*, q*, q-dot*, Lambda*) along the whole trajectory.
//!
//! From the precomputed IK ([`crate::ik::JointReference`]) on the controller's grid:
//! tau* = M-tilde q-ddot* + C-tilde q-dot* + n-tilde (+ D q-dot* when the controller
//! compensates the joint damping), the combined inverse dynamics of eq. (1) at the reference
//! `(q*, q-dot*)`, and Lambda* = (G F-hat)^+ F_o* with F_o* the object wrench of the
//! reference motion. Computed once before the loop; stage k of the step at grid index i reads
//! row i + k (the last row, the end pose at rest, beyond the end).

use super::ocp::{LAMBDA, NX, Q, QD, TAU};
use super::params::ParameterBuilder;
use super::system::{SystemError, TraySystem, NQ};
use crate::ik::JointReference;

/// x* on the controller's time grid. Allocated once (one `[f64; 37]` per grid point).
#[derive(Debug, Clone)]
pub struct StateReference {
    dt: f64,
    x: Vec<[f64; NX]>,
}

impl StateReference {
    /// x* for every point of `joints` (see the module docs).
    pub fn new(
        system: &TraySystem,
        joints: &JointReference,
        params: &ParameterBuilder,
    ) -> Result<Self, SystemError> {
        let mut ws = system.workspace();
        let mut x = Vec::with_capacity(joints.len());
        for i in 0..joints.len() {
            let (q, qd, qdd) = joints.at(i);
            let st = system.evaluate(&mut ws, &q, &qd)?;
            let tau = st.combined.joint_torque(&qdd, &qd) + params.damping().component_mul(&qd);
            let lambda = params
                .contacts()
                .lambda_from_wrench(&st.combined.object_wrench(&qdd, &qd));
            let mut row = [0.0; NX];
            for j in 0..NQ {
                row[TAU + j] = tau[j];
                row[Q + j] = q[j];
                row[QD + j] = qd[j];
            }
            for (j, l) in lambda.iter().enumerate() {
                row[LAMBDA + j] = *l;
            }
            x.push(row);
        }
        Ok(Self { dt: joints.dt(), x })
    }

    /// Grid step (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Number of grid points.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// Whether there are no grid points (never for a constructed reference).
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// x* at grid index `i`, clamped to the last point.
    pub fn at(&self, i: usize) -> &[f64; NX] {
        &self.x[i.min(self.x.len() - 1)]
    }
}

//! Joint-space dynamics `M(q) q-ddot + C(q, q-dot) q-dot + n(q) = tau` (paper, equation (1)).
//!
//! All algorithms run in the world frame with spatial vectors about the world origin (as
//! Pinocchio's `computeCoriolisMatrix` does), so composite quantities are plain sums.
//! Joint damping and friction from the URDF are *not* included: `tau` is the torque acting on the
//! rigid bodies; a plant model may add `-damping * q-dot` ([`Chain::damping`]).

use nalgebra::{SMatrix, SVector, Vector6};
use thiserror::Error;

use super::chain::{Chain, Workspace};
use super::spatial::{coriolis_factor, force_cross, spatial_inertia_world, stack};

/// Failure of a dynamics computation on numerically bad data.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum DynamicsError {
    /// The Cholesky factorisation of `M(q)` failed (NaN input or a degenerate model).
    #[error("mass matrix is not positive definite at this configuration (non-finite input or degenerate inertias)")]
    MassMatrixNotPositiveDefinite,
}

impl<const N: usize> Chain<N> {
    /// World-frame spatial inertia of every body; needs the kinematics pass.
    fn inertia_pass(&self, ws: &mut Workspace<N>) {
        for k in 0..N {
            let b = &self.bodies[k];
            ws.inertia[k] = spatial_inertia_world(&ws.pose[k], b.mass, &b.com, &b.inertia);
        }
    }

    /// Turn per-body inertias into composite ones, `I^c_k = sum_{i >= k} I_i` (serial chain).
    fn composite_inertia_pass(ws: &mut Workspace<N>) {
        for k in (1..N).rev() {
            let child = ws.inertia[k];
            ws.inertia[k - 1] += child;
        }
    }

    /// Joint-space mass matrix `M(q)` (N x N, symmetric positive definite) by the composite
    /// rigid-body algorithm: `M_ab = S_a^T I^c_max(a,b) S_b`.
    pub fn mass_matrix(&self, ws: &mut Workspace<N>, q: &SVector<f64, N>) -> SMatrix<f64, N, N> {
        self.kinematics_pass(ws, q);
        self.inertia_pass(ws);
        Self::composite_inertia_pass(ws);
        let mut m = SMatrix::<f64, N, N>::zeros();
        for b in 0..N {
            let f = ws.inertia[b] * ws.motion[b];
            for a in 0..=b {
                let value = ws.motion[a].dot(&f);
                m[(a, b)] = value;
                m[(b, a)] = value;
            }
        }
        m
    }

    /// Inverse dynamics `tau = M q-ddot + C q-dot + n` by the recursive Newton-Euler algorithm.
    ///
    /// Units: `q` rad or m, `q-dot` per s, `q-ddot` per s^2, `tau` N m or N. Gravity is
    /// [`Chain::gravity_acceleration`].
    pub fn rnea(
        &self,
        ws: &mut Workspace<N>,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
        qdd: &SVector<f64, N>,
    ) -> SVector<f64, N> {
        self.kinematics_pass(ws, q);
        self.velocity_pass(ws, qd);
        self.inertia_pass(ws);
        // The base accelerates upwards at -g instead of applying gravity to every body.
        let mut a = stack(&(-self.gravity), &nalgebra::Vector3::zeros());
        for k in 0..N {
            a += ws.motion[k] * qdd[k] + ws.motion_rate[k] * qd[k];
            ws.acceleration[k] = a;
            let (i, v) = (&ws.inertia[k], &ws.velocity[k]);
            ws.force[k] = i * a + force_cross(v, &(i * v));
        }
        let mut tau = SVector::<f64, N>::zeros();
        let mut f = Vector6::zeros();
        for k in (0..N).rev() {
            f += ws.force[k];
            tau[k] = ws.motion[k].dot(&f);
        }
        tau
    }

    /// Bias forces `h(q, q-dot) = C(q, q-dot) q-dot + n(q)` (N m or N): RNEA at `q-ddot = 0`.
    pub fn bias_forces(
        &self,
        ws: &mut Workspace<N>,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
    ) -> SVector<f64, N> {
        self.rnea(ws, q, qd, &SVector::zeros())
    }

    /// Generalized gravity `n(q)` (N m or N): RNEA at `q-dot = q-ddot = 0`.
    pub fn gravity(&self, ws: &mut Workspace<N>, q: &SVector<f64, N>) -> SVector<f64, N> {
        self.rnea(ws, q, &SVector::zeros(), &SVector::zeros())
    }

    /// Coriolis and centrifugal matrix `C(q, q-dot)` (N x N), the Christoffel-consistent choice.
    ///
    /// `C = sum_i J_i^T (I_i J-dot_i + B_i J_i)` with world-frame body Jacobians `J_i`, spatial
    /// inertias `I_i` and `B_i = 1/2 (v_i x* I_i - I_i v_i x + (I_i v_i) x-bar*)` (Echeandia and
    /// Wensing 2021). For a serial chain `C_ab = S_a^T (I^c_m S-dot_b + B^c_m S_b)`,
    /// `m = max(a, b)`, with composite `I^c`, `B^c`. This is the matrix of the Christoffel symbols
    /// of the first kind, so `M-dot - 2 C` is skew-symmetric, and it equals Pinocchio's
    /// `computeCoriolisMatrix` entrywise (same algorithm).
    pub fn coriolis_matrix(
        &self,
        ws: &mut Workspace<N>,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
    ) -> SMatrix<f64, N, N> {
        self.kinematics_pass(ws, q);
        self.velocity_pass(ws, qd);
        self.inertia_pass(ws);
        for k in 0..N {
            ws.coriolis[k] = coriolis_factor(&ws.inertia[k], &ws.velocity[k]);
        }
        for k in (1..N).rev() {
            let (i, b) = (ws.inertia[k], ws.coriolis[k]);
            ws.inertia[k - 1] += i;
            ws.coriolis[k - 1] += b;
        }
        // Upper triangle and diagonal (a <= b, m = b): C_ab = S_a . (I^c_b S-dot_b + B^c_b S_b).
        // Lower triangle (a > b, m = a): C_ab = (I^c_a S_a) . S-dot_b + (B^c_a^T S_a) . S_b.
        let mut c = SMatrix::<f64, N, N>::zeros();
        for k in 0..N {
            let (i, b, s) = (&ws.inertia[k], &ws.coriolis[k], &ws.motion[k]);
            ws.coriolis_column[k] = i * ws.motion_rate[k] + b * s;
            ws.coriolis_row[k] = b.tr_mul(s);
        }
        for a in 0..N {
            let row_inertia = ws.inertia[a] * ws.motion[a];
            for b in 0..N {
                c[(a, b)] = if a <= b {
                    ws.motion[a].dot(&ws.coriolis_column[b])
                } else {
                    row_inertia.dot(&ws.motion_rate[b]) + ws.coriolis_row[a].dot(&ws.motion[b])
                };
            }
        }
        c
    }

    /// Forward dynamics `q-ddot = M^{-1} (tau - C q-dot - n)` via a Cholesky factorisation of `M`.
    ///
    /// On the stack; fails only if `M(q)` is not numerically positive definite.
    pub fn forward_dynamics(
        &self,
        ws: &mut Workspace<N>,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
        tau: &SVector<f64, N>,
    ) -> Result<SVector<f64, N>, DynamicsError> {
        let h = self.bias_forces(ws, q, qd);
        let m = self.mass_matrix(ws, q);
        let chol = m
            .cholesky()
            .ok_or(DynamicsError::MassMatrixNotPositiveDefinite)?;
        let qdd = chol.solve(&(tau - h));
        if qdd.iter().all(|v| v.is_finite()) {
            Ok(qdd)
        } else {
            Err(DynamicsError::MassMatrixNotPositiveDefinite)
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use nalgebra::{Isometry3, Matrix2, Matrix3, Unit, Vector2, Vector3};

    use super::super::chain::{
        Chain, FrameParent, Joint, JointKind, JointLimits, NamedFrame, RigidBodyInertia,
    };

    pub(crate) const L1: f64 = 0.7;
    pub(crate) const LC1: f64 = 0.3;
    pub(crate) const LC2: f64 = 0.25;
    const M1: f64 = 2.0;
    const M2: f64 = 1.5;
    const I1: f64 = 0.04;
    const I2: f64 = 0.03;
    const G: f64 = 9.81;

    fn joint(name: &str, placement: Isometry3<f64>) -> Joint {
        Joint {
            name: name.to_owned(),
            kind: JointKind::Revolute,
            axis: Unit::new_normalize(Vector3::z()),
            placement,
            limits: JointLimits {
                lower: -3.0,
                upper: 3.0,
                velocity: 1.0,
                effort: 1.0,
            },
            damping: 0.0,
            friction: 0.0,
        }
    }

    /// Planar two-link arm in the x-y plane, joints about z, gravity along -y, links along x.
    pub(crate) fn planar_arm() -> Chain<2> {
        let body = |m: f64, lc: f64, i: f64| RigidBodyInertia {
            mass: m,
            com: Vector3::new(lc, 0.0, 0.0),
            inertia: Matrix3::from_diagonal(&Vector3::new(i, i, i)),
        };
        let tip = NamedFrame {
            name: "tip".to_owned(),
            parent: FrameParent::Body(1),
            placement: Isometry3::translation(0.5, 0.0, 0.0),
            parent_frame: None,
            inertia: RigidBodyInertia::zero(),
        };
        let mut chain = Chain::from_parts(
            "base".to_owned(),
            "tip".to_owned(),
            [
                joint("shoulder", Isometry3::identity()),
                joint("elbow", Isometry3::translation(L1, 0.0, 0.0)),
            ],
            [body(M1, LC1, I1), body(M2, LC2, I2)],
            vec![tip],
        )
        .unwrap();
        chain.set_gravity_acceleration(Vector3::new(0.0, -G, 0.0));
        chain
    }

    /// Textbook closed forms (Spong, Hutchinson, Vidyasagar, section 7.4): M, the Christoffel C, n.
    #[test]
    fn planar_arm_matches_closed_form() {
        let chain = planar_arm();
        let mut ws = chain.workspace();
        let (q, qd) = (
            Vector2::<f64>::new(0.4, -1.1),
            Vector2::<f64>::new(0.8, -0.6),
        );
        let c2 = q[1].cos();
        let m11 = M1 * LC1 * LC1 + M2 * (L1 * L1 + LC2 * LC2 + 2.0 * L1 * LC2 * c2) + I1 + I2;
        let m12 = M2 * (LC2 * LC2 + L1 * LC2 * c2) + I2;
        let m22 = M2 * LC2 * LC2 + I2;
        let m = Matrix2::new(m11, m12, m12, m22);
        assert!((chain.mass_matrix(&mut ws, &q) - m).amax() < 1e-14);

        let h = -M2 * L1 * LC2 * q[1].sin();
        let c = Matrix2::new(h * qd[1], h * (qd[0] + qd[1]), -h * qd[0], 0.0);
        assert!((chain.coriolis_matrix(&mut ws, &q, &qd) - c).amax() < 1e-14);

        let c1 = q[0].cos();
        let c12 = (q[0] + q[1]).cos();
        let n = Vector2::new(
            (M1 * LC1 + M2 * L1) * G * c1 + M2 * LC2 * G * c12,
            M2 * LC2 * G * c12,
        );
        assert!((chain.gravity(&mut ws, &q) - n).amax() < 1e-13);

        let qdd = Vector2::new(-0.3, 2.0);
        let tau = m * qdd + c * qd + n;
        assert!((chain.rnea(&mut ws, &q, &qd, &qdd) - tau).amax() < 1e-13);
        let qdd_back = chain.forward_dynamics(&mut ws, &q, &qd, &tau).unwrap();
        assert!((qdd_back - qdd).amax() < 1e-12);
    }
}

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
        let mut c = SMatrix::<f64, N, N>::zeros();
        for a in 0..N {
            for b in 0..N {
                let m = a.max(b);
                let f = ws.inertia[m] * ws.motion_rate[b] + ws.coriolis[m] * ws.motion[b];
                c[(a, b)] = ws.motion[a].dot(&f);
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

//! Object body-frame dynamics M_o, C_o, n_o, the combined manipulator/object dynamics of
//! eq. (2), and the contact-rate matrices A, B, C of eq. (8).
//!
//! # Frames and conventions
//! The object dynamics are written in the object body frame {O} (paper, Fig. 2): origin
//! at the object's centre of mass, twist V_o = (v_o, omega_o) with v_o = R^T p-dot_o and
//! omega_o = R^T omega (R = ^W R_O, world from object). The robot code supplies the
//! Jacobian of the object frame in Pinocchio's LOCAL_WORLD_ALIGNED convention, J_w (6 x N,
//! rows: velocity of the origin of {O} in world, angular velocity in world) and its time
//! derivative J_w-dot = d/dt J_w (so that J_w q-ddot + J_w-dot q-dot is the classical
//! acceleration (p-ddot_o, omega-dot) in world). This is the exact time derivative, the
//! one a finite difference of J_w gives; Pinocchio's `getFrameJacobianTimeVariation` in
//! LOCAL_WORLD_ALIGNED has not matched it in every version (Pinocchio issue #2141 reports a
//! difference to the classical acceleration), so check J_w-dot q-dot against
//! `getFrameClassicalAcceleration` (at zero q-ddot) when taking it from there. Here they
//! become the body Jacobian
//!
//! ```text
//!   J_o = blkdiag(R^T, R^T) J_w,
//!   J_o-dot = blkdiag(R^T, R^T) J_w-dot - blkdiag(skew(omega_o), skew(omega_o)) J_o,
//! ```
//!
//! the second term being d/dt R^T = -skew(omega_o) R^T. Then V_o = J_o q-dot and
//! V_o-dot = J_o q-ddot + J_o-dot q-dot (component-wise derivative of V_o).
//!
//! # Object Newton-Euler equations (in {O}, about the centre of mass)
//! ```text
//!   M_o V_o-dot + C_o V_o + n_o = F_o,
//!   M_o = diag(m I, I_o),  C_o = diag(m skew(omega_o), -skew(I_o omega_o)),  n_o = (-m R^T g, 0),
//! ```
//! where F_o = (f_o, tau_o) is the wrench the tray exerts on the object (F_o = G F_c) and g
//! the gravity vector in world (e.g. (0, 0, -9.81) m/s^2). This C_o gives
//! C_o V_o = (m omega_o x v_o, omega_o x I_o omega_o) and is skew-symmetric, so with a
//! robot C_m for which M_m-dot - 2 C_m is skew, M-tilde-dot - 2 C-tilde is skew as well.
//!
//! # Combined dynamics, eq. (2)
//! The robot feels -F_o at the object frame, so tau = M_m q-ddot + C_m q-dot + n_m + J_o^T F_o;
//! substituting the Newton-Euler equations gives eq. (1) with
//! ```text
//!   M-tilde = M_m + J_o^T M_o J_o, C-tilde = C_m + J_o^T (C_o J_o + M_o J_o-dot),
//!   n-tilde = n_m + J_o^T n_o.
//! ```
//!
//! # Eq. (8)
//! Under the paper's assumption that all matrices are frozen over the horizon, F_o along
//! (1) is F_o = M_o (J_o q-ddot + J_o-dot q-dot) + C_o J_o q-dot + n_o with
//! q-ddot = M-tilde^-1 (tau - C-tilde q-dot - n-tilde). Differentiating once in time
//! (q-dddot = M-tilde^-1 (tau-dot - C-tilde q-ddot)) gives
//! ```text
//!   F_o-dot = A tau-dot + B_d tau + C_d,
//!   A   = M_o J_o M-tilde^-1                               (as printed),
//!   K   = M_o J_o-dot + C_o J_o - M_o J_o M-tilde^-1 C-tilde,
//!   B_d = K M-tilde^-1,   C_d = -K M-tilde^-1 (C-tilde q-dot + n-tilde),
//! ```
//! and Lambda-dot = (G F-hat_c)^+ F_o-dot (eq. 7). The printed eq. (8),
//! B = M_o J_o-dot M-tilde^-1, C = -2 M_o J_o-dot M-tilde^-1 n-tilde, keeps only the first
//! term of K, drops C-tilde q-dot and has a factor -2 where the derivation gives -1 on
//! n-tilde. Both are provided ([`CombinedDynamics::contact_rate_matrices_printed`],
//! [`CombinedDynamics::contact_rate_matrices_derived`]); a test shows that only the derived
//! one reproduces the time derivative of F_o. An MPC that integrates Lambda with eq. (7)
//! should use the derived matrices (Lambda then stays equal to (G F-hat_c)^+ F_o along the
//! frozen-matrix prediction); the printed ones are there to reproduce the paper.

use nalgebra::{Cholesky, Matrix3, Matrix6, SMatrix, SVector, Vector3, Vector6};

use super::{ContactModel, Cuboid, ObjectError};

/// Robot joint-space dynamics at one (q, q-dot): M_m, C_m, n_m of eq. (2).
///
/// Units SI (joint torques N m or forces N). Produced by the robot code (CRBA, the Coriolis
/// matrix, RNEA with zero velocity); this module only reads it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotDynamics<const N: usize> {
    /// Joint-space inertia matrix M_m(q), N x N, symmetric positive definite.
    pub mass_matrix: SMatrix<f64, N, N>,
    /// Coriolis/centrifugal matrix C_m(q, q-dot), N x N.
    pub coriolis_matrix: SMatrix<f64, N, N>,
    /// Gravity vector n_m(q), N.
    pub gravity_vector: SVector<f64, N>,
}

/// Kinematics of the object frame {O} at one (q, q-dot), as the robot code gives it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectFrameKinematics<const N: usize> {
    /// Rotation ^W R_O (world from object).
    pub rotation: Matrix3<f64>,
    /// Angular velocity of {O} in world coordinates (rad/s); equals the lower rows of
    /// `jacobian` times q-dot.
    pub angular_velocity: Vector3<f64>,
    /// LOCAL_WORLD_ALIGNED Jacobian J_w of the origin of {O}, 6 x N: rows 0-2 the velocity of
    /// the origin in world, rows 3-5 the angular velocity in world.
    pub jacobian: SMatrix<f64, 6, N>,
    /// Its exact time derivative d/dt J_w, 6 x N (same layout): J_w q-ddot + J_w-dot q-dot is
    /// the classical acceleration of the origin of {O} and the angular acceleration, in world.
    pub jacobian_dot: SMatrix<f64, 6, N>,
}

impl<const N: usize> ObjectFrameKinematics<N> {
    /// Body Jacobian J_o = blkdiag(R^T, R^T) J_w: maps q-dot to the body twist V_o in {O}.
    pub fn body_jacobian(&self) -> SMatrix<f64, 6, N> {
        let rt = self.rotation.transpose();
        let mut jb = SMatrix::<f64, 6, N>::zeros();
        jb.fixed_rows_mut::<3>(0)
            .copy_from(&(rt * self.jacobian.fixed_rows::<3>(0)));
        jb.fixed_rows_mut::<3>(3)
            .copy_from(&(rt * self.jacobian.fixed_rows::<3>(3)));
        jb
    }

    /// Time derivative of the body Jacobian, including the rotation's derivative:
    /// J_o-dot = blkdiag(R^T, R^T) J_w-dot - blkdiag(skew(omega_o), skew(omega_o)) J_o.
    pub fn body_jacobian_dot(&self) -> SMatrix<f64, 6, N> {
        let rt = self.rotation.transpose();
        let wx = (rt * self.angular_velocity).cross_matrix();
        let jb = self.body_jacobian();
        let mut jd = SMatrix::<f64, 6, N>::zeros();
        for r in [0, 3] {
            jd.fixed_rows_mut::<3>(r).copy_from(
                &(rt * self.jacobian_dot.fixed_rows::<3>(r) - wx * jb.fixed_rows::<3>(r)),
            );
        }
        jd
    }

    /// Angular velocity of {O} in {O} coordinates, omega_o = R^T omega (rad/s).
    pub fn body_angular_velocity(&self) -> Vector3<f64> {
        self.rotation.transpose() * self.angular_velocity
    }
}

/// The object's body-frame dynamics M_o, C_o, n_o at one state (eq. 2), in {O}.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectDynamics {
    /// M_o = diag(m I_3, I_o), constant.
    pub mass_matrix: Matrix6<f64>,
    /// C_o = diag(m skew(omega_o), -skew(I_o omega_o)), skew-symmetric.
    pub coriolis_matrix: Matrix6<f64>,
    /// n_o = (-m R^T g, 0) (N; N m).
    pub gravity_vector: Vector6<f64>,
}

impl ObjectDynamics {
    /// M_o, C_o, n_o of `cuboid` with orientation `rotation` (^W R_O), body angular velocity
    /// `omega_body` (rad/s, in {O}) and gravity `gravity` (m/s^2, in world).
    pub fn new(
        cuboid: &Cuboid,
        rotation: &Matrix3<f64>,
        omega_body: &Vector3<f64>,
        gravity: &Vector3<f64>,
    ) -> Self {
        let m = cuboid.mass();
        let inertia = cuboid.inertia();
        let mut c = Matrix6::zeros();
        c.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(omega_body.cross_matrix() * m));
        c.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(-(inertia * omega_body).cross_matrix()));
        let mut n = Vector6::zeros();
        n.fixed_rows_mut::<3>(0)
            .copy_from(&(-m * (rotation.transpose() * gravity)));
        Self {
            mass_matrix: cuboid.mass_matrix(),
            coriolis_matrix: c,
            gravity_vector: n,
        }
    }

    /// The body wrench F_o = M_o V-dot + C_o V + n_o the object needs for body twist `twist`
    /// and its component-wise derivative `twist_dot` (both in {O}).
    pub fn wrench(&self, twist_dot: &Vector6<f64>, twist: &Vector6<f64>) -> Vector6<f64> {
        self.mass_matrix * twist_dot + self.coriolis_matrix * twist + self.gravity_vector
    }
}

/// The matrices A (6 x N), B (6 x N), C (6) of eq. (8): F_o-dot = A tau-dot + B tau + C.
///
/// Then Lambda-dot = (G F-hat_c)^+ (A tau-dot + B tau + C), the last row of eq. (7).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactRateMatrices<const N: usize> {
    /// A, multiplies tau-dot.
    pub a: SMatrix<f64, 6, N>,
    /// B, multiplies tau.
    pub b: SMatrix<f64, 6, N>,
    /// C, the constant term.
    pub c: Vector6<f64>,
}

impl<const N: usize> ContactRateMatrices<N> {
    /// F_o-dot = A tau-dot + B tau + C (body wrench rate in {O}).
    pub fn wrench_rate(&self, tau_dot: &SVector<f64, N>, tau: &SVector<f64, N>) -> Vector6<f64> {
        self.a * tau_dot + self.b * tau + self.c
    }

    /// Lambda-dot = (G F-hat_c)^+ (A tau-dot + B tau + C), the last row of eq. (7).
    pub fn lambda_rate<const K: usize, const NL: usize>(
        &self,
        contacts: &ContactModel<K, NL>,
        tau_dot: &SVector<f64, N>,
        tau: &SVector<f64, N>,
    ) -> SVector<f64, NL> {
        contacts.lambda_from_wrench(&self.wrench_rate(tau_dot, tau))
    }
}

/// The combined manipulator/object dynamics of eq. (1)-(2) at one (q, q-dot).
///
/// Everything fixed-size on the stack; construction does one N x N Cholesky factorisation
/// (for M-tilde^-1) and no heap allocation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CombinedDynamics<const N: usize> {
    /// M-tilde = M_m + J_o^T M_o J_o.
    pub mass_matrix: SMatrix<f64, N, N>,
    /// M-tilde^-1.
    pub mass_matrix_inverse: SMatrix<f64, N, N>,
    /// C-tilde = C_m + J_o^T (C_o J_o + M_o J_o-dot).
    pub coriolis_matrix: SMatrix<f64, N, N>,
    /// n-tilde = n_m + J_o^T n_o.
    pub gravity_vector: SVector<f64, N>,
    /// Body Jacobian J_o of {O} (see the module docs).
    pub body_jacobian: SMatrix<f64, 6, N>,
    /// Its time derivative J_o-dot.
    pub body_jacobian_dot: SMatrix<f64, 6, N>,
    /// The object's M_o, C_o, n_o.
    pub object: ObjectDynamics,
}

impl<const N: usize> CombinedDynamics<N> {
    /// Eq. (2) from the robot's dynamics, the object frame's kinematics, the object and
    /// gravity (world, m/s^2).
    ///
    /// Errors when M-tilde is not symmetric positive definite (e.g. a bad M_m).
    pub fn new(
        robot: &RobotDynamics<N>,
        frame: &ObjectFrameKinematics<N>,
        cuboid: &Cuboid,
        gravity: &Vector3<f64>,
    ) -> Result<Self, ObjectError> {
        let j = frame.body_jacobian();
        let jd = frame.body_jacobian_dot();
        let object = ObjectDynamics::new(
            cuboid,
            &frame.rotation,
            &frame.body_angular_velocity(),
            gravity,
        );
        let jt_mo = j.transpose() * object.mass_matrix;
        let mass_matrix = robot.mass_matrix + jt_mo * j;
        let coriolis_matrix =
            robot.coriolis_matrix + j.transpose() * (object.coriolis_matrix * j) + jt_mo * jd;
        let gravity_vector = robot.gravity_vector + j.transpose() * object.gravity_vector;
        let mass_matrix_inverse = Cholesky::new(mass_matrix)
            .ok_or(ObjectError::NotPositiveDefinite {
                what: "M-tilde of eq. (2)",
            })?
            .inverse();
        Ok(Self {
            mass_matrix,
            mass_matrix_inverse,
            coriolis_matrix,
            gravity_vector,
            body_jacobian: j,
            body_jacobian_dot: jd,
            object,
        })
    }

    /// Forward dynamics of eq. (1): q-ddot = M-tilde^-1 (tau - C-tilde q-dot - n-tilde).
    pub fn joint_acceleration(
        &self,
        tau: &SVector<f64, N>,
        qdot: &SVector<f64, N>,
    ) -> SVector<f64, N> {
        self.mass_matrix_inverse * (tau - self.coriolis_matrix * qdot - self.gravity_vector)
    }

    /// Inverse dynamics of eq. (1): tau = M-tilde q-ddot + C-tilde q-dot + n-tilde.
    pub fn joint_torque(&self, qddot: &SVector<f64, N>, qdot: &SVector<f64, N>) -> SVector<f64, N> {
        self.mass_matrix * qddot + self.coriolis_matrix * qdot + self.gravity_vector
    }

    /// The object body wrench F_o (in {O}) for joint motion (q-ddot, q-dot):
    /// M_o (J_o q-ddot + J_o-dot q-dot) + C_o J_o q-dot + n_o.
    pub fn object_wrench(&self, qddot: &SVector<f64, N>, qdot: &SVector<f64, N>) -> Vector6<f64> {
        let twist = self.body_jacobian * qdot;
        let twist_dot = self.body_jacobian * qddot + self.body_jacobian_dot * qdot;
        self.object.wrench(&twist_dot, &twist)
    }

    /// The object body wrench F_o (in {O}) along eq. (1) at joint torque `tau` and velocity
    /// `qdot`: [`Self::object_wrench`] at q-ddot = M-tilde^-1 (tau - C-tilde q-dot - n-tilde).
    /// With [`ContactModel::lambda_from_wrench`] this is the model's Lambda at (q, q-dot, tau).
    pub fn object_wrench_at_torque(
        &self,
        tau: &SVector<f64, N>,
        qdot: &SVector<f64, N>,
    ) -> Vector6<f64> {
        self.object_wrench(&self.joint_acceleration(tau, qdot), qdot)
    }

    /// A, B, C of eq. (8) exactly as printed in the paper:
    /// A = M_o J_o M-tilde^-1, B = M_o J_o-dot M-tilde^-1, C = -2 M_o J_o-dot M-tilde^-1 n-tilde.
    pub fn contact_rate_matrices_printed(&self) -> ContactRateMatrices<N> {
        let mo = &self.object.mass_matrix;
        let a = mo * self.body_jacobian * self.mass_matrix_inverse;
        let b = mo * self.body_jacobian_dot * self.mass_matrix_inverse;
        let c = -2.0 * (b * self.gravity_vector);
        ContactRateMatrices { a, b, c }
    }

    /// A, B_d, C_d derived from eq. (1) with frozen matrices (see the module docs), such that
    /// A tau-dot + B_d tau + C_d is the exact time derivative of F_o at velocity `qdot`.
    pub fn contact_rate_matrices_derived(&self, qdot: &SVector<f64, N>) -> ContactRateMatrices<N> {
        let mo = &self.object.mass_matrix;
        let a = mo * self.body_jacobian * self.mass_matrix_inverse;
        let k = mo * self.body_jacobian_dot + self.object.coriolis_matrix * self.body_jacobian
            - a * self.coriolis_matrix;
        let b = k * self.mass_matrix_inverse;
        let c = -(b * (self.coriolis_matrix * qdot + self.gravity_vector));
        ContactRateMatrices { a, b, c }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use nalgebra::Rotation3;

    #[test]
    fn object_coriolis_is_skew_and_gives_the_gyroscopic_terms() {
        let c = Cuboid::new(
            Vector3::new(0.1, 0.2, 0.3),
            1.5,
            Matrix3::from_diagonal(&Vector3::new(0.02, 0.03, 0.04)),
            0.3,
        )
        .unwrap();
        let w = Vector3::new(0.3, -1.2, 2.0);
        let v = Vector3::new(-0.5, 0.1, 0.7);
        let r = Rotation3::from_euler_angles(0.1, 0.2, 0.3).into_inner();
        let g = Vector3::new(0.0, 0.0, -9.81);
        let od = ObjectDynamics::new(&c, &r, &w, &g);
        let cc = od.coriolis_matrix;
        assert_relative_eq!(cc + cc.transpose(), Matrix6::zeros(), epsilon = 1e-15);
        let twist = Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z);
        let cv = cc * twist;
        assert_relative_eq!(
            cv.fixed_rows::<3>(0).into_owned(),
            1.5 * w.cross(&v),
            epsilon = 1e-14
        );
        assert_relative_eq!(
            cv.fixed_rows::<3>(3).into_owned(),
            w.cross(&(c.inertia() * w)),
            epsilon = 1e-14
        );
        // At rest the object needs the wrench that holds up its weight: m R^T (0, 0, 9.81).
        let f = od.wrench(&Vector6::zeros(), &Vector6::zeros());
        assert_relative_eq!(
            f.fixed_rows::<3>(0).into_owned(),
            r.transpose() * Vector3::new(0.0, 0.0, 1.5 * 9.81),
            epsilon = 1e-12
        );
    }

    /// J_o-dot against a central difference of J_o(t) = blkdiag(R(t)^T) J_w(t) along a
    /// synthetic motion R(t) = R0 exp(t skew(omega_0)) (world omega = R0 omega_0),
    /// J_w(t) = J0 + t J1.
    #[test]
    fn body_jacobian_dot_includes_the_rotation_derivative() {
        let r0 = Rotation3::from_euler_angles(0.4, -0.3, 1.1);
        let w0 = Vector3::new(0.7, -0.2, 1.3);
        let j0 = SMatrix::<f64, 6, 3>::from_fn(|i, k| ((i * 3 + k) as f64 * 0.37).sin());
        let j1 = SMatrix::<f64, 6, 3>::from_fn(|i, k| ((i * 5 + k) as f64 * 0.11).cos());
        let at = |t: f64| ObjectFrameKinematics::<3> {
            rotation: (r0 * Rotation3::new(w0 * t)).into_inner(),
            angular_velocity: r0 * w0,
            jacobian: j0 + j1 * t,
            jacobian_dot: j1,
        };
        let h = 1e-6;
        let fd = (at(h).body_jacobian() - at(-h).body_jacobian()) / (2.0 * h);
        assert_relative_eq!(at(0.0).body_jacobian_dot(), fd, epsilon = 1e-8);
    }
}

//! The plant's slip check: the wrench the object needs to move with the tray, and whether
//! contact forces inside the TRUE circular friction cones can produce it.
//!
//! Given the object frame's actual motion (in world: acceleration of the centre of mass
//! a, angular velocity omega, angular acceleration alpha, orientation R = ^W R_O) the
//! object moves rigidly with the tray only if the tray supplies the body wrench
//!
//! ```text
//!   f_o = m R^T (a - g),   tau_o = I_o alpha_o + omega_o x I_o omega_o   (in {O}),
//! ```
//!
//! with alpha_o = R^T alpha, omega_o = R^T omega. Contact forces f_i (in {O}, at the
//! bottom vertices p_i, z_O = contact normal) can produce it iff some F_c with G F_c = F_o
//! has every f_i in its cone ||f_{t,i}|| <= mu f_{n,i}. The check solves the SOCP
//!
//! ```text
//!   maximise s  over (f_1, ..., f_4, s)
//!   s.t.  G F_c = F_o,   ||f_{t,i}|| + s <= mu f_{n,i}   (i = 1..4),
//! ```
//!
//! and reports the optimum s* as the margin (N): the tangential force each contact could
//! additionally take before the best force distribution slides. s* >= 0 iff the wrench
//! is producible (no sliding); s* < 0 iff sliding or lift-off (a contact needing f_n < 0)
//! is unavoidable. The problem is always feasible (s free) and bounded (4 s <= mu F_o,z),
//! so s* always exists. For a pure force with no tipping moment the optimum is
//! s* = (mu f_{o,z} - ||f_{o,xy}||) / 4, which the tests use.
//!
//! The SOCP (13 variables, a 6-row zero cone and four 3-dimensional second-order cones)
//! is set up once in Clarabel with presolve off; each check only overwrites b.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::{Matrix3, SVector, Vector3, Vector6};

use super::cuboid::NUM_CONTACTS;
use super::{Cuboid, ObjectError, ObjectFrameKinematics};

const NUM_VARS: usize = 3 * NUM_CONTACTS + 1;
const NUM_ROWS: usize = 6 + 3 * NUM_CONTACTS;
const MARGIN: usize = 3 * NUM_CONTACTS;

/// The actual motion of the object frame {O} (which moves with the tray while it sticks),
/// all in world {W}.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectMotion {
    /// ^W R_O (world from object).
    pub rotation: Matrix3<f64>,
    /// Angular velocity in world (rad/s).
    pub angular_velocity: Vector3<f64>,
    /// Angular acceleration in world (rad/s^2).
    pub angular_acceleration: Vector3<f64>,
    /// Classical acceleration of the origin of {O} (the centre of mass) in world (m/s^2),
    /// gravity not included.
    pub linear_acceleration: Vector3<f64>,
}

impl ObjectMotion {
    /// The object frame's motion from the robot's joint motion: a = J_v q-ddot + J_v-dot q-dot,
    /// omega = J_w q-dot, alpha = J_w q-ddot + J_w-dot q-dot with the LOCAL_WORLD_ALIGNED
    /// Jacobian of `frame` (whose `angular_velocity` is not used here).
    pub fn from_joint_motion<const N: usize>(
        frame: &ObjectFrameKinematics<N>,
        qdot: &SVector<f64, N>,
        qddot: &SVector<f64, N>,
    ) -> Self {
        let twist = frame.jacobian * qdot;
        let acc = frame.jacobian * qddot + frame.jacobian_dot * qdot;
        Self {
            rotation: frame.rotation,
            angular_velocity: twist.fixed_rows::<3>(3).into_owned(),
            angular_acceleration: acc.fixed_rows::<3>(3).into_owned(),
            linear_acceleration: acc.fixed_rows::<3>(0).into_owned(),
        }
    }
}

/// How a slip check ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SlipStatus {
    /// The wrench is inside the circular cones: margin >= 0.
    Sticks,
    /// Sliding or lift-off is unavoidable: margin < 0.
    Slips,
    /// The SOCP solver did not converge (status reported by Clarabel); margin is NaN.
    SolverFailed(SolverStatus),
}

/// The result of one slip check.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlipReport {
    /// Outcome.
    pub status: SlipStatus,
    /// Largest s with ||f_{t,i}|| + s <= mu f_{n,i} for all contacts (N); see the module docs.
    pub margin: f64,
    /// The body wrench F_o the object needs, in {O} (force N; moment about {O} N m).
    pub wrench: Vector6<f64>,
    /// The maximum-margin contact forces f_i in {O} (N), at the contact points of the
    /// cuboid in their order.
    pub contact_forces: [Vector3<f64>; NUM_CONTACTS],
    /// Interior-point iterations Clarabel took.
    pub iterations: u32,
}

impl SlipReport {
    /// True when the object would slide or lift off (or the check failed).
    pub fn slips(&self) -> bool {
        !matches!(self.status, SlipStatus::Sticks)
    }
}

/// The slip check of one object: the SOCP of the module docs, set up once.
///
/// Construction builds the Clarabel solver (heap, once); [`SlipCheck::check`] only
/// overwrites the right-hand side and re-solves.
pub struct SlipCheck {
    solver: DefaultSolver<f64>,
    /// Clarabel's right-hand side b, allocated once (its update API takes a `Vec`).
    b: Vec<f64>,
    mass: f64,
    inertia: Matrix3<f64>,
    gravity: Vector3<f64>,
}

impl std::fmt::Debug for SlipCheck {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SlipCheck")
            .field("mass", &self.mass)
            .field("inertia", &self.inertia)
            .field("gravity", &self.gravity)
            .finish_non_exhaustive()
    }
}

impl SlipCheck {
    /// The slip check for `cuboid` (contacts at its bottom vertices, its mu) under
    /// `gravity` (world, m/s^2).
    ///
    /// Errors when the gravity vector is not finite or Clarabel rejects the setup.
    pub fn new(cuboid: &Cuboid, gravity: &Vector3<f64>) -> Result<Self, ObjectError> {
        if gravity.iter().any(|v| !v.is_finite()) {
            return Err(ObjectError::NotFinite {
                what: "gravity vector",
            });
        }
        let mu = cuboid.friction_coefficient();
        let points = cuboid.contact_points();
        // Dense row-major A, converted to CSC below (only the nonzeros are kept; A never
        // changes, so structural zeros do not matter for the b-only updates).
        let mut a = [[0.0_f64; NUM_VARS]; NUM_ROWS];
        for (i, p) in points.iter().enumerate() {
            // Rows 0-5: G F_c = F_o (zero cone).
            let px = p.cross_matrix();
            for r in 0..3 {
                a[r][3 * i + r] = 1.0;
                for c in 0..3 {
                    a[3 + r][3 * i + c] = px[(r, c)];
                }
            }
            // Rows 6+3i..: slack (mu f_n - s, f_x, f_y) in SOC(3), as b - A x with b = 0.
            let row = 6 + 3 * i;
            a[row][3 * i + 2] = -mu;
            a[row][MARGIN] = 1.0;
            a[row + 1][3 * i] = -1.0;
            a[row + 2][3 * i + 1] = -1.0;
        }
        let mut colptr = Vec::with_capacity(NUM_VARS + 1);
        let mut rowval = Vec::new();
        let mut nzval = Vec::new();
        colptr.push(0);
        for c in 0..NUM_VARS {
            for (r, arow) in a.iter().enumerate() {
                if arow[c] != 0.0 {
                    rowval.push(r);
                    nzval.push(arow[c]);
                }
            }
            colptr.push(rowval.len());
        }
        let a_csc = CscMatrix::new(NUM_ROWS, NUM_VARS, colptr, rowval, nzval);
        let p_csc = CscMatrix::<f64>::zeros((NUM_VARS, NUM_VARS));
        let mut q = [0.0; NUM_VARS];
        q[MARGIN] = -1.0;
        let b = vec![0.0; NUM_ROWS];
        let mut cones = vec![SupportedConeT::ZeroConeT(6)];
        cones.extend((0..NUM_CONTACTS).map(|_| SupportedConeT::SecondOrderConeT(3)));
        let settings: DefaultSettings<f64> = DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .max_iter(100)
            .build()
            .map_err(|e| ObjectError::SolverSetup(e.to_string()))?;
        let solver = DefaultSolver::new(&p_csc, &q, &a_csc, &b, &cones, settings)
            .map_err(|e| ObjectError::SolverSetup(e.to_string()))?;
        Ok(Self {
            solver,
            b,
            mass: cuboid.mass(),
            inertia: cuboid.inertia(),
            gravity: *gravity,
        })
    }

    /// The body wrench F_o (in {O}) the object needs to follow `motion` rigidly.
    pub fn required_wrench(&self, motion: &ObjectMotion) -> Vector6<f64> {
        let rt = motion.rotation.transpose();
        let f = self.mass * (rt * (motion.linear_acceleration - self.gravity));
        let w = rt * motion.angular_velocity;
        let alpha = rt * motion.angular_acceleration;
        let tau = self.inertia * alpha + w.cross(&(self.inertia * w));
        Vector6::new(f.x, f.y, f.z, tau.x, tau.y, tau.z)
    }

    /// Checks whether the object sticks under `motion`: required wrench, margin (N) and the
    /// maximum-margin contact forces. No allocation outside Clarabel's solve.
    pub fn check(&mut self, motion: &ObjectMotion) -> SlipReport {
        let wrench = self.required_wrench(motion);
        self.check_wrench(&wrench)
    }

    /// As [`SlipCheck::check`], for a given required body wrench F_o (in {O}).
    pub fn check_wrench(&mut self, wrench: &Vector6<f64>) -> SlipReport {
        let mut report = SlipReport {
            status: SlipStatus::SolverFailed(SolverStatus::Unsolved),
            margin: f64::NAN,
            wrench: *wrench,
            contact_forces: [Vector3::repeat(f64::NAN); NUM_CONTACTS],
            iterations: 0,
        };
        if wrench.iter().any(|v| !v.is_finite()) {
            return report;
        }
        self.b[..6].copy_from_slice(wrench.as_slice());
        if let Err(e) = self.solver.update_b(&self.b) {
            // Cannot happen with presolve and zero dropping disabled at construction.
            debug_assert!(false, "clarabel refused a b update: {e}");
            return report;
        }
        self.solver.solve();
        let sol = &self.solver.solution;
        report.iterations = sol.iterations;
        match sol.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                let x = &sol.x;
                report.margin = x[MARGIN];
                for (i, f) in report.contact_forces.iter_mut().enumerate() {
                    *f = Vector3::new(x[3 * i], x[3 * i + 1], x[3 * i + 2]);
                }
                report.status = if report.margin >= 0.0 {
                    SlipStatus::Sticks
                } else {
                    SlipStatus::Slips
                };
            }
            other => report.status = SlipStatus::SolverFailed(other),
        }
        report
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn resting_object_has_the_analytic_margin_and_balanced_forces() {
        let c = Cuboid::paper();
        let mut check = SlipCheck::new(&c, &Vector3::new(0.0, 0.0, -9.81)).unwrap();
        let r = check.check(&ObjectMotion {
            rotation: Matrix3::identity(),
            angular_velocity: Vector3::zeros(),
            angular_acceleration: Vector3::zeros(),
            linear_acceleration: Vector3::zeros(),
        });
        assert_eq!(r.status, SlipStatus::Sticks);
        assert_relative_eq!(r.margin, 0.2 * 0.236 * 9.81 / 4.0, max_relative = 1e-6);
        let fz: f64 = r.contact_forces.iter().map(|f| f.z).sum();
        assert_relative_eq!(fz, 0.236 * 9.81, max_relative = 1e-6);
        for f in &r.contact_forces {
            assert!(f.xy().norm() + r.margin <= 0.2 * f.z + 1e-6);
        }
    }

    #[test]
    fn pulling_the_object_off_the_tray_is_a_lift_off() {
        let mut check = SlipCheck::new(&Cuboid::paper(), &Vector3::new(0.0, 0.0, -9.81)).unwrap();
        let r = check.check_wrench(&Vector6::new(0.0, 0.0, -1.0, 0.0, 0.0, 0.0));
        assert_eq!(r.status, SlipStatus::Slips);
        assert!(r.slips());
        let r = check.check_wrench(&Vector6::repeat(f64::NAN));
        assert!(matches!(r.status, SlipStatus::SolverFailed(_)));
    }
}

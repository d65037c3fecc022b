//! The path dynamics: joint torques and the object wrench along the path as functions of
//! the path speed s-dot and acceleration s-ddot.
//!
//! Along q(s) the joint motion is q-dot = q' s-dot and q-ddot = q' s-ddot + q'' s-dot^2, so
//! the inverse dynamics of eq. (1) and the object wrench (Newton-Euler in {O}) are
//!
//! ```text
//! tau(s, s-dot, s-ddot) = a(s) s-ddot + b(s) s-dot^2 + c(s) + d(s) s-dot
//!     a = M~ q',  b = M~ q'' + C~(q, q') q',  c = n~,  d = D q'
//! F_o(s, s-dot, s-ddot) = A(s) s-ddot + B(s) s-dot^2 + C(s)
//!     A = M_o J_o q',  B = M_o (J_o q'' + J_o-dot(q, q') q') + C_o(q, q') J_o q',  C = n_o
//! ```
//!
//! (C~ and J_o-dot are linear in q-dot and C_o in the object's angular velocity, which is
//! linear in q-dot, so every velocity term is exactly s-dot^2 times its value at q' s-dot = q').
//! D is the joint viscous damping the controller compensates (zero otherwise). These are
//! TOPP-RA's second-order path constraints (Pham and Pham, 2018) and the controller's
//! references tau*, Lambda* along the path.

use nalgebra::Vector6;

use super::joint_path::JointPath;
use crate::controller::system::{JointVector, SystemError, TraySystem};

/// The coefficients of tau and F_o at one path coordinate (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathDynamicsSample {
    /// a(s): torque per unit s-ddot (N m).
    pub torque_a: JointVector,
    /// b(s): torque per unit s-dot^2 (N m).
    pub torque_b: JointVector,
    /// c(s) = n~(q(s)): the static torque (N m).
    pub torque_c: JointVector,
    /// d(s) = D q'(s): the damping torque per unit s-dot (N m).
    pub torque_d: JointVector,
    /// A(s): object wrench in {O} per unit s-ddot (N, N m).
    pub wrench_a: Vector6<f64>,
    /// B(s): object wrench per unit s-dot^2.
    pub wrench_b: Vector6<f64>,
    /// C(s) = n_o: the object's gravity wrench in {O}.
    pub wrench_c: Vector6<f64>,
}

impl PathDynamicsSample {
    /// Joint torques at path speed `sd` and acceleration `sdd` (N m).
    pub fn torque(&self, sd: f64, sdd: f64) -> JointVector {
        self.torque_a * sdd + self.torque_b * (sd * sd) + self.torque_c + self.torque_d * sd
    }

    /// Object wrench in {O} at path speed `sd` and acceleration `sdd`.
    pub fn wrench(&self, sd: f64, sdd: f64) -> Vector6<f64> {
        self.wrench_a * sdd + self.wrench_b * (sd * sd) + self.wrench_c
    }

    fn lerp(&self, other: &Self, t: f64) -> Self {
        let l = |a: &JointVector, b: &JointVector| a * (1.0 - t) + b * t;
        let w = |a: &Vector6<f64>, b: &Vector6<f64>| a * (1.0 - t) + b * t;
        Self {
            torque_a: l(&self.torque_a, &other.torque_a),
            torque_b: l(&self.torque_b, &other.torque_b),
            torque_c: l(&self.torque_c, &other.torque_c),
            torque_d: l(&self.torque_d, &other.torque_d),
            wrench_a: w(&self.wrench_a, &other.wrench_a),
            wrench_b: w(&self.wrench_b, &other.wrench_b),
            wrench_c: w(&self.wrench_c, &other.wrench_c),
        }
    }
}

/// The path-dynamics coefficients on the joint path's grid, interpolated linearly between
/// grid points. Computed once (one rigid-body evaluation per grid point); sampling is
/// allocation-free.
#[derive(Debug, Clone)]
pub struct PathDynamics {
    h: f64,
    samples: Vec<PathDynamicsSample>,
}

impl PathDynamics {
    /// The coefficients of `system` (arm, tray and object) along `path`, with the joint
    /// viscous damping `damping` (N m s/rad per joint; zero to leave it out).
    pub fn new(
        system: &TraySystem,
        path: &JointPath,
        damping: &JointVector,
    ) -> Result<Self, SystemError> {
        let mut ws = system.workspace();
        let mut samples = Vec::with_capacity(path.len());
        for i in 0..path.len() {
            let p = path.at_grid(i);
            samples.push(coefficients_at(system, &mut ws, &p, damping)?);
        }
        Ok(Self {
            h: path.step(),
            samples,
        })
    }

    /// Number of grid points.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// Whether there are no grid points (never for a constructed value).
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// The coefficients at grid point `i` (clamped to the last).
    pub fn at_grid(&self, i: usize) -> &PathDynamicsSample {
        &self.samples[i.min(self.samples.len() - 1)]
    }

    /// The coefficients at `s`, linear between grid points. Outside [0, S] the path is at
    /// rest at its end point (as [`JointPath::sample`]: q' = q'' = 0), so only the static
    /// terms c, C are left.
    pub fn sample(&self, s: f64) -> PathDynamicsSample {
        let n = self.samples.len() - 1;
        if !(0.0..=n as f64 * self.h).contains(&s) {
            let end = &self.samples[if s > 0.0 { n } else { 0 }];
            return PathDynamicsSample {
                torque_a: JointVector::zeros(),
                torque_b: JointVector::zeros(),
                torque_d: JointVector::zeros(),
                wrench_a: Vector6::zeros(),
                wrench_b: Vector6::zeros(),
                ..*end
            };
        }
        if n == 0 {
            return self.samples[0];
        }
        let (i, t) = super::grid_interval(s, self.h, n);
        self.samples[i].lerp(&self.samples[i + 1], t)
    }
}

/// The coefficients at one joint-path sample (one evaluation of the system at (q, q')).
pub fn coefficients_at(
    system: &TraySystem,
    ws: &mut crate::robot::Workspace<{ crate::controller::system::NQ }>,
    p: &super::JointPathSample,
    damping: &JointVector,
) -> Result<PathDynamicsSample, SystemError> {
    let st = system.evaluate(ws, &p.q, &p.dq)?;
    let cd = &st.combined;
    let torque_c = cd.gravity_vector;
    let wrench_c = cd.object.gravity_vector;
    Ok(PathDynamicsSample {
        torque_a: cd.mass_matrix * p.dq,
        torque_b: cd.joint_torque(&p.ddq, &p.dq) - torque_c,
        torque_c,
        torque_d: damping.component_mul(&p.dq),
        wrench_a: cd.object.mass_matrix * (cd.body_jacobian * p.dq),
        wrench_b: cd.object_wrench(&p.ddq, &p.dq) - wrench_c,
        wrench_c,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ik::IkSettings;
    use crate::object::Cuboid;
    use crate::sim::{desired_trajectory, start_configuration, TrajectoryKind};

    /// tau(s, s-dot, s-ddot) and F_o from the coefficients equal the inverse dynamics and the
    /// object wrench of the joint motion (q' s-dot, q' s-ddot + q'' s-dot^2).
    #[test]
    fn coefficients_reproduce_the_dynamics_along_the_path() {
        let sys = TraySystem::iiwa14(Cuboid::paper()).unwrap();
        let kind = TrajectoryKind::Rectangle;
        let q0 = start_configuration(&sys, &kind).unwrap();
        let mut ws = sys.workspace();
        let start = sys.object_pose(&mut ws, &q0);
        let traj = desired_trajectory(&kind, &start, 1.0).unwrap();
        let path =
            JointPath::from_trajectory(&sys, &traj, &q0, 0.02, &IkSettings::default()).unwrap();
        let damping = sys.chain().damping();
        let dynamics = PathDynamics::new(&sys, &path, &damping).unwrap();
        for i in [3, 40, 111, 200] {
            let p = path.at_grid(i);
            let c = dynamics.at_grid(i);
            for (sd, sdd) in [(0.7, -2.0), (1.9, 0.3), (0.0, 1.0)] {
                let qd = p.dq * sd;
                let qdd = p.dq * sdd + p.ddq * (sd * sd);
                let st = sys.evaluate(&mut ws, &p.q, &qd).unwrap();
                let tau = st.combined.joint_torque(&qdd, &qd) + damping.component_mul(&qd);
                let w = st.combined.object_wrench(&qdd, &qd);
                assert!((c.torque(sd, sdd) - tau).amax() < 1e-9 * (1.0 + tau.amax()));
                assert!((c.wrench(sd, sdd) - w).amax() < 1e-9 * (1.0 + w.amax()));
            }
        }
        // Past the end the path is at rest at its end pose: only the static terms are left,
        // at any path speed (the path state may run past S).
        let end = dynamics.at_grid(path.len() - 1);
        let beyond = dynamics.sample(path.length() + 0.3);
        assert_eq!(beyond.torque(2.5, -4.0), end.torque_c);
        assert_eq!(beyond.wrench(2.5, -4.0), end.wrench_c);
        let before = dynamics.sample(-0.1);
        assert_eq!(before.torque(1.0, 1.0), dynamics.at_grid(0).torque_c);
    }
}

//! The plant: the full nonlinear arm + object dynamics, RK4 at the plant step.
//!
//! `M-tilde(q) q-ddot + C-tilde(q, q-dot) q-dot + n-tilde(q) + D q-dot = tau` with the
//! configuration-dependent matrices of eq. (2) evaluated at every RK4 stage (never frozen) and
//! the URDF's joint viscous damping D. The applied torque comes from the actuation mode:
//!
//! - torque mode: tau(t) = tau_k + u_k (t - t_k), the integrated jerk of eq. (9) with the MPC's
//!   input held over the control interval;
//! - position mode: a joint PD loop tracking the MPC's predicted q and q-dot as set points,
//!   as on the paper's robot, with the MPC's torque fed forward (it carries the gravity
//!   compensation) or, optionally, bare gravity compensation (see
//!   [`super::SimulationSettings::pd_feedforward`]).
//!
//! After every step the plant evaluates the object's motion for the slip check, the sliding
//! model and the F/T sensor.

use crate::controller::system::{JointVector, SystemError, SystemState, TraySystem, NQ};
use crate::robot::Workspace;

/// Joint PD gains of the position-controlled mode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PdGains {
    /// Proportional gains K_p (N m / rad).
    pub kp: JointVector,
    /// Derivative gains K_d (N m s / rad).
    pub kd: JointVector,
}

impl PdGains {
    /// Gains for natural frequency `omega` (rad/s) and damping ratio `zeta` per joint,
    /// scaled by the effective inertia m_i = 1 / (M-tilde^-1)_ii at `q` (what joint i feels
    /// with the others free): K_p = m_i omega^2, K_d = 2 zeta m_i omega. With M_ii instead
    /// the wrist joints, whose effective inertia is far below M_ii, would get a much higher
    /// bandwidth than asked for (and the 1 ms RK4 would go unstable).
    pub fn from_bandwidth(
        system: &TraySystem,
        q: &JointVector,
        omega: f64,
        zeta: f64,
    ) -> Result<Self, SystemError> {
        let mut ws = system.workspace();
        let st = system.evaluate(&mut ws, q, &JointVector::zeros())?;
        let m = st.combined.mass_matrix_inverse.diagonal().map(|v| 1.0 / v);
        Ok(Self {
            kp: m * (omega * omega),
            kd: m * (2.0 * zeta * omega),
        })
    }
}

/// The plant's state and its true model (which may differ from the controller's).
#[derive(Debug, Clone)]
pub struct Plant {
    system: TraySystem,
    damping: JointVector,
    ws: Workspace<NQ>,
    q: JointVector,
    qd: JointVector,
    time: f64,
}

impl Plant {
    /// A plant of `system` (its true object) at rest at `q0`.
    pub fn new(system: TraySystem, q0: JointVector) -> Self {
        let damping = system.chain().damping();
        let ws = system.workspace();
        Self {
            system,
            damping,
            ws,
            q: q0,
            qd: JointVector::zeros(),
            time: 0.0,
        }
    }

    /// The plant's true model.
    pub fn system(&self) -> &TraySystem {
        &self.system
    }

    /// Joint positions (rad).
    pub fn q(&self) -> &JointVector {
        &self.q
    }

    /// Joint velocities (rad/s).
    pub fn qd(&self) -> &JointVector {
        &self.qd
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Scratch workspace of the plant's model.
    pub fn workspace(&mut self) -> &mut Workspace<NQ> {
        &mut self.ws
    }

    /// Joint accelerations under `tau` at the current state, with the evaluated model.
    pub fn acceleration(
        &mut self,
        tau: &JointVector,
    ) -> Result<(JointVector, SystemState), SystemError> {
        let st = self.system.evaluate(&mut self.ws, &self.q, &self.qd)?;
        let qdd = st
            .combined
            .joint_acceleration(&(tau - self.damping.component_mul(&self.qd)), &self.qd);
        Ok((qdd, st))
    }

    /// One RK4 step of length `h` (s). `torque(s, q, q-dot, state)` gives the applied torque
    /// at `s` in `[0, h]` into the step for the stage's state and evaluated model.
    pub fn step(
        &mut self,
        h: f64,
        mut torque: impl FnMut(f64, &JointVector, &JointVector, &SystemState) -> JointVector,
    ) -> Result<(), SystemError> {
        let mut deriv = |s: f64, q: &JointVector, qd: &JointVector, ws: &mut Workspace<NQ>| {
            let st = self.system.evaluate(ws, q, qd)?;
            let tau = torque(s, q, qd, &st);
            let qdd = st
                .combined
                .joint_acceleration(&(tau - self.damping.component_mul(qd)), qd);
            Ok::<_, SystemError>((*qd, qdd))
        };
        let (q, qd) = (self.q, self.qd);
        let ws = &mut self.ws;
        let (k1q, k1v) = deriv(0.0, &q, &qd, ws)?;
        let (k2q, k2v) = deriv(0.5 * h, &(q + k1q * (0.5 * h)), &(qd + k1v * (0.5 * h)), ws)?;
        let (k3q, k3v) = deriv(0.5 * h, &(q + k2q * (0.5 * h)), &(qd + k2v * (0.5 * h)), ws)?;
        let (k4q, k4v) = deriv(h, &(q + k3q * h), &(qd + k3v * h), ws)?;
        self.q = q + (k1q + k2q * 2.0 + k3q * 2.0 + k4q) * (h / 6.0);
        self.qd = qd + (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * (h / 6.0);
        self.time += h;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::object::Cuboid;

    /// Gravity compensation holds the arm still; without it the arm falls and the energy
    /// balance (kinetic + potential + dissipated) is kept by the RK4 integration.
    #[test]
    fn gravity_compensation_holds_and_free_fall_conserves_energy() {
        let sys = TraySystem::iiwa14(Cuboid::paper()).unwrap();
        let q0 = JointVector::from_column_slice(&crate::ik::START_CONFIGURATION);
        let mut plant = Plant::new(sys.clone(), q0);
        for _ in 0..200 {
            plant
                .step(1e-3, |_, _, _, st| st.combined.gravity_vector)
                .unwrap();
        }
        assert!((plant.q() - q0).amax() < 1e-9 && plant.qd().amax() < 1e-9);

        // Free motion under gravity with damping: E(t) + dissipated = E(0).
        let mut plant = Plant::new(sys.clone(), q0);
        let energy = |p: &mut Plant| {
            let (q, qd) = (*p.q(), *p.qd());
            let st = p.system.evaluate(&mut p.ws, &q, &qd).unwrap();
            // Potential: integrate n-tilde along a straight line from a reference pose.
            let kinetic = 0.5 * qd.dot(&(st.combined.mass_matrix * qd));
            let mut pot = 0.0;
            let steps = 200;
            for k in 0..steps {
                let qs = q0 + (q - q0) * ((k as f64 + 0.5) / steps as f64);
                let g = p
                    .system
                    .evaluate(&mut p.ws, &qs, &JointVector::zeros())
                    .unwrap();
                pot += g.combined.gravity_vector.dot(&((q - q0) / steps as f64));
            }
            kinetic + pot
        };
        let e0 = energy(&mut plant);
        let mut dissipated = 0.0;
        let d = sys.chain().damping();
        for _ in 0..300 {
            let qd = *plant.qd();
            plant.step(1e-3, |_, _, _, _| JointVector::zeros()).unwrap();
            let qd1 = *plant.qd();
            dissipated +=
                0.5 * (qd.component_mul(&d).dot(&qd) + qd1.component_mul(&d).dot(&qd1)) * 1e-3;
        }
        assert!(plant.qd().amax() > 0.1, "the arm must fall");
        let e1 = energy(&mut plant);
        assert!(
            (e1 + dissipated - e0).abs() < 1e-3 * (1.0 + dissipated),
            "{e0} {e1} {dissipated}"
        );
    }
}

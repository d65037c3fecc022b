//! The OCP parameters p = (Minv_tilde, C_tilde, n_tilde, W_u, W_tau, w_0, W_qd, J_tilt) from
//! a state.
//!
//! The paper's choice (section II.B): all matrices of (2) and (8) are computed from the
//! measured `(q, q-dot)` at every control step and held constant over the horizon. The
//! stage-varying option evaluates the same function at each stage's predicted `(q, q-dot)`.
//! W_u = (G F-hat)^+ A, W_tau = (G F-hat)^+ B, w_0 = (G F-hat)^+ C, with the pseudo-inverse
//! of the controller's contact model (its friction pyramids use mu_ctrl = factor * mu).

use nalgebra::{SMatrix, Vector3};

use super::ocp::{param_offsets as off, N_LAMBDA};
use super::settings::{ContactRates, ControllerSettings, TrayOrientation};
use super::system::{JointVector, SystemError, SystemState, TraySystem, NQ};
use crate::object::{ContactModel, PaperContactModel};

/// Computes the flat parameter vector of the tray OCP; holds the controller's contact model.
///
/// No heap: the contact model is a fixed-size value.
#[derive(Debug, Clone)]
pub struct ParameterBuilder {
    contacts: PaperContactModel,
    rates: ContactRates,
    damping: JointVector,
    orientation: TrayOrientation,
}

impl ParameterBuilder {
    /// The builder for `system` with the controller's friction factor, contact-rate choice
    /// and damping compensation from `settings`.
    pub fn new(system: &TraySystem, settings: &ControllerSettings) -> Result<Self, SystemError> {
        let cuboid = system.cuboid();
        let mu_ctrl = cuboid.friction_coefficient() * settings.friction_factor;
        let contacts = ContactModel::from_points(cuboid.contact_points(), mu_ctrl)?;
        let damping = if settings.compensate_damping {
            system.chain().damping()
        } else {
            JointVector::zeros()
        };
        Ok(Self {
            contacts,
            rates: settings.contact_rates,
            damping,
            orientation: settings.orientation,
        })
    }

    /// The controller's contact model (mu_ctrl, F-hat, G, (G F-hat)^+).
    pub fn contacts(&self) -> &PaperContactModel {
        &self.contacts
    }

    /// The joint viscous damping the prediction includes (zero when not compensated).
    pub fn damping(&self) -> &JointVector {
        &self.damping
    }

    /// N_qd (6 x 7): n_o-dot = N_qd q-dot, the rate of the object's gravity wrench in {O}
    /// as the tray turns: n_o = (-m R^T g, 0), d/dt R^T g = -\[omega_o\]x R^T g, so
    /// n_o-dot = (-m \[R^T g\]x J_o,omega q-dot, 0) with the body Jacobian's angular rows.
    pub fn gravity_turn_rate(&self, state: &SystemState) -> SMatrix<f64, 6, NQ> {
        let n_o = &state.combined.object.gravity_vector;
        // -m R^T g = first three rows of n_o.
        let m_rtg = -Vector3::new(n_o[0], n_o[1], n_o[2]);
        let j_w = state.combined.body_jacobian.fixed_rows::<3>(3);
        let mut out = SMatrix::<f64, 6, NQ>::zeros();
        out.fixed_rows_mut::<3>(0)
            .copy_from(&(-(m_rtg.cross_matrix() * j_w)));
        out
    }

    /// Writes the matrices of p(q, q-dot) into `out`, the parameter vector up to its path
    /// reference block (row-major blocks at [`off`]). Allocation-free.
    pub fn fill(&self, state: &SystemState, qd: &JointVector, out: &mut [f64; off::REFERENCE]) {
        let cd = &state.combined;
        let rates = match self.rates {
            ContactRates::Derived => cd.contact_rate_matrices_derived(qd),
            ContactRates::Printed => cd.contact_rate_matrices_printed(),
        };
        let pinv = self.contacts.grasp_edges_pinv();
        let w_u = pinv * rates.a;
        let w_tau = pinv * rates.b;
        let w_0 = pinv * rates.c;
        let w_qd = pinv * self.gravity_turn_rate(state);
        for i in 0..NQ {
            for j in 0..NQ {
                out[off::MINV + i * NQ + j] = cd.mass_matrix_inverse[(i, j)];
                let d = if i == j { self.damping[i] } else { 0.0 };
                out[off::C + i * NQ + j] = cd.coriolis_matrix[(i, j)] + d;
            }
            out[off::N + i] = cd.gravity_vector[i];
        }
        for i in 0..N_LAMBDA {
            for j in 0..NQ {
                out[off::W_U + i * NQ + j] = w_u[(i, j)];
                out[off::W_TAU + i * NQ + j] = w_tau[(i, j)];
            }
            out[off::W_0 + i] = w_0[i];
            for j in 0..NQ {
                out[off::W_QD + i * NQ + j] = w_qd[(i, j)];
            }
        }
        for r in 0..2 {
            for j in 0..NQ {
                out[off::J_TILT + r * NQ + j] = state.frame.jacobian[(3 + r, j)];
            }
        }
    }
}

impl ParameterBuilder {
    /// Writes the reduced OCP's parameters p(q, q-dot) into `out`, the blocks every reduced
    /// model shares, up to H_x (row-major blocks at
    /// [`super::ocp_reduced::param_offsets`]), with the offset d = 0 (the MPC sets it from
    /// the measurement) and the next-stage rows left as they are (the MPC writes them). L_tau = (G F-hat)^+ A, L_qd = (G F-hat)^+ K with
    /// K = M_o J_o-dot + C_o J_o - A (C-tilde + D), L_q = (G F-hat)^+ N_qd,
    /// l_0 = (G F-hat)^+ (n_o - A n-tilde - N_qd q) (see [`super::ocp_reduced`]).
    /// Allocation-free.
    pub fn fill_reduced(
        &self,
        state: &SystemState,
        q: &JointVector,
        out: &mut [f64; super::ocp_reduced::param_offsets::H_X],
    ) {
        use super::ocp_reduced::param_offsets as roff;
        let cd = &state.combined;
        let mo = &cd.object.mass_matrix;
        let a = mo * cd.body_jacobian * cd.mass_matrix_inverse;
        let c_damped = cd.coriolis_matrix + SMatrix::<f64, NQ, NQ>::from_diagonal(&self.damping);
        let k =
            mo * cd.body_jacobian_dot + cd.object.coriolis_matrix * cd.body_jacobian - a * c_damped;
        let n_qd = self.gravity_turn_rate(state);
        let f_0 = cd.object.gravity_vector - a * cd.gravity_vector - n_qd * q;
        let pinv = self.contacts.grasp_edges_pinv();
        let (l_tau, l_qd, l_q, l_0) = (pinv * a, pinv * k, pinv * n_qd, pinv * f_0);
        for i in 0..NQ {
            for j in 0..NQ {
                out[roff::MINV + i * NQ + j] = cd.mass_matrix_inverse[(i, j)];
                out[roff::C + i * NQ + j] = c_damped[(i, j)];
            }
            out[roff::N + i] = cd.gravity_vector[i];
        }
        for i in 0..N_LAMBDA {
            for j in 0..NQ {
                out[roff::L_TAU + i * NQ + j] = l_tau[(i, j)];
                out[roff::L_Q + i * NQ + j] = l_q[(i, j)];
                out[roff::L_QD + i * NQ + j] = l_qd[(i, j)];
            }
            out[roff::L_0 + i] = l_0[i];
            out[roff::LAMBDA_OFFSET + i] = 0.0;
        }
        for r in 0..2 {
            for j in 0..NQ {
                out[roff::J_TILT + r * NQ + j] = state.frame.jacobian[(3 + r, j)];
            }
        }
        let (t, tv) = self.tracking_metrics(state);
        for i in 0..NQ {
            for j in 0..NQ {
                out[roff::TASK + i * NQ + j] = t[(i, j)];
                out[roff::TASK_RATE + i * NQ + j] = tv[(i, j)];
            }
        }
    }

    /// The metrics (T, T_v) of the reduced OCP's joint-space tracking rows T (q - q*) and
    /// T_v (q-dot - q-dot*): identities on a level tray; while tilting, the upper Cholesky
    /// factors of J_p' J_p / l^2 + j_z' j_z + n n' + eps I with eps = `joint_weight` for T
    /// and `rate_weight` for T_v (see [`super::settings::TiltSettings`]; n the unit vector of
    /// the object frame Jacobian's null space, the arm's self-motion, weighted as a joint),
    /// so that |T e|^2 weighs the object's position, the tray's yaw and the self-motion and
    /// leaves the tilt nearly free, and |T_v e-dot|^2 damps the tilt rates as well.
    /// Allocation-free.
    pub fn tracking_metrics(
        &self,
        state: &SystemState,
    ) -> (SMatrix<f64, NQ, NQ>, SMatrix<f64, NQ, NQ>) {
        match &self.orientation {
            TrayOrientation::Level => (SMatrix::identity(), SMatrix::identity()),
            TrayOrientation::Tilting(t) => {
                let j = &state.frame.jacobian;
                let jp = j.fixed_rows::<3>(0);
                let jz = j.fixed_rows::<1>(5);
                let jtj = j.transpose() * j;
                let eig = jtj.symmetric_eigen();
                let (imin, _) = eig.eigenvalues.argmin();
                let n = eig.eigenvectors.column(imin);
                let task = jp.transpose() * jp / (t.task_length * t.task_length)
                    + jz.transpose() * jz
                    + n * n.transpose();
                // Positive definite by construction (eps > 0, validated).
                let factor =
                    |eps: f64| match (task + SMatrix::<f64, NQ, NQ>::identity() * eps).cholesky() {
                        Some(c) => c.l().transpose(),
                        None => SMatrix::identity(),
                    };
                (factor(t.joint_weight), factor(t.rate_weight))
            }
        }
    }
}

/// Adds `d` I to T' T and `d_v` I to T_v' T_v (nothing where negative) in one stage's
/// parameters `p` (the reduced OCP's tracking metrics of [`ParameterBuilder::tracking_metrics`],
/// upper Cholesky factors) and writes
/// the new factors back: the metric's joint-space part eps becomes eps + d. Allocation-free.
pub(super) fn stiffen_tracking_metrics(p: &mut [f64], d: f64, d_v: f64) {
    use super::ocp_reduced::param_offsets::{TASK, TASK_RATE};
    use nalgebra::SMatrix;
    for (at, add) in [(TASK, d), (TASK_RATE, d_v)] {
        let t = SMatrix::<f64, NQ, NQ>::from_row_slice(&p[at..at + NQ * NQ]);
        let m = t.transpose() * t + SMatrix::<f64, NQ, NQ>::identity() * add.max(0.0);
        if let Some(c) = m.cholesky() {
            let u = c.l().transpose();
            for i in 0..NQ {
                for j in 0..NQ {
                    p[at + i * NQ + j] = u[(i, j)];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::ocp::{tray, LAMBDA, NP, NU, NX, QD, TAU};
    use super::*;
    use crate::object::Cuboid;

    /// The OCP's q-ddot and Lambda-dot with these parameters equal the combined dynamics'
    /// forward dynamics (with damping) and (G F-hat)^+ (A tau-dot + B tau + C).
    /// N_qd q-dot is the time derivative of n_o along a motion (central differences).
    #[test]
    fn gravity_turn_rate_is_the_derivative_of_the_gravity_wrench() {
        let sys = TraySystem::iiwa14(Cuboid::paper()).unwrap();
        let b = ParameterBuilder::new(&sys, &ControllerSettings::default()).unwrap();
        let mut ws = sys.workspace();
        let q = JointVector::from_column_slice(&crate::ik::START_CONFIGURATION);
        let qd = JointVector::from_fn(|i, _| 0.4 * (i as f64 + 0.5).cos());
        let st = sys.evaluate(&mut ws, &q, &qd).unwrap();
        let h = 1e-6;
        let n_at = |t: f64, ws: &mut crate::robot::Workspace<NQ>| {
            sys.evaluate(ws, &(q + qd * t), &qd)
                .unwrap()
                .combined
                .object
                .gravity_vector
        };
        let fd = (n_at(h, &mut ws) - n_at(-h, &mut ws)) / (2.0 * h);
        let rate = b.gravity_turn_rate(&st) * qd;
        assert!((fd - rate).norm() < 1e-6, "{fd:?} vs {rate:?}");
        assert!(rate.norm() > 1e-3, "the test motion must turn the tray");
    }

    #[test]
    fn parameters_reproduce_the_combined_dynamics() {
        let sys = TraySystem::iiwa14(Cuboid::paper()).unwrap();
        let settings = ControllerSettings::default();
        let b = ParameterBuilder::new(&sys, &settings).unwrap();
        let mut ws = sys.workspace();
        let q = JointVector::from_column_slice(&crate::ik::START_CONFIGURATION);
        let qd = JointVector::from_fn(|i, _| 0.1 * (i as f64 + 1.0).sin());
        let st = sys.evaluate(&mut ws, &q, &qd).unwrap();
        let mut p = [0.0; NP];
        b.fill(&st, &qd, (&mut p[..off::REFERENCE]).try_into().unwrap());
        let tau = st.combined.gravity_vector + JointVector::repeat(1.5);
        let tau_dot = JointVector::from_fn(|i, _| 10.0 * (i as f64).cos());
        let mut x = [0.0; NX];
        for i in 0..NQ {
            x[TAU + i] = tau[i];
            x[super::super::ocp::Q + i] = q[i];
            x[QD + i] = qd[i];
        }
        let mut u = [0.0; NU];
        u[..NQ].copy_from_slice(tau_dot.as_slice());
        let f = tray::dynamics(
            &tray::State::from_array(&x),
            &tray::Input::from_array(&u),
            &tray::Params::from_array(&p),
        )
        .to_array();
        let damping = sys.chain().damping();
        let qdd = st
            .combined
            .joint_acceleration(&(tau - damping.component_mul(&qd)), &qd);
        for i in 0..NQ {
            assert!((f[QD + i] - qdd[i]).abs() < 1e-9 * (1.0 + qdd[i].abs()));
        }
        let rates = st.combined.contact_rate_matrices_derived(&qd);
        let ld = rates.lambda_rate(b.contacts(), &tau_dot, &tau)
            + b.contacts().grasp_edges_pinv() * (b.gravity_turn_rate(&st) * qd);
        for i in 0..N_LAMBDA {
            assert!((f[LAMBDA + i] - ld[i]).abs() < 1e-9 * (1.0 + ld[i].abs()));
        }
    }

    /// The stiffened factors are the Cholesky factors of T' T + d I, upper triangular; a
    /// negative d leaves the metric as it is.
    #[test]
    fn stiffened_metrics_add_to_the_joint_space_part() {
        use super::super::ocp_reduced::param_offsets::{TASK, TASK_RATE};
        let a = SMatrix::<f64, NQ, NQ>::from_fn(|i, j| ((i * 7 + j) as f64 * 0.37).sin());
        let m = a.transpose() * a + SMatrix::<f64, NQ, NQ>::identity() * 1e-2;
        let t = m.cholesky().unwrap().l().transpose();
        let mut p = vec![0.0; super::super::ocp_reduced::NP];
        for i in 0..NQ {
            for j in 0..NQ {
                p[TASK + i * NQ + j] = t[(i, j)];
                p[TASK_RATE + i * NQ + j] = t[(i, j)];
            }
        }
        stiffen_tracking_metrics(&mut p, 0.09, -1.0);
        let u = SMatrix::<f64, NQ, NQ>::from_row_slice(&p[TASK..TASK + NQ * NQ]);
        let want = m + SMatrix::<f64, NQ, NQ>::identity() * 0.09;
        assert!((u.transpose() * u - want).amax() < 1e-12);
        assert!((0..NQ).all(|i| (0..i).all(|j| u[(i, j)] == 0.0)));
        let v = SMatrix::<f64, NQ, NQ>::from_row_slice(&p[TASK_RATE..TASK_RATE + NQ * NQ]);
        assert!((v.transpose() * v - m).amax() < 1e-12);
    }
}

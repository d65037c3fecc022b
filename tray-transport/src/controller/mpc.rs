//! The tray MPC: SQP-RTI on the `#[ocp]` model with the paper's parameters, references,
//! bounds and the soft non-sliding constraint.

use ocp_runtime::integrator::AffineErk;
use ocp_runtime::qp::{OcpQp, QpSolver};
use ocp_runtime::sqp_rti::{ConstraintRow, SoftConstraint};
use ocp_runtime::{Erk, SqpRti, SqpSettings, SqpStatus};

use super::ocp::{
    param_offsets, tray, LAMBDA, NP, NU, NX, NY, NYN, N_LAMBDA, Q, QD, TAU, TILT, TILT_TERMINAL,
};
use super::params::ParameterBuilder;
use super::reference::StateReference;
use super::settings::{ControllerSettings, ParameterMode, SettingsError};
use super::system::{JointVector, SystemError, TraySystem, NQ};
use crate::robot::Workspace;

/// The generated model of the tray OCP.
pub type TrayModel = tray::Model;

/// The tray OCP's discretisation: RK4 with the Jacobian cache of [`AffineErk`]. The
/// dynamics (7) are affine in `(x, u)` for frozen parameters, so with the paper's
/// parameters held over the horizon one sensitivity integration serves all N stages.
pub type TrayDynamics = AffineErk<TrayModel>;

/// Why the MPC could not be built or could not run a step.
#[derive(Debug, thiserror::Error)]
pub enum MpcError {
    /// A controller setting is out of range.
    #[error(transparent)]
    Settings(#[from] SettingsError),
    /// The robot/object model failed.
    #[error(transparent)]
    System(#[from] SystemError),
    /// The SQP solver rejected its data or setup.
    #[error("SQP-RTI: {0}")]
    Solver(#[from] ocp_runtime::Error),
}

/// What one MPC step gives the plant and the log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MpcStep {
    /// u_0 = tau-dot to apply over the next interval (N m/s).
    pub tau_dot: JointVector,
    /// How the SQP-RTI call ended.
    pub status: SqpStatus,
    /// Wall time of prepare + feedback (s).
    pub solve_time: f64,
    /// QP iterations.
    pub qp_iterations: usize,
    /// Largest slack of the soft Lambda >= 0 rows in this solve (N).
    pub slack: f64,
}

/// The model-predictive non-sliding manipulation controller of section II.B.
///
/// Construction allocates the solver (plan, QP, workspaces) and nothing else; [`Self::step`]
/// allocates nothing itself (the QP backend aside: the Riccati IPM does not allocate,
/// Clarabel does).
pub struct TrayMpc<QS: QpSolver> {
    sqp: SqpRti<TrayModel, TrayDynamics, QS>,
    settings: ControllerSettings,
    system: TraySystem,
    params: ParameterBuilder,
    reference: StateReference,
    ws: Workspace<NQ>,
    p: [f64; NP],
    y_ref: [f64; NY],
    y_ref_n: [f64; NYN],
}

impl<QS: QpSolver> TrayMpc<QS> {
    /// The MPC for `system` (the controller's model of robot and object) tracking
    /// `reference`, with `make_qp` building the QP backend for the solver's QP.
    ///
    /// Sets the weights, the bounds (q, tau from the URDF, q-dot from node
    /// `settings.velocity_bound_first_stage` on, tau-dot from
    /// `settings.torque_rate_time`, Lambda >= `settings.lambda_margin` soft when
    /// `settings.non_sliding`).
    pub fn new<E: std::fmt::Display>(
        system: TraySystem,
        params: ParameterBuilder,
        reference: StateReference,
        settings: ControllerSettings,
        make_qp: impl FnOnce(&OcpQp) -> Result<QS, E>,
    ) -> Result<Self, MpcError> {
        settings.validate()?;
        let soft: Vec<SoftConstraint> = if settings.non_sliding {
            (0..N_LAMBDA)
                .map(|i| {
                    SoftConstraint::new(
                        ConstraintRow::State(LAMBDA + i),
                        settings.lambda_slack_l1,
                        settings.lambda_slack_l2,
                    )
                })
                .collect()
        } else {
            Vec::new()
        };
        let erk = AffineErk::new(Erk::rk4(settings.dt, settings.integrator_steps)?);
        let mut sqp = SqpRti::new(
            tray::Model,
            erk,
            settings.horizon,
            &soft,
            SqpSettings::default(),
            make_qp,
        )?;
        let w = &settings.weights;
        let mut wd = [0.0; NY];
        for i in 0..NQ {
            wd[TAU + i] = w.tau;
            wd[Q + i] = w.q;
            wd[QD + i] = w.qd;
            wd[NX + i] = w.tau_dot;
        }
        for i in 0..N_LAMBDA {
            wd[LAMBDA + i] = w.lambda;
        }
        wd[TILT] = w.tilt;
        wd[TILT + 1] = w.tilt;
        sqp.set_weight_diag_all(&wd)?;
        let mut wn = [0.0; NYN];
        for (i, v) in wn[..NX].iter_mut().enumerate() {
            *v = wd[i] * w.terminal_factor;
        }
        wn[TILT_TERMINAL] = w.tilt * w.terminal_factor;
        wn[TILT_TERMINAL + 1] = w.tilt * w.terminal_factor;
        sqp.set_terminal_weight_diag(&wn)?;
        let chain = system.chain();
        let (mut lb, mut ub) = ([0.0; NX], [0.0; NX]);
        let (lo, hi) = (chain.position_lower_limits(), chain.position_upper_limits());
        let (vel, eff) = (chain.velocity_limits(), chain.effort_limits());
        for i in 0..NQ {
            lb[TAU + i] = -eff[i];
            ub[TAU + i] = eff[i];
            lb[Q + i] = lo[i];
            ub[Q + i] = hi[i];
            lb[QD + i] = -vel[i] * settings.velocity_limit_fraction;
            ub[QD + i] = vel[i] * settings.velocity_limit_fraction;
        }
        for i in 0..N_LAMBDA {
            lb[LAMBDA + i] = if settings.non_sliding {
                settings.lambda_margin
            } else {
                f64::NEG_INFINITY
            };
            ub[LAMBDA + i] = f64::INFINITY;
        }
        sqp.set_state_bounds_all(&lb, &ub)?;
        // q-dot free before `velocity_bound_first_stage` (see its docs).
        for i in 0..NQ {
            lb[QD + i] = f64::NEG_INFINITY;
            ub[QD + i] = f64::INFINITY;
        }
        for k in 1..settings.velocity_bound_first_stage {
            sqp.set_state_bounds(k, &lb, &ub)?;
        }
        let rate: [f64; NU] = std::array::from_fn(|i| eff[i] / settings.torque_rate_time);
        let neg: [f64; NU] = rate.map(|r| -r);
        sqp.set_input_bounds_all(&neg, &rate)?;
        let ws = system.workspace();
        Ok(Self {
            sqp,
            settings,
            system,
            params,
            reference,
            ws,
            p: [0.0; NP],
            y_ref: [0.0; NY],
            y_ref_n: [0.0; NYN],
        })
    }

    /// The settings.
    pub fn settings(&self) -> &ControllerSettings {
        &self.settings
    }

    /// The controller's contact model and parameter builder.
    pub fn parameters(&self) -> &ParameterBuilder {
        &self.params
    }

    /// The reference x* table.
    pub fn reference(&self) -> &StateReference {
        &self.reference
    }

    /// The underlying SQP-RTI solver (plan, stats).
    pub fn solver(&self) -> &SqpRti<TrayModel, TrayDynamics, QS> {
        &self.sqp
    }

    /// Predicted state at stage `k` (`0..=N`) of the latest plan.
    pub fn predicted_state(&self, k: usize) -> &[f64] {
        self.sqp.state_plan(k.min(self.settings.horizon))
    }

    /// Initialises the plan: x_k = x*_{i0 + k} of the reference, u = 0.
    pub fn initialize(&mut self, x0: &[f64; NX], i0: usize) -> Result<(), MpcError> {
        self.sqp.initialize(x0, &[0.0; NU])?;
        for k in 1..=self.settings.horizon {
            let xr = *self.reference.at(i0 + k);
            self.sqp.set_state_guess(k, &xr)?;
        }
        Ok(())
    }

    /// Sets the parameters (the current `self.p`) and the reference of stage `k` for the
    /// step at grid index `i`: y_ref = (x*_{i+k}, 0, J_tilt q*_{i+k}).
    fn set_stage(&mut self, k: usize, i: usize) -> Result<(), MpcError> {
        let n = self.settings.horizon;
        self.sqp.set_params(k, &self.p)?;
        let xr = self.reference.at(i + k);
        let mut tilt = [0.0; 2];
        for (r, t) in tilt.iter_mut().enumerate() {
            let row = &self.p[param_offsets::J_TILT + r * NQ..param_offsets::J_TILT + (r + 1) * NQ];
            *t = row.iter().zip(&xr[Q..Q + NQ]).map(|(a, b)| a * b).sum();
        }
        if k < n {
            self.y_ref[..NX].copy_from_slice(xr);
            self.y_ref[TILT..TILT + 2].copy_from_slice(&tilt);
            self.sqp.set_reference(k, &self.y_ref)?;
        } else {
            self.y_ref_n[..NX].copy_from_slice(xr);
            self.y_ref_n[TILT_TERMINAL..TILT_TERMINAL + 2].copy_from_slice(&tilt);
            self.sqp.set_terminal_reference(&self.y_ref_n)?;
        }
        Ok(())
    }

    /// One control step at grid index `i` with the measured extended state `x0`
    /// (tau, q, q-dot, Lambda): parameters, references, SQP-RTI prepare + feedback.
    ///
    /// Allocation-free itself.
    pub fn step(&mut self, i: usize, x0: &[f64; NX]) -> Result<MpcStep, MpcError> {
        let n = self.settings.horizon;
        let q = JointVector::from_column_slice(&x0[Q..Q + NQ]);
        let qd = JointVector::from_column_slice(&x0[QD..QD + NQ]);
        let st = self.system.evaluate(&mut self.ws, &q, &qd)?;
        self.params.fill(&st, &qd, &mut self.p);
        let held = self.settings.parameter_mode == ParameterMode::HeldOverHorizon;
        self.set_stage(0, i)?;
        for k in 1..=n {
            if !held {
                // The plan before the shift: its stage k + 1 becomes stage k.
                let xk = self.sqp.state_plan((k + 1).min(n));
                let qk = JointVector::from_column_slice(&xk[Q..Q + NQ]);
                let qdk = JointVector::from_column_slice(&xk[QD..QD + NQ]);
                let stk = self.system.evaluate(&mut self.ws, &qk, &qdk)?;
                self.params.fill(&stk, &qdk, &mut self.p);
            }
            self.set_stage(k, i)?;
        }
        let out = self.sqp.step(x0)?;
        let tau_dot = JointVector::from_column_slice(out.u0);
        let status = out.status;
        let stats = self.sqp.stats();
        Ok(MpcStep {
            tau_dot,
            status,
            solve_time: stats.time_prepare + stats.time_feedback,
            qp_iterations: stats.qp_iterations,
            slack: stats.max_slack,
        })
    }
}

#[cfg(test)]
mod tests {
    use ocp_runtime::DiscreteDynamics;

    use super::super::ocp::{NP, NU, NX, Q, QD, TAU};
    use super::*;
    use crate::object::Cuboid;

    /// The tray dynamics are affine in (x, u) at frozen parameters, so the cached RK4
    /// Jacobians of [`TrayDynamics`] equal the plain RK4 ones at any other (x, u), and the
    /// cache runs one sensitivity integration for a repeated p and one more for a new p.
    #[test]
    fn cached_sensitivities_equal_plain_rk4_for_the_tray_model() {
        let sys = TraySystem::iiwa14(Cuboid::paper()).unwrap();
        let settings = ControllerSettings::default();
        let b = ParameterBuilder::new(&sys, &settings).unwrap();
        let mut ws = sys.workspace();
        let q = JointVector::from_column_slice(&crate::ik::START_CONFIGURATION);
        let qd = JointVector::from_fn(|i, _| 0.3 * (i as f64 + 1.0).sin());
        let st = sys.evaluate(&mut ws, &q, &qd).unwrap();
        let mut p = [0.0; NP];
        b.fill(&st, &qd, &mut p);
        let point = |s: f64| {
            let mut x = [0.0; NX];
            for i in 0..NQ {
                x[TAU + i] = st.combined.gravity_vector[i] + s * (i as f64).cos();
                x[Q + i] = q[i] + 0.1 * s;
                x[QD + i] = qd[i] * (1.0 - s);
            }
            for (i, l) in x[LAMBDA..].iter_mut().enumerate() {
                *l = 2.0 + s * i as f64;
            }
            let u: [f64; NU] = std::array::from_fn(|i| 50.0 * s * (i as f64 + 0.5).sin());
            (x, u)
        };
        let ((x1, u1), (x2, u2)) = (point(0.0), point(1.0));
        let erk = Erk::<TrayModel>::rk4(settings.dt, 1).unwrap();
        let mut cached = AffineErk::new(erk.clone());
        let defect = cached.affinity_defect(&tray::Model, &x1, &u1, &x2, &u2, &p);
        assert!(
            defect < 1e-12,
            "tray dynamics not affine in (x, u): {defect:e}"
        );

        let mut plain = erk;
        let (mut f_ref, mut ax_ref, mut bu_ref) = ([0.0; NX], [0.0; NX * NX], [0.0; NX * NU]);
        let (mut f, mut ax, mut bu) = ([0.0; NX], [0.0; NX * NX], [0.0; NX * NU]);
        cached.simulate_with_sensitivities(&tray::Model, &x1, &u1, &p, &mut f, &mut ax, &mut bu);
        cached.simulate_with_sensitivities(&tray::Model, &x2, &u2, &p, &mut f, &mut ax, &mut bu);
        assert_eq!(cached.sensitivity_evaluations(), 1);
        plain.simulate_with_sensitivities(
            &tray::Model,
            &x2,
            &u2,
            &p,
            &mut f_ref,
            &mut ax_ref,
            &mut bu_ref,
        );
        assert_eq!(f, f_ref, "F is always integrated, never extrapolated");
        let rel = |a: &[f64], b: &[f64]| {
            a.iter()
                .zip(b)
                .map(|(x, y)| (x - y).abs() / (1.0 + y.abs()))
                .fold(0.0, f64::max)
        };
        assert!(rel(&ax, &ax_ref) < 1e-12 && rel(&bu, &bu_ref) < 1e-12);
        p[0] *= 1.5;
        cached.simulate_with_sensitivities(&tray::Model, &x2, &u2, &p, &mut f, &mut ax, &mut bu);
        assert_eq!(cached.sensitivity_evaluations(), 2, "a new p recomputes");
        plain.simulate_with_sensitivities(
            &tray::Model,
            &x2,
            &u2,
            &p,
            &mut f_ref,
            &mut ax_ref,
            &mut bu_ref,
        );
        assert_eq!(ax, ax_ref);
        assert_eq!(bu, bu_ref);
    }
}

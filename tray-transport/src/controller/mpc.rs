//! The tray MPC: SQP-RTI on the `#[ocp]` model with the paper's parameters, references,
//! bounds and the soft non-sliding constraint, in either formulation
//! ([`Formulation::Paper`]: the 37-state OCP of [`super::ocp`]; [`Formulation::Reduced`]:
//! the 21-state OCP of [`super::ocp_reduced`] with Lambda(x) >= 0 as general constraints).

use ocp_runtime::integrator::AffineErk;
use ocp_runtime::qp::{OcpQp, QpSolver};
use ocp_runtime::sqp_rti::{ConstraintRow, SoftConstraint};
use ocp_runtime::{DiscreteDynamics, Erk, SqpRti, SqpSettings, SqpStats, SqpStatus};

use super::ocp::{tray, LAMBDA, NU, NX, NY, NYN, N_LAMBDA, Q, QD, TAU, TILT, TILT_TERMINAL};
use super::ocp_reduced::{self, tray_reduced};
use super::params::ParameterBuilder;
use super::reference::StateReference;
use super::settings::{ControllerSettings, Formulation, ParameterMode, SettingsError};
use super::system::{JointVector, SystemError, TraySystem, NQ};
use crate::robot::Workspace;

/// The generated model of the tray OCP (the paper's formulation).
pub type TrayModel = tray::Model;

/// The tray OCP's discretisation: RK4 with the Jacobian cache of [`AffineErk`]. The
/// dynamics (7) are affine in `(x, u)` for frozen parameters, so with the paper's
/// parameters held over the horizon one sensitivity integration serves all N stages.
pub type TrayDynamics = AffineErk<TrayModel>;

/// The generated model of the reduced tray OCP (21 states).
pub type ReducedModel = tray_reduced::Model;

/// The reduced OCP's discretisation (RK4 with the Jacobian cache; affine in `(x, u)` too).
pub type ReducedDynamics = AffineErk<ReducedModel>;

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

/// The reduced formulation's discretised dynamics at one stage's parameters, for the
/// next-stage constraint rows Lambda(x_{k+1}) = L' (A_d x_k + B_d u_k + c_d) + l'.
struct NextStage {
    erk: Erk<ReducedModel>,
    /// c_d = F(0, 0) (NX).
    c_d: [f64; ocp_reduced::NX],
    /// A_d (NX x NX, row-major).
    a_d: [f64; ocp_reduced::NX * ocp_reduced::NX],
    /// B_d (NX x NU, row-major).
    b_d: [f64; ocp_reduced::NX * NU],
}

impl NextStage {
    /// Writes the constraint rows of stage `k` into `p[k]` from its dynamics and the map of
    /// stage `next` (stage-major `p`, `np` each).
    fn write(&mut self, p: &mut [f64], np: usize, k: usize, next: usize) {
        let (l, c) = ocp_reduced::lambda_map(&p[next * np..(next + 1) * np]);
        let pk = &mut p[k * np..(k + 1) * np];
        self.erk.simulate_with_sensitivities(
            &tray_reduced::Model,
            &[0.0; ocp_reduced::NX],
            &[0.0; NU],
            pk,
            &mut self.c_d,
            &mut self.a_d,
            &mut self.b_d,
        );
        ocp_reduced::write_next_stage_rows(&l, &c, &self.a_d, &self.b_d, &self.c_d, pk);
    }
}

/// The SQP-RTI solver of one formulation.
enum Solver<QS: QpSolver> {
    Paper(SqpRti<TrayModel, TrayDynamics, QS>),
    Reduced(SqpRti<ReducedModel, ReducedDynamics, QS>),
}

/// `$body` with `$s` bound to the SQP-RTI solver of either formulation.
macro_rules! with_sqp {
    ($solver:expr, $s:ident => $body:expr) => {
        match $solver {
            Solver::Paper($s) => $body,
            Solver::Reduced($s) => $body,
        }
    };
}

/// The model-predictive non-sliding manipulation controller of section II.B.
///
/// Construction allocates the solver (plan, QP, workspaces) and the per-stage parameter
/// and plan buffers, nothing else; [`Self::step`] allocates nothing itself (the QP backend
/// aside: the Riccati IPM does not allocate, Clarabel does). Both formulations take and
/// give the paper's extended state (tau, q, q-dot, Lambda): the reduced one reads the
/// measured Lambda of `x0` as its offset-free feedback and reports the predicted Lambda(x_k).
pub struct TrayMpc<QS: QpSolver> {
    sqp: Solver<QS>,
    settings: ControllerSettings,
    system: TraySystem,
    params: ParameterBuilder,
    reference: StateReference,
    ws: Workspace<NQ>,
    /// Parameters of every stage 0..=N (NP of the formulation each, stage-major).
    p: Vec<f64>,
    /// NP of the formulation.
    np: usize,
    /// Offset of J_tilt in the formulation's parameter vector.
    j_tilt: usize,
    /// The reduced formulation's offset d of the latest step (zero for the paper's).
    lambda_offset: [f64; N_LAMBDA],
    /// The reduced formulation's plan as extended states (x_k, Lambda(x_k)), stages 0..=N.
    plan: Vec<[f64; NX]>,
    /// The reduced formulation's next-stage map (`None` for the paper's).
    next_stage: Option<Box<NextStage>>,
    y_ref: [f64; NY],
    y_ref_n: [f64; NYN],
}

impl<QS: QpSolver> TrayMpc<QS> {
    /// The MPC for `system` (the controller's model of robot and object) tracking
    /// `reference`, in the formulation `settings.formulation`, with `make_qp` building the
    /// QP backend for the solver's QP.
    ///
    /// Sets the weights, the bounds (q, tau from the URDF, q-dot from node
    /// `settings.velocity_bound_first_stage` on, tau-dot from `settings.torque_rate_time`,
    /// Lambda >= `settings.lambda_margin` soft when `settings.non_sliding`: state bounds on
    /// stages 1..=N in the paper's formulation, general rows Lambda(x_{k+1}) >= margin on
    /// stages 0..N-1 in the reduced one, i.e. the same stages).
    pub fn new<E: std::fmt::Display>(
        system: TraySystem,
        params: ParameterBuilder,
        reference: StateReference,
        settings: ControllerSettings,
        make_qp: impl FnOnce(&OcpQp) -> Result<QS, E>,
    ) -> Result<Self, MpcError> {
        settings.validate()?;
        let n = settings.horizon;
        let soft_rows = |row: fn(usize) -> ConstraintRow| -> Vec<SoftConstraint> {
            if settings.non_sliding {
                (0..N_LAMBDA)
                    .map(|i| {
                        SoftConstraint::new(
                            row(i),
                            settings.lambda_slack_l1,
                            settings.lambda_slack_l2,
                        )
                    })
                    .collect()
            } else {
                Vec::new()
            }
        };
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
        let mut wn = [0.0; NYN];
        for (i, v) in wn[..NX].iter_mut().enumerate() {
            *v = wd[i] * w.terminal_factor;
        }
        wn[TILT_TERMINAL] = w.tilt * w.terminal_factor;
        wn[TILT_TERMINAL + 1] = w.tilt * w.terminal_factor;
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
        let lambda_lower = if settings.non_sliding {
            settings.lambda_margin
        } else {
            f64::NEG_INFINITY
        };
        for i in 0..N_LAMBDA {
            lb[LAMBDA + i] = lambda_lower;
            ub[LAMBDA + i] = f64::INFINITY;
        }
        // q-dot free before `velocity_bound_first_stage` (see its docs).
        let (mut lb_free, mut ub_free) = (lb, ub);
        for i in 0..NQ {
            lb_free[QD + i] = f64::NEG_INFINITY;
            ub_free[QD + i] = f64::INFINITY;
        }
        let rate: [f64; NU] = std::array::from_fn(|i| eff[i] / settings.torque_rate_time);
        let neg: [f64; NU] = rate.map(|r| -r);
        let erk_steps = settings.integrator_steps;
        let next_stage = match settings.formulation {
            Formulation::Paper => None,
            Formulation::Reduced => Some(Box::new(NextStage {
                erk: Erk::rk4(settings.dt, erk_steps)?,
                c_d: [0.0; ocp_reduced::NX],
                a_d: [0.0; ocp_reduced::NX * ocp_reduced::NX],
                b_d: [0.0; ocp_reduced::NX * NU],
            })),
        };
        let (sqp, np, j_tilt) = match settings.formulation {
            Formulation::Paper => {
                let erk = AffineErk::new(Erk::rk4(settings.dt, erk_steps)?);
                let soft = soft_rows(|i| ConstraintRow::State(LAMBDA + i));
                let mut sqp =
                    SqpRti::new(tray::Model, erk, n, &soft, SqpSettings::default(), make_qp)?;
                sqp.set_weight_diag_all(&wd)?;
                sqp.set_terminal_weight_diag(&wn)?;
                sqp.set_state_bounds_all(&lb, &ub)?;
                for k in 1..settings.velocity_bound_first_stage {
                    sqp.set_state_bounds(k, &lb_free, &ub_free)?;
                }
                sqp.set_input_bounds_all(&neg, &rate)?;
                (
                    Solver::Paper(sqp),
                    super::ocp::NP,
                    super::ocp::param_offsets::J_TILT,
                )
            }
            Formulation::Reduced => {
                let erk = AffineErk::new(Erk::rk4(settings.dt, erk_steps)?);
                let soft = soft_rows(ConstraintRow::Path);
                let mut sqp = SqpRti::new(
                    tray_reduced::Model,
                    erk,
                    n,
                    &soft,
                    SqpSettings::default(),
                    make_qp,
                )?;
                sqp.set_weight_diag_all(&wd)?;
                sqp.set_terminal_weight_diag(&wn)?;
                let nr = ocp_reduced::NX;
                sqp.set_state_bounds_all(&lb[..nr], &ub[..nr])?;
                for k in 1..settings.velocity_bound_first_stage {
                    sqp.set_state_bounds(k, &lb_free[..nr], &ub_free[..nr])?;
                }
                sqp.set_input_bounds_all(&neg, &rate)?;
                let lh = [lambda_lower; N_LAMBDA];
                let uh = [f64::INFINITY; N_LAMBDA];
                sqp.set_path_bounds_all(&lh, &uh)?;
                (
                    Solver::Reduced(sqp),
                    ocp_reduced::NP,
                    ocp_reduced::param_offsets::J_TILT,
                )
            }
        };
        let ws = system.workspace();
        Ok(Self {
            sqp,
            settings,
            system,
            params,
            reference,
            ws,
            p: vec![0.0; (n + 1) * np],
            np,
            j_tilt,
            lambda_offset: [0.0; N_LAMBDA],
            plan: vec![[0.0; NX]; n + 1],
            next_stage,
            y_ref: [0.0; NY],
            y_ref_n: [0.0; NYN],
        })
    }

    /// The settings.
    pub fn settings(&self) -> &ControllerSettings {
        &self.settings
    }

    /// The formulation this MPC solves.
    pub fn formulation(&self) -> Formulation {
        self.settings.formulation
    }

    /// The controller's contact model and parameter builder.
    pub fn parameters(&self) -> &ParameterBuilder {
        &self.params
    }

    /// The reference x* table.
    pub fn reference(&self) -> &StateReference {
        &self.reference
    }

    /// Timing and statistics of the latest step (prepare, feedback, QP, slack).
    pub fn stats(&self) -> &SqpStats {
        with_sqp!(&self.sqp, s => s.stats())
    }

    /// The QP of the latest linearisation (in step variables).
    pub fn qp(&self) -> &OcpQp {
        with_sqp!(&self.sqp, s => s.qp())
    }

    /// The paper formulation's SQP-RTI solver (plan, stats), `None` for the reduced one.
    pub fn paper_solver(&self) -> Option<&SqpRti<TrayModel, TrayDynamics, QS>> {
        match &self.sqp {
            Solver::Paper(s) => Some(s),
            Solver::Reduced(_) => None,
        }
    }

    /// The reduced formulation's SQP-RTI solver, `None` for the paper's.
    pub fn reduced_solver(&self) -> Option<&SqpRti<ReducedModel, ReducedDynamics, QS>> {
        match &self.sqp {
            Solver::Paper(_) => None,
            Solver::Reduced(s) => Some(s),
        }
    }

    /// The reduced formulation's offset-free feedback of the latest step,
    /// d = Lambda_measured - Lambda(x_0) (N); zero in the paper's formulation.
    pub fn lambda_offset(&self) -> &[f64; N_LAMBDA] {
        &self.lambda_offset
    }

    /// Predicted extended state (tau, q, q-dot, Lambda) at stage `k` (`0..=N`, clamped) of
    /// the latest plan, NX = 37 entries in both formulations (the reduced one's Lambda is
    /// Lambda(x_k) with stage k's parameters and the offset).
    pub fn predicted_state(&self, k: usize) -> &[f64] {
        let k = k.min(self.settings.horizon);
        match &self.sqp {
            Solver::Paper(s) => s.state_plan(k),
            Solver::Reduced(_) => &self.plan[k],
        }
    }

    /// Initialises the plan: x_k = x*_{i0 + k} of the reference, u = 0.
    pub fn initialize(&mut self, x0: &[f64; NX], i0: usize) -> Result<(), MpcError> {
        let n = self.settings.horizon;
        let nx = self.nx();
        with_sqp!(&mut self.sqp, s => {
            s.initialize(&x0[..nx], &[0.0; NU])?;
            for k in 1..=n {
                s.set_state_guess(k, &self.reference.at(i0 + k)[..nx])?;
            }
        });
        self.plan[0] = *x0;
        for k in 1..=n {
            self.plan[k] = *self.reference.at(i0 + k);
        }
        Ok(())
    }

    /// States of the formulation's OCP (37 or 21).
    fn nx(&self) -> usize {
        match self.sqp {
            Solver::Paper(_) => NX,
            Solver::Reduced(_) => ocp_reduced::NX,
        }
    }

    /// Writes the formulation's parameters at `(q, q-dot)` into stage `k`'s slot of `self.p`
    /// (the reduced one's offset from `self.lambda_offset`).
    fn fill_stage(&mut self, k: usize, q: &JointVector, qd: &JointVector) -> Result<(), MpcError> {
        let st = self.system.evaluate(&mut self.ws, q, qd)?;
        let pk = &mut self.p[k * self.np..(k + 1) * self.np];
        match self.sqp {
            Solver::Paper(_) => {
                let pk: &mut [f64; super::ocp::NP] =
                    pk.try_into().expect("stage slot has the paper's NP");
                self.params.fill(&st, qd, pk);
            }
            Solver::Reduced(_) => {
                let pk: &mut [f64; ocp_reduced::NP] =
                    pk.try_into().expect("stage slot has the reduced NP");
                self.params.fill_reduced(&st, q, pk);
                let off = ocp_reduced::param_offsets::LAMBDA_OFFSET;
                pk[off..off + N_LAMBDA].copy_from_slice(&self.lambda_offset);
            }
        }
        Ok(())
    }

    /// Hands stage `k`'s parameters and the reference for the step at grid index `i` to
    /// the solver: y_ref = (x*_{i+k}, 0, J_tilt q*_{i+k}).
    fn set_stage(&mut self, k: usize, i: usize) -> Result<(), MpcError> {
        let n = self.settings.horizon;
        let pk = &self.p[k * self.np..(k + 1) * self.np];
        let xr = self.reference.at(i + k);
        let mut tilt = [0.0; 2];
        for (r, t) in tilt.iter_mut().enumerate() {
            let row = &pk[self.j_tilt + r * NQ..self.j_tilt + (r + 1) * NQ];
            *t = row.iter().zip(&xr[Q..Q + NQ]).map(|(a, b)| a * b).sum();
        }
        with_sqp!(&mut self.sqp, s => s.set_params(k, pk))?;
        if k < n {
            self.y_ref[..NX].copy_from_slice(xr);
            self.y_ref[TILT..TILT + 2].copy_from_slice(&tilt);
            with_sqp!(&mut self.sqp, s => s.set_reference(k, &self.y_ref))?;
        } else {
            self.y_ref_n[..NX].copy_from_slice(xr);
            self.y_ref_n[TILT_TERMINAL..TILT_TERMINAL + 2].copy_from_slice(&tilt);
            with_sqp!(&mut self.sqp, s => s.set_terminal_reference(&self.y_ref_n))?;
        }
        Ok(())
    }

    /// One control step at grid index `i` with the measured extended state `x0`
    /// (tau, q, q-dot, Lambda): parameters, references, SQP-RTI prepare + feedback.
    ///
    /// The reduced formulation uses (tau, q, q-dot) of `x0` as its initial state and its
    /// Lambda for the offset d = Lambda_measured - Lambda(x_0). Allocation-free itself.
    pub fn step(&mut self, i: usize, x0: &[f64; NX]) -> Result<MpcStep, MpcError> {
        let n = self.settings.horizon;
        let np = self.np;
        let q = JointVector::from_column_slice(&x0[Q..Q + NQ]);
        let qd = JointVector::from_column_slice(&x0[QD..QD + NQ]);
        if let Solver::Reduced(_) = self.sqp {
            self.lambda_offset = [0.0; N_LAMBDA];
        }
        self.fill_stage(0, &q, &qd)?;
        if let Solver::Reduced(_) = self.sqp {
            let xr: &[f64; ocp_reduced::NX] = x0[..ocp_reduced::NX].try_into().expect("21 of 37");
            let p0: &[f64; ocp_reduced::NP] = self.p[..np].try_into().expect("reduced NP");
            let model = ocp_reduced::contact_coefficients(xr, p0);
            let off = ocp_reduced::param_offsets::LAMBDA_OFFSET;
            for j in 0..N_LAMBDA {
                self.lambda_offset[j] = x0[LAMBDA + j] - model[j];
                self.p[off + j] = self.lambda_offset[j];
            }
        }
        let held = self.settings.parameter_mode == ParameterMode::HeldOverHorizon;
        let nx = self.nx();
        if held {
            if let Some(ns) = self.next_stage.as_mut() {
                ns.write(&mut self.p, np, 0, 0);
            }
            for k in 1..=n {
                self.p.copy_within(0..np, k * np);
            }
        } else {
            for k in 1..=n {
                // The plan before the shift: its stage k + 1 becomes stage k.
                let xk = with_sqp!(&self.sqp, s => s.state_plan((k + 1).min(n)));
                let qk = JointVector::from_column_slice(&xk[Q..Q + NQ]);
                let qdk = JointVector::from_column_slice(&xk[QD..QD + NQ]);
                self.fill_stage(k, &qk, &qdk)?;
            }
            if let Some(ns) = self.next_stage.as_mut() {
                // Stage N has no path constraints.
                for k in 0..n {
                    ns.write(&mut self.p, np, k, k + 1);
                }
            }
        }
        for k in 0..=n {
            self.set_stage(k, i)?;
        }
        let (u0, status) = with_sqp!(&mut self.sqp, s => {
            let out = s.step(&x0[..nx])?;
            (JointVector::from_column_slice(out.u0), out.status)
        });
        if let Solver::Reduced(s) = &self.sqp {
            for k in 0..=n {
                let xk: &[f64; ocp_reduced::NX] = s.state_plan(k).try_into().expect("21 states");
                let pk: &[f64; ocp_reduced::NP] =
                    self.p[k * np..(k + 1) * np].try_into().expect("reduced NP");
                let lambda = ocp_reduced::contact_coefficients(xk, pk);
                self.plan[k][..ocp_reduced::NX].copy_from_slice(xk);
                self.plan[k][LAMBDA..].copy_from_slice(&lambda);
            }
        }
        let stats = self.stats();
        Ok(MpcStep {
            tau_dot: u0,
            status,
            solve_time: stats.time_prepare + stats.time_feedback,
            qp_iterations: stats.qp_iterations,
            slack: stats.max_slack,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::super::ocp::{NP, NU, NX, Q, QD, TAU};
    use super::*;
    use crate::object::Cuboid;

    /// The reduced formulation's rows h(x_k, u_k) are Lambda(x_{k+1}) of the discretised
    /// prediction: on the plan after a step (which satisfies the affine dynamics up to the
    /// QP tolerance) h at stage k equals Lambda(x_{k+1}) with stage k + 1's map, for held and
    /// stage-varying parameters.
    #[test]
    fn reduced_rows_are_lambda_of_the_next_stage() {
        for mode in [ParameterMode::HeldOverHorizon, ParameterMode::StageVarying] {
            let system = TraySystem::iiwa14(Cuboid::paper()).unwrap();
            let q0 = crate::ik::level_start_configuration(&system).unwrap();
            let mut ws = system.workspace();
            let start = system.object_pose(&mut ws, &q0);
            let kind = crate::sim::TrajectoryKind::Rectangle;
            let traj = crate::sim::desired_trajectory(&kind, &start, 1.0).unwrap();
            let settings = ControllerSettings {
                formulation: Formulation::Reduced,
                parameter_mode: mode,
                ..ControllerSettings::default()
            };
            let ik = crate::ik::IkSettings::default();
            let joints =
                crate::ik::joint_reference(&system, &traj, &q0, settings.dt, 20, &ik).unwrap();
            let params = ParameterBuilder::new(&system, &settings).unwrap();
            let reference = StateReference::new(&system, &joints, &params).unwrap();
            let mut mpc = TrayMpc::new(system, params, reference.clone(), settings, |qp| {
                ocp_runtime::qp::RiccatiIpm::new(&qp.dims, super::super::rti_qp_settings())
            })
            .unwrap();
            mpc.initialize(reference.at(38), 38).unwrap();
            for i in 38..=40 {
                mpc.step(i, reference.at(i)).unwrap();
            }
            let s = mpc.reduced_solver().unwrap();
            let np = mpc.np;
            for k in 0..settings.horizon {
                let (x, u) = (s.state_plan(k), s.input_plan(k));
                let pk = &mpc.p[k * np..(k + 1) * np];
                let h = tray_reduced::constraints(
                    &tray_reduced::State::from_array(x.try_into().unwrap()),
                    &tray_reduced::Input::from_array(u.try_into().unwrap()),
                    &tray_reduced::Params::from_array(pk.try_into().unwrap()),
                );
                let x1: &[f64; ocp_reduced::NX] = s.state_plan(k + 1).try_into().unwrap();
                let l1 = ocp_reduced::contact_coefficients(x1, &mpc.p[(k + 1) * np..(k + 2) * np]);
                for j in 0..N_LAMBDA {
                    assert!(
                        (h[j] - l1[j]).abs() < 1e-6 * (1.0 + l1[j].abs()),
                        "{mode:?} stage {k} row {j}: h {} vs Lambda(x_k+1) {}",
                        h[j],
                        l1[j]
                    );
                }
            }
        }
    }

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

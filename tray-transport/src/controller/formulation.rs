//! What each tray OCP does its own way, behind one trait the MPC is written against:
//!
//! - [`PaperOcp`]: the paper's 40 states, Lambda a state driven by eq. (7)-(8), the
//!   non-sliding constraint as its soft state bounds on stages 1..N;
//! - [`ReducedOcp`]: 24 states, Lambda(x) an affine map of the arm state, the contact rows
//!   (minimum-norm Lambda, or the faces of the four- or eight-edge pyramids' cone) and the
//!   tilt limit as general rows on stages 0..N-1, written from each stage's discretised
//!   dynamics.
//!
//! Each one says how its parameters are written from a system state, where its rows are,
//! how the model's Lambda of a measured state is read and how a plan's state becomes the
//! extended state (tau, q, q-dot, Lambda) both share. Its generated model and the SQP-RTI
//! solver over it are built by [`super::TrayMpc::new`] and held behind
//! [`super::solver::TraySqp`].

use ocp_runtime::integrator::DiscreteDynamics;
use ocp_runtime::sqp_rti::ConstraintRow;
use ocp_runtime::Erk;

use super::ocp::{LAMBDA, NX_ARM, N_LAMBDA};
use super::ocp_reduced::{self, RowLayout};
use super::params::ParameterBuilder;
use super::system::{JointVector, SystemState};

/// The shapes of one formulation's OCP.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Layout {
    pub(crate) nx: usize,
    pub(crate) nu: usize,
    pub(crate) np: usize,
    /// Offset of the path state in x.
    pub(crate) path: usize,
    /// Offset of the reference block in p.
    pub(crate) reference: usize,
    /// Offset of the tilt reference t* in p (`None`: the model has none).
    pub(crate) tilt_reference: Option<usize>,
}

/// The configuration a stage's matrices are written at: the system state of `(q, q-dot)`.
#[derive(Clone, Copy)]
pub(crate) struct StagePoint<'a> {
    pub(crate) state: &'a SystemState,
    pub(crate) q: &'a JointVector,
    pub(crate) qd: &'a JointVector,
}

/// One tray OCP's own work for the MPC. Allocation-free after construction.
pub(crate) trait TrayOcp: Send {
    /// The shapes of its OCP.
    fn layout(&self) -> Layout;

    /// How many soft rows the non-sliding constraint has per stage.
    fn contact_rows(&self) -> usize;

    /// The solver row of the non-sliding constraint's row `i`.
    fn contact_row(&self, i: usize) -> ConstraintRow;

    /// Whether stage `k` of a horizon `n` carries the non-sliding rows.
    fn has_contact_rows(&self, k: usize, n: usize) -> bool;

    /// Writes stage `k`'s matrices at `at` into `pk` (the stage's parameters), `offset` the
    /// offset-free feedback d where the model carries it.
    fn fill_stage(
        &mut self,
        params: &ParameterBuilder,
        at: StagePoint<'_>,
        offset: &[f64; N_LAMBDA],
        k: usize,
        pk: &mut [f64],
    );

    /// The model's Lambda at the measured extended state `x` (its tau, q, q-dot), with
    /// stage 0's parameters `p0` and system state `st`.
    fn model_lambda(
        &self,
        params: &ParameterBuilder,
        st: &SystemState,
        x: &[f64; NX_ARM],
        p0: &[f64],
    ) -> [f64; N_LAMBDA];

    /// Writes the offset-free feedback d into stage 0's parameters `p0` where it is a
    /// parameter of the model (the reduced one's: true), rather than part of its initial
    /// Lambda state (the paper's: false, nothing written).
    fn write_offset(&self, p0: &mut [f64], d: &[f64; N_LAMBDA]) -> bool;

    /// Writes the rows that follow from the stages' parameters `p` (stage-major, the
    /// layout's `np` each) over a horizon `n`: with `held` stage 0's rows only (the MPC
    /// copies stage 0's block to the others), else stage k's from stage k + 1's map.
    fn write_rows(&mut self, p: &mut [f64], n: usize, held: bool);

    /// A tilting tray's limit rows and bounds (`None` without).
    fn tilt(&mut self) -> Option<&mut TiltState>;

    /// The extended state (tau, q, q-dot, Lambda) of a plan's state `x` with its stage's
    /// parameters `p`.
    fn extended_state(&self, x: &[f64], p: &[f64], out: &mut [f64; NX_ARM]);
}

/// The paper's OCP: Lambda a state.
pub(crate) struct PaperOcp;

impl TrayOcp for PaperOcp {
    fn layout(&self) -> Layout {
        Layout {
            nx: super::ocp::NX,
            nu: super::ocp::NU,
            np: super::ocp::NP,
            path: super::ocp::PATH,
            reference: super::ocp::param_offsets::REFERENCE,
            tilt_reference: None,
        }
    }

    fn contact_rows(&self) -> usize {
        N_LAMBDA
    }

    fn contact_row(&self, i: usize) -> ConstraintRow {
        ConstraintRow::State(LAMBDA + i)
    }

    fn has_contact_rows(&self, k: usize, _n: usize) -> bool {
        // State bounds on stages 1..N: Lambda at stage 0 is the measurement.
        k >= 1
    }

    fn fill_stage(
        &mut self,
        params: &ParameterBuilder,
        at: StagePoint<'_>,
        _offset: &[f64; N_LAMBDA],
        _k: usize,
        pk: &mut [f64],
    ) {
        let base = pk
            .first_chunk_mut::<{ super::ocp::param_offsets::REFERENCE }>()
            .expect("a stage's parameters hold the paper's matrix block");
        params.fill(at.state, at.qd, base);
    }

    fn model_lambda(
        &self,
        params: &ParameterBuilder,
        st: &SystemState,
        x: &[f64; NX_ARM],
        _p0: &[f64],
    ) -> [f64; N_LAMBDA] {
        use super::ocp::{QD, TAU};
        let nq = super::system::NQ;
        let tau = JointVector::from_column_slice(&x[TAU..TAU + nq]);
        let qd = JointVector::from_column_slice(&x[QD..QD + nq]);
        let tau_eff = tau - params.damping().component_mul(&qd);
        let w = st.combined.object_wrench_at_torque(&tau_eff, &qd);
        params.contacts().lambda_from_wrench(&w).into()
    }

    fn write_offset(&self, _p0: &mut [f64], _d: &[f64; N_LAMBDA]) -> bool {
        false
    }

    fn write_rows(&mut self, _p: &mut [f64], _n: usize, _held: bool) {}

    fn tilt(&mut self) -> Option<&mut TiltState> {
        None
    }

    fn extended_state(&self, x: &[f64], _p: &[f64], out: &mut [f64; NX_ARM]) {
        out.copy_from_slice(&x[..NX_ARM]);
    }
}

/// A reduced model's discretised dynamics at one stage's parameters, x_{k+1} = A_d x_k +
/// B_d u_k + c_d: `(p, c_d, A_d, B_d)` (row-major), for the next-stage rows.
type StageLinearisation = Box<dyn FnMut(&[f64], &mut [f64], &mut [f64], &mut [f64]) + Send>;

/// The reduced OCP: Lambda(x), the contact and tilt rows written per stage.
pub(crate) struct ReducedOcp {
    /// The model's discretised dynamics at a stage's parameters.
    linearise: StageLinearisation,
    /// The contact rows R (the contact model's constraint on Lambda).
    rows: ocp_reduced::ContactRowMap,
    /// The tilt limit's rows and bounds (`None` on a level tray: zero rows).
    tilt: Option<TiltState>,
    /// c_d = F(0, 0) (NX).
    c_d: [f64; ocp_reduced::NX],
    /// A_d (NX x NX, row-major).
    a_d: [f64; ocp_reduced::NX * ocp_reduced::NX],
    /// B_d (NX x NU, row-major).
    b_d: [f64; ocp_reduced::NX * ocp_reduced::NU],
}

impl ReducedOcp {
    /// The reduced OCP of the generated `model` (the one with `rows.layout()`'s row count),
    /// its stages discretised by RK4 over `dt` in `steps` steps, with the contact rows `rows`
    /// and, while tilting, the tilt limit `tilt`.
    pub(crate) fn new<M: ocp_runtime::OcpModel + Send + 'static>(
        model: M,
        dt: f64,
        steps: usize,
        rows: ocp_reduced::ContactRowMap,
        tilt: Option<TiltState>,
    ) -> Result<Self, ocp_runtime::Error> {
        debug_assert_eq!(M::NP, rows.layout().np);
        let mut erk = Erk::rk4(dt, steps)?;
        let linearise: StageLinearisation = Box::new(move |p, c_d, a_d, b_d| {
            erk.simulate_with_sensitivities(
                &model,
                &[0.0; ocp_reduced::NX],
                &[0.0; ocp_reduced::NU],
                p,
                c_d,
                a_d,
                b_d,
            );
        });
        Ok(Self {
            linearise,
            rows,
            tilt,
            c_d: [0.0; ocp_reduced::NX],
            a_d: [0.0; ocp_reduced::NX * ocp_reduced::NX],
            b_d: [0.0; ocp_reduced::NX * ocp_reduced::NU],
        })
    }

    fn row_layout(&self) -> RowLayout {
        self.rows.layout()
    }

    /// Writes the constraint rows of stage `k` into `p[k]` from its dynamics and the map of
    /// stage `next` (stage-major `p`, `np` each): Lambda(x_{k+1}) = L' (A_d x_k + B_d u_k +
    /// c_d) + l'.
    fn write_stage_rows(&mut self, p: &mut [f64], np: usize, k: usize, next: usize) {
        let (l, c) = ocp_reduced::lambda_map(&p[next * np..(next + 1) * np]);
        let pk = &mut p[k * np..(k + 1) * np];
        (self.linearise)(pk, &mut self.c_d, &mut self.a_d, &mut self.b_d);
        let tilt = self.tilt.as_ref().map(|t| &t.rows[next]);
        let stage = ocp_reduced::StageMap {
            a_d: &self.a_d,
            b_d: &self.b_d,
            c_d: &self.c_d,
        };
        ocp_reduced::write_next_stage_rows(&l, &c, &self.rows, tilt, stage, pk);
    }
}

impl TrayOcp for ReducedOcp {
    fn layout(&self) -> Layout {
        let rows = self.row_layout();
        Layout {
            nx: ocp_reduced::NX,
            nu: ocp_reduced::NU,
            np: rows.np,
            path: ocp_reduced::PATH,
            reference: rows.reference,
            tilt_reference: Some(rows.tilt_reference),
        }
    }

    fn contact_rows(&self) -> usize {
        self.rows.used()
    }

    fn contact_row(&self, i: usize) -> ConstraintRow {
        ConstraintRow::Path(i)
    }

    fn has_contact_rows(&self, k: usize, n: usize) -> bool {
        // General rows on stages 0..N-1, on Lambda(x_{k+1}): the same stages 1..N.
        k < n
    }

    fn fill_stage(
        &mut self,
        params: &ParameterBuilder,
        at: StagePoint<'_>,
        offset: &[f64; N_LAMBDA],
        k: usize,
        pk: &mut [f64],
    ) {
        let base = pk
            .first_chunk_mut::<{ ocp_reduced::param_offsets::H_X }>()
            .expect("a stage's parameters hold the reduced models' shared block");
        let (st, q) = (at.state, at.q);
        params.fill_reduced(st, q, base);
        let off = ocp_reduced::param_offsets::LAMBDA_OFFSET;
        pk[off..off + N_LAMBDA].copy_from_slice(offset);
        if let Some(t) = self.tilt.as_mut() {
            t.rows[k] = ocp_reduced::TiltRows::at(&st.frame, &std::array::from_fn(|i| q[i]));
        }
    }

    fn model_lambda(
        &self,
        _params: &ParameterBuilder,
        _st: &SystemState,
        x: &[f64; NX_ARM],
        p0: &[f64],
    ) -> [f64; N_LAMBDA] {
        ocp_reduced::contact_coefficients(&x[..ocp_reduced::NX_ARM], p0)
    }

    fn write_offset(&self, p0: &mut [f64], d: &[f64; N_LAMBDA]) -> bool {
        let off = ocp_reduced::param_offsets::LAMBDA_OFFSET;
        p0[off..off + N_LAMBDA].copy_from_slice(d);
        true
    }

    fn write_rows(&mut self, p: &mut [f64], n: usize, held: bool) {
        let np = self.row_layout().np;
        if held {
            self.write_stage_rows(p, np, 0, 0);
        } else {
            // Stage N has no path constraints.
            for k in 0..n {
                self.write_stage_rows(p, np, k, k + 1);
            }
        }
    }

    fn tilt(&mut self) -> Option<&mut TiltState> {
        self.tilt.as_mut()
    }

    fn extended_state(&self, x: &[f64], p: &[f64], out: &mut [f64; NX_ARM]) {
        let xk = &x[..ocp_reduced::NX_ARM];
        out[..ocp_reduced::NX_ARM].copy_from_slice(xk);
        out[LAMBDA..].copy_from_slice(&ocp_reduced::contact_coefficients(xk, p));
    }
}

/// A tilting tray's tilt-limit rows and their bounds.
pub(crate) struct TiltState {
    /// The rows linearised at each stage's parameters (N + 1).
    pub(crate) rows: Vec<ocp_reduced::TiltRows>,
    /// Lower bounds of the general rows (NH of the model) with the tilt limit at `max_tilt`
    /// (`[0]`) and at the object's lean angle (`[1]`, while the safety net acts).
    pub(crate) bounds: [Vec<f64>; 2],
    /// Their upper bounds (none).
    pub(crate) upper: Vec<f64>,
    /// Whether the bounds set are `[1]`.
    pub(crate) lean_limited: bool,
}

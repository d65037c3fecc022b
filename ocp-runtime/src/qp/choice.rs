//! Which structured solver a real-time loop should use for QPs of given dimensions, and the
//! backend that rule builds ([`RealTimeQp`]).
//!
//! The rule compares a multiply-add count of each solver's worst step, the dual active set's
//! scaled by the rate its dense operations run at relative to the Riccati kernels:
//!
//! ```text
//! dual active set = ( N^2 nx^2 nu / 2          sensitivities G
//!                   + min(forward, backward)    condensed Hessian (qp::condensing)
//!                   + (N nu)^3 / 6              its Cholesky factor
//!                   + N (N nu)^2 )              about N working-set changes of O((N nu)^2)
//!                   x DAS_RATE
//! Riccati IPM     = K_WORST N ((nx + nu)^3 / 3 + nx^2 (nx + nu) + nx (nx + nu)^2 + ng (nx + nu)^2)
//! ```
//!
//! (`K_WORST` interior-point iterations, each one backward Riccati factorisation.) The two
//! constants were measured on the tray MPC's closed loop (40 states, 8 inputs, N = 10 to
//! 80, `cargo bench -p tray-transport --bench mpc_step` and the CLI at N = 80; the p99 of
//! the step, docs/benchmarks.md): with `DAS_RATE = 4.2` the model's ratio of the two costs
//! (0.11, 0.31, 0.58, 1.42) is within 5 % of the measured ratio of the p99s at N = 40 and 80,
//! where the choice is close, and on the same side at N = 10 and 20 (measured 0.15, 0.23,
//! 0.55, 1.40). It picks the dual active set up to N = 40 (p99 4.2 ms against the IPM's
//! 7.6 ms), the IPM at N = 80 (19.9 ms against 27.8 ms). The model is about the worst step, the one a real-time loop is
//! sized for: the interior point's median can win earlier (the tray's reduced OCP at N = 40).

use super::{
    DasSettings, DualActiveSet, Fallback, IpmSettings, OcpQp, QpDims, QpInfo, QpSolution, QpSolver,
    RiccatiIpm, SolverError,
};
use crate::qp::condensing::HessianCondensing;

/// Interior-point iterations of a worst step (the tray's closed loops: 24-29 at the most).
const K_WORST: f64 = 25.0;

/// How much slower, per multiply-add, the dual active set's operations (condensing,
/// triangular solves, working-set updates) run than the Riccati recursion's dense kernels.
const DAS_RATE: f64 = 4.2;

/// The structured solver [`SolverChoice::for_dims`] picks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SolverChoice {
    /// [`DualActiveSet`] on the condensed QP, backed by [`RiccatiIpm`] ([`Fallback`]).
    DualActiveSet,
    /// [`RiccatiIpm`] on the stage-wise QP.
    RiccatiIpm,
}

/// The cost model's estimates of a worst step, in multiply-adds at the Riccati kernels'
/// rate (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CostEstimate {
    /// The dual active set on the condensed QP, scaled by its rate.
    pub dual_active_set: f64,
    /// The Riccati interior point.
    pub riccati_ipm: f64,
}

impl CostEstimate {
    /// The model's estimates for QPs of `dims`.
    pub fn for_dims(dims: &QpDims) -> Self {
        let (nn, nx, nu) = (dims.n as f64, dims.nx as f64, dims.nu as f64);
        let n = nn * nu;
        let (forward, backward) = HessianCondensing::costs(dims.n, dims.nx, dims.nu, dims.nx);
        let das = nn * nn * nx * nx * nu / 2.0
            + forward.min(backward) as f64
            + n * n * n / 6.0
            + nn * n * n;
        let ng = dims.ng.iter().sum::<usize>() as f64 / (nn + 1.0);
        let nv = nx + nu;
        let stage = nv * nv * nv / 3.0 + nx * nx * nv + nx * nv * nv + ng * nv * nv;
        Self {
            dual_active_set: das * DAS_RATE,
            riccati_ipm: K_WORST * nn * stage,
        }
    }
}

impl SolverChoice {
    /// The solver with the smaller [`CostEstimate`] for QPs of `dims`.
    ///
    /// ```
    /// use ocp_runtime::qp::{QpDims, SolverChoice};
    /// // The tray MPC's QPs: 40 states, 8 inputs.
    /// assert_eq!(SolverChoice::for_dims(&QpDims::new(10, 40, 8)), SolverChoice::DualActiveSet);
    /// assert_eq!(SolverChoice::for_dims(&QpDims::new(80, 40, 8)), SolverChoice::RiccatiIpm);
    /// ```
    pub fn for_dims(dims: &QpDims) -> Self {
        let c = CostEstimate::for_dims(dims);
        if c.dual_active_set <= c.riccati_ipm {
            SolverChoice::DualActiveSet
        } else {
            SolverChoice::RiccatiIpm
        }
    }
}

/// The backend [`SolverChoice::for_dims`] picks, each solver with its real-time settings
/// ([`DasSettings::real_time`], [`IpmSettings::real_time`]). Allocation-free after
/// construction, as both are.
#[derive(Debug, Clone)]
pub enum RealTimeQp {
    /// The dual active set, backed by the interior point.
    DualActiveSet(Box<Fallback<DualActiveSet, RiccatiIpm>>),
    /// The interior point alone.
    RiccatiIpm(Box<RiccatiIpm>),
}

impl RealTimeQp {
    /// The solver the rule picks for `dims`.
    pub fn new(dims: &QpDims) -> Result<Self, SolverError> {
        Self::with_choice(dims, SolverChoice::for_dims(dims))
    }

    /// The solver `choice` for `dims` (to override the rule).
    pub fn with_choice(dims: &QpDims, choice: SolverChoice) -> Result<Self, SolverError> {
        let ipm = RiccatiIpm::new(dims, IpmSettings::real_time())?;
        Ok(match choice {
            SolverChoice::DualActiveSet => {
                let das = DualActiveSet::new(dims, DasSettings::real_time())?;
                RealTimeQp::DualActiveSet(Box::new(Fallback::new(dims, das, ipm)))
            }
            SolverChoice::RiccatiIpm => RealTimeQp::RiccatiIpm(Box::new(ipm)),
        })
    }

    /// Which solver this is.
    pub fn choice(&self) -> SolverChoice {
        match self {
            RealTimeQp::DualActiveSet(_) => SolverChoice::DualActiveSet,
            RealTimeQp::RiccatiIpm(_) => SolverChoice::RiccatiIpm,
        }
    }
}

impl QpSolver for RealTimeQp {
    fn solve(&mut self, qp: &OcpQp, sol: &mut QpSolution, warm_start: bool) -> QpInfo {
        match self {
            RealTimeQp::DualActiveSet(s) => s.solve(qp, sol, warm_start),
            RealTimeQp::RiccatiIpm(s) => s.solve(qp, sol, warm_start),
        }
    }

    fn prepare(&mut self, qp: &OcpQp) {
        match self {
            RealTimeQp::DualActiveSet(s) => s.prepare(qp),
            RealTimeQp::RiccatiIpm(s) => s.prepare(qp),
        }
    }

    fn require_accuracy(&mut self, tol: f64) {
        match self {
            RealTimeQp::DualActiveSet(s) => s.require_accuracy(tol),
            RealTimeQp::RiccatiIpm(s) => s.require_accuracy(tol),
        }
    }

    fn fallback_solves(&self) -> usize {
        match self {
            RealTimeQp::DualActiveSet(s) => s.fallback_solves(),
            RealTimeQp::RiccatiIpm(s) => s.fallback_solves(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rule against the measured tray loops (module docs): the dual active set up to
    /// N = 40, the interior point at N = 80; a long horizon of a small system goes to the
    /// interior point much earlier, a short one of many inputs stays condensed.
    #[test]
    fn the_rule_follows_the_measured_crossover() {
        for n in [5, 10, 20, 40] {
            assert_eq!(
                SolverChoice::for_dims(&QpDims::new(n, 40, 8)),
                SolverChoice::DualActiveSet,
                "N = {n}"
            );
        }
        assert_eq!(
            SolverChoice::for_dims(&QpDims::new(80, 40, 8)),
            SolverChoice::RiccatiIpm
        );
        assert_eq!(
            SolverChoice::for_dims(&QpDims::new(100, 4, 1)),
            SolverChoice::RiccatiIpm
        );
        assert_eq!(
            SolverChoice::for_dims(&QpDims::new(5, 12, 4)),
            SolverChoice::DualActiveSet
        );
        // The estimates grow with the horizon, the condensed one faster.
        let c10 = CostEstimate::for_dims(&QpDims::new(10, 40, 8));
        let c40 = CostEstimate::for_dims(&QpDims::new(40, 40, 8));
        assert!(c40.riccati_ipm / c10.riccati_ipm < c40.dual_active_set / c10.dual_active_set);
    }

    #[test]
    fn the_backend_is_the_rules_choice_and_solves() {
        let dims = QpDims::new(3, 2, 1);
        let mut qp = OcpQp::new(dims.clone()).unwrap();
        for k in 0..3 {
            qp.a[k] = nalgebra::DMatrix::identity(2, 2);
            qp.b[k][(1, 0)] = 1.0;
            qp.r_hess[k][(0, 0)] = 1.0;
        }
        for k in 0..=3 {
            qp.q_hess[k] = nalgebra::DMatrix::identity(2, 2);
        }
        qp.x0[0] = 1.0;
        let mut s = RealTimeQp::new(&dims).unwrap();
        assert_eq!(s.choice(), SolverChoice::for_dims(&dims));
        let mut sol = QpSolution::new(&dims);
        assert!(s.solve(&qp, &mut sol, false).status.is_solved());
        let mut other = RealTimeQp::with_choice(&dims, SolverChoice::RiccatiIpm).unwrap();
        let mut sol2 = QpSolution::new(&dims);
        assert!(other.solve(&qp, &mut sol2, false).status.is_solved());
        assert!((sol.u[0][0] - sol2.u[0][0]).abs() < 1e-6);
    }
}

//! A QP solver that hands the problems its first solver cannot finish to a second one.
//!
//! The dual active-set solver is fast where the working set changes little, but it can
//! stop at its iteration cap (cycling on a degenerate or infeasible QP) where the
//! interior point still converges or proves infeasibility; `Fallback<DualActiveSet,
//! RiccatiIpm>` keeps the first's speed and the second's robustness. Only
//! [`QpStatus::MaxIterations`] and [`QpStatus::NumericalFailure`] of the first solver pass
//! the QP on; its other outcomes (solved, infeasible, NaN in the data) stand. The second
//! solver starts from what the first was given: a warm solve keeps a copy of the
//! incoming solution (the first may leave an unconverged iterate in its place), so the
//! second's warm-start settings apply; a cold solve stays cold. Allocation-free when both
//! solvers are.

use super::{OcpQp, QpDims, QpInfo, QpSolution, QpSolver, QpStatus};

/// `primary`, and `secondary` where the primary gives up (see the module docs).
#[derive(Debug, Clone)]
pub struct Fallback<P, S> {
    /// The solver tried first.
    pub primary: P,
    /// The solver of the QPs the primary does not finish.
    pub secondary: S,
    /// The warm start the primary was given, for the secondary.
    start: QpSolution,
    fallbacks: usize,
}

impl<P: QpSolver, S: QpSolver> Fallback<P, S> {
    /// Combines two solvers built for QPs of dimensions `dims`.
    pub fn new(dims: &QpDims, primary: P, secondary: S) -> Self {
        Self {
            primary,
            secondary,
            start: QpSolution::new(dims),
            fallbacks: 0,
        }
    }

    /// How many solves the secondary solver took over since construction.
    pub fn fallbacks(&self) -> usize {
        self.fallbacks
    }
}

impl<P: QpSolver, S: QpSolver> QpSolver for Fallback<P, S> {
    /// Prepares the primary only: the secondary runs on the rare QPs the primary gives
    /// up on, and does its whole work then (a preparation it did not use would be
    /// stale at its next call).
    fn prepare(&mut self, qp: &OcpQp) {
        self.primary.prepare(qp);
    }

    fn solve(&mut self, qp: &OcpQp, sol: &mut QpSolution, warm_start: bool) -> QpInfo {
        let warm = warm_start && self.start.copy_from(sol);
        let first = self.primary.solve(qp, sol, warm_start);
        if !matches!(
            first.status,
            QpStatus::MaxIterations | QpStatus::NumericalFailure
        ) {
            return first;
        }
        self.fallbacks += 1;
        if warm {
            sol.copy_from(&self.start);
        }
        let second = self.secondary.solve(qp, sol, warm);
        QpInfo {
            iterations: first.iterations + second.iterations,
            solve_time: first.solve_time + second.solve_time,
            ..second
        }
    }

    fn require_accuracy(&mut self, tol: f64) {
        self.primary.require_accuracy(tol);
        self.secondary.require_accuracy(tol);
    }

    fn fallback_solves(&self) -> usize {
        self.fallbacks
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::qp::{kkt_residuals, DasSettings, DualActiveSet, IpmSettings, QpDims, RiccatiIpm};
    use nalgebra::DMatrix;

    fn bounded_lq() -> OcpQp {
        let mut qp = OcpQp::new(QpDims::new(8, 2, 1)).unwrap();
        for k in 0..8 {
            qp.a[k] = DMatrix::from_row_slice(2, 2, &[1.0, 0.1, 0.0, 1.0]);
            qp.b[k] = DMatrix::from_row_slice(2, 1, &[0.005, 0.1]);
            qp.r_hess[k][(0, 0)] = 0.1;
            qp.q_hess[k].fill_with_identity();
            qp.lbu[k].fill(-0.5);
            qp.ubu[k].fill(0.5);
        }
        qp.q_hess[8].fill_with_identity();
        qp.x0[0] = 3.0;
        qp
    }

    /// The dual active set held to one working-set change, backed by the interior point.
    fn capped_fallback(qp: &OcpQp, ipm: IpmSettings) -> Fallback<DualActiveSet, RiccatiIpm> {
        let capped = DasSettings {
            max_iterations: 1,
            ..DasSettings::default()
        };
        Fallback::new(
            &qp.dims,
            DualActiveSet::new(&qp.dims, capped).unwrap(),
            RiccatiIpm::new(&qp.dims, ipm).unwrap(),
        )
    }

    /// A primary held to one working-set change gives the QP to the interior point, whose
    /// solution is the QP's; a primary that finishes keeps it.
    #[test]
    fn the_secondary_takes_over_where_the_primary_stops() {
        let qp = bounded_lq();
        let mut solver = capped_fallback(&qp, IpmSettings::default());
        let mut sol = QpSolution::new(&qp.dims);
        let info = solver.solve(&qp, &mut sol, false);
        assert_eq!(info.status, QpStatus::Solved);
        assert_eq!(solver.fallbacks(), 1);
        let r = kkt_residuals(&qp, &sol);
        assert!(r.primal < 1e-8 && r.dual < 1e-6, "{r:?}");
        let mut solver = Fallback::new(
            &qp.dims,
            DualActiveSet::new(&qp.dims, DasSettings::default()).unwrap(),
            RiccatiIpm::new(&qp.dims, IpmSettings::default()).unwrap(),
        );
        assert_eq!(solver.solve(&qp, &mut sol, false).status, QpStatus::Solved);
        assert_eq!(solver.fallbacks(), 0);
    }

    /// A warm solve hands the secondary the warm start the primary was given: from the
    /// solution of the same QP the interior point (real-time settings) needs far fewer
    /// iterations than from cold, and ends at a solution of the same objective.
    #[test]
    fn the_secondary_starts_from_the_primarys_warm_start() {
        let qp = bounded_lq();
        let mut ipm = RiccatiIpm::new(&qp.dims, IpmSettings::real_time()).unwrap();
        let mut exact = QpSolution::new(&qp.dims);
        let cold = ipm.solve(&qp, &mut exact, false);
        assert_eq!(cold.status, QpStatus::Solved);
        let mut solver = capped_fallback(&qp, IpmSettings::real_time());
        let mut sol = exact.clone();
        let info = solver.solve(&qp, &mut sol, true);
        assert_eq!((info.status, solver.fallbacks()), (QpStatus::Solved, 1));
        // The primary's one working-set change, then the secondary's iterations.
        let secondary = info.iterations - 1;
        assert!(
            2 * secondary < cold.iterations,
            "warm secondary {secondary} vs cold {}",
            cold.iterations
        );
        let r = kkt_residuals(&qp, &sol);
        assert!(r.primal < 1e-8 && r.dual < 1e-6, "{r:?}");
        assert!((info.objective - cold.objective).abs() < 1e-6 * (1.0 + cold.objective.abs()));
    }
}

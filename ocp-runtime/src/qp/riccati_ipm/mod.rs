//! Structured primal-dual interior-point solver for [`OcpQp`]: Mehrotra
//! predictor-corrector, Newton systems solved by a backward Riccati recursion (HPIPM's
//! approach).
//!
//! - [`settings`]: tolerances, iteration cap, starting-point parameters (documented defaults).
//! - `workspace`: every buffer, sized once in [`RiccatiIpm::new`].
//! - `dense`: register-blocked dense products, compiled for baseline x86-64 and for
//!   AVX2 + FMA, chosen at run time.
//! - `dynamics`: `[B A]` stored by column class (zero, unit `e_r`, dense), so integrator
//!   chains cost nothing in the Riccati products.
//! - `kernels`: Cholesky, triangular solves and the other small kernels.
//! - `riccati`: factorisation and solve of the Newton system over the stages.
//! - `ipm`: starting point, predictor-corrector loop, condensing of the bound, general and
//!   soft constraints into the stage Hessians.
//! - `refinement`: iterative refinement of the Newton direction on the unreduced system.
//! - `active_set`: the opt-in active-set phase of warm starts
//!   ([`IpmSettings::active_set_iterations`]): a primal-dual active-set method on the same
//!   Riccati recursion, run before the interior-point loop, whose result is kept only
//!   when it passes the same termination test.
//! - `residuals`: KKT residuals, termination and the Farkas infeasibility test.
//!
//! Cost per iteration: one factorisation (`O(N (nx + nu)^3)` dense, less with sparse
//! `[B A]`) and two solves (`O(N (nx + nu)^2)`). No allocation after construction.
//!
//! Outcomes: [`QpStatus::Solved`] when all four residual norms are below their
//! tolerances; [`QpStatus::PrimalInfeasible`] when the multipliers certify infeasibility
//! (rule in `residuals`: multipliers above `infeasibility_lambda` whose constraint part of
//! the Lagrangian is a positive constant to relative tolerance `infeasibility_tol`, tested
//! every iteration once the multipliers are that large and once more at the iteration cap);
//! [`QpStatus::NumericalFailure`] when a Cholesky pivot of `H_bar_uu` is not positive or an
//! iterate becomes non-finite; [`QpStatus::NanInData`] when the data hold a NaN or an
//! infinite non-bound entry (nothing is solved; [`OcpQp::first_bad_entry`] names it); otherwise [`QpStatus::MaxIterations`].
//! Unbounded (dual infeasible) QPs are not detected: they end in `MaxIterations` or
//! `NumericalFailure`.
//!
//! Accuracy limit with large L1 slack penalties `z`: a soft slack at its bound has
//! `nu ~ z` and, at complementarity `mu`, `sig ~ mu / z`; the condensed weight
//! `nu / sig ~ z^2 / mu` exceeds 1e17 for `z = 1e4, mu = 1e-9`, and the stationarity then
//! stalls near `1e-10 z`. Ask for `tol_stationarity >= 1e-9 z` (or complementarity no
//! tighter than ~1e-8) on such problems; the defaults (1e-6) are fine up to `z = 1e5`.

mod active_set;
mod dynamics;
mod ipm;
mod refinement;
mod residuals;
mod riccati;
pub mod settings;
mod workspace;

pub use settings::IpmSettings;

use super::residuals::data_is_usable;
use super::{OcpQp, QpDims, QpInfo, QpSolution, QpSolver, QpStatus, SettingError, SolverError};
use ipm::LoopResult;
use workspace::Workspace;

/// The Riccati interior-point QP solver (see the module docs).
///
/// `solve(qp, sol, warm_start)`: with `warm_start` (and [`IpmSettings::warm_start`]) the
/// iterate starts from `sol` (the previous or a shifted solution: `u, x, pi`, the
/// multipliers and the slacks), pushed into the interior (slacks at least
/// `sqrt(mu_warm)`, every product at least `mu_warm`); a `sol` with non-finite entries,
/// or whose dynamics defect is above [`IpmSettings::warm_start_defect_ratio`] times the
/// cold start's, falls back to a cold start. On return `sol` holds the solution ([`QpStatus::Solved`])
/// or the last iterate ([`QpStatus::MaxIterations`]); after any other outcome `sol` is
/// left as it was given (the caller's previous or shifted plan stays usable as a
/// fallback) and the info's objective is NaN.
#[derive(Debug, Clone)]
pub struct RiccatiIpm {
    dims: QpDims,
    settings: IpmSettings,
    ws: Workspace,
    /// Warm starts rebuilt by the rescue of `IpmSettings::warm_restart_step`.
    warm_restarts: usize,
    /// Warm solves the active-set phase finished.
    active_set_solves: usize,
    /// Warm solves where the active-set phase gave up and the interior-point loop ran.
    active_set_fallbacks: usize,
}

impl RiccatiIpm {
    /// Allocates all memory for QPs of dimensions `dims`. This is the only allocation:
    /// per stage the factor `(nu + nx)^2`, the full `P_k` (`nx^2`), the sparse `[B A]`
    /// (dense capacity), the general rows, and `O(nu + nx + rows)` vectors.
    pub fn new(dims: &QpDims, settings: IpmSettings) -> Result<Self, SolverError> {
        dims.validate()?;
        settings.validate()?;
        Ok(Self {
            dims: dims.clone(),
            settings,
            ws: Workspace::new(dims),
            warm_restarts: 0,
            active_set_solves: 0,
            active_set_fallbacks: 0,
        })
    }

    /// The settings in use.
    pub fn settings(&self) -> &IpmSettings {
        &self.settings
    }

    /// Replaces the settings after validating them.
    pub fn set_settings(&mut self, settings: IpmSettings) -> Result<(), SettingError> {
        settings.validate()?;
        self.settings = settings;
        Ok(())
    }

    /// Number of solves since construction whose warm start was rebuilt because its
    /// steps stalled ([`IpmSettings::warm_restart_step`]).
    pub fn warm_restarts(&self) -> usize {
        self.warm_restarts
    }

    /// Warm solves finished by the active-set phase
    /// ([`IpmSettings::active_set_iterations`]).
    pub fn active_set_solves(&self) -> usize {
        self.active_set_solves
    }

    /// Warm solves in which the active-set phase gave up, so that the interior-point
    /// loop solved them (its factorisations are counted in the solve's iterations).
    pub fn active_set_fallbacks(&self) -> usize {
        self.active_set_fallbacks
    }

    /// The dimensions the solver was built for.
    pub fn dims(&self) -> &QpDims {
        &self.dims
    }
}

/// Whether every number of `sol` is finite (a usable warm start).
fn finite_solution(sol: &QpSolution) -> bool {
    let all = |v: &[nalgebra::DVector<f64>]| v.iter().all(|x| x.iter().all(|e| e.is_finite()));
    all(&sol.x)
        && all(&sol.u)
        && all(&sol.pi)
        && all(&sol.lam_lower)
        && all(&sol.lam_upper)
        && all(&sol.sl)
        && all(&sol.su)
}

/// Half-width of the band an equality row is solved in, relative to the inequality
/// tolerance (see `Workspace::load`): a solution meets equal bounds to 1.1 times the
/// tolerance. A tenth suffices: on the unicycle's terminal equalities (`tests/unseen_ocps.rs`)
/// it solves at every tolerance from 1e-8 to 1e-12 in 5-6 iterations, where the exact
/// equality took 8 and failed from 1e-11 on.
const EQUALITY_BAND: f64 = 0.1;

impl QpSolver for RiccatiIpm {
    /// Lowers each of the four tolerances to `tol` where it is looser (`tol` finite and
    /// positive; anything else changes nothing).
    fn require_accuracy(&mut self, tol: f64) {
        if tol.is_finite() && tol > 0.0 {
            let s = &mut self.settings;
            for t in [
                &mut s.tol_stationarity,
                &mut s.tol_equality,
                &mut s.tol_inequality,
                &mut s.tol_complementarity,
            ] {
                *t = t.min(tol);
            }
        }
    }

    fn solve(&mut self, qp: &OcpQp, sol: &mut QpSolution, warm_start: bool) -> QpInfo {
        let start = std::time::Instant::now();
        if qp.dims != self.dims || !sol.fits(&self.dims) {
            return QpInfo::failed(QpStatus::DimensionMismatch);
        }
        if !data_is_usable(qp) {
            return QpInfo::failed(QpStatus::NanInData);
        }
        let mut warm = warm_start && self.settings.warm_start && finite_solution(sol);
        self.ws
            .load(qp, EQUALITY_BAND * self.settings.tol_inequality);
        let s = &self.settings;
        ipm::initialize_primal(&mut self.ws, sol, warm);
        let mut mu_warm = s.mu_warm;
        if warm {
            // A warm start must be closer to the dynamics than the cold one: a start
            // near the bounds with a wrong active set (the zero step an SQP hands over
            // after a jump of x0, a plan for another x0) stalls on short steps.
            let defect = ipm::dynamics_defect(&mut self.ws, false);
            let cold = ipm::dynamics_defect(&mut self.ws, true);
            if defect > s.warm_start_defect_ratio * cold {
                warm = false;
                ipm::initialize_primal(&mut self.ws, sol, warm);
            } else if s.mu_warm_defect_scale > 0.0 {
                mu_warm = (s.mu_warm_defect_scale * defect).clamp(s.mu_warm, s.mu_warm_max);
            }
        }
        // The interior-point loop from the loaded start, with the stall rescue when
        // `restart_below > 0`.
        let warm_restarts = &mut self.warm_restarts;
        let mut interior_point =
            |ws: &mut Workspace, warm: bool, mu_warm: f64, restart_below: f64| {
                ipm::initialize_slacks(ws, sol, warm, mu_warm, s);
                let mut out = ipm::run(ws, s, s.max_iter, restart_below);
                if out.blocked {
                    // The warm start's slacks and multipliers stall the steps: rebuilt once
                    // around the same primal start with the larger push, then solved on.
                    ipm::initialize_primal(ws, sol, true);
                    ipm::initialize_slacks(ws, sol, true, s.mu_warm_max, s);
                    *warm_restarts += 1;
                    let spent = out.iterations;
                    out = ipm::run(ws, s, s.max_iter - spent, 0.0);
                    out.iterations += spent;
                }
                out
            };
        let out = if warm && s.active_set_iterations > 0 {
            let phase = active_set::solve(&mut self.ws, sol, s);
            if let Some(res) = phase.res {
                self.active_set_solves += 1;
                LoopResult {
                    status: QpStatus::Solved,
                    iterations: phase.iterations,
                    res,
                    blocked: false,
                }
            } else {
                // The phase failing says the active set changed: the start the rescue of
                // `warm_restart_step` would rebuild after a stalled step is taken at once.
                self.active_set_fallbacks += 1;
                ipm::initialize_primal(&mut self.ws, sol, true);
                let mut out = interior_point(&mut self.ws, true, mu_warm.max(s.mu_warm_max), 0.0);
                out.iterations += phase.iterations;
                out
            }
        } else {
            let restart_below = if warm { s.warm_restart_step } else { 0.0 };
            interior_point(&mut self.ws, warm, mu_warm, restart_below)
        };
        let usable = matches!(out.status, QpStatus::Solved | QpStatus::MaxIterations);
        if usable {
            ipm::write_solution(&self.ws, qp.x0.as_slice(), sol);
        }
        QpInfo {
            status: out.status,
            iterations: out.iterations,
            objective: if usable { qp.objective(sol) } else { f64::NAN },
            primal_residual: out.res.equality.max(out.res.inequality),
            dual_residual: out.res.stationarity,
            complementarity: out.res.mu,
            solve_time: start.elapsed().as_secs_f64(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::qp::kkt_residuals;

    fn lq(n: usize) -> OcpQp {
        let dims = QpDims::new(n, 2, 1);
        let mut qp = OcpQp::new(dims).unwrap();
        for k in 0..n {
            qp.a[k] = nalgebra::DMatrix::from_row_slice(2, 2, &[1.0, 0.1, 0.0, 1.0]);
            qp.b[k] = nalgebra::DMatrix::from_row_slice(2, 1, &[0.005, 0.1]);
            qp.r_hess[k][(0, 0)] = 0.1;
            qp.q_hess[k].fill_with_identity();
        }
        qp.q_hess[n].fill_with_identity();
        qp.x0[0] = 1.0;
        qp
    }

    /// Without inequalities one Newton step is exact; a converged last iteration is
    /// reported as solved, not as the iteration cap.
    #[test]
    fn unconstrained_lq_in_one_iteration() {
        let qp = lq(5);
        let s = IpmSettings {
            max_iter: 1,
            ..IpmSettings::default()
        };
        let mut ipm = RiccatiIpm::new(&qp.dims, s).unwrap();
        let mut sol = QpSolution::new(&qp.dims);
        let info = ipm.solve(&qp, &mut sol, false);
        assert_eq!(info.status, QpStatus::Solved);
        assert_eq!(info.iterations, 1);
        let r = kkt_residuals(&qp, &sol);
        assert!(r.primal < 1e-12 && r.dual < 1e-10, "{r:?}");
    }

    #[test]
    fn bad_settings_and_dims_are_rejected() {
        let qp = lq(3);
        let s = IpmSettings {
            mu0: f64::NAN,
            ..IpmSettings::default()
        };
        assert!(matches!(
            RiccatiIpm::new(&qp.dims, s),
            Err(SolverError::Setting(SettingError { name: "mu0", .. }))
        ));
        let mut dims = qp.dims.clone();
        dims.n = 0;
        assert!(matches!(
            RiccatiIpm::new(&dims, IpmSettings::default()),
            Err(SolverError::Dims(_))
        ));
    }

    /// Infeasible and NaN outcomes leave the caller's solution untouched.
    #[test]
    fn failed_solves_keep_the_previous_plan() {
        let mut qp = lq(3);
        let mut ipm = RiccatiIpm::new(&qp.dims, IpmSettings::default()).unwrap();
        let mut sol = QpSolution::new(&qp.dims);
        assert_eq!(ipm.solve(&qp, &mut sol, false).status, QpStatus::Solved);
        let plan = sol.clone();
        // u in [-0.1, 0.1] cannot bring the velocity of x_1 to 5.
        qp.lbu[0].fill(-0.1);
        qp.ubu[0].fill(0.1);
        qp.lbx[1][1] = 5.0;
        let info = ipm.solve(&qp, &mut sol, true);
        assert_eq!(info.status, QpStatus::PrimalInfeasible);
        assert!(info.objective.is_nan());
        assert_eq!(sol, plan);
        qp.lbx[1][1] = f64::NEG_INFINITY;
        qp.q_grad[2][0] = f64::NAN;
        assert_eq!(ipm.solve(&qp, &mut sol, true).status, QpStatus::NanInData);
        assert_eq!(sol, plan);
    }
}

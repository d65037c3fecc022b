//! Settings of the SQP-RTI solver, each with a documented default, and their validation.

use crate::error::Error;

/// What `prepare()` does with the previous solution before linearising.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ShiftMode {
    /// Shift the plan one stage forward (`x_k <- x_{k+1}`, `u_k <- u_{k+1}`), repeat the
    /// last input and re-simulate the last state `x_N = F(x_{N-1}, u_{N-1}, p_{N-1})`.
    /// The right choice when consecutive calls are one sampling interval apart.
    Shift,
    /// Keep the plan as it is (warm start in place), for calls that are not one
    /// interval apart or a problem solved repeatedly at the same time.
    Keep,
}

/// The Hessian of the QP each SQP iteration solves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Hessian {
    /// `J' W J` of the least-squares residuals (plus the Hessian of a general cost, when
    /// the model declares one): no second derivatives of the model, positive
    /// semi-definite, linear convergence. The real-time default.
    GaussNewton,
    /// The Hessian of the Lagrangian: the residuals' second derivatives weighted by
    /// `W (y - y_ref)`, the general costs', the discrete dynamics' weighted by the
    /// dynamics multipliers and the constraints' weighted by theirs (the previous QP's
    /// multipliers). Needs a model with Hessians (`#[ocp(hessians)]`) and a discretisation
    /// with second derivatives. Where the Hessian is indefinite the QP is convexified
    /// without changing its solution wherever the problem is locally convex (curvature
    /// across the active rows, then the structure-preserving convexification of
    /// Verschueren et al. 2017), with an inertia shift `delta I` where it is not, so the
    /// QP stays convex (eigenvalues `>= SqpSettings::min_eigenvalue`). Quadratic
    /// convergence near a solution that satisfies the second-order conditions.
    Exact,
}

/// How a full SQP iteration takes its step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Globalization {
    /// `x <- x + alpha dx` with the fixed [`SqpSettings::step_length`] (acados's
    /// fixed-step globalisation). The real-time default.
    FixedStep,
    /// Backtracking line search on the L1 merit function `cost + soft penalties + nu *
    /// (dynamics defects + hard constraint violations)`, `nu` at least the largest QP
    /// multiplier: the step is halved from `step_length` until the Armijo condition
    /// holds (down to [`SqpSettings::min_step_length`]). Multipliers move with the same
    /// step length.
    MeritBacktracking,
}

/// Settings of [`super::SqpRti`], checked by [`SqpSettings::validate`] at construction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SqpSettings {
    /// SQP iterations per `feedback` call. Default 1: the real-time iteration (one QP
    /// per sampling instant). More iterations run full SQP on the same `x0` until
    /// [`Self::step_tolerance`] is met, re-linearising inside `feedback`.
    pub max_iterations: usize,
    /// Full SQP stops when the infinity norm of the primal step `(dx, du)` falls below
    /// this. Default `1e-8`. Unused in RTI mode.
    pub step_tolerance: f64,
    /// Step length `alpha` in `(0, 1]` applied to every QP step (acados's fixed-step
    /// globalisation). Default 1 (full Gauss-Newton steps). There is no line search:
    /// Gauss-Newton with full steps converges locally, which is what RTI relies on.
    pub step_length: f64,
    /// Levenberg-Marquardt term `lm * I` added to the Gauss-Newton Hessian of every
    /// stage. Default 0.
    pub levenberg_marquardt: f64,
    /// How the previous solution becomes the next linearisation point. Default
    /// [`ShiftMode::Shift`].
    pub shift: ShiftMode,
    /// Warm-start the QP solver with its previous (shifted) solution. Default `true`.
    pub warm_start_qp: bool,
    /// When a warm-started QP solve does not end `Solved`, solve the same QP once more
    /// from a cold start before giving up (an interior-point warm start can stall near a
    /// changed active set). Default `true`. Both solves count in the stats.
    pub retry_cold_qp: bool,
    /// The QP's Hessian. Default [`Hessian::GaussNewton`].
    pub hessian: Hessian,
    /// Smallest eigenvalue a stage's Hessian block `[Q S'; S R]` may have before the QP is
    /// convexified (exact Hessian, or a model with a general cost), and the curvature the
    /// convexification leaves in the directions it moves to earlier stages. Default `1e-6`.
    pub min_eigenvalue: f64,
    /// The step rule of full SQP. Default [`Globalization::FixedStep`].
    pub globalization: Globalization,
    /// Smallest step length the line search tries before it takes that step anyway.
    /// Default `1e-4`.
    pub min_step_length: f64,
    /// Full SQP also stops when the KKT residuals of the NLP at the current iterate
    /// (stationarity of the Lagrangian, dynamics defects and constraint violations,
    /// complementarity; infinity norms, see [`crate::SqpStats::kkt`]) are all below this.
    /// With it set, a step below [`Self::step_tolerance`] ends the run as
    /// [`crate::SqpStatus::MinStep`] unless the residuals are met too, and the QP solver is
    /// asked for solutions this accurate ([`crate::qp::QpSolver::require_accuracy`]: the
    /// interior point lowers its tolerances to it). Default 0: not checked (the step
    /// tolerance decides).
    pub kkt_tolerance: f64,
}

impl Default for SqpSettings {
    fn default() -> Self {
        Self {
            max_iterations: 1,
            step_tolerance: 1e-8,
            step_length: 1.0,
            levenberg_marquardt: 0.0,
            shift: ShiftMode::Shift,
            warm_start_qp: true,
            retry_cold_qp: true,
            hessian: Hessian::GaussNewton,
            min_eigenvalue: 1e-6,
            globalization: Globalization::FixedStep,
            min_step_length: 1e-4,
            kkt_tolerance: 0.0,
        }
    }
}

impl SqpSettings {
    /// Settings for full SQP to convergence: up to `max_iterations` Gauss-Newton steps,
    /// the plan kept between calls ([`ShiftMode::Keep`]), so that solving again from the
    /// same `x0` starts at the converged plan. For full SQP once per sampling interval of
    /// a closed loop, set `shift: ShiftMode::Shift`.
    pub fn full_sqp(max_iterations: usize) -> Self {
        Self {
            max_iterations,
            shift: ShiftMode::Keep,
            ..Self::default()
        }
    }

    /// Full SQP with the exact Hessian and the merit line search, stopping on KKT
    /// residuals below `kkt_tolerance` (or a step below `step_tolerance`), the plan kept
    /// between calls: what an NLP solver does, for problems solved to convergence.
    pub fn exact_newton(max_iterations: usize, kkt_tolerance: f64) -> Self {
        Self {
            hessian: Hessian::Exact,
            globalization: Globalization::MeritBacktracking,
            kkt_tolerance,
            ..Self::full_sqp(max_iterations)
        }
    }

    /// Checks every field's range.
    pub fn validate(&self) -> Result<(), Error> {
        if !(self.min_eigenvalue.is_finite() && self.min_eigenvalue > 0.0) {
            return Err(Error::InvalidSetting {
                name: "min_eigenvalue",
                reason: "must be finite and > 0",
            });
        }
        if !(self.min_step_length > 0.0 && self.min_step_length <= 1.0) {
            return Err(Error::InvalidSetting {
                name: "min_step_length",
                reason: "must be in (0, 1]",
            });
        }
        if !(self.kkt_tolerance.is_finite() && self.kkt_tolerance >= 0.0) {
            return Err(Error::InvalidSetting {
                name: "kkt_tolerance",
                reason: "must be finite and >= 0",
            });
        }
        if self.max_iterations == 0 {
            return Err(Error::InvalidSetting {
                name: "max_iterations",
                reason: "must be at least 1",
            });
        }
        if !(self.step_tolerance.is_finite() && self.step_tolerance >= 0.0) {
            return Err(Error::InvalidSetting {
                name: "step_tolerance",
                reason: "must be finite and >= 0",
            });
        }
        if !(self.step_length > 0.0 && self.step_length <= 1.0) {
            return Err(Error::InvalidSetting {
                name: "step_length",
                reason: "must be in (0, 1]",
            });
        }
        if !(self.levenberg_marquardt.is_finite() && self.levenberg_marquardt >= 0.0) {
            return Err(Error::InvalidSetting {
                name: "levenberg_marquardt",
                reason: "must be finite and >= 0",
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_valid_rti() {
        let s = SqpSettings::default();
        assert!(s.validate().is_ok());
        assert_eq!(s.max_iterations, 1);
    }

    #[test]
    fn out_of_range_fields_are_named() {
        let bad = [
            SqpSettings {
                max_iterations: 0,
                ..Default::default()
            },
            SqpSettings {
                step_length: 0.0,
                ..Default::default()
            },
            SqpSettings {
                step_length: f64::NAN,
                ..Default::default()
            },
            SqpSettings {
                levenberg_marquardt: -1.0,
                ..Default::default()
            },
            SqpSettings {
                step_tolerance: f64::INFINITY,
                ..Default::default()
            },
        ];
        let names = [
            "max_iterations",
            "step_length",
            "step_length",
            "levenberg_marquardt",
            "step_tolerance",
        ];
        for (s, name) in bad.iter().zip(names) {
            match s.validate() {
                Err(Error::InvalidSetting { name: n, .. }) => assert_eq!(n, name),
                other => panic!("expected InvalidSetting({name}), got {other:?}"),
            }
        }
    }
}

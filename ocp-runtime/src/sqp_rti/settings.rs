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

    /// Checks every field's range.
    pub fn validate(&self) -> Result<(), Error> {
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

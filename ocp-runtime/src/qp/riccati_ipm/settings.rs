//! Settings of the Riccati interior-point solver, with documented defaults and a validate step.

use crate::qp::SettingError;

/// Settings of [`RiccatiIpm`](super::RiccatiIpm).
///
/// Tolerances are absolute infinity norms, as in HPIPM: stationarity of the Lagrangian
/// (`res_g`), dynamics defects (`res_b`), inequality residuals (`res_d`) and the largest
/// complementarity product `lam t` (`res_m`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IpmSettings {
    /// Iteration cap. Default 50.
    pub max_iter: usize,
    /// Stationarity tolerance. Default 1e-6.
    pub tol_stationarity: f64,
    /// Dynamics (equality) tolerance. Default 1e-6.
    pub tol_equality: f64,
    /// Inequality residual tolerance. Default 1e-6.
    pub tol_inequality: f64,
    /// Complementarity tolerance on the largest product `lam * t`. Default 1e-6.
    pub tol_complementarity: f64,
    /// Initial barrier parameter of a cold start: multipliers start at `mu0 / t`.
    /// Default 1.0.
    pub mu0: f64,
    /// Barrier parameter a warm start is pushed to: slacks and multipliers of the
    /// previous solution are raised so that every product is at least `mu_warm`.
    /// Default 1e-4 (on the tray sequences 1e-2: 5.3, 1e-3: 4.9, 1e-4: 4.6, 1e-5: 4.5
    /// iterations a solve; 1e-4 keeps a margin from the boundary).
    pub mu_warm: f64,
    /// Scale of the warm start's barrier parameter with the start's distance from the new
    /// QP: with a positive value, a warm start is pushed to
    /// `clamp(mu_warm_defect_scale * d, mu_warm, mu_warm_max)`, where `d` is its largest
    /// dynamics defect (how far x0 and the data moved since the solution it comes from).
    /// A start that is nearly right then stays close to the boundary (few iterations),
    /// one after a jump (measurement noise) is moved into the interior first (without it,
    /// on the tray with 0.1 N wrench noise and `mu_warm = 1e-8`, single solves took up to
    /// 68 iterations, against 41 with a scale of 1e-6). Default 0 (off: always `mu_warm`).
    pub mu_warm_defect_scale: f64,
    /// Upper end of the barrier parameter with `mu_warm_defect_scale`. Default 1e-4.
    pub mu_warm_max: f64,
    /// Smallest constraint slack `t` (and soft slack) of a cold starting point. Default 1.0:
    /// with smaller values a start far outside the bounds gets huge multipliers and stalls.
    pub t_min_init: f64,
    /// Whether `solve(.., warm_start = true)` really warm starts from the given solution.
    /// Default `true`; with `false` every solve is a cold start.
    pub warm_start: bool,
    /// A warm start is used only when its largest dynamics defect
    /// `|B u + A x + b - x+|_inf` is at most this fraction of the cold start's (`v = 0`);
    /// otherwise the solve starts cold. Default 0.5.
    pub warm_start_defect_ratio: f64,
    /// Fraction-to-boundary factor of a short step. With `m` the longest step keeping
    /// the slacks and multipliers nonnegative, a step `m < 1` is shortened to
    /// `m ((1 - m) fraction_to_boundary + m fraction_to_boundary_max)` (HPIPM's rule); a
    /// step `m >= 1` is taken in full. Default 0.99.
    pub fraction_to_boundary: f64,
    /// Fraction-to-boundary factor approached as the step `m` nears 1 (see
    /// `fraction_to_boundary`). Default 0.9999999: near the solution, where the blocking
    /// component is a slack or multiplier of an active / inactive row heading to zero,
    /// the step is all but full, so the linear residuals drop by about 1e-7 instead of
    /// the 5e-3 a fixed factor of 0.995 leaves (on the tray MPC's warm starts this ends
    /// two thirds of the solves one iteration earlier, 3 -> 2).
    pub fraction_to_boundary_max: f64,
    /// Multiplier size above which the Farkas infeasibility test is run. Default 1e6.
    pub infeasibility_lambda: f64,
    /// Relative tolerance of the Farkas certificate. Default 1e-6.
    pub infeasibility_tol: f64,
    /// Smallest Cholesky pivot of `H_bar_uu`, relative to its diagonal entry before
    /// elimination (at least 1): smaller nonnegative pivots (rounding) are raised to it, a
    /// clearly negative pivot is a numerical failure. Default 1e-13.
    pub pivot_tol: f64,
    /// Warm-start rescue: when an iteration of a warm-started solve can step less than
    /// this fraction of its direction (a start whose small slacks and multipliers sit on
    /// the wrong side of an active-set change: the steps stall at lengths of 1e-3 and
    /// below), the slacks and multipliers are rebuilt once around the same primal start
    /// with the larger push `mu_warm_max`, and the solve goes on from there (the
    /// iterations already spent count). Lets `mu_warm` be tiny, so that a start on the
    /// right active set converges in one or two iterations, without paying for it where
    /// the active set changes. Default 0 (off).
    pub warm_restart_step: f64,
    /// Active-set phase of warm-started solves: up to this many working-set guesses
    /// (one factorisation each) of a primal-dual active-set method on the Riccati
    /// recursion before the interior-point loop, which starts from the warm start as
    /// usual when the phase does not end at a point passing the termination test (see
    /// the `active_set` module). Where the warm start's active set is right or a few
    /// rows off, as between the samples of an SQP real-time iteration, this replaces the
    /// interior-point iterations an active-set change costs. After the phase gives up,
    /// the interior-point loop starts with the warm start pushed to `mu_warm_max` (the
    /// failure says the active set changed: the start the rescue of `warm_restart_step`
    /// would build after a stalled step). The solve's iterations count the phase's
    /// factorisations too. Default 0 (off).
    pub active_set_iterations: usize,
    /// Penalty weight `rho` holding the active-set phase's pinned rows at their bounds
    /// (its multiplier updates make the pin exact; larger is fewer updates, up to the
    /// conditioning the factorisation tolerates). Default 1e8.
    pub active_set_penalty: f64,
    /// Iterative-refinement steps on the corrector direction (HPIPM's robust mode): taken
    /// while the unreduced Newton residual is above `tol_stationarity / 10`. Default 2.
    pub refinement_steps: usize,
    /// Static regularisation added to every stage Hessian diagonal when a factorisation
    /// fails, before giving up with [`QpStatus::NumericalFailure`](crate::qp::QpStatus).
    /// Default 1e-8.
    pub regularization: f64,
}

impl Default for IpmSettings {
    fn default() -> Self {
        Self {
            max_iter: 50,
            tol_stationarity: 1e-6,
            tol_equality: 1e-6,
            tol_inequality: 1e-6,
            tol_complementarity: 1e-6,
            mu0: 1.0,
            mu_warm: 1e-4,
            mu_warm_defect_scale: 0.0,
            mu_warm_max: 1e-4,
            t_min_init: 1.0,
            warm_restart_step: 0.0,
            warm_start: true,
            warm_start_defect_ratio: 0.5,
            fraction_to_boundary: 0.99,
            fraction_to_boundary_max: 0.9999999,
            infeasibility_lambda: 1e6,
            infeasibility_tol: 1e-6,
            pivot_tol: 1e-13,
            active_set_iterations: 0,
            active_set_penalty: 1e8,
            refinement_steps: 2,
            regularization: 1e-8,
        }
    }
}

impl IpmSettings {
    /// Settings for real-time iterations, where each QP is the previous one moved by one
    /// interval and a new `x0`. The defaults, except:
    /// - the warm start is kept when its dynamics defect is no worse than a cold start's
    ///   (`warm_start_defect_ratio = 1`): each RTI step hands the QP a zero primal step
    ///   with the shifted multipliers and slacks, whose defect equals the cold start's
    ///   after the jump of x0;
    /// - it is pushed into the interior only to `mu_warm = 1e-12`: where the active set
    ///   stays, the shifted solution is already on the new QP's central path and
    ///   converges in one iteration; where it changes, a solve whose step falls below 1 %
    ///   is restarted once from the same primal start at `mu_warm_max = 1e-4`
    ///   (`warm_restart_step = 0.01`);
    /// - the active-set phase (`active_set_iterations = 6`) tries the working set of the
    ///   shifted solution first, one factorisation per guess;
    /// - no iterative refinement (`refinement_steps = 0`, HPIPM's speed mode).
    ///
    /// Their effect on the tray MPC's iteration counts is in docs/design/ocp-runtime.md.
    pub fn real_time() -> Self {
        Self {
            warm_start_defect_ratio: 1.0,
            mu_warm: 1e-12,
            mu_warm_max: 1e-4,
            warm_restart_step: 0.01,
            refinement_steps: 0,
            active_set_iterations: 6,
            ..Default::default()
        }
    }

    /// The defaults with all four tolerances (stationarity, dynamics, inequalities,
    /// complementarity) at `tol`: e.g. QP solves well below an SQP's KKT tolerance, so
    /// that the residuals it measures are the NLP's and not where the QP stopped.
    pub fn with_tolerance(tol: f64) -> Self {
        Self {
            tol_stationarity: tol,
            tol_equality: tol,
            tol_inequality: tol,
            tol_complementarity: tol,
            ..Default::default()
        }
    }

    /// Checks that every setting is in its allowed range.
    pub fn validate(&self) -> Result<(), SettingError> {
        let bad = |name, value, allowed| {
            Err(SettingError {
                solver: "Riccati IPM",
                name,
                value,
                allowed,
            })
        };
        if self.max_iter == 0 {
            return bad("max_iter", 0.0, "must be at least 1");
        }
        let positive = [
            ("tol_stationarity", self.tol_stationarity),
            ("tol_equality", self.tol_equality),
            ("tol_inequality", self.tol_inequality),
            ("tol_complementarity", self.tol_complementarity),
            ("mu0", self.mu0),
            ("mu_warm", self.mu_warm),
            ("mu_warm_max", self.mu_warm_max),
            ("t_min_init", self.t_min_init),
            ("infeasibility_lambda", self.infeasibility_lambda),
            ("infeasibility_tol", self.infeasibility_tol),
            ("pivot_tol", self.pivot_tol),
            ("regularization", self.regularization),
            ("warm_start_defect_ratio", self.warm_start_defect_ratio),
            ("active_set_penalty", self.active_set_penalty),
        ];
        for (name, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return bad(name, value, "must be finite and > 0");
            }
        }
        let scale = self.mu_warm_defect_scale;
        if !(scale.is_finite() && scale >= 0.0) {
            return bad("mu_warm_defect_scale", scale, "must be finite and >= 0");
        }
        if self.mu_warm_max < self.mu_warm {
            return bad("mu_warm_max", self.mu_warm_max, "must be at least mu_warm");
        }
        let r = self.warm_restart_step;
        if !(0.0..1.0).contains(&r) {
            return bad("warm_restart_step", r, "must lie in [0, 1)");
        }
        let f = self.fraction_to_boundary;
        if !(f > 0.0 && f < 1.0) {
            return bad("fraction_to_boundary", f, "must lie in (0, 1)");
        }
        let f_max = self.fraction_to_boundary_max;
        if !(f_max >= f && f_max < 1.0) {
            return bad(
                "fraction_to_boundary_max",
                f_max,
                "must lie in [fraction_to_boundary, 1)",
            );
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_and_bad_values_are_named() {
        assert_eq!(IpmSettings::default().validate(), Ok(()));
        let s = IpmSettings {
            tol_equality: -1.0,
            ..IpmSettings::default()
        };
        let e = s.validate().unwrap_err();
        assert!(e.to_string().contains("tol_equality"), "{e}");
        let s = IpmSettings {
            fraction_to_boundary: 1.0,
            ..IpmSettings::default()
        };
        assert_eq!(
            s.validate(),
            Err(SettingError {
                solver: "Riccati IPM",
                name: "fraction_to_boundary",
                value: 1.0,
                allowed: "must lie in (0, 1)",
            })
        );
        let s = IpmSettings {
            fraction_to_boundary_max: 1.0,
            ..IpmSettings::default()
        };
        assert_eq!(s.validate().unwrap_err().name, "fraction_to_boundary_max");
        let s = IpmSettings {
            fraction_to_boundary_max: 0.9,
            ..IpmSettings::default()
        };
        assert!(s.validate().is_err());
        for bad in [-0.1, 1.0, f64::NAN] {
            let s = IpmSettings {
                warm_restart_step: bad,
                ..IpmSettings::default()
            };
            assert_eq!(s.validate().unwrap_err().name, "warm_restart_step", "{bad}");
        }
        let s = IpmSettings {
            max_iter: 0,
            ..IpmSettings::default()
        };
        assert_eq!(s.validate().unwrap_err().name, "max_iter");
        let s = IpmSettings {
            mu_warm_defect_scale: -1.0,
            ..IpmSettings::default()
        };
        assert_eq!(s.validate().unwrap_err().name, "mu_warm_defect_scale");
        let s = IpmSettings {
            mu_warm_max: 1e-6,
            ..IpmSettings::default()
        };
        assert!(s.validate().is_err(), "mu_warm_max below mu_warm");
    }
}

//! Settings of the dual active-set solver.

use crate::qp::SettingError;

/// Settings of [`DualActiveSet`](super::DualActiveSet).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DasSettings {
    /// Most working-set changes per solve. A cold solve adds about one row per active
    /// constraint and may drop and re-add some (the 58-state arm of `benches/scaling.rs`
    /// at N = 20, 280 inputs, needs more than 500 from cold); warm solves along an MPC
    /// trajectory need a few.
    pub max_iterations: usize,
    /// Largest accepted constraint violation (absolute, in the rows' units).
    pub primal_tol: f64,
    /// Multipliers may leave their range by this much before a row is dropped.
    pub dual_tol: f64,
    /// Relative pivot below which a row counts as linearly dependent on the working set.
    pub singular_tol: f64,
    /// Relative pivot floor of the Cholesky factorisation of `H`.
    pub pivot_tol: f64,
}

impl Default for DasSettings {
    fn default() -> Self {
        Self {
            max_iterations: 5000,
            primal_tol: 1e-7,
            dual_tol: 1e-10,
            singular_tol: 1e-10,
            pivot_tol: 1e-14,
        }
    }
}

impl DasSettings {
    /// Settings for real-time iterations: at most 400 working-set changes a solve (a few
    /// milliseconds for a 40-state, 7-input OCP at N = 10, inside an 8 ms period), where
    /// the default 5000 is sized for cold solves of long horizons; warm solves along an
    /// MPC trajectory need a few. A solve that reaches the cap is for a backup solver
    /// ([`crate::qp::Fallback`]).
    pub fn real_time() -> Self {
        Self {
            max_iterations: 400,
            ..Default::default()
        }
    }

    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), SettingError> {
        let pos = |name, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(SettingError {
                    solver: "dual active set",
                    name,
                    value,
                    allowed: "must be positive and finite",
                })
            }
        };
        if self.max_iterations == 0 {
            return Err(SettingError {
                solver: "dual active set",
                name: "max_iterations",
                value: 0.0,
                allowed: "must be at least 1",
            });
        }
        pos("primal_tol", self.primal_tol)?;
        pos("dual_tol", self.dual_tol)?;
        pos("singular_tol", self.singular_tol)?;
        pos("pivot_tol", self.pivot_tol)
    }
}

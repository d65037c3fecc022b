//! Settings the full-SQP tests share.

use ocp_runtime::qp::IpmSettings;
use ocp_runtime::{Globalization, Hessian, SqpSettings};

/// The KKT tolerance the full-SQP tests stop on.
pub const KKT_TOL: f64 = 1e-8;

/// QP solves far below the SQP's KKT tolerance, so that the complementarity the SQP
/// measures is the NLP's, not where the interior point stopped.
pub fn tight_ipm() -> IpmSettings {
    IpmSettings {
        max_iter: 100,
        ..IpmSettings::with_tolerance(1e-11)
    }
}

/// Full SQP with `hessian` and `globalization`, stopping on the KKT residuals at
/// [`KKT_TOL`] only (no step test), at most `max_iterations` iterations.
pub fn settings(
    hessian: Hessian,
    globalization: Globalization,
    max_iterations: usize,
) -> SqpSettings {
    SqpSettings {
        hessian,
        globalization,
        kkt_tolerance: KKT_TOL,
        step_tolerance: 0.0,
        ..SqpSettings::full_sqp(max_iterations)
    }
}

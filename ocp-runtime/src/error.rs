//! Errors of the integrators and the SQP-RTI solver: misuse and bad data.
//!
//! How a solve ended (solved, QP infeasible, ...) is not an error but a status
//! ([`crate::sqp_rti::SqpStatus`], [`crate::qp::QpStatus`]). Every variant here says what
//! is wrong and where; the variants raised in the control loop carry only `&'static str`
//! and numbers, so reporting them allocates nothing.

use crate::qp::QpError;

/// What a vector or matrix argument is, for error messages.
pub type What = &'static str;

/// Misuse (wrong dimensions, bad settings) or bad data (NaN or infinite values).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// A slice passed to a setter or to `feedback` has the wrong length.
    #[error("{what}: expected {expected} entries, got {got}")]
    DimensionMismatch {
        /// The argument (for example `"x0"`, `"y_ref"`, `"W"`).
        what: What,
        /// Length the model's dimensions require.
        expected: usize,
        /// Length given.
        got: usize,
    },
    /// A stage index is outside the range the quantity exists on.
    #[error("{what}: stage {stage} is out of range (valid stages: {first}..={last})")]
    StageOutOfRange {
        /// The quantity (for example `"state bounds"`).
        what: What,
        /// Stage given.
        stage: usize,
        /// First valid stage.
        first: usize,
        /// Last valid stage.
        last: usize,
    },
    /// A component index (of a state, input or constraint) is out of range.
    #[error("{what}: index {index} is out of range (size {size})")]
    IndexOutOfRange {
        /// The kind of component (for example `"soft state bound"`).
        what: What,
        /// Index given.
        index: usize,
        /// Number of components of that kind.
        size: usize,
    },
    /// A number that must be finite is NaN or infinite.
    #[error("{what}[stage {stage}][{index}] = {value} is not finite")]
    NonFinite {
        /// The quantity (`"x0"`, `"parameter"`, `"y_ref"`, `"W"`, ...).
        what: What,
        /// Stage of the entry (0 for quantities without stages, such as `x0`).
        stage: usize,
        /// Position of the entry within the stage's vector (row-major for matrices).
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// A lower bound is above its upper bound, or a bound is NaN.
    #[error("{what}[stage {stage}][{index}]: lower bound {lower} is not <= upper bound {upper}")]
    InvalidBounds {
        /// The kind of bound (`"state bounds"`, `"input bounds"`, `"path constraint bounds"`).
        what: What,
        /// Stage of the bound.
        stage: usize,
        /// Component index.
        index: usize,
        /// Lower bound given.
        lower: f64,
        /// Upper bound given.
        upper: f64,
    },
    /// A weight matrix is not symmetric.
    #[error("{what} at stage {stage} is not symmetric: entry ({row}, {col}) = {a} but ({col}, {row}) = {b}")]
    AsymmetricWeight {
        /// Which weight (`"W"` or `"W_N"`).
        what: What,
        /// Stage of the weight.
        stage: usize,
        /// Row of the offending pair.
        row: usize,
        /// Column of the offending pair.
        col: usize,
        /// Entry `(row, col)`.
        a: f64,
        /// Entry `(col, row)`.
        b: f64,
    },
    /// A penalty or weight that must be non-negative is negative.
    #[error("{what}[stage {stage}][{index}] = {value} must be >= 0")]
    Negative {
        /// The quantity (for example `"soft L1 penalty"`).
        what: What,
        /// Stage of the entry.
        stage: usize,
        /// Component index.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// A setting is out of its allowed range.
    #[error("invalid setting `{name}`: {reason}")]
    InvalidSetting {
        /// Name of the setting field.
        name: What,
        /// What is allowed.
        reason: What,
    },
    /// The same constraint was declared soft twice.
    #[error("{what} {index} is declared soft twice")]
    DuplicateSoft {
        /// The kind of constraint.
        what: What,
        /// Component index.
        index: usize,
    },
    /// The QP could not be set up for these dimensions.
    #[error("QP setup: {0}")]
    Qp(#[from] QpError),
    /// The QP backend could not be constructed: its own error, kept.
    #[error("QP backend: {0}")]
    QpBackend(BackendError),
}

/// What a QP backend's constructor may fail with: any error type, or a message (`String`,
/// `&str`); the bound of `SqpRti::new`'s `make_qp` and of the functions that pass one on.
pub trait IntoBackendError: Into<Box<dyn std::error::Error + Send + Sync>> {}

impl<E: Into<Box<dyn std::error::Error + Send + Sync>>> IntoBackendError for E {}

/// The error a QP backend's constructor returned, kept as it was (see
/// [`BackendError::inner`] to downcast it, for example to
/// [`SolverError`](crate::qp::SolverError)). Two are equal when their messages are.
#[derive(Debug, Clone)]
pub struct BackendError(std::sync::Arc<dyn std::error::Error + Send + Sync>);

impl BackendError {
    /// Wraps a backend's error (any error type, or a message).
    pub fn new(e: impl Into<Box<dyn std::error::Error + Send + Sync>>) -> Self {
        Self(std::sync::Arc::from(e.into()))
    }

    /// The backend's error itself.
    pub fn inner(&self) -> &(dyn std::error::Error + Send + Sync + 'static) {
        &*self.0
    }
}

impl std::fmt::Display for BackendError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

/// Transparent: the backend's own message, and its own source.
impl std::error::Error for BackendError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.0.source()
    }
}

impl PartialEq for BackendError {
    fn eq(&self, other: &Self) -> bool {
        self.0.to_string() == other.0.to_string()
    }
}

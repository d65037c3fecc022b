//! Errors of the object/contact model: bad data at construction, failed factorisations.

use thiserror::Error;

/// What is wrong with the object, contact or tray data handed to this module.
///
/// Returned by constructors (bad geometry or inertia) and by the few computations that
/// factorise a matrix built from caller data (a mass matrix that is not positive definite).
/// Never returned for a physical outcome such as sliding: that is a value of
/// [`SlipReport`](super::SlipReport).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ObjectError {
    /// A length, mass or coefficient that must be finite and positive is not.
    #[error("{what} must be finite and positive, got {value}")]
    NotPositive {
        /// Which quantity, e.g. "cuboid size along x".
        what: &'static str,
        /// The value given.
        value: f64,
    },
    /// A quantity that must be finite contains NaN or infinity.
    #[error("{what} must be finite")]
    NotFinite {
        /// Which quantity, e.g. "object pose on the tray".
        what: &'static str,
    },
    /// A 3x3 inertia matrix is not symmetric positive definite (or violates the
    /// triangle inequality of principal moments, so no mass distribution has it).
    #[error("{what} is not a physical inertia: {reason}")]
    BadInertia {
        /// Whose inertia, e.g. "cuboid inertia about its centre of mass".
        what: &'static str,
        /// Why it was rejected.
        reason: &'static str,
    },
    /// The contact points and cone edges do not span all six wrench directions, so
    /// `G F-hat_c` has no right inverse and the minimum-norm map of eq. (7) does not exist.
    #[error(
        "G F-hat_c does not have full row rank 6 (contact points collinear or cones degenerate)"
    )]
    RankDeficientGrasp,
    /// A matrix given by the caller is not symmetric positive definite where it must be.
    #[error("{what} is not symmetric positive definite (Cholesky failed)")]
    NotPositiveDefinite {
        /// Which matrix, e.g. "M-tilde of eq. (2)".
        what: &'static str,
    },
    /// The second-order-cone solver behind the slip check could not be set up.
    #[error("slip-check SOCP setup failed: {0}")]
    SolverSetup(String),
}

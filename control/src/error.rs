//! The crate's one error type.

/// What can go wrong in the control math. Every failure is typed; nothing returns NaN.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControlError {
    /// Matrices of incompatible shapes were passed in.
    #[error("dimension mismatch: {0}")]
    Dimension(String),
    /// A parameter is outside the range where the method is defined.
    #[error("invalid parameter {name}: {reason}")]
    InvalidParameter {
        /// Parameter name as the user knows it.
        name: &'static str,
        /// What was expected.
        reason: String,
    },
    /// An input matrix or vector holds NaN or infinity.
    #[error("non-finite value in {0}")]
    NonFinite(&'static str),
    /// The Riccati iteration did not converge (typically (A, B) not stabilisable or (A, Q) not
    /// detectable).
    #[error("Riccati equation: {0}")]
    Riccati(String),
    /// A linear system that must be solved is singular.
    #[error("singular system: {0}")]
    Singular(&'static str),
    /// The snapshot data cannot determine an operator (parked target, collinear data through the
    /// origin, too few pairs).
    #[error("degenerate snapshot data: {0}")]
    DegenerateData(String),
    /// The stability-constrained quadratic program failed.
    #[error("stability-constrained fit: {0}")]
    StableFit(String),
}

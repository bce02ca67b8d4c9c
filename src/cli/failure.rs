//! [`Failure`]: an error and the exit code it gets (see the `cli` module's exit codes).

/// A failure and the exit code it gets.
pub struct Failure {
    /// What went wrong (printed with its causes).
    pub error: anyhow::Error,
    /// The exit code.
    pub code: u8,
}

impl<E: Into<anyhow::Error>> From<E> for Failure {
    fn from(e: E) -> Self {
        Failure {
            error: e.into(),
            code: 1,
        }
    }
}

/// The input or an option was refused: exit code 2.
pub fn refused(e: impl Into<anyhow::Error>) -> Failure {
    Failure {
        error: e.into(),
        code: 2,
    }
}

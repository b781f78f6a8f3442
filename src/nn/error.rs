//! Errors of a forward pass: an inconsistent input, or a failure inside candle.

/// Why a forward pass could not run.
#[derive(Debug, thiserror::Error)]
pub enum NnError {
    /// The observation (or Q-network input) is inconsistent; names the field.
    #[error("invalid network input: {0}")]
    InvalidInput(String),
    /// A tensor operation failed (should not happen for a validated input).
    #[error("tensor computation failed: {0}")]
    Compute(#[from] candle_core::Error),
}

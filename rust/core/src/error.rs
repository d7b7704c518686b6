//! The crate's error type. Every fallible function of `auv_core` returns [`AuvError`];
//! the Python bindings map each variant to one Python exception class.

use thiserror::Error;

/// Errors raised by `auv_core`. The variants are distinct so the bindings can tell them
/// apart: configuration and value errors become `ValueError`, type errors `TypeError`.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum AuvError {
    /// A configuration field or argument is outside its allowed range.
    #[error("invalid {field} = {value}: {reason}")]
    InvalidConfig {
        /// Dotted path of the offending field, e.g. `limits.tau_u_max_n`.
        field: String,
        /// The value received, formatted.
        value: String,
        /// The allowed range or rule, phrased so the user can fix the input.
        reason: String,
    },
    /// An array argument has the wrong length or shape.
    #[error("shape mismatch for {what}: expected {expected}, got {got}")]
    ShapeMismatch {
        /// What the array is (e.g. `actions`).
        what: String,
        /// The expected shape, formatted.
        expected: String,
        /// The shape received, formatted.
        got: String,
    },
    /// An input value is NaN or infinite.
    #[error("non-finite {quantity} for env {env_index}: {value}")]
    NonFinite {
        /// The quantity (e.g. `action[1]`).
        quantity: String,
        /// Index of the env within its batch.
        env_index: usize,
        /// The value received.
        value: f64,
    },
    /// A serialized configuration could not be parsed (wrong type or unknown field).
    #[error("cannot parse configuration: {0}")]
    Parse(String),
    /// A buffer whose size the user chose cannot be allocated: more than the machine holds
    /// (see [`crate::alloc`]) or refused by the allocator. Nothing was computed.
    #[error("cannot allocate {what}: {bytes} bytes ({reason})")]
    OutOfMemory {
        /// What the buffer is and the sizes that set its length, e.g. `stats (num_envs = 4,
        /// episodes_per_env = 1000000000)`.
        what: String,
        /// The bytes requested.
        bytes: u128,
        /// Why it was refused.
        reason: String,
    },
    /// A long computation stopped because its interrupt check asked it to (a pending signal
    /// in the bindings). Its outputs are incomplete.
    #[error("interrupted")]
    Interrupted,
    /// A panic inside a step or an evaluation left the batch half-stepped; it refuses every
    /// further step, reset and evaluation.
    #[error("the batch is unusable after an internal error during {0}; create a new one")]
    Poisoned(String),
}

impl AuvError {
    /// Shorthand for [`AuvError::InvalidConfig`].
    pub fn invalid(field: impl Into<String>, value: impl std::fmt::Display, reason: impl Into<String>) -> Self {
        AuvError::InvalidConfig { field: field.into(), value: value.to_string(), reason: reason.into() }
    }
}

/// Result alias of the crate.
pub type Result<T> = std::result::Result<T, AuvError>;

/// Checks `lo <= value <= hi` (and finiteness), naming `field` in the error.
pub fn check_range(field: &str, value: f64, lo: f64, hi: f64) -> Result<()> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(AuvError::invalid(field, value, format!("must be finite and in [{lo}, {hi}]")))
    }
}

/// Checks `lo < value <= hi` (and finiteness), naming `field` in the error.
pub fn check_range_open_lo(field: &str, value: f64, lo: f64, hi: f64) -> Result<()> {
    if value.is_finite() && value > lo && value <= hi {
        Ok(())
    } else {
        Err(AuvError::invalid(field, value, format!("must be finite and in ({lo}, {hi}]")))
    }
}

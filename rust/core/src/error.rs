//! The crate's error type. Every fallible function of `auv_core` returns [`AuvError`];
//! the Python bindings map each variant to one Python exception class.

use thiserror::Error;

/// Errors raised by `auv_core`. The variants are distinct so the bindings can tell them
/// apart: configuration and value errors become `ValueError`, type errors `TypeError`.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum AuvError {
    /// A configuration field or argument is outside its allowed range.
    #[error("invalid {field} = {}: {}", readable(.value), readable(.reason))]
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
    #[error("non-finite {quantity} for env {env_index}: {}", readable(&.value.to_string()))]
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

/// `s` with every number that Rust's `Display` wrote out positionally but is very small or
/// very large (`0 < |x| < 1e-4` or `|x| >= 1e16`, where Python's `repr` switches too) in
/// exponent form: `1e-300` instead of 300 digits. Lossless: only a token that is exactly the
/// `Display` of an `f64` is rewritten, to the same value's shortest `{:e}` form; integers that
/// an `f64` cannot represent exactly (a large `u64`) and numbers inside names (`x0_m`) are
/// left alone.
pub fn readable(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let mut rest = s;
    let mut prev: Option<char> = None;
    while let Some(c) = rest.chars().next() {
        let starts = c.is_ascii_digit() || (c == '-' && tail(rest, 1).starts_with(|d: char| d.is_ascii_digit()));
        let inside_name = prev.is_some_and(|p| p.is_alphanumeric() || p == '_' || p == '.');
        let len = if starts && !inside_name {
            let sign = usize::from(c == '-');
            let mut end = sign + digits(tail(rest, sign));
            if tail(rest, end).starts_with('.') && tail(rest, end + 1).starts_with(|d: char| d.is_ascii_digit()) {
                end += 1 + digits(tail(rest, end + 1));
            }
            let token = rest.get(..end).unwrap_or(rest);
            out.push_str(&compact(token).unwrap_or_else(|| token.to_string()));
            token.len()
        } else {
            out.push(c);
            c.len_utf8()
        };
        prev = rest.get(..len).and_then(|t| t.chars().last());
        rest = tail(rest, len);
    }
    out
}

fn digits(t: &str) -> usize {
    t.find(|d: char| !d.is_ascii_digit()).unwrap_or(t.len())
}

fn tail(t: &str, from: usize) -> &str {
    t.get(from..).unwrap_or("")
}

fn compact(token: &str) -> Option<String> {
    let x: f64 = token.parse().ok()?;
    let big_or_small = x.abs() >= 1e16 || (x != 0.0 && x.abs() < 1e-4);
    (big_or_small && x.to_string() == token).then(|| format!("{x:e}"))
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

/// Tests only: the field an [`AuvError::InvalidConfig`] names; panics on anything else.
#[cfg(test)]
pub(crate) fn invalid_field<T: std::fmt::Debug>(r: Result<T>) -> String {
    match r {
        Err(AuvError::InvalidConfig { field, .. }) => field,
        other => panic!("expected InvalidConfig, got {other:?}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn readable_writes_tiny_and_huge_numbers_in_exponent_form_losslessly() {
        let tiny = format!("dt_s = {}", 1e-300);
        assert!(tiny.len() > 300);
        assert_eq!(readable(&tiny), "dt_s = 1e-300");
        assert_eq!(readable(&format!("[{}, {}]", -1e-7, 1e300)), "[-1e-7, 1e300]");
        assert_eq!(readable(&format!("{}", 1.5e20)), "1.5e20");
        // ordinary numbers, names with digits and integers an f64 cannot hold stay as they are
        for s in ["0.05", "in (0, 1]", "x0_m = 3", "100000", "env 12", "18446744073709551615", "a1.5e-9"] {
            assert_eq!(readable(s), s);
        }
        let e = AuvError::invalid("dt_s", 1e-300, format!("must be in ({}, 1]", 1e-200));
        assert_eq!(e.to_string(), "invalid dt_s = 1e-300: must be in (1e-200, 1]");
    }
}

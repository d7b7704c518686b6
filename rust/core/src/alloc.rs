//! Fallible allocation of the buffers whose size the user chooses (batch size, episodes,
//! horizon): a request larger than the machine's memory, or one the allocator refuses, is an
//! [`AuvError::OutOfMemory`] naming the buffer and its size, returned before any work is done,
//! instead of an abort (`memory allocation of N bytes failed`) or the OOM killer.
//!
//! The bound: [`memory_limit`], the machine's physical memory plus swap (`/proc/meminfo`;
//! unbounded where it cannot be read). A request above it cannot succeed; Linux would grant
//! it lazily (overcommit) and kill the process when the pages are touched. Requests below it
//! go through [`Vec::try_reserve_exact`], which reports a refusal (an address-space limit,
//! `ulimit -v`) as an error.

use std::sync::OnceLock;

use crate::error::{AuvError, Result};

/// The machine's physical memory in bytes (`MemTotal` of `/proc/meminfo`); `None` where that
/// cannot be read (any other OS).
pub fn memory_limit() -> Option<u128> {
    static LIMIT: OnceLock<Option<u128>> = OnceLock::new();
    *LIMIT.get_or_init(|| {
        let text = std::fs::read_to_string("/proc/meminfo").ok()?;
        let kib = |key: &str| -> Option<u128> {
            let line = text.lines().find(|l| l.starts_with(key))?;
            line.split_whitespace().nth(1)?.parse::<u128>().ok()
        };
        Some(kib("MemTotal:")? * 1024)
    })
}

/// Formats a byte count readably (`3.8 GiB`).
pub fn human_bytes(bytes: u128) -> String {
    const UNITS: [&str; 6] = ["bytes", "KiB", "MiB", "GiB", "TiB", "PiB"];
    // precision loss is irrelevant for a message
    #[allow(clippy::cast_precision_loss)]
    let mut v = bytes as f64;
    let mut unit = 0;
    while v >= 1024.0 && unit + 1 < UNITS.len() {
        v /= 1024.0;
        unit += 1;
    }
    match (unit, UNITS.get(unit)) {
        (0, _) | (_, None) => format!("{bytes} bytes"),
        (_, Some(u)) => format!("{v:.1} {u}"),
    }
}

/// `count` values of `size` bytes each, as a byte count that cannot overflow.
pub fn bytes_of(count: u128, size: usize) -> u128 {
    count.saturating_mul(size as u128)
}

/// Checks that `bytes` (what `what` needs in all) fits in [`memory_limit`].
///
/// # Errors
/// [`AuvError::OutOfMemory`] when it does not.
pub fn check_budget(what: &str, bytes: u128) -> Result<()> {
    match memory_limit() {
        Some(limit) if bytes > limit => Err(AuvError::OutOfMemory {
            what: what.to_string(),
            bytes,
            reason: format!("{} needed, more than this machine's memory ({})", human_bytes(bytes), human_bytes(limit)),
        }),
        _ => Ok(()),
    }
}

/// An empty vector with room for exactly `len` elements, allocated fallibly.
///
/// # Errors
/// [`AuvError::OutOfMemory`] naming `what` when the allocation is refused or the size overflows.
pub fn try_with_capacity<T>(what: &str, len: usize) -> Result<Vec<T>> {
    let mut v = Vec::new();
    v.try_reserve_exact(len).map_err(|e| {
        let bytes = bytes_of(len as u128, std::mem::size_of::<T>());
        AuvError::OutOfMemory {
            what: what.to_string(),
            bytes,
            reason: format!("{} refused by the allocator: {e}", human_bytes(bytes)),
        }
    })?;
    Ok(v)
}

/// `vec![value; len]`, allocated fallibly.
///
/// # Errors
/// As [`try_with_capacity`].
pub fn try_vec<T: Clone>(what: &str, len: usize, value: T) -> Result<Vec<T>> {
    let mut v = try_with_capacity(what, len)?;
    v.resize(len, value);
    Ok(v)
}

/// `(0..len).map(f).collect()`, allocated fallibly.
///
/// # Errors
/// As [`try_with_capacity`].
pub fn try_from_fn<T>(what: &str, len: usize, f: impl FnMut(usize) -> T) -> Result<Vec<T>> {
    let mut v = try_with_capacity(what, len)?;
    v.extend((0..len).map(f));
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_impossible_request_is_an_error_naming_the_buffer() {
        let e = try_vec::<u64>("stats (episodes_per_env = 1e18)", usize::MAX / 8, 0).unwrap_err();
        let AuvError::OutOfMemory { what, bytes, .. } = e else { panic!("{e:?}") };
        assert!(what.contains("episodes_per_env"));
        assert!(bytes >= (usize::MAX / 8) as u128 * 8);
        let v = try_vec("small", 3, 7u8).unwrap();
        assert_eq!(v, [7, 7, 7]);
        assert_eq!(try_from_fn("idx", 4, |i| i * 2).unwrap(), [0, 2, 4, 6]);
    }

    #[test]
    fn the_budget_is_the_machines_memory() {
        if let Some(limit) = memory_limit() {
            assert!(limit > 1 << 20);
            assert!(check_budget("x", limit).is_ok());
            let e = check_budget("the batch (num_envs = 7)", limit + 1).unwrap_err();
            assert!(e.to_string().contains("num_envs = 7"), "{e}");
        }
        assert_eq!(human_bytes(512), "512 bytes");
        assert_eq!(human_bytes(3 << 30), "3.0 GiB");
    }
}

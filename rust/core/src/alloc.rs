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
    v.try_reserve_exact(len).map_err(|e| refused::<T>(what, len, &e.to_string()))?;
    Ok(v)
}

/// The error of an allocation of `len` values of `T` for `what` that failed for `why`.
fn refused<T>(what: &str, len: usize, why: &str) -> AuvError {
    let bytes = bytes_of(len as u128, std::mem::size_of::<T>());
    AuvError::OutOfMemory {
        what: what.to_string(),
        bytes,
        reason: format!("{} refused by the allocator: {why}", human_bytes(bytes)),
    }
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

/// The alignment of a [`LineBuf`]: a cache line.
pub const LINE_BYTES: usize = 64;

/// A fixed-length buffer of `T` that starts on a cache line ([`LINE_BYTES`]), allocated
/// fallibly: the per-env state of a batch, one buffer per field
/// (`batch::soa`). Otherwise a `Vec<T>` that never grows; it derefs to `[T]`.
///
/// Why the alignment: the vectorised step loads and stores each field eight `f64` (one
/// AVX-512 register, 64 bytes) at a time. From a `Vec`, a large buffer starts 16 bytes into a
/// line (the allocator's header), so every such access spans two lines, and on two threads
/// the line where one thread's range of envs ends and the next one's begins is written by
/// both (`docs/performance.md`, "Aligned state"). Results do not depend on it: the
/// arithmetic of each env is the same.
pub struct LineBuf<T> {
    ptr: std::ptr::NonNull<T>,
    /// Initialised elements (all of them once built).
    len: usize,
    /// Elements allocated for.
    cap: usize,
    _owns: std::marker::PhantomData<T>,
}

// SAFETY: a `LineBuf<T>` owns its elements as a `Vec<T>` does; sending or sharing it sends or
// shares them.
unsafe impl<T: Send> Send for LineBuf<T> {}
// SAFETY: as above.
unsafe impl<T: Sync> Sync for LineBuf<T> {}

impl<T> LineBuf<T> {
    fn layout(cap: usize) -> Option<std::alloc::Layout> {
        std::alloc::Layout::array::<T>(cap).ok()?.align_to(LINE_BYTES).ok()
    }

    /// `(0..len).map(f)`, in a buffer that starts on a cache line.
    ///
    /// # Errors
    /// [`AuvError::OutOfMemory`] naming `what` when the allocation is refused or the size
    /// overflows.
    pub fn try_from_fn(what: &str, len: usize, f: impl FnMut(usize) -> T) -> Result<Self> {
        Self::try_from_iter(what, (0..len).map(f))
    }

    /// The items of `items` in a buffer that starts on a cache line (room for its
    /// `ExactSizeIterator::len`; if it yields fewer, the buffer holds those).
    fn try_from_iter(what: &str, items: impl ExactSizeIterator<Item = T>) -> Result<Self> {
        let len = items.len();
        let layout = Self::layout(len).ok_or_else(|| refused::<T>(what, len, "the size overflows"))?;
        let ptr = if layout.size() == 0 {
            // nothing to allocate: a dangling pointer, aligned like an allocated one
            std::ptr::NonNull::new(std::ptr::without_provenance_mut::<T>(layout.align()))
                .ok_or_else(|| refused::<T>(what, len, "a zero alignment"))?
        } else {
            // SAFETY: the layout's size is not zero.
            let p = unsafe { std::alloc::alloc(layout) };
            std::ptr::NonNull::new(p.cast::<T>()).ok_or_else(|| refused::<T>(what, len, "no memory"))?
        };
        // the elements written so far are dropped, and the memory freed, if `items` panics
        let mut buf = LineBuf { ptr, len: 0, cap: len, _owns: std::marker::PhantomData };
        for (i, v) in items.take(len).enumerate() {
            // SAFETY: `i < cap`: within the allocation, and not yet initialised.
            unsafe { buf.ptr.as_ptr().add(i).write(v) };
            buf.len = i + 1;
        }
        Ok(buf)
    }
}

impl<T> Drop for LineBuf<T> {
    fn drop(&mut self) {
        // SAFETY: the first `len` elements are initialised and owned; the memory was allocated
        // with `layout(cap)` (which exists: it was checked at construction) unless it is empty.
        unsafe {
            std::ptr::drop_in_place(std::ptr::slice_from_raw_parts_mut(self.ptr.as_ptr(), self.len));
            if let Some(layout) = Self::layout(self.cap) {
                if layout.size() != 0 {
                    std::alloc::dealloc(self.ptr.as_ptr().cast::<u8>(), layout);
                }
            }
        }
    }
}

impl<T> std::ops::Deref for LineBuf<T> {
    type Target = [T];

    fn deref(&self) -> &[T] {
        // SAFETY: `len` initialised elements from an aligned, non-null pointer.
        unsafe { std::slice::from_raw_parts(self.ptr.as_ptr(), self.len) }
    }
}

impl<T> std::ops::DerefMut for LineBuf<T> {
    fn deref_mut(&mut self) -> &mut [T] {
        // SAFETY: as in `deref`, borrowed exclusively.
        unsafe { std::slice::from_raw_parts_mut(self.ptr.as_ptr(), self.len) }
    }
}

impl<'a, T> IntoIterator for &'a LineBuf<T> {
    type Item = &'a T;
    type IntoIter = std::slice::Iter<'a, T>;

    fn into_iter(self) -> Self::IntoIter {
        self.iter()
    }
}

impl<'a, T> IntoIterator for &'a mut LineBuf<T> {
    type Item = &'a mut T;
    type IntoIter = std::slice::IterMut<'a, T>;

    fn into_iter(self) -> Self::IntoIter {
        self.iter_mut()
    }
}

impl<T: Clone> Clone for LineBuf<T> {
    fn clone(&self) -> Self {
        match LineBuf::try_from_iter("a copy of a batch buffer", self.iter().cloned()) {
            Ok(b) => b,
            // as `Vec::clone` does when the allocator refuses
            Err(_) => std::alloc::handle_alloc_error(Self::layout(self.len).unwrap_or(std::alloc::Layout::new::<T>())),
        }
    }
}

impl<T: std::fmt::Debug> std::fmt::Debug for LineBuf<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.iter()).finish()
    }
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
        assert_eq!(*LineBuf::try_from_fn("idx", 4, |i| i * 2).unwrap(), [0, 2, 4, 6]);
    }

    #[test]
    fn line_buffers_start_on_a_line_and_drop_what_they_hold() {
        use std::rc::Rc;
        for len in [0usize, 1, 3, 1000, 4097] {
            let b = LineBuf::try_from_fn("f64s", len, |i| i as f64).unwrap();
            assert_eq!(b.len(), len);
            assert_eq!(b.as_ptr() as usize % LINE_BYTES, 0, "len {len}");
            assert!(b.iter().enumerate().all(|(i, v)| *v == i as f64));
            let c = b.clone();
            assert_eq!(&*c, &*b);
            assert_eq!(c.as_ptr() as usize % LINE_BYTES, 0);
        }
        // owned elements are dropped with the buffer, also when its construction panics
        let token = Rc::new(());
        let b = LineBuf::try_from_fn("rcs", 5, |_| Rc::clone(&token)).unwrap();
        assert_eq!(Rc::strong_count(&token), 6);
        drop(b);
        assert_eq!(Rc::strong_count(&token), 1);
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            LineBuf::try_from_fn("rcs", 5, |i| if i == 3 { panic!("in f") } else { Rc::clone(&token) })
        }));
        assert!(r.is_err());
        assert_eq!(Rc::strong_count(&token), 1);
        let e = LineBuf::<u64>::try_from_fn("state (num_envs = huge)", usize::MAX / 4, |_| 0).unwrap_err();
        assert!(e.to_string().contains("num_envs = huge"), "{e}");
        assert_eq!(format!("{:?}", LineBuf::try_from_fn("x", 2, |i| i).unwrap()), "[0, 1]");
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

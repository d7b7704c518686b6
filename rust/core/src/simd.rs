//! The instruction sets the vectorised passes are compiled for, and the macro that compiles
//! one body once per level and picks the build at run time. A leaf: it depends on nothing in
//! the crate, and `batch` and `policy` build on it.

/// Asks the CPU to bring the cache line at `p` into its caches ahead of a use: into every
/// level with `L1`, into L2 and up without (`_MM_HINT_T0`, `_MM_HINT_T1`). No effect on the
/// program's state (a hint never faults, whatever the address); a no-op on other
/// architectures.
#[inline(always)]
pub fn prefetch_line<const L1: bool>(p: *const u8) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0, _MM_HINT_T1};
        // SAFETY: a prefetch is a hint; it reads nothing the program sees and never faults.
        unsafe {
            if L1 {
                _mm_prefetch::<_MM_HINT_T0>(p.cast::<i8>());
            } else {
                _mm_prefetch::<_MM_HINT_T1>(p.cast::<i8>());
            }
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}

/// The instruction set the vectorised passes are compiled for. Results do not depend on it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SimdLevel {
    /// Baseline of the target (SSE2 on x86-64).
    Portable,
    /// AVX2 (4 doubles per instruction).
    Avx2,
    /// AVX-512F/DQ (8 doubles per instruction).
    Avx512,
}

impl SimdLevel {
    /// The widest level this CPU supports.
    pub fn detect() -> SimdLevel {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") && std::arch::is_x86_feature_detected!("avx512dq") {
                return SimdLevel::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                return SimdLevel::Avx2;
            }
        }
        SimdLevel::Portable
    }

    /// True when this CPU can run `self`.
    pub fn supported(self) -> bool {
        match self {
            SimdLevel::Portable => true,
            SimdLevel::Avx2 => matches!(SimdLevel::detect(), SimdLevel::Avx2 | SimdLevel::Avx512),
            SimdLevel::Avx512 => SimdLevel::detect() == SimdLevel::Avx512,
        }
    }
}

/// `fn $name(level: $crate::simd::SimdLevel, args) -> ret`: calls `$body(args)` compiled for `level`, i.e.
/// once with AVX-512F/DQ, once with AVX2 and once for the target's baseline (the body is
/// `#[inline(always)]`, so each build vectorises for its instruction set). `level` must be one
/// this CPU supports: [`SimdLevel::detect`]'s, or one [`SimdLevel::supported`] confirmed (the
/// batch's `Params::simd` is only ever set so).
macro_rules! simd_dispatch {
    ($(#[$m:meta])* fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? => $body:ident) => {
        $(#[$m])*
        fn $name(level: $crate::simd::SimdLevel, $($arg: $ty),*) $(-> $ret)? {
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2")]
            $(#[$m])*
            unsafe fn avx2($($arg: $ty),*) $(-> $ret)? {
                $body($($arg),*)
            }
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx512f,avx512dq")]
            $(#[$m])*
            unsafe fn avx512($($arg: $ty),*) $(-> $ret)? {
                $body($($arg),*)
            }
            #[inline(never)]
            $(#[$m])*
            fn portable($($arg: $ty),*) $(-> $ret)? {
                $body($($arg),*)
            }
            match level {
                // SAFETY: `level` is supported by this CPU (the macro's contract, above).
                #[cfg(target_arch = "x86_64")]
                $crate::simd::SimdLevel::Avx512 => unsafe { avx512($($arg),*) },
                // SAFETY: as above.
                #[cfg(target_arch = "x86_64")]
                $crate::simd::SimdLevel::Avx2 => unsafe { avx2($($arg),*) },
                _ => portable($($arg),*),
            }
        }
    };
}
pub(crate) use simd_dispatch;

//! Per-env random streams. Each env owns a ChaCha8 stream seeded from one `u64` (which the
//! Python layer draws from the env's `np_random`). Sampling is implemented here, not taken
//! from `rand`'s distributions, so that rollouts stay bit-identical across dependency updates.

use rand_chacha::ChaCha8Rng;
use rand_core::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

/// A seeded random stream with the few distributions the kernel uses.
///
/// Aligned to a 64-byte cache line: the generator's 256-byte buffer (with its read index in
/// the first word) then spans exactly four lines and its key one more, so drawing a few words
/// touches as few lines as it can (the per-env streams of a large batch live beyond the L2
/// cache; `docs/performance.md`, "Where the time goes").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[repr(align(64))]
pub struct EnvRng {
    inner: ChaCha8Rng,
}

impl EnvRng {
    /// A stream seeded from `seed`.
    pub fn new(seed: u64) -> Self {
        EnvRng { inner: ChaCha8Rng::seed_from_u64(seed) }
    }

    /// The next raw 64-bit word.
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        self.inner.next_u64()
    }

    /// Uniform on `[0, 1)` with 53 random bits.
    #[inline]
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform on `[lo, hi)` (returns `lo` when `hi <= lo`).
    #[inline]
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        if hi <= lo {
            // still consume one draw so the stream layout does not depend on the range
            let _ = self.next_u64();
            lo
        } else {
            lo + (hi - lo) * self.unit()
        }
    }

    /// Standard normal by the Box-Muller transform (two uniform draws, one output).
    #[inline]
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.unit(); // (0, 1]
        let u2 = self.unit();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// The two uniforms of one Box-Muller pair, from two words: `(1 - unit, unit)`, the first
    /// in `(0, 1]` (exactly `1 - k 2^-53`, never 0), the second in `[0, 1)`. [`EnvRng::normal`]
    /// and [`crate::fastmath::box_muller`] take them in this order.
    #[inline]
    pub fn unit_pair(&mut self) -> (f64, f64) {
        let u1 = 1.0 - self.unit();
        (u1, self.unit())
    }

    /// A uniformly random point in the disc of radius `radius` centred at the origin.
    #[inline]
    pub fn in_disc(&mut self, radius: f64) -> (f64, f64) {
        let rho = radius * self.unit().sqrt();
        let th = std::f64::consts::TAU * self.unit();
        (rho * th.cos(), rho * th.sin())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_stream_and_sane_moments() {
        let mut a = EnvRng::new(7);
        let mut b = EnvRng::new(7);
        let mut c = EnvRng::new(8);
        assert_eq!(a.next_u64(), b.next_u64());
        assert_ne!(a.next_u64(), c.next_u64());
        let n = 200_000;
        let (mut s, mut s2) = (0.0, 0.0);
        for _ in 0..n {
            let z = a.normal();
            s += z;
            s2 += z * z;
        }
        let mean = s / n as f64;
        let var = s2 / n as f64 - mean * mean;
        assert!(mean.abs() < 0.01 && (var - 1.0).abs() < 0.01, "mean {mean} var {var}");
        for _ in 0..1000 {
            let u = a.uniform(-2.0, 3.0);
            assert!((-2.0..3.0).contains(&u));
        }
    }
}

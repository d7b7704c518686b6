//! Per-env random streams. Each env owns a ChaCha8 stream seeded from one `u64` (which the
//! Python layer draws from the env's `np_random`). Sampling is implemented here, not taken
//! from `rand`'s distributions, so that rollouts stay bit-identical across dependency updates.
//!
//! The within-episode draws of the randomisation come from one of two layouts:
//! - buffered streams (task versions 0 to 3): two more [`EnvRng`]s per env, seeded at each
//!   episode start, read word by word;
//! - a counter-based generator (task version 4, `streams = "counter"`): the ChaCha8 block
//!   function keyed per episode ([`CounterKey`]) and evaluated at the counter `c`, the number
//!   of control steps since the episode started ([`chacha8_block`]). Block `c` holds all the
//!   randomness of step boundary `c` in fixed slots ([`BLOCK_PROC`], [`BLOCK_NOISE`]), so the
//!   blocks of many envs are computed together across lanes ([`chacha8_lanes`]) with no
//!   per-env buffer: a block depends on the key and the counter only, never on the batch.
//!
//! Both feed the processes through [`Units`].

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

/// A source of uniform variates for the randomisation's processes: an [`EnvRng`] (53-bit
/// uniforms, task versions 0 to 3) or the slots of a counter-based block ([`BlockUnits`],
/// 32-bit uniforms, task version 4).
pub trait Units {
    /// Uniform on `[0, 1)`.
    fn unit(&mut self) -> f64;

    /// The two uniforms of one Box-Muller pair: `(1 - unit, unit)`, the first in `(0, 1]`
    /// (never 0), the second in `[0, 1)`.
    #[inline]
    fn unit_pair(&mut self) -> (f64, f64) {
        let u1 = 1.0 - self.unit();
        (u1, self.unit())
    }

    /// The two words of one single-precision normal pair (task version 5, `normals =
    /// "single"`: `crate::fastmath::box_muller32` takes them), or `None` where this source's
    /// normals are the double-precision Box-Muller of [`Units::unit_pair`] (every source but
    /// a [`BlockUnits`] made [`BlockUnits::single`]). Consumes two slots when it returns words.
    #[inline]
    fn single_words(&mut self) -> Option<(u32, u32)> {
        None
    }

    /// Uniform on `[lo, hi)`; `lo` when `hi <= lo` (one variate consumed either way, so the
    /// layout does not depend on the range).
    #[inline]
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        let u = self.unit();
        if hi <= lo {
            lo
        } else {
            lo + (hi - lo) * u
        }
    }
}

impl Units for EnvRng {
    #[inline]
    fn unit(&mut self) -> f64 {
        EnvRng::unit(self)
    }

    #[inline]
    fn unit_pair(&mut self) -> (f64, f64) {
        EnvRng::unit_pair(self)
    }

    #[inline]
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        EnvRng::uniform(self, lo, hi)
    }
}

/// The key of an episode's counter-based stream (task version 4): the eight key words of
/// ChaCha8, 256 bits, drawn from the env's episode stream at the episode start.
pub type CounterKey = [u32; 8];

/// Words of a ChaCha block.
pub const BLOCK_WORDS: usize = 16;

/// The slots of block `c` that the processes read (task version 4): the acceleration's
/// variates in words 0-3 (`gauss_markov`: two Box-Muller pairs, the last sine unused;
/// `piecewise_constant`: the switch and three candidates, or at block 0 the three initial
/// values), then the current's pair in words 4 and 5, whichever acceleration kind. Block 0
/// gives the processes' initial values, block `c + 1` the advance over step `c`.
pub const BLOCK_PROC: std::ops::Range<usize> = 0..6;

/// The slots of block `c` that the observation noise reads: three Box-Muller pairs, the six
/// normals of observation `c` (block 0: the observation of the reset).
pub const BLOCK_NOISE: std::ops::Range<usize> = 6..12;

// the slots of the two readers are disjoint and inside the block
const _: () = assert!(BLOCK_PROC.end <= BLOCK_NOISE.start && BLOCK_NOISE.end <= BLOCK_WORDS);

/// ChaCha's constant words, "expand 32-byte k".
const SIGMA: [u32; 4] = [0x6170_7865, 0x3320_646e, 0x7962_2d32, 0x6b20_6574];

#[inline(always)]
#[allow(clippy::indexing_slicing)] // rows: constants below BLOCK_WORDS at every call; lanes: k < W
fn quarter<const W: usize>(x: &mut [[u32; W]; BLOCK_WORDS], a: usize, b: usize, c: usize, d: usize) {
    // the four rows are distinct: split them so the lanes run without bounds checks
    let mut ra = x[a];
    let mut rb = x[b];
    let mut rc = x[c];
    let mut rd = x[d];
    for k in 0..W {
        ra[k] = ra[k].wrapping_add(rb[k]);
        rd[k] = (rd[k] ^ ra[k]).rotate_left(16);
        rc[k] = rc[k].wrapping_add(rd[k]);
        rb[k] = (rb[k] ^ rc[k]).rotate_left(12);
        ra[k] = ra[k].wrapping_add(rb[k]);
        rd[k] = (rd[k] ^ ra[k]).rotate_left(8);
        rc[k] = rc[k].wrapping_add(rd[k]);
        rb[k] = (rb[k] ^ rc[k]).rotate_left(7);
    }
    (x[a], x[b], x[c], x[d]) = (ra, rb, rc, rd);
}

/// ChaCha8 blocks of `W` lanes: lane `k` is the block of the key `key[.][k]` (word `w` of
/// lane `k`'s key in `key[w][k]`) at the 64-bit block counter `ctr[k]` and stream (nonce) 0,
/// written to `out[w][k]`, word `w` of the block. Integer operations only, so the bits do
/// not depend on `W`, on the lane or on the instruction set; lane `k` equals
/// [`chacha8_block`] and `rand_chacha`'s `ChaCha8Rng` seeded with the key's little-endian
/// bytes at word position `16 ctr[k]`.
#[inline(always)]
#[allow(clippy::indexing_slicing)] // constant indices below BLOCK_WORDS
pub fn chacha8_lanes<const W: usize>(key: &[[u32; W]; 8], ctr: &[u64; W], out: &mut [[u32; W]; BLOCK_WORDS]) {
    let mut x = [[0u32; W]; BLOCK_WORDS];
    for w in 0..4 {
        x[w] = [SIGMA[w]; W];
    }
    x[4..12].copy_from_slice(key);
    for k in 0..W {
        x[12][k] = ctr[k] as u32;
        x[13][k] = (ctr[k] >> 32) as u32;
    }
    let input = x;
    // eight rounds: four double rounds, written out
    for _ in 0..4 {
        quarter(&mut x, 0, 4, 8, 12);
        quarter(&mut x, 1, 5, 9, 13);
        quarter(&mut x, 2, 6, 10, 14);
        quarter(&mut x, 3, 7, 11, 15);
        quarter(&mut x, 0, 5, 10, 15);
        quarter(&mut x, 1, 6, 11, 12);
        quarter(&mut x, 2, 7, 8, 13);
        quarter(&mut x, 3, 4, 9, 14);
    }
    for ((o, a), b) in out.iter_mut().zip(&x).zip(&input) {
        for k in 0..W {
            o[k] = a[k].wrapping_add(b[k]);
        }
    }
}

/// The ChaCha8 block of `key` at the block counter `ctr` ([`chacha8_lanes`] with one lane).
pub fn chacha8_block(key: &CounterKey, ctr: u64) -> [u32; BLOCK_WORDS] {
    let mut out = [[0u32; 1]; BLOCK_WORDS];
    chacha8_lanes(&key.map(|w| [w]), &[ctr], &mut out);
    out.map(|w| w[0])
}

/// A counter key from four words of a stream (each word's low half first).
pub fn counter_key(rng: &mut EnvRng) -> CounterKey {
    let mut key = [0u32; 8];
    for pair in key.chunks_exact_mut(2) {
        let w = rng.next_u64();
        if let [lo, hi] = pair {
            (*lo, *hi) = (w as u32, (w >> 32) as u32);
        }
    }
    key
}

/// The uniforms of some slots of a counter-based block, read in order: `unit` of word `w` is
/// `w 2^-32`, in `[0, 1)` (32 random bits; a Box-Muller pair's first uniform `1 - w 2^-32` is
/// at least `2^-32`, so its normal is at most 6.66 in magnitude).
#[derive(Debug, Clone, Copy)]
pub struct BlockUnits<const N: usize> {
    words: [u32; N],
    next: usize,
    /// Normals from the words themselves ([`Units::single_words`]; task version 5).
    single: bool,
}

impl<const N: usize> BlockUnits<N> {
    /// The slots `words`, read from the first.
    #[inline]
    pub fn new(words: [u32; N]) -> Self {
        BlockUnits { words, next: 0, single: false }
    }

    /// These slots with their normals in single precision when `single` (task version 5):
    /// [`Units::single_words`] then hands out the next two words.
    #[inline]
    pub fn single(mut self, single: bool) -> Self {
        self.single = single;
        self
    }

    /// The next slot's word (0 past the last one).
    #[inline]
    fn word(&mut self) -> u32 {
        let w = self.words.get(self.next).copied().unwrap_or(0);
        debug_assert!(self.next < N, "a counter block's slots were overread");
        self.next += 1;
        w
    }

    /// How many slots have been read.
    pub fn used(&self) -> usize {
        self.next
    }
}

/// `2^-32`.
const SCALE32: f64 = 1.0 / (1u64 << 32) as f64;

/// The uniform of a word of a counter-based block: `w 2^-32`, in `[0, 1)`.
#[inline(always)]
pub fn unit32(w: u32) -> f64 {
    f64::from(w) * SCALE32
}

impl<const N: usize> Units for BlockUnits<N> {
    /// The next slot's uniform. Each reader's slots are sized to what it reads (a test holds
    /// every process to its slots); past the last one it returns 0.
    #[inline]
    fn unit(&mut self) -> f64 {
        unit32(self.word())
    }

    #[inline]
    fn single_words(&mut self) -> Option<(u32, u32)> {
        if !self.single {
            return None;
        }
        let w1 = self.word();
        Some((w1, self.word()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chacha8_block_is_rand_chacha_s_block_function() {
        // an independent implementation: rand_chacha's ChaCha8, seeded with the key's bytes
        let mut seed = EnvRng::new(99);
        for ctr in [0u64, 1, 2, 77, 1 << 32, u64::MAX - 1] {
            let key = counter_key(&mut seed);
            let mut bytes = [0u8; 32];
            for (b, w) in bytes.chunks_exact_mut(4).zip(key) {
                b.copy_from_slice(&w.to_le_bytes());
            }
            let mut r = ChaCha8Rng::from_seed(bytes);
            r.set_word_pos(u128::from(ctr) * BLOCK_WORDS as u128);
            let want: [u32; BLOCK_WORDS] = std::array::from_fn(|_| r.next_u32());
            assert_eq!(chacha8_block(&key, ctr), want, "ctr {ctr}");
        }
    }

    #[test]
    fn chacha8_lanes_are_the_block_of_each_lane() {
        let mut seed = EnvRng::new(5);
        let keys: [CounterKey; 8] = std::array::from_fn(|_| counter_key(&mut seed));
        let ctr: [u64; 8] = std::array::from_fn(|k| k as u64 * 1000 + 3);
        let mut kl = [[0u32; 8]; 8];
        for (k, key) in keys.iter().enumerate() {
            for w in 0..8 {
                kl[w][k] = key[w];
            }
        }
        let mut out = [[0u32; 8]; BLOCK_WORDS];
        chacha8_lanes(&kl, &ctr, &mut out);
        for k in 0..8 {
            let want = chacha8_block(&keys[k], ctr[k]);
            assert_eq!(std::array::from_fn::<u32, BLOCK_WORDS, _>(|w| out[w][k]), want, "lane {k}");
        }
    }

    #[test]
    fn block_units_are_32_bit_uniforms_read_in_order() {
        let mut u = BlockUnits::new([0, 1, u32::MAX, 1 << 31]);
        assert_eq!(u.unit(), 0.0);
        assert_eq!(u.unit(), SCALE32);
        let (a, b) = u.unit_pair();
        assert_eq!(a, 1.0 - (u32::MAX as f64) * SCALE32);
        assert!(a > 0.0 && a == SCALE32);
        assert_eq!(b, 0.5);
        assert_eq!(u.used(), 4);
        // uniform consumes one slot whatever the range
        let mut u = BlockUnits::new([1 << 31, 1 << 30]);
        assert_eq!(u.uniform(3.0, 3.0), 3.0);
        assert_eq!(u.uniform(-1.0, 1.0), -0.5);
        assert_eq!(u.used(), 2);
    }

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

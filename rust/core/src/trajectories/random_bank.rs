//! The random smooth references of a batch, laid out for the vectorised step (task version 2,
//! [`crate::task::Numerics::Portable`]).
//!
//! Each env's [`RandomSmooth`] is kept as its evaluation needs it: per harmonic the angular
//! frequency `ω`, the phase and the amplitude `a`, per env the offset, the speed and the base
//! direction's `(sin θ, cos θ)` (computed once per episode). The products `a ω` and `a ω²`
//! are formed again at every evaluation (two multiplications per harmonic and lane, across
//! lanes) rather than stored: at N = 4096 the bank is read from beyond the L2 cache at every
//! step, and storing them cost 96 bytes more per env and step than computing them
//! (`docs/performance.md`, "Where the time goes"). The envs are
//! grouped in blocks of [`BLOCK`], each field of a block a `[f64; BLOCK]` array, so that one
//! chunk of the step reads its lanes as contiguous arrays (struct of arrays) and the lanes'
//! sines and cosines vectorise like those of the fixed trajectories. The bank is allocated
//! once with the batch; drawing an episode writes one lane in place and allocates nothing.
//!
//! Every value equals the scalar definition [`RandomSmooth::eval_portable`] bit for bit: the
//! same products in the same order, the sines and cosines from [`crate::fastmath`] (the
//! caller passes [`crate::fastmath::sin_cos`] or the branch-free kernel with its range check,
//! as for [`super::Circle::eval_with`]).

// Lane indices are bounded by the bank's length (`i / BLOCK < blocks.len()` for `i < len`),
// which the batch checks at construction.
#![allow(clippy::indexing_slicing)]

use super::random_smooth::{combine, combine_lanes, RandomSmooth, RandomSmoothSpec};
use super::RefPoint;
use crate::alloc;
use crate::error::Result;
use crate::rng::EnvRng;

/// Envs per block of the bank: the step's chunk ([`crate::batch::LANES`]).
pub const BLOCK: usize = 8;

/// Harmonic slots of a lane: [`RandomSmooth::MAX_HARMONICS`].
const MAX_H: usize = RandomSmooth::MAX_HARMONICS;

/// One harmonic of the lanes of a block: `ω`, `φ`, `a`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Harmonic {
    omega: [f64; BLOCK],
    phase: [f64; BLOCK],
    amp: [f64; BLOCK],
}

/// The references of [`BLOCK`] envs: offset, speed, `(sin θ, cos θ)`, and the harmonics
/// along-track (`h[0]`) and lateral (`h[1]`). On a cache line, like the batch's per-env
/// buffers ([`crate::alloc::LineBuf`]): each array is one AVX-512 load (every field is a
/// multiple of 64 bytes, so the alignment adds no padding).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[repr(align(64))]
struct Block {
    x0: [f64; BLOCK],
    y0: [f64; BLOCK],
    speed: [f64; BLOCK],
    sn: [f64; BLOCK],
    cs: [f64; BLOCK],
    h: [[Harmonic; MAX_H]; 2],
}

/// What every lane of a bank shares: the family, its log periods (drawn from with
/// [`crate::fastmath`], once per batch) and the harmonics per axis.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Family {
    spec: RandomSmoothSpec,
    ln_periods: [f64; 2],
    harmonics: usize,
}

/// The random smooth references of `len` envs, struct of arrays in blocks of [`BLOCK`].
/// An inactive bank ([`RandomBank::off`]) holds nothing.
#[derive(Debug, Clone, PartialEq)]
pub struct RandomBank {
    family: Family,
    len: usize,
    blocks: Vec<Block>,
}

/// A contiguous range of a bank's lanes (starting at a block boundary), for one part of a
/// step; lane `i` of the view is lane `i` of its first block onwards.
#[derive(Debug)]
pub struct RandomBankLanes<'a> {
    family: Family,
    len: usize,
    blocks: &'a mut [Block],
}

/// `(Σ a sin, Σ a ω cos, -Σ a ω² sin, -Σ a ω³ cos)` of lane `k` of `hs` at `t`: the
/// arithmetic of `random_smooth::harmonics`, term by term.
#[inline(always)]
fn lane_sums(hs: &[Harmonic], k: usize, t: f64, sin_cos: &mut impl FnMut(f64) -> (f64, f64)) -> [f64; 4] {
    let (mut p, mut v, mut a, mut j) = (0.0, 0.0, 0.0, 0.0);
    for hb in hs {
        let (wk, ak) = (hb.omega[k], hb.amp[k]);
        let (s, c) = sin_cos(wk * t + hb.phase[k]);
        // `aw`, `aw2` as `random_smooth::harmonics` forms them
        let aw = ak * wk;
        let aw2 = aw * wk;
        p += ak * s;
        v += aw * c;
        a -= aw2 * s;
        j -= aw2 * wk * c;
    }
    [p, v, a, j]
}

/// The reference of lane `k` of block `b` at `t`.
#[inline(always)]
fn lane_eval(b: &Block, n: usize, k: usize, t: f64, mut sin_cos: impl FnMut(f64) -> (f64, f64)) -> RefPoint {
    let hx = lane_sums(&b.h[0][..n], k, t, &mut sin_cos);
    let hy = lane_sums(&b.h[1][..n], k, t, &mut sin_cos);
    combine(b.x0[k], b.y0[k], b.speed[k], b.sn[k], b.cs[k], t, hx, hy)
}

/// Writes `r` into lane `k` of block `b` (`n` harmonics per axis).
fn lane_set(b: &mut Block, n: usize, k: usize, r: &RandomSmooth) {
    let (sn, cs) = crate::fastmath::sin_cos(r.direction_rad);
    b.x0[k] = r.x0_m;
    b.y0[k] = r.y0_m;
    b.speed[k] = r.speed_m_s;
    b.sn[k] = sn;
    b.cs[k] = cs;
    let axes = [
        (&r.along_amp_m, &r.along_omega_rad_s, &r.along_phase_rad),
        (&r.lateral_amp_m, &r.lateral_omega_rad_s, &r.lateral_phase_rad),
    ];
    for (hs, (amp, omega, phase)) in b.h.iter_mut().zip(axes) {
        for (h, hb) in hs.iter_mut().enumerate().take(n) {
            hb.omega[k] = omega[h];
            hb.phase[k] = phase[h];
            hb.amp[k] = amp[h];
        }
    }
}

impl Family {
    fn new(spec: &RandomSmoothSpec) -> Self {
        let harmonics = (spec.num_harmonics as usize).min(MAX_H);
        Family { spec: *spec, ln_periods: spec.ln_periods_portable(), harmonics }
    }

    /// Whether the bank can hold `r` exactly: the family's number of harmonics.
    fn fits(&self, r: &RandomSmooth) -> bool {
        (r.num_harmonics as usize).min(MAX_H) == self.harmonics
    }
}

impl RandomBank {
    /// Bytes per env of an active bank (for the batch's memory budget).
    pub const BYTES_PER_ENV: usize = std::mem::size_of::<Block>() / BLOCK;

    /// A bank that holds nothing (the batch does not use one).
    pub fn off() -> Self {
        RandomBank { family: Family::new(&RandomSmoothSpec::DEFAULT), len: 0, blocks: Vec::new() }
    }

    /// A bank of `n` lanes for members of `spec`, allocated fallibly (see [`crate::alloc`]);
    /// every lane holds the straight line of speed 0 until it is drawn or set.
    ///
    /// # Errors
    /// [`crate::error::AuvError::OutOfMemory`] when the memory cannot be had.
    pub fn try_new(n: usize, spec: &RandomSmoothSpec) -> Result<Self> {
        let blocks =
            alloc::try_vec(&format!("the references of num_envs = {n} envs"), n.div_ceil(BLOCK), Block::default())?;
        Ok(RandomBank { family: Family::new(spec), len: n, blocks })
    }

    /// Number of lanes (0 for an inactive bank).
    pub fn len(&self) -> usize {
        self.len
    }

    /// True for an inactive bank.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Whether lane `i` can hold `r` (the family's number of harmonics; the bank then
    /// evaluates it exactly as [`RandomSmooth::eval_portable`]).
    pub fn fits(&self, r: &RandomSmooth) -> bool {
        self.family.fits(r)
    }

    /// Writes `r` into lane `i`. Returns false (and changes nothing) when `i` is out of range
    /// or `r` does not fit ([`RandomBank::fits`]).
    pub fn set(&mut self, i: usize, r: &RandomSmooth) -> bool {
        self.lanes().set(i, r)
    }

    /// The reference of lane `i` at `t` with [`crate::fastmath::sin_cos`]: bit for bit
    /// [`RandomSmooth::eval_portable`] of the member in that lane. `None` out of range.
    pub fn eval(&self, i: usize, t: f64) -> Option<RefPoint> {
        (i < self.len)
            .then(|| lane_eval(&self.blocks[i / BLOCK], self.family.harmonics, i % BLOCK, t, crate::fastmath::sin_cos))
    }

    /// A view of every lane.
    pub fn lanes(&mut self) -> RandomBankLanes<'_> {
        RandomBankLanes { family: self.family, len: self.len, blocks: &mut self.blocks }
    }
}

impl<'a> RandomBankLanes<'a> {
    /// Number of lanes of the view.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when the view has no lanes.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Lanes `[0, mid)` and `[mid, len)`. `mid` is clamped to the length; a `mid` inside the
    /// view must be a multiple of [`BLOCK`] (the batch splits at multiples of 64).
    pub fn split_at(self, mid: usize) -> (Self, Self) {
        let mid = mid.min(self.len);
        debug_assert!(mid == self.len || mid.is_multiple_of(BLOCK), "a bank is split at a block boundary");
        let nb = mid.div_ceil(BLOCK).min(self.blocks.len());
        let (a, b) = self.blocks.split_at_mut(nb);
        let family = self.family;
        (RandomBankLanes { family, len: mid, blocks: a }, RandomBankLanes { family, len: self.len - mid, blocks: b })
    }

    /// Draws the next member of lane `i` from `rng` ([`RandomSmoothSpec::sample_portable`]),
    /// stores it, and returns it with its reference at `t = 0`. `None` (no draw) when `i` is
    /// out of range.
    #[inline]
    pub fn draw(&mut self, i: usize, rng: &mut EnvRng) -> Option<(RandomSmooth, RefPoint)> {
        if i >= self.len {
            return None;
        }
        let (r, r0) = self.family.spec.sample_portable(rng, self.family.ln_periods);
        lane_set(&mut self.blocks[i / BLOCK], self.family.harmonics, i % BLOCK, &r);
        Some((r, r0))
    }

    /// Writes `r` into lane `i`; false (nothing written) when `i` is out of range or `r`
    /// does not fit the family ([`RandomBank::fits`]).
    pub fn set(&mut self, i: usize, r: &RandomSmooth) -> bool {
        if i >= self.len || !self.family.fits(r) {
            return false;
        }
        lane_set(&mut self.blocks[i / BLOCK], self.family.harmonics, i % BLOCK, r);
        true
    }

    /// The reference of lanes `[o, o + m)` at the times `t` (lane `k` at `t[k]`) into
    /// `out = [x_d, y_d, x_d', y_d', x_d'', y_d'', x_d''', y_d''']` (lane `k` in column `k`;
    /// columns from `m` on are left as they are), with `sin_cos` for every sine and cosine.
    /// A full block (`W = BLOCK`, `o` at a block boundary) is evaluated lane-parallel, so the
    /// compiler vectorises it; anything else lane by lane. Either way lane `k` equals
    /// [`RandomBank::eval`] with the same `sin_cos`, bit for bit. `o + m` must not exceed the
    /// length.
    #[inline(always)]
    pub fn eval_chunk<const W: usize>(
        &self,
        o: usize,
        m: usize,
        t: &[f64; W],
        mut sin_cos: impl FnMut(f64) -> (f64, f64),
        out: &mut [[f64; W]; 8],
    ) {
        let n = self.family.harmonics;
        if W == BLOCK && m == W && o.is_multiple_of(BLOCK) {
            let b = &self.blocks[o / BLOCK];
            // the sums of each axis, lane-parallel: the loop over lanes is innermost
            let mut acc = [[[0.0; W]; 4]; 2];
            for (hs, sums) in b.h.iter().zip(acc.iter_mut()) {
                let [p, v, a, j] = sums;
                for hb in &hs[..n] {
                    for k in 0..W {
                        let (wk, ak) = (hb.omega[k], hb.amp[k]);
                        let (s, c) = sin_cos(wk * t[k] + hb.phase[k]);
                        let aw = ak * wk;
                        let aw2 = aw * wk;
                        p[k] += ak * s;
                        v[k] += aw * c;
                        a[k] -= aw2 * s;
                        j[k] -= aw2 * wk * c;
                    }
                }
            }
            let [hx, hy] = acc;
            // the block's fields as `W` lanes (`W == BLOCK` here)
            let w = |a: &[f64; BLOCK]| -> [f64; W] { std::array::from_fn(|k| a[k]) };
            combine_lanes(&w(&b.x0), &w(&b.y0), &w(&b.speed), &w(&b.sn), &w(&b.cs), t, &hx, &hy, out);
        } else {
            for (k, &tk) in t.iter().enumerate().take(m) {
                let i = o + k;
                let q = lane_eval(&self.blocks[i / BLOCK], n, i % BLOCK, tk, &mut sin_cos);
                put(out, k, &q);
            }
        }
    }
}

/// Column `k` of `out` from `q`.
#[inline(always)]
fn put<const W: usize>(out: &mut [[f64; W]; 8], k: usize, q: &RefPoint) {
    let vals = [q.p[0], q.p[1], q.v[0], q.v[1], q.a[0], q.a[1], q.j[0], q.j[1]];
    for (col, v) in out.iter_mut().zip(vals) {
        col[k] = v;
    }
}

// every field a whole number of lines: the alignment adds no padding
const _: () =
    assert!(std::mem::size_of::<Block>().is_multiple_of(64) && std::mem::size_of::<Harmonic>().is_multiple_of(64));

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fastmath;

    fn specs() -> Vec<RandomSmoothSpec> {
        let d = RandomSmoothSpec::DEFAULT;
        vec![
            d,
            RandomSmoothSpec { num_harmonics: 4, period_min_s: 5.0, period_max_s: 60.0, intensity_min: 1.0, ..d },
            RandomSmoothSpec { num_harmonics: 1, accel_max_m_s2: 0.5, curvature_max_1_m: 0.05, ..d },
            RandomSmoothSpec { num_harmonics: 0, ..d },
        ]
    }

    fn bits(q: &RefPoint) -> [u64; 8] {
        [q.p[0], q.p[1], q.v[0], q.v[1], q.a[0], q.a[1], q.j[0], q.j[1]].map(f64::to_bits)
    }

    fn col<const W: usize>(out: &[[f64; W]; 8], k: usize) -> [u64; 8] {
        std::array::from_fn(|c| out[c][k].to_bits())
    }

    /// A bank of 21 lanes (two full blocks and a partial one) drawn from `spec`, with the
    /// members drawn.
    fn drawn(spec: &RandomSmoothSpec, seed: u64) -> (RandomBank, Vec<RandomSmooth>, Vec<RefPoint>) {
        let n = 21;
        let mut bank = RandomBank::try_new(n, spec).unwrap();
        let mut lanes = bank.lanes();
        let (mut members, mut starts) = (Vec::new(), Vec::new());
        for i in 0..n {
            let (r, r0) = lanes.draw(i, &mut EnvRng::new(seed + i as u64)).unwrap();
            members.push(r);
            starts.push(r0);
        }
        (bank, members, starts)
    }

    #[test]
    fn lanes_equal_the_scalar_definition_bit_for_bit() {
        for (s, spec) in specs().iter().enumerate() {
            let (mut bank, members, starts) = drawn(spec, 100 * s as u64);
            for (i, (r, r0)) in members.iter().zip(&starts).enumerate() {
                // the start is the member's reference at 0, and the draw is sample_portable's
                assert_eq!(bits(r0), bits(&r.eval_portable(0.0)));
                let (again, _) =
                    spec.sample_portable(&mut EnvRng::new(100 * s as u64 + i as u64), spec.ln_periods_portable());
                assert_eq!(&again, r);
                for t in [0.0, 0.05, 1.0, 17.3, 299.95, -4.0, 1e7] {
                    assert_eq!(bits(&bank.eval(i, t).unwrap()), bits(&r.eval_portable(t)), "lane {i} t {t}");
                }
            }
            // chunks: full blocks vectorised, the partial block and single lanes lane by lane;
            // the branch-free kernel where in range, the checked function always
            let lanes = bank.lanes();
            for step in [0u32, 1, 7, 599, 1_000_000_000] {
                let t8: [f64; BLOCK] = std::array::from_fn(|k| f64::from(step + k as u32) * 0.05);
                for o in [0, 8] {
                    let mut out = [[0.0; BLOCK]; 8];
                    let mut bad = false;
                    lanes.eval_chunk(
                        o,
                        BLOCK,
                        &t8,
                        |a| {
                            bad |= !fastmath::sin_cos_in_range(a);
                            fastmath::sin_cos_fast(a)
                        },
                        &mut out,
                    );
                    let mut checked = [[0.0; BLOCK]; 8];
                    lanes.eval_chunk(o, BLOCK, &t8, fastmath::sin_cos, &mut checked);
                    for k in 0..BLOCK {
                        let want = bits(&members[o + k].eval_portable(t8[k]));
                        assert_eq!(col(&checked, k), want);
                        if !bad {
                            assert_eq!(col(&out, k), want, "lane {} t {}", o + k, t8[k]);
                        }
                    }
                    assert_eq!(bad, step == 1_000_000_000 && spec.num_harmonics > 0);
                }
                let mut part = [[0.0; BLOCK]; 8];
                lanes.eval_chunk(16, 5, &t8, fastmath::sin_cos, &mut part);
                for k in 0..5 {
                    assert_eq!(col(&part, k), bits(&members[16 + k].eval_portable(t8[k])));
                }
                for (i, r) in members.iter().enumerate() {
                    let mut one = [[0.0; 1]; 8];
                    lanes.eval_chunk(i, 1, &[t8[3]], fastmath::sin_cos, &mut one);
                    assert_eq!(col(&one, 0), bits(&r.eval_portable(t8[3])));
                }
            }
        }
    }

    #[test]
    fn portable_members_are_the_platform_members_to_rounding() {
        // the same draws; only the transcendentals differ, so the members agree to a few ulp
        // and evaluate to the same reference to a tight tolerance
        for (s, spec) in specs().iter().enumerate() {
            for seed in 0..50 {
                let v1 = spec.sample(&mut EnvRng::new(seed));
                let (v2, _) = spec.sample_portable(&mut EnvRng::new(seed), spec.ln_periods_portable());
                assert_eq!(v1.num_harmonics, v2.num_harmonics);
                for t in [0.0, 3.0, 29.95, 150.0] {
                    let (a, b) = (v1.eval(t), v2.eval_portable(t));
                    for (x, y) in bits(&a).iter().zip(bits(&b)) {
                        let (x, y) = (f64::from_bits(*x), f64::from_bits(y));
                        assert!((x - y).abs() <= 1e-12 * (1.0 + x.abs()), "spec {s} seed {seed} t {t}: {x} vs {y}");
                    }
                }
            }
        }
    }

    #[test]
    fn the_portable_start_is_with_start() {
        let spec = RandomSmoothSpec::DEFAULT;
        for seed in 0..20 {
            let (r, r0) = spec.sample_portable(&mut EnvRng::new(seed), spec.ln_periods_portable());
            assert!(r0.p[0].abs() < 1e-9 && r0.p[1].abs() < 1e-9);
            assert!(r.validate().is_ok());
            // the same draws as sample (the stream layout is the task's, whatever the numerics)
            let (mut a, mut b) = (EnvRng::new(seed), EnvRng::new(seed));
            let _ = spec.sample(&mut a);
            let _ = spec.sample_portable(&mut b, spec.ln_periods_portable());
            assert_eq!(a.next_u64(), b.next_u64());
        }
    }

    #[test]
    fn set_rejects_members_that_do_not_fit_and_bad_indices() {
        let spec = RandomSmoothSpec::DEFAULT;
        let (mut bank, members, _) = drawn(&spec, 5);
        let other = RandomSmoothSpec { num_harmonics: 2, ..spec }.sample(&mut EnvRng::new(1));
        let before = bank.clone();
        assert!(!bank.fits(&other) && !bank.set(3, &other));
        assert!(!bank.set(21, &members[0]));
        assert_eq!(bank, before);
        assert!(bank.set(3, &members[0]));
        assert_eq!(bits(&bank.eval(3, 2.5).unwrap()), bits(&members[0].eval_portable(2.5)));
        assert!(bank.eval(21, 0.0).is_none());
        assert!(bank.lanes().draw(21, &mut EnvRng::new(0)).is_none());
        assert!(RandomBank::off().is_empty());
    }

    #[test]
    fn split_views_address_the_same_lanes() {
        let spec = RandomSmoothSpec::DEFAULT;
        let (mut bank, members, _) = drawn(&spec, 9);
        let (a, b) = bank.lanes().split_at(16);
        assert_eq!((a.len(), b.len()), (16, 5));
        let t = [1.5; BLOCK];
        let mut out = [[0.0; BLOCK]; 8];
        a.eval_chunk(8, BLOCK, &t, fastmath::sin_cos, &mut out);
        assert_eq!(col(&out, 2), bits(&members[10].eval_portable(1.5)));
        let mut one = [[0.0; 1]; 8];
        b.eval_chunk(4, 1, &[1.5], fastmath::sin_cos, &mut one);
        assert_eq!(col(&one, 0), bits(&members[20].eval_portable(1.5)));
        let (c, d) = b.split_at(99);
        assert_eq!((c.len(), d.len()), (5, 0));
    }
}

//! The drivers of the step: every env of a range on the calling thread (per instruction set),
//! and the split of the batch into contiguous ranges stepped on the batch's threads.

use super::params::Params;
use super::soa::Lanes;
use super::step::{step_chunk, Checked, DrChunk, Fast, LANES};
use super::Autoreset;
use crate::parallel::{PartSlot, Threads, MAX_THREADS};
use crate::simd::simd_dispatch;
use crate::task::TaskConfig;

/// Steps every env of `l` (compiled once per instruction set; see [`run_lanes`]).
#[inline(always)]
pub(super) fn run_lanes_impl(p: &Params, cfg: &TaskConfig, mode: Autoreset, l: &mut Lanes<'_>) {
    if p.rz.is_some() {
        run_lanes_with::<true>(p, cfg, mode, l);
    } else {
        run_lanes_with::<false>(p, cfg, mode, l);
    }
}

#[inline(always)]
pub(super) fn run_lanes_with<const DR: bool>(p: &Params, cfg: &TaskConfig, mode: Autoreset, l: &mut Lanes<'_>) {
    let n = l.len();
    let mut o = 0;
    let mut dr8 = DrChunk::<LANES>::nominal(p);
    let mut dr1 = DrChunk::<1>::nominal(p);
    let rz_lines = p.rz.as_ref().map_or(0, |rz| rz.step_lines());
    while o < n {
        // full chunks of LANES envs, the remainder one env at a time
        if n - o >= LANES {
            if DR {
                prefetch_rz(l, o + PREFETCH_AHEAD * LANES, rz_lines);
                dr8.fill(p, l, o, LANES);
            }
            if step_chunk::<Fast, LANES, DR>(p, cfg, mode, l, o, LANES, &dr8) {
                step_chunk::<Checked, LANES, DR>(p, cfg, mode, l, o, LANES, &dr8);
            }
            o += LANES;
        } else {
            step_one::<DR>(p, cfg, mode, l, o, &mut dr1);
            o += 1;
        }
    }
}

/// How many chunks ahead of its step the vector driver asks for the randomisation states
/// ([`prefetch_rz`]). One to four measured alike (`docs/performance.md`, "Prefetching the
/// randomisation state").
const PREFETCH_AHEAD: usize = 2;

/// Asks for the lines `lines` of the randomisation states of the chunk at `o`
/// ([`crate::disturbances::RandomizationState::prefetch_step`]); nothing past the range.
#[inline(always)]
fn prefetch_rz(l: &Lanes<'_>, o: usize, lines: u32) {
    if let Some(zs) = l.st.rz.get(o..o + LANES) {
        for z in zs {
            z.prefetch_step(lines);
        }
    }
}

/// Steps env `o` of `l` alone (the scalar instance of [`step_chunk`]).
#[inline(always)]
pub(super) fn step_one<const DR: bool>(
    p: &Params,
    cfg: &TaskConfig,
    mode: Autoreset,
    l: &mut Lanes<'_>,
    o: usize,
    dr1: &mut DrChunk<1>,
) {
    if DR {
        dr1.fill(p, l, o, 1);
    }
    if step_chunk::<Fast, 1, DR>(p, cfg, mode, l, o, 1, dr1) {
        step_chunk::<Checked, 1, DR>(p, cfg, mode, l, o, 1, dr1);
    }
}

/// Steps every env of `l` one at a time.
#[inline(always)]
pub(super) fn run_tail<const DR: bool>(p: &Params, cfg: &TaskConfig, mode: Autoreset, l: &mut Lanes<'_>) {
    let mut dr1 = DrChunk::<1>::nominal(p);
    for o in 0..l.len() {
        step_one::<DR>(p, cfg, mode, l, o, &mut dr1);
    }
}

/// [`run_lanes`] below one chunk (the single env): only the scalar code. A separate function,
/// so that it does not pay the vector path's set-up (the constants it broadcasts, which the
/// compiler hoists to the entry of any function that contains that path): one env's step
/// takes 2229 instructions instead of 2499 (callgrind, `examples/count_step.rs 1`).
#[inline(never)]
pub(super) fn run_lanes_scalar(p: &Params, cfg: &TaskConfig, mode: Autoreset, l: &mut Lanes<'_>) {
    if p.rz.is_some() {
        run_tail::<true>(p, cfg, mode, l);
    } else {
        run_tail::<false>(p, cfg, mode, l);
    }
}

simd_dispatch! {
    /// [`run_lanes_impl`] compiled for `level` (see [`simd_dispatch`]).
    fn run_lanes_simd(p: &Params, cfg: &TaskConfig, mode: Autoreset, l: &mut Lanes<'_>) => run_lanes_impl
}

/// Steps every env of `l` on the calling thread with the widest supported instruction set.
pub(super) fn run_lanes(p: &Params, cfg: &TaskConfig, mode: Autoreset, l: &mut Lanes<'_>) {
    #[cfg(test)]
    injected_panic(p);
    if l.len() < LANES {
        // no full chunk: the scalar code alone (results are the same)
        run_lanes_scalar(p, cfg, mode, l);
        return;
    }
    // `p.simd` is only ever set to a supported level (`Params::new` detects it,
    // `BatchEnv::set_simd_level` checks it)
    run_lanes_simd(p.simd, p, cfg, mode, l);
}

/// The fault a test injects (`Params::inject_panic`) into every part of a step.
#[cfg(test)]
#[allow(clippy::panic)]
pub(super) fn injected_panic(p: &Params) {
    if p.inject_panic {
        panic!("injected fault");
    }
}

/// Granularity of the split across threads (envs).
pub(super) const SPLIT: usize = 64;

/// Where to cut `n` envs for `left` of `parts` threads: proportional, in multiples of
/// [`SPLIT`].
pub(super) fn split_point(n: usize, left: usize, parts: usize) -> usize {
    let blocks = n.div_ceil(SPLIT);
    (blocks * left / parts) * SPLIT
}

/// Cuts `l` into `parts` contiguous ranges (block-aligned, proportional) into `slots`.
pub(super) fn split_parts<'a>(l: Lanes<'a>, parts: usize, slots: &mut [PartSlot<Lanes<'a>>]) {
    let n = l.len();
    let mut rest = l;
    let mut done = 0;
    for k in 1..parts {
        let cut = split_point(n, k, parts).clamp(done, n);
        let (a, b) = rest.split_at(cut - done);
        if let Some(s) = slots.get_mut(k - 1) {
            *s = PartSlot::new(Some(a));
        }
        rest = b;
        done = cut;
    }
    if let Some(s) = slots.get_mut(parts - 1) {
        *s = PartSlot::new(Some(rest));
    }
}

/// Steps `l` on the batch's threads, one contiguous range each.
pub(super) fn run_parallel(p: &Params, cfg: &TaskConfig, mode: Autoreset, l: Lanes<'_>, threads: &Threads) {
    let parts = threads.count().clamp(1, MAX_THREADS);
    let mut slots: [PartSlot<Lanes<'_>>; MAX_THREADS] = std::array::from_fn(|_| PartSlot::new(None));
    split_parts(l, parts, &mut slots);
    threads.run(parts, &|k| {
        // SAFETY: part `k` is the only one that touches slot `k`.
        if let Some(mut part) = slots.get(k).and_then(|s| unsafe { s.take() }) {
            run_lanes(p, cfg, mode, &mut part);
        }
    });
}

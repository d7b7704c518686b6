//! [`PolicyBatch`]: a [`BaselinePolicy`] acting on `n` envs at once (one memory per row,
//! [`PolicyStats`] counters), rows in chunks of `ACT_LANES` (8) through the vectorised law,
//! compiled for the CPU's instruction set ([`crate::simd`]).

use super::baseline::BaselinePolicy;
use crate::control::ControllerMemory;
use crate::error::{AuvError, Result};
use crate::simd::{simd_dispatch, SimdLevel};
use crate::task::{OBS_DIM, OBS_NAMES};

/// Counters of a [`PolicyBatch`] since construction or [`PolicyBatch::reset_stats`], summed
/// over its rows: one `step` per row per [`PolicyBatch::act`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PolicyStats {
    /// Decisions taken (rows times calls).
    pub steps: u64,
    /// Decisions whose `tau_u` was clipped to `±tau_u_max_n`.
    pub saturated_u: u64,
    /// Decisions whose `tau_r` was clipped to `±tau_r_max_nm`.
    pub saturated_r: u64,
    /// Decisions with at least one channel clipped.
    pub saturated_any: u64,
    /// Decisions at which the `tau_r` denominator guard engaged (SPEC §4).
    pub guard: u64,
}

/// A [`BaselinePolicy`] acting on `n` envs at once, with one [`ControllerMemory`] per env
/// (row) and [`PolicyStats`] counters. This is what the Python predictors drive: one call per
/// batch step, observations as `n × OBS_DIM` float32 rows, normalised actions as `n × 2`.
#[derive(Debug, Clone, PartialEq)]
pub struct PolicyBatch {
    policy: BaselinePolicy,
    mem: Vec<ControllerMemory>,
    stats: PolicyStats,
}

/// Rows per chunk of the vectorised [`PolicyBatch::act`] (as `crate::batch::LANES`).
const ACT_LANES: usize = 8;

/// Largest batch a [`PolicyBatch`] accepts.
pub const MAX_POLICY_ROWS: usize = 1 << 24;

fn check_rows(n: usize) -> Result<()> {
    if n == 0 || n > MAX_POLICY_ROWS {
        return Err(AuvError::invalid("num_envs", n, format!("must be in [1, {MAX_POLICY_ROWS}]")));
    }
    Ok(())
}

fn shape(what: &str, expected: usize, got: usize) -> AuvError {
    AuvError::ShapeMismatch { what: what.into(), expected: expected.to_string(), got: got.to_string() }
}

impl PolicyBatch {
    /// `n` fresh memories ([`ControllerMemory::new`]) for `policy`.
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] (field `num_envs`) unless `1 <= n <= MAX_POLICY_ROWS`;
    /// [`AuvError::OutOfMemory`] when the memories cannot be allocated.
    pub fn new(policy: BaselinePolicy, n: usize) -> Result<Self> {
        check_rows(n)?;
        let mem = crate::alloc::try_vec(
            &format!("the controller memories of num_envs = {n}"),
            n,
            ControllerMemory::new(&policy.params),
        )?;
        Ok(PolicyBatch { policy, mem, stats: PolicyStats::default() })
    }

    /// The policy (parameters, nominal model, limits, period).
    pub fn policy(&self) -> &BaselinePolicy {
        &self.policy
    }

    /// Number of rows (envs).
    pub fn len(&self) -> usize {
        self.mem.len()
    }

    /// Always false (a batch has at least one row); for API symmetry with `len`.
    pub fn is_empty(&self) -> bool {
        self.mem.is_empty()
    }

    /// The memories, one per row.
    pub fn memories(&self) -> &[ControllerMemory] {
        &self.mem
    }

    /// Replaces every memory (restoring a saved batch).
    ///
    /// # Errors
    /// [`AuvError::ShapeMismatch`] unless `mem.len() == self.len()`; [`AuvError::NonFinite`]
    /// for a non-finite integral.
    pub fn set_memories(&mut self, mem: &[ControllerMemory]) -> Result<()> {
        if mem.len() != self.mem.len() {
            return Err(shape("memories", self.mem.len(), mem.len()));
        }
        if let Some((i, m)) = mem.iter().enumerate().find(|(_, m)| !m.ue_int.is_finite()) {
            return Err(AuvError::NonFinite { quantity: "memory ue_int".into(), env_index: i, value: m.ue_int });
        }
        self.mem.copy_from_slice(mem);
        Ok(())
    }

    /// Changes the number of rows; every memory starts fresh (the counters are kept).
    ///
    /// # Errors
    /// As [`PolicyBatch::new`].
    pub fn resize(&mut self, n: usize) -> Result<()> {
        check_rows(n)?;
        self.mem = crate::alloc::try_vec(
            &format!("the controller memories of num_envs = {n}"),
            n,
            ControllerMemory::new(&self.policy.params),
        )?;
        Ok(())
    }

    /// Resets the memory of the rows where `mask` is true (all rows for `None`).
    ///
    /// # Errors
    /// [`AuvError::ShapeMismatch`] unless `mask.len() == self.len()`.
    pub fn reset(&mut self, mask: Option<&[bool]>) -> Result<()> {
        let p = self.policy.params;
        match mask {
            None => self.mem.iter_mut().for_each(|m| m.reset(&p)),
            Some(mask) => {
                if mask.len() != self.mem.len() {
                    return Err(shape("mask", self.mem.len(), mask.len()));
                }
                self.mem.iter_mut().zip(mask).filter(|(_, r)| **r).for_each(|(m, _)| m.reset(&p));
            }
        }
        Ok(())
    }

    /// The counters.
    pub fn stats(&self) -> PolicyStats {
        self.stats
    }

    /// Sets the counters to zero.
    pub fn reset_stats(&mut self) {
        self.stats = PolicyStats::default();
    }

    /// Overwrites the counters (restoring a saved batch).
    pub fn set_stats(&mut self, stats: PolicyStats) {
        self.stats = stats;
    }

    /// One decision per row: where `episode_start[i]` is true, row `i`'s memory is reset
    /// **before** acting (SB3's `episode_start` convention); then [`BaselinePolicy::act`] on
    /// row `i` of `obs` writes the normalised action to row `i` of `actions` and advances the
    /// memory by one control period. Counts every decision in [`PolicyStats`].
    ///
    /// `obs`: `n × OBS_DIM` row-major float32 observations (`OBS_NAMES` order); `actions`:
    /// `n × 2` output in [-1, 1]. Does not allocate. Rows are taken in chunks of 8 through the
    /// vectorised [`BaselinePolicy::act_lanes`] (compiled for AVX2/AVX-512 where the CPU has
    /// them), the same decisions as row-by-row [`BaselinePolicy::act`], bit for bit.
    ///
    /// # Errors
    /// [`AuvError::ShapeMismatch`] for wrongly sized buffers; [`AuvError::NonFinite`] (naming
    /// `observation[k]` and the row) for a NaN/inf observation. Nothing changes on error.
    pub fn act(&mut self, obs: &[f32], episode_start: Option<&[bool]>, actions: &mut [f32]) -> Result<()> {
        let n = self.mem.len();
        if obs.len() != n * OBS_DIM {
            return Err(shape("observation", n * OBS_DIM, obs.len()));
        }
        if actions.len() != n * 2 {
            return Err(shape("actions", n * 2, actions.len()));
        }
        if let Some(es) = episode_start {
            if es.len() != n {
                return Err(shape("episode_start", n, es.len()));
            }
        }
        if let Some(k) = obs.iter().position(|x| !x.is_finite()) {
            let value = obs.get(k).map_or(f64::NAN, |x| f64::from(*x));
            return Err(AuvError::NonFinite {
                quantity: format!("observation[{}] ({})", k % OBS_DIM, OBS_NAMES.get(k % OBS_DIM).unwrap_or(&"?")),
                env_index: k / OBS_DIM,
                value,
            });
        }
        if let Some(es) = episode_start {
            let p = self.policy.params;
            self.mem.iter_mut().zip(es).filter(|(_, r)| **r).for_each(|(m, _)| m.reset(&p));
        }
        let (pol, mem, st) = (&self.policy, &mut self.mem[..], &mut self.stats);
        act_rows(SimdLevel::detect(), pol, obs, mem, actions, st);
        Ok(())
    }
}

/// Counts one decision in `st` and writes its action to `a`.
#[inline(always)]
fn book(st: &mut PolicyStats, a: &mut [f32], action: [f64; 2], saturated: [bool; 2], guard: bool) {
    for (dst, src) in a.iter_mut().zip(action) {
        *dst = src as f32;
    }
    st.steps += 1;
    st.saturated_u += u64::from(saturated[0]);
    st.saturated_r += u64::from(saturated[1]);
    st.saturated_any += u64::from(saturated[0] || saturated[1]);
    st.guard += u64::from(guard);
}

/// [`PolicyBatch::act`] after the checks and resets: chunks of [`ACT_LANES`] rows through
/// [`BaselinePolicy::act_lanes`], the remainder row by row through [`BaselinePolicy::act`]
/// (the same decisions bit for bit).
#[inline(always)]
fn act_rows_impl(
    pol: &BaselinePolicy,
    obs: &[f32],
    mem: &mut [ControllerMemory],
    actions: &mut [f32],
    st: &mut PolicyStats,
) {
    const W: usize = ACT_LANES;
    let mut chunks = obs.chunks_exact(W * OBS_DIM).zip(actions.chunks_exact_mut(2 * W)).zip(mem.chunks_exact_mut(W));
    for ((o, a), m) in chunks.by_ref() {
        let (Ok(m), Ok(rows)) =
            (<&mut [ControllerMemory; W]>::try_from(m), <&[[f32; OBS_DIM]; W]>::try_from(o.as_chunks::<OBS_DIM>().0))
        else {
            continue;
        };
        let d = pol.act_lanes(m, rows.each_ref());
        for (k, a) in a.chunks_exact_mut(2).enumerate() {
            let get = |x: &[f64; W]| x.get(k).copied().unwrap_or(0.0);
            let flag = |x: &[bool; W]| x.get(k).copied().unwrap_or(false);
            let (action, sat) =
                ([get(&d.action[0]), get(&d.action[1])], [flag(&d.saturated[0]), flag(&d.saturated[1])]);
            book(st, a, action, sat, flag(&d.guard_active));
        }
    }
    let tail = obs.len() / (W * OBS_DIM) * W;
    let rows = obs.chunks_exact(OBS_DIM).zip(actions.chunks_exact_mut(2)).zip(mem.iter_mut()).skip(tail);
    for ((o, a), m) in rows {
        let Ok(o) = <&[f32; OBS_DIM]>::try_from(o) else { continue };
        let d = pol.act(m, o);
        book(st, a, d.action, d.saturated, d.raw.guard_active);
    }
}

simd_dispatch! {
    /// [`act_rows_impl`] compiled for `level` (see `crate::simd::simd_dispatch`).
    fn act_rows(
        pol: &BaselinePolicy,
        obs: &[f32],
        mem: &mut [ControllerMemory],
        actions: &mut [f32],
        st: &mut PolicyStats,
    ) => act_rows_impl
}

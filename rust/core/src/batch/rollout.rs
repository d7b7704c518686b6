//! The batched closed loop of a baseline policy ([`BatchEnv::rollout_baseline`]): NFTSM or
//! NTSMC run on every env for a number of episodes, entirely in Rust, recording every step
//! ([`RolloutRecord`]). It computes no metric: the episode metrics have one definition,
//! `auv_gym.benchmark.metrics.episode_metrics`, which reads this record as it reads the
//! benchmark runner's.

// Indices below are bounded by `n`, and every buffer's length is checked against `n` at
// construction or at the entry of the public method that receives it.
#![allow(clippy::indexing_slicing)]

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use super::buffers::{split_cols, SoaFinalOut, SoaOut};
use super::params::Params;
use super::soa::{FinLanes, Lanes};
use super::step::LANES;
use super::threads::{run_lanes, split_parts, split_point, SPLIT};
use super::{Autoreset, BatchEnv, InterruptCheck, POLL_INTERVAL, POLL_WORK};
use crate::alloc;
use crate::control::ControllerMemory;
use crate::error::{AuvError, Result};
use crate::parallel::{PartSlot, Threads, MAX_THREADS};
use crate::policy::BaselinePolicy;
use crate::simd::simd_dispatch;
use crate::task::{TaskConfig, FLAG_DIM, INFO_DIM, OBS_DIM};

/// Steps of each env staged before they go to the record together: the steps of one env are a
/// contiguous row of the record, so writing each step straight there would touch a page per
/// env and step (thousands per step for a large batch: TLB misses); a stage of `STAGE` steps
/// per env is written as one run per env every `STAGE` steps.
const STAGE: usize = 16;

/// Info columns the record reads ([`crate::task::INFO_NAMES`]).
const TAU_U: usize = 0;
const TAU_R: usize = 1;
const POS_ERROR: usize = 4;

/// The per-step record of [`BatchEnv::rollout_baseline`] for `n` envs of `E` episodes each and
/// `K = max_steps`: episode `e` of env `i` is row `j = i E + e`. The benchmark runner's
/// `Rollout` holds the same arrays (one row per seed), and its metrics read either. Every value
/// is written by the rollout (the buffers' contents do not matter), except in the rows of
/// episodes that an interrupt kept from ending (their last steps may be missing).
#[derive(Debug)]
pub struct RolloutRecord<'a> {
    /// `n E × (K + 1)`: the position errors `e_0..e_L` \[m\] of row `j` at `j (K + 1)`
    /// (`e_0` from the reset, `e_k` after step `k`), NaN after the episode's end.
    pub pos_error: &'a mut [f64],
    /// `n E × K`: the applied `tau_u` \[N\] of each step (the `tau_u` info), 0 after the end.
    pub tau_u: &'a mut [f64],
    /// `n E × K`: the applied `tau_r` \[N m\], 0 after the end.
    pub tau_r: &'a mut [f64],
    /// `n E`: the steps `L` each episode ran.
    pub length: &'a mut [u32],
    /// `n E`: the undiscounted return, the rewards summed in step order from 0.
    pub returns: &'a mut [f64],
    /// `FLAG_DIM × n E`, column by column: the flags ([`crate::task::FLAG_NAMES`]) of each
    /// episode's last step.
    pub flags: &'a mut [bool],
    /// With one episode per env, optionally `(K + 1) × 2`: env 0's position `x, y` \[m\]
    /// after the reset and after each step of its episode, NaN after the end.
    pub path: Option<&'a mut [f64]>,
}

/// Owned buffers of a [`RolloutRecord`] for `n` envs of `episodes` episodes of `max_steps`
/// steps (zeroed; the rollout overwrites them): 24 bytes per episode and step.
#[derive(Debug, Clone, PartialEq)]
pub struct RolloutBuffers {
    /// [`RolloutRecord::pos_error`].
    pub pos_error: Vec<f64>,
    /// [`RolloutRecord::tau_u`].
    pub tau_u: Vec<f64>,
    /// [`RolloutRecord::tau_r`].
    pub tau_r: Vec<f64>,
    /// [`RolloutRecord::length`].
    pub length: Vec<u32>,
    /// [`RolloutRecord::returns`].
    pub returns: Vec<f64>,
    /// [`RolloutRecord::flags`].
    pub flags: Vec<bool>,
    /// [`RolloutRecord::path`].
    pub path: Option<Vec<f64>>,
}

impl RolloutBuffers {
    /// # Errors
    /// [`AuvError::OutOfMemory`] naming the sizes when the buffers cannot be allocated (or
    /// their size overflows).
    pub fn new(n: usize, episodes: usize, max_steps: usize, path: bool) -> Result<Self> {
        let what = format!(
            "the rollout record of num_envs = {n}, episodes_per_env = {episodes}, max_steps = {max_steps} \
             (24 bytes per episode and step)"
        );
        let rows = n.checked_mul(episodes);
        let size = |per: usize| rows.and_then(|r| r.checked_mul(per)).unwrap_or(usize::MAX);
        Ok(RolloutBuffers {
            pos_error: alloc::try_vec(&what, size(max_steps + 1), 0.0)?,
            tau_u: alloc::try_vec(&what, size(max_steps), 0.0)?,
            tau_r: alloc::try_vec(&what, size(max_steps), 0.0)?,
            length: alloc::try_vec(&what, size(1), 0)?,
            returns: alloc::try_vec(&what, size(1), 0.0)?,
            flags: alloc::try_vec(&what, size(FLAG_DIM), false)?,
            path: if path { Some(alloc::try_vec(&what, (max_steps + 1) * 2, 0.0)?) } else { None },
        })
    }

    /// The record the rollout writes into.
    pub fn record(&mut self) -> RolloutRecord<'_> {
        RolloutRecord {
            pos_error: &mut self.pos_error,
            tau_u: &mut self.tau_u,
            tau_r: &mut self.tau_r,
            length: &mut self.length,
            returns: &mut self.returns,
            flags: &mut self.flags,
            path: self.path.as_deref_mut(),
        }
    }
}

impl BatchEnv {
    /// Runs `policy` (NFTSM or NTSMC) on every env for `episodes_per_env` episodes each,
    /// entirely in Rust, and records every step into `record` (see [`RolloutRecord`]). At
    /// each step the policy acts on the env's current observation row
    /// ([`BaselinePolicy::act`]), with a [`ControllerMemory`] reset at the start of every
    /// episode, and its action is rounded to `f32` before the step, as the env's float32
    /// action space and the Python predictors pass it (so an episode is bit for bit what the
    /// benchmark runner plays with the controller's predictor). The envs are first reset
    /// ([`BatchEnv::reset_all`], `seeds` as there). With one episode per env an ended env is
    /// not reset (as with [`Autoreset::Disabled`]) and stays where it ended; with more, an
    /// ended episode is followed by a reset in the same step ([`Autoreset::SameStep`]).
    /// Envs that finished their episodes keep being stepped with zero actions until all have;
    /// nothing of them is recorded, and the envs are left wherever the rollout stopped (reset
    /// before stepping again). Runs on the configured threads. Returns the number of
    /// controller decisions recorded.
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] for `episodes_per_env = 0`, a path with more than one
    /// episode per env, or a policy whose limits or period differ from the env's;
    /// [`AuvError::ShapeMismatch`] for wrongly sized buffers.
    pub fn rollout_baseline(
        &mut self,
        policy: &BaselinePolicy,
        episodes_per_env: u32,
        seeds: Option<&[u64]>,
        record: RolloutRecord<'_>,
    ) -> Result<u64> {
        self.rollout_baseline_interruptible(policy, episodes_per_env, seeds, record, None)
    }

    /// [`BatchEnv::rollout_baseline`] that calls `interrupt` on the calling thread about every
    /// [`POLL_INTERVAL`] and stops, with [`AuvError::Interrupted`], when it returns true (the
    /// bindings check for Python signals there). The record is then incomplete and the envs
    /// are left mid-episode (reset them).
    ///
    /// # Errors
    /// As [`BatchEnv::rollout_baseline`]; [`AuvError::Interrupted`]; [`AuvError::OutOfMemory`]
    /// when the per-call buffers cannot be allocated; [`AuvError::Poisoned`] after a panic.
    pub fn rollout_baseline_interruptible(
        &mut self,
        policy: &BaselinePolicy,
        episodes_per_env: u32,
        seeds: Option<&[u64]>,
        record: RolloutRecord<'_>,
        interrupt: Option<InterruptCheck<'_>>,
    ) -> Result<u64> {
        self.check_usable()?;
        let n = self.n;
        let e = episodes_per_env as usize;
        if e == 0 {
            return Err(AuvError::invalid("episodes_per_env", 0, "must be >= 1"));
        }
        if policy.limits != self.cfg.limits {
            return Err(AuvError::invalid(
                "policy.limits",
                format!("{:?}", policy.limits),
                format!("must equal the env's limits {:?}", self.cfg.limits),
            ));
        }
        if policy.dt_s != self.cfg.dt_s {
            return Err(AuvError::invalid(
                "policy.dt_s",
                policy.dt_s,
                format!("must equal the env's dt_s = {}", self.cfg.dt_s),
            ));
        }
        if record.path.is_some() && e > 1 {
            return Err(AuvError::invalid("episodes_per_env", e, "must be 1 to record the path"));
        }
        let t_max = self.p.max_steps as usize;
        let rows = n.checked_mul(e);
        let size = |per: usize| rows.and_then(|r| r.checked_mul(per)).unwrap_or(usize::MAX);
        self.check_lens(&[
            ("pos_error", record.pos_error.len(), size(t_max + 1)),
            ("tau_u", record.tau_u.len(), size(t_max)),
            ("tau_r", record.tau_r.len(), size(t_max)),
            ("length", record.length.len(), size(1)),
            ("returns", record.returns.len(), size(1)),
            ("flags", record.flags.len(), size(FLAG_DIM)),
        ])?;
        if let Some(p) = record.path.as_deref() {
            self.check_lens(&[("path", p.len(), (t_max + 1) * 2)])?;
        }
        if let Some(s) = seeds {
            self.check_lens(&[("seeds", s.len(), n)])?;
        }
        // one episode each: ended envs stay where they ended (env 0's path needs its last
        // state); more: the next episode starts in the step that ended the previous one
        let mode = if e == 1 { Autoreset::Disabled } else { Autoreset::SameStep };
        // per-call buffers, never per step
        let od = self.p.od;
        let what = format!("the rollout buffers of num_envs = {n} envs");
        let fin_n = if mode == Autoreset::SameStep { n } else { 0 };
        let mut obs = alloc::try_vec(&what, n * od, 0f32)?;
        let mut reward = alloc::try_vec(&what, n, 0.0)?;
        let mut flags = alloc::try_vec(&what, n * FLAG_DIM, false)?;
        let mut info = alloc::try_vec(&what, n * INFO_DIM, 0.0)?;
        let mut fobs = alloc::try_vec(&what, fin_n * od, 0f32)?;
        let mut fflags = alloc::try_vec(&what, fin_n * FLAG_DIM, false)?;
        let mut finfo = alloc::try_vec(&what, fin_n * INFO_DIM, 0.0)?;
        let mut mem = alloc::try_vec(&what, n, ControllerMemory::new(&policy.params))?;
        let mut done = alloc::try_vec(&what, n, 0u32)?;
        let mut stage = alloc::try_vec(&what, n * 3 * STAGE, 0.0)?;
        let mut out = SoaOut { obs: &mut obs, reward: &mut reward, flags: &mut flags, info: &mut info };
        self.reset_all(seeds, &mut out)?;
        let mut fin = SoaFinalOut { obs: &mut fobs, flags: &mut fflags, info: &mut finfo };
        let stop = AtomicBool::new(false);
        let BatchEnv { cfg, p, st, actions, threads, .. } = self;
        let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            let fin = if mode == Autoreset::SameStep { Some(FinLanes::new(&mut fin, n, od)) } else { None };
            let lanes = Lanes::new(st, od, actions, out.columns(n), fin);
            let ctx = RolloutCtx { p, cfg, policy, mode, episodes: e, t_max, stop: &stop, interrupt };
            let rl = RolloutLanes::new(&mut mem, &mut done, &mut stage, record, n * e);
            if threads.count() > 1 && n > SPLIT {
                rollout_parallel(&ctx, lanes, rl, threads)
            } else {
                rollout_lanes(&ctx, lanes, rl, true)
            }
        }));
        match run {
            Err(_) => {
                self.poisoned = Some("a rollout".into());
                Err(AuvError::Poisoned("a rollout".into()))
            }
            Ok(_) if stop.load(Ordering::Relaxed) => Err(AuvError::Interrupted),
            Ok(decisions) => Ok(decisions),
        }
    }
}

pub(super) struct RolloutCtx<'a> {
    pub(super) p: &'a Params,
    pub(super) cfg: &'a TaskConfig,
    pub(super) policy: &'a BaselinePolicy,
    pub(super) mode: Autoreset,
    pub(super) episodes: usize,
    pub(super) t_max: usize,
    /// Set to stop every part (an interrupt).
    pub(super) stop: &'a AtomicBool,
    pub(super) interrupt: Option<InterruptCheck<'a>>,
}

/// One range of envs' share of the controller memories, the episode counters and the record.
pub(super) struct RolloutLanes<'a> {
    pub(super) mem: &'a mut [ControllerMemory],
    /// Episodes each env has finished.
    pub(super) done: &'a mut [u32],
    /// `3 STAGE` values per env: the errors, `tau_u` and `tau_r` of its steps not yet in the
    /// record (see [`STAGE`]).
    pub(super) stage: &'a mut [f64],
    pub(super) pos_error: &'a mut [f64],
    pub(super) tau_u: &'a mut [f64],
    pub(super) tau_r: &'a mut [f64],
    pub(super) length: &'a mut [u32],
    pub(super) returns: &'a mut [f64],
    pub(super) flags: [&'a mut [bool]; FLAG_DIM],
    /// Env 0's path (empty in every range but the first, and without a path).
    pub(super) path: &'a mut [f64],
}

impl<'a> RolloutLanes<'a> {
    fn new(
        mem: &'a mut [ControllerMemory],
        done: &'a mut [u32],
        stage: &'a mut [f64],
        r: RolloutRecord<'a>,
        rows: usize,
    ) -> Self {
        RolloutLanes {
            mem,
            done,
            stage,
            pos_error: r.pos_error,
            tau_u: r.tau_u,
            tau_r: r.tau_r,
            length: r.length,
            returns: r.returns,
            flags: super::buffers::columns(r.flags, rows),
            path: r.path.unwrap_or_default(),
        }
    }

    /// The first `mid` envs and the rest (`e` episodes of `t_max` steps each).
    pub(super) fn split_at(self, mid: usize, e: usize, t_max: usize) -> (Self, Self) {
        let (ma, mb) = self.mem.split_at_mut(mid);
        let (da, db) = self.done.split_at_mut(mid);
        let (sa, sb) = self.stage.split_at_mut(mid * 3 * STAGE);
        let rows = mid * e;
        let (pa, pb) = self.pos_error.split_at_mut(rows * (t_max + 1));
        let (ua, ub) = self.tau_u.split_at_mut(rows * t_max);
        let (ra, rb) = self.tau_r.split_at_mut(rows * t_max);
        let (la, lb) = self.length.split_at_mut(rows);
        let (ga, gb) = self.returns.split_at_mut(rows);
        let (fa, fb) = split_cols(self.flags, rows);
        let path_b: &mut [f64] = &mut [];
        (
            RolloutLanes {
                mem: ma,
                done: da,
                stage: sa,
                pos_error: pa,
                tau_u: ua,
                tau_r: ra,
                length: la,
                returns: ga,
                flags: fa,
                path: self.path,
            },
            RolloutLanes {
                mem: mb,
                done: db,
                stage: sb,
                pos_error: pb,
                tau_u: ub,
                tau_r: rb,
                length: lb,
                returns: gb,
                flags: fb,
                path: path_b,
            },
        )
    }
}

/// Runs the rollout of `l` on the batch's threads, one contiguous range of envs each.
pub(super) fn rollout_parallel(ctx: &RolloutCtx<'_>, l: Lanes<'_>, el: RolloutLanes<'_>, threads: &Threads) -> u64 {
    let parts = threads.count().clamp(1, MAX_THREADS);
    let n = l.len();
    let mut lanes: [PartSlot<Lanes<'_>>; MAX_THREADS] = std::array::from_fn(|_| PartSlot::new(None));
    split_parts(l, parts, &mut lanes);
    let mut records: [PartSlot<RolloutLanes<'_>>; MAX_THREADS] = std::array::from_fn(|_| PartSlot::new(None));
    let mut rest = el;
    let mut done = 0;
    for (k, slot) in records.iter_mut().enumerate().take(parts) {
        if k + 1 == parts {
            *slot = PartSlot::new(Some(rest));
            break;
        }
        let cut = split_point(n, k + 1, parts).clamp(done, n);
        let (a, b) = rest.split_at(cut - done, ctx.episodes, ctx.t_max);
        *slot = PartSlot::new(Some(a));
        rest = b;
        done = cut;
    }
    let decisions = std::sync::atomic::AtomicU64::new(0);
    // the parts still running; the calling thread, done with its own part, keeps calling the
    // interrupt check until they are done (only the calling thread may call it)
    let running = AtomicUsize::new(parts);
    let concurrent = threads.runs_concurrently(parts);
    threads.run(parts, &|k| {
        let done = PartDone(&running);
        // SAFETY: part `k` is the only one that touches slots `k`.
        let part = unsafe { (lanes.get(k).and_then(|s| s.take()), records.get(k).and_then(|s| s.take())) };
        if let (Some(l), Some(e)) = part {
            #[cfg(test)]
            if k > 0 && ctx.p.stall_workers {
                let t0 = std::time::Instant::now();
                while !ctx.stop.load(Ordering::Relaxed) && t0.elapsed() < std::time::Duration::from_secs(10) {
                    std::thread::sleep(std::time::Duration::from_millis(1));
                }
            }
            decisions.fetch_add(rollout_lanes(ctx, l, e, k == 0), Ordering::Relaxed);
        }
        if k == 0 && concurrent {
            drop(done);
            poll_until_done(ctx, &running);
        }
    });
    decisions.into_inner()
}

/// Counts a part of [`rollout_parallel`] as done when dropped (also when it panics, so that the
/// calling thread's wait ends).
pub(super) struct PartDone<'a>(&'a AtomicUsize);

impl Drop for PartDone<'_> {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::Release);
    }
}

/// The calling thread's wait for the other parts of [`rollout_parallel`]: calls the interrupt
/// check every [`POLL_INTERVAL`] and sets `stop` when it returns true (the workers stop at
/// their next step). Without a check, returns at once (the pool's own wait follows).
pub(super) fn poll_until_done(ctx: &RolloutCtx<'_>, running: &AtomicUsize) {
    let Some(check) = ctx.interrupt else { return };
    let mut polled = std::time::Instant::now();
    while running.load(Ordering::Acquire) > 0 {
        if ctx.stop.load(Ordering::Relaxed) {
            return;
        }
        let since = polled.elapsed();
        if since >= POLL_INTERVAL {
            polled = std::time::Instant::now();
            if check() {
                ctx.stop.store(true, Ordering::Relaxed);
                return;
            }
            continue;
        }
        // asleep, the core goes to the workers; a worker that finishes its part unparks this
        // thread (`parallel::Pool::run` registers it as the waiter), so the wait ends at once
        std::thread::park_timeout((POLL_INTERVAL - since).min(WAIT_SLICE));
    }
}

/// The longest sleep of the calling thread between two looks at the other parts while it
/// waits for them in an interruptible rollout (a guard: a finishing worker wakes it).
pub(super) const WAIT_SLICE: std::time::Duration = std::time::Duration::from_millis(5);

/// The rollout loop of one range of envs (see [`BatchEnv::rollout_baseline`]).
/// `polls`: this part calls the interrupt check (the calling thread's part); every part stops
/// when one did.
pub(super) fn rollout_lanes(ctx: &RolloutCtx<'_>, mut l: Lanes<'_>, rl: RolloutLanes<'_>, polls: bool) -> u64 {
    let n = l.len();
    let (e, t_max) = (ctx.episodes, ctx.t_max);
    let (w_err, w_tau) = (t_max + 1, t_max);
    let pol = ctx.policy;
    let RolloutLanes { mem, done, stage, pos_error, tau_u, tau_r, length, returns, mut flags, path } = rl;
    // the per-episode values start at zero; the steps' are written as they come, and the rest
    // of an episode's row (NaN errors, zero inputs) when it ends (one pass over the record)
    length.fill(0);
    returns.fill(0.0);
    flags.iter_mut().for_each(|c| c.fill(false));
    for i in 0..n {
        pos_error[i * e * w_err] = l.info[POS_ERROR][i];
    }
    let with_path = path.len() >= 2 && n > 0;
    if with_path {
        path[0] = l.st.x[0];
        path[1] = l.st.y[0];
    }
    let same_step = ctx.mode == Autoreset::SameStep;
    let mut decisions = 0u64;
    let interrupt = if polls { ctx.interrupt } else { None };
    let mut work = 0usize;
    let mut polled = std::time::Instant::now();
    loop {
        if ctx.stop.load(Ordering::Relaxed) {
            break;
        }
        if let Some(check) = interrupt {
            work += n.max(1);
            if work >= POLL_WORK {
                work = 0;
                if polled.elapsed() >= POLL_INTERVAL {
                    polled = std::time::Instant::now();
                    if check() {
                        ctx.stop.store(true, Ordering::Relaxed);
                        break;
                    }
                }
            }
        }
        if !rollout_policy(ctx.p.simd, pol, e, ObsRows { buf: l.obs, od: l.od }, l.actions, mem, done) {
            break;
        }
        run_lanes(ctx.p, ctx.cfg, ctx.mode, &mut l);
        for i in 0..n {
            let ep = done[i] as usize;
            if ep >= e {
                continue;
            }
            decisions += 1;
            let ended = l.flags[0][i] || l.flags[1][i];
            // an ended episode's last step is in the final buffers when the env was reset in it
            let (info, fl) = match l.fin.as_ref() {
                Some(f) if ended && same_step => (&f.info, &f.flags),
                _ => (&l.info, &l.flags),
            };
            let j = i * e + ep;
            let k = length[j] as usize;
            // step k + 1 of the episode into the stage; the stage into the record when full
            // or at the episode's end (steps k + 1 - c .. k + 1)
            let sg = &mut stage[i * 3 * STAGE..(i + 1) * 3 * STAGE];
            let c = k % STAGE;
            sg[c] = info[POS_ERROR][i];
            sg[STAGE + c] = info[TAU_U][i];
            sg[2 * STAGE + c] = info[TAU_R][i];
            if c + 1 == STAGE || ended {
                let s0 = k - c;
                let m = c + 1;
                pos_error[j * w_err + s0 + 1..j * w_err + s0 + 1 + m].copy_from_slice(&sg[..m]);
                tau_u[j * w_tau + s0..j * w_tau + s0 + m].copy_from_slice(&sg[STAGE..STAGE + m]);
                tau_r[j * w_tau + s0..j * w_tau + s0 + m].copy_from_slice(&sg[2 * STAGE..2 * STAGE + m]);
            }
            returns[j] += l.reward[i];
            length[j] = (k + 1) as u32;
            if with_path && i == 0 {
                path[2 * (k + 1)] = l.st.x[0];
                path[2 * (k + 1) + 1] = l.st.y[0];
            }
            if !ended {
                continue;
            }
            for (col, f) in flags.iter_mut().zip(fl.iter()) {
                col[j] = f[i];
            }
            pos_error[j * w_err + k + 2..(j + 1) * w_err].fill(f64::NAN);
            tau_u[j * w_tau + k + 1..(j + 1) * w_tau].fill(0.0);
            tau_r[j * w_tau + k + 1..(j + 1) * w_tau].fill(0.0);
            if with_path && i == 0 {
                path[2 * (k + 2)..].fill(f64::NAN);
            }
            mem[i].reset(&pol.params);
            done[i] += 1;
            if ep + 1 < e {
                // the next episode's reset sample (same-step autoreset: the step's info)
                pos_error[(j + 1) * w_err] = l.info[POS_ERROR][i];
            }
        }
    }
    decisions
}

/// The rollout's observation rows (`od` values each; the policy reads the first
/// [`OBS_DIM`]).
#[derive(Clone, Copy)]
pub(super) struct ObsRows<'a> {
    pub(super) buf: &'a [f32],
    pub(super) od: usize,
}

/// Observation row `i` of the rollout's observation buffer, the policy's input (the one
/// place the controller side reads the row layout).
#[inline(always)]
pub(super) fn rollout_obs_row<'a>(obs: ObsRows<'a>, i: usize) -> &'a [f32; OBS_DIM] {
    match <&[f32; OBS_DIM]>::try_from(&obs.buf[i * obs.od..i * obs.od + OBS_DIM]) {
        Ok(r) => r,
        Err(_) => unreachable!(),
    }
}

/// Writes a decision of `pol` into `actions` (env `i`): the normalised action rounded to
/// `f32`, as the float32 action space passes it.
#[inline(always)]
pub(super) fn put_action(action: [f64; 2], actions: &mut [f64], i: usize) {
    actions[2 * i] = f64::from(action[0] as f32);
    actions[2 * i + 1] = f64::from(action[1] as f32);
}

/// The policy's decisions for one rollout step (see [`rollout_policy`]).
#[inline(always)]
pub(super) fn rollout_policy_impl(
    pol: &BaselinePolicy,
    e: usize,
    obs: ObsRows<'_>,
    actions: &mut [f64],
    mem: &mut [ControllerMemory],
    done: &[u32],
) -> bool {
    let n = mem.len();
    let mut active = false;
    let mut o = 0;
    // full chunks of LANES envs through the vectorised law, the remainder env by env; an env
    // that has finished its episodes gets a zero action and keeps its memory
    while n - o >= LANES {
        let live: [bool; LANES] = std::array::from_fn(|k| (done[o + k] as usize) < e);
        if live.contains(&true) {
            active = true;
            let mut m: [ControllerMemory; LANES] = std::array::from_fn(|k| mem[o + k]);
            let d = pol.act_lanes(&mut m, std::array::from_fn(|k| rollout_obs_row(obs, o + k)));
            for k in 0..LANES {
                let i = o + k;
                if live[k] {
                    mem[i] = m[k];
                    put_action([d.action[0][k], d.action[1][k]], actions, i);
                } else {
                    actions[2 * i] = 0.0;
                    actions[2 * i + 1] = 0.0;
                }
            }
        } else {
            actions[2 * o..2 * (o + LANES)].fill(0.0);
        }
        o += LANES;
    }
    for i in o..n {
        if (done[i] as usize) < e {
            active = true;
            let d = pol.act(&mut mem[i], rollout_obs_row(obs, i));
            put_action(d.action, actions, i);
        } else {
            actions[2 * i] = 0.0;
            actions[2 * i + 1] = 0.0;
        }
    }
    active
}

simd_dispatch! {
    /// One decision of `pol` for every env of the range that has episodes left (`done[i] < e`),
    /// from its observation row, written to `actions` (zero for the others); returns whether
    /// any env was still active. Chunks of [`LANES`] envs go through
    /// [`BaselinePolicy::act_lanes`], compiled for the widest instruction set `simd`; the
    /// decisions equal [`BaselinePolicy::act`] env by env, bit for bit.
    fn rollout_policy(
        pol: &BaselinePolicy,
        e: usize,
        obs: ObsRows<'_>,
        actions: &mut [f64],
        mem: &mut [ControllerMemory],
        done: &[u32],
    ) -> bool => rollout_policy_impl
}

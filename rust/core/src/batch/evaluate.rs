//! The controller evaluation ([`BatchEnv::evaluate`]): a baseline policy run on every env for a
//! number of episodes, entirely in Rust, with per-episode statistics ([`EVAL_NAMES`]).

// Indices below are bounded by `n`, and every buffer's length is checked against `n` at
// construction or at the entry of the public method that receives it.
#![allow(clippy::indexing_slicing)]

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use super::buffers::{columns, split_cols, SoaFinalOut, SoaOut};
use super::params::Params;
use super::soa::{FinLanes, Lanes};
use super::step::LANES;
use super::threads::{run_lanes, split_parts, split_point, SPLIT};
use super::{Autoreset, BatchEnv, InterruptCheck, POLL_INTERVAL, POLL_WORK};
use crate::alloc;
use crate::control::{BaselinePolicy, ControllerMemory};
use crate::error::{AuvError, Result};
use crate::parallel::{PartSlot, Threads, MAX_THREADS};
use crate::simd::simd_dispatch;
use crate::task::{TaskConfig, FLAG_DIM, INFO_DIM, OBS_DIM};

/// Number of per-episode statistics of [`BatchEnv::evaluate`].
pub const EVAL_DIM: usize = 19;

/// Names of the per-episode statistics of [`BatchEnv::evaluate`], in storage order. Sums run
/// over the steps `k = 1..L` of the episode (`L` = `length`), with the step's info values:
/// `e_k` = `pos_error` \[m\], `t_k = k dt` \[s\], `tau` the saturated inputs \[N, N m\].
///
/// - `return`: `Σ r_k`; `length`: `L`; `terminated`, `truncated`, `diverged`,
///   `lost_track`: 0/1 flags of the last step;
/// - `rms_error` `sqrt(Σ e_k² / L)`, `max_error`, `final_error` `e_L` \[m\];
/// - `iae` `Σ e_k dt` \[m s\], `itae` `Σ t_k e_k dt` \[m s²\];
/// - `sum_tau_u2` `Σ tau_u²` \[N²\], `sum_tau_r2` `Σ tau_r²` \[N² m²\];
/// - `sum_abs_dtau_u`, `sum_abs_dtau_r`: `Σ_{k>=2} |tau_k - tau_{k-1}|` (chattering);
/// - `saturated_u_steps`, `saturated_r_steps`, `saturated_any_steps`: decisions clipped by
///   the actuator limits; `guard_steps`: decisions with the `tau_r` denominator guard active.
pub const EVAL_NAMES: [&str; EVAL_DIM] = [
    "return",
    "length",
    "terminated",
    "truncated",
    "diverged",
    "lost_track",
    "rms_error",
    "max_error",
    "final_error",
    "iae",
    "itae",
    "sum_tau_u2",
    "sum_tau_r2",
    "sum_abs_dtau_u",
    "sum_abs_dtau_r",
    "saturated_u_steps",
    "saturated_r_steps",
    "saturated_any_steps",
    "guard_steps",
];

/// Values per step of the optional trace of [`BatchEnv::evaluate`]: `x_e, y_e` \[m\],
/// `tau_u` \[N\], `tau_r` \[N m\].
pub const TRACE_DIM: usize = 4;

impl BatchEnv {
    /// Runs `policy` (NFTSM or NTSMC) on every env for `episodes_per_env` episodes each,
    /// entirely in Rust: at each step the policy acts on the env's current observation row
    /// ([`BaselinePolicy::act`]), with a [`ControllerMemory`] reset at the start of every
    /// episode; ended episodes are reset in the same step. The envs are first reset
    /// ([`BatchEnv::reset_all`], `seeds` as there) and are left wherever the evaluation
    /// stopped (reset before stepping again). Envs that finished their episodes keep being
    /// stepped with zero actions until all have; nothing of them is recorded.
    ///
    /// `stats` (`EVAL_DIM × n × episodes_per_env`: statistic `k` of episode `e` of env `i` at
    /// `(k n + i) E + e`) receives [`EVAL_NAMES`]. `trace`, if given
    /// (`n × E × max_steps × TRACE_DIM`), receives `x_e, y_e, tau_u, tau_r` at every step, NaN
    /// after the episode's end. Runs on the configured threads. Returns the number of
    /// controller decisions recorded.
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] for `episodes_per_env = 0` or a policy whose limits or
    /// period differ from the env's; [`AuvError::ShapeMismatch`] for wrongly sized buffers.
    pub fn evaluate(
        &mut self,
        policy: &BaselinePolicy,
        episodes_per_env: u32,
        seeds: Option<&[u64]>,
        stats: &mut [f64],
        trace: Option<&mut [f64]>,
    ) -> Result<u64> {
        self.evaluate_interruptible(policy, episodes_per_env, seeds, stats, trace, None)
    }

    /// [`BatchEnv::evaluate`] that calls `interrupt` on the calling thread about every
    /// [`POLL_INTERVAL`] and stops, with [`AuvError::Interrupted`], when it returns true (the
    /// bindings check for Python signals there). The outputs are then incomplete and the envs
    /// are left mid-episode (reset them).
    ///
    /// # Errors
    /// As [`BatchEnv::evaluate`]; [`AuvError::Interrupted`]; [`AuvError::OutOfMemory`] when
    /// the per-call buffers cannot be allocated; [`AuvError::Poisoned`] after a panic.
    pub fn evaluate_interruptible(
        &mut self,
        policy: &BaselinePolicy,
        episodes_per_env: u32,
        seeds: Option<&[u64]>,
        stats: &mut [f64],
        trace: Option<&mut [f64]>,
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
        let t_max = self.p.max_steps as usize;
        let stats_len = (EVAL_DIM * n).checked_mul(e);
        self.check_lens(&[("stats", stats.len(), stats_len.unwrap_or(usize::MAX))])?;
        if let Some(tr) = trace.as_deref() {
            let want = n.checked_mul(e).and_then(|x| x.checked_mul(t_max * TRACE_DIM));
            self.check_lens(&[("trace", tr.len(), want.unwrap_or(usize::MAX))])?;
        }
        if let Some(s) = seeds {
            self.check_lens(&[("seeds", s.len(), n)])?;
        }
        // evaluation buffers: allocated per call, never per step
        let od = self.p.od;
        let what = format!("the evaluation buffers of num_envs = {n} envs");
        let mut obs = alloc::try_vec(&what, n * od, 0f32)?;
        let mut reward = alloc::try_vec(&what, n, 0.0)?;
        let mut flags = alloc::try_vec(&what, n * FLAG_DIM, false)?;
        let mut info = alloc::try_vec(&what, n * INFO_DIM, 0.0)?;
        let mut fobs = alloc::try_vec(&what, n * od, 0f32)?;
        let mut fflags = alloc::try_vec(&what, n * FLAG_DIM, false)?;
        let mut finfo = alloc::try_vec(&what, n * INFO_DIM, 0.0)?;
        let mut ev = EvalState {
            mem: alloc::try_vec(&what, n, ControllerMemory::new(&policy.params))?,
            done: alloc::try_vec(&what, n, 0)?,
            acc: alloc::try_vec(&what, n, Acc::default())?,
        };
        let mut out = SoaOut { obs: &mut obs, reward: &mut reward, flags: &mut flags, info: &mut info };
        self.reset_all(seeds, &mut out)?;
        let mut fin = SoaFinalOut { obs: &mut fobs, flags: &mut fflags, info: &mut finfo };
        let stop = AtomicBool::new(false);
        let BatchEnv { cfg, p, st, bank, actions, threads, .. } = self;
        let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            let fin = FinLanes::new(&mut fin, n, od);
            let lanes = Lanes::new(st, bank, od, actions, out.columns(n), Some(fin));
            let mut trace_empty: [f64; 0] = [];
            let trace_on = trace.is_some();
            let tr = trace.unwrap_or(&mut trace_empty);
            let ctx = EvalCtx { p, cfg, policy, episodes: e, t_max, trace_on, stop: &stop, interrupt };
            let el = EvalLanes {
                mem: &mut ev.mem,
                done: &mut ev.done,
                acc: &mut ev.acc,
                stats: columns::<f64, EVAL_DIM>(stats, n * e),
                trace: tr,
            };
            if threads.count() > 1 && n > SPLIT {
                eval_parallel(&ctx, lanes, el, threads)
            } else {
                eval_lanes(&ctx, lanes, el, true)
            }
        }));
        match run {
            Err(_) => {
                self.poisoned = Some("an evaluation".into());
                Err(AuvError::Poisoned("an evaluation".into()))
            }
            Ok(_) if stop.load(Ordering::Relaxed) => Err(AuvError::Interrupted),
            Ok(decisions) => Ok(decisions),
        }
    }
}

/// Per-episode accumulators of one env during [`BatchEnv::evaluate`].
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Acc {
    pub(super) ret: f64,
    pub(super) len: u32,
    pub(super) sum_e2: f64,
    pub(super) max_e: f64,
    pub(super) iae: f64,
    pub(super) itae: f64,
    pub(super) tu2: f64,
    pub(super) tr2: f64,
    pub(super) dtu: f64,
    pub(super) dtr: f64,
    pub(super) prev_tu: f64,
    pub(super) prev_tr: f64,
    pub(super) sat_u: u32,
    pub(super) sat_r: u32,
    pub(super) sat_any: u32,
    pub(super) guard: u32,
}

pub(super) struct EvalState {
    pub(super) mem: Vec<ControllerMemory>,
    pub(super) done: Vec<u32>,
    pub(super) acc: Vec<Acc>,
}

pub(super) struct EvalCtx<'a> {
    pub(super) p: &'a Params,
    pub(super) cfg: &'a TaskConfig,
    pub(super) policy: &'a BaselinePolicy,
    pub(super) episodes: usize,
    pub(super) t_max: usize,
    pub(super) trace_on: bool,
    /// Set to stop every part (an interrupt).
    pub(super) stop: &'a AtomicBool,
    pub(super) interrupt: Option<InterruptCheck<'a>>,
}

pub(super) struct EvalLanes<'a> {
    pub(super) mem: &'a mut [ControllerMemory],
    pub(super) done: &'a mut [u32],
    pub(super) acc: &'a mut [Acc],
    pub(super) stats: [&'a mut [f64]; EVAL_DIM],
    pub(super) trace: &'a mut [f64],
}

impl<'a> EvalLanes<'a> {
    pub(super) fn split_at(self, mid: usize, e: usize, per_env_trace: usize) -> (Self, Self) {
        let (ma, mb) = {
            let whole = self.mem;
            whole.split_at_mut(mid)
        };
        let (da, db) = {
            let whole = self.done;
            whole.split_at_mut(mid)
        };
        let (aa, ab) = {
            let whole = self.acc;
            whole.split_at_mut(mid)
        };
        let (sa, sb) = split_cols(self.stats, mid * e);
        let trace = self.trace;
        let cut = (mid * per_env_trace).min(trace.len());
        let (ta, tb) = trace.split_at_mut(cut);
        (
            EvalLanes { mem: ma, done: da, acc: aa, stats: sa, trace: ta },
            EvalLanes { mem: mb, done: db, acc: ab, stats: sb, trace: tb },
        )
    }
}

/// Runs the evaluation of `l` on the batch's threads, one contiguous range of envs each.
pub(super) fn eval_parallel(ctx: &EvalCtx<'_>, l: Lanes<'_>, el: EvalLanes<'_>, threads: &Threads) -> u64 {
    let parts = threads.count().clamp(1, MAX_THREADS);
    let n = l.len();
    let per_env_trace = if ctx.trace_on { ctx.episodes * ctx.t_max * TRACE_DIM } else { 0 };
    let mut lanes: [PartSlot<Lanes<'_>>; MAX_THREADS] = std::array::from_fn(|_| PartSlot::new(None));
    split_parts(l, parts, &mut lanes);
    let mut evals: [PartSlot<EvalLanes<'_>>; MAX_THREADS] = std::array::from_fn(|_| PartSlot::new(None));
    let mut rest = el;
    let mut done = 0;
    for (k, slot) in evals.iter_mut().enumerate().take(parts) {
        if k + 1 == parts {
            *slot = PartSlot::new(Some(rest));
            break;
        }
        let cut = split_point(n, k + 1, parts).clamp(done, n);
        let (a, b) = rest.split_at(cut - done, ctx.episodes, per_env_trace);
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
        let part = unsafe { (lanes.get(k).and_then(|s| s.take()), evals.get(k).and_then(|s| s.take())) };
        if let (Some(l), Some(e)) = part {
            #[cfg(test)]
            if k > 0 && ctx.p.stall_workers {
                let t0 = std::time::Instant::now();
                while !ctx.stop.load(Ordering::Relaxed) && t0.elapsed() < std::time::Duration::from_secs(10) {
                    std::thread::sleep(std::time::Duration::from_millis(1));
                }
            }
            decisions.fetch_add(eval_lanes(ctx, l, e, k == 0), Ordering::Relaxed);
        }
        if k == 0 && concurrent {
            drop(done);
            poll_until_done(ctx, &running);
        }
    });
    decisions.into_inner()
}

/// Counts a part of [`eval_parallel`] as done when dropped (also when it panics, so that the
/// calling thread's wait ends).
pub(super) struct PartDone<'a>(&'a AtomicUsize);

impl Drop for PartDone<'_> {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::Release);
    }
}

/// The calling thread's wait for the other parts of [`eval_parallel`]: calls the interrupt
/// check every [`POLL_INTERVAL`] and sets `stop` when it returns true (the workers stop at
/// their next step). Without a check, returns at once (the pool's own wait follows).
pub(super) fn poll_until_done(ctx: &EvalCtx<'_>, running: &AtomicUsize) {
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
/// waits for them in an interruptible evaluation (a guard: a finishing worker wakes it).
pub(super) const WAIT_SLICE: std::time::Duration = std::time::Duration::from_millis(5);

/// The evaluation loop of one range of envs (see [`BatchEnv::evaluate`]).
/// `polls`: this part calls the interrupt check (the calling thread's part); every part stops
/// when one did.
pub(super) fn eval_lanes(ctx: &EvalCtx<'_>, mut l: Lanes<'_>, el: EvalLanes<'_>, polls: bool) -> u64 {
    let n = l.len();
    let (e, t_max) = (ctx.episodes, ctx.t_max);
    let pol = ctx.policy;
    let dt = ctx.p.dt;
    let EvalLanes { mem, done, acc, mut stats, trace } = el;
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
        if !eval_policy(ctx.p.simd, pol, e, ObsRows { buf: l.obs, od: l.od }, l.actions, mem, done, acc) {
            break;
        }
        run_lanes(ctx.p, ctx.cfg, Autoreset::SameStep, &mut l);
        let Some(fin) = l.fin.as_ref() else { break };
        for i in 0..n {
            let ep = done[i] as usize;
            if ep >= e {
                continue;
            }
            decisions += 1;
            let ended = l.flags[0][i] || l.flags[1][i];
            let info = |k: usize| if ended { fin.info[k][i] } else { l.info[k][i] };
            let (tu, tr, x_e, y_e, pe, t) = (info(0), info(1), info(2), info(3), info(4), info(5));
            let a = &mut acc[i];
            if ctx.trace_on {
                let base = ((i * e + ep) * t_max + a.len as usize) * TRACE_DIM;
                if let Some(row) = trace.get_mut(base..base + TRACE_DIM) {
                    row.copy_from_slice(&[x_e, y_e, tu, tr]);
                }
            }
            a.ret += l.reward[i];
            if a.len > 0 {
                a.dtu += (tu - a.prev_tu).abs();
                a.dtr += (tr - a.prev_tr).abs();
            }
            a.len += 1;
            a.sum_e2 += pe * pe;
            a.max_e = a.max_e.max(pe);
            a.iae += pe * dt;
            a.itae += t * pe * dt;
            a.tu2 += tu * tu;
            a.tr2 += tr * tr;
            a.prev_tu = tu;
            a.prev_tr = tr;
            if !ended {
                continue;
            }
            let flag = |k: usize| if fin.flags[k][i] { 1.0 } else { 0.0 };
            let len = f64::from(a.len);
            let vals: [f64; EVAL_DIM] = [
                a.ret,
                len,
                flag(0),
                flag(1),
                flag(2),
                flag(3),
                (a.sum_e2 / len).sqrt(),
                a.max_e,
                pe,
                a.iae,
                a.itae,
                a.tu2,
                a.tr2,
                a.dtu,
                a.dtr,
                f64::from(a.sat_u),
                f64::from(a.sat_r),
                f64::from(a.sat_any),
                f64::from(a.guard),
            ];
            for (col, v) in stats.iter_mut().zip(vals) {
                col[i * e + ep] = v;
            }
            if ctx.trace_on {
                let from = ((i * e + ep) * t_max + a.len as usize) * TRACE_DIM;
                let to = ((i * e + ep) + 1) * t_max * TRACE_DIM;
                if let Some(rest) = trace.get_mut(from..to) {
                    rest.fill(f64::NAN);
                }
            }
            *a = Acc::default();
            mem[i].reset(&pol.params);
            done[i] += 1;
        }
    }
    decisions
}

/// The evaluation's observation rows (`od` values each; the policy reads the first
/// [`OBS_DIM`]).
#[derive(Clone, Copy)]
pub(super) struct ObsRows<'a> {
    pub(super) buf: &'a [f32],
    pub(super) od: usize,
}

/// Observation row `i` of the evaluation's observation buffer, the policy's input (the one
/// place the controller side reads the row layout).
#[inline(always)]
pub(super) fn eval_obs_row<'a>(obs: ObsRows<'a>, i: usize) -> &'a [f32; OBS_DIM] {
    match <&[f32; OBS_DIM]>::try_from(&obs.buf[i * obs.od..i * obs.od + OBS_DIM]) {
        Ok(r) => r,
        Err(_) => unreachable!(),
    }
}

/// Books a decision of env `i`: its action into `actions`, its saturation flags and guard into
/// the counters `a`.
#[inline(always)]
pub(super) fn record_decision(
    action: [f64; 2],
    sat: [bool; 2],
    guard: bool,
    actions: &mut [f64],
    i: usize,
    a: &mut Acc,
) {
    actions[2 * i] = action[0];
    actions[2 * i + 1] = action[1];
    a.sat_u += u32::from(sat[0]);
    a.sat_r += u32::from(sat[1]);
    a.sat_any += u32::from(sat[0] || sat[1]);
    a.guard += u32::from(guard);
}

/// The policy's decisions for one evaluation step (see [`eval_policy`]).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn eval_policy_impl(
    pol: &BaselinePolicy,
    e: usize,
    obs: ObsRows<'_>,
    actions: &mut [f64],
    mem: &mut [ControllerMemory],
    done: &[u32],
    acc: &mut [Acc],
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
            let d = pol.act_lanes(&mut m, std::array::from_fn(|k| eval_obs_row(obs, o + k)));
            for k in 0..LANES {
                let i = o + k;
                if live[k] {
                    mem[i] = m[k];
                    let (sat, guard) = ([d.saturated[0][k], d.saturated[1][k]], d.guard_active[k]);
                    record_decision([d.action[0][k], d.action[1][k]], sat, guard, actions, i, &mut acc[i]);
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
            let d = pol.act(&mut mem[i], eval_obs_row(obs, i));
            record_decision(d.action, d.saturated, d.raw.guard_active, actions, i, &mut acc[i]);
        } else {
            actions[2 * i] = 0.0;
            actions[2 * i + 1] = 0.0;
        }
    }
    active
}

simd_dispatch! {
    /// One decision of `pol` for every env of the range that has episodes left (`done[i] < e`),
    /// from its observation row, written to `actions` (zero for the others) and counted in
    /// `acc`; returns whether any env was still active. Chunks of [`LANES`] envs go through
    /// [`BaselinePolicy::act_lanes`], compiled for the widest instruction set `simd`; the
    /// decisions equal [`BaselinePolicy::act`] env by env, bit for bit.
    #[allow(clippy::too_many_arguments)]
    fn eval_policy(
        pol: &BaselinePolicy,
        e: usize,
        obs: ObsRows<'_>,
        actions: &mut [f64],
        mem: &mut [ControllerMemory],
        done: &[u32],
        acc: &mut [Acc],
    ) -> bool => eval_policy_impl
}

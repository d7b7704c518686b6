//! Struct-of-arrays batched stepping with autoreset. The single env is a batch of one: the
//! dynamics, reward, observation and reset below are the only implementation.
//!
//! **Layout.** Every per-env quantity is one contiguous `n`-long buffer, allocated at
//! construction (state `x, y, psi, u, v, r`, the cached `sin psi, cos psi`, the previous
//! action, the step counter, the disturbance, the trajectory and the random stream of each
//! env). Stepping allocates nothing.
//!
//! **Step.** The batch is walked in chunks of [`LANES`] envs (the remainder one env at a
//! time); every intermediate value of a chunk lives in its own local array, so the compiler
//! proves that nothing aliases and vectorises each loop over the lanes. Per chunk:
//!
//! 1. *vectorised*: actions are clipped and scaled, and RK4 advances the chunk
//!    ([`rk4_step_with`]) with the branch-free [`fastmath::sin_cos_fast`];
//! 2. *vectorised*: envelope check and time, the reference at that time (fixed circle,
//!    lemniscate or line: [`Circle::eval_with`] etc.; other trajectories env by env), tracking
//!    errors, reward ([`task::reward_with`] with [`fastmath::exp_fast`]), flags, infos and the
//!    observation ([`task::observation`]);
//! 3. outputs and state written back (observation rows by an 8 × 8 transpose with AVX), then,
//!    env by env and only where needed, the autoresets.
//!
//! Passes 1-2 also record whether an argument fell outside the fast range of `sin_cos` or
//! `exp` (huge headings or phases, subnormal exponentials); the chunk is then recomputed with
//! the checked functions before anything is written. Every element therefore equals
//! [`fastmath::sin_cos`] and [`fastmath::exp`] exactly, whatever the chunk, the lane, the
//! instruction set (chosen at run time: AVX-512, AVX2 or portable; no FMA contraction, so the
//! three give the same bits) or the thread it ran on.
//!
//! **Threads.** With more than one thread ([`crate::parallel`]), the batch is cut into
//! contiguous ranges (multiples of 64 envs) stepped concurrently; nothing crosses ranges.
//!
//! **Outputs.** Observations row by row (`n × obs_dim`), rewards, and the flags and infos
//! column by column: in one buffer each ([`SoaOut`]: `FLAG_DIM × n`, `INFO_DIM × n`) or in
//! one slice per flag and info ([`ColumnOut`]).

// Indices below are bounded by `n`, and every buffer's length is checked against `n` at
// construction or at the entry of the public method that receives it.
#![allow(clippy::indexing_slicing)]

use serde::{Deserialize, Serialize};

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use crate::alloc;
use crate::control::{BaselinePolicy, ControllerMemory};
use crate::disturbances::{ContextSpec, RandomizationState, Randomizer, CONTEXT_DIM};
use crate::dynamics::{rk4_step_with, Coeffs, Input, Medium, State};
use crate::error::{AuvError, Result};
use crate::fastmath;
use crate::parallel::{PartSlot, ThreadSetting, Threads, MAX_THREADS};
use crate::rng::EnvRng;
use crate::simd::simd_dispatch;
pub use crate::simd::SimdLevel;
use crate::task::{
    self, Envelope, ObservationSpec, RewardWeights, TaskConfig, EXT_DIM, FLAG_DIM, FLAG_NAMES, INFO_DIM, INFO_NAMES,
    OBS_DIM,
};
use crate::trajectories::{Circle, Lemniscate, Line, RefPoint, Trajectory, TrajectorySpec};

/// What happens to an env whose episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Autoreset {
    /// Nothing: the caller resets (the single env).
    Disabled,
    /// Gymnasium's NEXT_STEP: the next `step` resets the env, ignores its action and returns the
    /// first observation with reward 0 and both flags false.
    NextStep,
    /// Gymnasium's SAME_STEP (and SB3's convention): the env is reset within the step that ended
    /// it; the terminal observation, flags and info go to the `final_*` buffers, and the step
    /// returns the first observation and the reset info (`diverged = lost_track = false`) with
    /// the step's reward, `terminated` and `truncated`.
    SameStep,
}

/// Output buffers of a step or reset with flags and infos stored column by column, each in
/// one buffer (the layout Python's dict-of-arrays infos need). A [`ColumnOut`] with contiguous
/// columns: see [`SoaOut::columns`].
#[derive(Debug)]
pub struct SoaOut<'a> {
    /// `n × OBS_DIM` observations, one row per env.
    pub obs: &'a mut [f32],
    /// `n` rewards.
    pub reward: &'a mut [f64],
    /// `FLAG_DIM × n`: flag `k` of env `i` at `k n + i` (terminated, truncated, diverged,
    /// lost_track).
    pub flags: &'a mut [bool],
    /// `INFO_DIM × n`: info `k` of env `i` at `k n + i` (tau_u, tau_r, x_e, y_e, pos_error, t).
    pub info: &'a mut [f64],
}

/// Terminal data of [`Autoreset::SameStep`], column layout as [`SoaOut`]. Entries of envs
/// that did not end in the step are left untouched.
#[derive(Debug)]
pub struct SoaFinalOut<'a> {
    /// `n × OBS_DIM` terminal observations.
    pub obs: &'a mut [f32],
    /// `FLAG_DIM × n` terminal flags.
    pub flags: &'a mut [bool],
    /// `INFO_DIM × n` terminal infos.
    pub info: &'a mut [f64],
}

/// Output buffers of a step with every flag and info in its own slice of `n` (what a caller
/// that hands out one array per info key writes into directly): what the step and the resets
/// write.
#[derive(Debug)]
pub struct ColumnOut<'a> {
    /// `n × OBS_DIM` observations, one row per env.
    pub obs: &'a mut [f32],
    /// `n` rewards.
    pub reward: &'a mut [f64],
    /// terminated, truncated, diverged, lost_track: `n` each.
    pub flags: [&'a mut [bool]; FLAG_DIM],
    /// tau_u, tau_r, x_e, y_e, pos_error, t: `n` each.
    pub info: [&'a mut [f64]; INFO_DIM],
}

impl SoaOut<'_> {
    /// The same buffers as a [`ColumnOut`] of `n` envs: `flags` and `info` cut into their
    /// columns of `n`. Never panics: a buffer of the wrong length gives a column of the wrong
    /// length, which the step and the resets reject.
    pub fn columns(&mut self, n: usize) -> ColumnOut<'_> {
        ColumnOut {
            obs: &mut *self.obs,
            reward: &mut *self.reward,
            flags: columns(&mut *self.flags, n),
            info: columns(&mut *self.info, n),
        }
    }
}

impl ColumnOut<'_> {
    /// No buffers: for lane views that write no outputs (drawing episodes).
    fn empty() -> ColumnOut<'static> {
        ColumnOut { obs: &mut [], reward: &mut [], flags: Default::default(), info: Default::default() }
    }
}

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

/// The reference evaluated inside the vectorised pass: one fixed analytic trajectory shared
/// by every env, or each env's own (evaluated env by env).
#[derive(Debug, Clone, Copy, PartialEq)]
enum FastTraj {
    Circle(Circle),
    Lemniscate(Lemniscate),
    Line(Line),
    PerEnv,
}

/// Everything the step reads but never writes, derived from the configuration once.
#[derive(Debug, Clone)]
struct Params {
    coeffs: Coeffs,
    ob: [f64; OBS_DIM],
    max_steps: u32,
    dt: f64,
    h: f64,
    substeps: u32,
    tau_u_max: f64,
    tau_r_max: f64,
    envelope: Envelope,
    weights: RewardWeights,
    lost_m: f64,
    reward_lo: f64,
    fast: FastTraj,
    /// The reference at `t = 0` of a fixed trajectory (every reset needs it; `None`: drawn
    /// per episode, evaluated at each reset).
    ref0: Option<RefPoint>,
    simd: SimdLevel,
    /// The domain randomisation, `None` when it is off (the vectorised path without it).
    rz: Option<Randomizer>,
    /// Observation noise is on (the observation is rebuilt from the measured state).
    noise: bool,
    /// Task version 2: the randomisation in blocks over lanes, velocities flushed below
    /// [`fastmath::FLUSH_TINY`] ([`TaskConfig::task_version`]).
    v2: bool,
    /// Length of an observation row ([`TaskConfig::obs_dim`]).
    od: usize,
    /// The extended observation is on; its bounds.
    ext: bool,
    ob_ext: [f64; EXT_DIM],
    /// The bounds of the whole observation row (`od` values; the context's after the first
    /// [`OBS_DIM`]).
    ob_row: Vec<f64>,
    /// Tests only: every part of a step panics after stepping its envs.
    #[cfg(test)]
    inject_panic: bool,
    /// Tests only: the worker parts of an evaluation wait until it is stopped (10 s at most)
    /// before starting (the calling thread's part then finishes first).
    #[cfg(test)]
    stall_workers: bool,
}

impl Params {
    fn new(cfg: &TaskConfig) -> Result<Self> {
        let fast = match &cfg.trajectory {
            TrajectorySpec::Fixed { trajectory: Trajectory::Circle(c) } => FastTraj::Circle(*c),
            TrajectorySpec::Fixed { trajectory: Trajectory::Lemniscate(l) } => FastTraj::Lemniscate(*l),
            TrajectorySpec::Fixed { trajectory: Trajectory::Line(l) } => FastTraj::Line(*l),
            _ => FastTraj::PerEnv,
        };
        let rz = if cfg.randomization.is_off() && cfg.randomization.context == ContextSpec::Off {
            None
        } else {
            Some(Randomizer::new(&cfg.randomization, cfg.dt_s, cfg.params)?.with_task_version(cfg.task_version))
        };
        let mut ob_row = cfg.obs_bounds().to_vec();
        let ext = cfg.observation == ObservationSpec::Extended;
        if ext {
            ob_row.extend(cfg.ext_bounds());
        }
        if let (Some(z), ContextSpec::Observation) = (&rz, cfg.randomization.context) {
            let mut b = z.context_bounds();
            // the context's mean accelerations include the task's constant disturbance
            for (bk, d) in b[CTX_D_MEAN..CTX_D_MEAN + 3].iter_mut().zip(cfg.disturbance.max_abs()) {
                *bk += d;
            }
            // a component that cannot vary gets the bound 1 (a zero-width box is not a space)
            ob_row.extend(b.iter().map(|&b| if b > 0.0 { b * (1.0 + 1e-6) } else { 1.0 }));
        }
        Ok(Params {
            coeffs: cfg.params.coeffs(),
            ob: cfg.obs_bounds(),
            max_steps: cfg.max_steps(),
            dt: cfg.dt_s,
            h: cfg.dt_s / f64::from(cfg.substeps),
            substeps: cfg.substeps,
            tau_u_max: cfg.limits.tau_u_max_n,
            tau_r_max: cfg.limits.tau_r_max_nm,
            envelope: cfg.envelope,
            weights: cfg.reward,
            lost_m: cfg.lost_track_m,
            reward_lo: cfg.reward.bounds().0,
            fast,
            ref0: match &cfg.trajectory {
                TrajectorySpec::Fixed { trajectory } => Some(trajectory.eval(0.0)),
                _ => None,
            },
            simd: SimdLevel::detect(),
            noise: cfg.randomization.obs_noise.is_on(),
            v2: cfg.task_version >= 2,
            od: cfg.obs_dim(),
            ext,
            ob_ext: cfg.ext_bounds(),
            ob_row,
            rz,
            #[cfg(test)]
            inject_panic: false,
            #[cfg(test)]
            stall_workers: false,
        })
    }
}

/// The per-env state, struct of arrays.
#[derive(Debug, Clone)]
struct Soa {
    x: Vec<f64>,
    y: Vec<f64>,
    psi: Vec<f64>,
    u: Vec<f64>,
    v: Vec<f64>,
    r: Vec<f64>,
    /// `fastmath::sin_cos(psi)`, kept in step with `psi` (the next step's first RK4 stage and
    /// the observation need it).
    sin_psi: Vec<f64>,
    cos_psi: Vec<f64>,
    prev_a_u: Vec<f64>,
    prev_a_r: Vec<f64>,
    steps: Vec<u32>,
    pending: Vec<bool>,
    d_u: Vec<f64>,
    d_v: Vec<f64>,
    d_r: Vec<f64>,
    vc_x: Vec<f64>,
    vc_y: Vec<f64>,
    traj: Vec<Trajectory>,
    rng: Vec<EnvRng>,
    /// Per-env randomisation state, the episode's plant coefficients and context (empty when
    /// randomisation is off).
    rz: Vec<RandomizationState>,
    coeffs: Vec<Coeffs>,
    ctx: Vec<[f64; CONTEXT_DIM]>,
}

impl Soa {
    /// Bytes per env of the state (with randomisation: `rz`), of the action buffer and of the
    /// evaluation's per-call buffers, for the budget check of [`BatchEnv::with_threads`].
    fn bytes_per_env(rz: bool, od: usize) -> usize {
        use std::mem::size_of;
        let base = 15 * size_of::<f64>()
            + size_of::<u32>()
            + size_of::<bool>()
            + size_of::<Trajectory>()
            + size_of::<EnvRng>()
            + 2 * size_of::<f64>();
        let randomized = if rz {
            size_of::<RandomizationState>() + size_of::<Coeffs>() + size_of::<[f64; CONTEXT_DIM]>()
        } else {
            0
        };
        base + randomized + od * size_of::<f32>()
    }

    /// The state of `n` envs, allocated fallibly (see [`crate::alloc`]).
    fn try_new(n: usize, traj0: Trajectory, p: &Params) -> Result<Self> {
        let m = if p.rz.is_some() { n } else { 0 };
        let what = format!("the state of num_envs = {n} envs");
        let f = |v: f64| alloc::try_vec(&what, n, v);
        Ok(Soa {
            x: f(0.0)?,
            y: f(0.0)?,
            psi: f(0.0)?,
            u: f(0.0)?,
            v: f(0.0)?,
            r: f(0.0)?,
            sin_psi: f(0.0)?,
            cos_psi: f(1.0)?,
            prev_a_u: f(0.0)?,
            prev_a_r: f(0.0)?,
            steps: alloc::try_vec(&what, n, 0)?,
            pending: alloc::try_vec(&what, n, false)?,
            d_u: f(0.0)?,
            d_v: f(0.0)?,
            d_r: f(0.0)?,
            vc_x: f(0.0)?,
            vc_y: f(0.0)?,
            traj: alloc::try_vec(&what, n, traj0)?,
            rng: alloc::try_from_fn(&what, n, |i| EnvRng::new(i as u64))?,
            rz: alloc::try_vec(&what, m, RandomizationState::default())?,
            coeffs: alloc::try_vec(&what, m, p.coeffs)?,
            ctx: alloc::try_vec(&what, m, [0.0; CONTEXT_DIM])?,
        })
    }
}

/// Splits `K` column slices at `mid`.
#[allow(clippy::type_complexity)]
fn split_cols<T, const K: usize>(cols: [&mut [T]; K], mid: usize) -> ([&mut [T]; K], [&mut [T]; K]) {
    let mut pairs = cols.map(|c| c.split_at_mut(mid));
    let left = std::array::from_fn(|k| std::mem::take(&mut pairs[k].0));
    let right = std::array::from_fn(|k| std::mem::take(&mut pairs[k].1));
    (left, right)
}

/// Cuts a `K × n` column-major buffer into its `K` columns. A buffer of another length than
/// `K n` gives a short column (or a long last one) instead of a panic.
fn columns<T, const K: usize>(flat: &mut [T], n: usize) -> [&mut [T]; K] {
    let mut rest = flat;
    std::array::from_fn(|k| {
        let rest_now = std::mem::take(&mut rest);
        let len = if k + 1 == K { rest_now.len() } else { n.min(rest_now.len()) };
        let (col, tail) = rest_now.split_at_mut(len);
        rest = tail;
        col
    })
}

/// Asks the CPU to bring `x` into the cache (L2 and up) ahead of its use; no effect on the
/// program's state, a no-op on other architectures.
#[inline(always)]
fn prefetch<T>(x: &T) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T1};
        let p = (x as *const T).cast::<i8>();
        for k in 0..std::mem::size_of::<T>().div_ceil(64) {
            // SAFETY: a prefetch is a hint; it never faults, whatever the address.
            unsafe { _mm_prefetch::<_MM_HINT_T1>(p.wrapping_add(64 * k)) };
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = x;
}

#[cold]
#[inline(never)]
fn shape_mismatch(what: &str, got: usize, want: usize) -> AuvError {
    AuvError::ShapeMismatch { what: what.into(), expected: want.to_string(), got: got.to_string() }
}

/// Mutable views of a contiguous range of envs: state, actions and outputs.
struct Lanes<'a> {
    x: &'a mut [f64],
    y: &'a mut [f64],
    psi: &'a mut [f64],
    u: &'a mut [f64],
    v: &'a mut [f64],
    r: &'a mut [f64],
    sn: &'a mut [f64],
    cs: &'a mut [f64],
    pau: &'a mut [f64],
    par: &'a mut [f64],
    steps: &'a mut [u32],
    pending: &'a mut [bool],
    d_u: &'a mut [f64],
    d_v: &'a mut [f64],
    d_r: &'a mut [f64],
    vc_x: &'a mut [f64],
    vc_y: &'a mut [f64],
    traj: &'a mut [Trajectory],
    rng: &'a mut [EnvRng],
    rz: &'a mut [RandomizationState],
    coeffs: &'a mut [Coeffs],
    ctx: &'a mut [[f64; CONTEXT_DIM]],
    actions: &'a mut [f64],
    /// Observation rows of `od` values.
    obs: &'a mut [f32],
    od: usize,
    reward: &'a mut [f64],
    flags: [&'a mut [bool]; FLAG_DIM],
    info: [&'a mut [f64]; INFO_DIM],
    fin: Option<FinLanes<'a>>,
}

struct FinLanes<'a> {
    obs: &'a mut [f32],
    od: usize,
    flags: [&'a mut [bool]; FLAG_DIM],
    info: [&'a mut [f64]; INFO_DIM],
}

impl<'a> FinLanes<'a> {
    fn new(f: &'a mut SoaFinalOut<'_>, n: usize, od: usize) -> Self {
        FinLanes { obs: &mut *f.obs, od, flags: columns(&mut *f.flags, n), info: columns(&mut *f.info, n) }
    }

    fn split_at(self, mid: usize) -> (Self, Self) {
        let (oa, ob) = {
            let whole = self.obs;
            whole.split_at_mut(mid * self.od)
        };
        let od = self.od;
        let (fa, fb) = split_cols(self.flags, mid);
        let (ia, ib) = split_cols(self.info, mid);
        (FinLanes { obs: oa, od, flags: fa, info: ia }, FinLanes { obs: ob, od, flags: fb, info: ib })
    }
}

impl<'a> Lanes<'a> {
    /// Views of the whole batch writing into the column slices of `out`; an empty `out`
    /// ([`ColumnOut::empty`]) gives a view for operations that write no outputs (drawing
    /// episodes).
    fn new(st: &'a mut Soa, od: usize, actions: &'a mut [f64], out: ColumnOut<'a>, fin: Option<FinLanes<'a>>) -> Self {
        Lanes {
            x: &mut st.x,
            y: &mut st.y,
            psi: &mut st.psi,
            u: &mut st.u,
            v: &mut st.v,
            r: &mut st.r,
            sn: &mut st.sin_psi,
            cs: &mut st.cos_psi,
            pau: &mut st.prev_a_u,
            par: &mut st.prev_a_r,
            steps: &mut st.steps,
            pending: &mut st.pending,
            d_u: &mut st.d_u,
            d_v: &mut st.d_v,
            d_r: &mut st.d_r,
            vc_x: &mut st.vc_x,
            vc_y: &mut st.vc_y,
            traj: &mut st.traj,
            rng: &mut st.rng,
            rz: &mut st.rz,
            coeffs: &mut st.coeffs,
            ctx: &mut st.ctx,
            actions,
            obs: out.obs,
            od,
            reward: out.reward,
            flags: out.flags,
            info: out.info,
            fin,
        }
    }

    fn len(&self) -> usize {
        self.x.len()
    }

    fn split_at(self, mid: usize) -> (Self, Self) {
        macro_rules! sp {
            ($($f:ident),*) => {{
                $(let $f = { let whole = self.$f; whole.split_at_mut(mid) };)*
                (($($f.0,)*), ($($f.1,)*))
            }};
        }
        let (
            (x, y, psi, u, v, r, sn, cs, pau, par, steps, pending),
            (x2, y2, psi2, u2, v2, r2, sn2, cs2, pau2, par2, steps2, pending2),
        ) = sp!(x, y, psi, u, v, r, sn, cs, pau, par, steps, pending);
        let ((d_u, d_v, d_r, vc_x, vc_y, traj, rng, reward), (d_u2, d_v2, d_r2, vc_x2, vc_y2, traj2, rng2, reward2)) =
            sp!(d_u, d_v, d_r, vc_x, vc_y, traj, rng, reward);
        let (actions, actions2) = {
            let whole = self.actions;
            whole.split_at_mut(2 * mid)
        };
        let od = self.od;
        let (obs, obs2) = {
            let whole = self.obs;
            whole.split_at_mut(mid * od)
        };
        let (rz, rz2) = split_maybe(self.rz, mid);
        let (coeffs, coeffs2) = split_maybe(self.coeffs, mid);
        let (ctx, ctx2) = split_maybe(self.ctx, mid);
        let (flags, flags2) = split_cols(self.flags, mid);
        let (info, info2) = split_cols(self.info, mid);
        let (fin, fin2) = match self.fin {
            Some(f) => {
                let (a, b) = f.split_at(mid);
                (Some(a), Some(b))
            }
            None => (None, None),
        };
        (
            Lanes {
                x,
                y,
                psi,
                u,
                v,
                r,
                sn,
                cs,
                pau,
                par,
                steps,
                pending,
                d_u,
                d_v,
                d_r,
                vc_x,
                vc_y,
                traj,
                rng,
                rz,
                coeffs,
                ctx,
                actions,
                obs,
                od,
                reward,
                flags,
                info,
                fin,
            },
            Lanes {
                x: x2,
                y: y2,
                psi: psi2,
                u: u2,
                v: v2,
                r: r2,
                sn: sn2,
                cs: cs2,
                pau: pau2,
                par: par2,
                steps: steps2,
                pending: pending2,
                d_u: d_u2,
                d_v: d_v2,
                d_r: d_r2,
                vc_x: vc_x2,
                vc_y: vc_y2,
                traj: traj2,
                rng: rng2,
                rz: rz2,
                coeffs: coeffs2,
                ctx: ctx2,
                actions: actions2,
                obs: obs2,
                od,
                reward: reward2,
                flags: flags2,
                info: info2,
                fin: fin2,
            },
        )
    }

    #[inline(always)]
    fn state(&self, i: usize) -> State {
        State { x: self.x[i], y: self.y[i], psi: self.psi[i], u: self.u[i], v: self.v[i], r: self.r[i] }
    }

    /// Sets the state of env `i` and its cached `sin_cos(psi)`.
    #[inline]
    fn set_state(&mut self, i: usize, s: State) {
        self.x[i] = s.x;
        self.y[i] = s.y;
        self.psi[i] = s.psi;
        self.u[i] = s.u;
        self.v[i] = s.v;
        self.r[i] = s.r;
        let (sn, cs) = fastmath::sin_cos(s.psi);
        self.sn[i] = sn;
        self.cs[i] = cs;
    }

    /// Draws the next episode of env `i` from its stream: trajectory, disturbance, initial
    /// state, then the randomisation's episode settings (none when it is off, so the first
    /// three do not depend on it).
    /// Returns the episode's reference at `t = 0` (for [`Lanes::write_reset`]).
    fn draw_episode(&mut self, p: &Params, cfg: &TaskConfig, i: usize) -> RefPoint {
        let rng = &mut self.rng[i];
        // a fixed trajectory is already in place (it consumes no draws): skip the copy, and
        // take its point at t = 0 from `p` (a reset neither reads the env's copy nor evaluates it)
        let r0 = match p.ref0 {
            Some(r0) => r0,
            None => {
                self.traj[i] = cfg.trajectory.sample(rng);
                self.traj[i].eval(0.0)
            }
        };
        let m = cfg.disturbance.sample(rng);
        let s = cfg.init.sample_at(&r0, rng);
        self.d_u[i] = m.d_u;
        self.d_v[i] = m.d_v;
        self.d_r[i] = m.d_r;
        self.vc_x[i] = m.vc_x;
        self.vc_y[i] = m.vc_y;
        self.set_state(i, s);
        self.steps[i] = 0;
        self.pau[i] = 0.0;
        self.par[i] = 0.0;
        self.pending[i] = false;
        if let Some(rz) = &p.rz {
            let plant = rz.begin_episode(&mut self.rz[i], &mut self.rng[i]);
            self.coeffs[i] = plant.coeffs();
            self.ctx[i] = episode_context(rz, &self.rz[i], [m.d_u, m.d_v, m.d_r]);
        }
        r0
    }

    /// Writes the reset outputs of env `i`: the observation at `t = 0` with no previous action,
    /// reward 0, flags false, `tau = 0`, the errors and `t = 0`.
    /// `rf`: the episode's reference at `t = 0` ([`Lanes::draw_episode`] returns it).
    fn write_reset(&mut self, p: &Params, i: usize, rf: &RefPoint) {
        let s = self.state(i);
        let row = obs_row(self.obs, self.od, i);
        let (so, sn, cs) = match &p.rz {
            Some(rz) if p.noise => {
                let sm = rz.measure(&mut self.rz[i], &s);
                let (sn, cs) = fastmath::sin_cos(sm.psi);
                (sm, sn, cs)
            }
            _ => (s, self.sn[i], self.cs[i]),
        };
        task::observe(&so, sn, cs, rf, [0.0, 0.0], &p.ob, row);
        if p.ext {
            let ev = task::observation_ext(so.x - rf.p[0], so.y - rf.p[1], sn, cs, rf, &p.ob_ext);
            let o = i * self.od + OBS_DIM;
            for (x, v) in self.obs[o..o + EXT_DIM].iter_mut().zip(ev) {
                *x = v;
            }
        }
        self.write_context(i);
        self.reward[i] = 0.0;
        for f in self.flags.iter_mut() {
            f[i] = false;
        }
        let (x_e, y_e) = (s.x - rf.p[0], s.y - rf.p[1]);
        let vals = [0.0, 0.0, x_e, y_e, pos_error(x_e, y_e), 0.0];
        for (col, v) in self.info.iter_mut().zip(vals) {
            col[i] = v;
        }
    }
}

impl Lanes<'_> {
    /// Writes env `i`'s context into the last [`CONTEXT_DIM`] values of its observation row
    /// (nothing when the context is not part of the observation).
    #[inline]
    fn write_context(&mut self, i: usize) {
        // rows hold 17 or 27 values without the context, 39 or 49 with it
        if self.od >= OBS_DIM + CONTEXT_DIM {
            let row = &mut self.obs[(i + 1) * self.od - CONTEXT_DIM..(i + 1) * self.od];
            for (o, c) in row.iter_mut().zip(&self.ctx[i]) {
                *o = *c as f32;
            }
        }
    }
}

// an observation row is told apart by its length: 17, 27 (extended), 39, 49 (with the context)
const _: () = assert!(OBS_DIM + EXT_DIM < OBS_DIM + CONTEXT_DIM);

/// The first [`OBS_DIM`] values of row `i` of a buffer with rows of `od >= OBS_DIM` values.
#[inline(always)]
fn obs_row(buf: &mut [f32], od: usize, i: usize) -> &mut [f32; OBS_DIM] {
    let row = &mut buf[i * od..i * od + OBS_DIM];
    match <&mut [f32; OBS_DIM]>::try_from(row) {
        Ok(r) => r,
        // The slice has exactly OBS_DIM elements.
        Err(_) => unreachable!(),
    }
}

/// Index of `d_u_mean` in the context ([`crate::disturbances::CONTEXT_NAMES`]).
const CTX_D_MEAN: usize = 8;

/// The context of an episode: [`Randomizer::context`] with the task's constant disturbance
/// `d` added to the mean accelerations (so the context holds the total mean disturbance).
fn episode_context(rz: &Randomizer, z: &RandomizationState, d: [f64; 3]) -> [f64; CONTEXT_DIM] {
    let mut c = rz.context(z);
    for (ck, dk) in c[CTX_D_MEAN..CTX_D_MEAN + 3].iter_mut().zip(d) {
        *ck += dk;
    }
    c
}

/// `s.split_at_mut(mid)`, or two empty slices for an empty `s` (per-env buffers that are only
/// allocated when a feature is on).
#[allow(clippy::type_complexity)]
fn split_maybe<T>(s: &mut [T], mid: usize) -> (&mut [T], &mut [T]) {
    if s.is_empty() {
        (s, &mut [])
    } else {
        s.split_at_mut(mid)
    }
}

/// `|p - p_d| = sqrt(x_e² + y_e²)` [m] (no `hypot`: it does not vectorise; positions are
/// bounded far below overflow).
#[inline(always)]
fn pos_error(x_e: f64, y_e: f64) -> f64 {
    (x_e * x_e + y_e * y_e).sqrt()
}

/// `if take_old { old } else { new }`: both values are loaded from the chunk's local arrays,
/// so the compiler emits a lane-wise select.
#[inline(always)]
fn blend(take_old: bool, old: f64, new: f64) -> f64 {
    if take_old {
        old
    } else {
        new
    }
}

/// How the vectorised passes evaluate `sin_cos` and `exp`.
trait MathMode {
    fn sin_cos(x: f64, out_of_range: &mut bool) -> (f64, f64);
    fn exp(x: f64, out_of_range: &mut bool) -> f64;
}

/// Branch-free kernels; records arguments outside their range.
struct Fast;
/// The checked functions (the reference the fast path must equal).
struct Checked;

impl MathMode for Fast {
    #[inline(always)]
    fn sin_cos(x: f64, out_of_range: &mut bool) -> (f64, f64) {
        *out_of_range |= !fastmath::sin_cos_in_range(x);
        fastmath::sin_cos_fast(x)
    }
    #[inline(always)]
    fn exp(x: f64, out_of_range: &mut bool) -> f64 {
        *out_of_range |= !fastmath::exp_in_range(x);
        fastmath::exp_fast(x)
    }
}

impl MathMode for Checked {
    #[inline(always)]
    fn sin_cos(x: f64, _: &mut bool) -> (f64, f64) {
        fastmath::sin_cos(x)
    }
    #[inline(always)]
    fn exp(x: f64, _: &mut bool) -> f64 {
        fastmath::exp(x)
    }
}

/// Envs per chunk of the vectorised step: one AVX-512 register of doubles (two AVX2 ones).
/// Every intermediate value of a chunk lives in its own local array, so the compiler knows
/// that nothing aliases and vectorises each loop over the lanes without run-time checks.
pub const LANES: usize = 8;

/// `src[o..o + m]` in the first `m` lanes, zeros in the others (a full chunk is one
/// fixed-size copy, not a `memcpy` call).
#[inline(always)]
fn load<T: Copy + Default, const W: usize>(src: &[T], o: usize, m: usize) -> [T; W] {
    let mut a = [T::default(); W];
    if m == W {
        a.copy_from_slice(&src[o..o + W]);
    } else {
        for (d, s) in a.iter_mut().zip(&src[o..o + m]) {
            *d = *s;
        }
    }
    a
}

/// The first `m` lanes of `src` into `dst[o..o + m]`.
#[inline(always)]
fn store<T: Copy, const W: usize>(dst: &mut [T], src: &[T; W], o: usize, m: usize) {
    if m == W {
        dst[o..o + W].copy_from_slice(src);
    } else {
        for (d, s) in dst[o..o + m].iter_mut().zip(src) {
            *d = *s;
        }
    }
}

/// Transposes the observation columns of a chunk (`obs[c][k]`: component `c` of lane `k`)
/// into the first [`OBS_DIM`] values of the rows of `dst` (rows of `od` values, `m = dst.len() / od`
/// lanes). Pure data movement.
#[inline(always)]
fn write_obs_rows<const W: usize>(simd: SimdLevel, obs: &[[f32; W]; OBS_DIM], dst: &mut [f32], od: usize) {
    #[cfg(target_arch = "x86_64")]
    if simd != SimdLevel::Portable && W.is_multiple_of(8) && od == OBS_DIM && dst.len() == W * OBS_DIM {
        for (g, rows) in dst.chunks_exact_mut(8 * OBS_DIM).enumerate() {
            let cols: [[f32; 8]; OBS_DIM] = std::array::from_fn(|c| std::array::from_fn(|k| obs[c][8 * g + k]));
            // SAFETY: `simd` is a level this CPU supports (see `run_lanes`), and both imply AVX.
            unsafe { obs_rows_avx(&cols, rows) };
        }
        return;
    }
    let _ = simd;
    for (k, row) in dst.chunks_exact_mut(od).enumerate() {
        for (x, col) in row.iter_mut().zip(obs) {
            *x = col[k];
        }
    }
}

/// [`write_obs_rows`] for a full chunk with AVX: two 8 × 8 transposes (components 0-7 and
/// 8-15, 24 shuffles each) and the last component element by element.
///
/// # Safety
/// The CPU must support AVX.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
#[inline]
unsafe fn obs_rows_avx(obs: &[[f32; 8]; OBS_DIM], dst: &mut [f32]) {
    use std::arch::x86_64::{
        __m256, _mm256_loadu_ps, _mm256_permute2f128_ps, _mm256_shuffle_ps, _mm256_storeu_ps, _mm256_unpackhi_ps,
        _mm256_unpacklo_ps,
    };
    if dst.len() != 8 * OBS_DIM {
        return;
    }
    #[inline(always)]
    unsafe fn transpose(r: [__m256; 8]) -> [__m256; 8] {
        let t0 = _mm256_unpacklo_ps(r[0], r[1]);
        let t1 = _mm256_unpackhi_ps(r[0], r[1]);
        let t2 = _mm256_unpacklo_ps(r[2], r[3]);
        let t3 = _mm256_unpackhi_ps(r[2], r[3]);
        let t4 = _mm256_unpacklo_ps(r[4], r[5]);
        let t5 = _mm256_unpackhi_ps(r[4], r[5]);
        let t6 = _mm256_unpacklo_ps(r[6], r[7]);
        let t7 = _mm256_unpackhi_ps(r[6], r[7]);
        let u0 = _mm256_shuffle_ps::<0x44>(t0, t2);
        let u1 = _mm256_shuffle_ps::<0xEE>(t0, t2);
        let u2 = _mm256_shuffle_ps::<0x44>(t1, t3);
        let u3 = _mm256_shuffle_ps::<0xEE>(t1, t3);
        let u4 = _mm256_shuffle_ps::<0x44>(t4, t6);
        let u5 = _mm256_shuffle_ps::<0xEE>(t4, t6);
        let u6 = _mm256_shuffle_ps::<0x44>(t5, t7);
        let u7 = _mm256_shuffle_ps::<0xEE>(t5, t7);
        [
            _mm256_permute2f128_ps::<0x20>(u0, u4),
            _mm256_permute2f128_ps::<0x20>(u1, u5),
            _mm256_permute2f128_ps::<0x20>(u2, u6),
            _mm256_permute2f128_ps::<0x20>(u3, u7),
            _mm256_permute2f128_ps::<0x31>(u0, u4),
            _mm256_permute2f128_ps::<0x31>(u1, u5),
            _mm256_permute2f128_ps::<0x31>(u2, u6),
            _mm256_permute2f128_ps::<0x31>(u3, u7),
        ]
    }
    // SAFETY: every load reads 8 floats of one `[f32; LANES]` column (LANES = 8); every store
    // writes 8 floats at `17 k` or `17 k + 8` for `k < 8`, inside `dst` (length 136, checked).
    unsafe {
        let lo = transpose(std::array::from_fn(|c| _mm256_loadu_ps(obs[c].as_ptr())));
        let hi = transpose(std::array::from_fn(|c| _mm256_loadu_ps(obs[8 + c].as_ptr())));
        let d = dst.as_mut_ptr();
        for k in 0..8 {
            _mm256_storeu_ps(d.add(k * OBS_DIM), lo[k]);
            _mm256_storeu_ps(d.add(k * OBS_DIM + 8), hi[k]);
        }
    }
    for (k, row) in dst.chunks_exact_mut(OBS_DIM).enumerate() {
        row[16] = obs[16][k];
    }
}

/// Stores `new` into `dst[o..o + m]` except in the lanes where `keep` is set.
#[inline(always)]
fn commit<const W: usize>(dst: &mut [f64], new: &[f64; W], keep: &[bool; W], o: usize, m: usize) {
    let old = load::<_, W>(dst, o, m);
    let mut v = [0.0; W];
    for k in 0..W {
        v[k] = blend(keep[k], old[k], new[k]);
    }
    store(dst, &v, o, m);
}

/// One step of the chunk `[o, o + m)` (`m <= LANES`). Passes 1-2 compute, lane-wise and
/// vectorised: RK4, envelope and time, the reference, errors, reward, flags, observation.
/// With `M = Fast`, if an argument fell outside the fast range of `sin_cos` or `exp` the
/// function returns `true` before writing anything (the caller then runs it with `Checked`).
/// Pass 3 writes the outputs and the state, then serves the rare autoresets lane by lane
/// (pending resets of `NextStep` ignore the computed step).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn step_chunk<M: MathMode, const W: usize, const DR: bool>(
    p: &Params,
    cfg: &TaskConfig,
    mode: Autoreset,
    l: &mut Lanes<'_>,
    o: usize,
    m: usize,
    dr: &DrChunk<W>,
) -> bool {
    let mut bad = false;
    let (c, h, tu_max, tr_max) = (p.coeffs, p.h, p.tau_u_max, p.tau_r_max);
    let (envelope, dt, ob, weights) = (p.envelope, p.dt, p.ob, p.weights);
    let (lost_m, reward_lo, max_steps) = (p.lost_m, p.reward_lo, p.max_steps);
    // inputs
    let mut act_u = [0.0; W];
    let mut act_r = [0.0; W];
    for (k, a) in l.actions[2 * o..2 * (o + m)].chunks_exact(2).enumerate() {
        act_u[k] = a[0];
        act_r[k] = a[1];
    }
    let (x, y, psi) = (load::<_, W>(l.x, o, m), load::<_, W>(l.y, o, m), load::<_, W>(l.psi, o, m));
    let (u, v, rr) = (load::<_, W>(l.u, o, m), load::<_, W>(l.v, o, m), load::<_, W>(l.r, o, m));
    let (sn0, cs0) = (load::<_, W>(l.sn, o, m), load::<_, W>(l.cs, o, m));
    let (du, dv, dr_) = (load::<_, W>(l.d_u, o, m), load::<_, W>(l.d_v, o, m), load::<_, W>(l.d_r, o, m));
    let (vcx, vcy) = (load::<_, W>(l.vc_x, o, m), load::<_, W>(l.vc_y, o, m));
    let (pau, par) = (load::<_, W>(l.pau, o, m), load::<_, W>(l.par, o, m));
    let steps = load::<_, W>(l.steps, o, m);
    // pass 1: inputs and RK4
    let mut au = [0.0; W];
    let mut ar = [0.0; W];
    let mut tu = [0.0; W];
    let mut tr = [0.0; W];
    let mut x1 = [0.0; W];
    let mut y1 = [0.0; W];
    let mut psi1 = [0.0; W];
    let mut u1 = [0.0; W];
    let mut v1 = [0.0; W];
    let mut r1 = [0.0; W];
    let mut sn1 = [0.0; W];
    let mut cs1 = [0.0; W];
    // with randomisation, the plant's coefficients, input and medium of each lane come from
    // the pre-pass (`DR` is a constant: the other path compiles as if it did not exist)
    let medium = |k: usize| {
        let w = Medium { d_u: du[k], d_v: dv[k], d_r: dr_[k], vc_x: vcx[k], vc_y: vcy[k] };
        if DR {
            let z = dr.medium[k];
            Medium {
                d_u: w.d_u + z.d_u,
                d_v: w.d_v + z.d_v,
                d_r: w.d_r + z.d_r,
                vc_x: w.vc_x + z.vc_x,
                vc_y: w.vc_y + z.vc_y,
            }
        } else {
            w
        }
    };
    let plant = |k: usize| if DR { &dr.coeffs[k] } else { &c };
    for k in 0..W {
        let a_u = act_u[k].clamp(-1.0, 1.0);
        let a_r = act_r[k].clamp(-1.0, 1.0);
        let tau = Input { tau_u: a_u * tu_max, tau_r: a_r * tr_max };
        let applied = if DR { Input { tau_u: dr.tau[k][0], tau_r: dr.tau[k][1] } } else { tau };
        let w = medium(k);
        let s0 = State { x: x[k], y: y[k], psi: psi[k], u: u[k], v: v[k], r: rr[k] };
        let (s1, s, co) = rk4_step_with(plant(k), &s0, sn0[k], cs0[k], &applied, &w, h, |a| M::sin_cos(a, &mut bad));
        au[k] = a_u;
        ar[k] = a_r;
        tu[k] = tau.tau_u;
        tr[k] = tau.tau_r;
        x1[k] = s1.x;
        y1[k] = s1.y;
        psi1[k] = s1.psi;
        u1[k] = s1.u;
        v1[k] = s1.v;
        r1[k] = s1.r;
        sn1[k] = s;
        cs1[k] = co;
    }
    for _ in 1..p.substeps {
        for k in 0..W {
            let tau = if DR {
                Input { tau_u: dr.tau[k][0], tau_r: dr.tau[k][1] }
            } else {
                Input { tau_u: tu[k], tau_r: tr[k] }
            };
            let w = medium(k);
            let s = State { x: x1[k], y: y1[k], psi: psi1[k], u: u1[k], v: v1[k], r: r1[k] };
            let (s1, sn, co) = rk4_step_with(plant(k), &s, sn1[k], cs1[k], &tau, &w, h, |a| M::sin_cos(a, &mut bad));
            x1[k] = s1.x;
            y1[k] = s1.y;
            psi1[k] = s1.psi;
            u1[k] = s1.u;
            v1[k] = s1.v;
            r1[k] = s1.r;
            sn1[k] = sn;
            cs1[k] = co;
        }
    }
    if p.v2 {
        // a vehicle coming to rest would otherwise decay into subnormal velocities (slow
        // arithmetic for as long as it stays there)
        for k in 0..W {
            u1[k] = fastmath::flush_tiny(u1[k]);
            v1[k] = fastmath::flush_tiny(v1[k]);
            r1[k] = fastmath::flush_tiny(r1[k]);
        }
    }
    // pass 2a: envelope and time
    let mut div = [false; W];
    let mut steps1 = [0u32; W];
    let mut t = [0.0; W];
    let mut tobs = [0.0; W];
    for k in 0..W {
        let s1 = State { x: x1[k], y: y1[k], psi: psi1[k], u: u1[k], v: v1[k], r: r1[k] };
        let d = !envelope.contains(&s1);
        let st1 = steps[k].saturating_add(1);
        div[k] = d;
        steps1[k] = st1;
        t[k] = f64::from(st1) * dt;
        // a diverged step is rolled back: its observation is the previous state's
        tobs[k] = f64::from(st1.wrapping_sub(u32::from(d))) * dt;
    }
    // pass 2b: the reference at the observation time
    let mut rf = [[0.0; W]; 8];
    {
        let [px, py, vx, vy, ax, ay, jx, jy] = &mut rf;
        let mut put = |k: usize, q: RefPoint| {
            px[k] = q.p[0];
            py[k] = q.p[1];
            vx[k] = q.v[0];
            vy[k] = q.v[1];
            ax[k] = q.a[0];
            ay[k] = q.a[1];
            jx[k] = q.j[0];
            jy[k] = q.j[1];
        };
        match p.fast {
            FastTraj::Circle(ci) => {
                for (k, &tk) in tobs.iter().enumerate() {
                    put(k, ci.eval_with(tk, |a| M::sin_cos(a, &mut bad)));
                }
            }
            FastTraj::Lemniscate(le) => {
                for (k, &tk) in tobs.iter().enumerate() {
                    put(k, le.eval_with(tk, |a| M::sin_cos(a, &mut bad)));
                }
            }
            FastTraj::Line(li) => {
                for (k, &tk) in tobs.iter().enumerate() {
                    put(k, li.eval_with(tk, |a| M::sin_cos(a, &mut bad)));
                }
            }
            FastTraj::PerEnv => {
                for (k, traj) in l.traj[o..o + m].iter().enumerate() {
                    put(k, traj.eval(tobs[k]));
                }
            }
        }
    }
    // pass 2c: errors, reward, flags, observation
    let mut reward = [0.0; W];
    let mut x_e = [0.0; W];
    let mut y_e = [0.0; W];
    let mut pe = [0.0; W];
    let mut term = [false; W];
    let mut trunc = [false; W];
    let mut lost = [false; W];
    let mut obs = [[0f32; W]; OBS_DIM];
    let [px, py, rvx, rvy, rax, ray, rjx, rjy] = rf;
    // task version 2 with observation noise: the observation is that of the measured state,
    // built here in the vectorised passes from the normals the pre-pass drew
    let nz = DR && p.noise && p.v2;
    let mut ms = [[0.0; W]; 7];
    if nz {
        if let Some(rz) = &p.rz {
            let ns = &rz.config().obs_noise;
            let [mx, my, mu, mv, mr, msn, mcs] = &mut ms;
            for k in 0..W {
                let pick = |old: f64, new: f64| blend(div[k], old, new);
                let s = State {
                    x: pick(x[k], x1[k]),
                    y: pick(y[k], y1[k]),
                    psi: pick(psi[k], psi1[k]),
                    u: pick(u[k], u1[k]),
                    v: pick(v[k], v1[k]),
                    r: pick(rr[k], r1[k]),
                };
                let sm = ns.measure_with(&s, &dr.noise[k]);
                let (sn, cs) = M::sin_cos(sm.psi, &mut bad);
                (mx[k], my[k], mu[k], mv[k], mr[k], msn[k], mcs[k]) = (sm.x, sm.y, sm.u, sm.v, sm.r, sn, cs);
            }
        }
    }
    for k in 0..W {
        let d = div[k];
        // a diverged step keeps the previous state
        let pick = |old: f64, new: f64| blend(d, old, new);
        let s = State {
            x: pick(x[k], x1[k]),
            y: pick(y[k], y1[k]),
            psi: 0.0,
            u: pick(u[k], u1[k]),
            v: pick(v[k], v1[k]),
            r: pick(rr[k], r1[k]),
        };
        let (sn, cs) = (pick(sn0[k], sn1[k]), pick(cs0[k], cs1[k]));
        let q = RefPoint { p: [px[k], py[k]], v: [rvx[k], rvy[k]], a: [rax[k], ray[k]], j: [rjx[k], rjy[k]] };
        let (xe, ye) = (s.x - q.p[0], s.y - q.p[1]);
        let e = pos_error(xe, ye);
        let lo = !d & (e > lost_m);
        let wk = medium(k);
        let w = Medium { vc_x: wk.vc_x, vc_y: wk.vc_y, ..Medium::default() };
        let gv = task::ground_velocity(&s, sn, cs, &w);
        let a = [au[k], ar[k]];
        let hv = task::heading_vector(&weights, gv, sn, cs);
        let rw = task::reward_with(&weights, e, hv, &q, a, [pau[k], par[k]], |z| M::exp(z, &mut bad));
        reward[k] = blend(d, reward_lo, rw);
        term[k] = d | lo;
        trunc[k] = steps1[k] >= max_steps;
        lost[k] = lo;
        x_e[k] = xe;
        y_e[k] = ye;
        pe[k] = e;
        let ov = if nz {
            let [mx, my, mu, mv, mr, msn, mcs] = &ms;
            let sm = State { x: mx[k], y: my[k], psi: 0.0, u: mu[k], v: mv[k], r: mr[k] };
            task::observation(&sm, msn[k], mcs[k], &q, a, &ob)
        } else {
            task::observation(&s, sn, cs, &q, a, &ob)
        };
        for (col, val) in obs.iter_mut().zip(ov) {
            col[k] = val;
        }
    }
    if bad {
        return true;
    }
    // the extended observation's components (lane-wise; off for the -v0 ids)
    let mut ext = [[0f32; W]; EXT_DIM];
    if p.ext {
        for k in 0..W {
            let (sn, cs) = (blend(div[k], sn0[k], sn1[k]), blend(div[k], cs0[k], cs1[k]));
            let q = RefPoint { p: [px[k], py[k]], v: [rvx[k], rvy[k]], a: [rax[k], ray[k]], j: [rjx[k], rjy[k]] };
            let ev = if nz {
                let [mx, my, _, _, _, msn, mcs] = &ms;
                task::observation_ext(mx[k] - q.p[0], my[k] - q.p[1], msn[k], mcs[k], &q, &p.ob_ext)
            } else {
                task::observation_ext(x_e[k], y_e[k], sn, cs, &q, &p.ob_ext)
            };
            for (col, val) in ext.iter_mut().zip(ev) {
                col[k] = val;
            }
        }
    }
    if DR && p.noise && !p.v2 {
        // the observation of the measured state (after the fast/checked decision: the noise
        // stream advances exactly once per step)
        if let Some(rz) = &p.rz {
            for k in 0..m {
                let pick = |old: f64, new: f64| blend(div[k], old, new);
                let s = State {
                    x: pick(x[k], x1[k]),
                    y: pick(y[k], y1[k]),
                    psi: pick(psi[k], psi1[k]),
                    u: pick(u[k], u1[k]),
                    v: pick(v[k], v1[k]),
                    r: pick(rr[k], r1[k]),
                };
                let sm = rz.measure(&mut l.rz[o + k], &s);
                let (sn, cs) = fastmath::sin_cos(sm.psi);
                let q = RefPoint { p: [px[k], py[k]], v: [rvx[k], rvy[k]], a: [rax[k], ray[k]], j: [rjx[k], rjy[k]] };
                let ov = task::observation(&sm, sn, cs, &q, [au[k], ar[k]], &ob);
                for (col, val) in obs.iter_mut().zip(ov) {
                    col[k] = val;
                }
                if p.ext {
                    let ev = task::observation_ext(sm.x - q.p[0], sm.y - q.p[1], sn, cs, &q, &p.ob_ext);
                    for (col, val) in ext.iter_mut().zip(ev) {
                        col[k] = val;
                    }
                }
            }
        }
    }
    // outputs: reward, flags and infos are columns
    store(l.reward, &reward, o, m);
    let [f_term, f_trunc, f_div, f_lost] = &mut l.flags;
    store(f_term, &term, o, m);
    store(f_trunc, &trunc, o, m);
    store(f_div, &div, o, m);
    store(f_lost, &lost, o, m);
    let [i_tu, i_tr, i_xe, i_ye, i_pe, i_t] = &mut l.info;
    store(i_tu, &tu, o, m);
    store(i_tr, &tr, o, m);
    store(i_xe, &x_e, o, m);
    store(i_ye, &y_e, o, m);
    store(i_pe, &pe, o, m);
    store(i_t, &t, o, m);
    let od = l.od;
    write_obs_rows(p.simd, &obs, &mut l.obs[o * od..(o + m) * od], od);
    if p.ext {
        for k in 0..m {
            let row = &mut l.obs[(o + k) * od + OBS_DIM..(o + k) * od + OBS_DIM + EXT_DIM];
            for (x, col) in row.iter_mut().zip(&ext) {
                *x = col[k];
            }
        }
    }
    if DR {
        for i in o..o + m {
            l.write_context(i);
        }
    }
    // state: a diverged step is rolled back; pending envs are committed too, the reset below
    // overwrites them
    let keep = &div;
    commit(l.x, &x1, keep, o, m);
    commit(l.y, &y1, keep, o, m);
    commit(l.psi, &psi1, keep, o, m);
    commit(l.u, &u1, keep, o, m);
    commit(l.v, &v1, keep, o, m);
    commit(l.r, &r1, keep, o, m);
    commit(l.sn, &sn1, keep, o, m);
    commit(l.cs, &cs1, keep, o, m);
    store(l.pau, &au, o, m);
    store(l.par, &ar, o, m);
    store(l.steps, &steps1, o, m);
    // autoresets
    let pending = load::<_, W>(l.pending, o, m);
    let mut any = false;
    for k in 0..W {
        any |= pending[k] | term[k] | trunc[k];
    }
    if !any {
        return false;
    }
    for k in 0..m {
        let i = o + k;
        if pending[k] {
            let r0 = l.draw_episode(p, cfg, i);
            l.write_reset(p, i, &r0);
            continue;
        }
        let (term, trunc) = (term[k], trunc[k]);
        if !(term || trunc) {
            continue;
        }
        match mode {
            Autoreset::Disabled => {}
            Autoreset::NextStep => {
                l.pending[i] = true;
                // the reset at the next step draws from the env's stream (and, for a
                // per-episode trajectory, replaces its copy): memory no step touches, so
                // request it now rather than miss on it then
                prefetch(&l.rng[i]);
                if p.ref0.is_none() {
                    prefetch(&l.traj[i]);
                }
            }
            Autoreset::SameStep => {
                if let Some(f) = l.fin.as_mut() {
                    f.obs[i * od..(i + 1) * od].copy_from_slice(&l.obs[i * od..(i + 1) * od]);
                    for (d, s) in f.flags.iter_mut().zip(l.flags.iter()) {
                        d[i] = s[i];
                    }
                    for (d, s) in f.info.iter_mut().zip(l.info.iter()) {
                        d[i] = s[i];
                    }
                }
                let rew = l.reward[i];
                let r0 = l.draw_episode(p, cfg, i);
                l.write_reset(p, i, &r0);
                l.reward[i] = rew;
                l.flags[0][i] = term;
                l.flags[1][i] = trunc;
            }
        }
    }
    false
}

/// Steps every env of `l` (compiled once per instruction set; see [`run_lanes`]).
#[inline(always)]
fn run_lanes_impl(p: &Params, cfg: &TaskConfig, mode: Autoreset, l: &mut Lanes<'_>) {
    if p.rz.is_some() {
        run_lanes_with::<true>(p, cfg, mode, l);
    } else {
        run_lanes_with::<false>(p, cfg, mode, l);
    }
}

#[inline(always)]
fn run_lanes_with<const DR: bool>(p: &Params, cfg: &TaskConfig, mode: Autoreset, l: &mut Lanes<'_>) {
    let n = l.len();
    let mut o = 0;
    let mut dr8 = DrChunk::<LANES>::nominal(p);
    let mut dr1 = DrChunk::<1>::nominal(p);
    while o < n {
        // full chunks of LANES envs, the remainder one env at a time
        if n - o >= LANES {
            if DR {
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

/// Steps env `o` of `l` alone (the scalar instance of [`step_chunk`]).
#[inline(always)]
fn step_one<const DR: bool>(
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
fn run_tail<const DR: bool>(p: &Params, cfg: &TaskConfig, mode: Autoreset, l: &mut Lanes<'_>) {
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
fn run_lanes_scalar(p: &Params, cfg: &TaskConfig, mode: Autoreset, l: &mut Lanes<'_>) {
    if p.rz.is_some() {
        run_tail::<true>(p, cfg, mode, l);
    } else {
        run_tail::<false>(p, cfg, mode, l);
    }
}

/// What the randomisation contributes to one step of a chunk, computed lane by lane before
/// the vectorised passes (it advances each env's processes exactly once per step): the
/// medium of the processes and current, the input the actuator applies, and the plant's
/// coefficients.
struct DrChunk<const W: usize> {
    medium: [Medium; W],
    tau: [[f64; 2]; W],
    coeffs: [Coeffs; W],
    /// Task version 2: the normals of the step's observation noise (drawn here, in blocks).
    noise: [[f64; 6]; W],
}

impl<const W: usize> DrChunk<W> {
    fn nominal(p: &Params) -> Self {
        DrChunk { medium: [Medium::default(); W], tau: [[0.0; 2]; W], coeffs: [p.coeffs; W], noise: [[0.0; 6]; W] }
    }

    /// Advances the processes and the actuator of envs `o..o + m` for the step that starts
    /// at their current time, with their (finite, checked) actions. Inlined into the step
    /// loop, so that it is compiled for the instruction set of [`run_lanes_simd`] (the block
    /// normals of task version 2 vectorise there).
    #[inline(always)]
    fn fill(&mut self, p: &Params, l: &mut Lanes<'_>, o: usize, m: usize) {
        let Some(rz) = &p.rz else { return };
        if p.v2 {
            let mut t = [0.0; W];
            let mut cmd = [[0.0; 2]; W];
            for k in 0..m {
                let i = o + k;
                t[k] = f64::from(l.steps[i]) * p.dt;
                let a_u = l.actions[2 * i].clamp(-1.0, 1.0);
                let a_r = l.actions[2 * i + 1].clamp(-1.0, 1.0);
                cmd[k] = [a_u * p.tau_u_max, a_r * p.tau_r_max];
                self.coeffs[k] = l.coeffs[i];
            }
            rz.step_lanes(&mut l.rz[o..o + m], &t, &cmd, &mut self.medium, &mut self.tau, &mut self.noise);
            return;
        }
        for k in 0..m {
            let i = o + k;
            let st = &mut l.rz[i];
            let t = f64::from(l.steps[i]) * p.dt;
            self.medium[k] = rz.medium(st, t);
            let a_u = l.actions[2 * i].clamp(-1.0, 1.0);
            let a_r = l.actions[2 * i + 1].clamp(-1.0, 1.0);
            self.tau[k] = rz.actuate(st, [a_u * p.tau_u_max, a_r * p.tau_r_max]);
            self.coeffs[k] = l.coeffs[i];
        }
    }
}

simd_dispatch! {
    /// [`run_lanes_impl`] compiled for `level` (see [`simd_dispatch`]).
    fn run_lanes_simd(p: &Params, cfg: &TaskConfig, mode: Autoreset, l: &mut Lanes<'_>) => run_lanes_impl
}

/// Steps every env of `l` on the calling thread with the widest supported instruction set.
fn run_lanes(p: &Params, cfg: &TaskConfig, mode: Autoreset, l: &mut Lanes<'_>) {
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
fn injected_panic(p: &Params) {
    if p.inject_panic {
        panic!("injected fault");
    }
}

/// Granularity of the split across threads (envs).
const SPLIT: usize = 64;

/// Where to cut `n` envs for `left` of `parts` threads: proportional, in multiples of
/// [`SPLIT`].
fn split_point(n: usize, left: usize, parts: usize) -> usize {
    let blocks = n.div_ceil(SPLIT);
    (blocks * left / parts) * SPLIT
}

/// Cuts `l` into `parts` contiguous ranges (block-aligned, proportional) into `slots`.
fn split_parts<'a>(l: Lanes<'a>, parts: usize, slots: &mut [PartSlot<Lanes<'a>>]) {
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
fn run_parallel(p: &Params, cfg: &TaskConfig, mode: Autoreset, l: Lanes<'_>, threads: &Threads) {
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

/// A batch of `n` tracking envs sharing one [`TaskConfig`].
#[derive(Debug, Clone)]
pub struct BatchEnv {
    cfg: TaskConfig,
    p: Params,
    autoreset: Autoreset,
    n: usize,
    st: Soa,
    actions: Vec<f64>,
    threads: Threads,
    /// Set when a step or an evaluation panicked (see [`AuvError::Poisoned`]): what was
    /// running.
    poisoned: Option<String>,
}

/// The saved dynamic state of one env (for restoring it after a rejected reset).
type EnvSave = (State, [f64; 2], u32, bool, Trajectory, Medium, EnvRng, Option<(RandomizationState, Coeffs)>);

impl BatchEnv {
    /// A batch of `n >= 1` envs, each seeded with `seed = i` and reset once so that every env
    /// holds a valid state (callers reset again with their own seeds). Threads:
    /// [`ThreadSetting::Auto`].
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] if `cfg` is invalid or `n` is 0 or above 2^24.
    pub fn new(cfg: TaskConfig, n: usize, autoreset: Autoreset) -> Result<Self> {
        Self::with_threads(cfg, n, autoreset, ThreadSetting::Auto)
    }

    /// [`BatchEnv::new`] with a thread setting.
    ///
    /// # Errors
    /// As [`BatchEnv::new`], and [`AuvError::InvalidConfig`] (field `num_threads`) for an
    /// invalid thread count.
    pub fn with_threads(cfg: TaskConfig, n: usize, autoreset: Autoreset, threads: ThreadSetting) -> Result<Self> {
        cfg.validate()?;
        if n == 0 || n > (1 << 24) {
            return Err(AuvError::invalid("num_envs", n, "must be in [1, 16777216]"));
        }
        let p = Params::new(&cfg)?;
        // the state, the actions and the Python side's output arrays (observations): all of
        // it must fit before anything is allocated
        let per_env = Soa::bytes_per_env(p.rz.is_some(), p.od) + (FLAG_DIM + INFO_DIM + 1) * 8;
        alloc::check_budget(&format!("a batch of num_envs = {n} envs"), alloc::bytes_of(n as u128, per_env))?;
        let traj0 = match &cfg.trajectory {
            TrajectorySpec::Fixed { trajectory } => trajectory.clone(),
            spec => spec.sample(&mut EnvRng::new(0)),
        };
        let st = Soa::try_new(n, traj0, &p)?;
        let actions = alloc::try_vec(&format!("the actions of num_envs = {n} envs"), 2 * n, 0.0)?;
        let threads = Threads::new(threads, n)?;
        let mut env = BatchEnv { st, p, autoreset, n, actions, threads, cfg, poisoned: None };
        let BatchEnv { cfg, p, st, actions, .. } = &mut env;
        let mut lanes = Lanes::new(st, p.od, actions, ColumnOut::empty(), None);
        for i in 0..n {
            let _ = lanes.draw_episode(p, cfg, i);
        }
        Ok(env)
    }

    /// Number of envs.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Always false: a batch holds at least one env.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The task configuration.
    pub fn config(&self) -> &TaskConfig {
        &self.cfg
    }

    /// Observation bounds (symmetric: the space is `[-b, b]`), index by index.
    pub fn obs_bounds(&self) -> &[f64] {
        &self.p.ob_row
    }

    /// Steps before truncation.
    pub fn max_steps(&self) -> u32 {
        self.p.max_steps
    }

    /// The autoreset mode.
    pub fn autoreset(&self) -> Autoreset {
        self.autoreset
    }

    /// Number of threads a step runs on.
    pub fn num_threads(&self) -> usize {
        self.threads.count()
    }

    /// The thread setting.
    pub fn thread_setting(&self) -> ThreadSetting {
        self.threads.setting()
    }

    /// Changes the thread setting (starts or stops the worker threads).
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] (field `num_threads`) for an invalid count; nothing changes then.
    pub fn set_threads(&mut self, setting: ThreadSetting) -> Result<()> {
        let threads = Threads::new(setting, self.n)?;
        self.threads = threads;
        Ok(())
    }

    /// The instruction set of the vectorised passes.
    pub fn simd_level(&self) -> SimdLevel {
        self.p.simd
    }

    /// Forces an instruction set (benchmarks and the tests that check that results do not
    /// depend on it).
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] (field `simd_level`) if this CPU does not support it.
    pub fn set_simd_level(&mut self, level: SimdLevel) -> Result<()> {
        if !level.supported() {
            return Err(AuvError::invalid("simd_level", format!("{level:?}"), "not supported by this CPU"));
        }
        self.p.simd = level;
        Ok(())
    }

    /// The normalised action buffer (`n × 2`, row-major: `a_u, a_r` per env) read by the next
    /// [`BatchEnv::step`]. Callers copy their actions here.
    pub fn actions_mut(&mut self) -> &mut [f64] {
        &mut self.actions
    }

    /// The state of env `i`.
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] if `i >= n`.
    pub fn state(&self, i: usize) -> Result<State> {
        self.check_index(i)?;
        let st = &self.st;
        Ok(State { x: st.x[i], y: st.y[i], psi: st.psi[i], u: st.u[i], v: st.v[i], r: st.r[i] })
    }

    /// The reference trajectory of env `i`'s current episode.
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] if `i >= n`.
    pub fn trajectory(&self, i: usize) -> Result<&Trajectory> {
        self.check_index(i)?;
        Ok(&self.st.traj[i])
    }

    /// The disturbance medium of env `i`'s current episode.
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] if `i >= n`.
    pub fn medium(&self, i: usize) -> Result<Medium> {
        self.check_index(i)?;
        Ok(self.medium_unchecked(i))
    }

    fn medium_unchecked(&self, i: usize) -> Medium {
        let st = &self.st;
        Medium { d_u: st.d_u[i], d_v: st.d_v[i], d_r: st.d_r[i], vc_x: st.vc_x[i], vc_y: st.vc_y[i] }
    }

    /// The context of env `i`'s current episode ([`crate::disturbances::CONTEXT_NAMES`]); `None`
    /// when randomisation and the context are off.
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] if `i >= n`.
    pub fn context(&self, i: usize) -> Result<Option<[f64; CONTEXT_DIM]>> {
        self.check_index(i)?;
        Ok(self.st.ctx.get(i).copied())
    }

    /// The contexts of every env into `out` (`n × CONTEXT_DIM`, row by row). Returns false
    /// (and writes nothing) when randomisation and the context are off.
    ///
    /// # Errors
    /// [`AuvError::ShapeMismatch`] for a wrongly sized `out`.
    pub fn contexts_into(&self, out: &mut [f64]) -> Result<bool> {
        self.check_lens(&[("context", out.len(), self.n * CONTEXT_DIM)])?;
        if self.st.ctx.is_empty() {
            return Ok(false);
        }
        for (row, c) in out.chunks_exact_mut(CONTEXT_DIM).zip(&self.st.ctx) {
            row.copy_from_slice(c);
        }
        Ok(true)
    }

    /// The randomisation state of env `i` (`None` when randomisation is off).
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] if `i >= n`.
    pub fn randomization_state(&self, i: usize) -> Result<Option<&RandomizationState>> {
        self.check_index(i)?;
        Ok(self.st.rz.get(i))
    }

    /// Length of an observation row ([`TaskConfig::obs_dim`]).
    pub fn obs_dim(&self) -> usize {
        self.p.od
    }

    /// Steps taken in env `i`'s current episode.
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] if `i >= n`.
    pub fn elapsed_steps(&self, i: usize) -> Result<u32> {
        self.check_index(i)?;
        Ok(self.st.steps[i])
    }

    /// Whether env `i` ended its episode and will be reset by the next step
    /// ([`Autoreset::NextStep`]).
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] if `i >= n`.
    pub fn pending_reset(&self, i: usize) -> Result<bool> {
        self.check_index(i)?;
        Ok(self.st.pending[i])
    }

    /// The whole random stream of env `i` (for pickling); see [`BatchEnv::restore`].
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] if `i >= n`.
    pub fn rng(&self, i: usize) -> Result<&EnvRng> {
        self.check_index(i)?;
        Ok(&self.st.rng[i])
    }

    /// [`AuvError::Poisoned`] once a step or an evaluation panicked.
    fn check_usable(&self) -> Result<()> {
        match &self.poisoned {
            Some(what) => Err(AuvError::Poisoned(what.clone())),
            None => Ok(()),
        }
    }

    /// Whether a panic left the batch unusable (see [`AuvError::Poisoned`]).
    pub fn is_poisoned(&self) -> bool {
        self.poisoned.is_some()
    }

    /// Tests only: makes every part of the next steps panic (see `Params::inject_panic`).
    #[cfg(test)]
    fn inject_panic(&mut self, on: bool) {
        self.p.inject_panic = on;
    }

    /// Tests only: see `Params::stall_workers`.
    #[cfg(test)]
    fn stall_workers(&mut self, on: bool) {
        self.p.stall_workers = on;
    }

    fn check_index(&self, i: usize) -> Result<()> {
        if i < self.n {
            Ok(())
        } else {
            Err(AuvError::invalid("env_index", i, format!("must be < num_envs = {}", self.n)))
        }
    }

    // inlined: a step checks a dozen lengths, which should cost a dozen compares (the single
    // env pays them on every call), not a loop and an error constructor each
    #[inline]
    fn check_lens(&self, parts: &[(&str, usize, usize)]) -> Result<()> {
        for &(what, got, want) in parts {
            if got != want {
                return Err(shape_mismatch(what, got, want));
            }
        }
        Ok(())
    }

    /// Checks the lengths of the outputs: `n × obs_dim` observations, `n` rewards, `n` per flag
    /// and info.
    #[inline]
    fn check_out(&self, out: &ColumnOut<'_>) -> Result<()> {
        let n = self.n;
        self.check_lens(&[("obs", out.obs.len(), n * self.p.od), ("reward", out.reward.len(), n)])?;
        for (name, c) in FLAG_NAMES.iter().zip(&out.flags) {
            self.check_lens(&[(name, c.len(), n)])?;
        }
        for (name, c) in INFO_NAMES.iter().zip(&out.info) {
            self.check_lens(&[(name, c.len(), n)])?;
        }
        Ok(())
    }

    /// Resets env `i` into column `i` of `out`: reseeds its stream if `seed` is given
    /// (otherwise continues it), draws the episode, optionally pins the initial state, and
    /// writes the reset outputs (reward 0, flags false, `tau = 0`).
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] for a bad index or an invalid pinned state (nothing changes
    /// then); [`AuvError::ShapeMismatch`] for wrongly sized buffers.
    pub fn reset_env(
        &mut self,
        i: usize,
        seed: Option<u64>,
        pinned: Option<State>,
        out: &mut SoaOut<'_>,
    ) -> Result<()> {
        self.check_usable()?;
        self.check_index(i)?;
        let out = out.columns(self.n);
        self.check_out(&out)?;
        let saved = if pinned.is_some() { Some(self.save_env(i)) } else { None };
        if let Some(s) = seed {
            self.st.rng[i] = EnvRng::new(s);
        }
        let r0 = {
            let BatchEnv { cfg, p, st, actions, .. } = self;
            Lanes::new(st, p.od, actions, ColumnOut::empty(), None).draw_episode(p, cfg, i)
        };
        if let Some(pin) = pinned {
            if let Err(e) = self.cfg.validate_pinned(&pin, &self.st.traj[i]) {
                if let Some(saved) = saved {
                    self.restore_env(i, saved);
                }
                return Err(e);
            }
            self.set_state_unchecked(i, pin);
        }
        let BatchEnv { p, st, actions, .. } = self;
        Lanes::new(st, p.od, actions, out, None).write_reset(p, i, &r0);
        Ok(())
    }

    fn save_env(&self, i: usize) -> EnvSave {
        let st = &self.st;
        (
            State { x: st.x[i], y: st.y[i], psi: st.psi[i], u: st.u[i], v: st.v[i], r: st.r[i] },
            [st.prev_a_u[i], st.prev_a_r[i]],
            st.steps[i],
            st.pending[i],
            st.traj[i].clone(),
            self.medium_unchecked(i),
            st.rng[i].clone(),
            st.rz.get(i).map(|z| (z.clone(), st.coeffs[i])),
        )
    }

    fn restore_env(&mut self, i: usize, saved: EnvSave) {
        let (s, pa, steps, pending, traj, m, rng, rz) = saved;
        self.set_state_unchecked(i, s);
        let st = &mut self.st;
        st.prev_a_u[i] = pa[0];
        st.prev_a_r[i] = pa[1];
        st.steps[i] = steps;
        st.pending[i] = pending;
        st.traj[i] = traj;
        st.d_u[i] = m.d_u;
        st.d_v[i] = m.d_v;
        st.d_r[i] = m.d_r;
        st.vc_x[i] = m.vc_x;
        st.vc_y[i] = m.vc_y;
        st.rng[i] = rng;
        if let (Some((z, c)), Some(r)) = (rz, &self.p.rz) {
            st.ctx[i] = episode_context(r, &z, [m.d_u, m.d_v, m.d_r]);
            st.rz[i] = z;
            st.coeffs[i] = c;
        }
    }

    fn set_state_unchecked(&mut self, i: usize, s: State) {
        let st = &mut self.st;
        st.x[i] = s.x;
        st.y[i] = s.y;
        st.psi[i] = s.psi;
        st.u[i] = s.u;
        st.v[i] = s.v;
        st.r[i] = s.r;
        let (sn, cs) = fastmath::sin_cos(s.psi);
        st.sin_psi[i] = sn;
        st.cos_psi[i] = cs;
    }

    /// Resets every env into `out` (`seeds[i]` reseeds env `i`; `None` continues each stream).
    ///
    /// # Errors
    /// [`AuvError::ShapeMismatch`] for wrongly sized buffers or seeds.
    pub fn reset_all(&mut self, seeds: Option<&[u64]>, out: &mut SoaOut<'_>) -> Result<()> {
        if let Some(s) = seeds {
            self.check_lens(&[("seeds", s.len(), self.n)])?;
        }
        self.reset_every(out, |i| seeds.map(|s| s[i]))
    }

    /// Resets every env into `out`, each with its own optional seed (`seeds[i] = None`
    /// continues env `i`'s stream).
    ///
    /// # Errors
    /// [`AuvError::ShapeMismatch`] for wrongly sized buffers or seeds.
    pub fn reset_each(&mut self, seeds: &[Option<u64>], out: &mut SoaOut<'_>) -> Result<()> {
        self.check_lens(&[("seeds", seeds.len(), self.n)])?;
        self.reset_every(out, |i| seeds[i])
    }

    /// Resets every env `i` into `out`, reseeding it with `seed(i)` if that is given.
    fn reset_every(&mut self, out: &mut SoaOut<'_>, seed: impl Fn(usize) -> Option<u64>) -> Result<()> {
        self.check_usable()?;
        let out = out.columns(self.n);
        self.check_out(&out)?;
        let BatchEnv { cfg, p, st, actions, .. } = self;
        let mut l = Lanes::new(st, p.od, actions, out, None);
        for i in 0..l.len() {
            if let Some(s) = seed(i) {
                l.rng[i] = EnvRng::new(s);
            }
            let r0 = l.draw_episode(p, cfg, i);
            l.write_reset(p, i, &r0);
        }
        Ok(())
    }

    fn check_actions(&self) -> Result<()> {
        // a branch-free scan (it vectorises), then the search for the culprit if there is one
        if !self.actions.iter().fold(false, |bad, a| bad | !a.is_finite()) {
            return Ok(());
        }
        match self.actions.iter().enumerate().find(|(_, a)| !a.is_finite()) {
            Some((k, a)) => {
                Err(AuvError::NonFinite { quantity: format!("action[{}]", k % 2), env_index: k / 2, value: *a })
            }
            None => Ok(()),
        }
    }

    /// Steps every env with the actions in [`BatchEnv::actions_mut`] and writes `out`
    /// (flags and infos column by column). Actions are clipped to `[-1, 1]`. With
    /// [`Autoreset::SameStep`], `fin` receives the terminal data of the envs that ended (it is
    /// required in that mode and ignored otherwise).
    ///
    /// # Errors
    /// [`AuvError::NonFinite`] if an action is NaN or infinite (nothing is stepped then);
    /// [`AuvError::ShapeMismatch`] for wrongly sized buffers.
    pub fn step(&mut self, out: &mut SoaOut<'_>, fin: Option<&mut SoaFinalOut<'_>>) -> Result<()> {
        let n = self.n;
        self.step_columns(out.columns(n), fin)
    }

    /// [`BatchEnv::step`] into separate column slices.
    ///
    /// # Errors
    /// As [`BatchEnv::step`].
    pub fn step_columns(&mut self, out: ColumnOut<'_>, fin: Option<&mut SoaFinalOut<'_>>) -> Result<()> {
        self.check_usable()?;
        self.check_out(&out)?;
        let n = self.n;
        let fin = match (self.autoreset, fin) {
            (Autoreset::SameStep, Some(f)) => {
                self.check_lens(&[
                    ("final_obs", f.obs.len(), n * self.p.od),
                    ("final_flags", f.flags.len(), n * FLAG_DIM),
                    ("final_info", f.info.len(), n * INFO_DIM),
                ])?;
                Some(f)
            }
            (Autoreset::SameStep, None) => {
                return Err(AuvError::ShapeMismatch {
                    what: "final buffers".into(),
                    expected: "present (autoreset = same_step)".into(),
                    got: "none".into(),
                })
            }
            _ => None,
        };
        self.check_actions()?;
        let mode = self.autoreset;
        // a panic (a bug) may have stepped some envs and not others: the batch is unusable
        // from here on, which the next call reports instead of stepping a torn state
        if std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| self.run(mode, out, fin))).is_err() {
            self.poisoned = Some("a step".into());
            return Err(AuvError::Poisoned("a step".into()));
        }
        Ok(())
    }

    /// Runs one step of every env on the configured threads (inputs already validated).
    fn run(&mut self, mode: Autoreset, out: ColumnOut<'_>, fin: Option<&mut SoaFinalOut<'_>>) {
        let n = self.n;
        let BatchEnv { cfg, p, st, actions, threads, .. } = self;
        let fin = fin.map(|f| FinLanes::new(f, n, p.od));
        let mut lanes = Lanes::new(st, p.od, actions, out, fin);
        if threads.count() > 1 && n > SPLIT {
            run_parallel(p, cfg, mode, lanes, threads);
        } else {
            run_lanes(p, cfg, mode, &mut lanes);
        }
    }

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
        let BatchEnv { cfg, p, st, actions, threads, .. } = self;
        let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            let fin = FinLanes::new(&mut fin, n, od);
            let lanes = Lanes::new(st, od, actions, out.columns(n), Some(fin));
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

/// The interrupt check of a long computation: called on the calling thread about every
/// [`POLL_INTERVAL`]; returning true stops it with [`AuvError::Interrupted`].
pub type InterruptCheck<'a> = &'a (dyn Fn() -> bool + Sync);

/// How often a long computation calls its [`InterruptCheck`] (at most; the clock is read
/// every [`POLL_WORK`] env-steps).
pub const POLL_INTERVAL: std::time::Duration = std::time::Duration::from_millis(20);

/// Env-steps between two readings of the clock by an interruptible computation (about 0.2 ms
/// of stepping).
pub const POLL_WORK: usize = 4096;

/// Per-episode accumulators of one env during [`BatchEnv::evaluate`].
#[derive(Debug, Clone, Copy, Default)]
struct Acc {
    ret: f64,
    len: u32,
    sum_e2: f64,
    max_e: f64,
    iae: f64,
    itae: f64,
    tu2: f64,
    tr2: f64,
    dtu: f64,
    dtr: f64,
    prev_tu: f64,
    prev_tr: f64,
    sat_u: u32,
    sat_r: u32,
    sat_any: u32,
    guard: u32,
}

struct EvalState {
    mem: Vec<ControllerMemory>,
    done: Vec<u32>,
    acc: Vec<Acc>,
}

struct EvalCtx<'a> {
    p: &'a Params,
    cfg: &'a TaskConfig,
    policy: &'a BaselinePolicy,
    episodes: usize,
    t_max: usize,
    trace_on: bool,
    /// Set to stop every part (an interrupt).
    stop: &'a AtomicBool,
    interrupt: Option<InterruptCheck<'a>>,
}

struct EvalLanes<'a> {
    mem: &'a mut [ControllerMemory],
    done: &'a mut [u32],
    acc: &'a mut [Acc],
    stats: [&'a mut [f64]; EVAL_DIM],
    trace: &'a mut [f64],
}

impl<'a> EvalLanes<'a> {
    fn split_at(self, mid: usize, e: usize, per_env_trace: usize) -> (Self, Self) {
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
fn eval_parallel(ctx: &EvalCtx<'_>, l: Lanes<'_>, el: EvalLanes<'_>, threads: &Threads) -> u64 {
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
struct PartDone<'a>(&'a AtomicUsize);

impl Drop for PartDone<'_> {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::Release);
    }
}

/// The calling thread's wait for the other parts of [`eval_parallel`]: calls the interrupt
/// check every [`POLL_INTERVAL`] and sets `stop` when it returns true (the workers stop at
/// their next step). Without a check, returns at once (the pool's own wait follows).
fn poll_until_done(ctx: &EvalCtx<'_>, running: &AtomicUsize) {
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
const WAIT_SLICE: std::time::Duration = std::time::Duration::from_millis(5);

/// The evaluation loop of one range of envs (see [`BatchEnv::evaluate`]).
/// `polls`: this part calls the interrupt check (the calling thread's part); every part stops
/// when one did.
fn eval_lanes(ctx: &EvalCtx<'_>, mut l: Lanes<'_>, el: EvalLanes<'_>, polls: bool) -> u64 {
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
struct ObsRows<'a> {
    buf: &'a [f32],
    od: usize,
}

/// Observation row `i` of the evaluation's observation buffer, the policy's input (the one
/// place the controller side reads the row layout).
#[inline(always)]
fn eval_obs_row<'a>(obs: ObsRows<'a>, i: usize) -> &'a [f32; OBS_DIM] {
    match <&[f32; OBS_DIM]>::try_from(&obs.buf[i * obs.od..i * obs.od + OBS_DIM]) {
        Ok(r) => r,
        Err(_) => unreachable!(),
    }
}

/// Books a decision of env `i`: its action into `actions`, its saturation flags and guard into
/// the counters `a`.
#[inline(always)]
fn record_decision(action: [f64; 2], sat: [bool; 2], guard: bool, actions: &mut [f64], i: usize, a: &mut Acc) {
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
fn eval_policy_impl(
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

/// Largest position magnitude [m] a restored snapshot may hold (far beyond any task: the
/// episode would end by `lost_track` anyway; the bound keeps squared errors finite).
pub const SNAPSHOT_POSITION_MAX_M: f64 = 1e9;

/// Largest heading magnitude \[rad\] a restored snapshot may hold (the heading is not wrapped;
/// this is far beyond what `r_max * horizon_s` allows).
pub const SNAPSHOT_HEADING_MAX_RAD: f64 = 1e12;

/// The complete dynamic state of a batch (for pickling and copying): everything but the
/// configuration. Restoring it reproduces the next steps bit for bit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    x: Vec<f64>,
    y: Vec<f64>,
    psi: Vec<f64>,
    u: Vec<f64>,
    v: Vec<f64>,
    r: Vec<f64>,
    prev_a_u: Vec<f64>,
    prev_a_r: Vec<f64>,
    steps: Vec<u32>,
    pending_reset: Vec<bool>,
    traj: Vec<Trajectory>,
    medium: Vec<Medium>,
    rng: Vec<EnvRng>,
    /// Per-env randomisation states (empty when randomisation is off).
    #[serde(default)]
    rz: Vec<RandomizationState>,
}

impl BatchEnv {
    /// The dynamic state, see [`Snapshot`].
    pub fn snapshot(&self) -> Snapshot {
        let st = &self.st;
        Snapshot {
            x: st.x.clone(),
            y: st.y.clone(),
            psi: st.psi.clone(),
            u: st.u.clone(),
            v: st.v.clone(),
            r: st.r.clone(),
            prev_a_u: st.prev_a_u.clone(),
            prev_a_r: st.prev_a_r.clone(),
            steps: st.steps.clone(),
            pending_reset: st.pending.clone(),
            traj: st.traj.clone(),
            medium: (0..self.n).map(|i| self.medium_unchecked(i)).collect(),
            rng: st.rng.clone(),
            rz: st.rz.clone(),
        }
    }

    /// Checks what [`BatchEnv::restore`] would load: a snapshot may come from a file, so every
    /// value is checked against what a step can produce (the state inside the envelope with
    /// positions within [`SNAPSHOT_POSITION_MAX_M`], previous actions in `[-1, 1]`, step
    /// counters at most `max_steps`, the trajectory valid and, for a fixed one, the
    /// configured one, the medium's accelerations within `10 D_MAX` and currents within
    /// `10 CURRENT_SPEED_MAX_M_S`, the randomisation states valid). Fields are named
    /// `snapshot.<field>[<env>]`.
    fn validate_snapshot(&self, s: &Snapshot) -> Result<()> {
        let field = |name: &str, i: usize| format!("snapshot.{name}[{i}]");
        let env = &self.cfg.envelope;
        let checks: [(&str, &[f64], f64); 8] = [
            ("x", &s.x, SNAPSHOT_POSITION_MAX_M),
            ("y", &s.y, SNAPSHOT_POSITION_MAX_M),
            ("psi", &s.psi, SNAPSHOT_HEADING_MAX_RAD),
            ("u", &s.u, env.u_max_m_s),
            ("v", &s.v, env.v_max_m_s),
            ("r", &s.r, env.r_max_rad_s),
            ("prev_a_u", &s.prev_a_u, 1.0),
            ("prev_a_r", &s.prev_a_r, 1.0),
        ];
        for (name, vals, bound) in checks {
            if let Some((i, x)) = vals.iter().enumerate().find(|(_, x)| !(x.is_finite() && x.abs() <= bound)) {
                return Err(AuvError::invalid(field(name, i), x, format!("must be finite with magnitude <= {bound}")));
            }
        }
        let max_steps = self.p.max_steps;
        if let Some((i, k)) = s.steps.iter().enumerate().find(|(_, &k)| k > max_steps) {
            return Err(AuvError::invalid(field("steps", i), k, format!("must be at most max_steps = {max_steps}")));
        }
        for (i, t) in s.traj.iter().enumerate() {
            if let Err(e) = t.validate() {
                return Err(AuvError::invalid(field("traj", i), "(a trajectory)", e.to_string()));
            }
            if let TrajectorySpec::Fixed { trajectory } = &self.cfg.trajectory {
                if t != trajectory {
                    return Err(AuvError::invalid(
                        field("traj", i),
                        "(a trajectory)",
                        "must be the configured fixed trajectory",
                    ));
                }
            }
        }
        let d_max = 10.0 * crate::disturbances::D_MAX;
        let v_max = 10.0 * crate::disturbances::CURRENT_SPEED_MAX_M_S;
        for (i, m) in s.medium.iter().enumerate() {
            let vals = [("d_u", m.d_u, d_max), ("d_v", m.d_v, d_max), ("d_r", m.d_r, d_max)];
            for (name, x, bound) in vals.into_iter().chain([("vc_x", m.vc_x, v_max), ("vc_y", m.vc_y, v_max)]) {
                if !(x.is_finite() && x.abs() <= bound) {
                    return Err(AuvError::invalid(
                        format!("snapshot.medium[{i}].{name}"),
                        x,
                        format!("must be finite with magnitude <= {bound}"),
                    ));
                }
            }
        }
        if let Some(rz) = &self.p.rz {
            for (i, z) in s.rz.iter().enumerate() {
                z.validate_at(&format!("snapshot.rz[{i}]"), rz, &self.cfg.limits)?;
            }
        }
        Ok(())
    }

    /// Restores a [`Snapshot`] taken from a batch of the same size. Every value is checked
    /// first (see `validate_snapshot`); nothing changes when one is invalid. A valid snapshot
    /// replaces the whole dynamic state, so it also makes a batch poisoned by a panic usable
    /// again.
    ///
    /// # Errors
    /// [`AuvError::ShapeMismatch`] if the snapshot holds a different number of envs;
    /// [`AuvError::InvalidConfig`] naming the first invalid value (`snapshot.<field>[<env>]`).
    pub fn restore(&mut self, s: Snapshot) -> Result<()> {
        let n = self.n;
        let lens = [
            s.x.len(),
            s.y.len(),
            s.psi.len(),
            s.u.len(),
            s.v.len(),
            s.r.len(),
            s.prev_a_u.len(),
            s.prev_a_r.len(),
            s.steps.len(),
            s.pending_reset.len(),
            s.traj.len(),
            s.medium.len(),
            s.rng.len(),
        ];
        if let Some(bad) = lens.iter().find(|&&l| l != n) {
            return Err(AuvError::ShapeMismatch {
                what: "snapshot".into(),
                expected: n.to_string(),
                got: bad.to_string(),
            });
        }
        if s.rz.len() != self.st.rz.len() {
            return Err(AuvError::ShapeMismatch {
                what: "snapshot randomisation states".into(),
                expected: self.st.rz.len().to_string(),
                got: s.rz.len().to_string(),
            });
        }
        self.validate_snapshot(&s)?;
        self.poisoned = None;
        let st = &mut self.st;
        st.x = s.x;
        st.y = s.y;
        st.psi = s.psi;
        st.u = s.u;
        st.v = s.v;
        st.r = s.r;
        st.prev_a_u = s.prev_a_u;
        st.prev_a_r = s.prev_a_r;
        st.steps = s.steps;
        st.pending = s.pending_reset;
        st.traj = s.traj;
        st.rng = s.rng;
        for (i, m) in s.medium.iter().enumerate() {
            st.d_u[i] = m.d_u;
            st.d_v[i] = m.d_v;
            st.d_r[i] = m.d_r;
            st.vc_x[i] = m.vc_x;
            st.vc_y[i] = m.vc_y;
        }
        if let Some(rz) = &self.p.rz {
            for (i, z) in s.rz.iter().enumerate() {
                st.coeffs[i] = z.plant_params(rz.nominal()).coeffs();
                st.ctx[i] = episode_context(rz, z, [st.d_u[i], st.d_v[i], st.d_r[i]]);
            }
        }
        st.rz = s.rz;
        for i in 0..n {
            let (sn, cs) = fastmath::sin_cos(st.psi[i]);
            st.sin_psi[i] = sn;
            st.cos_psi[i] = cs;
        }
        Ok(())
    }

    /// Overwrites the state of env `i` without any check (tests and reproduction tooling).
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] if `i >= n`.
    pub fn set_state(&mut self, i: usize, s: State) -> Result<()> {
        self.check_index(i)?;
        self.set_state_unchecked(i, s);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::ControllerParams;
    use crate::disturbances::RandomizationConfig;
    use crate::dynamics::ModelParams;
    use std::sync::atomic::AtomicUsize;

    /// Column-layout buffers for `n` envs.
    struct Bufs {
        obs: Vec<f32>,
        reward: Vec<f64>,
        flags: Vec<bool>,
        info: Vec<f64>,
    }

    impl Bufs {
        fn new(n: usize) -> Self {
            Self::with_obs_dim(n, OBS_DIM)
        }
        fn with_obs_dim(n: usize, od: usize) -> Self {
            Bufs {
                obs: vec![0.0; n * od],
                reward: vec![0.0; n],
                flags: vec![false; n * FLAG_DIM],
                info: vec![0.0; n * INFO_DIM],
            }
        }
        fn soa(&mut self) -> SoaOut<'_> {
            SoaOut { obs: &mut self.obs, reward: &mut self.reward, flags: &mut self.flags, info: &mut self.info }
        }
    }

    fn random_cfg() -> TaskConfig {
        TaskConfig {
            trajectory: TrajectorySpec::Random { family: crate::trajectories::RandomSmoothSpec::DEFAULT },
            disturbance: crate::disturbances::DisturbanceSpec::UniformConstant {
                d_u: [-0.5, 0.5],
                d_v: [-0.1, 0.1],
                d_r: [-0.3, 0.3],
            },
            horizon_s: 2.0,
            ..TaskConfig::default()
        }
    }

    /// Runs `steps` steps of random actions (seeded by `seed`) and returns every output, bit
    /// for bit.
    fn rollout(env: &mut BatchEnv, seeds: &[u64], steps: usize) -> Vec<u64> {
        let n = env.len();
        let mut b = Bufs::with_obs_dim(n, env.obs_dim());
        let mut fo = vec![0f32; n * env.obs_dim()];
        let mut ff = vec![false; n * FLAG_DIM];
        let mut fi = vec![0.0; n * INFO_DIM];
        env.reset_all(Some(seeds), &mut b.soa()).unwrap();
        let mut rng = EnvRng::new(99);
        let mut trace = Vec::new();
        for _ in 0..steps {
            for i in 0..n {
                let a = [rng.uniform(-1.3, 1.3), rng.uniform(-1.3, 1.3)];
                env.actions_mut()[2 * i..2 * i + 2].copy_from_slice(&a);
            }
            let mut fin = SoaFinalOut { obs: &mut fo, flags: &mut ff, info: &mut fi };
            let same = env.autoreset() == Autoreset::SameStep;
            env.step(&mut b.soa(), if same { Some(&mut fin) } else { None }).unwrap();
            trace.extend(b.obs.iter().map(|x| u64::from(x.to_bits())));
            trace.extend(b.reward.iter().map(|x| x.to_bits()));
            trace.extend(b.flags.iter().map(|&x| u64::from(x)));
            trace.extend(b.info.iter().map(|x| x.to_bits()));
        }
        trace
    }

    /// Every randomisation at once: processes, time-varying current, noise, actuator lag and
    /// delay, parameter scaling, the context in the observation.
    fn dr_cfg() -> TaskConfig {
        let rz = RandomizationConfig::from_json(
            r#"{
              "context": "observation",
              "accel": {"kind": "gauss_markov", "sigma_u": 0.2, "sigma_v": 0.05, "sigma_r": 0.1, "tau_s": 5.0},
              "current": {"kind": "random", "speed_m_s": [0.0, 0.3], "direction_rad": [-3.14159, 3.14159],
                          "speed_sigma_m_s": 0.02, "speed_tau_s": 60.0},
              "obs_noise": {"pos_std_m": 0.05, "heading_std_rad": 0.01, "vel_std_m_s": 0.01, "yaw_rate_std_rad_s": 0.01},
              "actuator": {"lag_tau_s": 0.2, "delay_steps": 1},
              "params": {"m_kg": {"kind": "uniform", "lo": 0.9, "hi": 1.1},
                         "xu_kg_s": {"kind": "normal", "std": 0.1, "clip": 0.3}}
            }"#,
        )
        .unwrap();
        TaskConfig { randomization: rz, ..random_cfg() }
    }

    /// The `-v1` task: extended observation and body heading term, here with the context too.
    fn v1_dr_cfg() -> TaskConfig {
        let mut c = TaskConfig { observation: ObservationSpec::Extended, ..dr_cfg() };
        c.reward.heading = task::HeadingTerm::Body;
        c
    }

    #[test]
    fn batch_of_n_equals_n_single_envs() {
        for cfg in [TaskConfig::default(), random_cfg(), dr_cfg(), v1_dr_cfg()] {
            let od = cfg.obs_dim();
            let n = 5;
            let mut batch = BatchEnv::new(cfg.clone(), n, Autoreset::Disabled).unwrap();
            let mut singles: Vec<BatchEnv> =
                (0..n).map(|_| BatchEnv::new(cfg.clone(), 1, Autoreset::Disabled).unwrap()).collect();
            let mut bb = Bufs::with_obs_dim(n, od);
            let seeds: Vec<u64> = (100..100 + n as u64).collect();
            batch.reset_all(Some(&seeds), &mut bb.soa()).unwrap();
            let mut sb: Vec<Bufs> = (0..n).map(|_| Bufs::with_obs_dim(1, od)).collect();
            for (i, s) in singles.iter_mut().enumerate() {
                s.reset_env(0, Some(seeds[i]), None, &mut sb[i].soa()).unwrap();
            }
            let mut rng = EnvRng::new(9);
            #[allow(clippy::needless_range_loop)]
            for _ in 0..30 {
                for i in 0..n {
                    let a = [rng.uniform(-1.2, 1.2), rng.uniform(-1.2, 1.2)];
                    batch.actions_mut()[2 * i..2 * i + 2].copy_from_slice(&a);
                    singles[i].actions_mut().copy_from_slice(&a);
                    singles[i].step(&mut sb[i].soa(), None).unwrap();
                }
                batch.step(&mut bb.soa(), None).unwrap();
                for i in 0..n {
                    assert_eq!(&bb.obs[i * od..(i + 1) * od], &sb[i].obs[..]);
                    assert_eq!(bb.reward[i].to_bits(), sb[i].reward[0].to_bits());
                    for k in 0..FLAG_DIM {
                        assert_eq!(bb.flags[k * n + i], sb[i].flags[k]);
                    }
                    for k in 0..INFO_DIM {
                        assert_eq!(bb.info[k * n + i].to_bits(), sb[i].info[k].to_bits());
                    }
                }
            }
        }
    }

    #[test]
    fn results_do_not_depend_on_threads_simd_level_or_batch_size() {
        for mode in [Autoreset::NextStep, Autoreset::SameStep] {
            for cfg in [TaskConfig { horizon_s: 1.0, ..TaskConfig::default() }, random_cfg(), dr_cfg(), v1_dr_cfg()] {
                let n = 3 * SPLIT + 7;
                let seeds: Vec<u64> = (0..n as u64).map(|i| 1000 + i).collect();
                let mut reference = BatchEnv::with_threads(cfg.clone(), n, mode, ThreadSetting::Fixed(1)).unwrap();
                reference.set_simd_level(SimdLevel::Portable).unwrap();
                let want = rollout(&mut reference, &seeds, 45);
                for level in [SimdLevel::Avx2, SimdLevel::Avx512].into_iter().filter(|l| l.supported()) {
                    let mut e = BatchEnv::with_threads(cfg.clone(), n, mode, ThreadSetting::Fixed(1)).unwrap();
                    e.set_simd_level(level).unwrap();
                    assert!(rollout(&mut e, &seeds, 45) == want, "{level:?} differs");
                }
                for t in [2, 3] {
                    let mut e = BatchEnv::with_threads(cfg.clone(), n, mode, ThreadSetting::Fixed(t)).unwrap();
                    assert!(rollout(&mut e, &seeds, 45) == want, "{t} threads differ");
                }
            }
        }
    }

    #[test]
    fn fast_path_equals_checked_functions_for_huge_headings_and_phases() {
        // psi beyond the fast sin/cos range and a circle whose phase leaves it: the block is
        // redone with the checked functions, so the env equals a portable rollout and the
        // outputs stay finite.
        let mut cfg = TaskConfig { lost_track_m: 1e4, ..TaskConfig::default() };
        cfg.trajectory = TrajectorySpec::Fixed {
            trajectory: Trajectory::Circle(Circle {
                cx_m: 0.0,
                cy_m: 0.0,
                radius_m: 5.0,
                omega_rad_s: 0.15,
                phase_rad: 99.0,
            }),
        };
        let mut e = BatchEnv::new(cfg, 3, Autoreset::Disabled).unwrap();
        let mut b = Bufs::new(3);
        e.reset_all(Some(&[1, 2, 3]), &mut b.soa()).unwrap();
        e.set_state(1, State { x: 0.0, y: 5.0, psi: 3.0e6, u: 0.5, v: 0.0, r: 0.1 }).unwrap();
        let mut reference = e.clone();
        reference.set_simd_level(SimdLevel::Portable).unwrap();
        let mut rb = Bufs::new(3);
        for _ in 0..5 {
            e.actions_mut().copy_from_slice(&[0.2, 0.1, 0.3, -0.4, 1.0, 1.0]);
            reference.actions_mut().copy_from_slice(&[0.2, 0.1, 0.3, -0.4, 1.0, 1.0]);
            e.step(&mut b.soa(), None).unwrap();
            reference.step(&mut rb.soa(), None).unwrap();
            assert_eq!(b.obs, rb.obs);
            assert_eq!(
                b.info.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                rb.info.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
            );
            assert!(b.obs.iter().all(|x| x.is_finite()));
        }
        let s = e.state(1).unwrap();
        let (sn, cs) = s.psi.sin_cos();
        assert!((f64::from(b.obs[OBS_DIM + 2]) - cs).abs() < 1e-6 && (f64::from(b.obs[OBS_DIM + 3]) - sn).abs() < 1e-6);
    }

    /// Steps `env` (one env) with `actions` and returns (observations, rewards, states).
    fn run_one(env: &mut BatchEnv, seed: u64, actions: &[[f64; 2]]) -> (Vec<Vec<f32>>, Vec<f64>, Vec<State>) {
        let mut b = Bufs::with_obs_dim(1, env.obs_dim());
        env.reset_all(Some(&[seed]), &mut b.soa()).unwrap();
        let (mut obs, mut rew, mut st) = (vec![b.obs.clone()], Vec::new(), vec![env.state(0).unwrap()]);
        for a in actions {
            env.actions_mut().copy_from_slice(a);
            env.step(&mut b.soa(), None).unwrap();
            obs.push(b.obs.clone());
            rew.push(b.reward[0]);
            st.push(env.state(0).unwrap());
        }
        (obs, rew, st)
    }

    fn actions(k: usize) -> Vec<[f64; 2]> {
        let mut rng = EnvRng::new(5);
        (0..k).map(|_| [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)]).collect()
    }

    fn with_rz(json: &str) -> TaskConfig {
        TaskConfig { randomization: RandomizationConfig::from_json(json).unwrap(), ..random_cfg() }
    }

    #[test]
    fn randomized_constant_acceleration_equals_the_task_disturbance() {
        // the same constant through `randomization.accel` (the randomised path) and through
        // `disturbance` (the vectorised path without randomisation): identical bits
        let plain = TaskConfig {
            disturbance: crate::disturbances::DisturbanceSpec::Constant { d_u: 0.7, d_v: 0.0, d_r: 0.45 },
            ..TaskConfig::default()
        };
        let mut rz = TaskConfig::default();
        rz.randomization.accel = crate::disturbances::DisturbanceSpec::Constant { d_u: 0.7, d_v: 0.0, d_r: 0.45 };
        let acts = actions(60);
        let a = run_one(&mut BatchEnv::new(plain, 1, Autoreset::Disabled).unwrap(), 3, &acts);
        let b = run_one(&mut BatchEnv::new(rz, 1, Autoreset::Disabled).unwrap(), 3, &acts);
        assert_eq!(a.0, b.0);
        assert_eq!(
            a.1.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            b.1.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
        );
        assert_eq!(a.2, b.2);
    }

    #[test]
    fn scaled_plant_equals_a_task_with_those_parameters() {
        // parameter randomisation draws after the trajectory and start, so the first episode of
        // a seed has the same reference and initial state; its plant is the scaled model
        let cfg = with_rz(
            r#"{"params": {"m_kg": {"kind": "uniform", "lo": 0.7, "hi": 1.3},
                                          "nr_kgm2_s": {"kind": "uniform", "lo": 0.5, "hi": 2.0}}}"#,
        );
        let mut e = BatchEnv::new(cfg.clone(), 1, Autoreset::Disabled).unwrap();
        let acts = actions(80);
        let (obs, rew, st) = run_one(&mut e, 17, &acts);
        let z = e.randomization_state(0).unwrap().unwrap().clone();
        assert!((z.scales()[0] - 1.0).abs() > 1e-3, "a scale was drawn");
        let plant = z.plant_params(&cfg.params);
        let fixed = TaskConfig { params: plant, randomization: RandomizationConfig::default(), ..cfg };
        let (obs2, rew2, st2) = run_one(&mut BatchEnv::new(fixed, 1, Autoreset::Disabled).unwrap(), 17, &acts);
        assert_eq!(st, st2);
        assert_eq!(obs, obs2);
        assert_eq!(rew, rew2);
    }

    #[test]
    fn noise_changes_the_observation_only() {
        let quiet = random_cfg();
        let noisy = with_rz(
            r#"{"obs_noise": {"pos_std_m": 0.1, "heading_std_rad": 0.05, "vel_std_m_s": 0.02, "yaw_rate_std_rad_s": 0.02}}"#,
        );
        let acts = actions(50);
        let a = run_one(&mut BatchEnv::new(quiet, 1, Autoreset::Disabled).unwrap(), 8, &acts);
        let b = run_one(&mut BatchEnv::new(noisy, 1, Autoreset::Disabled).unwrap(), 8, &acts);
        assert_eq!(a.2, b.2, "the dynamics do not see the noise");
        assert_eq!(a.1, b.1, "the reward is computed from the true state");
        // x_e differs by the position noise (std 0.1 m): never equal, and of that size
        let dx: Vec<f64> = a.0.iter().zip(&b.0).map(|(p, q)| f64::from(q[0] - p[0])).collect();
        assert!(dx.iter().all(|d| d.abs() > 0.0));
        let rms = (dx.iter().map(|d| d * d).sum::<f64>() / dx.len() as f64).sqrt();
        assert!((0.05..0.2).contains(&rms), "rms {rms}");
        // the previous action (exact) is not noisy
        assert_eq!(a.0.iter().map(|o| o[15]).collect::<Vec<_>>(), b.0.iter().map(|o| o[15]).collect::<Vec<_>>());
    }

    #[test]
    fn a_delay_of_k_steps_applies_each_command_k_steps_later() {
        let k = 3;
        let delayed = with_rz(&format!(r#"{{"actuator": {{"lag_tau_s": 0.0, "delay_steps": {k}}}}}"#));
        let acts = actions(40);
        let (_, _, st) = run_one(&mut BatchEnv::new(delayed, 1, Autoreset::Disabled).unwrap(), 4, &acts);
        // the plant sees zeros for k steps, then the commands shifted by k
        let mut shifted = vec![[0.0, 0.0]; k];
        shifted.extend_from_slice(&acts[..acts.len() - k]);
        let (_, _, st2) = run_one(&mut BatchEnv::new(random_cfg(), 1, Autoreset::Disabled).unwrap(), 4, &shifted);
        assert_eq!(st, st2);
    }

    #[test]
    fn the_context_is_appended_to_the_observation_and_constant_over_an_episode() {
        let cfg = dr_cfg();
        assert_eq!(cfg.obs_dim(), OBS_DIM + CONTEXT_DIM);
        let mut e = BatchEnv::new(cfg, 2, Autoreset::NextStep).unwrap();
        assert_eq!(e.obs_bounds().len(), OBS_DIM + CONTEXT_DIM);
        let od = e.obs_dim();
        let mut b = Bufs::with_obs_dim(2, od);
        e.reset_all(Some(&[1, 2]), &mut b.soa()).unwrap();
        let first: Vec<f32> = b.obs[OBS_DIM..od].to_vec();
        let want = e.context(0).unwrap().unwrap().map(|c| c as f32);
        assert_eq!(first, want.to_vec());
        assert_ne!(&b.obs[OBS_DIM..od], &b.obs[od + OBS_DIM..2 * od], "each env has its own context");
        let mut all = vec![0.0; 2 * CONTEXT_DIM];
        assert!(e.contexts_into(&mut all).unwrap());
        assert_eq!(all[..CONTEXT_DIM], e.context(0).unwrap().unwrap());
        let bounds = e.obs_bounds().to_vec();
        let mut ended = false;
        for _ in 0..e.max_steps() + 2 {
            e.actions_mut().copy_from_slice(&[0.3, 0.1, -0.2, 0.4]);
            e.step(&mut b.soa(), None).unwrap();
            for (x, bd) in b.obs.iter().zip(bounds.iter().cycle()) {
                assert!(f64::from(x.abs()) <= *bd, "{x} outside {bd}");
            }
            if ended {
                // the step after the end is the reset: a new episode, a new context
                assert_ne!(&b.obs[OBS_DIM..od], &first[..]);
                return;
            }
            assert_eq!(&b.obs[OBS_DIM..od], &first[..]);
            ended = b.flags[0] || b.flags[2];
        }
        panic!("the episode never ended");
    }

    #[test]
    fn randomized_snapshot_restore_reproduces_the_next_steps() {
        let mut e = BatchEnv::new(dr_cfg(), 9, Autoreset::NextStep).unwrap();
        let seeds: Vec<u64> = (0..9).collect();
        rollout(&mut e, &seeds, 13);
        let snap = e.snapshot();
        let json = serde_json::to_string(&snap).unwrap();
        let mut copy = BatchEnv::new(dr_cfg(), 9, Autoreset::NextStep).unwrap();
        copy.restore(serde_json::from_str(&json).unwrap()).unwrap();
        // continue both with the same actions and no reseeding
        let od = e.obs_dim();
        let (mut b1, mut b2) = (Bufs::with_obs_dim(9, od), Bufs::with_obs_dim(9, od));
        for k in 0..70 {
            let a: Vec<f64> = (0..18).map(|j| ((k * 18 + j) as f64 * 0.37).sin()).collect();
            e.actions_mut().copy_from_slice(&a);
            copy.actions_mut().copy_from_slice(&a);
            e.step(&mut b1.soa(), None).unwrap();
            copy.step(&mut b2.soa(), None).unwrap();
            assert_eq!(b1.obs, b2.obs);
            assert_eq!(b1.reward, b2.reward);
        }
        // a snapshot of a batch without randomisation does not fit
        let plain = BatchEnv::new(random_cfg(), 9, Autoreset::NextStep).unwrap();
        assert!(copy.restore(plain.snapshot()).is_err());
    }

    #[test]
    fn the_extended_observation_appends_the_reference_in_the_body_frame() {
        let base = random_cfg();
        let ext = TaskConfig { observation: ObservationSpec::Extended, ..random_cfg() };
        assert_eq!(ext.obs_dim(), OBS_DIM + EXT_DIM);
        let acts = actions(40);
        let mut e = BatchEnv::new(ext, 1, Autoreset::Disabled).unwrap();
        let (a, ra, sa) = run_one(&mut BatchEnv::new(base, 1, Autoreset::Disabled).unwrap(), 6, &acts);
        let (b, rb, sb) = run_one(&mut e, 6, &acts);
        assert_eq!(sa, sb);
        assert_eq!(ra, rb, "the course heading term is unchanged");
        for (oa, ob) in a.iter().zip(&b) {
            assert_eq!(oa[..], ob[..OBS_DIM]);
            // the definitions, from the observed base components
            let f = |k: usize| f64::from(ob[k]);
            let (c, sn) = (f(2), f(3));
            let body = |x: f64, y: f64| (c * x + sn * y, -sn * x + c * y);
            let (vbx, vby) = body(f(7), f(8));
            let speed = f(7).hypot(f(8));
            let want = [
                vbx,
                vby,
                body(f(9), f(10)).0,
                body(f(9), f(10)).1,
                body(f(11), f(12)).0,
                body(f(11), f(12)).1,
                vbx / speed,
                vby / speed,
                (f(7) * f(0) + f(8) * f(1)) / speed,
                (f(7) * f(1) - f(8) * f(0)) / speed,
            ];
            for (k, w) in want.iter().enumerate() {
                assert!(
                    (f(OBS_DIM + k) - w).abs() < 1e-5 * (1.0 + w.abs()),
                    "component {k}: {} vs {w}",
                    f(OBS_DIM + k)
                );
            }
            assert!((f(23).powi(2) + f(24).powi(2) - 1.0).abs() < 1e-5);
        }
    }

    #[test]
    fn the_body_heading_term_scores_the_hull_not_the_course() {
        // a vehicle crabbing sideways along the reference: the course term pays in full, the
        // body term sees the hull at 90 degrees
        let q = RefPoint { p: [0.0, 0.0], v: [1.0, 0.0], a: [0.0; 2], j: [0.0; 2] };
        let mut w = RewardWeights { w_track: 0.0, w_effort: 0.0, w_smooth: 0.0, ..RewardWeights::default() };
        let (sn, cs) = (1.0, 0.0); // psi = 90 degrees
        let gv = [0.5, 0.0]; // moving along x (sideways for the hull)
        let r_course = task::reward(&w, 0.0, task::heading_vector(&w, gv, sn, cs), &q, [0.0; 2], [0.0; 2]);
        w.heading = task::HeadingTerm::Body;
        let r_body = task::reward(&w, 0.0, task::heading_vector(&w, gv, sn, cs), &q, [0.0; 2], [0.0; 2]);
        assert!((r_course - w.w_heading).abs() < 1e-12);
        assert!((r_body - 0.5 * w.w_heading).abs() < 1e-12);
    }

    #[test]
    fn nan_action_is_rejected_and_nothing_moves() {
        let mut e = BatchEnv::new(TaskConfig::default(), 2, Autoreset::Disabled).unwrap();
        let mut b = Bufs::new(2);
        e.reset_all(Some(&[1, 2]), &mut b.soa()).unwrap();
        let before = e.state(0).unwrap();
        e.actions_mut().copy_from_slice(&[0.1, 0.2, f64::NAN, 0.0]);
        let err = e.step(&mut b.soa(), None).unwrap_err();
        assert!(matches!(err, AuvError::NonFinite { env_index: 1, .. }));
        assert_eq!(e.state(0).unwrap(), before);
        assert_eq!(e.elapsed_steps(0).unwrap(), 0);
    }

    #[test]
    fn wrongly_sized_outputs_are_rejected_and_nothing_moves() {
        let n = 3;
        let mut e = BatchEnv::new(TaskConfig::default(), n, Autoreset::Disabled).unwrap();
        let mut b = Bufs::new(n);
        e.reset_all(Some(&[1, 2, 3]), &mut b.soa()).unwrap();
        let before = e.snapshot();
        for (flags, info) in [(FLAG_DIM * n - 1, INFO_DIM * n), (FLAG_DIM * n + 1, INFO_DIM * n), (FLAG_DIM * n, 2)] {
            let (mut fl, mut inf) = (vec![false; flags], vec![0.0; info]);
            let mut out = SoaOut { obs: &mut b.obs, reward: &mut b.reward, flags: &mut fl, info: &mut inf };
            let shape = |r: Result<()>| matches!(r, Err(AuvError::ShapeMismatch { .. }));
            assert!(shape(e.step(&mut out, None)), "step, {flags} flags, {info} infos");
            assert!(shape(e.reset_all(Some(&[4, 5, 6]), &mut out)), "reset_all");
            assert!(shape(e.reset_each(&[None; 3], &mut out)), "reset_each");
            assert!(shape(e.reset_env(1, Some(7), None, &mut out)), "reset_env");
        }
        let mut short = vec![0.0; n - 1];
        let cols = ColumnOut {
            obs: &mut b.obs,
            reward: &mut b.reward,
            flags: columns(&mut b.flags, n),
            info: [&mut short, &mut [0.0; 3], &mut [0.0; 3], &mut [0.0; 3], &mut [0.0; 3], &mut [0.0; 3]],
        };
        assert!(matches!(e.step_columns(cols, None), Err(AuvError::ShapeMismatch { .. })));
        assert_eq!(e.snapshot(), before);
    }

    #[test]
    fn truncates_at_the_horizon_and_next_step_autoresets() {
        let cfg = TaskConfig { horizon_s: 0.25, ..TaskConfig::default() };
        let mut e = BatchEnv::new(cfg, 1, Autoreset::NextStep).unwrap();
        let mut b = Bufs::new(1);
        e.reset_all(Some(&[3]), &mut b.soa()).unwrap();
        for k in 1..=5 {
            e.step(&mut b.soa(), None).unwrap();
            assert_eq!(b.flags[1], k == 5, "step {k}");
        }
        assert!(e.pending_reset(0).unwrap());
        e.step(&mut b.soa(), None).unwrap();
        assert_eq!(b.reward[0], 0.0);
        assert_eq!(&b.flags[..], &[false; FLAG_DIM]);
        assert_eq!(e.elapsed_steps(0).unwrap(), 0);
        assert_eq!(b.info[5], 0.0);
    }

    #[test]
    fn same_step_returns_the_reset_row_with_the_step_reward_and_flags() {
        let cfg = TaskConfig { horizon_s: 0.1, ..TaskConfig::default() };
        let mut same = BatchEnv::new(cfg.clone(), 1, Autoreset::SameStep).unwrap();
        let mut next = BatchEnv::new(cfg, 1, Autoreset::NextStep).unwrap();
        let (mut bs, mut bn) = (Bufs::new(1), Bufs::new(1));
        same.reset_all(Some(&[4]), &mut bs.soa()).unwrap();
        next.reset_all(Some(&[4]), &mut bn.soa()).unwrap();
        let (mut fo, mut ff, mut fi) = (vec![0f32; OBS_DIM], vec![false; FLAG_DIM], vec![0.0; INFO_DIM]);
        for _ in 0..2 {
            same.actions_mut().copy_from_slice(&[0.5, -0.5]);
            next.actions_mut().copy_from_slice(&[0.5, -0.5]);
            same.step(&mut bs.soa(), Some(&mut SoaFinalOut { obs: &mut fo, flags: &mut ff, info: &mut fi })).unwrap();
            next.step(&mut bn.soa(), None).unwrap();
        }
        // the terminal step of NEXT_STEP is SAME_STEP's final data
        assert_eq!(fo, bn.obs);
        assert_eq!(ff, bn.flags);
        assert_eq!(fi, bn.info);
        assert_eq!(bs.reward, bn.reward);
        assert_eq!(&bs.flags[..], &[false, true, false, false]);
        // and NEXT_STEP's reset step is SAME_STEP's observation and info
        next.step(&mut bn.soa(), None).unwrap();
        assert_eq!(bs.obs, bn.obs);
        assert_eq!(bs.info, bn.info);
        assert_eq!(same.elapsed_steps(0).unwrap(), 0);
    }

    #[test]
    fn blow_up_ends_the_episode_cleanly() {
        // Pin a state at the envelope edge and push hard: the step leaves the envelope, the env
        // terminates with `diverged`, the state is rolled back and every output stays finite.
        let cfg = TaskConfig { dt_s: 1.0, ..TaskConfig::default() };
        let mut e = BatchEnv::new(cfg, 1, Autoreset::Disabled).unwrap();
        let mut b = Bufs::new(1);
        let r0 = e.trajectory(0).unwrap().eval(0.0);
        let pinned = State { x: r0.p[0], y: r0.p[1], psi: 0.0, u: 9.9, v: 9.9, r: 9.9 };
        e.reset_env(0, Some(1), Some(pinned), &mut b.soa()).unwrap();
        e.actions_mut().copy_from_slice(&[1.0, 1.0]);
        e.step(&mut b.soa(), None).unwrap();
        assert!(b.flags[0] && b.flags[2], "flags {:?}", b.flags);
        assert!(b.obs.iter().all(|x| x.is_finite()) && b.reward[0].is_finite());
        assert_eq!(e.state(0).unwrap(), pinned);
    }

    #[test]
    fn invalid_pinned_state_changes_nothing() {
        let mut e = BatchEnv::new(TaskConfig::default(), 1, Autoreset::Disabled).unwrap();
        let mut b = Bufs::new(1);
        e.reset_env(0, Some(5), None, &mut b.soa()).unwrap();
        let before = (e.state(0).unwrap(), e.rng(0).unwrap().clone());
        let bad = State { x: f64::NAN, ..State::default() };
        assert!(e.reset_env(0, Some(6), Some(bad), &mut b.soa()).is_err());
        assert_eq!((e.state(0).unwrap(), e.rng(0).unwrap().clone()), before);
    }

    #[test]
    fn snapshot_restore_reproduces_the_next_steps() {
        let mut e = BatchEnv::new(random_cfg(), 4, Autoreset::NextStep).unwrap();
        let seeds = [1, 2, 3, 4];
        let _ = rollout(&mut e, &seeds, 3);
        let mut other = BatchEnv::new(random_cfg(), 4, Autoreset::NextStep).unwrap();
        other.restore(e.snapshot()).unwrap();
        let (mut a, mut b) = (Bufs::new(4), Bufs::new(4));
        for _ in 0..50 {
            e.actions_mut().fill(0.3);
            other.actions_mut().fill(0.3);
            e.step(&mut a.soa(), None).unwrap();
            other.step(&mut b.soa(), None).unwrap();
            assert_eq!(a.obs, b.obs);
            assert_eq!(a.info, b.info);
        }
    }

    fn policy(cfg: &TaskConfig) -> BaselinePolicy {
        BaselinePolicy::new(ControllerParams::PAPER_CASE2, &ModelParams::PAPER, cfg.limits, cfg.dt_s).unwrap()
    }

    #[test]
    fn evaluation_matches_a_hand_written_loop_and_does_not_depend_on_threads() {
        // plain, and with randomisation, the extended observation and the context (49 values
        // per row: the policy reads the first 17)
        for cfg in [random_cfg(), v1_dr_cfg()] {
            evaluation_matches_a_hand_written_loop(TaskConfig { horizon_s: 3.0, lost_track_m: 1.0, ..cfg });
        }
    }

    fn evaluation_matches_a_hand_written_loop(cfg: TaskConfig) {
        let pol = policy(&cfg);
        let (n, eps) = (SPLIT + 3, 2usize);
        let seeds: Vec<u64> = (0..n as u64).map(|i| 50 + i).collect();
        let t_max = cfg.max_steps() as usize;
        let mut stats = vec![0.0; EVAL_DIM * n * eps];
        let mut trace = vec![0.0; n * eps * t_max * TRACE_DIM];
        let mut e = BatchEnv::with_threads(cfg.clone(), n, Autoreset::Disabled, ThreadSetting::Fixed(1)).unwrap();
        let decisions = e.evaluate(&pol, eps as u32, Some(&seeds), &mut stats, Some(&mut trace)).unwrap();
        let col = |k: usize, i: usize, ep: usize| stats[(k * n + i) * eps + ep];
        let total_len: f64 = (0..n).flat_map(|i| (0..eps).map(move |ep| (i, ep))).map(|(i, ep)| col(1, i, ep)).sum();
        assert_eq!(decisions as f64, total_len);
        // env 2 by hand: a single env, policy on the observation, memory reset per episode
        let i = 2;
        let mut single = BatchEnv::new(cfg.clone(), 1, Autoreset::Disabled).unwrap();
        let mut b = Bufs::with_obs_dim(1, cfg.obs_dim());
        single.reset_env(0, Some(seeds[i]), None, &mut b.soa()).unwrap();
        for ep in 0..eps {
            if ep > 0 {
                single.reset_env(0, None, None, &mut b.soa()).unwrap();
            }
            let mut mem = ControllerMemory::new(&pol.params);
            let (mut ret, mut len, mut max_e) = (0.0, 0usize, 0.0f64);
            loop {
                let obs: [f32; OBS_DIM] = b.obs[..OBS_DIM].try_into().unwrap();
                let d = pol.act(&mut mem, &obs);
                single.actions_mut().copy_from_slice(&d.action);
                single.step(&mut b.soa(), None).unwrap();
                let base = ((i * eps + ep) * t_max + len) * TRACE_DIM;
                assert_eq!(&trace[base..base + TRACE_DIM], &[b.info[2], b.info[3], b.info[0], b.info[1]]);
                ret += b.reward[0];
                max_e = max_e.max(b.info[4]);
                len += 1;
                if b.flags[0] || b.flags[1] {
                    break;
                }
            }
            assert_eq!(col(0, i, ep).to_bits(), ret.to_bits());
            assert_eq!(col(1, i, ep), len as f64);
            assert_eq!(col(7, i, ep), max_e);
            assert_eq!(col(2, i, ep), if b.flags[0] { 1.0 } else { 0.0 });
            if len < t_max {
                assert!(trace[((i * eps + ep) * t_max + len) * TRACE_DIM].is_nan());
            }
        }
        let mut e2 = BatchEnv::with_threads(cfg, n, Autoreset::NextStep, ThreadSetting::Fixed(2)).unwrap();
        let mut stats2 = vec![0.0; EVAL_DIM * n * eps];
        e2.evaluate(&pol, eps as u32, Some(&seeds), &mut stats2, None).unwrap();
        assert_eq!(
            stats.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            stats2.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
        );
    }

    #[test]
    fn evaluation_rejects_mismatched_policies_and_buffers() {
        let cfg = TaskConfig::default();
        let mut e = BatchEnv::new(cfg.clone(), 2, Autoreset::Disabled).unwrap();
        let mut stats = vec![0.0; EVAL_DIM * 2];
        let p = policy(&cfg);
        assert!(e.evaluate(&p, 0, None, &mut stats, None).is_err());
        assert!(matches!(e.evaluate(&p, 1, None, &mut stats[1..], None), Err(AuvError::ShapeMismatch { .. })));
        let other = BaselinePolicy { dt_s: 0.1, ..p };
        assert!(matches!(e.evaluate(&other, 1, None, &mut stats, None), Err(AuvError::InvalidConfig { .. })));
    }

    /// The error's field for a snapshot of `e` changed by `tamper`, and that nothing changed.
    fn restore_error(e: &mut BatchEnv, tamper: impl Fn(&mut Snapshot)) -> String {
        let before = e.snapshot();
        let mut s = before.clone();
        tamper(&mut s);
        let err = e.restore(s).unwrap_err();
        assert_eq!(e.snapshot(), before, "a rejected restore changed the batch");
        match err {
            AuvError::InvalidConfig { field, .. } => field,
            other => panic!("expected InvalidConfig, got {other:?}"),
        }
    }

    #[test]
    fn tampered_snapshots_are_rejected_naming_the_field() {
        let mut e = BatchEnv::new(TaskConfig::default(), 3, Autoreset::NextStep).unwrap();
        let _ = rollout(&mut e, &[1, 2, 3], 5);
        assert_eq!(restore_error(&mut e, |s| s.x[1] = f64::NAN), "snapshot.x[1]");
        assert_eq!(restore_error(&mut e, |s| s.y[0] = f64::INFINITY), "snapshot.y[0]");
        assert_eq!(restore_error(&mut e, |s| s.psi[2] = f64::NEG_INFINITY), "snapshot.psi[2]");
        assert_eq!(restore_error(&mut e, |s| s.u[0] = 1e308), "snapshot.u[0]");
        assert_eq!(restore_error(&mut e, |s| s.r[0] = -1e3), "snapshot.r[0]");
        assert_eq!(restore_error(&mut e, |s| s.prev_a_u[2] = 1e308), "snapshot.prev_a_u[2]");
        assert_eq!(restore_error(&mut e, |s| s.prev_a_r[0] = -1.5), "snapshot.prev_a_r[0]");
        assert_eq!(restore_error(&mut e, |s| s.steps[1] = u32::MAX), "snapshot.steps[1]");
        assert_eq!(restore_error(&mut e, |s| s.medium[0].d_u = f64::NAN), "snapshot.medium[0].d_u");
        assert_eq!(restore_error(&mut e, |s| s.medium[2].vc_y = 1e9), "snapshot.medium[2].vc_y");
        // a fixed trajectory cannot be swapped for another one
        assert_eq!(
            restore_error(&mut e, |s| s.traj[0] =
                Trajectory::Line(Line { x0_m: 0.0, y0_m: 0.0, speed_m_s: 1.0, direction_rad: 0.0 })),
            "snapshot.traj[0]"
        );
        // a valid snapshot still restores
        let s = e.snapshot();
        e.restore(s).unwrap();

        let mut d = BatchEnv::new(dr_cfg(), 2, Autoreset::NextStep).unwrap();
        let _ = rollout(&mut d, &[4, 5], 5);
        // the randomisation states' fields are private to their module: tamper through JSON
        fn via_json(path: &'static [&'static str], v: serde_json::Value) -> impl Fn(&mut Snapshot) {
            move |s: &mut Snapshot| {
                let mut j = serde_json::to_value(&*s).unwrap();
                let mut at = &mut j;
                for k in path {
                    at = match k.parse::<usize>() {
                        Ok(i) => &mut at[i],
                        Err(_) => &mut at[*k],
                    };
                }
                *at = v.clone();
                *s = serde_json::from_value(j).unwrap();
            }
        }
        let big = serde_json::json!(1e308);
        assert_eq!(restore_error(&mut d, via_json(&["rz", "1", "scales", "0"], big.clone())), "snapshot.rz[1].scales");
        assert_eq!(
            restore_error(&mut d, via_json(&["rz", "0", "actuator", "lag", "0"], big.clone())),
            "snapshot.rz[0].actuator.tau_u"
        );
        assert_eq!(
            restore_error(&mut d, via_json(&["rz", "0", "actuator", "head"], serde_json::json!(7))),
            "snapshot.rz[0].actuator.head"
        );
        assert_eq!(
            restore_error(&mut d, via_json(&["rz", "0", "accel", "value", "2"], big)),
            "snapshot.rz[0].accel.value"
        );
        let s = d.snapshot();
        d.restore(s).unwrap();
    }

    #[test]
    fn the_step_counter_saturates_instead_of_wrapping() {
        let cfg = TaskConfig::default();
        let max = cfg.max_steps();
        let mut e = BatchEnv::new(cfg, 1, Autoreset::Disabled).unwrap();
        let mut s = e.snapshot();
        s.steps[0] = max;
        e.restore(s).unwrap();
        let mut b = Bufs::new(1);
        e.step(&mut b.soa(), None).unwrap();
        // truncated, with the time past the horizon (not back at t = 0)
        assert!(b.flags[1]);
        assert!(b.info[5] > 0.0);
        // and at u32::MAX itself the counter stays there
        let st = &mut e.st;
        st.steps[0] = u32::MAX;
        e.step(&mut b.soa(), None).unwrap();
        assert_eq!(e.elapsed_steps(0).unwrap(), u32::MAX);
    }

    #[test]
    fn a_panic_mid_step_poisons_the_batch_until_a_restore() {
        let n = 4 * SPLIT;
        let mut e = BatchEnv::with_threads(random_cfg(), n, Autoreset::NextStep, ThreadSetting::Fixed(2)).unwrap();
        let seeds: Vec<u64> = (0..n as u64).collect();
        let _ = rollout(&mut e, &seeds, 2);
        let saved = e.snapshot();
        let mut b = Bufs::new(n);
        e.inject_panic(true);
        assert_eq!(e.step(&mut b.soa(), None), Err(AuvError::Poisoned("a step".into())));
        e.inject_panic(false);
        assert!(e.is_poisoned());
        // every later use reports it, with the message the bindings show
        let err = e.step(&mut b.soa(), None).unwrap_err();
        assert!(err.to_string().contains("unusable"), "{err}");
        assert!(matches!(e.reset_all(None, &mut b.soa()), Err(AuvError::Poisoned(_))));
        assert!(matches!(e.reset_env(0, None, None, &mut b.soa()), Err(AuvError::Poisoned(_))));
        let pol = policy(e.config());
        let mut stats = vec![0.0; EVAL_DIM * n];
        assert!(matches!(e.evaluate(&pol, 1, None, &mut stats, None), Err(AuvError::Poisoned(_))));
        // a restore replaces the torn state; the batch then steps as an untouched copy does
        e.restore(saved.clone()).unwrap();
        let mut clean = BatchEnv::with_threads(random_cfg(), n, Autoreset::NextStep, ThreadSetting::Fixed(2)).unwrap();
        clean.restore(saved).unwrap();
        let mut c = Bufs::new(n);
        e.actions_mut().fill(0.2);
        clean.actions_mut().fill(0.2);
        e.step(&mut b.soa(), None).unwrap();
        clean.step(&mut c.soa(), None).unwrap();
        assert_eq!(b.obs, c.obs);
    }

    #[test]
    fn an_interrupt_stops_the_evaluation_and_reports_it() {
        for threads in [1, 2] {
            let cfg = TaskConfig::default();
            let pol = policy(&cfg);
            let n = 2 * SPLIT;
            let mut e = BatchEnv::with_threads(cfg, n, Autoreset::Disabled, ThreadSetting::Fixed(threads)).unwrap();
            let calls = AtomicUsize::new(0);
            let check = || calls.fetch_add(1, Ordering::SeqCst) >= 1;
            let episodes = 1000;
            let mut stats = vec![0.0; EVAL_DIM * n * episodes as usize];
            let t0 = std::time::Instant::now();
            let r = e.evaluate_interruptible(&pol, episodes, None, &mut stats, None, Some(&check));
            assert_eq!(r, Err(AuvError::Interrupted));
            // stopped at the second check, about 2 POLL_INTERVAL in (the whole run takes minutes)
            assert_eq!(calls.load(Ordering::SeqCst), 2);
            assert!(t0.elapsed() < std::time::Duration::from_secs(5), "{:?}", t0.elapsed());
            // the batch stays usable
            let mut stats = vec![0.0; EVAL_DIM * n];
            e.evaluate(&pol, 1, None, &mut stats, None).unwrap();
        }
    }

    #[test]
    fn the_calling_thread_keeps_checking_for_an_interrupt_after_its_own_part() {
        // the worker's part waits (10 s without an interrupt), the caller's
        // part (one episode of its envs) finishes first; the caller must then go on calling the
        // check while it waits, and stop the worker
        let cfg = TaskConfig::default();
        let pol = policy(&cfg);
        let n = 2 * SPLIT;
        let mut e = BatchEnv::with_threads(cfg, n, Autoreset::Disabled, ThreadSetting::Fixed(2)).unwrap();
        e.stall_workers(true);
        let t0 = std::time::Instant::now();
        let calls = AtomicUsize::new(0);
        // false for the first half second (far longer than the caller's part takes), then true
        let check = || {
            calls.fetch_add(1, Ordering::SeqCst);
            t0.elapsed() > std::time::Duration::from_millis(500)
        };
        let mut stats = vec![0.0; EVAL_DIM * n];
        let r = e.evaluate_interruptible(&pol, 1, None, &mut stats, None, Some(&check));
        let took = t0.elapsed();
        assert_eq!(r, Err(AuvError::Interrupted));
        assert!(took < std::time::Duration::from_secs(3), "{took:?}");
        // about every POLL_INTERVAL during the half second
        let calls = calls.load(Ordering::SeqCst);
        assert!((5..=40).contains(&calls), "{calls} checks in {took:?}");
        // the caller's envs finished their episode; the worker's never started one
        assert!(stats[n..n + SPLIT].iter().all(|&len| len > 0.0), "lengths {:?}", &stats[n..n + SPLIT]);
        assert!(stats[n + SPLIT..2 * n].iter().all(|&len| len == 0.0));
        // without a check, the same split runs to the end and gives the one-thread results
        e.stall_workers(false);
        let mut two = vec![0.0; EVAL_DIM * n];
        e.evaluate_interruptible(&pol, 1, Some(&[7; 2 * SPLIT]), &mut two, None, Some(&|| false)).unwrap();
        let mut one_env =
            BatchEnv::with_threads(TaskConfig::default(), n, Autoreset::Disabled, ThreadSetting::Fixed(1)).unwrap();
        let mut one = vec![0.0; EVAL_DIM * n];
        one_env.evaluate(&pol, 1, Some(&[7; 2 * SPLIT]), &mut one, None).unwrap();
        assert_eq!(two, one);
    }
}

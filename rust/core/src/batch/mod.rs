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
//!
//! **Files.** `buffers.rs`: the output views; `params.rs`: what the step reads and never
//! writes; `soa.rs`: the per-env state and its lane views (every per-env field is declared
//! once there, in `per_env_fields!`); `reset.rs`: the reset path; `step.rs`: the vectorised
//! step of a chunk; `threads.rs`: its drivers and the split across threads; `api.rs`: the
//! [`BatchEnv`] API; `rollout.rs`: the closed loop of a baseline policy, recording every
//! step; `snapshot.rs`: [`Snapshot`].
//!
//! [`rk4_step_with`]: crate::dynamics::rk4_step_with
//! [`fastmath::sin_cos_fast`]: crate::fastmath::sin_cos_fast
//! [`Circle::eval_with`]: crate::trajectories::Circle::eval_with
//! [`task::reward_with`]: crate::task::reward_with
//! [`fastmath::exp_fast`]: crate::fastmath::exp_fast
//! [`task::observation`]: crate::task::observation
//! [`fastmath::sin_cos`]: crate::fastmath::sin_cos
//! [`fastmath::exp`]: crate::fastmath::exp

mod api;
mod buffers;
mod params;
mod reset;
mod rollout;
mod snapshot;
mod soa;
mod step;
mod threads;

#[cfg(test)]
mod tests;

pub use crate::simd::SimdLevel;
pub use api::BatchEnv;
pub use buffers::{ColumnOut, SoaBufs, SoaFinalOut, SoaOut};
pub use rollout::{RolloutBuffers, RolloutRecord};
pub use snapshot::{Snapshot, SNAPSHOT_HEADING_MAX_RAD, SNAPSHOT_POSITION_MAX_M};
pub use step::LANES;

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

pub use crate::interrupt::{InterruptCheck, POLL_INTERVAL, POLL_WORK};

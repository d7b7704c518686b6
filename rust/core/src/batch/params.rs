//! What the step reads but never writes, derived from the configuration once.

use crate::disturbances::{ContextSpec, Randomizer};
use crate::dynamics::Coeffs;
use crate::error::Result;
use crate::simd::SimdLevel;
use crate::task::{Envelope, Normals, Numerics, ObservationSpec, RewardWeights, Streams, TaskConfig, EXT_DIM, OBS_DIM};
use crate::trajectories::{Circle, Lemniscate, Line, RefPoint, Trajectory, TrajectorySpec};

/// Index of `d_u_mean` in the context ([`crate::disturbances::CONTEXT_NAMES`]).
pub(super) const CTX_D_MEAN: usize = 8;

/// The reference evaluated inside the vectorised pass: one fixed analytic trajectory shared
/// by every env, or each env's own (evaluated env by env).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum FastTraj {
    Circle(Circle),
    Lemniscate(Lemniscate),
    Line(Line),
    /// Each env's random smooth reference from the batch's [`RandomBank`](crate::trajectories::RandomBank),
    /// vectorised ([`Numerics::Portable`]).
    Bank,
    PerEnv,
}

/// Everything the step reads but never writes, derived from the configuration once.
#[derive(Debug, Clone)]
pub(super) struct Params {
    pub(super) coeffs: Coeffs,
    pub(super) ob: [f64; OBS_DIM],
    pub(super) max_steps: u32,
    pub(super) dt: f64,
    pub(super) h: f64,
    pub(super) substeps: u32,
    pub(super) tau_u_max: f64,
    pub(super) tau_r_max: f64,
    pub(super) envelope: Envelope,
    pub(super) weights: RewardWeights,
    pub(super) lost_m: f64,
    pub(super) reward_lo: f64,
    pub(super) fast: FastTraj,
    /// The reference at `t = 0` of a fixed trajectory (every reset needs it; `None`: drawn
    /// per episode, evaluated at each reset).
    pub(super) ref0: Option<RefPoint>,
    pub(super) simd: SimdLevel,
    /// The domain randomisation, `None` when it is off (the vectorised path without it).
    pub(super) rz: Option<Randomizer>,
    /// Observation noise is on (the observation is rebuilt from the measured state).
    pub(super) noise: bool,
    /// Task version 2 ([`Numerics::Portable`]): the randomisation in blocks over lanes,
    /// velocities flushed below [`crate::fastmath::FLUSH_TINY`].
    pub(super) v2: bool,
    /// Length of an observation row ([`TaskConfig::obs_dim`]).
    pub(super) od: usize,
    /// The extended observation is on; its bounds.
    pub(super) ext: bool,
    pub(super) ob_ext: [f64; EXT_DIM],
    /// The integral observation is on ([`ObservationSpec::Integral`]: the error integral and
    /// the previous error follow the extended components).
    pub(super) int: bool,
    /// The bounds of the whole observation row (`od` values; the context's after the first
    /// [`OBS_DIM`]).
    pub(super) ob_row: Vec<f64>,
    /// Tests only: every part of a step panics after stepping its envs.
    #[cfg(test)]
    pub(super) inject_panic: bool,
    /// Tests only: the worker parts of an evaluation wait until it is stopped (10 s at most)
    /// before starting (the calling thread's part then finishes first).
    #[cfg(test)]
    pub(super) stall_workers: bool,
}

impl Params {
    pub(super) fn new(cfg: &TaskConfig) -> Result<Self> {
        let fast = match &cfg.trajectory {
            TrajectorySpec::Fixed { trajectory: Trajectory::Circle(c) } => FastTraj::Circle(*c),
            TrajectorySpec::Fixed { trajectory: Trajectory::Lemniscate(l) } => FastTraj::Lemniscate(*l),
            TrajectorySpec::Fixed { trajectory: Trajectory::Line(l) } => FastTraj::Line(*l),
            TrajectorySpec::Random { .. } if cfg.numerics == Numerics::Portable => FastTraj::Bank,
            _ => FastTraj::PerEnv,
        };
        let portable = cfg.numerics == Numerics::Portable;
        let rz = if cfg.randomization.is_off() && cfg.randomization.context == ContextSpec::Off {
            None
        } else {
            Some(
                Randomizer::new(&cfg.randomization, cfg.dt_s, cfg.params)?
                    .with_portable(portable)
                    .with_counter_streams(cfg.streams == Streams::Counter)
                    .with_single_normals(cfg.normals == Normals::Single),
            )
        };
        let mut ob_row = cfg.obs_bounds().to_vec();
        let ext = cfg.observation.has_ext();
        if ext {
            ob_row.extend(cfg.ext_bounds());
        }
        let int = cfg.observation == ObservationSpec::Integral;
        if int {
            ob_row.extend(cfg.int_bounds());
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
                TrajectorySpec::Fixed { trajectory } => Some(trajectory.eval_with(0.0, portable)),
                _ => None,
            },
            simd: SimdLevel::detect(),
            noise: cfg.randomization.obs_noise.is_on(),
            v2: portable,
            od: cfg.obs_dim(),
            ext,
            ob_ext: cfg.ext_bounds(),
            int,
            ob_row,
            rz,
            #[cfg(test)]
            inject_panic: false,
            #[cfg(test)]
            stall_workers: false,
        })
    }
}

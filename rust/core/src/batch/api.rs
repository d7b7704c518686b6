//! [`BatchEnv`]: construction, accessors, the checks of the public entry points, and the step.

// Indices below are bounded by `n`, and every buffer's length is checked against `n` at
// construction or at the entry of the public method that receives it.
#![allow(clippy::indexing_slicing)]

use super::buffers::{ColumnOut, SoaBufs, SoaFinalOut, SoaOut};
use super::params::{FastTraj, Params};
use super::soa::{FinLanes, Lanes, Soa};
use super::threads::{run_lanes, run_parallel, SPLIT};
use super::Autoreset;
use crate::alloc;
use crate::disturbances::{RandomizationState, CONTEXT_DIM};
use crate::dynamics::{Medium, State};
use crate::error::{AuvError, Result};
use crate::parallel::{ThreadSetting, Threads};
use crate::rng::EnvRng;
use crate::simd::SimdLevel;
use crate::task::{TaskConfig, FLAG_DIM, FLAG_NAMES, INFO_DIM, INFO_NAMES};
use crate::trajectories::{RefPoint, Trajectory, TrajectorySpec};

#[cold]
#[inline(never)]
pub(super) fn shape_mismatch(what: &str, got: usize, want: usize) -> AuvError {
    AuvError::ShapeMismatch { what: what.into(), expected: want.to_string(), got: got.to_string() }
}

/// A batch of `n` tracking envs sharing one [`TaskConfig`].
#[derive(Debug, Clone)]
pub struct BatchEnv {
    pub(super) cfg: TaskConfig,
    pub(super) p: Params,
    pub(super) autoreset: Autoreset,
    pub(super) n: usize,
    pub(super) st: Soa,
    pub(super) actions: Vec<f64>,
    pub(super) threads: Threads,
    /// Set when a step or an evaluation panicked (see [`AuvError::Poisoned`]): what was
    /// running.
    pub(super) poisoned: Option<String>,
}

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
        let per_env =
            Soa::bytes_per_env(p.rz.is_some(), p.fast == FastTraj::Bank, p.od) + (FLAG_DIM + INFO_DIM + 1) * 8;
        alloc::check_budget(&format!("a batch of num_envs = {n} envs"), alloc::bytes_of(n as u128, per_env))?;
        let traj0 = match &cfg.trajectory {
            TrajectorySpec::Fixed { trajectory } => trajectory.clone(),
            spec => spec.sample(&mut EnvRng::new(0)),
        };
        let st = Soa::try_new(n, traj0, &cfg.trajectory, &p)?;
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
        Ok(self.st.state(i))
    }

    /// The reference trajectory of env `i`'s current episode.
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] if `i >= n`.
    pub fn trajectory(&self, i: usize) -> Result<&Trajectory> {
        self.check_index(i)?;
        Ok(&self.st.traj[i])
    }

    /// The reference of env `i`'s current episode at `t` \[s\], as the step computes it: with
    /// the portable numerics ([`crate::task::Numerics::Portable`]) from the batch's bank
    /// ([`crate::trajectories::RandomSmooth::eval_portable`], bit for bit) or
    /// [`Trajectory::eval_portable`], otherwise [`Trajectory::eval`].
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] if `i >= n`.
    pub fn reference(&self, i: usize, t: f64) -> Result<RefPoint> {
        self.check_index(i)?;
        Ok(self.st.bank.eval(i, t).unwrap_or_else(|| self.st.traj[i].eval_with(t, self.p.v2)))
    }

    /// The disturbance medium of env `i`'s current episode.
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] if `i >= n`.
    pub fn medium(&self, i: usize) -> Result<Medium> {
        self.check_index(i)?;
        Ok(self.st.medium(i))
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

    /// Zeroed output buffers for this batch ([`SoaBufs::new`]`(len, obs_dim)`), to lend to
    /// every reset and step as [`SoaBufs::soa`].
    pub fn output_buffers(&self) -> SoaBufs {
        SoaBufs::new(self.n, self.p.od)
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
        Ok(self.st.pending_reset[i])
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
    pub(super) fn check_usable(&self) -> Result<()> {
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
    pub(super) fn inject_panic(&mut self, on: bool) {
        self.p.inject_panic = on;
    }

    /// Tests only: see `Params::stall_workers`.
    #[cfg(test)]
    pub(super) fn stall_workers(&mut self, on: bool) {
        self.p.stall_workers = on;
    }

    pub(super) fn check_index(&self, i: usize) -> Result<()> {
        if i < self.n {
            Ok(())
        } else {
            Err(AuvError::invalid("env_index", i, format!("must be < num_envs = {}", self.n)))
        }
    }

    // inlined: a step checks a dozen lengths, which should cost a dozen compares (the single
    // env pays them on every call), not a loop and an error constructor each
    #[inline]
    pub(super) fn check_lens(&self, parts: &[(&str, usize, usize)]) -> Result<()> {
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
    pub(super) fn check_out(&self, out: &ColumnOut<'_>) -> Result<()> {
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

    pub(super) fn check_actions(&self) -> Result<()> {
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
    pub(super) fn run(&mut self, mode: Autoreset, out: ColumnOut<'_>, fin: Option<&mut SoaFinalOut<'_>>) {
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

    /// Overwrites the state of env `i` without any check (tests and reproduction tooling).
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] if `i >= n`.
    pub fn set_state(&mut self, i: usize, s: State) -> Result<()> {
        self.check_index(i)?;
        self.st.set_state(i, s);
        Ok(())
    }
}

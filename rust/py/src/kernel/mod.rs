//! The `Kernel` class: a [`BatchEnv`] driven from Python with preallocated NumPy buffers.
//!
//! Protocol of a step: (1) attached, copy the actions (float32 or float64, shape `(n, 2)`)
//! into the kernel's own buffer and borrow the output arrays; (2) detached (GIL released), run
//! the batch; (3) the results are already in the caller's arrays.
//!
//! One output layout: `step_cols`/`reset_env_cols`/`reset_all_cols` write observations row by
//! row (`(n, obs_dim)`) and flags and infos column by column (`(4, n)`, `(6, n)`), which is what
//! the step computes and what a dict-of-arrays `info` needs; `step_fresh` writes the same into
//! new arrays. `step_single`/`reset_single` serve the single env (`n = 1`) and return Python
//! objects directly.
//!
//! The files: this one holds the class and its Python methods; [`buffers`] the output arrays
//! and their checks, [`actions`] the reading of actions, [`single`] the single env's step and
//! reset, [`fresh`] `step_fresh`, [`rollout`] the Rust-side closed loop of a baseline controller. The
//! configuration crosses in `crate::config`.

mod actions;
mod buffers;
mod fresh;
mod rollout;
mod single;

use auv_core::batch::{Autoreset, BatchEnv, SimdLevel, Snapshot};
use auv_core::disturbances::{ContextSpec, CONTEXT_DIM};
use auv_core::dynamics::State;
use auv_core::parallel::ThreadSetting;
use auv_core::AuvError;
use numpy::{PyReadwriteArray1, PyReadwriteArray2, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::error::PyAuvError;
use buffers::{info_template, shape_err, slice_mut, with_out, Bufs, FinalBufs, FreshSet, One};

/// A batch of tracking envs (see `auv_core::batch::BatchEnv`).
#[pyclass(module = "auv_gym._core")]
pub struct Kernel {
    env: BatchEnv,
    /// Outputs of `step_single`/`reset_single` (one env).
    one: One,
    /// Output arrays handed out by `step_fresh`, recycled once nobody else holds them.
    fresh: Vec<FreshSet>,
    /// The ring slot `step_fresh` replaces next when every set is still held.
    fresh_next: usize,
    /// The single env's info dict with every key present (`single_result` copies it and
    /// overwrites the values: no insertion, no resize of the new dict's table).
    info_template: Py<PyDict>,
    /// Converts an action `step_single` cannot read directly (see `set_action_parser`).
    action_parser: Option<Py<PyAny>>,
    /// Where the single env's episode stands: `step_single` refuses to step before the first
    /// `reset_single` and after the episode ended (Gymnasium's `ResetNeeded`).
    episode: Episode,
    /// Whether `step_fresh` may recycle an output set: false on a free-threaded interpreter,
    /// where a reference count read is no proof that no other thread holds the array.
    recycle: bool,
}

/// The single env's episode (`step_single`/`reset_single`).
#[derive(Clone, Copy, PartialEq, Eq)]
enum Episode {
    NotStarted,
    Running,
    Ended,
}

/// `gymnasium.error.ResetNeeded(msg)` (a `RuntimeError` if Gymnasium cannot be imported).
#[cold]
fn reset_needed(py: Python<'_>, msg: &str) -> PyErr {
    match py.import("gymnasium.error").and_then(|m| m.getattr("ResetNeeded")) {
        Ok(cls) => match cls.call1((msg,)) {
            Ok(e) => PyErr::from_value(e),
            Err(e) => e,
        },
        Err(_) => PyRuntimeError::new_err(msg.to_owned()),
    }
}

/// The error of a call that finds the kernel already in use by another call.
#[cold]
fn busy() -> PyErr {
    PyRuntimeError::new_err(
        "TrackingEnv is being used from two threads at once (a step or reset entered while another \
         was running); an env is not thread-safe: give each thread its own env",
    )
}

fn parse_autoreset(mode: &str) -> PyResult<Autoreset> {
    match mode {
        "disabled" => Ok(Autoreset::Disabled),
        "next_step" => Ok(Autoreset::NextStep),
        "same_step" => Ok(Autoreset::SameStep),
        other => Err(PyValueError::new_err(format!(
            "invalid autoreset = {other:?}: expected 'disabled', 'next_step' or 'same_step'"
        ))),
    }
}

fn autoreset_name(a: Autoreset) -> &'static str {
    match a {
        Autoreset::Disabled => "disabled",
        Autoreset::NextStep => "next_step",
        Autoreset::SameStep => "same_step",
    }
}

fn parse_err(e: serde_json::Error) -> PyAuvError {
    PyAuvError(AuvError::Parse(e.to_string()))
}

fn thread_setting(num_threads: Option<usize>) -> ThreadSetting {
    match num_threads {
        None => ThreadSetting::Auto,
        Some(t) => ThreadSetting::Fixed(t),
    }
}

#[pymethods]
impl Kernel {
    /// `Kernel(config, num_envs, autoreset, num_threads)`: `config` is the configuration dict
    /// (crossing once, typed: `crate::config`); `autoreset` is 'disabled', 'next_step' or
    /// 'same_step'; `num_threads = None` is automatic (one thread below `PARALLEL_MIN_ENVS`
    /// envs, all cores from there on). Raises `TypeError`/`ValueError` naming the dotted path
    /// of a field of the wrong type or out of range.
    #[new]
    #[pyo3(signature = (config, num_envs, autoreset = "disabled", num_threads = None))]
    fn new(
        py: Python<'_>,
        config: &Bound<'_, PyAny>,
        num_envs: usize,
        autoreset: &str,
        num_threads: Option<usize>,
    ) -> PyResult<Self> {
        let cfg = crate::config::task_config(config)?;
        let env = BatchEnv::with_threads(cfg, num_envs, parse_autoreset(autoreset)?, thread_setting(num_threads))
            .map_err(PyAuvError)?;
        let one = One::new(env.obs_dim());
        let info_template = info_template(py)?;
        // `sys._is_gil_enabled()` exists from 3.13 on; false on a free-threaded build with the GIL off
        let recycle = match py.import("sys").and_then(|s| s.getattr("_is_gil_enabled")) {
            Ok(f) => f.call0().and_then(|v| v.is_truthy()).unwrap_or(false),
            Err(_) => true,
        };
        Ok(Kernel {
            env,
            one,
            fresh: Vec::new(),
            fresh_next: 0,
            info_template,
            action_parser: None,
            episode: Episode::NotStarted,
            recycle,
        })
    }

    /// The validated configuration, normalised (every field), as a dict.
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        crate::config::to_py(py, self.env.config())
    }

    /// The values derived from the configuration (`max_steps`, `obs_dim`, `obs_bounds`,
    /// `reward_bounds`, `render_fps`, `dt_s`), as `check_config` returns them.
    fn derived<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        crate::config::derived(py, &self.env)
    }

    /// Number of envs in the batch.
    #[getter]
    fn num_envs(&self) -> usize {
        self.env.len()
    }

    /// Steps before truncation.
    #[getter]
    fn max_steps(&self) -> u32 {
        self.env.max_steps()
    }

    /// The autoreset mode: 'disabled', 'next_step' or 'same_step'.
    #[getter]
    fn autoreset(&self) -> &'static str {
        autoreset_name(self.env.autoreset())
    }

    /// Number of threads a step runs on.
    #[getter]
    fn num_threads(&self) -> usize {
        self.env.num_threads()
    }

    /// Sets the thread count (`None`: automatic). Raises `ValueError` for 0 or too many.
    #[pyo3(signature = (num_threads))]
    fn set_num_threads(&mut self, num_threads: Option<usize>) -> PyResult<()> {
        Ok(self.env.set_threads(thread_setting(num_threads)).map_err(PyAuvError)?)
    }

    /// The instruction set of the vectorised step: 'portable', 'avx2' or 'avx512'.
    #[getter]
    fn simd_level(&self) -> &'static str {
        match self.env.simd_level() {
            SimdLevel::Portable => "portable",
            SimdLevel::Avx2 => "avx2",
            SimdLevel::Avx512 => "avx512",
        }
    }

    /// Forces the instruction set ('portable', 'avx2', 'avx512'); results do not depend on it.
    fn set_simd_level(&mut self, level: &str) -> PyResult<()> {
        let l = match level {
            "portable" => SimdLevel::Portable,
            "avx2" => SimdLevel::Avx2,
            "avx512" => SimdLevel::Avx512,
            other => {
                return Err(PyValueError::new_err(format!(
                    "invalid simd_level = {other:?}: expected 'portable', 'avx2' or 'avx512'"
                )))
            }
        };
        Ok(self.env.set_simd_level(l).map_err(PyAuvError)?)
    }

    /// Symmetric observation bounds, one per component (`obs_dim` values).
    fn obs_bounds(&self) -> Vec<f64> {
        self.env.obs_bounds().to_vec()
    }

    /// Length of an observation row: 17, or 39 with the context appended.
    #[getter]
    fn obs_dim(&self) -> usize {
        self.env.obs_dim()
    }

    /// Where the randomisation context goes: 'off', 'info' or 'observation'.
    #[getter]
    fn context_mode(&self) -> &'static str {
        match self.env.config().randomization.context {
            ContextSpec::Off => "off",
            ContextSpec::Info => "info",
            ContextSpec::Observation => "observation",
        }
    }

    /// The context of env `i`'s episode (22 values, `CONTEXT_NAMES`), or `None` when
    /// randomisation and the context are off.
    fn context(&self, i: usize) -> PyResult<Option<[f64; CONTEXT_DIM]>> {
        self.env.context(i).map_err(|e| PyAuvError(e).into())
    }

    /// Writes every env's context into `out` (shape `(n, 22)`, float64); returns False (and
    /// writes nothing) when randomisation and the context are off.
    fn contexts_into(&self, mut out: PyReadwriteArray2<'_, f64>) -> PyResult<bool> {
        let n = self.env.len();
        if out.shape() != [n, CONTEXT_DIM] {
            return Err(shape_err("out", format!("({n}, {CONTEXT_DIM})"), out.shape()));
        }
        let dst = slice_mut("out", &mut out)?;
        self.env.contexts_into(dst).map_err(|e| PyAuvError(e).into())
    }

    /// Resets env `i` (seeded if `seed` is given, pinned if `state` is given) into row `i` of
    /// `obs` and `reward` and column `i` of the `(4, n)` flags and `(6, n)` infos.
    #[pyo3(signature = (i, seed, state, obs, reward, flags, info))]
    #[allow(clippy::too_many_arguments)]
    fn reset_env_cols<'py>(
        &mut self,
        i: usize,
        seed: Option<u64>,
        state: Option<[f64; 6]>,
        obs: PyReadwriteArray2<'py, f32>,
        reward: PyReadwriteArray1<'py, f64>,
        flags: PyReadwriteArray2<'py, bool>,
        info: PyReadwriteArray2<'py, f64>,
    ) -> PyResult<()> {
        let mut bufs = Bufs { obs, reward, flags, info };
        bufs.check(self.env.len(), self.env.obs_dim())?;
        let pinned = state.map(State::from_array);
        let env = &mut self.env;
        with_out!(bufs, out, { env.reset_env(i, seed, pinned, out).map_err(PyAuvError)? });
        Ok(())
    }

    /// Resets every env into `(n, obs_dim)` observations, `(n,)` rewards, `(4, n)` flags and
    /// `(6, n)` infos; `seeds` is `None` (every stream continues) or one optional seed per env
    /// (`None` continues that env's stream).
    #[pyo3(signature = (seeds, obs, reward, flags, info))]
    fn reset_all_cols<'py>(
        &mut self,
        py: Python<'py>,
        seeds: Option<Vec<Option<u64>>>,
        obs: PyReadwriteArray2<'py, f32>,
        reward: PyReadwriteArray1<'py, f64>,
        flags: PyReadwriteArray2<'py, bool>,
        info: PyReadwriteArray2<'py, f64>,
    ) -> PyResult<()> {
        let mut bufs = Bufs { obs, reward, flags, info };
        let n = self.env.len();
        bufs.check(n, self.env.obs_dim())?;
        let seeds = seeds.unwrap_or_else(|| vec![None; n]);
        let env = &mut self.env;
        with_out!(bufs, out, { py.detach(|| env.reset_each(&seeds, out)).map_err(PyAuvError)? });
        Ok(())
    }

    /// Steps every env. `actions` is `(n, 2)` float32/float64; the outputs are `(n, obs_dim)`
    /// observations, `(n,)` rewards, `(4, n)` flags and `(6, n)` infos. With autoreset
    /// 'same_step' the `final_*` arrays (same layouts) are required and receive the terminal
    /// data of the envs that ended.
    #[pyo3(signature = (actions, obs, reward, flags, info, final_obs = None, final_flags = None, final_info = None))]
    #[allow(clippy::too_many_arguments)]
    fn step_cols<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
        obs: PyReadwriteArray2<'py, f32>,
        reward: PyReadwriteArray1<'py, f64>,
        flags: PyReadwriteArray2<'py, bool>,
        info: PyReadwriteArray2<'py, f64>,
        final_obs: Option<PyReadwriteArray2<'py, f32>>,
        final_flags: Option<PyReadwriteArray2<'py, bool>>,
        final_info: Option<PyReadwriteArray2<'py, f64>>,
    ) -> PyResult<()> {
        self.load_actions(actions)?;
        let n = self.env.len();
        let mut bufs = Bufs { obs, reward, flags, info };
        bufs.check(n, self.env.obs_dim())?;
        let mut final_bufs = FinalBufs::new(n, self.env.obs_dim(), final_obs, final_flags, final_info)?;
        let mut fin = final_bufs.as_mut().map(FinalBufs::out).transpose()?;
        let env = &mut self.env;
        with_out!(bufs, out, { py.detach(|| env.step(out, fin.as_mut())).map_err(PyAuvError)? });
        Ok(())
    }

    /// `step_cols` into new arrays, created here and written directly (no copy): returns
    /// `(obs, reward, terminated, truncated, diverged, lost_track, tau_u, tau_r, x_e, y_e,
    /// pos_error, t)`, each flag and info a 1-D array of `n`. With autoreset 'same_step' the
    /// `final_*` arrays (layouts of `step_cols`) are required.
    #[pyo3(signature = (actions, final_obs = None, final_flags = None, final_info = None))]
    fn step_fresh<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
        final_obs: Option<PyReadwriteArray2<'py, f32>>,
        final_flags: Option<PyReadwriteArray2<'py, bool>>,
        final_info: Option<PyReadwriteArray2<'py, f64>>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        self.fresh_step(py, actions, final_obs, final_flags, final_info)
    }

    /// Steps the single env (`num_envs = 1`) and returns `(obs, reward, terminated, truncated,
    /// info)` as `TrackingEnv.step` does. A float32/float64 array of shape `(2,)` is read
    /// directly; anything else goes through the action parser (`set_action_parser`) first,
    /// whose errors propagate (`TypeError` without one).
    ///
    /// Raises `gymnasium.error.ResetNeeded` before the first `reset_single` and after the
    /// episode ended (terminated or truncated), and `RuntimeError` when another call is using
    /// the kernel (two threads at once).
    fn step_single<'py>(slf: &Bound<'py, Self>, action: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyTuple>> {
        Self::single_step(slf, action)
    }

    /// Sets the callable `step_single` converts other actions with: it takes the action and
    /// returns a float32/float64 array of shape `(2,)` or raises (`TrackingEnv` installs
    /// the same validation as the batched envs').
    fn set_action_parser(&mut self, parser: Py<PyAny>) {
        self.action_parser = Some(parser);
    }

    /// Resets the single env (seeded if `seed` is given, pinned if `state` is given) and returns
    /// `(obs, info)` as `TrackingEnv.reset` does.
    #[pyo3(signature = (seed, state))]
    fn reset_single<'py>(
        slf: &Bound<'py, Self>,
        seed: Option<u64>,
        state: Option<[f64; 6]>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        Self::single_reset(slf, seed, state)
    }

    /// Whether the single env's episode has ended (terminated or truncated) and needs a
    /// reset; settable so that a pickled env keeps it (`None` before the first reset).
    #[getter]
    fn episode_ended(&self) -> Option<bool> {
        match self.episode {
            Episode::NotStarted => None,
            Episode::Running => Some(false),
            Episode::Ended => Some(true),
        }
    }

    #[setter]
    fn set_episode_ended(&mut self, ended: Option<bool>) {
        self.episode = match ended {
            None => Episode::NotStarted,
            Some(false) => Episode::Running,
            Some(true) => Episode::Ended,
        };
    }

    /// Runs the baseline controller (NFTSM, or NTSMC with `alpha1 = alpha2 = 0`) on every env
    /// for `episodes_per_env` episodes, in Rust with the GIL released and no Python per step
    /// (see `auv_core::batch::BatchEnv::rollout_baseline`), and returns what every step did;
    /// it computes no metric (`auv_gym.benchmark.metrics` does, from this record). `params`:
    /// the `ControllerParams` dict; `nominal`: the controller's model (a `ModelParams` dict,
    /// default the paper's). The envs are reset first (`seeds`, one per env, reseed them) and
    /// left mid-stream.
    ///
    /// Returns `(record, decisions)`: `record` maps `pos_error` to a float64 array
    /// `(num_envs, episodes_per_env, max_steps + 1)` (`e_0..e_L`, NaN after the end), `tau_u`,
    /// `tau_r` to `(num_envs, episodes_per_env, max_steps)` (the applied inputs, 0 after the
    /// end), `length` (uint32) and `return` (float64) to `(num_envs, episodes_per_env)`, and
    /// each of `FLAG_NAMES` to a bool array `(num_envs, episodes_per_env)` (the last step's
    /// flags); with `record_path` (one episode per env only), `path` to `(max_steps + 1, 2)`:
    /// env 0's `x, y` after the reset and each step, NaN after the end. `decisions` counts the
    /// controller steps recorded.
    #[pyo3(signature = (params, nominal = None, episodes_per_env = 1, seeds = None, record_path = false))]
    fn rollout_baseline<'py>(
        &mut self,
        py: Python<'py>,
        params: &Bound<'py, PyAny>,
        nominal: Option<&Bound<'py, PyAny>>,
        episodes_per_env: u32,
        seeds: Option<Vec<u64>>,
        record_path: bool,
    ) -> PyResult<(Bound<'py, PyDict>, u64)> {
        self.rollout(py, params, nominal, episodes_per_env, seeds, record_path)
    }

    /// The state `[x, y, psi, u, v, r]` of env `i`.
    fn state(&self, i: usize) -> PyResult<[f64; 6]> {
        Ok(self.env.state(i).map_err(PyAuvError)?.to_array())
    }

    /// Overwrites the state of env `i` (tooling; no envelope check).
    fn set_state(&mut self, i: usize, state: [f64; 6]) -> PyResult<()> {
        if state.iter().any(|x| !x.is_finite()) {
            return Err(PyAuvError(AuvError::invalid("state", format!("{state:?}"), "must be finite")).into());
        }
        Ok(self.env.set_state(i, State::from_array(state)).map_err(PyAuvError)?)
    }

    /// Steps taken in env `i`'s episode.
    fn elapsed_steps(&self, i: usize) -> PyResult<u32> {
        Ok(self.env.elapsed_steps(i).map_err(PyAuvError)?)
    }

    /// Whether env `i` ended and is reset by the next step (autoreset 'next_step').
    fn pending_reset(&self, i: usize) -> PyResult<bool> {
        Ok(self.env.pending_reset(i).map_err(PyAuvError)?)
    }

    /// The trajectory of env `i`'s episode, as a dict (with its `kind`).
    fn trajectory<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyAny>> {
        let t = self.env.trajectory(i).map_err(PyAuvError)?;
        crate::config::to_py(py, t)
    }

    /// The disturbance of env `i`'s episode: `(d_u, d_v, d_r, vc_x, vc_y)`.
    fn medium(&self, i: usize) -> PyResult<[f64; 5]> {
        let m = self.env.medium(i).map_err(PyAuvError)?;
        Ok([m.d_u, m.d_v, m.d_r, m.vc_x, m.vc_y])
    }

    /// The reference `[x_d, y_d, x_d', y_d', x_d'', y_d'', x_d''', y_d''']` of env `i` at `t`.
    fn reference(&self, i: usize, t: f64) -> PyResult<[f64; 8]> {
        let r = self.env.reference(i, t).map_err(PyAuvError)?;
        Ok([r.p[0], r.p[1], r.v[0], r.v[1], r.a[0], r.a[1], r.j[0], r.j[1]])
    }

    /// The dynamic state (everything but the configuration), as JSON.
    fn snapshot_json(&self) -> String {
        serde_json::to_string(&self.env.snapshot()).unwrap_or_default()
    }

    /// Restores a snapshot taken by `snapshot_json` from a kernel of the same size.
    fn restore_json(&mut self, snapshot: &str) -> PyResult<()> {
        let s: Snapshot = serde_json::from_str(snapshot).map_err(parse_err)?;
        self.env.restore(s).map_err(PyAuvError)?;
        // a restored single env is mid-episode (its owner restores `episode_ended` if it kept it)
        self.episode = Episode::Running;
        Ok(())
    }

    /// `(config, num_envs, autoreset, num_threads)` for pickling.
    #[allow(clippy::type_complexity)]
    fn __getnewargs__<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyAny>, usize, &'static str, Option<usize>)> {
        let threads = match self.env.thread_setting() {
            ThreadSetting::Auto => None,
            ThreadSetting::Fixed(t) => Some(t),
        };
        Ok((self.config(py)?, self.env.len(), autoreset_name(self.env.autoreset()), threads))
    }

    fn __getstate__(&self) -> String {
        self.snapshot_json()
    }

    fn __setstate__(&mut self, state: &str) -> PyResult<()> {
        self.restore_json(state)
    }
}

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

use auv_core::batch::{
    Autoreset, BatchEnv, ColumnOut, SimdLevel, Snapshot, SoaFinalOut, SoaOut, EVAL_DIM, EVAL_NAMES, TRACE_DIM,
};
use auv_core::control::{BaselinePolicy, ControllerParams};
use auv_core::disturbances::{ContextSpec, CONTEXT_DIM};
use auv_core::dynamics::{ModelParams, State};
use auv_core::parallel::ThreadSetting;
use auv_core::task::{TaskConfig, FLAG_DIM, INFO_DIM};
use auv_core::{alloc, AuvError};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadwriteArray1, PyReadwriteArray2, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::arrays;
use crate::error::PyAuvError;
use crate::signals::SignalCheck;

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

/// How many output sets `step_fresh` keeps for reuse.
const FRESH_RING: usize = 4;

/// One set of `step_fresh` outputs.
struct FreshSet {
    obs: Py<PyArray2<f32>>,
    reward: Py<PyArray1<f64>>,
    flags: [Py<PyArray1<bool>>; FLAG_DIM],
    info: [Py<PyArray1<f64>>; INFO_DIM],
}

impl FreshSet {
    fn new(py: Python<'_>, n: usize, od: usize) -> PyResult<Self> {
        // (float arrays): uninitialised; every use of a set writes all of its elements (each
        // env's observation row, reward and infos) before the arrays are returned; on an error
        // they are not returned. The bool arrays are zeroed (a bool must hold 0 or 1).
        let f64s = || arrays::try_new::<f64, numpy::Ix1, 1>(py, [n], false).map(Bound::unbind);
        let bools = || arrays::try_new::<bool, numpy::Ix1, 1>(py, [n], true).map(Bound::unbind);
        Ok(FreshSet {
            obs: arrays::try_new::<f32, numpy::Ix2, 2>(py, [n, od], false)?.unbind(),
            reward: f64s()?,
            flags: [bools()?, bools()?, bools()?, bools()?],
            info: [f64s()?, f64s()?, f64s()?, f64s()?, f64s()?, f64s()?],
        })
    }

    /// True when the kernel holds the only reference to every array and no weak reference to
    /// any exists: no caller can observe them being overwritten. Only meaningful with the GIL
    /// (`Kernel::recycle`): then nothing can take a new reference between this check and the
    /// write, since the only other way to reach the arrays (a weak reference) is ruled out.
    fn unused(&self, _py: Python<'_>) -> bool {
        fn sole<T>(a: &Py<T>) -> bool {
            let p = a.as_ptr();
            // SAFETY: reading the reference count and the weak-reference list of a live array
            // (we hold a reference) while attached (`_py`); the arrays are NumPy arrays, created
            // by `FreshSet::new`.
            unsafe {
                pyo3::ffi::Py_REFCNT(p) == 1
                    && (*numpy::npyffi::_PyArray_GET_ITEM_DATA(p.cast::<numpy::npyffi::PyArrayObject>()))
                        .weakreflist
                        .is_null()
            }
        }
        sole(&self.obs) && sole(&self.reward) && self.flags.iter().all(sole) && self.info.iter().all(sole)
    }
}

/// Column-layout outputs of one env.
struct One {
    obs: Vec<f32>,
    reward: [f64; 1],
    flags: [bool; FLAG_DIM],
    info: [f64; INFO_DIM],
}

impl One {
    fn new(od: usize) -> Self {
        One { obs: vec![0.0; od], reward: [0.0], flags: [false; FLAG_DIM], info: [0.0; INFO_DIM] }
    }

    fn out(&mut self) -> SoaOut<'_> {
        SoaOut { obs: &mut self.obs, reward: &mut self.reward, flags: &mut self.flags, info: &mut self.info }
    }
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

fn thread_setting(num_threads: Option<usize>) -> ThreadSetting {
    match num_threads {
        None => ThreadSetting::Auto,
        Some(t) => ThreadSetting::Fixed(t),
    }
}

fn shape_err(what: &str, expected: String, got: &[usize]) -> PyErr {
    PyValueError::new_err(format!("{what} has the wrong shape: expected {expected}, got {got:?}"))
}

fn slice_mut<'a, T: numpy::Element, D: numpy::ndarray::Dimension>(
    what: &str,
    a: &'a mut numpy::PyReadwriteArray<'_, T, D>,
) -> PyResult<&'a mut [T]> {
    a.as_slice_mut().map_err(|_| PyValueError::new_err(format!("{what} must be a C-contiguous array")))
}

fn parse_err(e: serde_json::Error) -> PyAuvError {
    PyAuvError(AuvError::Parse(e.to_string()))
}

/// Reads a 1-D float32/float64 array of two elements; `None` for anything else (the caller
/// then validates and converts in Python, with the documented errors).
fn action_pair(action: &Bound<'_, PyAny>) -> Option<[f64; 2]> {
    if let Ok(a) = action.cast::<PyArray1<f32>>() {
        // SAFETY: two elements are copied out while attached; no Rust reference to the array's
        // data exists (the borrow registry is skipped for this 2-element read on the hot path).
        let v = unsafe { a.as_slice() }.ok()?;
        return match v {
            [x, y] => Some([f64::from(*x), f64::from(*y)]),
            _ => None,
        };
    }
    if let Ok(a) = action.cast::<PyArray1<f64>>() {
        // SAFETY: as above.
        let v = unsafe { a.as_slice() }.ok()?;
        return match v {
            [x, y] => Some([*x, *y]),
            _ => None,
        };
    }
    None
}

/// `actions` overlaps an output array of the same call (e.g. a view of `obs`): rust-numpy's
/// borrow checker refuses to read it while the outputs are borrowed for writing (its
/// `readonly()` would panic).
fn actions_borrowed(e: numpy::BorrowError) -> PyErr {
    PyValueError::new_err(format!(
        "actions share memory with an output array of this step ({e}); pass a copy (np.array(actions))"
    ))
}

impl Kernel {
    /// Copies a `(n, 2)` float32/float64 array into the kernel's action buffer.
    fn load_actions(&mut self, actions: &Bound<'_, PyAny>) -> PyResult<()> {
        let n = self.env.len();
        let buf = self.env.actions_mut();
        if let Ok(a) = actions.cast::<PyArray2<f64>>() {
            let a = a.try_readonly().map_err(actions_borrowed)?;
            if a.shape() != [n, 2] {
                return Err(shape_err("actions", format!("({n}, 2)"), a.shape()));
            }
            match a.as_slice() {
                Ok(s) => buf.copy_from_slice(s),
                Err(_) => {
                    for (d, s) in buf.iter_mut().zip(a.as_array().iter()) {
                        *d = *s;
                    }
                }
            }
            Ok(())
        } else if let Ok(a) = actions.cast::<PyArray2<f32>>() {
            let a = a.try_readonly().map_err(actions_borrowed)?;
            if a.shape() != [n, 2] {
                return Err(shape_err("actions", format!("({n}, 2)"), a.shape()));
            }
            match a.as_slice() {
                Ok(s) => {
                    for (d, s) in buf.iter_mut().zip(s) {
                        *d = f64::from(*s);
                    }
                }
                Err(_) => {
                    for (d, s) in buf.iter_mut().zip(a.as_array().iter()) {
                        *d = f64::from(*s);
                    }
                }
            }
            Ok(())
        } else {
            Err(PyTypeError::new_err(
                "actions must be a 2-D numpy array of float32 or float64 with shape (num_envs, 2)",
            ))
        }
    }

    fn check_single(&self) -> PyResult<()> {
        if self.env.len() == 1 {
            Ok(())
        } else {
            Err(PyValueError::new_err(format!(
                "step_single/reset_single need a kernel of num_envs = 1, this one has {}",
                self.env.len()
            )))
        }
    }

    /// An action that is not a float array of shape `(2,)`, through the action parser.
    #[cold]
    fn parse_action(&self, py: Python<'_>, action: &Bound<'_, PyAny>) -> PyResult<[f64; 2]> {
        let Some(parser) = &self.action_parser else {
            return Err(PyTypeError::new_err(format!(
                "step_single needs a float32/float64 array of shape (2,) (no action parser is set), got {}",
                action.get_type().name()?
            )));
        };
        let a = parser.bind(py).call1((action,))?;
        action_pair(&a)
            .ok_or_else(|| PyTypeError::new_err("the action parser must return a float32/float64 array of shape (2,)"))
    }

    /// The single env's `(obs, info)` or `(obs, reward, terminated, truncated, info)`.
    fn single_result<'py>(&self, py: Python<'py>, with_step: bool) -> PyResult<Bound<'py, PyTuple>> {
        let o = &self.one;
        let obs = PyArray1::from_slice(py, &o.obs);
        let info = self.info_template.bind(py).copy()?;
        let i = &o.info;
        info.set_item(pyo3::intern!(py, "tau_u"), i[0])?;
        info.set_item(pyo3::intern!(py, "tau_r"), i[1])?;
        info.set_item(pyo3::intern!(py, "x_e"), i[2])?;
        info.set_item(pyo3::intern!(py, "y_e"), i[3])?;
        info.set_item(pyo3::intern!(py, "pos_error"), i[4])?;
        info.set_item(pyo3::intern!(py, "t"), i[5])?;
        info.set_item(pyo3::intern!(py, "diverged"), o.flags[2])?;
        info.set_item(pyo3::intern!(py, "lost_track"), o.flags[3])?;
        if self.env.config().randomization.context == ContextSpec::Info {
            if let Ok(Some(c)) = self.env.context(0) {
                info.set_item(pyo3::intern!(py, "context"), PyArray1::from_slice(py, &c))?;
            }
        }
        if with_step {
            (obs, o.reward[0], o.flags[0], o.flags[1], info).into_pyobject(py)
        } else {
            (obs, info).into_pyobject(py)
        }
    }
}

/// The keys of the single env's info dict (values replaced at each step).
fn info_template(py: Python<'_>) -> PyResult<Py<PyDict>> {
    // the same interned strings as `single_result`'s keys: lookups compare pointers
    let d = PyDict::new(py);
    d.set_item(pyo3::intern!(py, "tau_u"), 0.0)?;
    d.set_item(pyo3::intern!(py, "tau_r"), 0.0)?;
    d.set_item(pyo3::intern!(py, "x_e"), 0.0)?;
    d.set_item(pyo3::intern!(py, "y_e"), 0.0)?;
    d.set_item(pyo3::intern!(py, "pos_error"), 0.0)?;
    d.set_item(pyo3::intern!(py, "t"), 0.0)?;
    d.set_item(pyo3::intern!(py, "diverged"), false)?;
    d.set_item(pyo3::intern!(py, "lost_track"), false)?;
    Ok(d.unbind())
}

/// Borrowed output arrays of one call.
struct Bufs<'py> {
    obs: PyReadwriteArray2<'py, f32>,
    reward: PyReadwriteArray1<'py, f64>,
    flags: PyReadwriteArray2<'py, bool>,
    info: PyReadwriteArray2<'py, f64>,
}

impl<'py> Bufs<'py> {
    /// Checks the shapes: `(n, od)`, `(n,)`, `(4, n)`, `(6, n)`.
    fn check(&self, n: usize, od: usize) -> PyResult<()> {
        if self.obs.shape() != [n, od] {
            return Err(shape_err("obs", format!("({n}, {od})"), self.obs.shape()));
        }
        if self.reward.shape() != [n] {
            return Err(shape_err("reward", format!("({n},)"), self.reward.shape()));
        }
        if self.flags.shape() != [FLAG_DIM, n] {
            return Err(shape_err("flags", format!("({FLAG_DIM}, {n})"), self.flags.shape()));
        }
        if self.info.shape() != [INFO_DIM, n] {
            return Err(shape_err("info", format!("({INFO_DIM}, {n})"), self.info.shape()));
        }
        Ok(())
    }
}

/// Borrowed `final_*` arrays of a step (autoreset 'same_step').
struct FinalBufs<'py> {
    obs: PyReadwriteArray2<'py, f32>,
    flags: PyReadwriteArray2<'py, bool>,
    info: PyReadwriteArray2<'py, f64>,
}

impl<'py> FinalBufs<'py> {
    /// All three arrays, with the shapes of the outputs (`(n, od)`, `(4, n)`, `(6, n)`), or none.
    fn new(
        n: usize,
        od: usize,
        obs: Option<PyReadwriteArray2<'py, f32>>,
        flags: Option<PyReadwriteArray2<'py, bool>>,
        info: Option<PyReadwriteArray2<'py, f64>>,
    ) -> PyResult<Option<Self>> {
        match (obs, flags, info) {
            (Some(obs), Some(flags), Some(info)) => {
                if obs.shape() != [n, od] || flags.shape() != [FLAG_DIM, n] || info.shape() != [INFO_DIM, n] {
                    return Err(PyValueError::new_err(format!(
                        "final_obs/final_flags/final_info must have shapes ({n}, {od}), ({FLAG_DIM}, {n}), \
                         ({INFO_DIM}, {n}); got {:?}, {:?}, {:?}",
                        obs.shape(),
                        flags.shape(),
                        info.shape()
                    )));
                }
                Ok(Some(FinalBufs { obs, flags, info }))
            }
            (None, None, None) => Ok(None),
            _ => Err(PyValueError::new_err("pass all of final_obs, final_flags, final_info or none")),
        }
    }

    fn out(&mut self) -> PyResult<SoaFinalOut<'_>> {
        Ok(SoaFinalOut {
            obs: slice_mut("final_obs", &mut self.obs)?,
            flags: slice_mut("final_flags", &mut self.flags)?,
            info: slice_mut("final_info", &mut self.info)?,
        })
    }
}

macro_rules! with_out {
    ($bufs:expr, $out:ident, $body:block) => {{
        let b = &mut $bufs;
        let $out = &mut SoaOut {
            obs: slice_mut("obs", &mut b.obs)?,
            reward: slice_mut("reward", &mut b.reward)?,
            flags: slice_mut("flags", &mut b.flags)?,
            info: slice_mut("info", &mut b.info)?,
        };
        $body
    }};
}

#[pymethods]
impl Kernel {
    /// `Kernel(config_json, num_envs, autoreset, num_threads)`; `autoreset` is 'disabled',
    /// 'next_step' or 'same_step'; `num_threads = None` is automatic (one thread below
    /// `PARALLEL_MIN_ENVS` envs, all cores from there on). Raises `ValueError` naming the field
    /// for an invalid configuration.
    #[new]
    #[pyo3(signature = (config_json, num_envs, autoreset = "disabled", num_threads = None))]
    fn new(
        py: Python<'_>,
        config_json: &str,
        num_envs: usize,
        autoreset: &str,
        num_threads: Option<usize>,
    ) -> PyResult<Self> {
        let cfg = TaskConfig::from_json(config_json).map_err(PyAuvError)?;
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

    /// The validated configuration, as JSON.
    fn config_json(&self) -> String {
        self.env.config().to_json()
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
        self.load_actions(actions)?;
        let n = self.env.len();
        let mut final_bufs = FinalBufs::new(n, self.env.obs_dim(), final_obs, final_flags, final_info)?;
        let mut fin = final_bufs.as_mut().map(FinalBufs::out).transpose()?;
        // recycle a set nobody holds any more (no allocation, no page faults), else a new one
        let recycle = self.recycle;
        let k = match self.fresh.iter().position(|f| recycle && f.unused(py)) {
            Some(k) => k,
            None if self.fresh.len() < FRESH_RING => {
                self.fresh.push(FreshSet::new(py, n, self.env.obs_dim())?);
                self.fresh.len() - 1
            }
            None => {
                let k = self.fresh_next % FRESH_RING;
                self.fresh_next = k + 1;
                if let Some(slot) = self.fresh.get_mut(k) {
                    *slot = FreshSet::new(py, n, self.env.obs_dim())?;
                }
                k
            }
        };
        let Some(set) = self.fresh.get(k) else {
            return Err(PyValueError::new_err("internal: no output set"));
        };
        let obs = set.obs.bind(py).clone();
        let reward = set.reward.bind(py).clone();
        let flags: [Bound<'py, PyArray1<bool>>; FLAG_DIM] = std::array::from_fn(|j| set.flags[j].bind(py).clone());
        let info: [Bound<'py, PyArray1<f64>>; INFO_DIM] = std::array::from_fn(|j| set.info[j].bind(py).clone());
        {
            let contiguous = |_| PyValueError::new_err("internal: a new array is not contiguous");
            // SAFETY: the arrays are new, or recycled with the kernel holding the only reference
            // (checked above with the GIL held; these `Bound`s are ours): nothing else can read
            // or write them while these slices live.
            let (o, r) =
                unsafe { (obs.as_slice_mut().map_err(contiguous)?, reward.as_slice_mut().map_err(contiguous)?) };
            let [f0, f1, f2, f3] = &flags;
            // SAFETY: as above.
            let fl = unsafe {
                [
                    f0.as_slice_mut().map_err(contiguous)?,
                    f1.as_slice_mut().map_err(contiguous)?,
                    f2.as_slice_mut().map_err(contiguous)?,
                    f3.as_slice_mut().map_err(contiguous)?,
                ]
            };
            let [i0, i1, i2, i3, i4, i5] = &info;
            // SAFETY: as above.
            let inf = unsafe {
                [
                    i0.as_slice_mut().map_err(contiguous)?,
                    i1.as_slice_mut().map_err(contiguous)?,
                    i2.as_slice_mut().map_err(contiguous)?,
                    i3.as_slice_mut().map_err(contiguous)?,
                    i4.as_slice_mut().map_err(contiguous)?,
                    i5.as_slice_mut().map_err(contiguous)?,
                ]
            };
            let out = ColumnOut { obs: o, reward: r, flags: fl, info: inf };
            let env = &mut self.env;
            py.detach(|| env.step_columns(out, fin.as_mut())).map_err(PyAuvError)?;
        }
        let [f0, f1, f2, f3] = flags;
        let [i0, i1, i2, i3, i4, i5] = info;
        PyTuple::new(
            py,
            [
                obs.into_any(),
                reward.into_any(),
                f0.into_any(),
                f1.into_any(),
                f2.into_any(),
                f3.into_any(),
                i0.into_any(),
                i1.into_any(),
                i2.into_any(),
                i3.into_any(),
                i4.into_any(),
                i5.into_any(),
            ],
        )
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
        let py = slf.py();
        let mut this = slf.try_borrow_mut().map_err(|_| busy())?;
        this.check_single()?;
        match this.episode {
            Episode::Running => {}
            Episode::NotStarted => return Err(reset_needed(py, "Cannot call env.step() before calling env.reset()")),
            Episode::Ended => {
                return Err(reset_needed(
                    py,
                    "Cannot call env.step() after the episode ended (terminated or truncated): call env.reset()",
                ))
            }
        }
        let a = match action_pair(action) {
            Some(a) => a,
            None => this.parse_action(py, action)?,
        };
        this.env.actions_mut().copy_from_slice(&a);
        // One env steps in about 0.2 µs, less than releasing and re-taking the GIL would add
        // (see `auv-gym perf`); the batch methods release it.
        let k = &mut *this;
        k.env.step(&mut k.one.out(), None).map_err(PyAuvError)?;
        if k.one.flags[0] || k.one.flags[1] {
            k.episode = Episode::Ended;
        }
        k.single_result(py, true)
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
        let py = slf.py();
        let mut this = slf.try_borrow_mut().map_err(|_| busy())?;
        this.check_single()?;
        let k = &mut *this;
        let mut out = k.one.out();
        k.env.reset_env(0, seed, state.map(State::from_array), &mut out).map_err(PyAuvError)?;
        k.episode = Episode::Running;
        k.single_result(py, false)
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
    /// (see `auv_core::batch::BatchEnv::evaluate`). `params_json`: `ControllerParams`;
    /// `nominal_json`: the controller's model (`ModelParams`, default the paper's). The envs
    /// are reset first (`seeds`, one per env, reseed them) and left mid-stream.
    ///
    /// Returns `(stats, trace, decisions)`: `stats` maps each of `EVAL_NAMES` to a float64
    /// array of shape `(num_envs, episodes_per_env)`; `trace` is `None` or, with
    /// `record_trace`, a float64 array `(num_envs, episodes_per_env, max_steps, 4)` of
    /// `x_e, y_e, tau_u, tau_r` per step (NaN after the episode's end); `decisions` counts the
    /// controller steps recorded.
    #[pyo3(signature = (params_json, nominal_json = None, episodes_per_env = 1, seeds = None, record_trace = false))]
    #[allow(clippy::type_complexity)]
    fn evaluate_baseline<'py>(
        &mut self,
        py: Python<'py>,
        params_json: &str,
        nominal_json: Option<&str>,
        episodes_per_env: u32,
        seeds: Option<Vec<u64>>,
        record_trace: bool,
    ) -> PyResult<(Bound<'py, PyDict>, Option<Bound<'py, numpy::PyArray4<f64>>>, u64)> {
        let params: ControllerParams = serde_json::from_str(params_json).map_err(parse_err)?;
        let nominal: ModelParams = match nominal_json {
            Some(s) => serde_json::from_str(s).map_err(parse_err)?,
            None => ModelParams::PAPER,
        };
        let cfg = self.env.config();
        let policy = BaselinePolicy::new(params, &nominal, cfg.limits, cfg.dt_s).map_err(PyAuvError)?;
        let n = self.env.len();
        let e = episodes_per_env as usize;
        if e == 0 {
            return Err(PyAuvError(AuvError::invalid("episodes_per_env", 0, "must be >= 1")).into());
        }
        let t_max = self.env.max_steps() as usize;
        let sizes = format!("num_envs = {n}, episodes_per_env = {e}");
        let total = n.checked_mul(e).and_then(|x| x.checked_mul(EVAL_DIM));
        let trace_len =
            if record_trace { n.checked_mul(e).and_then(|x| x.checked_mul(t_max * TRACE_DIM)) } else { Some(0) };
        let (Some(total), Some(trace_len)) = (total, trace_len) else {
            return Err(PyValueError::new_err(format!("{sizes}: the results would not fit in memory")));
        };
        if trace_len > (1 << 31) {
            return Err(PyValueError::new_err(format!(
                "record_trace would need {trace_len} floats (num_envs * episodes_per_env * max_steps * 4); \
                 evaluate fewer envs or episodes at a time"
            )));
        }
        let what = format!("the statistics of evaluate_baseline ({sizes}, {EVAL_DIM} floats each)");
        let bytes = alloc::bytes_of(total as u128 + trace_len as u128, 8);
        alloc::check_budget(&what, bytes).map_err(PyAuvError)?;
        let mut stats = alloc::try_vec(&what, total, 0.0).map_err(PyAuvError)?;
        let mut trace =
            alloc::try_vec(&format!("the trace of evaluate_baseline ({sizes})"), trace_len, 0.0).map_err(PyAuvError)?;
        let env = &mut self.env;
        let signals = SignalCheck::new();
        let check = || signals.check();
        let r = py.detach(|| {
            let tr = if record_trace { Some(&mut trace[..]) } else { None };
            env.evaluate_interruptible(&policy, episodes_per_env, seeds.as_deref(), &mut stats, tr, Some(&check))
        });
        let decisions = signals.result(r)?;
        // one array (no copy of the results); each statistic is a view of it
        let all = PyArray1::from_vec(py, stats).reshape([EVAL_DIM, n, e])?;
        let dict = PyDict::new(py);
        for (k, name) in EVAL_NAMES.iter().enumerate() {
            dict.set_item(*name, all.get_item(k)?)?;
        }
        let trace =
            if record_trace { Some(PyArray1::from_vec(py, trace).reshape([n, e, t_max, TRACE_DIM])?) } else { None };
        Ok((dict, trace, decisions))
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

    /// The trajectory of env `i`'s episode, as JSON.
    fn trajectory_json(&self, i: usize) -> PyResult<String> {
        let t = self.env.trajectory(i).map_err(PyAuvError)?;
        Ok(serde_json::to_string(t).unwrap_or_default())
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

    /// `(config_json, num_envs, autoreset, num_threads)` for pickling.
    fn __getnewargs__(&self) -> (String, usize, &'static str, Option<usize>) {
        let threads = match self.env.thread_setting() {
            ThreadSetting::Auto => None,
            ThreadSetting::Fixed(t) => Some(t),
        };
        (self.env.config().to_json(), self.env.len(), autoreset_name(self.env.autoreset()), threads)
    }

    fn __getstate__(&self) -> String {
        self.snapshot_json()
    }

    fn __setstate__(&mut self, state: &str) -> PyResult<()> {
        self.restore_json(state)
    }
}

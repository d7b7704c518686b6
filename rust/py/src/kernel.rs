//! The `Kernel` class: a [`BatchEnv`] driven from Python with preallocated NumPy buffers.
//!
//! Protocol of a step: (1) attached, copy the actions (float32 or float64, C-contiguous,
//! shape `(n, 2)`) into the kernel's own buffer and borrow the output arrays; (2) detached
//! (GIL released), run the batch; (3) the results are already in the caller's arrays.

use auv_core::batch::{Autoreset, BatchEnv, FinalOut, Out, Snapshot};
use auv_core::dynamics::State;
use auv_core::task::{TaskConfig, FLAG_DIM, INFO_DIM, OBS_DIM};
use auv_core::AuvError;
use numpy::{PyArray2, PyArrayMethods, PyReadwriteArray1, PyReadwriteArray2, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;

use crate::error::PyAuvError;

/// A batch of tracking envs (see `auv_core::batch::BatchEnv`).
#[pyclass(module = "auv_gym._core")]
pub struct Kernel {
    env: BatchEnv,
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

fn shape_err(what: &str, expected: String, got: &[usize]) -> PyErr {
    PyValueError::new_err(format!("{what} has the wrong shape: expected {expected}, got {got:?}"))
}

fn slice_mut<'a, T: numpy::Element, D: numpy::ndarray::Dimension>(
    what: &str,
    a: &'a mut numpy::PyReadwriteArray<'_, T, D>,
) -> PyResult<&'a mut [T]> {
    a.as_slice_mut().map_err(|_| PyValueError::new_err(format!("{what} must be a C-contiguous array")))
}

impl Kernel {
    /// Copies a `(n, 2)` float32/float64 array into the kernel's action buffer.
    fn load_actions(&mut self, actions: &Bound<'_, PyAny>) -> PyResult<()> {
        let n = self.env.len();
        let buf = self.env.actions_mut();
        if let Ok(a) = actions.cast::<PyArray2<f64>>() {
            let a = a.readonly();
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
            let a = a.readonly();
            if a.shape() != [n, 2] {
                return Err(shape_err("actions", format!("({n}, 2)"), a.shape()));
            }
            for (d, s) in buf.iter_mut().zip(a.as_array().iter()) {
                *d = f64::from(*s);
            }
            Ok(())
        } else {
            Err(PyTypeError::new_err(
                "actions must be a 2-D numpy array of float32 or float64 with shape (num_envs, 2)",
            ))
        }
    }
}

/// Borrowed output arrays of one call.
struct Bufs<'py> {
    obs: PyReadwriteArray2<'py, f32>,
    reward: PyReadwriteArray1<'py, f64>,
    flags: PyReadwriteArray2<'py, bool>,
    info: PyReadwriteArray2<'py, f64>,
}

impl<'py> Bufs<'py> {
    fn check(&self, n: usize) -> PyResult<()> {
        if self.obs.shape() != [n, OBS_DIM] {
            return Err(shape_err("obs", format!("({n}, {OBS_DIM})"), self.obs.shape()));
        }
        if self.reward.shape() != [n] {
            return Err(shape_err("reward", format!("({n},)"), self.reward.shape()));
        }
        if self.flags.shape() != [n, FLAG_DIM] {
            return Err(shape_err("flags", format!("({n}, {FLAG_DIM})"), self.flags.shape()));
        }
        if self.info.shape() != [n, INFO_DIM] {
            return Err(shape_err("info", format!("({n}, {INFO_DIM})"), self.info.shape()));
        }
        Ok(())
    }
}

macro_rules! with_out {
    ($bufs:expr, $out:ident, $body:block) => {{
        let b = &mut $bufs;
        let $out = &mut Out {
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
    /// `Kernel(config_json, num_envs, autoreset)`; `autoreset` is 'disabled', 'next_step' or
    /// 'same_step'. Raises `ValueError` naming the field for an invalid configuration.
    #[new]
    #[pyo3(signature = (config_json, num_envs, autoreset = "disabled"))]
    fn new(config_json: &str, num_envs: usize, autoreset: &str) -> PyResult<Self> {
        let cfg = TaskConfig::from_json(config_json).map_err(PyAuvError)?;
        let env = BatchEnv::new(cfg, num_envs, parse_autoreset(autoreset)?).map_err(PyAuvError)?;
        Ok(Kernel { env })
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

    /// Symmetric observation bounds, one per component.
    fn obs_bounds(&self) -> Vec<f64> {
        self.env.obs_bounds().to_vec()
    }

    /// The validated configuration, as JSON.
    fn config_json(&self) -> String {
        self.env.config().to_json()
    }

    /// Resets env `i` (seeded if `seed` is given, pinned if `state` is given) into row `i`.
    #[pyo3(signature = (i, seed, state, obs, reward, flags, info))]
    #[allow(clippy::too_many_arguments)]
    fn reset_env<'py>(
        &mut self,
        py: Python<'py>,
        i: usize,
        seed: Option<u64>,
        state: Option<[f64; 6]>,
        obs: PyReadwriteArray2<'py, f32>,
        reward: PyReadwriteArray1<'py, f64>,
        flags: PyReadwriteArray2<'py, bool>,
        info: PyReadwriteArray2<'py, f64>,
    ) -> PyResult<()> {
        let mut bufs = Bufs { obs, reward, flags, info };
        bufs.check(self.env.len())?;
        let pinned = state.map(State::from_array);
        let env = &mut self.env;
        with_out!(bufs, out, { py.detach(|| env.reset_env(i, seed, pinned, out)).map_err(PyAuvError)? });
        Ok(())
    }

    /// Resets every env; `seeds` (one per env) reseeds them, `None` continues each stream.
    #[pyo3(signature = (seeds, obs, reward, flags, info))]
    fn reset_all<'py>(
        &mut self,
        py: Python<'py>,
        seeds: Option<Vec<u64>>,
        obs: PyReadwriteArray2<'py, f32>,
        reward: PyReadwriteArray1<'py, f64>,
        flags: PyReadwriteArray2<'py, bool>,
        info: PyReadwriteArray2<'py, f64>,
    ) -> PyResult<()> {
        let mut bufs = Bufs { obs, reward, flags, info };
        bufs.check(self.env.len())?;
        let env = &mut self.env;
        with_out!(bufs, out, { py.detach(|| env.reset_all(seeds.as_deref(), out)).map_err(PyAuvError)? });
        Ok(())
    }

    /// Steps every env. `actions` is `(n, 2)` float32/float64. The `final_*` arrays are
    /// required when the kernel autoresets in the same step.
    #[pyo3(signature = (actions, obs, reward, flags, info, final_obs = None, final_info = None, final_flags = None))]
    #[allow(clippy::too_many_arguments)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
        obs: PyReadwriteArray2<'py, f32>,
        reward: PyReadwriteArray1<'py, f64>,
        flags: PyReadwriteArray2<'py, bool>,
        info: PyReadwriteArray2<'py, f64>,
        final_obs: Option<PyReadwriteArray2<'py, f32>>,
        final_info: Option<PyReadwriteArray2<'py, f64>>,
        final_flags: Option<PyReadwriteArray2<'py, bool>>,
    ) -> PyResult<()> {
        self.load_actions(actions)?;
        let n = self.env.len();
        let mut bufs = Bufs { obs, reward, flags, info };
        bufs.check(n)?;
        let env = &mut self.env;
        match (final_obs, final_info, final_flags) {
            (Some(mut fo), Some(mut fi), Some(mut ff)) => {
                if fo.shape() != [n, OBS_DIM] || fi.shape() != [n, INFO_DIM] || ff.shape() != [n, FLAG_DIM] {
                    return Err(PyValueError::new_err("final_obs/final_info/final_flags have the wrong shape"));
                }
                let fin = &mut FinalOut {
                    obs: slice_mut("final_obs", &mut fo)?,
                    info: slice_mut("final_info", &mut fi)?,
                    flags: slice_mut("final_flags", &mut ff)?,
                };
                with_out!(bufs, out, { py.detach(|| env.step(out, Some(fin))).map_err(PyAuvError)? });
            }
            (None, None, None) => {
                with_out!(bufs, out, { py.detach(|| env.step(out, None)).map_err(PyAuvError)? });
            }
            _ => return Err(PyValueError::new_err("pass all of final_obs, final_info, final_flags or none")),
        }
        Ok(())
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
        let r = self.env.trajectory(i).map_err(PyAuvError)?.eval(t);
        Ok([r.p[0], r.p[1], r.v[0], r.v[1], r.a[0], r.a[1], r.j[0], r.j[1]])
    }

    /// The dynamic state (everything but the configuration), as JSON.
    fn snapshot_json(&self) -> String {
        serde_json::to_string(&self.env.snapshot()).unwrap_or_default()
    }

    /// Restores a snapshot taken by `snapshot_json` from a kernel of the same size.
    fn restore_json(&mut self, snapshot: &str) -> PyResult<()> {
        let s: Snapshot = serde_json::from_str(snapshot).map_err(|e| PyAuvError(AuvError::Parse(e.to_string())))?;
        Ok(self.env.restore(s).map_err(PyAuvError)?)
    }

    /// `(config_json, num_envs, autoreset)` for pickling.
    fn __getnewargs__(&self) -> (String, usize, &'static str) {
        let mode = match self.env.autoreset() {
            Autoreset::Disabled => "disabled",
            Autoreset::NextStep => "next_step",
            Autoreset::SameStep => "same_step",
        };
        (self.env.config().to_json(), self.env.len(), mode)
    }

    fn __getstate__(&self) -> String {
        self.snapshot_json()
    }

    fn __setstate__(&mut self, state: &str) -> PyResult<()> {
        self.restore_json(state)
    }
}

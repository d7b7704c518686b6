//! The single env (`num_envs = 1`): `step_single` and `reset_single` return Python objects
//! directly, as `TrackingEnv.step`/`reset` do.

use auv_core::disturbances::ContextSpec;
use auv_core::dynamics::State;
use numpy::PyArray1;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyTuple;

use super::actions::action_pair;
use super::{busy, reset_needed, Episode, Kernel};
use crate::error::PyAuvError;

impl Kernel {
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

    /// `step_single`'s body (see there).
    pub(super) fn single_step<'py>(
        slf: &Bound<'py, Self>,
        action: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyTuple>> {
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

    /// `reset_single`'s body (see there).
    pub(super) fn single_reset<'py>(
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
}

//! `rollout_baseline`: the baseline controller's closed loop on every env in Rust, GIL
//! released, returning the per-step record (no metric: Python computes them from it).

use auv_core::alloc;
use auv_core::batch::RolloutBuffers;
use auv_core::control::ControllerParams;
use auv_core::dynamics::ModelParams;
use auv_core::policy::BaselinePolicy;
use auv_core::task::{FLAG_DIM, FLAG_NAMES};
use auv_core::AuvError;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::Kernel;
use crate::error::PyAuvError;
use crate::signals::SignalCheck;

impl Kernel {
    /// `rollout_baseline`'s body (see there); the gains and the model cross as dicts
    /// (`crate::config::checked`), their errors naming `params.<field>`/`nominal.<field>`.
    pub(super) fn rollout<'py>(
        &mut self,
        py: Python<'py>,
        params: &Bound<'py, PyAny>,
        nominal: Option<&Bound<'py, PyAny>>,
        episodes_per_env: u32,
        seeds: Option<Vec<u64>>,
        record_path: bool,
    ) -> PyResult<(Bound<'py, PyDict>, u64)> {
        let params: ControllerParams = crate::config::checked(params, "params")?;
        let nominal: ModelParams = match nominal {
            Some(m) => crate::config::checked(m, "nominal")?,
            None => ModelParams::PAPER,
        };
        let cfg = self.env.config();
        let policy = BaselinePolicy::new(params, &nominal, cfg.limits, cfg.dt_s).map_err(PyAuvError)?;
        let n = self.env.len();
        let e = episodes_per_env as usize;
        if e == 0 {
            return Err(PyAuvError(AuvError::invalid("episodes_per_env", 0, "must be >= 1")).into());
        }
        if record_path && e > 1 {
            return Err(PyAuvError(AuvError::invalid("episodes_per_env", e, "must be 1 to record the path")).into());
        }
        let k = self.env.max_steps() as usize;
        let sizes = format!("num_envs = {n}, episodes_per_env = {e}, max_steps = {k}");
        let rows = n.checked_mul(e);
        let Some((rows, steps)) = rows.zip(rows.and_then(|r| r.checked_mul(k + 1))) else {
            return Err(PyValueError::new_err(format!("{sizes}: the record would not fit in memory")));
        };
        // three float64 arrays of about `steps` values, and the per-episode ones; refused before
        // any work when they exceed the memory limit (a MemoryError naming the sizes)
        let what = format!("the record of rollout_baseline ({sizes}: 24 bytes per episode and step)");
        let bytes = alloc::bytes_of(3 * steps as u128 + 2 * rows as u128, 8) + (rows * (4 + FLAG_DIM)) as u128;
        alloc::check_budget(&what, bytes).map_err(PyAuvError)?;
        let mut rec = RolloutBuffers::new(n, e, k, record_path).map_err(PyAuvError)?;
        let env = &mut self.env;
        let signals = SignalCheck::new();
        let check = || signals.check();
        let r = py.detach(|| {
            env.rollout_baseline_interruptible(&policy, episodes_per_env, seeds.as_deref(), rec.record(), Some(&check))
        });
        let decisions = signals.result(r)?;
        let RolloutBuffers { pos_error, tau_u, tau_r, length, returns, flags, path } = rec;
        // the arrays take the vectors (no copy); each flag is a view of one (FLAG_DIM, n, E) array
        let dict = PyDict::new(py);
        dict.set_item("pos_error", PyArray1::from_vec(py, pos_error).reshape([n, e, k + 1])?)?;
        dict.set_item("tau_u", PyArray1::from_vec(py, tau_u).reshape([n, e, k])?)?;
        dict.set_item("tau_r", PyArray1::from_vec(py, tau_r).reshape([n, e, k])?)?;
        dict.set_item("length", PyArray1::from_vec(py, length).reshape([n, e])?)?;
        dict.set_item("return", PyArray1::from_vec(py, returns).reshape([n, e])?)?;
        let all = PyArray1::from_vec(py, flags).reshape([FLAG_DIM, n, e])?;
        for (j, name) in FLAG_NAMES.iter().enumerate() {
            dict.set_item(*name, all.get_item(j)?)?;
        }
        if let Some(p) = path {
            dict.set_item("path", PyArray1::from_vec(py, p).reshape([k + 1, 2])?)?;
        }
        Ok((dict, decisions))
    }
}

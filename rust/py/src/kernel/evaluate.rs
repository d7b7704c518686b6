//! `evaluate_baseline`: the baseline controller run on every env in Rust, GIL released.

use auv_core::alloc;
use auv_core::batch::{EVAL_DIM, EVAL_NAMES, TRACE_DIM};
use auv_core::control::ControllerParams;
use auv_core::dynamics::ModelParams;
use auv_core::policy::BaselinePolicy;
use auv_core::AuvError;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::Kernel;
use crate::error::PyAuvError;
use crate::signals::SignalCheck;

impl Kernel {
    /// `evaluate_baseline`'s body (see there); the gains and the model cross as dicts
    /// (`crate::config::checked`), their errors naming `params.<field>`/`nominal.<field>`.
    #[allow(clippy::type_complexity)]
    pub(super) fn evaluate<'py>(
        &mut self,
        py: Python<'py>,
        params: &Bound<'py, PyAny>,
        nominal: Option<&Bound<'py, PyAny>>,
        episodes_per_env: u32,
        seeds: Option<Vec<u64>>,
        record_trace: bool,
    ) -> PyResult<(Bound<'py, PyDict>, Option<Bound<'py, numpy::PyArray4<f64>>>, u64)> {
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
}

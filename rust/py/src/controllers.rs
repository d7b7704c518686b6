//! Bindings of the baseline controllers (`auv_core::control`): the batched policy
//! [`Controller`] behind `auv_gym.controllers.NFTSM`/`NTSMC`, the closed-loop simulator of the
//! paper's protocol (`simulate_closed_loop`), the convergence-time metric and the named
//! parameter presets.
//!
//! The gains, the models and the trajectory cross as Python dicts through the configuration's
//! strict reader (`crate::config::checked`): no JSON text; every error names the argument's
//! dotted path (`params.k1`, `nominal.m_kg`, `trajectory.radius_m`), the value and the
//! allowed range.
//!
//! Protocol of `Controller.predict`: (1) attached, borrow the observation and episode-start
//! arrays read-only and allocate the action array; (2) detached (GIL released), run
//! `PolicyBatch::act`; (3) return the actions.

use std::collections::BTreeMap;

use auv_core::control::{
    convergence_time as core_convergence_time, simulate_interruptible, ControllerMemory, ControllerParams, Trace,
};
use auv_core::dynamics::{ActuatorLimits, Medium, ModelParams, State};
use auv_core::policy::{BaselinePolicy, PolicyBatch, PolicyStats};
use auv_core::task::OBS_DIM;
use auv_core::trajectories::Trajectory;
use auv_core::AuvError;
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{self, contiguous};
use crate::config::{checked, to_py};
use crate::error::PyAuvError;
use crate::signals::SignalCheck;

/// The model argument `root` (`None`: the paper's, SPEC §1), validated.
fn model(obj: Option<&Bound<'_, PyAny>>, root: &str) -> PyResult<ModelParams> {
    match obj {
        None => Ok(ModelParams::PAPER),
        Some(m) => checked(m, root),
    }
}

/// NFTSM or NTSMC (by its parameters) acting on `num_envs` envs from their observations, with
/// one controller memory per env (see `auv_core::policy::PolicyBatch`).
#[pyclass(module = "auv_gym._core")]
pub struct Controller {
    batch: PolicyBatch,
    nominal: ModelParams,
}

#[pymethods]
impl Controller {
    /// `Controller(params, nominal, tau_u_max_n, tau_r_max_nm, dt_s, num_envs)`: `params` the
    /// controller parameters (a dict, every field), `nominal` the model parameters of the law
    /// (a dict; `None` is the paper's model, SPEC §1). Raises `ValueError` naming the field
    /// (`params.k1`, `nominal.m_kg`, `limits.tau_u_max_n`, `dt_s`) for invalid values,
    /// `TypeError` for wrongly typed fields.
    #[new]
    #[pyo3(signature = (params, nominal, tau_u_max_n, tau_r_max_nm, dt_s, num_envs = 1))]
    fn new(
        params: &Bound<'_, PyAny>,
        nominal: Option<&Bound<'_, PyAny>>,
        tau_u_max_n: f64,
        tau_r_max_nm: f64,
        dt_s: f64,
        num_envs: usize,
    ) -> PyResult<Self> {
        let params: ControllerParams = checked(params, "params")?;
        let nominal = model(nominal, "nominal")?;
        let limits = ActuatorLimits { tau_u_max_n, tau_r_max_nm };
        let policy = BaselinePolicy::new(params, &nominal, limits, dt_s).map_err(PyAuvError)?;
        let batch = PolicyBatch::new(policy, num_envs).map_err(PyAuvError)?;
        Ok(Controller { batch, nominal })
    }

    /// Number of envs (memories).
    #[getter]
    fn num_envs(&self) -> usize {
        self.batch.len()
    }

    /// The controller parameters, as a dict.
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.batch.policy().params)
    }

    /// The nominal model parameters, as a dict.
    fn nominal<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.nominal)
    }

    /// `(tau_u_max_n, tau_r_max_nm)`.
    #[getter]
    fn limits(&self) -> (f64, f64) {
        let l = self.batch.policy().limits;
        (l.tau_u_max_n, l.tau_r_max_nm)
    }

    /// Control period, in seconds.
    #[getter]
    fn dt_s(&self) -> f64 {
        self.batch.policy().dt_s
    }

    /// Normalised actions `(num_envs, 2)` float32 for the observations `obs` (`(num_envs,
    /// OBS_DIM)` float32, C-contiguous). Rows where `episode_start` (`(num_envs,)` bool) is
    /// true get a fresh memory before acting. Runs with the GIL released.
    #[pyo3(signature = (obs, episode_start = None))]
    fn predict<'py>(
        &mut self,
        py: Python<'py>,
        obs: PyReadonlyArray2<'py, f32>,
        episode_start: Option<PyReadonlyArray1<'py, bool>>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let n = self.batch.len();
        if obs.shape() != [n, OBS_DIM] {
            return Err(PyValueError::new_err(format!(
                "obs has the wrong shape: expected ({n}, {OBS_DIM}), got {:?}",
                obs.shape()
            )));
        }
        if let Some(es) = &episode_start {
            if es.shape() != [n] {
                return Err(PyValueError::new_err(format!(
                    "episode_start has the wrong shape: expected ({n},), got {:?}",
                    es.shape()
                )));
            }
        }
        let o = contiguous("obs", &obs)?;
        let es = match &episode_start {
            Some(e) => Some(contiguous("episode_start", e)?),
            None => None,
        };
        let out = arrays::try_new::<f32, numpy::Ix2, 2>(py, [n, 2], true)?;
        {
            let mut rw = out.try_readwrite().map_err(|e| PyValueError::new_err(format!("internal: {e}")))?;
            let a = rw.as_slice_mut().map_err(|_| PyValueError::new_err("internal: action buffer"))?;
            let batch = &mut self.batch;
            py.detach(|| batch.act(o, es, a)).map_err(PyAuvError)?;
        }
        Ok(out)
    }

    /// Resets the memories where `mask` (`(num_envs,)` bool) is true; all of them for `None`.
    #[pyo3(signature = (mask = None))]
    fn reset(&mut self, mask: Option<PyReadonlyArray1<'_, bool>>) -> PyResult<()> {
        match &mask {
            None => Ok(self.batch.reset(None).map_err(PyAuvError)?),
            Some(m) => {
                let m = contiguous("mask", m)?;
                Ok(self.batch.reset(Some(m)).map_err(PyAuvError)?)
            }
        }
    }

    /// Changes the number of envs; every memory starts fresh, the counters are kept.
    fn resize(&mut self, num_envs: usize) -> PyResult<()> {
        Ok(self.batch.resize(num_envs).map_err(PyAuvError)?)
    }

    /// The integral `u~_e` (metres) of every memory.
    fn ue_int(&self) -> Vec<f64> {
        self.batch.memories().iter().map(|m| m.ue_int).collect()
    }

    /// Counters since construction or `reset_stats`: `steps` (decisions, rows times calls),
    /// `saturated_u`, `saturated_r`, `saturated_any` (decisions clipped by the actuator
    /// limits) and `guard` (decisions at which the `tau_r` denominator guard engaged).
    fn stats(&self) -> BTreeMap<&'static str, u64> {
        let s = self.batch.stats();
        BTreeMap::from([
            ("steps", s.steps),
            ("saturated_u", s.saturated_u),
            ("saturated_r", s.saturated_r),
            ("saturated_any", s.saturated_any),
            ("guard", s.guard),
        ])
    }

    /// Sets the counters to zero.
    fn reset_stats(&mut self) {
        self.batch.reset_stats();
    }

    /// Constructor arguments for pickling.
    #[allow(clippy::type_complexity)]
    fn __getnewargs__<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>, f64, f64, f64, usize)> {
        let p = self.batch.policy();
        Ok((self.params(py)?, self.nominal(py)?, p.limits.tau_u_max_n, p.limits.tau_r_max_nm, p.dt_s, self.batch.len()))
    }

    /// Memories `(ue_int, guard_count, steps)` per env and the counters, for pickling.
    fn __getstate__(&self) -> (Vec<(f64, u64, u64)>, [u64; 5]) {
        let mem = self.batch.memories().iter().map(|m| (m.ue_int, m.guard_count, m.steps)).collect();
        let s = self.batch.stats();
        (mem, [s.steps, s.saturated_u, s.saturated_r, s.saturated_any, s.guard])
    }

    fn __setstate__(&mut self, state: (Vec<(f64, u64, u64)>, [u64; 5])) -> PyResult<()> {
        let (mem, s) = state;
        let mem: Vec<ControllerMemory> = mem
            .into_iter()
            .map(|(ue_int, guard_count, steps)| ControllerMemory { ue_int, guard_count, steps })
            .collect();
        self.batch.set_memories(&mem).map_err(PyAuvError)?;
        let [steps, saturated_u, saturated_r, saturated_any, guard] = s;
        self.batch.set_stats(PolicyStats { steps, saturated_u, saturated_r, saturated_any, guard });
        Ok(())
    }
}

/// A named NFTSM parameter set (`"paper_case1"`, `"paper_case2"`) as a dict; with `ntsmc`,
/// the NTSMC reading of it (`alpha1 = alpha2 = 0`, SPEC §5).
#[pyfunction]
#[pyo3(signature = (name, ntsmc = false))]
fn controller_preset<'py>(py: Python<'py>, name: &str, ntsmc: bool) -> PyResult<Bound<'py, PyAny>> {
    let p = ControllerParams::preset(name).map_err(PyAuvError)?;
    to_py(py, &if ntsmc { p.ntsmc() } else { p })
}

/// Names accepted by `controller_preset`.
#[pyfunction]
fn controller_preset_names() -> Vec<&'static str> {
    ControllerParams::PRESET_NAMES.to_vec()
}

/// Reads and validates controller parameters (a dict, every field required) and returns them
/// normalised; errors name the fields under `name` (`params.k1`; `auv_gym.controllers` passes
/// `"controller"`).
#[pyfunction]
#[pyo3(signature = (params, name = "params"))]
fn check_controller_params<'py>(
    py: Python<'py>,
    params: &Bound<'py, PyAny>,
    name: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let p: ControllerParams = checked(params, name)?;
    to_py(py, &p)
}

/// Closed-loop run with the SPEC §6 protocol (`auv_core::control::simulate`): the controller
/// `params` (a dict) on the nominal model `nominal` (a dict; None: the paper's) drives the
/// plant `plant` (None: the paper's) along `trajectory` (a dict with its `kind`) from `init`
/// `[x, y, psi, u, v, r]`, with disturbance accelerations `(d_u, d_v, d_r)` and current
/// `(vc_x, vc_y)`, RK4 step `dt_s` for `horizon_s` (both in seconds), optional actuator
/// `limits` `(tau_u_max_n, tau_r_max_nm)`, recording every `record_every`-th step. Returns a dict of float64 arrays (the `Trace`
/// fields: `t, x, y, psi, u, v, r, x_d, y_d, x_e, y_e, u_e, v_e, tau_u, tau_r, s1, s2, u_d,
/// v_d, ve_dot, ue_int, den`) plus `guard_count` (int). Runs with the GIL released.
#[pyfunction]
#[pyo3(signature = (
    params, trajectory, *, plant = None, nominal = None,
    disturbance = (0.0, 0.0, 0.0), current = (0.0, 0.0), init = [0.0; 6], dt_s = 1e-3,
    horizon_s = 20.0, limits = None, record_every = 1
))]
#[allow(clippy::too_many_arguments)]
fn simulate_closed_loop<'py>(
    py: Python<'py>,
    params: &Bound<'py, PyAny>,
    trajectory: &Bound<'py, PyAny>,
    plant: Option<&Bound<'py, PyAny>>,
    nominal: Option<&Bound<'py, PyAny>>,
    disturbance: (f64, f64, f64),
    current: (f64, f64),
    init: [f64; 6],
    dt_s: f64,
    horizon_s: f64,
    limits: Option<(f64, f64)>,
    record_every: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let p: ControllerParams = checked(params, "params")?;
    let traj: Trajectory = checked(trajectory, "trajectory")?;
    let plant = model(plant, "plant")?;
    let nominal = model(nominal, "nominal")?;
    let medium =
        Medium { d_u: disturbance.0, d_v: disturbance.1, d_r: disturbance.2, vc_x: current.0, vc_y: current.1 };
    for (name, v) in
        [("d_u", medium.d_u), ("d_v", medium.d_v), ("d_r", medium.d_r), ("vc_x", current.0), ("vc_y", current.1)]
    {
        if !v.is_finite() {
            return Err(PyAuvError(AuvError::invalid(format!("disturbance.{name}"), v, "must be finite")).into());
        }
    }
    let lim = limits.map(|(tau_u_max_n, tau_r_max_nm)| ActuatorLimits { tau_u_max_n, tau_r_max_nm });
    let init = State::from_array(init);
    let signals = SignalCheck::new();
    let check = || signals.check();
    let r = py.detach(|| {
        simulate_interruptible(
            &plant,
            &nominal,
            &p,
            &traj,
            &medium,
            init,
            dt_s,
            horizon_s,
            lim,
            record_every,
            Some(&check),
        )
    });
    let tr = signals.result(r)?;
    let guard_count = tr.guard_count;
    let Trace {
        t,
        x,
        y,
        psi,
        u,
        v,
        r,
        x_d,
        y_d,
        x_e,
        y_e,
        u_e,
        v_e,
        tau_u,
        tau_r,
        s1,
        s2,
        u_d,
        v_d,
        ve_dot,
        ue_int,
        den,
        ..
    } = tr;
    let d = PyDict::new(py);
    let fields: [(&str, Vec<f64>); Trace::FIELDS] = [
        ("t", t),
        ("x", x),
        ("y", y),
        ("psi", psi),
        ("u", u),
        ("v", v),
        ("r", r),
        ("x_d", x_d),
        ("y_d", y_d),
        ("x_e", x_e),
        ("y_e", y_e),
        ("u_e", u_e),
        ("v_e", v_e),
        ("tau_u", tau_u),
        ("tau_r", tau_r),
        ("s1", s1),
        ("s2", s2),
        ("u_d", u_d),
        ("v_d", v_d),
        ("ve_dot", ve_dot),
        ("ue_int", ue_int),
        ("den", den),
    ];
    // handed over without a copy (the trace may be large)
    for (k, v) in fields {
        d.set_item(k, PyArray1::from_vec(py, v))?;
    }
    d.set_item("guard_count", guard_count)?;
    Ok(d)
}

/// Convergence time of a signal (SPEC §6): the first time after which `|e| < eps` for the rest
/// of the record, interpolated between samples; `None` when the last sample is not below
/// `eps`. `t`, `e`: 1-D float64 arrays (the shorter length is used); `eps > 0`.
#[pyfunction]
fn convergence_time(t: PyReadonlyArray1<'_, f64>, e: PyReadonlyArray1<'_, f64>, eps: f64) -> PyResult<Option<f64>> {
    if !(eps.is_finite() && eps > 0.0) {
        return Err(PyAuvError(AuvError::invalid("eps", eps, "must be finite and > 0")).into());
    }
    let t: Vec<f64> = t.as_array().iter().copied().collect();
    let e: Vec<f64> = e.as_array().iter().copied().collect();
    Ok(core_convergence_time(&t, &e, eps))
}

/// Adds the controller classes and functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Controller>()?;
    m.add_function(wrap_pyfunction!(controller_preset, m)?)?;
    m.add_function(wrap_pyfunction!(controller_preset_names, m)?)?;
    m.add_function(wrap_pyfunction!(check_controller_params, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_closed_loop, m)?)?;
    m.add_function(wrap_pyfunction!(convergence_time, m)?)?;
    Ok(())
}

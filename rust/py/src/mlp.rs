//! Binding of `auv_core::policy::Mlp`: a learned agent's network, evaluated in a fixed order so
//! that its actions are the same bits on every machine (`auv_gym.benchmark.policies` builds it
//! from a stable-baselines3 model).
//!
//! Protocol of `Mlp.act`: (1) attached, borrow the observations read-only and allocate the
//! actions; (2) detached (GIL released), run `Mlp::act`; (3) return the actions.

use auv_core::policy::{Activation, Dense, Mlp as CoreMlp, Normalizer, Squash};
use numpy::{PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::arrays::{self, contiguous};
use crate::error::PyAuvError;

/// A multilayer perceptron policy in double precision with a fixed order of operations
/// (`auv_core::policy::mlp`).
#[pyclass(module = "auv_gym._core", frozen)]
pub struct Mlp {
    inner: CoreMlp,
}

#[pymethods]
impl Mlp {
    /// `Mlp(layers, squash, low, high, norm=None)`: `layers` a list of `(weight, bias,
    /// activation)` with `weight` a float64 `(outputs, inputs)` array (torch's layout), `bias`
    /// float64 `(outputs,)` and `activation` one of `"identity"`, `"tanh"`, `"relu"`; `squash`
    /// `"clip"` or `"tanh"`; `low`, `high` the action bounds; `norm` `(mean, var, epsilon,
    /// clip)`, SB3's VecNormalize statistics. Raises `ValueError` naming the field
    /// (`layers[1].weight`, `norm.var[3]`, `low[0]`) for inconsistent or non-finite values.
    #[new]
    #[pyo3(signature = (layers, squash, low, high, norm = None))]
    #[allow(clippy::type_complexity)]
    fn new(
        layers: Vec<(PyReadonlyArray2<'_, f64>, PyReadonlyArray1<'_, f64>, String)>,
        squash: &str,
        low: [f64; 2],
        high: [f64; 2],
        norm: Option<(PyReadonlyArray1<'_, f64>, PyReadonlyArray1<'_, f64>, f64, f64)>,
    ) -> PyResult<Self> {
        let mut dense = Vec::with_capacity(layers.len());
        for (i, (w, b, act)) in layers.iter().enumerate() {
            let field = format!("layers[{i}]");
            let act = Activation::parse(&format!("{field}.activation"), act).map_err(PyAuvError)?;
            let [n_out, n_in] = [w.shape()[0], w.shape()[1]];
            if b.shape()[0] != n_out {
                return Err(PyAuvError(auv_core::AuvError::invalid(
                    format!("{field}.bias"),
                    b.shape()[0],
                    format!("must have {n_out} values, the weight's rows"),
                ))
                .into());
            }
            let w = contiguous(&format!("{field}.weight"), w)?;
            let b = contiguous(&format!("{field}.bias"), b)?;
            dense.push(Dense::new(&field, w, b, n_in, act).map_err(PyAuvError)?);
        }
        let norm = match &norm {
            None => None,
            Some((mean, var, eps, clip)) => Some(
                Normalizer::new("norm", contiguous("norm.mean", mean)?, contiguous("norm.var", var)?, *eps, *clip)
                    .map_err(PyAuvError)?,
            ),
        };
        let squash = Squash::parse("squash", squash).map_err(PyAuvError)?;
        Ok(Mlp { inner: CoreMlp::new(norm, dense, squash, low, high).map_err(PyAuvError)? })
    }

    /// Observation width.
    #[getter]
    fn obs_dim(&self) -> usize {
        self.inner.obs_dim()
    }

    /// `(inputs, outputs)` of every layer.
    fn shape(&self) -> Vec<(usize, usize)> {
        self.inner.layers().iter().map(|l| (l.n_in(), l.n_out())).collect()
    }

    /// The actions `(n, 2)` float32 for the observations `obs` (`(n, obs_dim)` float32,
    /// C-contiguous). Raises `ValueError` for a wrong shape, a non-finite observation
    /// (`obs[i][k]`) or a non-finite action (`action[i][c]`). Runs with the GIL released.
    fn act<'py>(&self, py: Python<'py>, obs: PyReadonlyArray2<'py, f32>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let d = self.inner.obs_dim();
        let n = obs.shape()[0];
        if obs.shape()[1] != d {
            return Err(PyValueError::new_err(format!(
                "obs has the wrong shape: expected (n, {d}), got {:?}",
                obs.shape()
            )));
        }
        let o = contiguous("obs", &obs)?;
        let out = arrays::try_new::<f32, numpy::Ix2, 2>(py, [n, 2], true)?;
        {
            let mut rw = out.try_readwrite().map_err(|e| PyValueError::new_err(format!("internal: {e}")))?;
            let a = rw.as_slice_mut().map_err(|_| PyValueError::new_err("internal: action buffer"))?;
            let inner = &self.inner;
            py.detach(|| inner.act(o, a)).map_err(PyAuvError)?;
        }
        Ok(out)
    }
}

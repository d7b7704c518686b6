//! The output arrays of the kernel's calls: the recycled sets of `step_fresh`, the single
//! env's outputs, the borrowed arrays of the column calls, and their shape checks.

use auv_core::batch::{SoaFinalOut, SoaOut};
use auv_core::task::{FLAG_DIM, INFO_DIM};
use numpy::{PyArray1, PyArray2, PyReadwriteArray1, PyReadwriteArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays;

/// How many output sets `step_fresh` keeps for reuse.
pub(super) const FRESH_RING: usize = 4;

/// One set of `step_fresh` outputs.
pub(super) struct FreshSet {
    pub(super) obs: Py<PyArray2<f32>>,
    pub(super) reward: Py<PyArray1<f64>>,
    pub(super) flags: [Py<PyArray1<bool>>; FLAG_DIM],
    pub(super) info: [Py<PyArray1<f64>>; INFO_DIM],
}

impl FreshSet {
    pub(super) fn new(py: Python<'_>, n: usize, od: usize) -> PyResult<Self> {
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
    pub(super) fn unused(&self, _py: Python<'_>) -> bool {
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
pub(super) struct One {
    pub(super) obs: Vec<f32>,
    pub(super) reward: [f64; 1],
    pub(super) flags: [bool; FLAG_DIM],
    pub(super) info: [f64; INFO_DIM],
}

impl One {
    pub(super) fn new(od: usize) -> Self {
        One { obs: vec![0.0; od], reward: [0.0], flags: [false; FLAG_DIM], info: [0.0; INFO_DIM] }
    }

    pub(super) fn out(&mut self) -> SoaOut<'_> {
        SoaOut { obs: &mut self.obs, reward: &mut self.reward, flags: &mut self.flags, info: &mut self.info }
    }
}

pub(super) fn shape_err(what: &str, expected: String, got: &[usize]) -> PyErr {
    PyValueError::new_err(format!("{what} has the wrong shape: expected {expected}, got {got:?}"))
}

pub(super) fn slice_mut<'a, T: numpy::Element, D: numpy::ndarray::Dimension>(
    what: &str,
    a: &'a mut numpy::PyReadwriteArray<'_, T, D>,
) -> PyResult<&'a mut [T]> {
    a.as_slice_mut().map_err(|_| PyValueError::new_err(format!("{what} must be a C-contiguous array")))
}

/// The keys of the single env's info dict (values replaced at each step).
pub(super) fn info_template(py: Python<'_>) -> PyResult<Py<PyDict>> {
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
pub(super) struct Bufs<'py> {
    pub(super) obs: PyReadwriteArray2<'py, f32>,
    pub(super) reward: PyReadwriteArray1<'py, f64>,
    pub(super) flags: PyReadwriteArray2<'py, bool>,
    pub(super) info: PyReadwriteArray2<'py, f64>,
}

impl<'py> Bufs<'py> {
    /// Checks the shapes: `(n, od)`, `(n,)`, `(4, n)`, `(6, n)`.
    pub(super) fn check(&self, n: usize, od: usize) -> PyResult<()> {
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
pub(super) struct FinalBufs<'py> {
    obs: PyReadwriteArray2<'py, f32>,
    flags: PyReadwriteArray2<'py, bool>,
    info: PyReadwriteArray2<'py, f64>,
}

impl<'py> FinalBufs<'py> {
    /// All three arrays, with the shapes of the outputs (`(n, od)`, `(4, n)`, `(6, n)`), or none.
    pub(super) fn new(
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

    pub(super) fn out(&mut self) -> PyResult<SoaFinalOut<'_>> {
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
        let $out = &mut auv_core::batch::SoaOut {
            obs: slice_mut("obs", &mut b.obs)?,
            reward: slice_mut("reward", &mut b.reward)?,
            flags: slice_mut("flags", &mut b.flags)?,
            info: slice_mut("info", &mut b.info)?,
        };
        $body
    }};
}

pub(super) use with_out;

//! `step_fresh`: a step into new arrays (recycled when nobody holds them any more).

use auv_core::batch::ColumnOut;
use auv_core::task::{FLAG_DIM, INFO_DIM};
use numpy::{PyArray1, PyArrayMethods, PyReadwriteArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyTuple;

use super::buffers::{FinalBufs, FreshSet, FRESH_RING};
use super::Kernel;
use crate::error::PyAuvError;

impl Kernel {
    /// `step_fresh`'s body (see there).
    pub(super) fn fresh_step<'py>(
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
}

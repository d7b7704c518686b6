//! Reading actions: a batch's `(n, 2)` array into the kernel's buffer, and the single env's
//! `(2,)` action (directly, or through the action parser).

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;

use super::buffers::shape_err;
use super::Kernel;

/// Reads a 1-D float32/float64 array of two elements; `None` for anything else (the caller
/// then validates and converts in Python, with the documented errors).
pub(super) fn action_pair(action: &Bound<'_, PyAny>) -> Option<[f64; 2]> {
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
    pub(super) fn load_actions(&mut self, actions: &Bound<'_, PyAny>) -> PyResult<()> {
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
}

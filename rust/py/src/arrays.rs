//! New NumPy arrays whose allocation can fail: rust-numpy's constructors (`PyArray::zeros`,
//! `PyArray::new`, `from_slice`) panic when NumPy returns NULL (no memory), which would reach
//! Python as a `PanicException`. These raise NumPy's `MemoryError` instead.
//! And [`contiguous`], a read-only array's elements as a slice, or a `ValueError`.

use std::ffi::c_int;

use numpy::npyffi::npy_intp;
use numpy::{Element, PyArray, PyArrayDescrMethods, PY_ARRAY_API};
use pyo3::exceptions::PyMemoryError;
use pyo3::prelude::*;

/// A new C-ordered array of shape `dims` (`D` must have `N` dimensions): zero-filled with
/// `zeroed`, else uninitialised (the caller writes every element before handing it out).
///
/// # Errors
/// `MemoryError` when NumPy cannot allocate it.
pub fn try_new<'py, T: Element, D: numpy::ndarray::Dimension, const N: usize>(
    py: Python<'py>,
    dims: [usize; N],
    zeroed: bool,
) -> PyResult<Bound<'py, PyArray<T, D>>> {
    if D::NDIM != Some(N) {
        return Err(pyo3::exceptions::PyValueError::new_err("internal: array dimensionality"));
    }
    let mut d: [npy_intp; N] = [0; N];
    for (o, &i) in d.iter_mut().zip(&dims) {
        *o = npy_intp::try_from(i).map_err(|_| PyMemoryError::new_err(format!("array of shape {dims:?}")))?;
    }
    let descr = T::get_dtype(py).into_dtype_ptr();
    let nd = c_int::try_from(N).unwrap_or(c_int::MAX);
    // SAFETY: `d` holds `N` dimensions, `descr` is a new reference the call steals; the call
    // returns a new reference or NULL with an exception set.
    let ptr = unsafe {
        if zeroed {
            PY_ARRAY_API.PyArray_Zeros(py, nd, d.as_mut_ptr(), descr, 0)
        } else {
            PY_ARRAY_API.PyArray_Empty(py, nd, d.as_mut_ptr(), descr, 0)
        }
    };
    // SAFETY: as above; the object is an array of element type `T` with `N = D::NDIM`
    // dimensions (checked above).
    let any = unsafe { Bound::from_owned_ptr_or_err(py, ptr) }?;
    Ok(unsafe { any.cast_into_unchecked() })
}

/// The elements of the read-only array `a` as a slice, or a `ValueError` saying that `what`
/// must be C-contiguous.
pub fn contiguous<'a, T: Element, D: numpy::ndarray::Dimension>(
    what: &str,
    a: &'a numpy::PyReadonlyArray<'_, T, D>,
) -> PyResult<&'a [T]> {
    a.as_slice().map_err(|_| pyo3::exceptions::PyValueError::new_err(format!("{what} must be a C-contiguous array")))
}

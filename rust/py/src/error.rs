//! The only conversion from `auv_core`'s error enum to Python exceptions.

use auv_core::AuvError;
use pyo3::exceptions::{PyKeyboardInterrupt, PyMemoryError, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::PyErr;

/// Wraps [`AuvError`] so it can be converted with `?` in binding code.
pub struct PyAuvError(pub AuvError);

impl From<AuvError> for PyAuvError {
    fn from(e: AuvError) -> Self {
        PyAuvError(e)
    }
}

impl From<PyAuvError> for PyErr {
    fn from(e: PyAuvError) -> PyErr {
        match &e.0 {
            AuvError::InvalidConfig { field, value, reason } => {
                PyValueError::new_err(format!("invalid {field} = {value}: {reason}"))
            }
            AuvError::ShapeMismatch { what, expected, got } => {
                PyValueError::new_err(format!("{what} has the wrong shape: expected {expected}, got {got}"))
            }
            AuvError::NonFinite { quantity, env_index, value } => PyValueError::new_err(format!(
                "{quantity} of env {env_index} is {value}; actions must be finite (check the policy output for NaN/inf)"
            )),
            AuvError::OutOfMemory { .. } => PyMemoryError::new_err(e.0.to_string()),
            // reached only when the interrupt check asked to stop without a Python error to
            // raise (the bindings raise the signal handler's exception instead)
            AuvError::Interrupted => PyKeyboardInterrupt::new_err("interrupted"),
            AuvError::Poisoned(_) => PyRuntimeError::new_err(e.0.to_string()),
            AuvError::Parse(msg) => {
                if msg.starts_with("invalid type") {
                    PyTypeError::new_err(format!("configuration: {msg}"))
                } else {
                    PyValueError::new_err(format!("configuration: {msg}"))
                }
            }
        }
    }
}

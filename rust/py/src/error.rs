//! The only conversion from `auv_core`'s error enum to Python exceptions.

use auv_core::error::readable;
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
                PyValueError::new_err(format!("invalid {field} = {}: {}", readable(value), readable(reason)))
            }
            AuvError::ShapeMismatch { what, expected, got } => {
                PyValueError::new_err(format!("{what} has the wrong shape: expected {expected}, got {got}"))
            }
            AuvError::NonFinite { quantity, env_index, value } => {
                let value = readable(&value.to_string());
                PyValueError::new_err(if quantity.starts_with("action") {
                    format!(
                        "{quantity} of env {env_index} is {value}; actions must be finite (check the policy output \
                         for NaN/inf)"
                    )
                } else {
                    // an observation, a state, a controller's memory or command: name it, not the actions
                    format!("{quantity} of env {env_index} is {value}: it must be finite")
                })
            }
            AuvError::OutOfMemory { .. } => PyMemoryError::new_err(e.0.to_string()),
            // reached only when the interrupt check asked to stop without a Python error to
            // raise (the bindings raise the signal handler's exception instead)
            AuvError::Interrupted => PyKeyboardInterrupt::new_err("interrupted"),
            AuvError::Poisoned(_) => PyRuntimeError::new_err(e.0.to_string()),
            AuvError::Parse(msg) => {
                let msg = readable(msg);
                if msg.starts_with("invalid type") {
                    PyTypeError::new_err(format!("configuration: {msg}"))
                } else {
                    PyValueError::new_err(format!("configuration: {msg}"))
                }
            }
        }
    }
}

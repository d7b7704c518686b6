//! Bindings of the baseline controllers (`auv_core::control`). Placeholder: being written.

use pyo3::prelude::*;

/// Adds the controller classes and functions to the module.
pub fn register(_m: &Bound<'_, PyModule>) -> PyResult<()> {
    Ok(())
}

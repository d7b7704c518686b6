//! Ctrl-C in long calls: the computation runs detached (GIL released) and calls
//! [`SignalCheck::check`] about every `auv_core::batch::POLL_INTERVAL`; that attaches, runs
//! Python's signal handlers (`PyErr_CheckSignals`, main thread only) and, when one raises
//! (`KeyboardInterrupt` for SIGINT), keeps the exception and tells the computation to stop.
//! The binding then raises that exception instead of returning results.

use std::sync::Mutex;

use auv_core::AuvError;
use pyo3::prelude::*;

use crate::error::PyAuvError;

/// The interrupt check of one call, holding the exception a signal handler raised.
pub struct SignalCheck {
    raised: Mutex<Option<PyErr>>,
}

impl SignalCheck {
    pub fn new() -> Self {
        SignalCheck { raised: Mutex::new(None) }
    }

    /// Runs the pending signal handlers; true (stop) when one raised.
    pub fn check(&self) -> bool {
        match Python::attach(|py| py.check_signals()) {
            Ok(()) => false,
            Err(e) => {
                if let Ok(mut r) = self.raised.lock() {
                    r.get_or_insert(e);
                }
                true
            }
        }
    }

    /// The call's result: the handler's exception for [`AuvError::Interrupted`], the mapped
    /// error otherwise.
    pub fn result<T>(self, r: Result<T, AuvError>) -> PyResult<T> {
        match r {
            Ok(v) => Ok(v),
            Err(AuvError::Interrupted) => {
                let raised = self.raised.into_inner().ok().flatten();
                Err(raised.unwrap_or_else(|| PyAuvError(AuvError::Interrupted).into()))
            }
            Err(e) => Err(PyAuvError(e).into()),
        }
    }
}

//! `auv_gym._core`: PyO3 bindings of `auv_core`. Only conversion, validation, error mapping
//! and GIL handling live here; every equation is in `auv_core`.

mod arrays;
mod config;
mod controllers;
mod error;
mod kernel;
mod mlp;
mod signals;

use pyo3::prelude::*;

/// The reference point `[x_d, y_d, x_d', y_d', x_d'', y_d'', x_d''', y_d''']` of a trajectory
/// (a dict with its `kind`, read as `crate::config::checked`; errors name `trajectory.<field>`)
/// at the times `t`.
#[pyfunction]
fn eval_trajectory(trajectory: &Bound<'_, PyAny>, t: Vec<f64>) -> PyResult<Vec<[f64; 8]>> {
    let traj: auv_core::trajectories::Trajectory = config::checked(trajectory, "trajectory")?;
    Ok(t.iter()
        .map(|&t| {
            let r = traj.eval(t);
            [r.p[0], r.p[1], r.v[0], r.v[1], r.a[0], r.a[1], r.j[0], r.j[1]]
        })
        .collect())
}

/// Loads rust-numpy's two lazily imported capsules (NumPy's array API and the shared borrow
/// checker) at import. Loaded on first use instead, they would be imported from inside some
/// later call, and a `KeyboardInterrupt` pending at that moment fails the import, which
/// rust-numpy turns into a panic (`PanicException: Failed to access NumPy array API
/// capsule`). Here the imports run fallibly first, so a failure is the import's own error.
fn init_numpy(py: Python<'_>) -> PyResult<()> {
    py.import("numpy")?;
    py.check_signals()?;
    let loaded = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        // the array API (type objects, constructors), then the borrow checker
        use numpy::PyArrayMethods;
        let a = numpy::PyArray1::<f64>::zeros(py, 1, false);
        a.try_readwrite().is_ok()
    }));
    match loaded {
        Ok(true) => Ok(()),
        _ => Err(pyo3::exceptions::PyImportError::new_err(
            "auv_gym._core: NumPy's C API could not be loaded (interrupted?); import again",
        )),
    }
}

#[pymodule(gil_used = false)]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    init_numpy(m.py())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("OBS_DIM", auv_core::task::OBS_DIM)?;
    m.add("OBS_NAMES", auv_core::task::OBS_NAMES.to_vec())?;
    m.add("EXT_NAMES", auv_core::task::EXT_NAMES.to_vec())?;
    m.add("INT_NAMES", auv_core::task::INT_NAMES.to_vec())?;
    m.add("INFO_NAMES", auv_core::task::INFO_NAMES.to_vec())?;
    m.add("FLAG_NAMES", auv_core::task::FLAG_NAMES.to_vec())?;
    m.add("CONTEXT_DIM", auv_core::disturbances::CONTEXT_DIM)?;
    m.add("CONTEXT_NAMES", auv_core::disturbances::CONTEXT_NAMES.to_vec())?;
    m.add("PARALLEL_MIN_ENVS", auv_core::parallel::PARALLEL_MIN_ENVS)?;
    config::register(m)?;
    m.add_function(wrap_pyfunction!(eval_trajectory, m)?)?;
    m.add_class::<kernel::Kernel>()?;
    controllers::register(m)?;
    m.add_class::<mlp::Mlp>()?;
    Ok(())
}

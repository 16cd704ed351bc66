//! Python bindings of cdpr-guard.
#![forbid(unsafe_code)]
use pyo3::prelude::*;

/// The native module `cdpr_guard._native`.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}

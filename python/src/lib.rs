//! Python bindings of cdpr-guard: the robot model, the wrench-exertion capability (WEC),
//! and both recovery planners, as the native module `cdpr_guard._native`.
//!
//! Python stays off the real-time path: these bindings are for analysis, plots and tooling.
//! numpy arrays go in and out (float64, shapes checked, C or Fortran order), every Rust
//! error family maps to its own Python exception class (see [`errors`]), long computations
//! run with the GIL released, and no Rust panic crosses the boundary.
#![forbid(unsafe_code)]

use pyo3::prelude::*;

pub mod adapters;
mod convert;
mod ellipse;
pub mod errors;
mod linear;
mod robot;
mod sim;
mod wec;

/// The native module `cdpr_guard._native`.
#[pymodule]
pub fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    errors::register(m)?;
    m.add_class::<robot::Robot>()?;
    wec::register(m)?;
    ellipse::register(m)?;
    linear::register(m)?;
    Ok(())
}

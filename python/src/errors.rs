//! The exception hierarchy of `cdpr_guard`: one Python class per Rust error family.
//!
//! ```text
//! CdprGuardError
//!  +-- ArgumentError         bad input caught at the binding boundary
//!  |    +-- ShapeError       wrong number of dimensions or wrong length
//!  |    +-- DtypeError       not float64 / not array-like / wrong Python type
//!  |    +-- NonFiniteError   NaN or infinity where a finite number is required
//!  +-- ConfigError           cdpr_model::ConfigError (robot description)
//!  +-- ModelError            cdpr_model errors (kinematics, simulator)
//!  +-- WecError              wec_zonotope errors
//!  +-- PlanError             recovery_ellipse errors
//!  +-- RecoveryError         recovery_linear errors
//!  +-- LogError              flight-record reading (raised by the Python layer)
//!  +-- InternalError         a Rust panic caught at the boundary (a bug: please report)
//! ```
//! Every `ArgumentError` carries `args == (message, argument, expected, got)`.

use pyo3::create_exception;
use pyo3::prelude::*;

create_exception!(
    cdpr_guard,
    CdprGuardError,
    pyo3::exceptions::PyException,
    "Base class of every error raised by cdpr_guard."
);
create_exception!(
    cdpr_guard,
    ArgumentError,
    CdprGuardError,
    "Bad argument caught at the binding boundary; args = (message, argument, expected, got)."
);
create_exception!(
    cdpr_guard,
    ShapeError,
    ArgumentError,
    "An array argument has the wrong number of dimensions or the wrong length."
);
create_exception!(
    cdpr_guard,
    DtypeError,
    ArgumentError,
    "An argument is not float64 / not array-like / of the wrong Python type."
);
create_exception!(
    cdpr_guard,
    NonFiniteError,
    ArgumentError,
    "An argument holds NaN or infinity where a finite number is required."
);
create_exception!(
    cdpr_guard,
    ConfigError,
    CdprGuardError,
    "The robot description (TOML) is invalid or cannot be read."
);
create_exception!(
    cdpr_guard,
    ModelError,
    CdprGuardError,
    "The robot model rejected an input (kinematics, dynamics, simulator)."
);
create_exception!(
    cdpr_guard,
    WecError,
    CdprGuardError,
    "The wrench-exertion-capability / zonotope code rejected an input."
);
create_exception!(
    cdpr_guard,
    PlanError,
    CdprGuardError,
    "The elliptical recovery planner rejected an input."
);
create_exception!(
    cdpr_guard,
    RecoveryError,
    CdprGuardError,
    "The linear recovery rejected an input."
);
create_exception!(
    cdpr_guard,
    LogError,
    CdprGuardError,
    "A flight record (MCAP) cannot be read."
);
create_exception!(
    cdpr_guard,
    InternalError,
    CdprGuardError,
    "A Rust panic was caught at the boundary: a bug in cdpr-guard, please report it."
);

/// Which argument check failed (selects the exception class).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum ArgKind {
    /// Wrong number of dimensions or length.
    Shape,
    /// Wrong dtype or Python type.
    Dtype,
    /// NaN / infinity.
    NonFinite,
    /// Other bad value (unknown option string, out of range index).
    Value,
}

/// Build the typed argument error `(message, argument, expected, got)`.
pub(crate) fn arg_err(kind: ArgKind, argument: &str, expected: &str, got: &str) -> PyErr {
    let msg = format!("argument `{argument}`: expected {expected}, got {got}");
    let args = (
        msg,
        argument.to_owned(),
        expected.to_owned(),
        got.to_owned(),
    );
    match kind {
        ArgKind::Shape => ShapeError::new_err(args),
        ArgKind::Dtype => DtypeError::new_err(args),
        ArgKind::NonFinite => NonFiniteError::new_err(args),
        ArgKind::Value => ArgumentError::new_err(args),
    }
}

/// Run `f`, turning a Rust panic into `InternalError` so no panic crosses into Python.
pub(crate) fn no_panic<T>(f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| (*s).to_owned())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic payload".to_owned());
            Err(InternalError::new_err(format!("Rust panic caught: {what}")))
        }
    }
}

/// Run a pure-Rust computation with the GIL released, and without letting a panic escape.
pub(crate) fn detached<T: Send>(py: Python<'_>, f: impl FnOnce() -> T + Send) -> PyResult<T> {
    py.detach(|| {
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).map_err(|payload| {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| (*s).to_owned())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic payload".to_owned());
            format!("Rust panic caught: {what}")
        })
    })
    .map_err(InternalError::new_err)
}

/// Register every exception class on the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("CdprGuardError", py.get_type::<CdprGuardError>())?;
    m.add("ArgumentError", py.get_type::<ArgumentError>())?;
    m.add("ShapeError", py.get_type::<ShapeError>())?;
    m.add("DtypeError", py.get_type::<DtypeError>())?;
    m.add("NonFiniteError", py.get_type::<NonFiniteError>())?;
    m.add("ConfigError", py.get_type::<ConfigError>())?;
    m.add("ModelError", py.get_type::<ModelError>())?;
    m.add("WecError", py.get_type::<WecError>())?;
    m.add("PlanError", py.get_type::<PlanError>())?;
    m.add("RecoveryError", py.get_type::<RecoveryError>())?;
    m.add("LogError", py.get_type::<LogError>())?;
    m.add("InternalError", py.get_type::<InternalError>())?;
    Ok(())
}

//! WEC, capacity margin, wrench zonotope and tension distribution (wec-zonotope).

use std::cell::RefCell;

use nalgebra::DMatrix;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use wec_zonotope::{
    ClarabelWec, DirectWec, DistributionMethod, DistributionStatus, MarginStatus,
    TensionDistributor, TensionStatus, WecSolver, WecStatus, WrenchZonotope, ZonotopeStatus,
};

use crate::convert::{array1, array2, matrix, scalar_or_vector, vector};
use crate::errors::{ArgKind, WecError as PyWecError, arg_err, detached};

/// Map a wec-zonotope error to `WecError(message)`.
pub(crate) fn wec_err(e: &wec_zonotope::WecError) -> PyErr {
    PyWecError::new_err(e.to_string())
}

/// Per-thread workspaces, one per (n, m): repeated calls from Python reuse them (no allocation
/// after the first call of a size).
type Cache<S> = RefCell<Vec<((usize, usize), S)>>;

thread_local! {
    /// Zonotope workspaces (hyperplane method, margin, membership, H-representation).
    static ZONOTOPES: Cache<WrenchZonotope> = const { RefCell::new(Vec::new()) };
    /// Facet-walk workspaces (`method="facet_walk"`).
    static WALKERS: Cache<DirectWec> = const { RefCell::new(Vec::new()) };
}

/// Run `f` on this thread's cached workspace for (n, m) in `cache`, made by `make` once.
fn with_cached<S: 'static, T>(
    cache: &'static std::thread::LocalKey<Cache<S>>,
    n: usize,
    m: usize,
    make: impl FnOnce(usize, usize) -> Result<S, wec_zonotope::WecError>,
    f: impl FnOnce(&mut S) -> Result<T, wec_zonotope::WecError>,
) -> Result<T, wec_zonotope::WecError> {
    cache.with(|cell| {
        let mut cache = cell.borrow_mut();
        let idx = match cache.iter().position(|(k, _)| *k == (n, m)) {
            Some(i) => i,
            None => {
                cache.push(((n, m), make(n, m)?));
                cache.len() - 1
            }
        };
        f(&mut cache[idx].1)
    })
}

/// Run `f` on the cached zonotope workspace for (n, m).
pub(crate) fn with_zonotope<T>(
    n: usize,
    m: usize,
    f: impl FnOnce(&mut WrenchZonotope) -> Result<T, wec_zonotope::WecError>,
) -> Result<T, wec_zonotope::WecError> {
    with_cached(&ZONOTOPES, n, m, WrenchZonotope::new, f)
}

/// The common problem data of every call: S (n x m), bounds and external wrench.
pub(crate) struct Problem {
    pub(crate) s: DMatrix<f64>,
    pub(crate) tau_min: Vec<f64>,
    pub(crate) tau_max: Vec<f64>,
    pub(crate) w_ext: Option<Vec<f64>>,
}

impl Problem {
    pub(crate) fn read(
        structure_matrix: &Bound<'_, PyAny>,
        tau_min: &Bound<'_, PyAny>,
        tau_max: &Bound<'_, PyAny>,
        external_wrench: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let s = matrix(structure_matrix, "structure_matrix", None, None)?;
        let (n, m) = s.shape();
        let tau_min = scalar_or_vector(tau_min, "tau_min", m)?;
        let tau_max = scalar_or_vector(tau_max, "tau_max", m)?;
        let w_ext = external_wrench
            .map(|w| vector(w, "external_wrench", Some(n)))
            .transpose()?;
        Ok(Self {
            s,
            tau_min,
            tau_max,
            w_ext,
        })
    }
    fn n(&self) -> usize {
        self.s.nrows()
    }
    fn m(&self) -> usize {
        self.s.ncols()
    }
}

fn zonotope_status(s: ZonotopeStatus) -> (&'static str, Option<usize>) {
    match s {
        ZonotopeStatus::NotComputed => ("not_computed", None),
        ZonotopeStatus::FullDimensional => ("full_dimensional", None),
        ZonotopeStatus::Degenerate { rank } => ("degenerate", Some(rank)),
        _ => ("unknown", None),
    }
}

/// Result of [`wec`]: exertable wrenches along `direction` are `lambda * direction` for
/// `lambda_min <= lambda <= lambda_max` (N or N m for a unit direction).
#[pyclass(frozen, get_all, module = "cdpr_guard", name = "WecResult")]
pub struct PyWecResult {
    /// "feasible", "origin_outside" or "infeasible".
    pub status: &'static str,
    /// Largest lambda (eq. 3.14).
    pub lambda_max: f64,
    /// Smallest lambda.
    pub lambda_min: f64,
    /// Tensions exerting lambda_max * d (N, shape (m,)).
    pub tau_at_max: Py<PyArray1<f64>>,
    /// Tensions exerting lambda_min * d (N, shape (m,)).
    pub tau_at_min: Py<PyArray1<f64>>,
    /// "found", "not_found" (tension configuration at the extremes).
    pub tensions: &'static str,
    /// "full_dimensional" or "degenerate" ("lp" method: "full_dimensional" as reported by the LP).
    pub zonotope: &'static str,
    /// Active half-space index at lambda_max (hyperplane method), else None.
    pub face_max: Option<usize>,
    /// Active half-space index at lambda_min.
    pub face_min: Option<usize>,
}

#[pymethods]
impl PyWecResult {
    fn __repr__(&self) -> String {
        format!(
            "WecResult(status={:?}, lambda_min={}, lambda_max={}, tensions={:?})",
            self.status, self.lambda_min, self.lambda_max, self.tensions
        )
    }
}

/// Wrench Exertion Capability along `direction` (thesis 3.12-3.17); see the stub for details.
#[pyfunction]
#[pyo3(signature = (structure_matrix, tau_min, tau_max, direction, external_wrench = None, method = "hyperplane"))]
pub fn wec<'py>(
    py: Python<'py>,
    structure_matrix: &Bound<'py, PyAny>,
    tau_min: &Bound<'py, PyAny>,
    tau_max: &Bound<'py, PyAny>,
    direction: &Bound<'py, PyAny>,
    external_wrench: Option<&Bound<'py, PyAny>>,
    method: &str,
) -> PyResult<PyWecResult> {
    let p = Problem::read(structure_matrix, tau_min, tau_max, external_wrench)?;
    let d = vector(direction, "direction", Some(p.n()))?;
    let (n, m) = (p.n(), p.m());
    let mut hi = vec![0.0; m];
    let mut lo = vec![0.0; m];
    let mut solve = |w: &mut dyn WecSolver| {
        w.solve_wec(
            p.s.as_view(),
            &p.tau_min,
            &p.tau_max,
            p.w_ext.as_deref(),
            &d,
            &mut hi,
            &mut lo,
        )
    };
    let res = match method {
        "hyperplane" => {
            crate::errors::no_panic(|| with_zonotope(n, m, |z| solve(z)).map_err(|e| wec_err(&e)))?
        }
        "facet_walk" => crate::errors::no_panic(|| {
            with_cached(&WALKERS, n, m, DirectWec::new, |w| solve(w)).map_err(|e| wec_err(&e))
        })?,
        "lp" => detached(py, || {
            ClarabelWec::new(n, m).and_then(|mut s| solve(&mut s))
        })?
        .map_err(|e| wec_err(&e))?,
        other => {
            return Err(arg_err(
                ArgKind::Value,
                "method",
                "\"hyperplane\", \"facet_walk\" or \"lp\"",
                &format!("{other:?}"),
            ));
        }
    };
    let status = match res.status {
        WecStatus::Feasible => "feasible",
        WecStatus::OriginOutside => "origin_outside",
        WecStatus::Infeasible => "infeasible",
        _ => "unknown",
    };
    let tensions = match res.tensions {
        TensionStatus::Found => "found",
        TensionStatus::NotFound => "not_found",
        TensionStatus::NotRequested => "not_requested",
        _ => "unknown",
    };
    Ok(PyWecResult {
        status,
        lambda_max: res.lambda_max,
        lambda_min: res.lambda_min,
        tau_at_max: array1(py, hi).unbind(),
        tau_at_min: array1(py, lo).unbind(),
        tensions,
        zonotope: zonotope_status(res.zonotope).0,
        face_max: res.face_max,
        face_min: res.face_min,
    })
}

/// Result of [`capacity_margin`].
#[pyclass(frozen, get_all, module = "cdpr_guard", name = "MarginResult")]
pub struct PyMarginResult {
    /// "inside", "outside" or "degenerate".
    pub status: &'static str,
    /// Signed distance to the boundary (N / N m; 0 when degenerate).
    pub margin: f64,
    /// Active half-space index, if any.
    pub face: Option<usize>,
    /// Whether the required wrench is exertable with bounded tensions.
    pub feasible: bool,
}

#[pymethods]
impl PyMarginResult {
    fn __repr__(&self) -> String {
        format!(
            "MarginResult(status={:?}, margin={}, feasible={})",
            self.status,
            self.margin,
            if self.feasible { "True" } else { "False" }
        )
    }
}

/// Capacity margin of `required_wrench` (None = origin) in the available wrench set.
#[pyfunction]
#[pyo3(signature = (structure_matrix, tau_min, tau_max, required_wrench = None, external_wrench = None, mask = None))]
pub fn capacity_margin<'py>(
    structure_matrix: &Bound<'py, PyAny>,
    tau_min: &Bound<'py, PyAny>,
    tau_max: &Bound<'py, PyAny>,
    required_wrench: Option<&Bound<'py, PyAny>>,
    external_wrench: Option<&Bound<'py, PyAny>>,
    mask: Option<Vec<bool>>,
) -> PyResult<PyMarginResult> {
    let p = Problem::read(structure_matrix, tau_min, tau_max, external_wrench)?;
    let (n, m) = (p.n(), p.m());
    let w_req = required_wrench
        .map(|w| vector(w, "required_wrench", Some(n)))
        .transpose()?;
    let mask = mask.unwrap_or_else(|| vec![true; n]);
    if mask.len() != n {
        return Err(arg_err(
            ArgKind::Shape,
            "mask",
            &format!("{n} booleans"),
            &format!("{} booleans", mask.len()),
        ));
    }
    let (res, contains) = crate::errors::no_panic(|| {
        with_zonotope(n, m, |z| {
            z.compute(p.s.as_view(), &p.tau_min, &p.tau_max, p.w_ext.as_deref())?;
            let r = z.capacity_margin_subspace(w_req.as_deref(), &mask)?;
            let c = z.contains(w_req.as_deref())?;
            Ok((r, c))
        })
        .map_err(|e| wec_err(&e))
    })?;
    let status = match res.status {
        MarginStatus::Inside => "inside",
        MarginStatus::Outside => "outside",
        MarginStatus::Degenerate { .. } => "degenerate",
        _ => "unknown",
    };
    Ok(PyMarginResult {
        status,
        margin: res.margin,
        face: res.face,
        feasible: contains,
    })
}

/// H-representation `normals @ w <= offsets` of the available wrench set (thesis 3.6-3.11).
#[pyclass(frozen, get_all, module = "cdpr_guard", name = "WrenchZonotope")]
pub struct PyZonotope {
    /// Unit outward normals, shape (2F, n): rows 0..F are +n_k, rows F..2F are -n_k.
    pub normals: Py<PyArray2<f64>>,
    /// Offsets delta_k, shape (2F,), N / N m.
    pub offsets: Py<PyArray1<f64>>,
    /// Cables spanning each half-space (the (n-1)-subset), one list per row.
    pub generators: Vec<Vec<usize>>,
    /// "full_dimensional" or "degenerate".
    pub status: &'static str,
    /// Numerical rank when degenerate, else None.
    pub rank: Option<usize>,
}

#[pymethods]
impl PyZonotope {
    fn __repr__(&self) -> String {
        format!(
            "WrenchZonotope(status={:?}, half_spaces={})",
            self.status,
            self.generators.len()
        )
    }
}

/// The wrench zonotope of S with per-cable bounds (and an optional external wrench).
#[pyfunction]
#[pyo3(signature = (structure_matrix, tau_min, tau_max, external_wrench = None))]
pub fn wrench_zonotope<'py>(
    py: Python<'py>,
    structure_matrix: &Bound<'py, PyAny>,
    tau_min: &Bound<'py, PyAny>,
    tau_max: &Bound<'py, PyAny>,
    external_wrench: Option<&Bound<'py, PyAny>>,
) -> PyResult<PyZonotope> {
    let p = Problem::read(structure_matrix, tau_min, tau_max, external_wrench)?;
    let (n, m) = (p.n(), p.m());
    // up to C(12, 5) = 792 face pairs: computed with the GIL released
    let (status, rows, nrm, off, gens) = detached(py, || {
        with_zonotope(n, m, |z| {
            let status = z.compute(p.s.as_view(), &p.tau_min, &p.tau_max, p.w_ext.as_deref())?;
            let rows = z.n_half_spaces();
            let mut nrm = vec![0.0; rows * n];
            let mut off = vec![0.0; rows];
            z.h_rep_into(&mut nrm, &mut off)?;
            let gens: Vec<Vec<usize>> = (0..rows)
                .map(|k| {
                    let bits = z.face_generators(k).unwrap_or(0);
                    (0..m).filter(|i| bits & (1u16 << i) != 0).collect()
                })
                .collect();
            Ok((status, rows, nrm, off, gens))
        })
    })?
    .map_err(|e| wec_err(&e))?;
    let (status, rank) = zonotope_status(status);
    Ok(PyZonotope {
        normals: array2(py, rows, n, nrm)?.unbind(),
        offsets: array1(py, off).unbind(),
        generators: gens,
        status,
        rank,
    })
}

/// Tension distribution: tensions within bounds with `S tau + w_ext = required_wrench`.
/// Returns `(tau, status, method)` with status "feasible"/"infeasible" and method
/// "closed_form"/"improved_closed_form"/"exact_fallback".
#[pyfunction]
#[pyo3(signature = (structure_matrix, tau_min, tau_max, required_wrench = None, external_wrench = None))]
pub fn tension_distribution<'py>(
    py: Python<'py>,
    structure_matrix: &Bound<'py, PyAny>,
    tau_min: &Bound<'py, PyAny>,
    tau_max: &Bound<'py, PyAny>,
    required_wrench: Option<&Bound<'py, PyAny>>,
    external_wrench: Option<&Bound<'py, PyAny>>,
) -> PyResult<(Bound<'py, PyArray1<f64>>, &'static str, &'static str)> {
    let p = Problem::read(structure_matrix, tau_min, tau_max, external_wrench)?;
    let (n, m) = (p.n(), p.m());
    let w_req = match required_wrench {
        Some(w) => vector(w, "required_wrench", Some(n))?,
        None => vec![0.0; n],
    };
    let mut tau = vec![0.0; m];
    let res = crate::errors::no_panic(|| {
        TensionDistributor::new(n, m)
            .and_then(|mut d| {
                d.distribute(
                    p.s.as_view(),
                    &p.tau_min,
                    &p.tau_max,
                    &w_req,
                    p.w_ext.as_deref(),
                    &mut tau,
                )
            })
            .map_err(|e| PyWecError::new_err(e.to_string()))
    })?;
    let status = match res.status {
        DistributionStatus::Feasible => "feasible",
        DistributionStatus::Infeasible => "infeasible",
        _ => "unknown",
    };
    let method = match res.method {
        DistributionMethod::ClosedForm => "closed_form",
        DistributionMethod::ImprovedClosedForm => "improved_closed_form",
        DistributionMethod::ExactFallback => "exact_fallback",
        _ => "unknown",
    };
    Ok((array1(py, tau), status, method))
}

/// Register the functions and classes.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyWecResult>()?;
    m.add_class::<PyMarginResult>()?;
    m.add_class::<PyZonotope>()?;
    m.add_function(wrap_pyfunction!(wec, m)?)?;
    m.add_function(wrap_pyfunction!(capacity_margin, m)?)?;
    m.add_function(wrap_pyfunction!(wrench_zonotope, m)?)?;
    m.add_function(wrap_pyfunction!(tension_distribution, m)?)?;
    Ok(())
}

//! `EllipsePlanner` and `EllipsePlan` (recovery-ellipse), built from a `Robot`.
//! The robot is mapped onto `EllipseGeometry` by `EllipseGeometry::from_robot` (tension window:
//! the tightest over the intact cables unless `tension_min`/`tension_max` override it).

use numpy::PyArray1;
use pyo3::prelude::*;
use recovery_ellipse::{
    EllipseError, EllipseGeometry, EllipsePlan as RsPlan, EllipsePlanner as RsPlanner,
    FailureState, PlannerSettings, Strategy, TensionOverride, VerifyReport, Violation,
    exact_min_duration, verify::with_duration, verify_plan,
};

use crate::convert::{array1, array2, scalar, vector};
use crate::errors::{ArgKind, PlanError, arg_err, detached};
use crate::robot::Robot;

fn plan_err(e: &EllipseError) -> PyErr {
    PlanError::new_err(e.to_string())
}

/// `EllipseGeometry` of `robot` after `broken_cable` breaks (`EllipseGeometry::from_robot`).
pub(crate) fn geometry(
    robot: &cdpr_model::Robot,
    broken_cable: usize,
    tensions: Option<TensionOverride>,
) -> PyResult<EllipseGeometry> {
    EllipseGeometry::from_robot(robot, broken_cable, tensions).map_err(|e| plan_err(&e))
}

/// A position or velocity of the point mass in world: `dof` values (2 planar, 3 spatial), padded to 3.
fn point(obj: &Bound<'_, PyAny>, name: &str, dim: usize) -> PyResult<[f64; 3]> {
    let v = vector(obj, name, Some(dim))?;
    let mut p = [0.0; 3];
    p[..dim].copy_from_slice(&v);
    Ok(p)
}

fn strategy(s: &str) -> PyResult<Strategy> {
    match s {
        "heuristic" => Ok(Strategy::Heuristic),
        "barycenter" => Ok(Strategy::Barycenter),
        "optimal" | "three_var" => Ok(Strategy::ThreeVar),
        other => Err(arg_err(
            ArgKind::Value,
            "strategy",
            "\"heuristic\", \"barycenter\" or \"optimal\"",
            &format!("{other:?}"),
        )),
    }
}

/// Limits of the recovery at a failure position (thesis 5.33, 5.34, 5.39 / 6.62).
#[pyclass(frozen, get_all, module = "cdpr_guard", name = "EllipseLimits")]
pub struct PyLimits {
    /// Largest failure speed accommodable in any direction, v_f,max (5.34), m/s.
    pub v_f_max: f64,
    /// Height limit z_max (spatial: world z; planar: world y, "y_max"), m.
    pub z_max: f64,
    /// cos(beta_max) (5.38).
    pub cos_beta_max: f64,
    /// Smallest admissible natural frequency for the state (5.33), rad/s, or None.
    pub omega_min: Option<f64>,
    /// Largest admissible natural frequency for the state, rad/s, or None.
    pub omega_max: Option<f64>,
    /// "feasible" when the omega window is non-empty, else the reason.
    pub omega_status: &'static str,
}

#[pymethods]
impl PyLimits {
    fn __repr__(&self) -> String {
        format!(
            "EllipseLimits(v_f_max={}, z_max={}, omega_min={}, omega_max={}, omega_status={:?})",
            self.v_f_max,
            self.z_max,
            self.omega_min.map_or("None".to_owned(), |w| w.to_string()),
            self.omega_max.map_or("None".to_owned(), |w| w.to_string()),
            self.omega_status
        )
    }
}

/// Exact inverse-dynamics verification of a plan.
#[pyclass(frozen, get_all, module = "cdpr_guard", name = "VerifyReport")]
pub struct PyReport {
    /// Every sample inside the tension bounds and the collision box.
    pub passed: bool,
    /// "none", "tension_low", "tension_high", "collision" or "non_finite".
    pub violation: &'static str,
    /// Time of the first violation, s (NaN if none).
    pub t_violation: f64,
    /// Smallest intact-cable tension seen, N.
    pub min_tension: f64,
    /// Largest tension seen, N.
    pub max_tension: f64,
    /// Samples checked.
    pub samples: usize,
}

#[pymethods]
impl PyReport {
    fn __repr__(&self) -> String {
        format!(
            "VerifyReport(passed={}, violation={:?}, min_tension={}, max_tension={}, samples={})",
            if self.passed { "True" } else { "False" },
            self.violation,
            self.min_tension,
            self.max_tension,
            self.samples
        )
    }
}

fn report(r: &VerifyReport) -> PyReport {
    PyReport {
        passed: r.pass,
        violation: match r.violation {
            Violation::None => "none",
            Violation::TensionLow => "tension_low",
            Violation::TensionHigh => "tension_high",
            Violation::Collision => "collision",
            Violation::NonFinite => "non_finite",
            _ => "unknown",
        },
        t_violation: r.t_violation_s,
        min_tension: r.min_tension_n,
        max_tension: r.max_tension_n,
        samples: r.samples,
    }
}

/// Elliptical natural-frequency recovery planner (thesis ch. 5, 6.3) for one broken cable.
#[pyclass(frozen, module = "cdpr_guard", name = "EllipsePlanner")]
pub struct EllipsePlanner {
    inner: RsPlanner,
    dim: usize,
    n_cables: usize,
    #[pyo3(get)]
    broken_cable: usize,
}

#[pymethods]
impl EllipsePlanner {
    /// Build the planner for `robot` after `broken_cable` (0-based) breaks. `tension_min` and
    /// `tension_max` (N, both or neither) replace the config's tension window (e.g. 200 N for
    /// the prototype's ellipse tests, thesis 7.2). Raises `PlanError`.
    #[new]
    #[pyo3(signature = (robot, broken_cable, verify_dt = None, tension_min = None, tension_max = None, max_duration = None))]
    fn new(
        robot: &Robot,
        broken_cable: usize,
        verify_dt: Option<f64>,
        tension_min: Option<f64>,
        tension_max: Option<f64>,
        max_duration: Option<f64>,
    ) -> PyResult<Self> {
        let over = match (tension_min, tension_max) {
            (None, None) => None,
            (Some(lo), Some(hi)) if lo.is_finite() && hi.is_finite() && lo < hi => {
                Some(TensionOverride {
                    tension_min_n: lo,
                    tension_max_n: hi,
                })
            }
            (lo, hi) => {
                return Err(arg_err(
                    ArgKind::Value,
                    "tension_min/tension_max",
                    "both finite with tension_min < tension_max, or neither",
                    &format!("{lo:?}/{hi:?}"),
                ));
            }
        };
        let geo = geometry(&robot.inner, broken_cable, over)?;
        let mut set = PlannerSettings::thesis(geo.planar);
        if let Some(dt) = verify_dt {
            if !(dt.is_finite() && dt > 0.0) {
                return Err(arg_err(
                    ArgKind::Value,
                    "verify_dt",
                    "a positive finite float (s)",
                    &dt.to_string(),
                ));
            }
            set.verify_dt_s = dt;
        }
        if let Some(t) = max_duration {
            if t.is_nan() || t <= 0.0 {
                return Err(arg_err(
                    ArgKind::Value,
                    "max_duration",
                    "a positive float (s) or inf",
                    &t.to_string(),
                ));
            }
            set.max_duration_s = t;
        }
        let inner = RsPlanner::new(geo, set).map_err(|e| plan_err(&e))?;
        Ok(Self {
            inner,
            dim: robot.inner.motion().point_dim(),
            n_cables: robot.inner.n_cables(),
            broken_cable,
        })
    }

    /// Height limit z_max (5.39 / 6.62) as a world vertical coordinate, m.
    #[getter]
    fn z_max(&self) -> f64 {
        self.inner.z_max_in_world()
    }

    /// Plane through the intact anchors in world, `z = a x + b y + c`: numpy `[a, b, c]`
    /// (zero slopes for level anchors; docs/ellipse-derivation.md D.13). Spatial robots only.
    fn anchor_plane<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        if self.dim != 3 {
            return Err(arg_err(
                ArgKind::Value,
                "robot",
                "a spatial point-mass robot",
                "a planar one",
            ));
        }
        Ok(array1(
            py,
            self.inner.canonical().anchor_plane_in_world().to_vec(),
        ))
    }

    /// Natural frequency of an ellipse centred at `p_c` (world), `sqrt(g / h)` with `h` its
    /// depth below the anchor plane (D.13c), rad/s; `None` if `p_c` is not below the plane.
    fn natural_frequency(&self, p_c: &Bound<'_, PyAny>) -> PyResult<Option<f64>> {
        let p = point(p_c, "p_c", self.dim)?;
        let c = self.inner.canonical();
        Ok(c.omega_sq_at(c.to_canonical(p)).map(f64::sqrt))
    }

    /// Limits at failure position `p_f` (and velocity `v_f`, default zero, for the omega window).
    #[pyo3(signature = (p_f, v_f = None))]
    fn limits(&self, p_f: &Bound<'_, PyAny>, v_f: Option<&Bound<'_, PyAny>>) -> PyResult<PyLimits> {
        let p = point(p_f, "p_f", self.dim)?;
        let v = match v_f {
            Some(v) => point(v, "v_f", self.dim)?,
            None => [0.0; 3],
        };
        let s = FailureState {
            position_in_world: p,
            velocity_in_world: v,
        };
        let lim = self.inner.limits();
        let (omega_min, omega_max, omega_status) = match self.inner.omega_range(&s) {
            Ok(r) => (
                Some(r.w2_min.max(0.0).sqrt()),
                Some(r.w2_max.sqrt()),
                "feasible",
            ),
            Err(st) => (None, None, st.name()),
        };
        Ok(PyLimits {
            v_f_max: self.inner.max_failure_speed_m_s(p),
            z_max: self.inner.z_max_in_world(),
            cos_beta_max: lim.cos_beta_max,
            omega_min,
            omega_max,
            omega_status,
        })
    }

    /// Landing point selection only (thesis 5.4, no verification): `(landing (3,), t_min, status)`.
    #[pyo3(signature = (p_f, v_f, strategy = "heuristic"))]
    fn select_landing<'py>(
        &self,
        py: Python<'py>,
        p_f: &Bound<'py, PyAny>,
        v_f: &Bound<'py, PyAny>,
        strategy: &str,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, f64, &'static str)> {
        let s = FailureState {
            position_in_world: point(p_f, "p_f", self.dim)?,
            velocity_in_world: point(v_f, "v_f", self.dim)?,
        };
        let st = self::strategy(strategy)?;
        let out = detached(py, || self.inner.select_landing(&s, st))?;
        Ok((
            array1(py, out.landing_in_world.to_vec()),
            out.t_min_s,
            out.status.name(),
        ))
    }

    /// Plan the recovery from failure state (`p_f`, `v_f`, world). `exact_time=True` shortens
    /// the ellipse to the smallest verified duration (bisection). The plan's `status` says
    /// why when there is none.
    #[pyo3(signature = (p_f, v_f, strategy = "heuristic", exact_time = false))]
    fn plan(
        &self,
        py: Python<'_>,
        p_f: &Bound<'_, PyAny>,
        v_f: &Bound<'_, PyAny>,
        strategy: &str,
        exact_time: bool,
    ) -> PyResult<EllipsePlan> {
        let s = FailureState {
            position_in_world: point(p_f, "p_f", self.dim)?,
            velocity_in_world: point(v_f, "v_f", self.dim)?,
        };
        let st = self::strategy(strategy)?;
        let bounds = self.inner.verify_bounds();
        let dt = self.inner.settings().verify_dt_s;
        let (status, plan, rep) = detached(py, || {
            let out = self.inner.plan(&s, st);
            match (out.plan, exact_time) {
                (Some(p), true) => {
                    let t = exact_min_duration(&p, &bounds, dt);
                    let q = with_duration(&p, t);
                    let r = verify_plan(&q, &bounds, dt);
                    (out.status, Some(q), Some(r))
                }
                (p, _) => (out.status, p, out.report),
            }
        })?;
        Ok(EllipsePlan {
            plan,
            status: status.name(),
            report: rep.as_ref().map(report),
            bounds,
            dim: self.dim,
            n_cables: self.n_cables,
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "EllipsePlanner(broken_cable={}, n_cables={})",
            self.broken_cable, self.n_cables
        )
    }
}

/// A recovery plan: optional braking segment, the decaying ellipse, then rest at `center`.
#[pyclass(frozen, module = "cdpr_guard", name = "EllipsePlan")]
pub struct EllipsePlan {
    pub(crate) plan: Option<RsPlan>,
    status: &'static str,
    report: Option<PyReport>,
    bounds: recovery_ellipse::VerifyBounds,
    dim: usize,
    n_cables: usize,
}

impl EllipsePlan {
    fn get(&self) -> PyResult<&RsPlan> {
        self.plan
            .as_ref()
            .ok_or_else(|| PlanError::new_err(format!("no plan: status {:?}", self.status)))
    }
}

#[pymethods]
impl EllipsePlan {
    /// "feasible" or why there is no plan.
    #[getter]
    fn status(&self) -> &'static str {
        self.status
    }
    /// True when a verified plan exists.
    #[getter]
    fn feasible(&self) -> bool {
        self.plan.is_some()
    }
    /// Landing point p_c in world, m, shape (3,).
    #[getter]
    fn center<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(array1(py, self.get()?.landing_point_in_world().to_vec()))
    }
    /// Total duration (braking + ellipse), s.
    #[getter]
    fn duration(&self) -> PyResult<f64> {
        Ok(self.get()?.duration_s())
    }
    /// Duration of the braking transition before the ellipse, s (0 without one).
    #[getter]
    fn brake_duration(&self) -> PyResult<f64> {
        Ok(self.get()?.ellipse_start_s())
    }
    /// Natural frequency omega_n = sqrt(-g / z_c), rad/s.
    #[getter]
    fn omega(&self) -> PyResult<f64> {
        Ok(self.get()?.ellipse().omega)
    }
    /// Amplitudes r_i (5.3) along the canonical axes, m, shape (3,).
    #[getter]
    fn amplitude<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(array1(py, self.get()?.ellipse().r.to_vec()))
    }
    /// Phases alpha_i (5.5) along the canonical axes, rad, shape (3,).
    #[getter]
    fn phase<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let e = self.get()?.ellipse();
        Ok(array1(
            py,
            (0..3)
                .map(|i| e.sin_alpha[i].atan2(e.cos_alpha[i]))
                .collect(),
        ))
    }
    /// Canonical axes in world (rows), shape (3, 3): `c = R (w - origin)`.
    #[getter]
    fn canonical_rotation<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
        let r = self.get()?.canonical().rot;
        array2(py, 3, 3, r.iter().flatten().copied().collect())
    }
    /// Canonical origin in world, m, shape (3,).
    #[getter]
    fn canonical_origin<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(array1(py, self.get()?.canonical().origin.to_vec()))
    }
    /// The verification done when planning (None when no candidate was verified).
    #[getter]
    fn report(&self) -> Option<PyReport> {
        self.report.as_ref().map(|r| PyReport {
            violation: r.violation,
            ..*r
        })
    }

    /// Position, velocity, acceleration in world at `t` (s after detection): each shape (3,)
    /// for a float `t`, (k, 3) for an array of k times.
    #[allow(clippy::type_complexity)]
    fn sample<'py>(
        &self,
        py: Python<'py>,
        t: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let plan = *self.get()?;
        let (ts, batched) = times(t)?;
        let k = ts.len();
        let (mut p, mut v, mut a) = (
            Vec::with_capacity(3 * k),
            Vec::with_capacity(3 * k),
            Vec::with_capacity(3 * k),
        );
        for &ti in &ts {
            let (pi, vi, ai) = plan.sample(ti);
            p.extend_from_slice(&pi);
            v.extend_from_slice(&vi);
            a.extend_from_slice(&ai);
        }
        let out = |d: Vec<f64>| -> PyResult<Bound<'py, PyAny>> {
            if batched {
                Ok(array2(py, k, 3, d)?.into_any())
            } else {
                Ok(array1(py, d).into_any())
            }
        };
        Ok((out(p)?, out(v)?, out(a)?))
    }

    /// Feed-forward tensions (N) by inverse dynamics at `t`: shape (m,) or (k, m); the broken
    /// cable is 0; NaN where inverse dynamics has no solution.
    fn tensions<'py>(&self, py: Python<'py>, t: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let plan = *self.get()?;
        let (ts, batched) = times(t)?;
        let m = self.n_cables;
        let mut out = vec![0.0; m * ts.len()];
        for (row, &ti) in out.chunks_mut(m).zip(&ts) {
            if !plan.feedforward_tensions(ti, row) {
                row.fill(f64::NAN);
            }
        }
        if batched {
            Ok(array2(py, ts.len(), m, out)?.into_any())
        } else {
            Ok(array1(py, out).into_any())
        }
    }

    /// Verify by inverse dynamics on a grid of step `dt` (s): tensions within the intact
    /// cables' bounds and the path inside the collision box.
    #[pyo3(signature = (dt = 1e-3))]
    fn verify(&self, py: Python<'_>, dt: f64) -> PyResult<PyReport> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(arg_err(
                ArgKind::Value,
                "dt",
                "a positive finite float (s)",
                &dt.to_string(),
            ));
        }
        let plan = *self.get()?;
        let b = self.bounds;
        let r = detached(py, || verify_plan(&plan, &b, dt))?;
        Ok(report(&r))
    }

    /// Point dimension of the robot (2 planar, 3 spatial).
    #[getter]
    fn dim(&self) -> usize {
        self.dim
    }

    fn __repr__(&self) -> String {
        match &self.plan {
            Some(p) => format!(
                "EllipsePlan(status={:?}, duration={}, omega={}, center={:?})",
                self.status,
                p.duration_s(),
                p.ellipse().omega,
                p.landing_point_in_world()
            ),
            None => format!("EllipsePlan(status={:?})", self.status),
        }
    }
}

/// Times: a float, or a 1-D array; returns (times, batched).
pub(crate) fn times(t: &Bound<'_, PyAny>) -> PyResult<(Vec<f64>, bool)> {
    match scalar(t, "t") {
        Ok(x) => Ok((vec![x], false)),
        Err(e) if e.is_instance_of::<crate::errors::ShapeError>(t.py()) => {
            Ok((vector(t, "t", None)?, true))
        }
        Err(e) => Err(e),
    }
}

/// Register the classes.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<EllipsePlanner>()?;
    m.add_class::<EllipsePlan>()?;
    m.add_class::<PyLimits>()?;
    m.add_class::<PyReport>()?;
    Ok(())
}

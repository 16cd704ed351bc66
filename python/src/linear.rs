//! `LinearRecovery` (recovery-linear): connecting path, straight-line braking, hold.

use numpy::PyArray1;
use pyo3::prelude::*;
use recovery_linear::{
    ConnectingPathMethod, LinearRecovery as RsLinear, Phase, PlatformState, RecoverySettings,
    StepReport,
};

use crate::convert::{array1, vector};
use crate::errors::{ArgKind, RecoveryError as PyRecoveryError, arg_err};
use crate::robot::Robot;

pub(crate) fn recovery_err(e: &recovery_linear::RecoveryError) -> PyErr {
    PyRecoveryError::new_err(e.to_string())
}

pub(crate) fn phase_str(p: Phase) -> &'static str {
    match p {
        Phase::ConnectingPath => "connecting_path",
        Phase::StraightLine => "straight_line",
        Phase::Hold => "hold",
        Phase::Infeasible => "infeasible",
    }
}

/// Broken cables: an int or a sequence of ints.
fn broken_list(obj: &Bound<'_, PyAny>) -> PyResult<Vec<usize>> {
    if let Ok(i) = obj.extract::<usize>() {
        return Ok(vec![i]);
    }
    obj.extract::<Vec<usize>>().map_err(|_| {
        arg_err(
            ArgKind::Dtype,
            "broken_cable",
            "a cable index (int >= 0) or a list of them",
            "another object",
        )
    })
}

/// Linear recovery planner (thesis ch. 4, 6.2, 7.1) for one failure scenario.
#[pyclass(module = "cdpr_guard", name = "LinearRecovery")]
pub struct LinearRecovery {
    pub(crate) inner: RsLinear,
    pub(crate) dof: usize,
    pub(crate) m: usize,
    phase: Option<Phase>,
    /// Broken cables (0-based, config order).
    #[pyo3(get)]
    broken_cables: Vec<usize>,
    safe_point: [f64; 3],
}

#[pymethods]
impl LinearRecovery {
    /// Planner for `robot` after `broken_cable` (an index or a list) fails. `safe_point`
    /// (world, m; default: the config's `sp_cable<i>_broken`), `tension_max_after` (N, cap
    /// after the failure), `method` "lp" (exact LP 4.2/4.7) or "quadrant" (planar rule of
    /// 6.2 with `v_max` m/s), `cycle` control period (s). Raises `RecoveryError`.
    #[new]
    #[pyo3(signature = (robot, broken_cable, safe_point = None, tension_max_after = None, method = "lp", v_max = 1.5, cycle = 1e-3, radial_force_max = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        robot: &Robot,
        broken_cable: &Bound<'_, PyAny>,
        safe_point: Option<&Bound<'_, PyAny>>,
        tension_max_after: Option<f64>,
        method: &str,
        v_max: f64,
        cycle: f64,
        radial_force_max: Option<f64>,
    ) -> PyResult<Self> {
        let broken = broken_list(broken_cable)?;
        let r = &robot.inner;
        let dim = r.motion().point_dim();
        let sp = match safe_point {
            Some(obj) => {
                let v = vector(obj, "safe_point", None)?;
                if v.len() != dim && v.len() != 3 {
                    return Err(arg_err(
                        ArgKind::Shape,
                        "safe_point",
                        &format!("shape ({dim},) or (3,)"),
                        &format!("shape ({},)", v.len()),
                    ));
                }
                let mut p = [0.0; 3];
                p[..v.len()].copy_from_slice(&v);
                p
            }
            None => crate::adapters::default_safe_point(r, &broken),
        };
        let mut set = RecoverySettings::new(sp);
        set.tension_max_after_failure_n = tension_max_after;
        set.cycle_s = cycle;
        set.radial_force_max_n = radial_force_max;
        set.method = match method {
            "lp" => ConnectingPathMethod::ExactLp,
            "quadrant" => ConnectingPathMethod::QuadrantRule { v_max_m_s: v_max },
            other => {
                return Err(arg_err(
                    ArgKind::Value,
                    "method",
                    "\"lp\" or \"quadrant\"",
                    &format!("{other:?}"),
                ));
            }
        };
        let inner = RsLinear::new(r, &broken, set).map_err(|e| recovery_err(&e))?;
        Ok(Self {
            inner,
            dof: r.dof(),
            m: r.n_cables(),
            phase: None,
            broken_cables: broken,
            safe_point: sp,
        })
    }

    /// One control cycle at pose `position` and velocity `velocity` (each shape (dof,)):
    /// returns the commanded tensions of all m cables (N, shape (m,); 0 for broken ones).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        position: &Bound<'py, PyAny>,
        velocity: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let p = vector(position, "position", Some(self.dof))?;
        let v = vector(velocity, "velocity", Some(self.dof))?;
        let st = PlatformState::from_slices(&p, &v).map_err(|e| recovery_err(&e))?;
        let mut tau = vec![0.0; self.m];
        let phase = crate::errors::no_panic(|| {
            self.inner.step(&st, &mut tau).map_err(|e| recovery_err(&e))
        })?;
        self.phase = Some(phase);
        Ok(array1(py, tau))
    }

    /// Phase commanded by the last `step`: "connecting_path", "straight_line", "hold",
    /// "infeasible" (None before the first step).
    #[getter]
    fn phase(&self) -> Option<&'static str> {
        self.phase.map(phase_str)
    }

    /// After-failure upper tension limits per cable (N, shape (m,); 0 for broken cables).
    #[getter]
    fn tension_max_after<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, self.inner.tension_max_n().to_vec())
    }

    /// After-failure lower tension limits per cable (N, shape (m,); 0 for broken cables).
    #[getter]
    fn tension_min_after<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, self.inner.tension_min_n().to_vec())
    }

    /// Safe point in world, m, shape (3,).
    #[getter]
    fn safe_point<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, self.safe_point.to_vec())
    }

    /// Diagnostics of the last step as a dict: v_t, v_r (m/s), distance (m), lambda_min,
    /// lambda_max, lambda_cmd (N; NaN when not computed), in_residual_workspace,
    /// quadrant_rule_overridden.
    #[getter]
    fn report<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
        let r: &StepReport = self.inner.report();
        let d = pyo3::types::PyDict::new(py);
        d.set_item("v_t", r.v_t_m_s)?;
        d.set_item("v_r", r.v_r_m_s)?;
        d.set_item("distance", r.distance_m)?;
        d.set_item("lambda_min", r.lambda_min_n)?;
        d.set_item("lambda_max", r.lambda_max_n)?;
        d.set_item("lambda_cmd", r.lambda_cmd_n)?;
        d.set_item("in_residual_workspace", r.in_residual_workspace)?;
        d.set_item("quadrant_rule_overridden", r.quadrant_rule_overridden)?;
        Ok(d)
    }

    /// WEC along the unit force direction `direction` (world, shape (3,)) at `position`
    /// with the after-failure limits: `(lambda_min, lambda_max)` N, or None.
    #[pyo3(signature = (position, direction, velocity = None))]
    fn wec_along(
        &mut self,
        position: &Bound<'_, PyAny>,
        direction: &Bound<'_, PyAny>,
        velocity: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Option<(f64, f64)>> {
        let p = vector(position, "position", Some(self.dof))?;
        let v = match velocity {
            Some(v) => vector(v, "velocity", Some(self.dof))?,
            None => vec![0.0; self.dof],
        };
        let d = vector(direction, "direction", Some(3))?;
        let st = PlatformState::from_slices(&p, &v).map_err(|e| recovery_err(&e))?;
        Ok(self.inner.wec_along(&st, &[d[0], d[1], d[2]]))
    }

    /// Run the recovery closed-loop on the simulator of `robot` (see `Robot.simulate`): the
    /// broken cables are cut at t = 0, the planner is reset and stepped every `cycle` with the
    /// simulated (true) state. Returns the trajectory dict of `Robot.simulate` plus `phase`
    /// (one label per row).
    #[pyo3(signature = (robot, pose, twist, duration, dt = 1e-4, initial_tensions = None))]
    #[allow(clippy::too_many_arguments)]
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        robot: &Robot,
        pose: &Bound<'py, PyAny>,
        twist: &Bound<'py, PyAny>,
        duration: f64,
        dt: f64,
        initial_tensions: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
        let r = &*robot.inner;
        let (n, m) = (r.dof(), r.n_cables());
        if (n, m) != (self.dof, self.m) {
            return Err(arg_err(
                ArgKind::Value,
                "robot",
                "the robot this planner was built for",
                "another robot",
            ));
        }
        let x0 = vector(pose, "pose", Some(n))?;
        let xi0 = vector(twist, "twist", Some(n))?;
        let init = match initial_tensions {
            Some(t) => crate::convert::scalar_or_vector(t, "initial_tensions", m)?,
            None => crate::sim::hold_tensions(r, &x0)?,
        };
        let timing = crate::sim::Timing {
            duration_s: duration,
            dt_s: dt,
            control_period_s: self.inner.settings().cycle_s,
        };
        self.inner.reset();
        let cut = self.broken_cables.clone();
        let inner = &mut self.inner;
        let mut last = None;
        let trace = py.detach(|| {
            crate::sim::closed_loop(r, &x0, &xi0, timing, &cut, &init, |_, x, xi, out| {
                let st = PlatformState::from_slices(x, xi).map_err(|e| recovery_err(&e))?;
                let ph = inner.step(&st, out).map_err(|e| recovery_err(&e))?;
                last = Some(ph);
                Ok(Some(phase_str(ph)))
            })
        })?;
        self.phase = last;
        trace.to_dict(py, n, m)
    }

    /// Restart: the next `step` is the failure instant.
    fn reset(&mut self) {
        self.inner.reset();
        self.phase = None;
    }

    fn __repr__(&self) -> String {
        format!(
            "LinearRecovery(broken_cables={:?}, safe_point={:?})",
            self.broken_cables, self.safe_point
        )
    }
}

/// Register the class.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<LinearRecovery>()?;
    Ok(())
}

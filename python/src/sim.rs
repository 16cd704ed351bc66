//! Closed-loop simulation on the cdpr-model simulator (elastic unilateral cables, winches).
//!
//! A controller returns commanded tensions once per control period; they become motor
//! torques through the winch model (thesis 2.10 / 6.25) `T = i beta_dd + c beta_dot + r tau`
//! (`Dynamics::motor_torques`, i.e. `cdpr_model::winch`), with `beta_dd` from the rigid-cable
//! platform acceleration `M^-1 (S tau + w_ext - c(xi))` of the commanded tensions
//! (`Dynamics::platform_acceleration`). The physics is the model's; this module only loops.

use cdpr_model::Robot;
use cdpr_model::dynamics::Dynamics;
use cdpr_model::sim::{SimParams, Simulator};
use pyo3::prelude::*;
use wec_zonotope::{DistributionStatus, TensionDistributor};

use crate::convert::{array1, array2};
use crate::errors::{ArgKind, arg_err};
use crate::robot::model_err;

/// Time step and control period of a run.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Timing {
    pub(crate) duration_s: f64,
    pub(crate) dt_s: f64,
    pub(crate) control_period_s: f64,
}

impl Timing {
    pub(crate) fn check(self) -> PyResult<(usize, usize)> {
        for (name, v) in [
            ("duration", self.duration_s),
            ("dt", self.dt_s),
            ("control_period", self.control_period_s),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(arg_err(
                    ArgKind::Value,
                    name,
                    "a positive finite float (s)",
                    &v.to_string(),
                ));
            }
        }
        let sub = (self.control_period_s / self.dt_s).round().max(1.0) as usize;
        let cycles = (self.duration_s / (sub as f64 * self.dt_s)).ceil() as usize;
        Ok((sub, cycles))
    }
}

/// Recorded trajectory, one row per control cycle (state at the start of the cycle).
#[derive(Default)]
pub(crate) struct Trace {
    pub(crate) t: Vec<f64>,
    pub(crate) pose: Vec<f64>,
    pub(crate) twist: Vec<f64>,
    pub(crate) tension: Vec<f64>,
    pub(crate) commanded: Vec<f64>,
    pub(crate) labels: Vec<&'static str>,
}

impl Trace {
    pub(crate) fn to_dict<'py>(
        &self,
        py: Python<'py>,
        n: usize,
        m: usize,
    ) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
        let k = self.t.len();
        let d = pyo3::types::PyDict::new(py);
        d.set_item("t", array1(py, self.t.clone()))?;
        d.set_item("pose", array2(py, k, n, self.pose.clone())?)?;
        d.set_item("twist", array2(py, k, n, self.twist.clone())?)?;
        d.set_item("tension", array2(py, k, m, self.tension.clone())?)?;
        d.set_item("commanded", array2(py, k, m, self.commanded.clone())?)?;
        if !self.labels.is_empty() {
            d.set_item("phase", self.labels.clone())?;
        }
        Ok(d)
    }
}

/// Static-equilibrium tensions at `x0` (tension distribution), or the lower limits.
pub(crate) fn hold_tensions(robot: &Robot, x0: &[f64]) -> PyResult<Vec<f64>> {
    let (n, m) = (robot.dof(), robot.n_cables());
    let lo: Vec<f64> = robot.cables().iter().map(|c| c.tension_min_n).collect();
    let hi: Vec<f64> = robot.cables().iter().map(|c| c.tension_max_n).collect();
    let mut dy = Dynamics::new(robot);
    dy.update(x0, &vec![0.0; n]).map_err(|e| model_err(&e))?;
    let mut w = vec![0.0; n];
    dy.bias_wrench(&vec![0.0; n], &mut w);
    let mut tau = vec![0.0; m];
    let ok = TensionDistributor::new(n, m)
        .and_then(|mut td| {
            td.distribute(
                dy.kinematics().structure_matrix(),
                &lo,
                &hi,
                &vec![0.0; n],
                Some(&w),
                &mut tau,
            )
        })
        .map(|r| r.status == DistributionStatus::Feasible)
        .unwrap_or(false);
    Ok(if ok { tau } else { lo })
}

/// Run the simulator from (`x0`, `xi0`) with `controller(t, pose, twist, tau_out)` called once
/// per control period; `cut` cables are cut at t = 0.
pub(crate) fn closed_loop(
    robot: &Robot,
    x0: &[f64],
    xi0: &[f64],
    timing: Timing,
    cut: &[usize],
    initial_tensions: &[f64],
    mut controller: impl FnMut(f64, &[f64], &[f64], &mut [f64]) -> PyResult<Option<&'static str>>,
) -> PyResult<Trace> {
    let (sub, cycles) = timing.check()?;
    let (n, m) = (robot.dof(), robot.n_cables());
    let params = SimParams {
        dt_s: timing.dt_s,
        ..SimParams::default()
    };
    let mut sim =
        Simulator::new(robot, x0, xi0, initial_tensions, params).map_err(|e| model_err(&e))?;
    for &c in cut {
        sim.cut_cable(c).map_err(|e| model_err(&e))?;
    }
    let mut dy = Dynamics::new(robot);
    let (mut x, mut xi) = (vec![0.0; n], vec![0.0; n]);
    let mut tau = vec![0.0; m];
    let mut xdd = vec![0.0; n];
    let mut torque = vec![0.0; m];
    let mut tr = Trace::default();
    let g_norm = robot.gravity_in_world_m_s2().norm();
    let cw_tension_n: Vec<Option<f64>> = robot
        .cables()
        .iter()
        .map(|c| c.counterweight_tension_n(g_norm))
        .collect();
    for k in 0..=cycles {
        let t = sim.time_s();
        sim.pose(&mut x).map_err(|e| model_err(&e))?;
        sim.twist(&mut xi).map_err(|e| model_err(&e))?;
        tr.t.push(t);
        tr.pose.extend_from_slice(&x);
        tr.twist.extend_from_slice(&xi);
        tr.tension.extend_from_slice(sim.tensions_n());
        if k == cycles {
            tr.commanded.extend_from_slice(&tau);
            if !tr.labels.is_empty() {
                tr.labels.push(tr.labels[tr.labels.len() - 1]);
            }
            break;
        }
        if let Some(label) = controller(t, &x, &xi, &mut tau)? {
            tr.labels.push(label);
        }
        for (c, v) in tau.iter_mut().enumerate() {
            if sim.is_broken(c) || !v.is_finite() {
                *v = 0.0;
            } else if let Some(weight_n) = cw_tension_n[c] {
                // a counterweight cannot be commanded: its known constant tension
                *v = weight_n;
            }
        }
        tr.commanded.extend_from_slice(&tau);
        dy.update(&x, &xi).map_err(|e| model_err(&e))?;
        // a singular mass matrix (not produced by a validated robot) leaves xdd = 0
        dy.platform_acceleration(&xi, &tau, &mut xdd)
            .map_err(|e| model_err(&e))?;
        dy.motor_torques(&xi, &xdd, &tau, &mut torque)
            .map_err(|e| model_err(&e))?;
        sim.set_torques(&torque).map_err(|e| model_err(&e))?;
        sim.run_steps(sub);
    }
    Ok(tr)
}

//! Closed-loop simulation of a recovery with the `cdpr-model` forward simulator (offline tool,
//! allocates): the cable is cut, the controller keeps the pre-failure torques during the
//! detection delay, then plans from the detected state and tracks the plan at the control rate
//! with inverse-dynamics feed-forward plus a task-space PD, tensions clamped to the bounds, and
//! motor torques from the winch model `T = I beta_dd + C beta_dot + r tau` (thesis 2.10/6.25,
//! `cdpr_model::winch`).

use crate::error::EllipseError;
use crate::plan::tensions_canonical;
use crate::planner::{EllipsePlanner, FailureState};
use crate::status::PlanStatus;
use crate::strategies::Strategy;
use cdpr_model::Robot;
use cdpr_model::sim::{SimParams, Simulator};
use cdpr_model::winch::winches;

/// One closed-loop failure scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClosedLoopScenario {
    /// Position when the cable breaks, world, m.
    pub position_in_world: [f64; 3],
    /// Velocity when the cable breaks, world, m/s.
    pub velocity_in_world: [f64; 3],
    /// Tensions before the break (config order), N; they set the initial cable stretch and
    /// the torques held during the detection delay.
    pub pre_failure_tensions_n: [f64; 4],
    /// Time between the break and its detection, s.
    pub detection_delay_s: f64,
    /// Control period, s.
    pub control_dt_s: f64,
    /// Task-space proportional gain, 1/s^2.
    pub kp_per_s2: f64,
    /// Task-space derivative gain, 1/s.
    pub kd_per_s: f64,
    /// Simulated time after the end of the plan, s.
    pub settle_s: f64,
}

/// Result of a closed-loop run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClosedLoopReport {
    /// Planning status at detection.
    pub status: PlanStatus,
    /// Detected failure state.
    pub detected: FailureState,
    /// Landing point, world, m.
    pub landing_in_world: [f64; 3],
    /// Plan duration, s.
    pub plan_duration_s: f64,
    /// Smallest intact-cable tension from detection to the end, every simulator step, N.
    pub min_tension_n: f64,
    /// Largest intact-cable tension from detection to the end, every simulator step, N.
    pub max_tension_n: f64,
    /// Largest tracking error, m.
    pub max_tracking_error_m: f64,
    /// Distance to the landing point at the end, m.
    pub final_error_m: f64,
    /// Speed at the end, m/s.
    pub final_speed_m_s: f64,
    /// Simulator steps checked.
    pub samples: usize,
}

fn model_err(e: impl std::fmt::Display) -> EllipseError {
    EllipseError::Model(e.to_string())
}

/// Run one scenario (see the module docs).
///
/// # Errors
/// Simulator construction errors (bad pose, tensions), reported as [`EllipseError::Model`].
pub fn run_closed_loop(
    robot: &Robot,
    planner: &EllipsePlanner,
    sc: &ClosedLoopScenario,
    strategy: Strategy,
) -> Result<ClosedLoopReport, EllipseError> {
    let dof = robot.dof();
    let m = robot.n_cables();
    let broken = planner.geometry().broken_cable;
    let canon = *planner.canonical();
    let sim_dt = 1e-4;
    let mut sim = Simulator::new(
        robot,
        &sc.position_in_world[..dof],
        &sc.velocity_in_world[..dof],
        &sc.pre_failure_tensions_n[..m],
        SimParams {
            dt_s: sim_dt,
            ..SimParams::default()
        },
    )
    .map_err(model_err)?;
    sim.cut_cable(broken).map_err(model_err)?;
    let steps_per_cycle = ((sc.control_dt_s / sim_dt).round() as usize).max(1);
    sim.run_steps((sc.detection_delay_s / sim_dt).round() as usize);
    let mut x = [0.0; 3];
    let mut v = [0.0; 3];
    sim.pose(&mut x[..dof]).map_err(model_err)?;
    sim.twist(&mut v[..dof]).map_err(model_err)?;
    let detected = FailureState {
        position_in_world: x,
        velocity_in_world: v,
    };
    let out = planner.plan(&detected, strategy);
    let mut rep = ClosedLoopReport {
        status: out.status,
        detected,
        landing_in_world: [f64::NAN; 3],
        plan_duration_s: f64::NAN,
        min_tension_n: f64::INFINITY,
        max_tension_n: f64::NEG_INFINITY,
        max_tracking_error_m: 0.0,
        final_error_m: f64::NAN,
        final_speed_m_s: f64::NAN,
        samples: 0,
    };
    let Some(plan) = out.plan else { return Ok(rep) };
    rep.landing_in_world = plan.landing_point_in_world();
    rep.plan_duration_s = plan.duration_s();
    let (tmin, tmax) = (
        planner.geometry().tension_min_n,
        planner.geometry().tension_max_n,
    );
    let n_cycles = ((plan.duration_s() + sc.settle_s) / sc.control_dt_s).ceil() as usize;
    let winch = winches(robot);
    let mut torques = [0.0; 4];
    for k in 0..n_cycles {
        let t = k as f64 * sc.control_dt_s;
        let (pd, vd, ad) = plan.sample(t);
        sim.pose(&mut x[..dof]).map_err(model_err)?;
        sim.twist(&mut v[..dof]).map_err(model_err)?;
        let mut a_cmd = [0.0; 3];
        let mut err: f64 = 0.0;
        for i in 0..3 {
            a_cmd[i] = ad[i] + sc.kp_per_s2 * (pd[i] - x[i]) + sc.kd_per_s * (vd[i] - v[i]);
            err += (pd[i] - x[i]).powi(2);
        }
        rep.max_tracking_error_m = rep.max_tracking_error_m.max(err.sqrt());
        let pc = canon.to_canonical(x);
        let tau =
            tensions_canonical(&canon, pc, canon.vec_to_canonical(a_cmd)).unwrap_or([tmin; 3]);
        torques.iter_mut().for_each(|t| *t = 0.0);
        for j in 0..canon.n_active {
            let i = canon.cable_index[j];
            let tj = tau[j].clamp(tmin, tmax);
            // desired drum kinematics from the reference: beta = (L0 - L)/r
            let aw = canon.anchors_world[j];
            let d: [f64; 3] = core::array::from_fn(|q| aw[q] - pd[q]);
            let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let ddot = [-vd[0], -vd[1], -vd[2]];
            let dd = d[0] * ddot[0] + d[1] * ddot[1] + d[2] * ddot[2];
            let vv = vd[0] * vd[0] + vd[1] * vd[1] + vd[2] * vd[2];
            let da = -(d[0] * ad[0] + d[1] * ad[1] + d[2] * ad[2]);
            let l_dd = (vv + da) / l - dd * dd / (l * l * l);
            let w = &winch[i];
            let beta_dd = w.drum_acceleration_from_length_rad_s2(l_dd);
            let beta_d = sim.winch_rates_rad_s()[i];
            torques[i] = w.motor_torque_nm(tj, beta_d, beta_dd);
        }
        sim.set_torques(&torques[..m]).map_err(model_err)?;
        for _ in 0..steps_per_cycle {
            sim.step();
            for j in 0..canon.n_active {
                let tj = sim.tensions_n()[canon.cable_index[j]];
                rep.min_tension_n = rep.min_tension_n.min(tj);
                rep.max_tension_n = rep.max_tension_n.max(tj);
            }
            rep.samples += 1;
        }
    }
    sim.pose(&mut x[..dof]).map_err(model_err)?;
    sim.twist(&mut v[..dof]).map_err(model_err)?;
    let lw = rep.landing_in_world;
    rep.final_error_m =
        ((x[0] - lw[0]).powi(2) + (x[1] - lw[1]).powi(2) + (x[2] - lw[2]).powi(2)).sqrt();
    rep.final_speed_m_s = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    Ok(rep)
}

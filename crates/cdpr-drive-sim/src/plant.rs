//! The drive's plant: `cdpr_model::sim::Simulator` (RK4, elastic unilateral cables,
//! torque-controlled winches with inertia and viscous damping, thesis 2.10 / 6.25) behind the
//! few operations a drive needs: motor torques in, a cut, a brake, a slipping transmission.
//!
//! * Winch angles: the model counts them from 0 at the start pose; the wire convention is 0 at
//!   the robot's home pose for an unstretched cable (`beta_i = (L_i0 - L_u,i) / r_i`, see
//!   `docs/ipc.md`), so the adapter adds the constant offset `(L_i0 - L_u,i(start)) / r_i`.
//! * Cable cuts go through the model's `cut_cable` (zero tension from then on; the drum spins
//!   free under its motor torque: `T = I beta_dd + C beta_d`).
//! * Slip (fault `slip_cable`): only a fraction `k` of motor torque `T_i` reaches drum i
//!   (`k T_i = I beta_dd + C beta_d + r f_i`), so at rest the cable carries `k` times the
//!   tension the drive commands (`tau_i r = k T_i`); the drum pays cable out until it does.
//! * Brake: the model has none; engaged brakes are a stiff drum-position servo (100 Hz drum
//!   mode, critically damped, plus the cable's holding torque `r f_i`) holding the angle at
//!   which the brake engaged. The motor is off then: the reported motor torque is 0.
//!
//! [`Plant::step`] is allocation free (fixed-size arrays only).

#![allow(clippy::needless_range_loop)] // per-cable loops index several parallel arrays

use cdpr_model::sim::{SimParams, Simulator, static_drum_force_n};
use cdpr_model::winch::Winch;
use cdpr_model::{MAX_CABLES, MotionType, Robot};
use nalgebra::Vector3;

use crate::error::SimError;

/// Largest RK4 step the plant uses, s (the model's default).
pub const MAX_SUBSTEP_S: f64 = 1e-4;

/// True physical state of the plant (ground truth; the drive publishes only encoder data).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantState {
    /// Simulated time, s.
    pub t_s: f64,
    /// Platform position in world, m (z = 0 for planar robots).
    pub position_in_world_m: [f64; 3],
    /// Platform velocity in world, m/s.
    pub velocity_in_world_m_s: [f64; 3],
    /// Pulley angles beta_i, rad (wire convention: 0 at the home pose for an unstretched cable).
    pub beta_rad: [f64; MAX_CABLES],
    /// Pulley rates, rad/s.
    pub beta_rate_rad_s: [f64; MAX_CABLES],
    /// Cable tensions, N.
    pub tension_n: [f64; MAX_CABLES],
    /// Motor torques applied in the last step, N m (0 while braked).
    pub motor_torque_nm: [f64; MAX_CABLES],
    /// Fraction of the motor torque reaching each drum (1 = no slip).
    pub slip_factor: [f64; MAX_CABLES],
    /// Cables that are cut.
    pub cut: [bool; MAX_CABLES],
    /// Winch brakes engaged (drums held).
    pub braked: bool,
}

/// `cdpr-model`'s simulator as the drive's plant (point-mass platforms: the drive's nominal
/// controller is a point-mass controller).
#[derive(Debug, Clone)]
pub struct Plant {
    sim: Simulator,
    n: usize,
    dim: usize,
    offset_rad: [f64; MAX_CABLES],
    winch: [Winch; MAX_CABLES],
    ea_n: [f64; MAX_CABLES],
    k_brake: [f64; MAX_CABLES],
    d_brake: [f64; MAX_CABLES],
    lock_rad: [f64; MAX_CABLES],
    drum_torque: [f64; MAX_CABLES],
    st: PlantState,
}

/// RK4 sub-steps per drive period: at least `period / MAX_SUBSTEP_S`, and enough for the
/// stiffest cable-winch mode (cable shortened to 5 % of its home length, platform mass and
/// the drum's reflected mass in series): `omega h <= 0.2`, `gamma h <= 0.5`.
pub fn substeps_per_period(robot: &Robot, period_s: f64) -> usize {
    let home = home(robot);
    let mut rate: f64 = 1.0 / MAX_SUBSTEP_S;
    for c in robot.cables() {
        let a = c.anchor_in_world - c.attachment_in_platform;
        let l_min = (0.05 * (a - home).norm()).max(0.02);
        let inv_m = 1.0 / robot.mass_kg() + c.drum_radius_m.powi(2) / c.winch_inertia_kg_m2;
        let omega = (c.axial_stiffness_n / l_min * inv_m).sqrt();
        let gamma = c.axial_damping_n_s / l_min * inv_m;
        rate = rate.max(omega / 0.2).max(gamma / 0.5);
    }
    ((period_s * rate).ceil() as usize).clamp(1, 10_000)
}

fn home(robot: &Robot) -> Vector3<f64> {
    let mut h = Vector3::zeros();
    for (k, v) in robot.home_pose().iter().take(3).enumerate() {
        h[k] = *v;
    }
    h
}

impl Plant {
    /// At rest at `position_in_world_m` with cables pre-stretched to `tension_n`, RK4 steps of
    /// `period_s / substeps_per_period(robot, period_s)`. Allocates (once).
    pub fn new(
        robot: &Robot,
        position_in_world_m: [f64; 3],
        tension_n: &[f64; MAX_CABLES],
        period_s: f64,
    ) -> Result<Self, SimError> {
        let k = substeps_per_period(robot, period_s);
        let params = SimParams {
            dt_s: period_s / k as f64,
            ..SimParams::default()
        };
        Self::with_params(robot, position_in_world_m, tension_n, params)
    }

    /// Like [`Plant::new`] with explicit simulator settings (step, damping scales).
    pub fn with_params(
        robot: &Robot,
        position_in_world_m: [f64; 3],
        tension_n: &[f64; MAX_CABLES],
        params: SimParams,
    ) -> Result<Self, SimError> {
        let motion = robot.motion();
        if !matches!(
            motion,
            MotionType::PlanarPointMass | MotionType::SpatialPointMass
        ) {
            return Err(SimError::UnsupportedMotion {
                motion: motion.as_str(),
            });
        }
        let dim = robot.dof();
        let n = robot.n_cables().min(MAX_CABLES);
        let zeros = [0.0; 3];
        let mut tau = [0.0; MAX_CABLES];
        for i in 0..n {
            tau[i] = tension_n[i].max(0.0);
        }
        let sim = Simulator::new(
            robot,
            &position_in_world_m[..dim],
            &zeros[..dim],
            &tau[..n],
            params,
        )?;
        let home = home(robot);
        let mut p = Self {
            sim,
            n,
            dim,
            offset_rad: [0.0; MAX_CABLES],
            winch: [Winch::new(1.0, 0.0, 0.0); MAX_CABLES],
            ea_n: [1.0; MAX_CABLES],
            k_brake: [0.0; MAX_CABLES],
            d_brake: [0.0; MAX_CABLES],
            lock_rad: [0.0; MAX_CABLES],
            drum_torque: [0.0; MAX_CABLES],
            st: PlantState {
                t_s: 0.0,
                position_in_world_m,
                velocity_in_world_m_s: [0.0; 3],
                beta_rad: [0.0; MAX_CABLES],
                beta_rate_rad_s: [0.0; MAX_CABLES],
                tension_n: [0.0; MAX_CABLES],
                motor_torque_nm: [0.0; MAX_CABLES],
                slip_factor: [1.0; MAX_CABLES],
                cut: [false; MAX_CABLES],
                braked: false,
            },
        };
        let omega = 2.0 * core::f64::consts::PI * 100.0;
        for (i, c) in robot.cables().iter().take(n).enumerate() {
            let a = c.anchor_in_world - c.attachment_in_platform;
            let l_home = (a - home).norm();
            let rest = p.sim.initial_lengths_m()[i] / (1.0 + tau[i] / c.axial_stiffness_n);
            p.offset_rad[i] = (l_home - rest) / c.drum_radius_m;
            p.winch[i] = Winch::from_cable(c);
            p.ea_n[i] = c.axial_stiffness_n;
            p.k_brake[i] = c.winch_inertia_kg_m2 * omega * omega;
            p.d_brake[i] = 2.0 * omega * c.winch_inertia_kg_m2;
        }
        p.drum_torque[..n].copy_from_slice(&p.sim.torques_nm()[..n]);
        p.st.motor_torque_nm[..n].copy_from_slice(&p.sim.torques_nm()[..n]);
        p.refresh();
        Ok(p)
    }

    fn refresh(&mut self) {
        let mut x = [0.0; 3];
        let mut v = [0.0; 3];
        // lengths match `dim` by construction, so these cannot fail
        let _ = self.sim.pose(&mut x[..self.dim]);
        let _ = self.sim.twist(&mut v[..self.dim]);
        self.st.t_s = self.sim.time_s();
        self.st.position_in_world_m = x;
        self.st.velocity_in_world_m_s = v;
        for i in 0..self.n {
            self.st.beta_rad[i] = self.sim.winch_angles_rad()[i] + self.offset_rad[i];
            self.st.beta_rate_rad_s[i] = self.sim.winch_rates_rad_s()[i];
            self.st.tension_n[i] = self.sim.tensions_n()[i];
        }
    }

    /// Number of cables.
    pub fn n_cables(&self) -> usize {
        self.n
    }

    /// Current true state.
    pub fn state(&self) -> &PlantState {
        &self.st
    }

    /// The model simulator (e.g. for `energy_j`).
    pub fn simulator(&self) -> &Simulator {
        &self.sim
    }

    /// Advances by `dt_s` (rounded to whole RK4 steps, at least one) with constant motor
    /// torques `torque_nm[..n]` (non-finite entries act as 0). Allocation free.
    pub fn step(&mut self, torque_nm: &[f64; MAX_CABLES], dt_s: f64) {
        if dt_s.is_nan() || dt_s <= 0.0 {
            return;
        }
        let k = ((dt_s / self.sim.dt_s()).round() as usize).max(1);
        for i in 0..self.n {
            self.st.motor_torque_nm[i] = if self.st.braked || !torque_nm[i].is_finite() {
                0.0
            } else {
                torque_nm[i]
            };
        }
        for _ in 0..k {
            for i in 0..self.n {
                self.drum_torque[i] = if self.st.braked {
                    let beta = self.sim.winch_angles_rad()[i];
                    let rate = self.sim.winch_rates_rad_s()[i];
                    let tau = self.sim.tensions_n()[i];
                    // drum-side force f = tau (1 + strain / 2), strain ~ tau / EA (model docs)
                    let f = static_drum_force_n(tau, self.ea_n[i]);
                    self.winch[i].holding_torque_nm(f) + self.k_brake[i] * (self.lock_rad[i] - beta)
                        - self.d_brake[i] * rate
                } else {
                    self.st.slip_factor[i] * self.st.motor_torque_nm[i]
                };
            }
            let _ = self.sim.set_torques(&self.drum_torque[..self.n]);
            self.sim.step();
        }
        self.refresh();
    }

    /// Cuts cable `i` through the model (no tension from now on; its drum spins free unless
    /// braked). Out-of-range indices are ignored.
    pub fn cut_cable(&mut self, i: usize) {
        if i < self.n && self.sim.cut_cable(i).is_ok() {
            self.st.cut[i] = true;
            self.refresh();
        }
    }

    /// From now on only `factor` (clamped to [0, 1]; 1 = no slip) of cable `i`'s motor torque
    /// reaches its drum. Out-of-range indices and NaN are ignored.
    pub fn set_slip(&mut self, i: usize, factor: f64) {
        if i < self.n && !factor.is_nan() {
            self.st.slip_factor[i] = factor.clamp(0.0, 1.0);
        }
    }

    /// Engages (holding the drums at their current angles) or releases all winch brakes.
    pub fn set_brake(&mut self, on: bool) {
        if on && !self.st.braked {
            self.lock_rad[..self.n].copy_from_slice(&self.sim.winch_angles_rad()[..self.n]);
        }
        self.st.braked = on;
    }
}

//! [`Plant`] adapter over `cdpr_model::sim::Simulator` (RK4, elastic unilateral cables,
//! torque-controlled winches, 2.10 / 6.25), the model crate's forward simulator.
//!
//! The model simulator counts winch angles from 0 at the start pose; the wire convention is
//! 0 at the robot's home pose (`beta_i = (L_i0 - l0_i) / r_i`, see `docs/ipc.md`), so the
//! adapter adds the constant offset `(L_i0 - l0_i(start)) / r_i`. The model has no brake;
//! a braked drum is emulated by a stiff drum-position servo holding the angle at which the
//! brake engaged (20 Hz drum mode, damping ratio 0.7, plus the cable's holding torque).

#![allow(clippy::needless_range_loop)] // per-cable loops index several parallel arrays

use cdpr_model::sim::{SimParams, Simulator};
use cdpr_model::{MAX_CABLES, MotionType, Robot};
use nalgebra::Vector3;

use crate::error::SimError;
use crate::plant::{Plant, PlantState};

/// `cdpr-model`'s simulator behind the [`Plant`] trait (point-mass platforms).
#[derive(Debug, Clone)]
pub struct ModelPlant {
    sim: Simulator,
    n: usize,
    dim: usize,
    offset_rad: [f64; MAX_CABLES],
    r_m: [f64; MAX_CABLES],
    k_brake: [f64; MAX_CABLES],
    d_brake: [f64; MAX_CABLES],
    lock_rad: [f64; MAX_CABLES],
    torque: [f64; MAX_CABLES],
    st: PlantState,
}

impl ModelPlant {
    /// At rest at `position_in_world_m` with cables pre-stretched to `tension_n`.
    pub fn new(
        robot: &Robot,
        position_in_world_m: [f64; 3],
        tension_n: &[f64; MAX_CABLES],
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
        let tau: Vec<f64> = tension_n[..n].iter().map(|t| t.max(0.0)).collect();
        let sim = Simulator::new(
            robot,
            &position_in_world_m[..dim],
            &zeros[..dim],
            &tau,
            SimParams::default(),
        )?;
        let mut home = Vector3::zeros();
        for (k, v) in robot.home_pose().iter().take(3).enumerate() {
            home[k] = *v;
        }
        let mut p = Self {
            sim,
            n,
            dim,
            offset_rad: [0.0; MAX_CABLES],
            r_m: [1.0; MAX_CABLES],
            k_brake: [0.0; MAX_CABLES],
            d_brake: [0.0; MAX_CABLES],
            lock_rad: [0.0; MAX_CABLES],
            torque: [0.0; MAX_CABLES],
            st: PlantState {
                t_s: 0.0,
                position_in_world_m,
                velocity_in_world_m_s: [0.0; 3],
                beta_rad: [0.0; MAX_CABLES],
                beta_rate_rad_s: [0.0; MAX_CABLES],
                tension_n: [0.0; MAX_CABLES],
                motor_torque_nm: [0.0; MAX_CABLES],
                cut: [false; MAX_CABLES],
                braked: false,
            },
        };
        let omega = 2.0 * core::f64::consts::PI * 20.0;
        for (i, c) in robot.cables().iter().take(n).enumerate() {
            let a = c.anchor_in_world - c.attachment_in_platform;
            let l_home = (a - home).norm();
            let rest = p.sim.initial_lengths_m()[i] / (1.0 + tau[i] / c.axial_stiffness_n);
            p.offset_rad[i] = (l_home - rest) / c.drum_radius_m;
            p.r_m[i] = c.drum_radius_m;
            p.k_brake[i] = c.winch_inertia_kg_m2 * omega * omega;
            p.d_brake[i] = 2.0 * 0.7 * omega * c.winch_inertia_kg_m2;
        }
        p.torque[..n].copy_from_slice(&p.sim.torques_nm()[..n]);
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
            self.st.motor_torque_nm[i] = self.sim.torques_nm()[i];
        }
    }
}

impl Plant for ModelPlant {
    fn n_cables(&self) -> usize {
        self.n
    }

    fn state(&self) -> &PlantState {
        &self.st
    }

    fn step(&mut self, torque_nm: &[f64; MAX_CABLES], dt_s: f64) {
        let k = ((dt_s / self.sim.dt_s()).round() as usize).max(1);
        for _ in 0..k {
            for i in 0..self.n {
                self.torque[i] = if self.st.braked {
                    let beta = self.sim.winch_angles_rad()[i];
                    let rate = self.sim.winch_rates_rad_s()[i];
                    self.r_m[i] * self.sim.tensions_n()[i]
                        + self.k_brake[i] * (self.lock_rad[i] - beta)
                        - self.d_brake[i] * rate
                } else if torque_nm[i].is_finite() {
                    torque_nm[i]
                } else {
                    0.0
                };
            }
            let _ = self.sim.set_torques(&self.torque[..self.n]);
            self.sim.step();
        }
        self.refresh();
    }

    fn cut_cable(&mut self, i: usize) {
        if i < self.n && self.sim.cut_cable(i).is_ok() {
            self.st.cut[i] = true;
            self.refresh();
        }
    }

    fn set_brake(&mut self, on: bool) {
        if on && !self.st.braked {
            self.lock_rad[..self.n].copy_from_slice(&self.sim.winch_angles_rad()[..self.n]);
        }
        self.st.braked = on;
    }
}

//! The simulated plant behind a small trait: point-mass platform on elastic, unilateral
//! cables wound on winches with inertia and damping.
//!
//! Platform (thesis 2.1 for a point mass): `m p_dd = sum_i tau_i u_i + m g`, `u_i` the unit
//! vector from the platform towards anchor i. Pulley (thesis 2.10):
//! `I_m beta_dd + C_m beta_d + r tau = T` with `T` the motor torque. Cable i is an elastic
//! rope whose unstretched length is `l0_i = L_i0 - r beta_i` (`L_i0` = geometric length at
//! the home pose, the encoder zero): `tau_i = max(0, EA eps + D eps_dot)` with
//! `eps = (L_i - l0_i) / l0_i`; a cut or slack cable carries no tension. Integrated with
//! semi-implicit Euler in sub-steps small enough for the stiffest cable-winch mode.
//!
//! This is the crate's stand-in until `cdpr-model` exposes its forward simulator; anything
//! implementing [`Plant`] can replace it.

#![allow(clippy::needless_range_loop)] // per-cable loops index several parallel arrays

use cdpr_model::{MAX_CABLES, MotionType, Robot};
use nalgebra::Vector3;

use crate::error::SimError;

/// True physical state of the plant (ground truth; the drive publishes only encoder data).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantState {
    /// Simulated time, s.
    pub t_s: f64,
    /// Platform position in world, m (z = 0 for planar robots).
    pub position_in_world_m: [f64; 3],
    /// Platform velocity in world, m/s.
    pub velocity_in_world_m_s: [f64; 3],
    /// Pulley angles beta_i, rad (0 at the home pose for an unstretched cable).
    pub beta_rad: [f64; MAX_CABLES],
    /// Pulley rates, rad/s.
    pub beta_rate_rad_s: [f64; MAX_CABLES],
    /// Cable tensions, N.
    pub tension_n: [f64; MAX_CABLES],
    /// Motor torques applied in the last step, N m.
    pub motor_torque_nm: [f64; MAX_CABLES],
    /// Cables that are cut.
    pub cut: [bool; MAX_CABLES],
    /// Winch brakes engaged (drums locked).
    pub braked: bool,
}

/// What the drive simulator needs from a plant.
pub trait Plant {
    /// Number of cables.
    fn n_cables(&self) -> usize;
    /// Current true state.
    fn state(&self) -> &PlantState;
    /// Advances by `dt_s` with constant motor torques `torque_nm[..n]`. Allocation free.
    fn step(&mut self, torque_nm: &[f64; MAX_CABLES], dt_s: f64);
    /// Cuts cable `i` (no tension from now on; its drum spins free unless braked).
    fn cut_cable(&mut self, i: usize);
    /// Engages / releases all winch brakes.
    fn set_brake(&mut self, on: bool);
}

#[derive(Debug, Clone, Copy)]
struct CableModel {
    anchor_eff: Vector3<f64>,
    l_i0_m: f64,
    r_m: f64,
    inertia: f64,
    damping: f64,
    ea_n: f64,
    d_n_s: f64,
}

/// Elastic point-mass plant (planar or spatial point mass).
#[derive(Debug, Clone)]
pub struct PointMassPlant {
    n: usize,
    planar: bool,
    mass_kg: f64,
    gravity: Vector3<f64>,
    cables: [Option<CableModel>; MAX_CABLES],
    substeps_per_s: f64,
    st: PlantState,
}

fn v3(a: &[f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

impl PointMassPlant {
    /// Builds the plant at rest at `position_in_world_m` with the given initial tensions
    /// (pulley angles chosen so each cable is stretched to exactly that tension).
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
        let planar = motion.is_planar();
        let mut home = Vector3::zeros();
        for (k, v) in robot.home_pose().iter().take(3).enumerate() {
            home[k] = *v;
        }
        let n = robot.n_cables().min(MAX_CABLES);
        let mut cables = [None; MAX_CABLES];
        let mut st = PlantState {
            t_s: 0.0,
            position_in_world_m,
            velocity_in_world_m_s: [0.0; 3],
            beta_rad: [0.0; MAX_CABLES],
            beta_rate_rad_s: [0.0; MAX_CABLES],
            tension_n: [0.0; MAX_CABLES],
            motor_torque_nm: [0.0; MAX_CABLES],
            cut: [false; MAX_CABLES],
            braked: false,
        };
        let p = v3(&position_in_world_m);
        let mut rate_max: f64 = 1.0;
        for (i, c) in robot.cables().iter().take(n).enumerate() {
            let a = c.anchor_in_world - c.attachment_in_platform;
            let m = CableModel {
                anchor_eff: a,
                l_i0_m: (a - home).norm(),
                r_m: c.drum_radius_m,
                inertia: c.winch_inertia_kg_m2,
                damping: c.winch_damping_nm_s_per_rad,
                ea_n: c.axial_stiffness_n,
                d_n_s: c.axial_damping_n_s,
            };
            let l = (a - p).norm();
            let tau = tension_n[i].max(0.0);
            let l0 = l / (1.0 + tau / m.ea_n);
            st.beta_rad[i] = (m.l_i0_m - l0) / m.r_m;
            st.tension_n[i] = tau;
            st.motor_torque_nm[i] = m.r_m * tau;
            // stiffest mode: cable spring between platform mass and winch reflected mass
            let l_min = (0.05 * m.l_i0_m).max(0.02);
            let inv_m = 1.0 / robot.mass_kg() + m.r_m * m.r_m / m.inertia;
            let omega = (m.ea_n / l_min * inv_m).sqrt();
            let gamma = m.d_n_s / l_min * inv_m;
            rate_max = rate_max.max(omega / 0.2).max(gamma / 0.5);
            cables[i] = Some(m);
        }
        Ok(Self {
            n,
            planar,
            mass_kg: robot.mass_kg(),
            gravity: robot.gravity_in_world_m_s2(),
            cables,
            substeps_per_s: rate_max,
            st,
        })
    }

    fn tensions(&mut self, p: &Vector3<f64>, v: &Vector3<f64>, u: &mut [Vector3<f64>; MAX_CABLES]) {
        for i in 0..self.n {
            let Some(c) = self.cables[i] else { continue };
            let d = c.anchor_eff - *p;
            let l = d.norm();
            u[i] = if l > 1e-9 { d / l } else { Vector3::zeros() };
            let l0 = (c.l_i0_m - c.r_m * self.st.beta_rad[i]).max(1e-6);
            let eps = (l - l0) / l0;
            let l_dot = -u[i].dot(v);
            let l0_dot = -c.r_m * self.st.beta_rate_rad_s[i];
            let eps_dot = (l_dot - l0_dot) / l0;
            let tau = if self.st.cut[i] || eps <= 0.0 {
                0.0
            } else {
                (c.ea_n * eps + c.d_n_s * eps_dot).max(0.0)
            };
            self.st.tension_n[i] = tau;
        }
    }
}

impl Plant for PointMassPlant {
    fn n_cables(&self) -> usize {
        self.n
    }

    fn state(&self) -> &PlantState {
        &self.st
    }

    fn step(&mut self, torque_nm: &[f64; MAX_CABLES], dt_s: f64) {
        if dt_s.is_nan() || dt_s <= 0.0 {
            return;
        }
        let k = ((dt_s * self.substeps_per_s).ceil() as usize).clamp(1, 2000);
        let h = dt_s / k as f64;
        let mut p = v3(&self.st.position_in_world_m);
        let mut v = v3(&self.st.velocity_in_world_m_s);
        let mut u = [Vector3::zeros(); MAX_CABLES];
        for _ in 0..k {
            self.tensions(&p, &v, &mut u);
            let mut f = self.gravity * self.mass_kg;
            for i in 0..self.n {
                f += u[i] * self.st.tension_n[i];
            }
            let mut a = f / self.mass_kg;
            if self.planar {
                a.z = 0.0;
            }
            v += a * h;
            p += v * h;
            for i in 0..self.n {
                let Some(c) = self.cables[i] else { continue };
                if self.st.braked {
                    self.st.beta_rate_rad_s[i] = 0.0;
                    continue;
                }
                let t = if torque_nm[i].is_finite() {
                    torque_nm[i]
                } else {
                    0.0
                };
                let w = self.st.beta_rate_rad_s[i];
                let acc = (t - c.damping * w - c.r_m * self.st.tension_n[i]) / c.inertia;
                self.st.beta_rate_rad_s[i] = w + acc * h;
                self.st.beta_rad[i] += self.st.beta_rate_rad_s[i] * h;
            }
        }
        self.tensions(&p, &v, &mut u);
        for i in 0..self.n {
            self.st.motor_torque_nm[i] = if self.st.braked { 0.0 } else { torque_nm[i] };
        }
        self.st.position_in_world_m = p.into();
        self.st.velocity_in_world_m_s = v.into();
        self.st.t_s += dt_s;
    }

    fn cut_cable(&mut self, i: usize) {
        if i < self.n {
            self.st.cut[i] = true;
            self.st.tension_n[i] = 0.0;
        }
    }

    fn set_brake(&mut self, on: bool) {
        self.st.braked = on;
        if on {
            self.st.beta_rate_rad_s = [0.0; MAX_CABLES];
        }
    }
}

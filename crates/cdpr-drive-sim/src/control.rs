//! The drive's own nominal controller: inverse-dynamics feed-forward + PD in task space, a
//! tension distribution (least squares about the mid tensions, clamped to the bounds) and
//! the winch model (thesis 2.10) to turn tensions into motor torques.
//!
//! Allocation free: fixed-size nalgebra types only.

use cdpr_model::{MAX_CABLES, Robot};
use nalgebra::{Matrix3, Vector3};

use crate::trajectory::Reference;

/// Per-cable constants the controller needs.
#[derive(Debug, Clone, Copy, Default)]
struct Winch {
    anchor_eff: Vector3<f64>,
    tmin: f64,
    tmax: f64,
    r: f64,
    inertia: f64,
    damping: f64,
    /// Cable axial stiffness EA, N.
    ea: f64,
    /// Winch velocity gain damping the cable-winch mode, N m s/rad.
    kw: f64,
}

/// Nominal controller state (gains and per-cable constants).
#[derive(Debug, Clone)]
pub struct NominalController {
    n: usize,
    planar: bool,
    mass_kg: f64,
    gravity: Vector3<f64>,
    kp: f64,
    kd: f64,
    w: [Winch; MAX_CABLES],
}

/// Output of one controller evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlOutput {
    /// Tension set-points, N (within bounds).
    pub tension_n: [f64; MAX_CABLES],
    /// Motor torques, N m.
    pub torque_nm: [f64; MAX_CABLES],
}

impl NominalController {
    /// Gains from the bandwidth `bw_hz` and damping ratio `zeta` (Kp = w^2, Kd = 2 zeta w).
    pub fn new(robot: &Robot, bw_hz: f64, zeta: f64) -> Self {
        let n = robot.n_cables().min(MAX_CABLES);
        let omega = 2.0 * core::f64::consts::PI * bw_hz;
        let mut w = [Winch::default(); MAX_CABLES];
        let mut home = Vector3::zeros();
        for (k, v) in robot.home_pose().iter().take(3).enumerate() {
            home[k] = *v;
        }
        for (i, c) in robot.cables().iter().take(n).enumerate() {
            let a = c.anchor_in_world - c.attachment_in_platform;
            let l = (a - home).norm().max(1e-3);
            let k_rot = c.axial_stiffness_n / l * c.drum_radius_m * c.drum_radius_m;
            w[i] = Winch {
                anchor_eff: a,
                tmin: c.tension_min_n,
                tmax: c.tension_max_n,
                r: c.drum_radius_m,
                inertia: c.winch_inertia_kg_m2,
                damping: c.winch_damping_nm_s_per_rad,
                ea: c.axial_stiffness_n,
                kw: 1.4 * (k_rot * c.winch_inertia_kg_m2).sqrt(),
            };
        }
        Self {
            n,
            planar: robot.motion().is_planar(),
            mass_kg: robot.mass_kg(),
            gravity: robot.gravity_in_world_m_s2(),
            kp: omega * omega,
            kd: 2.0 * zeta * omega,
            w,
        }
    }

    /// Tension distribution for the wrench `f` at position `p`: least squares about the
    /// mid tensions (`tau = tau_mid + S^T (S S^T)^-1 (f - S tau_mid)`), clamped to bounds.
    /// Also returns the unit vectors.
    pub fn distribute(
        &self,
        p: &Vector3<f64>,
        f: &Vector3<f64>,
        skip: &[bool; MAX_CABLES],
    ) -> ([f64; MAX_CABLES], [Vector3<f64>; MAX_CABLES]) {
        let mut u = [Vector3::zeros(); MAX_CABLES];
        let mut mid = [0.0; MAX_CABLES];
        let mut sst = Matrix3::zeros();
        let mut s_mid = Vector3::zeros();
        for i in 0..self.n {
            let d = self.w[i].anchor_eff - p;
            let l = d.norm();
            if l > 1e-9 {
                u[i] = d / l;
            }
            if skip[i] {
                continue;
            }
            mid[i] = 0.5 * (self.w[i].tmin + self.w[i].tmax);
            sst += u[i] * u[i].transpose();
            s_mid += u[i] * mid[i];
        }
        if self.planar {
            sst[(2, 2)] += 1.0;
        }
        let lam = sst
            .try_inverse()
            .map(|inv| inv * (f - s_mid))
            .unwrap_or_else(Vector3::zeros);
        let mut tau = [0.0; MAX_CABLES];
        for i in 0..self.n {
            if !skip[i] {
                tau[i] = (mid[i] + u[i].dot(&lam)).clamp(self.w[i].tmin, self.w[i].tmax);
            }
        }
        (tau, u)
    }

    /// Static tensions holding the platform at rest at `p` (for the initial state).
    pub fn static_tensions(&self, p: &[f64; 3]) -> [f64; MAX_CABLES] {
        let pv = Vector3::new(p[0], p[1], p[2]);
        let f = -self.gravity * self.mass_kg;
        self.distribute(&pv, &f, &[false; MAX_CABLES]).0
    }

    /// One evaluation: reference `r`, measured position/velocity, winch rates. Cables marked
    /// in `skip` get zero tension and zero torque. Allocation free.
    pub fn compute(
        &self,
        r: &Reference,
        p: &[f64; 3],
        v: &[f64; 3],
        beta_rate: &[f64; MAX_CABLES],
        skip: &[bool; MAX_CABLES],
    ) -> ControlOutput {
        let pv = Vector3::new(p[0], p[1], p[2]);
        let vv = Vector3::new(v[0], v[1], v[2]);
        let (pd, vd, ad) = (Vector3::from(r.p), Vector3::from(r.v), Vector3::from(r.a));
        let acc = ad + (pd - pv) * self.kp + (vd - vv) * self.kd;
        let mut f = acc * self.mass_kg - self.gravity * self.mass_kg;
        if self.planar {
            f.z = 0.0;
        }
        let (tau, u) = self.distribute(&pv, &f, skip);
        let mut torque = [0.0; MAX_CABLES];
        for i in 0..self.n {
            if skip[i] {
                continue;
            }
            let w = &self.w[i];
            // beta = (L0 - L)/r, L_dot = -u.v  =>  beta_dot = u.v / r (rigid cable)
            let beta_dot_d = u[i].dot(&vd) / w.r;
            let beta_dd_d = u[i].dot(&ad) / w.r;
            // thesis 2.10: T = I beta_dd + C beta_d + r f, plus winch velocity damping; f =
            // tau (1 + tau / (2 EA)) is the elastic cable's drum-side force (cdpr-model's
            // simulator), so that the drive holds a static pose exactly
            let f = tau[i] * (1.0 + 0.5 * tau[i] / w.ea);
            torque[i] = w.inertia * beta_dd_d
                + w.damping * beta_rate[i]
                + w.r * f
                + w.kw * (beta_dot_d - beta_rate[i]);
        }
        ControlOutput {
            tension_n: tau,
            torque_nm: torque,
        }
    }
}

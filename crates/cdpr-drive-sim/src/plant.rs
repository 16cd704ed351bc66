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
//! * Rigid bodies (`planar_rigid_body`, `spatial_rigid_body`): the pose and twist are the
//!   model's generalised coordinates (`cdpr_model::rotation`: orientation as the rotation
//!   vector platform -> world, planar `[x, y, phi]`; twist `[v; omega]` with `omega` in
//!   world), reported in [`PlantState::pose`] / [`PlantState::twist`] and split into
//!   position / orientation and velocity / angular rate.
//!
//! [`Plant::step`] is allocation free (fixed-size arrays only).

#![allow(clippy::needless_range_loop)] // per-cable loops index several parallel arrays

use cdpr_model::kinematics::Kinematics;
use cdpr_model::sim::{SimParams, Simulator, static_drum_force_n};
use cdpr_model::winch::Winch;
use cdpr_model::{MAX_CABLES, MAX_DOF, MotionType, Robot};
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
    /// Platform orientation, rotation vector platform -> world, rad (planar rigid bodies:
    /// `[0, 0, phi]`; point masses: 0).
    pub orientation_rad: [f64; 3],
    /// Platform angular velocity in world, rad/s (planar rigid bodies: `[0, 0, phi_dot]`;
    /// point masses: 0).
    pub angular_rate_rad_s: [f64; 3],
    /// Pose in the robot's generalised coordinates (first `dof` entries, see
    /// `cdpr_model::rotation`), m and rad.
    pub pose: [f64; MAX_DOF],
    /// Twist in the robot's generalised coordinates (first `dof` entries: `[v; omega]`,
    /// world), m/s and rad/s.
    pub twist: [f64; MAX_DOF],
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

/// `cdpr-model`'s simulator as the drive's plant, for every motion type.
#[derive(Debug, Clone)]
pub struct Plant {
    sim: Simulator,
    motion: MotionType,
    n: usize,
    dim: usize,
    offset_rad: [f64; MAX_CABLES],
    winch: [Winch; MAX_CABLES],
    ea_n: [f64; MAX_CABLES],
    k_brake: [f64; MAX_CABLES],
    d_brake: [f64; MAX_CABLES],
    lock_rad: [f64; MAX_CABLES],
    drum_torque: [f64; MAX_CABLES],
    /// Coulomb friction torque of each winch, N m (0: none; plant mismatch).
    coulomb_nm: [f64; MAX_CABLES],
    /// Constant motor torque bias reaching each drum, N m (0: none; fault `torque_bias`).
    bias_nm: [f64; MAX_CABLES],
    /// Counterweight cables (no motor: `cdpr_model::sim` holds their weight as the drum
    /// torque; their reported motor torque is 0).
    counterweight: [bool; MAX_CABLES],
    st: PlantState,
}

/// Drum rate below which the Coulomb friction torque is scaled down linearly to 0, rad/s
/// (a regularised sign: the explicit RK4 steps hold the torque over a sub-step, a hard sign
/// would chatter at rest).
pub const COULOMB_RATE_BAND_RAD_S: f64 = 0.05;

/// RK4 sub-steps per drive period: at least `period / MAX_SUBSTEP_S`, and enough for the
/// stiffest cable-winch mode (cable shortened to 5 % of its home length, platform mass and
/// the drum's reflected mass in series; for rigid bodies also the rotational inverse mass
/// `(r x u)^T I_w^-1 (r x u)` of the attachment at the home pose): `omega h <= 0.2`,
/// `gamma h <= 0.5`.
pub fn substeps_per_period(robot: &Robot, period_s: f64) -> usize {
    let home = home(robot);
    let rot = rotational_inverse_mass(robot);
    let mut rate: f64 = 1.0 / MAX_SUBSTEP_S;
    for (i, c) in robot.cables().iter().enumerate() {
        let a = c.anchor_in_world - c.attachment_in_platform;
        let l_min = (0.05 * (a - home).norm()).max(0.02);
        let mut inv_m = 1.0 / robot.mass_kg() + c.drum_radius_m.powi(2) / c.winch_inertia_kg_m2;
        if let Some(r) = rot.get(i) {
            inv_m += r;
        }
        let omega = (c.axial_stiffness_n / l_min * inv_m).sqrt();
        let gamma = c.axial_damping_n_s / l_min * inv_m;
        rate = rate.max(omega / 0.2).max(gamma / 0.5);
    }
    ((period_s * rate).ceil() as usize).clamp(1, 10_000)
}

/// Per cable, `(r x u)^T I_w^-1 (r x u)` at the home pose, 1/kg (rigid bodies only; empty
/// for point masses and when the inertia is singular).
fn rotational_inverse_mass(robot: &Robot) -> Vec<f64> {
    let motion = robot.motion();
    if !motion.is_rigid() {
        return Vec::new();
    }
    let mut ik = Kinematics::new(robot);
    if ik.update(robot.home_pose()).is_err() {
        return Vec::new();
    }
    let r = *ik.rotation();
    let ip = robot.inertia_in_platform_kg_m2();
    let mut out = Vec::with_capacity(robot.n_cables());
    for i in 0..robot.n_cables() {
        let m = ik.lever_arms_in_world()[i].cross(&ik.unit_vectors()[i]);
        let v = if motion.is_planar() {
            let izz = ip[(2, 2)];
            if izz > 0.0 { m.z * m.z / izz } else { 0.0 }
        } else {
            match (r * ip * r.transpose()).try_inverse() {
                Some(inv) => m.dot(&(inv * m)),
                None => 0.0,
            }
        };
        out.push(v);
    }
    out
}

fn home(robot: &Robot) -> Vector3<f64> {
    let mut h = Vector3::zeros();
    let d = robot.motion().point_dim();
    for (k, v) in robot.home_pose().iter().take(d).enumerate() {
        h[k] = *v;
    }
    h
}

/// The pose (generalised coordinates, first `dof` entries) of a platform at
/// `position_in_world_m` with orientation `orientation_rad` (rotation vector, world; planar
/// rigid bodies take its z component as the angle; point masses ignore it).
pub fn pose_of(
    motion: MotionType,
    position_in_world_m: &[f64; 3],
    orientation_rad: &[f64; 3],
) -> [f64; MAX_DOF] {
    let mut x = [0.0; MAX_DOF];
    let d = motion.point_dim();
    x[..d].copy_from_slice(&position_in_world_m[..d]);
    match motion {
        MotionType::PlanarRigidBody => x[2] = orientation_rad[2],
        MotionType::SpatialRigidBody => x[3..6].copy_from_slice(orientation_rad),
        _ => {}
    }
    x
}

impl Plant {
    /// At rest at `position_in_world_m` (rigid bodies: with the identity orientation) with
    /// cables pre-stretched to `tension_n`, RK4 steps of
    /// `period_s / substeps_per_period(robot, period_s)`. Allocates (once).
    pub fn new(
        robot: &Robot,
        position_in_world_m: [f64; 3],
        tension_n: &[f64; MAX_CABLES],
        period_s: f64,
    ) -> Result<Self, SimError> {
        let pose = pose_of(robot.motion(), &position_in_world_m, &[0.0; 3]);
        Self::at_pose(robot, &pose, tension_n, period_s)
    }

    /// At rest at `pose` (generalised coordinates, first `dof` entries used) with cables
    /// pre-stretched to `tension_n`, RK4 steps as in [`Plant::new`]. Allocates (once).
    pub fn at_pose(
        robot: &Robot,
        pose: &[f64; MAX_DOF],
        tension_n: &[f64; MAX_CABLES],
        period_s: f64,
    ) -> Result<Self, SimError> {
        let k = substeps_per_period(robot, period_s);
        let params = SimParams {
            dt_s: period_s / k as f64,
            ..SimParams::default()
        };
        Self::at_pose_with_params(robot, pose, tension_n, params)
    }

    /// Like [`Plant::new`] with explicit simulator settings (step, damping scales).
    pub fn with_params(
        robot: &Robot,
        position_in_world_m: [f64; 3],
        tension_n: &[f64; MAX_CABLES],
        params: SimParams,
    ) -> Result<Self, SimError> {
        let pose = pose_of(robot.motion(), &position_in_world_m, &[0.0; 3]);
        Self::at_pose_with_params(robot, &pose, tension_n, params)
    }

    /// Like [`Plant::at_pose`] with explicit simulator settings (step, damping scales).
    pub fn at_pose_with_params(
        robot: &Robot,
        pose: &[f64; MAX_DOF],
        tension_n: &[f64; MAX_CABLES],
        params: SimParams,
    ) -> Result<Self, SimError> {
        let motion = robot.motion();
        let dim = robot.dof();
        let n = robot.n_cables().min(MAX_CABLES);
        let zeros = [0.0; MAX_DOF];
        let mut tau = [0.0; MAX_CABLES];
        for i in 0..n {
            tau[i] = tension_n[i].max(0.0);
        }
        let sim = Simulator::new(robot, &pose[..dim], &zeros[..dim], &tau[..n], params)?;
        let home = home(robot);
        // rigid bodies: home lengths from the IK at the home pose (with its orientation)
        let mut home_len = [f64::NAN; MAX_CABLES];
        if motion.is_rigid() {
            let mut ik = Kinematics::new(robot);
            ik.update(robot.home_pose())?;
            home_len[..n].copy_from_slice(&ik.lengths_m()[..n]);
        }
        let mut position_in_world_m = [0.0; 3];
        let pd = motion.point_dim();
        position_in_world_m[..pd].copy_from_slice(&pose[..pd]);
        let mut p = Self {
            sim,
            motion,
            n,
            dim,
            offset_rad: [0.0; MAX_CABLES],
            winch: [Winch::new(1.0, 0.0, 0.0); MAX_CABLES],
            ea_n: [1.0; MAX_CABLES],
            k_brake: [0.0; MAX_CABLES],
            d_brake: [0.0; MAX_CABLES],
            lock_rad: [0.0; MAX_CABLES],
            drum_torque: [0.0; MAX_CABLES],
            coulomb_nm: [0.0; MAX_CABLES],
            bias_nm: [0.0; MAX_CABLES],
            counterweight: [false; MAX_CABLES],
            st: PlantState {
                t_s: 0.0,
                position_in_world_m,
                velocity_in_world_m_s: [0.0; 3],
                orientation_rad: [0.0; 3],
                angular_rate_rad_s: [0.0; 3],
                pose: *pose,
                twist: [0.0; MAX_DOF],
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
            let l_home = if motion.is_rigid() {
                home_len[i]
            } else {
                let a = c.anchor_in_world - c.attachment_in_platform;
                (a - home).norm()
            };
            let rest = p.sim.initial_lengths_m()[i] / (1.0 + tau[i] / c.axial_stiffness_n);
            p.offset_rad[i] = (l_home - rest) / c.drum_radius_m;
            p.winch[i] = Winch::from_cable(c);
            p.ea_n[i] = c.axial_stiffness_n;
            p.k_brake[i] = c.winch_inertia_kg_m2 * omega * omega;
            p.d_brake[i] = 2.0 * omega * c.winch_inertia_kg_m2;
        }
        p.drum_torque[..n].copy_from_slice(&p.sim.torques_nm()[..n]);
        p.st.motor_torque_nm[..n].copy_from_slice(&p.sim.torques_nm()[..n]);
        for (i, c) in robot.cables().iter().take(n).enumerate() {
            if c.is_counterweight() {
                p.counterweight[i] = true;
                p.st.motor_torque_nm[i] = 0.0;
            }
        }
        p.refresh();
        Ok(p)
    }

    fn refresh(&mut self) {
        let mut x = [0.0; MAX_DOF];
        let mut v = [0.0; MAX_DOF];
        // lengths match `dim` by construction, so these cannot fail
        let _ = self.sim.pose(&mut x[..self.dim]);
        let _ = self.sim.twist(&mut v[..self.dim]);
        self.st.t_s = self.sim.time_s();
        let pd = self.motion.point_dim();
        let (mut p, mut pv) = ([0.0; 3], [0.0; 3]);
        p[..pd].copy_from_slice(&x[..pd]);
        pv[..pd].copy_from_slice(&v[..pd]);
        self.st.position_in_world_m = p;
        self.st.velocity_in_world_m_s = pv;
        match self.motion {
            MotionType::PlanarRigidBody => {
                self.st.orientation_rad = [0.0, 0.0, x[2]];
                self.st.angular_rate_rad_s = [0.0, 0.0, v[2]];
            }
            MotionType::SpatialRigidBody => {
                self.st.orientation_rad = [x[3], x[4], x[5]];
                self.st.angular_rate_rad_s = [v[3], v[4], v[5]];
            }
            _ => {}
        }
        self.st.pose = x;
        self.st.twist = v;
        for i in 0..self.n {
            self.st.beta_rad[i] = self.sim.winch_angles_rad()[i] + self.offset_rad[i];
            self.st.beta_rate_rad_s[i] = self.sim.winch_rates_rad_s()[i];
            self.st.tension_n[i] = self.sim.tensions_n()[i];
        }
    }

    /// Motion type of the platform.
    pub fn motion(&self) -> MotionType {
        self.motion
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
            self.st.motor_torque_nm[i] =
                if self.st.braked || !torque_nm[i].is_finite() || self.counterweight[i] {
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
                    let mut d = self.st.slip_factor[i] * self.st.motor_torque_nm[i];
                    if self.bias_nm[i] != 0.0 {
                        d += self.bias_nm[i];
                    }
                    if self.coulomb_nm[i] > 0.0 {
                        let rate = self.sim.winch_rates_rad_s()[i];
                        let sat = (rate / COULOMB_RATE_BAND_RAD_S).clamp(-1.0, 1.0);
                        d -= self.coulomb_nm[i] * sat;
                    }
                    d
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

    /// Coulomb friction torque of each winch, N m (first `n_cables` entries; negative and
    /// non-finite entries act as 0): the drum receives `k T - F_c sat(beta_dot / band)` with
    /// `band` = [`COULOMB_RATE_BAND_RAD_S`] (not while braked). Default 0.
    pub fn set_coulomb_friction(&mut self, coulomb_nm: &[f64]) {
        for (i, f) in coulomb_nm.iter().take(self.n).enumerate() {
            self.coulomb_nm[i] = if f.is_finite() { f.max(0.0) } else { 0.0 };
        }
    }

    /// From now on a constant `bias_nm` adds to cable `i`'s motor torque at the drum (a motor
    /// torque bias the drive does not see: the reported motor torque stays the commanded one).
    /// Out-of-range indices and non-finite values are ignored; 0 removes the bias.
    pub fn set_torque_bias(&mut self, i: usize, bias_nm: f64) {
        if i < self.n && bias_nm.is_finite() {
            self.bias_nm[i] = bias_nm;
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

//! The drive's own nominal controller: inverse-dynamics feed-forward + PD in task space, the
//! model's tension distribution (`cdpr_model::tension::distribute_tensions_over`: minimum norm
//! about the mid tensions, re-solved with every cable that leaves its limits fixed at that
//! limit) and the model's winch equation (thesis 2.10, `cdpr_model::winch`) to turn tensions
//! into motor torques.
//!
//! Rigid bodies ([`NominalController::compute_rigid`]): the same structure in the generalised
//! coordinates of `cdpr_model::rotation`: the pose error `e = twist_between(x, x_d)`
//! (position difference and the rotation vector of `R_d R^T`, world), the task-space
//! acceleration `a_d + Kp e + Kd (xi_d - xi)`, the cable wrench of the inverse dynamics
//! `M(x) xi_dot - (w_ext - c(xi))` (`cdpr_model::dynamics::Dynamics`: mass matrix, gyroscopic
//! bias and gravity), the model's tension distribution at the measured pose and the winch
//! equation with the drum rates and accelerations of the model's Jacobian.
//!
//! Allocation free: fixed-size types and the model's preallocated kinematics only.

use cdpr_model::dynamics::Dynamics;
use cdpr_model::kinematics::Kinematics;
use cdpr_model::rotation::twist_between;
use cdpr_model::sim::static_drum_force_n;
use cdpr_model::tension::{DistributionStatus, distribute_tensions_over};
use cdpr_model::winch::Winch;
use cdpr_model::{MAX_CABLES, MAX_DOF, MotionType, Robot};
use nalgebra::Vector3;

use crate::trajectory::Reference;

/// Per-cable constants the controller needs.
#[derive(Debug, Clone, Copy)]
struct CableCtl {
    anchor_eff: Vector3<f64>,
    tmin: f64,
    /// Drum radius, inertia and viscous damping (2.10).
    winch: Winch,
    /// Cable axial stiffness EA, N.
    ea: f64,
    /// Winch velocity gain damping the cable-winch mode, N m s/rad.
    kw: f64,
}

/// Nominal controller state (gains, per-cable constants, the robot and its kinematics for the
/// tension distribution).
#[derive(Debug, Clone)]
pub struct NominalController {
    robot: Robot,
    ik: Kinematics,
    dynamics: Dynamics,
    motion: MotionType,
    n: usize,
    planar: bool,
    mass_kg: f64,
    gravity: Vector3<f64>,
    kp: f64,
    kd: f64,
    w: [CableCtl; MAX_CABLES],
    /// Counterweight cables (bit i): no motor; while not in `skip` their constant tension
    /// `m3 |g|` is a known external force of the distribution (`cdpr_model::tension`).
    counterweight: u16,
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
        let mut w = [CableCtl {
            anchor_eff: Vector3::zeros(),
            tmin: 0.0,
            winch: Winch::new(1.0, 0.0, 0.0),
            ea: 1.0,
            kw: 0.0,
        }; MAX_CABLES];
        let mut home = Vector3::zeros();
        let d = robot.motion().point_dim();
        for (k, v) in robot.home_pose().iter().take(d).enumerate() {
            home[k] = *v;
        }
        for (i, c) in robot.cables().iter().take(n).enumerate() {
            let a = c.anchor_in_world - c.attachment_in_platform;
            let l = (a - home).norm().max(1e-3);
            let k_rot = c.axial_stiffness_n / l * c.drum_radius_m * c.drum_radius_m;
            w[i] = CableCtl {
                anchor_eff: a,
                tmin: c.tension_min_n,
                winch: Winch::from_cable(c),
                ea: c.axial_stiffness_n,
                kw: 1.4 * (k_rot * c.winch_inertia_kg_m2).sqrt(),
            };
        }
        Self {
            robot: robot.clone(),
            ik: Kinematics::new(robot),
            dynamics: Dynamics::new(robot),
            motion: robot.motion(),
            n,
            planar: robot.motion().is_planar(),
            mass_kg: robot.mass_kg(),
            gravity: robot.gravity_in_world_m_s2(),
            kp: omega * omega,
            kd: 2.0 * zeta * omega,
            w,
            counterweight: robot.counterweight_mask(),
        }
    }

    /// Tension distribution for the wrench `f` (world, N) at position `p` (world, m) over the
    /// cables not in `skip` (those carry nothing): `cdpr-model`'s distribution (minimum norm
    /// about the mid tensions, re-solved with violating cables fixed at their limits; clamped
    /// to the limits when it reports infeasible). Also returns the unit vectors (platform ->
    /// anchor) and the distribution's status. Allocation free.
    pub fn distribute(
        &mut self,
        p: &Vector3<f64>,
        f: &Vector3<f64>,
        skip: &[bool; MAX_CABLES],
    ) -> (
        [f64; MAX_CABLES],
        [Vector3<f64>; MAX_CABLES],
        DistributionStatus,
    ) {
        distribute_with(&self.robot, &self.w, &mut self.ik, p, f, skip)
    }

    /// Static tensions holding the platform at rest at `p` (for the initial state; see
    /// `DriveSim::new`, which refuses a start pose where they do not exist).
    pub fn static_tensions(&self, p: &[f64; 3]) -> [f64; MAX_CABLES] {
        let pv = Vector3::new(p[0], p[1], p[2]);
        let mut f = -self.gravity * self.mass_kg;
        if self.planar {
            f.z = 0.0;
        }
        let mut ik = Kinematics::new(&self.robot);
        distribute_with(&self.robot, &self.w, &mut ik, &pv, &f, &[false; MAX_CABLES]).0
    }

    /// One evaluation: reference `r`, measured position/velocity, winch rates. Cables marked
    /// in `skip` get zero tension and zero torque. Allocation free.
    pub fn compute(
        &mut self,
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
        let (tau, u, _) = self.distribute(&pv, &f, skip);
        let mut torque = [0.0; MAX_CABLES];
        for i in 0..self.n {
            // counterweights: no motor (their constant force is in the distribution)
            if skip[i] || self.counterweight & (1 << i) != 0 {
                continue;
            }
            let w = &self.w[i];
            // beta = (L0 - L)/r, L_dot = -u.v  =>  beta_dot = u.v / r (rigid cable); the drum
            // acceleration keeps only the reference acceleration along the cable, L_dd ~ -u.a
            let beta_dot_d = w.winch.drum_rate_rad_s(-u[i].dot(&vd));
            let beta_dd_d = w.winch.drum_acceleration_from_length_rad_s2(-u[i].dot(&ad));
            // thesis 2.10: T = I beta_dd + C beta_d + r f, plus winch velocity damping; f =
            // tau (1 + tau / (2 EA)) is the elastic cable's drum-side force (cdpr-model's
            // simulator), so that the drive holds a static pose exactly
            let f = static_drum_force_n(tau[i], w.ea);
            torque[i] = w.winch.motor_torque_nm(f, beta_rate[i], beta_dd_d)
                + w.kw * (beta_dot_d - beta_rate[i]);
        }
        ControlOutput {
            tension_n: tau,
            torque_nm: torque,
        }
    }

    /// One evaluation for a rigid body (see the module docs): reference `r`, measured pose
    /// and twist (generalised coordinates of `cdpr_model::rotation`, first `dof` entries:
    /// orientation as the rotation vector, angular velocity in world), winch rates. Cables
    /// in `skip` get zero tension and torque. On a degenerate pose (IK fails) every cable
    /// gets its lower limit and its holding torque. Works for point masses too (without the
    /// point-mass path's simplifications), but [`Self::compute`] is the point-mass
    /// controller. Allocation free.
    pub fn compute_rigid(
        &mut self,
        r: &Reference,
        pose: &[f64; MAX_DOF],
        twist: &[f64; MAX_DOF],
        beta_rate: &[f64; MAX_CABLES],
        skip: &[bool; MAX_CABLES],
    ) -> ControlOutput {
        let motion = self.motion;
        let nd = motion.dof();
        let (xd, xid, ad) = (r.pose(motion), r.twist(motion), r.twist_rate(motion));
        let mut e = [0.0; MAX_DOF];
        twist_between(motion, &pose[..nd], &xd[..nd], &mut e[..nd]);
        let mut acc = [0.0; MAX_DOF];
        for k in 0..nd {
            acc[k] = ad[k] + self.kp * e[k] + self.kd * (xid[k] - twist[k]);
        }
        let mut tau = [0.0; MAX_CABLES];
        let mut bd_d = [0.0; MAX_CABLES];
        let mut bdd_d = [0.0; MAX_CABLES];
        let n = self.n;
        let mut active: u16 = 0;
        for (i, s) in skip.iter().enumerate().take(n) {
            if !s {
                active |= 1 << i;
            }
        }
        let ok = self.dynamics.update(&pose[..nd], &twist[..nd]).is_ok() && {
            let mut mm = [[0.0; MAX_DOF]; MAX_DOF];
            self.dynamics.mass_matrix(&mut mm);
            let mut bias = [0.0; MAX_DOF];
            self.dynamics.bias_wrench(&twist[..nd], &mut bias[..nd]);
            let mut w = [0.0; MAX_DOF];
            for p in 0..nd {
                w[p] = (0..nd).map(|q| mm[p][q] * acc[q]).sum::<f64>() - bias[p];
            }
            let jac = self.dynamics.jacobian();
            distribute_tensions_over(
                &self.robot,
                self.dynamics.kinematics(),
                &w[..nd],
                active,
                &mut tau[..n],
            )
            .is_ok()
                && jac.pulley_rates(&xid[..nd], &mut bd_d[..n]).is_ok()
                && jac
                    .pulley_accelerations(&twist[..nd], &acc[..nd], &mut bdd_d[..n])
                    .is_ok()
                && tau[..n].iter().all(|t| t.is_finite())
        };
        let mut torque = [0.0; MAX_CABLES];
        for i in 0..n {
            if skip[i] {
                tau[i] = 0.0;
                continue;
            }
            if self.counterweight & (1 << i) != 0 {
                continue;
            }
            let w = &self.w[i];
            if !ok {
                tau[i] = w.tmin;
                torque[i] = w.winch.holding_torque_nm(static_drum_force_n(w.tmin, w.ea));
                continue;
            }
            // thesis 2.10 with the elastic cable's drum-side force, plus winch velocity damping
            let f = static_drum_force_n(tau[i], w.ea);
            torque[i] = w.winch.motor_torque_nm(f, beta_rate[i], bdd_d[i])
                + w.kw * (bd_d[i] - beta_rate[i]);
        }
        ControlOutput {
            tension_n: tau,
            torque_nm: torque,
        }
    }
}

/// [`NominalController::distribute`] with the kinematics workspace passed in.
fn distribute_with(
    robot: &Robot,
    w: &[CableCtl; MAX_CABLES],
    ik: &mut Kinematics,
    p: &Vector3<f64>,
    f: &Vector3<f64>,
    skip: &[bool; MAX_CABLES],
) -> (
    [f64; MAX_CABLES],
    [Vector3<f64>; MAX_CABLES],
    DistributionStatus,
) {
    let n = robot.n_cables().min(MAX_CABLES);
    let mut u = [Vector3::zeros(); MAX_CABLES];
    for i in 0..n {
        let d = w[i].anchor_eff - p;
        let l = d.norm();
        if l > 1e-9 {
            u[i] = d / l;
        }
    }
    let dim = if robot.motion().is_planar() { 2 } else { 3 };
    let mut active: u16 = 0;
    for (i, s) in skip.iter().enumerate().take(n) {
        if !s {
            active |= 1 << i;
        }
    }
    let mut tau = [0.0; MAX_CABLES];
    // the pose and wrench have the robot's point dimension, so these cannot fail; on a
    // failure the tensions stay at the lower limits (status infeasible)
    let solved = ik.update(&p.as_slice()[..dim]).and_then(|_| {
        distribute_tensions_over(robot, ik, &f.as_slice()[..dim], active, &mut tau[..n])
    });
    let (status, failed) = match solved {
        Ok(st) => (st, tau[..n].iter().any(|t| !t.is_finite())),
        Err(_) => (DistributionStatus::Infeasible, true),
    };
    for i in 0..n {
        tau[i] = if skip[i] {
            0.0
        } else if failed {
            w[i].tmin
        } else {
            tau[i]
        };
    }
    (tau, u, status)
}

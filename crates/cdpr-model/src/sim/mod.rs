//! Forward simulator: platform (point mass or rigid body), torque-controlled
//! winches with inertia and viscous damping, unilateral elastic cables.
//! Fixed-step RK4; `step` is real-time safe (no allocation).
//!
//! Model, cable i (numbered from 0):
//! * unwound length `L_u,i = L_rest,i - r_i beta_i` (beta as in 2.2a);
//! * stretch `e_i = L_i - L_u,i` with `L_i` the geometric length (2.1);
//! * tension `tau_i = max(0, EA_i e_i / L_u,i + d_i e_dot_i / L_u,i)` if
//!   `e_i > 0` and the cable is intact, else 0 (a cable cannot push; a broken
//!   cable carries nothing);
//! * winch: `T_i = i_i beta_dd_i + c_i beta_dot_i + r_i f_i` (2.10 / 6.25, integrated
//!   as `beta_dd = (T - c beta_dot - r f) / i`, [`crate::winch::Winch`]),
//!   with `f_i = tau_i + EA_i e_i^2 / (2 L_u,i^2)` the exact drum-side force of
//!   the strain energy `EA e^2 / (2 L_u)` (differs from tau_i by the factor
//!   `1 + strain / 2`; this keeps the undamped model exactly conservative; at rest
//!   [`static_drum_force_n`]);
//! * platform: `m a = sum tau_i u_i + m g`, `I_w omega_dot + omega x I_w omega
//!   = sum r_i x tau_i u_i` (world frame), orientation as a unit quaternion.
//!
//! A broken cable's winch keeps receiving its torque: `T = I beta_dd + C beta_dot`.
//!
//! Counterweight cables ([`crate::CableKind::Counterweight`], the thesis prototype's third
//! cable): a mass `m3` hangs from the cable's far end over a free, massless pulley at the
//! anchor. With `h` the mass's descent, the hanging part of the cable shortens by `h` when the
//! platform side lengthens, so (inextensible) `h_dd = -L_dd` and the mass obeys
//! `m3 h_dd = m3 |g| - tau`, i.e. `tau = m3 (|g| + L_dd)`: the tension is `m3 |g|` at rest and
//! adds the counterweight's inertia `m3` along the cable in motion. For the platform (point
//! mass) this is `(m I + m3 u u^T) a = sum_winches tau_i u_i + m g + m3 (|g| + |v_perp|^2 / L) u`
//! (`L_dd = -u.a + |v_perp|^2 / L`, `v_perp` the velocity across the cable). The simulator
//! integrates it as a winch of drum radius 1 m (`beta` = the mass's descent `h`, m), inertia
//! `m3` (kg m^2 at r = 1 m), no damping and the constant motor torque `m3 |g|` (N m at 1 m):
//! its winch equation `m3 beta_dd = m3 |g| - f` is the mass's equation above with the cable's
//! elasticity kept (`f` the drum-side force). [`Simulator::set_torques`] leaves that torque
//! alone (no command reaches a counterweight); [`Simulator::cut_cable`] releases it (the
//! electromagnet: tension 0 from then on). The pulley's friction and inertia and the mass
//! reaching the pulley or the floor are not modelled. [`Simulator::energy_j`] counts the
//! mass's potential energy `-m3 |g| h`.

use crate::MAX_CABLES;
use crate::error::{ModelError, check_slice};
use crate::kinematics::{Jacobian, Kinematics, check_out};
use crate::robot::{MotionType, Robot};
use crate::rotation::vector_from_rotation;
use crate::winch::Winch;
use nalgebra::{Matrix3, UnitQuaternion, Vector3};

mod model;
use model::axpy;

/// Simulator settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimParams {
    /// Fixed RK4 step, s.
    pub dt_s: f64,
    /// Multiplies every winch viscous damping c_i (1 = as configured, 0 = off).
    pub winch_damping_scale: f64,
    /// Multiplies every cable axial damping (1 = as configured, 0 = off).
    pub cable_damping_scale: f64,
}

impl Default for SimParams {
    fn default() -> Self {
        Self {
            dt_s: 1e-4,
            winch_damping_scale: 1.0,
            cable_damping_scale: 1.0,
        }
    }
}

// state layout: p(3) q(4) v(3) w(3) beta(12) beta_dot(12)
const P: usize = 0;
const Q: usize = 3;
const V: usize = 7;
const W: usize = 10;
const B: usize = 13;
const BD: usize = B + MAX_CABLES;
const NS: usize = BD + MAX_CABLES;
type State = [f64; NS];

#[derive(Debug, Clone, Copy)]
struct CableParams {
    anchor: Vector3<f64>,
    attach: Vector3<f64>,
    /// Drum radius, inertia and (scaled) damping.
    winch: Winch,
    ea: f64,
    axial_d: f64,
}

/// Forward simulator of one robot. See the module docs for the model.
#[derive(Debug, Clone)]
pub struct Simulator {
    motion: MotionType,
    m: usize,
    mass: f64,
    inertia_p: Matrix3<f64>,
    gravity: Vector3<f64>,
    cables: [CableParams; MAX_CABLES],
    rest: [f64; MAX_CABLES],
    initial_lengths: [f64; MAX_CABLES],
    broken: [bool; MAX_CABLES],
    torque: [f64; MAX_CABLES],
    params: SimParams,
    x: State,
    t: f64,
    tension: [f64; MAX_CABLES],
    length: [f64; MAX_CABLES],
    ldot: [f64; MAX_CABLES],
    ideal: bool,
    ideal_tension: [f64; MAX_CABLES],
    /// Counterweight cables: the hanging mass's weight `m3 |g|`, N (its constant drum torque
    /// at r = 1 m); 0 for winches.
    counterweight_n: [f64; MAX_CABLES],
}

/// Static tension, N, of an elastic counterweight cable (axial stiffness `axial_stiffness_n`,
/// EA, N) holding a hanging weight `weight_n` (N) at rest: the drum-side force
/// `tau (1 + tau / (2 EA))` ([`static_drum_force_n`]) equals the weight, so
/// `tau = EA (sqrt(1 + 2 W / EA) - 1)` (within `W^2 / (2 EA)` of `W`).
pub fn counterweight_static_tension_n(weight_n: f64, axial_stiffness_n: f64) -> f64 {
    axial_stiffness_n * ((1.0 + 2.0 * weight_n / axial_stiffness_n).sqrt() - 1.0)
}

impl Simulator {
    /// Start at pose `x0` with twist `xi0` (lengths dof) and cables pre-stretched so
    /// that their tensions at `x0` equal `initial_tensions_n` (length m, >= 0). Winch
    /// angles start at 0, winch rates at `J xi0`; the torques start as the holding
    /// torques `r_i f_i` (`= r_i tau_i (1 + strain / 2)`, see the module docs). A
    /// counterweight cable starts at its static tension under its weight
    /// ([`counterweight_static_tension_n`]) whatever `initial_tensions_n` says for it.
    pub fn new(
        robot: &Robot,
        x0: &[f64],
        xi0: &[f64],
        initial_tensions_n: &[f64],
        params: SimParams,
    ) -> Result<Self, ModelError> {
        let m = robot.n_cables();
        let n = robot.dof();
        check_slice("x0", x0, n)?;
        check_slice("xi0", xi0, n)?;
        check_slice("initial_tensions_n", initial_tensions_n, m)?;
        if initial_tensions_n.iter().any(|t| *t < 0.0) {
            return Err(ModelError::OutOfRange {
                input: "initial_tensions_n",
                rule: "tensions must be >= 0",
            });
        }
        if !(params.dt_s > 0.0 && params.dt_s.is_finite()) {
            return Err(ModelError::OutOfRange {
                input: "dt_s",
                rule: "must be > 0",
            });
        }
        let mut ik = Kinematics::new(robot);
        ik.update(x0)?;
        let mut jac = Jacobian::new(robot);
        jac.update(&ik, xi0)?;
        let zero = CableParams {
            anchor: Vector3::zeros(),
            attach: Vector3::zeros(),
            winch: Winch::new(1.0, 1.0, 0.0),
            ea: 1.0,
            axial_d: 0.0,
        };
        let mut cables = [zero; MAX_CABLES];
        let mut rest = [0.0; MAX_CABLES];
        let mut initial_lengths = [0.0; MAX_CABLES];
        let mut torque = [0.0; MAX_CABLES];
        let mut x: State = [0.0; NS];
        let mut counterweight_n = [0.0; MAX_CABLES];
        let g = robot.gravity_in_world_m_s2().norm();
        for (i, c) in robot.cables().iter().enumerate() {
            let tau0 = match c.counterweight_tension_n(g) {
                Some(w) => {
                    counterweight_n[i] = w;
                    counterweight_static_tension_n(w, c.axial_stiffness_n)
                }
                None => initial_tensions_n[i],
            };
            cables[i] = CableParams {
                anchor: c.anchor_in_world,
                attach: c.attachment_in_platform,
                winch: Winch::from_cable(c).with_damping_scale(params.winch_damping_scale),
                ea: c.axial_stiffness_n,
                axial_d: c.axial_damping_n_s * params.cable_damping_scale,
            };
            let l = ik.lengths_m()[i];
            initial_lengths[i] = l;
            // tau = EA (L - Lu) / Lu  =>  Lu = L / (1 + tau / EA)
            rest[i] = l / (1.0 + tau0 / c.axial_stiffness_n);
            // holding torque: r_i f_i with the exact drum-side force (module docs)
            let e = l - rest[i];
            torque[i] = if counterweight_n[i] > 0.0 {
                counterweight_n[i]
            } else {
                cables[i].winch.holding_torque_nm(
                    tau0 + c.axial_stiffness_n * e * e / (2.0 * rest[i] * rest[i]),
                )
            };
            x[BD + i] = (0..n).map(|k| jac.j(i, k) * xi0[k]).sum();
        }
        let rot = ik.rotation();
        let q = UnitQuaternion::from_matrix(rot);
        let p = pos3(robot.motion(), x0);
        let (v, w) = crate::kinematics::split_twist(robot.motion(), xi0);
        x[P..P + 3].copy_from_slice(p.as_slice());
        x[Q..Q + 4].copy_from_slice(&[q.w, q.i, q.j, q.k]);
        x[V..V + 3].copy_from_slice(v.as_slice());
        x[W..W + 3].copy_from_slice(w.as_slice());
        let mut sim = Self {
            motion: robot.motion(),
            m,
            mass: robot.mass_kg(),
            inertia_p: robot.inertia_in_platform_kg_m2(),
            gravity: robot.gravity_in_world_m_s2(),
            cables,
            rest,
            initial_lengths,
            broken: [false; MAX_CABLES],
            torque,
            params,
            x,
            t: 0.0,
            tension: [0.0; MAX_CABLES],
            length: [0.0; MAX_CABLES],
            ldot: [0.0; MAX_CABLES],
            ideal: false,
            ideal_tension: [0.0; MAX_CABLES],
            counterweight_n,
        };
        sim.refresh_outputs();
        Ok(sim)
    }

    /// Set the motor torques T_i (N m, length m), held over the following steps.
    /// Positive torque winds the cable in. A counterweight cable keeps its weight as its
    /// torque (its entry is ignored). Real-time safe.
    pub fn set_torques(&mut self, torques_nm: &[f64]) -> Result<(), ModelError> {
        check_slice("torques_nm", torques_nm, self.m)?;
        for i in 0..self.m {
            self.torque[i] = if self.counterweight_n[i] > 0.0 {
                self.counterweight_n[i]
            } else {
                torques_nm[i]
            };
        }
        Ok(())
    }

    /// Ideal tension source (for planner tests): with `Some(tau)` (length m)
    /// every intact cable pulls with `max(0, tau_i)` regardless of winch and
    /// elasticity, and the winches follow the geometry (`beta_dot = -L_dot / r`);
    /// broken cables stay at zero and their winches stay on the torque model.
    /// `None` returns to the torque path, re-tensioning the elastic model so the
    /// current tensions are kept. Real-time safe.
    pub fn set_ideal_tensions(&mut self, tau_n: Option<&[f64]>) -> Result<(), ModelError> {
        match tau_n {
            Some(t) => {
                check_slice("tau_n", t, self.m)?;
                self.ideal_tension[..self.m].copy_from_slice(t);
                self.ideal = true;
            }
            None if self.ideal => {
                self.ideal = false;
                for i in 0..self.m {
                    let c = self.cables[i];
                    let tau = self.tension[i];
                    self.rest[i] =
                        self.length[i] / (1.0 + tau / c.ea) + c.winch.drum_radius_m * self.x[B + i];
                }
            }
            None => {}
        }
        self.refresh_outputs();
        Ok(())
    }

    /// Cut cable i now: it carries zero tension from here on; its winch runs free
    /// under its motor torque. For a counterweight cable this is the release (the
    /// electromagnet lets go): the mass falls away and the cable carries nothing.
    pub fn cut_cable(&mut self, i: usize) -> Result<(), ModelError> {
        if i >= self.m {
            return Err(ModelError::CableIndex {
                index: i,
                n_cables: self.m,
            });
        }
        self.broken[i] = true;
        self.refresh_outputs();
        Ok(())
    }

    /// True if cable i has been cut (false for out-of-range indices).
    pub fn is_broken(&self, i: usize) -> bool {
        i < self.m && self.broken[i]
    }

    /// Advance one RK4 step of `dt_s`. Real-time safe.
    pub fn step(&mut self) {
        let h = self.params.dt_s;
        let x0 = self.x;
        let k1 = self.deriv(&x0);
        let k2 = self.deriv(&axpy(&x0, 0.5 * h, &k1));
        let k3 = self.deriv(&axpy(&x0, 0.5 * h, &k2));
        let k4 = self.deriv(&axpy(&x0, h, &k3));
        for k in 0..NS {
            self.x[k] = x0[k] + h / 6.0 * (k1[k] + 2.0 * k2[k] + 2.0 * k3[k] + k4[k]);
        }
        // renormalise the quaternion
        let qn = (Q..Q + 4)
            .map(|k| self.x[k] * self.x[k])
            .sum::<f64>()
            .sqrt();
        if qn > 0.0 {
            for k in Q..Q + 4 {
                self.x[k] /= qn;
            }
        }
        self.t += h;
        self.refresh_outputs();
        if self.ideal {
            for i in 0..self.m {
                if !self.broken[i] {
                    self.x[BD + i] = self.cables[i].winch.drum_rate_rad_s(self.ldot[i]);
                }
            }
        }
    }

    /// Advance `n` steps.
    pub fn run_steps(&mut self, n: usize) {
        for _ in 0..n {
            self.step();
        }
    }

    /// Simulated time, s.
    pub fn time_s(&self) -> f64 {
        self.t
    }
    /// Step size, s.
    pub fn dt_s(&self) -> f64 {
        self.params.dt_s
    }
    /// True cable tensions at the current state, N.
    pub fn tensions_n(&self) -> &[f64] {
        &self.tension[..self.m]
    }
    /// Geometric cable lengths at the current state, m.
    pub fn cable_lengths_m(&self) -> &[f64] {
        &self.length[..self.m]
    }
    /// Geometric cable lengths at t = 0 (the `L_i0` of (2.2a) for encoder-based lengths), m.
    pub fn initial_lengths_m(&self) -> &[f64] {
        &self.initial_lengths[..self.m]
    }
    /// Winch angles beta_i (0 at start, positive = wound in), rad.
    pub fn winch_angles_rad(&self) -> &[f64] {
        &self.x[B..B + self.m]
    }
    /// Winch rates beta_dot_i, rad/s.
    pub fn winch_rates_rad_s(&self) -> &[f64] {
        &self.x[BD..BD + self.m]
    }
    /// Motor torques currently applied, N m.
    pub fn torques_nm(&self) -> &[f64] {
        &self.torque[..self.m]
    }

    /// Pose in the generalised coordinates of [`MotionType`] into `out` (length dof).
    pub fn pose(&self, out: &mut [f64]) -> Result<(), ModelError> {
        check_out("out", out, self.motion.dof())?;
        let q = self.quat();
        match self.motion {
            MotionType::PlanarPointMass => out.copy_from_slice(&self.x[P..P + 2]),
            MotionType::SpatialPointMass => out.copy_from_slice(&self.x[P..P + 3]),
            MotionType::PlanarRigidBody => {
                out[..2].copy_from_slice(&self.x[P..P + 2]);
                out[2] = 2.0 * q.k.atan2(q.w);
            }
            MotionType::SpatialRigidBody => {
                out[..3].copy_from_slice(&self.x[P..P + 3]);
                let th = vector_from_rotation(&q.to_rotation_matrix().into_inner());
                out[3..6].copy_from_slice(th.as_slice());
            }
        }
        Ok(())
    }

    /// Twist (see [`MotionType`]) into `out` (length dof).
    pub fn twist(&self, out: &mut [f64]) -> Result<(), ModelError> {
        check_out("out", out, self.motion.dof())?;
        match self.motion {
            MotionType::PlanarPointMass => out.copy_from_slice(&self.x[V..V + 2]),
            MotionType::SpatialPointMass => out.copy_from_slice(&self.x[V..V + 3]),
            MotionType::PlanarRigidBody => {
                out[..2].copy_from_slice(&self.x[V..V + 2]);
                out[2] = self.x[W + 2];
            }
            MotionType::SpatialRigidBody => out.copy_from_slice(&self.x[V..V + 6]),
        }
        Ok(())
    }

    /// Total mechanical energy, J: platform and winch kinetic energy, gravity
    /// potential (`-m g . p`), cable strain energy (`EA e^2 / (2 L_u)`) and, for
    /// counterweight cables, the hanging mass's kinetic energy (its winch term) and potential
    /// energy `-m3 |g| h` (`h = beta`, its descent).
    pub fn energy_j(&self) -> f64 {
        let x = &self.x;
        let v = Vector3::new(x[V], x[V + 1], x[V + 2]);
        let w = Vector3::new(x[W], x[W + 1], x[W + 2]);
        let p = Vector3::new(x[P], x[P + 1], x[P + 2]);
        let r = self.quat().to_rotation_matrix().into_inner();
        let iw = r * self.inertia_p * r.transpose();
        let mut e = 0.5 * self.mass * v.norm_squared() + 0.5 * w.dot(&(iw * w))
            - self.mass * self.gravity.dot(&p);
        for i in 0..self.m {
            let c = &self.cables[i];
            e += 0.5 * c.winch.inertia_kg_m2 * x[BD + i] * x[BD + i];
            e -= self.counterweight_n[i] * x[B + i];
            if !self.broken[i] {
                let lu = self.unwound(x, i);
                let s = self.length[i] - lu;
                if s > 0.0 {
                    e += c.ea * s * s / (2.0 * lu);
                }
            }
        }
        e
    }
}

/// Drum-side force, N, of an elastic cable (the module's model) at rest under the tension
/// `tension_n` (N), with axial stiffness `axial_stiffness_n` (EA, N): the strain is `tau / EA`,
/// so `f = tau + EA strain^2 / 2 = tau (1 + tau / (2 EA))`. The winch torque holding such a
/// cable still is `r f` ([`Winch::holding_torque_nm`]).
#[inline]
pub fn static_drum_force_n(tension_n: f64, axial_stiffness_n: f64) -> f64 {
    tension_n * (1.0 + 0.5 * tension_n / axial_stiffness_n)
}

fn pos3(motion: MotionType, x: &[f64]) -> Vector3<f64> {
    if motion.point_dim() == 2 {
        Vector3::new(x[0], x[1], 0.0)
    } else {
        Vector3::new(x[0], x[1], x[2])
    }
}

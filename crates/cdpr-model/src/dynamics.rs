//! Rigid-cable dynamics (thesis 2.5-2.18, 6.22-6.42) with per-cable drum radii.
//!
//! Platform (Newton-Euler with the twist convention of [`crate::rotation`]):
//! `M xi_dot + c(xi) = S tau + w_ext`, with `M = diag(m I, R I_p R^T)`,
//! gyroscopic term `c = [0; omega x I_w omega]`, `w_ext = [m g; 0]`.
//! Winches (2.10 / 6.25): `T = I_m beta_dd + C_m beta_dot + R tau`, `R = diag(r_i)`
//! ([`crate::winch`], the one implementation of the winch equation).
//! Eliminating tau with `beta_dot = J xi`, `beta_dd = J_dot xi + J xi_dot`:
//! `M_eq xi_dot + N = S R^-1 T + w_ext` with
//! `M_eq = M + S R^-1 I_m J` and `N = S R^-1 (I_m J_dot + C_m J) xi + c`
//! ((2.16)-(2.18) divided by the common radius r, which they assume).

use crate::error::{ModelError, check_slice};
use crate::kinematics::{Jacobian, Kinematics, check_out, split_twist};
use crate::linalg::{min_norm_tensions, solve_in_place};
use crate::robot::{MotionType, Robot};
use crate::winch::{Winch, motor_torques_into, winches};
use crate::{MAX_CABLES, MAX_DOF};
use nalgebra::{Matrix3, Vector3};

/// Outcome of a tension solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum TensionStatus {
    /// Tensions reproduce the wrench exactly (square S: unique; redundant:
    /// minimum-norm solution, limits not enforced).
    Exact,
    /// S restricted to the free cables does not have full row rank.
    Singular,
}

/// Bit mask with all `m` cables set.
pub fn all_cables(m: usize) -> u16 {
    ((1u32 << m) - 1) as u16
}

/// Preallocated dynamics evaluator. All methods are real-time safe.
#[derive(Debug, Clone)]
pub struct Dynamics {
    motion: MotionType,
    m: usize,
    mass_kg: f64,
    inertia_p: Matrix3<f64>,
    gravity: Vector3<f64>,
    winch: [Winch; MAX_CABLES],
    ik: Kinematics,
    jac: Jacobian,
}

impl Dynamics {
    /// Allocate for `robot`.
    pub fn new(robot: &Robot) -> Self {
        Self {
            motion: robot.motion(),
            m: robot.n_cables(),
            mass_kg: robot.mass_kg(),
            inertia_p: robot.inertia_in_platform_kg_m2(),
            gravity: robot.gravity_in_world_m_s2(),
            winch: winches(robot),
            ik: Kinematics::new(robot),
            jac: Jacobian::new(robot),
        }
    }

    /// Kinematics of the last evaluated pose.
    pub fn kinematics(&self) -> &Kinematics {
        &self.ik
    }
    /// Jacobian of the last evaluated pose/twist.
    pub fn jacobian(&self) -> &Jacobian {
        &self.jac
    }

    /// Update kinematics and Jacobian at pose `x`, twist `xi`.
    pub fn update(&mut self, x: &[f64], xi: &[f64]) -> Result<(), ModelError> {
        self.ik.update(x)?;
        self.jac.update(&self.ik, xi)
    }

    /// Platform mass matrix M (dof x dof, row-major in `out[r][c]`) at the last pose.
    pub fn mass_matrix(&self, out: &mut [[f64; MAX_DOF]; MAX_DOF]) {
        *out = [[0.0; MAX_DOF]; MAX_DOF];
        let m = self.mass_kg;
        match self.motion {
            MotionType::PlanarPointMass => {
                out[0][0] = m;
                out[1][1] = m;
            }
            MotionType::SpatialPointMass => {
                for (k, row) in out.iter_mut().enumerate().take(3) {
                    row[k] = m;
                }
            }
            MotionType::PlanarRigidBody => {
                out[0][0] = m;
                out[1][1] = m;
                out[2][2] = self.inertia_p[(2, 2)];
            }
            MotionType::SpatialRigidBody => {
                let r = self.ik.rotation();
                let iw = r * self.inertia_p * r.transpose();
                for k in 0..3 {
                    out[k][k] = m;
                    for j in 0..3 {
                        out[3 + k][3 + j] = iw[(k, j)];
                    }
                }
            }
        }
    }

    /// `w_ext - c(xi)`: gravity wrench minus the gyroscopic term, into `out` (length dof).
    pub fn bias_wrench(&self, xi: &[f64], out: &mut [f64]) {
        let g = self.gravity * self.mass_kg;
        match self.motion {
            MotionType::PlanarPointMass => out[..2].copy_from_slice(&[g.x, g.y]),
            MotionType::PlanarRigidBody => out[..3].copy_from_slice(&[g.x, g.y, 0.0]),
            MotionType::SpatialPointMass => out[..3].copy_from_slice(&[g.x, g.y, g.z]),
            MotionType::SpatialRigidBody => {
                let (_, w) = split_twist(self.motion, xi);
                let r = self.ik.rotation();
                let iw = r * self.inertia_p * r.transpose();
                let gyro = w.cross(&(iw * w));
                out[..6].copy_from_slice(&[g.x, g.y, g.z, -gyro.x, -gyro.y, -gyro.z]);
            }
        }
    }

    /// `M_eq` (2.17, per-cable radii, divided by r) and `N` (2.18) at `x`, `xi`.
    /// `meq[r][c]` row-major dof x dof; `n_out` length dof.
    pub fn equivalent_mass_and_n(
        &mut self,
        x: &[f64],
        xi: &[f64],
        meq: &mut [[f64; MAX_DOF]; MAX_DOF],
        n_out: &mut [f64],
    ) -> Result<(), ModelError> {
        let n = self.motion.dof();
        self.update(x, xi)?;
        check_out("n_out", n_out, n)?;
        self.mass_matrix(meq);
        let mut bias = [0.0; MAX_DOF];
        self.bias_wrench(xi, &mut bias[..n]);
        let g = self.gravity * self.mass_kg;
        let grav: [f64; MAX_DOF] = gravity_wrench(self.motion, g);
        for k in 0..n {
            // c(xi) = w_ext - bias
            n_out[k] = grav[k] - bias[k];
        }
        for i in 0..self.m {
            let s = self.ik.structure_column(i);
            let w = &self.winch[i];
            let f = w.inertia_kg_m2 / w.drum_radius_m;
            let mut ndot = 0.0;
            for q in 0..n {
                ndot += (w.inertia_kg_m2 * self.jac.jdot(i, q)
                    + w.damping_nm_s_per_rad * self.jac.j(i, q))
                    * xi[q];
            }
            for p in 0..n {
                for q in 0..n {
                    meq[p][q] += s[p] * f * self.jac.j(i, q);
                }
                n_out[p] += s[p] * ndot / w.drum_radius_m;
            }
        }
        Ok(())
    }

    /// Tensions for a motion (inverse dynamics of the platform; (6.42) when
    /// `xi_dot` is a measured acceleration): solve `S tau = M xi_dot + c - w_ext`
    /// for the cables in `free` (bit mask), the others held at `fixed_n[i]`
    /// (e.g. 0 for a broken cable, a known tension for the thesis' third cable).
    /// m = n free cables: exact (`S^-1`, 6.42); more: minimum norm.
    /// Updates the kinematics (not the Jacobian) to `x`.
    pub fn tensions_for_motion(
        &mut self,
        x: &[f64],
        xi: &[f64],
        xi_dot: &[f64],
        free: u16,
        fixed_n: &[f64],
        tau_out: &mut [f64],
    ) -> Result<TensionStatus, ModelError> {
        let n = self.motion.dof();
        check_slice("xi_dot", xi_dot, n)?;
        check_slice("fixed_n", fixed_n, self.m)?;
        check_out("tau_out", tau_out, self.m)?;
        check_slice("xi", xi, n)?;
        self.ik.update(x)?; // J is not needed here (updated by inverse_dynamics)
        let w = self.required_wrench(xi, xi_dot);
        let ok = min_norm_tensions(
            self.ik.structure_slice(),
            n,
            self.m,
            &w[..n],
            free & all_cables(self.m),
            fixed_n,
            tau_out,
        );
        Ok(if ok {
            TensionStatus::Exact
        } else {
            TensionStatus::Singular
        })
    }

    /// Tension estimate from motion (6.42): all cables free.
    pub fn estimate_tensions(
        &mut self,
        x: &[f64],
        xi: &[f64],
        xi_dot: &[f64],
        tau_out: &mut [f64],
    ) -> Result<TensionStatus, ModelError> {
        let zeros = [0.0; MAX_CABLES];
        self.tensions_for_motion(x, xi, xi_dot, all_cables(self.m), &zeros[..self.m], tau_out)
    }

    /// Cable wrench the motion needs: `M xi_dot + c(xi) - w_ext`.
    fn required_wrench(&self, xi: &[f64], xi_dot: &[f64]) -> [f64; MAX_DOF] {
        let n = self.motion.dof();
        let mut mm = [[0.0; MAX_DOF]; MAX_DOF];
        self.mass_matrix(&mut mm);
        let mut bias = [0.0; MAX_DOF];
        self.bias_wrench(xi, &mut bias[..n]);
        let mut w = [0.0; MAX_DOF];
        for p in 0..n {
            w[p] = (0..n).map(|q| mm[p][q] * xi_dot[q]).sum::<f64>() - bias[p];
        }
        w
    }

    /// Platform acceleration under given cable tensions (6.24, rigid cables; the winches do
    /// not enter): `xi_dot = M^-1 (S tau + w_ext - c(xi))`, into `xi_dot_out` (length dof).
    /// `tau` (N, length m) must be finite. Uses the pose of the last [`Dynamics::update`].
    /// Returns false (and zeros) if `M` is singular. Real-time safe.
    pub fn platform_acceleration(
        &self,
        xi: &[f64],
        tau: &[f64],
        xi_dot_out: &mut [f64],
    ) -> Result<bool, ModelError> {
        let n = self.motion.dof();
        check_slice("xi", xi, n)?;
        check_out("xi_dot_out", xi_dot_out, n)?;
        let mut w = [0.0; MAX_DOF];
        self.ik.wrench_from_tensions(tau, &mut w[..n])?;
        let mut bias = [0.0; MAX_DOF];
        self.bias_wrench(xi, &mut bias[..n]);
        let mut rhs = [0.0; MAX_DOF];
        for p in 0..n {
            rhs[p] = w[p] + bias[p];
        }
        let mut mm = [[0.0; MAX_DOF]; MAX_DOF];
        self.mass_matrix(&mut mm);
        let ok = solve_in_place(&mut mm, &mut rhs, n);
        if ok {
            xi_dot_out.copy_from_slice(&rhs[..n]);
        } else {
            xi_dot_out.fill(0.0);
        }
        Ok(ok)
    }

    /// Motor torques for given tensions and motion (2.10 / 6.25 / 6.26):
    /// `T_i = i_i beta_dd_i + c_i beta_dot_i + r_i tau_i` ([`Winch::motor_torque_nm`]) with
    /// `beta_dot = J xi`, `beta_dd = J_dot xi + J xi_dot`. Uses the last [`Dynamics::update`].
    pub fn motor_torques(
        &self,
        xi: &[f64],
        xi_dot: &[f64],
        tau: &[f64],
        torque_out: &mut [f64],
    ) -> Result<(), ModelError> {
        let m = self.m;
        check_slice("tau", tau, m)?;
        check_out("torque_out", torque_out, m)?;
        let mut bd = [0.0; MAX_CABLES];
        let mut bdd = [0.0; MAX_CABLES];
        self.jac.pulley_rates(xi, &mut bd[..m])?;
        self.jac.pulley_accelerations(xi, xi_dot, &mut bdd[..m])?;
        motor_torques_into(&self.winch[..m], tau, &bd[..m], &bdd[..m], torque_out)
    }

    /// Full inverse dynamics: tensions (as [`Dynamics::tensions_for_motion`])
    /// and the motor torques that produce the motion.
    #[allow(clippy::too_many_arguments)]
    pub fn inverse_dynamics(
        &mut self,
        x: &[f64],
        xi: &[f64],
        xi_dot: &[f64],
        free: u16,
        fixed_n: &[f64],
        tau_out: &mut [f64],
        torque_out: &mut [f64],
    ) -> Result<TensionStatus, ModelError> {
        let st = self.tensions_for_motion(x, xi, xi_dot, free, fixed_n, tau_out)?;
        self.jac.update(&self.ik, xi)?;
        self.motor_torques(xi, xi_dot, tau_out, torque_out)?;
        Ok(st)
    }

    /// Forward dynamics of the rigid-cable model (6.36): `xi_dot = M_eq^-1 (S R^-1 T + w_ext - N)`.
    /// Valid while all cables are taut. Returns false if `M_eq` is singular.
    pub fn forward_acceleration(
        &mut self,
        x: &[f64],
        xi: &[f64],
        torques: &[f64],
        xi_dot_out: &mut [f64],
    ) -> Result<bool, ModelError> {
        let n = self.motion.dof();
        check_slice("torques", torques, self.m)?;
        check_out("xi_dot_out", xi_dot_out, n)?;
        let mut meq = [[0.0; MAX_DOF]; MAX_DOF];
        let mut nn = [0.0; MAX_DOF];
        self.equivalent_mass_and_n(x, xi, &mut meq, &mut nn[..n])?;
        let g = gravity_wrench(self.motion, self.gravity * self.mass_kg);
        let mut rhs = [0.0; MAX_DOF];
        for p in 0..n {
            rhs[p] = g[p] - nn[p];
        }
        for i in 0..self.m {
            let s = self.ik.structure_column(i);
            for p in 0..n {
                rhs[p] += s[p] * torques[i] / self.winch[i].drum_radius_m;
            }
        }
        let ok = solve_in_place(&mut meq, &mut rhs, n);
        xi_dot_out.copy_from_slice(&rhs[..n]);
        Ok(ok)
    }
}

fn gravity_wrench(motion: MotionType, g: Vector3<f64>) -> [f64; MAX_DOF] {
    match motion {
        MotionType::PlanarPointMass => [g.x, g.y, 0.0, 0.0, 0.0, 0.0],
        _ => [g.x, g.y, g.z, 0.0, 0.0, 0.0],
    }
}

//! Velocity kinematics (thesis 2.2-2.4, 6.6-6.21): pulley angles, the Jacobian
//! `J = d beta / d x` and its time derivative, generalised to every motion type.
//!
//! With the twist convention of [`crate::rotation`], the cable length rates are
//! `L_dot = -S^T xi` (virtual work: the cable power `tau^T S^T xi` equals
//! `-tau^T L_dot`), hence with `beta_i = (L_i0 - L_i) / r_i` (2.2a):
//! `J = R^-1 S^T` (m x dof), `R = diag(r_i)`, which is (6.13) for the planar
//! point mass, and `J_dot = R^-1 S_dot^T` ((6.15)-(6.21) generalised), with
//! `u_dot_i = (I - u_i u_i^T) s_dot_i / L_i`, `s_dot_i = -(v + omega x r_i)`,
//! `d/dt (r_i x u_i) = (omega x r_i) x u_i + r_i x u_dot_i`.

use super::ik::{Kinematics, MIN_LENGTH_M};
use crate::error::{ModelError, check_slice};
use crate::robot::{MotionType, Robot};
use crate::{MAX_CABLES, MAX_DOF};
use nalgebra::{DMatrixView, Vector3};

/// Pulley angles from cable lengths (2.2a): `beta_i = (L_i0 - L_i) / r_i`, rad.
/// Positive when the cable is wound in. Real-time safe.
pub fn pulley_angles_from_lengths(
    robot: &Robot,
    initial_lengths_m: &[f64],
    lengths_m: &[f64],
    beta_rad: &mut [f64],
) -> Result<(), ModelError> {
    let m = robot.n_cables();
    check_slice("initial_lengths_m", initial_lengths_m, m)?;
    check_slice("lengths_m", lengths_m, m)?;
    check_out("beta_rad", beta_rad, m)?;
    for (i, c) in robot.cables().iter().enumerate() {
        beta_rad[i] = (initial_lengths_m[i] - lengths_m[i]) / c.drum_radius_m;
    }
    Ok(())
}

/// Cable lengths from pulley angles (inverse of (2.2a)): `L_i = L_i0 - r_i beta_i`, m.
/// Real-time safe.
pub fn lengths_from_pulley_angles(
    robot: &Robot,
    initial_lengths_m: &[f64],
    beta_rad: &[f64],
    lengths_m: &mut [f64],
) -> Result<(), ModelError> {
    let m = robot.n_cables();
    check_slice("initial_lengths_m", initial_lengths_m, m)?;
    check_slice("beta_rad", beta_rad, m)?;
    check_out("lengths_m", lengths_m, m)?;
    for (i, c) in robot.cables().iter().enumerate() {
        lengths_m[i] = initial_lengths_m[i] - c.drum_radius_m * beta_rad[i];
    }
    Ok(())
}

pub(crate) fn check_out(input: &'static str, out: &[f64], len: usize) -> Result<(), ModelError> {
    if out.len() == len {
        Ok(())
    } else {
        Err(ModelError::SizeMismatch {
            input,
            found: out.len(),
            required: len,
        })
    }
}

/// Jacobian `J` (m x dof) and its time derivative at one pose and twist.
/// `update` is real-time safe (no allocation).
#[derive(Debug, Clone)]
pub struct Jacobian {
    motion: MotionType,
    m: usize,
    inv_r: [f64; MAX_CABLES],
    j: [f64; MAX_CABLES * MAX_DOF],
    jdot: [f64; MAX_CABLES * MAX_DOF],
}

impl Jacobian {
    /// Allocate for `robot`.
    pub fn new(robot: &Robot) -> Self {
        let mut inv_r = [0.0; MAX_CABLES];
        for (i, c) in robot.cables().iter().enumerate() {
            inv_r[i] = 1.0 / c.drum_radius_m;
        }
        Self {
            motion: robot.motion(),
            m: robot.n_cables(),
            inv_r,
            j: [0.0; MAX_CABLES * MAX_DOF],
            jdot: [0.0; MAX_CABLES * MAX_DOF],
        }
    }

    /// Compute `J` and `J_dot` from an up-to-date `ik` and the twist `xi`
    /// (length dof). Real-time safe.
    pub fn update(&mut self, ik: &Kinematics, xi: &[f64]) -> Result<(), ModelError> {
        let n = self.motion.dof();
        check_slice("xi", xi, n)?;
        let (v, w) = split_twist(self.motion, xi);
        for i in 0..self.m {
            let u = ik.unit[i];
            let rho = ik.lever[i];
            let l = ik.lengths[i];
            let sdot = -(v + w.cross(&rho));
            let udot = if l > MIN_LENGTH_M {
                (sdot - u * u.dot(&sdot)) / l
            } else {
                Vector3::zeros()
            };
            let mdot = w.cross(&rho).cross(&u) + rho.cross(&udot);
            let s = ik.structure_column(i);
            let sd: [f64; MAX_DOF] = match self.motion {
                MotionType::PlanarPointMass => [udot.x, udot.y, 0.0, 0.0, 0.0, 0.0],
                MotionType::PlanarRigidBody => [udot.x, udot.y, mdot.z, 0.0, 0.0, 0.0],
                MotionType::SpatialPointMass => [udot.x, udot.y, udot.z, 0.0, 0.0, 0.0],
                MotionType::SpatialRigidBody => [udot.x, udot.y, udot.z, mdot.x, mdot.y, mdot.z],
            };
            // column-major m x dof: element (i, k) at k * m + i
            for k in 0..n {
                self.j[k * self.m + i] = s[k] * self.inv_r[i];
                self.jdot[k * self.m + i] = sd[k] * self.inv_r[i];
            }
        }
        Ok(())
    }

    /// `J = d beta / d x` (m x dof), thesis (2.4)/(6.13): `beta_dot = J xi`.
    pub fn jacobian(&self) -> DMatrixView<'_, f64> {
        DMatrixView::from_slice(
            &self.j[..self.m * self.motion.dof()],
            self.m,
            self.motion.dof(),
        )
    }
    /// `J_dot` (m x dof), thesis (6.15)-(6.21) generalised.
    pub fn jacobian_dot(&self) -> DMatrixView<'_, f64> {
        DMatrixView::from_slice(
            &self.jdot[..self.m * self.motion.dof()],
            self.m,
            self.motion.dof(),
        )
    }
    /// Element (i, k) of J.
    pub fn j(&self, i: usize, k: usize) -> f64 {
        self.j[k * self.m + i]
    }
    /// Element (i, k) of J_dot.
    pub fn jdot(&self, i: usize, k: usize) -> f64 {
        self.jdot[k * self.m + i]
    }

    /// `beta_dot = J xi` into `out` (length m). Real-time safe.
    pub fn pulley_rates(&self, xi: &[f64], out: &mut [f64]) -> Result<(), ModelError> {
        let n = self.motion.dof();
        check_slice("xi", xi, n)?;
        check_out("out", out, self.m)?;
        for (i, o) in out.iter_mut().enumerate() {
            *o = (0..n).map(|k| self.j(i, k) * xi[k]).sum();
        }
        Ok(())
    }

    /// `beta_dd = J_dot xi + J xi_dot` (6.14) into `out` (length m). Real-time safe.
    pub fn pulley_accelerations(
        &self,
        xi: &[f64],
        xi_dot: &[f64],
        out: &mut [f64],
    ) -> Result<(), ModelError> {
        let n = self.motion.dof();
        check_slice("xi", xi, n)?;
        check_slice("xi_dot", xi_dot, n)?;
        check_out("out", out, self.m)?;
        for (i, o) in out.iter_mut().enumerate() {
            *o = (0..n)
                .map(|k| self.jdot(i, k) * xi[k] + self.j(i, k) * xi_dot[k])
                .sum();
        }
        Ok(())
    }
}

/// Split a twist into linear velocity and world angular velocity (3-vectors).
pub(crate) fn split_twist(motion: MotionType, xi: &[f64]) -> (Vector3<f64>, Vector3<f64>) {
    match motion {
        MotionType::PlanarPointMass => (Vector3::new(xi[0], xi[1], 0.0), Vector3::zeros()),
        MotionType::PlanarRigidBody => (
            Vector3::new(xi[0], xi[1], 0.0),
            Vector3::new(0.0, 0.0, xi[2]),
        ),
        MotionType::SpatialPointMass => (Vector3::new(xi[0], xi[1], xi[2]), Vector3::zeros()),
        MotionType::SpatialRigidBody => (
            Vector3::new(xi[0], xi[1], xi[2]),
            Vector3::new(xi[3], xi[4], xi[5]),
        ),
    }
}

/// Cable length rates `L_dot = -S^T xi` (m/s) into `out`. Real-time safe.
pub fn length_rates(ik: &Kinematics, xi: &[f64], out: &mut [f64]) -> Result<(), ModelError> {
    let n = ik.dof();
    check_slice("xi", xi, n)?;
    check_out("out", out, ik.n_cables())?;
    for (i, o) in out.iter_mut().enumerate() {
        *o = -ik
            .structure_column(i)
            .iter()
            .zip(xi)
            .map(|(s, x)| s * x)
            .sum::<f64>();
    }
    Ok(())
}

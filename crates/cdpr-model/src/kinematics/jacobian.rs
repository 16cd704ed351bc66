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
use crate::linalg::solve_in_place;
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
            // moment rows: rigid bodies only (point masses skip the cross products)
            let mdot = if self.motion.is_rigid() {
                w.cross(&rho).cross(&u) + rho.cross(&udot)
            } else {
                Vector3::zeros()
            };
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

/// Twist `xi` (length dof) that best explains the cable length rates `length_rates_m_s`
/// (m/s, length m) over the cables whose bit is set in `active` (bit i = cable i), at the
/// pose of an up-to-date `ik`: the least-squares inverse of [`length_rates`],
/// `min_xi sum_{i in active} (L_dot_i + S_i^T xi)^2`, i.e. `(S_a S_a^T) xi = -S_a L_dot`.
///
/// Returns `Ok(true)` with the twist in `xi_out`, or `Ok(false)` (leaving `xi_out`
/// unchanged) when the active columns of S do not span the twist space (fewer active
/// cables than dof, or singular normal equations) or the result is not finite.
/// Real-time safe (no allocation).
///
/// # Errors
/// [`ModelError`] when `length_rates_m_s` (length m, finite) or `xi_out` (length dof) is
/// malformed.
pub fn twist_from_length_rates(
    ik: &Kinematics,
    length_rates_m_s: &[f64],
    active: u16,
    xi_out: &mut [f64],
) -> Result<bool, ModelError> {
    let n = ik.dof();
    let m = ik.n_cables();
    check_slice("length_rates_m_s", length_rates_m_s, m)?;
    check_out("xi_out", xi_out, n)?;
    let mut a = [[0.0; MAX_DOF]; MAX_DOF];
    let mut g = [0.0; MAX_DOF];
    let mut count = 0usize;
    for i in 0..m.min(MAX_CABLES) {
        if active & (1u16 << i) == 0 {
            continue;
        }
        count += 1;
        let s = ik.structure_column(i);
        let ld = length_rates_m_s[i];
        for p in 0..n {
            g[p] -= s[p] * ld;
            for q in 0..n {
                a[p][q] += s[p] * s[q];
            }
        }
    }
    if count < n || !solve_in_place(&mut a, &mut g, n) || g[..n].iter().any(|v| !v.is_finite()) {
        return Ok(false);
    }
    xi_out.copy_from_slice(&g[..n]);
    Ok(true)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rotation::apply_twist;

    fn robot(name: &str) -> Robot {
        let path = format!(
            "{}/../../configs/robots/{name}.toml",
            env!("CARGO_MANIFEST_DIR")
        );
        Robot::from_toml_path(path).unwrap()
    }

    /// Oracle: central differences of the IK lengths along the pose curve `x (+) xi t`.
    fn fd_length_rates(robot: &Robot, x: &[f64], xi: &[f64]) -> [f64; MAX_CABLES] {
        let n = robot.dof();
        let h = 1e-6;
        let (mut xp, mut xm) = ([0.0; MAX_DOF], [0.0; MAX_DOF]);
        let (mut dp, mut dm) = ([0.0; MAX_DOF], [0.0; MAX_DOF]);
        for k in 0..n {
            dp[k] = xi[k] * h;
            dm[k] = -xi[k] * h;
        }
        apply_twist(robot.motion(), x, &dp[..n], &mut xp[..n]);
        apply_twist(robot.motion(), x, &dm[..n], &mut xm[..n]);
        let (mut kp, mut km) = (Kinematics::new(robot), Kinematics::new(robot));
        kp.update(&xp[..n]).unwrap();
        km.update(&xm[..n]).unwrap();
        let mut out = [0.0; MAX_CABLES];
        for i in 0..robot.n_cables() {
            out[i] = (kp.lengths_m()[i] - km.lengths_m()[i]) / (2.0 * h);
        }
        out
    }

    #[test]
    fn twist_from_length_rates_inverts_finite_difference_rates() {
        for name in [
            "prototype_2dof",
            "planar_square_4",
            "stadium_camera",
            "planar_rigid_4",
            "ipanema_8",
        ] {
            let robot = robot(name);
            let (n, m) = (robot.dof(), robot.n_cables());
            let mut x = [0.0; MAX_DOF];
            x[..n].copy_from_slice(robot.home_pose());
            // off the home pose, and a twist with every component set
            for k in 0..n {
                x[k] += 0.01 * (k as f64 + 1.0);
            }
            let xi: Vec<f64> = (0..n).map(|k| 0.3 - 0.11 * k as f64).collect();
            let ld = fd_length_rates(&robot, &x[..n], &xi);
            let mut ik = Kinematics::new(&robot);
            ik.update(&x[..n]).unwrap();
            let all = ((1u32 << m) - 1) as u16;
            let mut est = vec![0.0; n];
            assert!(twist_from_length_rates(&ik, &ld[..m], all, &mut est).unwrap());
            for k in 0..n {
                assert!(
                    (est[k] - xi[k]).abs() < 1e-6,
                    "{name} k={k}: {est:?} vs {xi:?}"
                );
            }
            // a redundant robot explains the rates without any one cable as well
            if m > n {
                let mut wo = vec![0.0; n];
                assert!(twist_from_length_rates(&ik, &ld[..m], all & !1, &mut wo).unwrap());
                for k in 0..n {
                    assert!((wo[k] - xi[k]).abs() < 1e-6, "{name} without cable 0");
                }
            }
            // fewer active cables than dof: no twist, output untouched
            let mut keep = vec![7.0; n];
            let few = ((1u32 << (n - 1)) - 1) as u16;
            assert!(!twist_from_length_rates(&ik, &ld[..m], few, &mut keep).unwrap());
            assert!(keep.iter().all(|v| v.to_bits() == 7.0f64.to_bits()));
        }
    }
}

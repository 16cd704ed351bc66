//! Nominal trajectory: rest-to-rest quintic segments through the scenario waypoints.
//!
//! Positions interpolate linearly in the quintic time scaling `s(x)`. Orientations (rigid
//! bodies, optional per waypoint) interpolate the relative rotation of the segment with the
//! same scaling, `R(s) = exp(s [phi]x) R_a` with `phi = log(R_b R_a^T)` (world frame, the
//! convention of `cdpr_model::rotation::twist_between`): a rotation about one fixed world axis
//! per segment, angular velocity `phi s_dot` and acceleration `phi s_ddot` (world); `log`
//! takes the shortest rotation (angle <= pi) between the two waypoints. Planar rigid bodies
//! interpolate the angle about z (no wrap: 0.1 -> 6.0 rad turns the long way, as written).

use cdpr_model::rotation::{rotation_from_vector, vector_from_rotation};
use cdpr_model::{MAX_DOF, MotionType};
use nalgebra::Vector3;

use crate::scenario::Waypoint;

/// Pose, twist and acceleration of the reference at one time (world frame).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Reference {
    /// Position, m.
    pub p: [f64; 3],
    /// Velocity, m/s.
    pub v: [f64; 3],
    /// Acceleration, m/s^2.
    pub a: [f64; 3],
    /// Orientation, rotation vector platform -> world, rad (planar: `[0, 0, phi]`; point
    /// masses: 0).
    pub theta_rad: [f64; 3],
    /// Angular velocity in world, rad/s.
    pub omega_rad_s: [f64; 3],
    /// Angular acceleration in world, rad/s^2.
    pub alpha_rad_s2: [f64; 3],
}

impl Reference {
    /// Pose in generalised coordinates of `motion` (first `dof` entries).
    pub fn pose(&self, motion: MotionType) -> [f64; MAX_DOF] {
        pack(motion, &self.p, &self.theta_rad)
    }

    /// Twist `[v; omega]` (world) in generalised coordinates of `motion`.
    pub fn twist(&self, motion: MotionType) -> [f64; MAX_DOF] {
        pack(motion, &self.v, &self.omega_rad_s)
    }

    /// Twist rate `[a; alpha]` (world) in generalised coordinates of `motion`.
    pub fn twist_rate(&self, motion: MotionType) -> [f64; MAX_DOF] {
        pack(motion, &self.a, &self.alpha_rad_s2)
    }
}

fn pack(motion: MotionType, lin: &[f64; 3], ang: &[f64; 3]) -> [f64; MAX_DOF] {
    let mut x = [0.0; MAX_DOF];
    let d = motion.point_dim();
    x[..d].copy_from_slice(&lin[..d]);
    match motion {
        MotionType::PlanarRigidBody => x[2] = ang[2],
        MotionType::SpatialRigidBody => x[3..6].copy_from_slice(ang),
        _ => {}
    }
    x
}

/// Quintic time scaling s(x) = 10x^3 - 15x^4 + 6x^5 on [0, 1] and its derivatives.
fn quintic(x: f64) -> (f64, f64, f64) {
    let x = x.clamp(0.0, 1.0);
    let s = x * x * x * (10.0 - 15.0 * x + 6.0 * x * x);
    let ds = 30.0 * x * x * (1.0 - x) * (1.0 - x);
    let dds = 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x);
    (s, ds, dds)
}

/// Reference at time `t_s`: holds the first waypoint before it and the last one after it.
/// Allocation free.
pub fn reference(wps: &[Waypoint], t_s: f64) -> Reference {
    let Some(first) = wps.first() else {
        return Reference::default();
    };
    let mut r = Reference {
        p: first.position_in_world_m,
        ..Reference::default()
    };
    for w in wps.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        if t_s >= b.t_s {
            r.p = b.position_in_world_m;
            continue;
        }
        if t_s > a.t_s {
            let dt = b.t_s - a.t_s;
            let (s, ds, dds) = quintic((t_s - a.t_s) / dt);
            for k in 0..3 {
                let d = b.position_in_world_m[k] - a.position_in_world_m[k];
                r.p[k] = a.position_in_world_m[k] + d * s;
                r.v[k] = d * ds / dt;
                r.a[k] = d * dds / (dt * dt);
            }
        }
        break;
    }
    r
}

/// Orientation of waypoint `k` (identity where `orientations` has no entry).
fn orientation(orientations: &[[f64; 3]], k: usize) -> [f64; 3] {
    orientations.get(k).copied().unwrap_or([0.0; 3])
}

/// [`reference`] plus the orientation of rigid bodies at time `t_s`: `orientations[k]` is
/// waypoint `k`'s rotation vector (world, rad; planar: `[0, 0, phi]`), missing entries are
/// the identity. Point masses (and an empty `orientations`) get exactly [`reference`].
/// Allocation free.
pub fn reference_pose(
    wps: &[Waypoint],
    orientations: &[[f64; 3]],
    motion: MotionType,
    t_s: f64,
) -> Reference {
    let mut r = reference(wps, t_s);
    if !motion.is_rigid() || orientations.is_empty() || wps.is_empty() {
        return r;
    }
    r.theta_rad = orientation(orientations, 0);
    for (k, w) in wps.windows(2).enumerate() {
        let (a, b) = (&w[0], &w[1]);
        let (th_a, th_b) = (
            orientation(orientations, k),
            orientation(orientations, k + 1),
        );
        if t_s >= b.t_s {
            r.theta_rad = th_b;
            continue;
        }
        if t_s > a.t_s {
            let dt = b.t_s - a.t_s;
            let (s, ds, dds) = quintic((t_s - a.t_s) / dt);
            // relative rotation of the segment, world frame (planar: the angle difference)
            let phi = if motion.is_planar() {
                Vector3::new(0.0, 0.0, th_b[2] - th_a[2])
            } else {
                let ra = rotation_from_vector(&Vector3::from(th_a));
                let rb = rotation_from_vector(&Vector3::from(th_b));
                vector_from_rotation(&(rb * ra.transpose()))
            };
            r.theta_rad = if motion.is_planar() {
                [0.0, 0.0, th_a[2] + phi.z * s]
            } else {
                let ra = rotation_from_vector(&Vector3::from(th_a));
                let th = vector_from_rotation(&(rotation_from_vector(&(phi * s)) * ra));
                [th.x, th.y, th.z]
            };
            for k in 0..3 {
                r.omega_rad_s[k] = phi[k] * ds / dt;
                r.alpha_rad_s2[k] = phi[k] * dds / (dt * dt);
            }
        }
        break;
    }
    r
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // exact zeros / holds are exact by construction
mod tests {
    use super::*;

    /// Velocity and acceleration equal finite differences of position.
    #[test]
    fn derivatives_match_finite_differences() {
        let wps = [
            Waypoint {
                t_s: 0.5,
                position_in_world_m: [0.0, 0.0, 0.0],
            },
            Waypoint {
                t_s: 2.5,
                position_in_world_m: [1.0, -2.0, 0.5],
            },
            Waypoint {
                t_s: 3.0,
                position_in_world_m: [0.0, 0.0, 0.0],
            },
        ];
        let h = 1e-5;
        for &t in &[0.7, 1.3, 2.2, 2.7, 2.95] {
            let (r0, rm, rp) = (
                reference(&wps, t),
                reference(&wps, t - h),
                reference(&wps, t + h),
            );
            for k in 0..3 {
                let v_fd = (rp.p[k] - rm.p[k]) / (2.0 * h);
                let a_fd = (rp.v[k] - rm.v[k]) / (2.0 * h);
                assert!((v_fd - r0.v[k]).abs() < 1e-6, "v at {t}");
                assert!((a_fd - r0.a[k]).abs() < 1e-4, "a at {t}");
            }
        }
        // rest at the waypoints, holds outside
        assert_eq!(reference(&wps, 0.0).p, [0.0; 3]);
        assert_eq!(reference(&wps, 2.5).v, [0.0; 3]);
        assert_eq!(reference(&wps, 9.0).p, [0.0; 3]);
        assert!((reference(&wps, 1.5).p[0] - 0.5).abs() < 1e-12); // symmetric midpoint
    }
}

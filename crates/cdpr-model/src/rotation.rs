//! Orientation helpers: rotation vector (axis * angle) <-> rotation matrix,
//! and pose updates by a twist.
//!
//! Convention (used everywhere in this crate): the pose of a spatial rigid
//! body is `[p; theta]` with `theta` the rotation vector of `R` (platform to
//! world); its velocity is the twist `[v; omega]` with `omega` the angular
//! velocity **in world**, so `R_dot = [omega]x R`. A small pose change by a
//! twist increment `d = [dp; dtheta]` is `p + dp`, `exp([dtheta]x) R`.
//! Planar rigid bodies use `[x, y, phi]` and twist `[vx, vy, phi_dot]`.

use crate::robot::MotionType;
use nalgebra::{Matrix3, Rotation3, Vector3};

/// Rotation matrix of a rotation vector (Rodrigues), platform to world.
pub fn rotation_from_vector(theta: &Vector3<f64>) -> Matrix3<f64> {
    Rotation3::from_scaled_axis(*theta).into_inner()
}

/// Rotation vector (axis * angle, angle in [0, pi]) of a rotation matrix.
pub fn vector_from_rotation(r: &Matrix3<f64>) -> Vector3<f64> {
    Rotation3::from_matrix_unchecked(*r).scaled_axis()
}

/// Rotation platform -> world of pose `x` (identity for point masses).
pub fn rotation_of_pose(motion: MotionType, x: &[f64]) -> Matrix3<f64> {
    match motion {
        MotionType::PlanarRigidBody => {
            let (s, c) = x[2].sin_cos();
            Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
        }
        MotionType::SpatialRigidBody => rotation_from_vector(&Vector3::new(x[3], x[4], x[5])),
        MotionType::PlanarPointMass | MotionType::SpatialPointMass => Matrix3::identity(),
    }
}

/// Write into `out` the pose reached from `x` by the twist increment `d`
/// (`d = xi * dt`): positions add, orientation is `exp([dtheta]x) R`.
/// `x`, `d`, `out` have length `motion.dof()`. Does not allocate.
pub fn apply_twist(motion: MotionType, x: &[f64], d: &[f64], out: &mut [f64]) {
    match motion {
        MotionType::SpatialRigidBody => {
            for k in 0..3 {
                out[k] = x[k] + d[k];
            }
            let r = rotation_from_vector(&Vector3::new(x[3], x[4], x[5]));
            let dr = rotation_from_vector(&Vector3::new(d[3], d[4], d[5]));
            let th = vector_from_rotation(&(dr * r));
            out[3..6].copy_from_slice(th.as_slice());
        }
        _ => {
            for k in 0..motion.dof() {
                out[k] = x[k] + d[k];
            }
        }
    }
}

/// Twist increment `d` that takes pose `a` to pose `b` (inverse of
/// [`apply_twist`]): `b = apply_twist(a, d)`. Does not allocate.
pub fn twist_between(motion: MotionType, a: &[f64], b: &[f64], d: &mut [f64]) {
    match motion {
        MotionType::SpatialRigidBody => {
            for k in 0..3 {
                d[k] = b[k] - a[k];
            }
            let ra = rotation_from_vector(&Vector3::new(a[3], a[4], a[5]));
            let rb = rotation_from_vector(&Vector3::new(b[3], b[4], b[5]));
            let th = vector_from_rotation(&(rb * ra.transpose()));
            d[3..6].copy_from_slice(th.as_slice());
        }
        _ => {
            for k in 0..motion.dof() {
                d[k] = b[k] - a[k];
            }
        }
    }
}

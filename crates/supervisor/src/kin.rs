//! Stage 2 helpers: point-mass kinematics in fixed capacity (no allocation).
//!
//! Inverse kinematics `L_i = |a_i - p|`, unit vectors `u_i = (a_i - p) / L_i` (platform towards
//! anchor, world frame; the structure matrix S has columns u_i), forward kinematics by
//! Gauss-Newton least squares over a cable mask (all cables, or all but one: leave-one-out),
//! and velocity from length rates through the Jacobian `dL/dp = -u_i^T`.

use nalgebra::{Matrix3, Vector3};

use crate::params::{MAX_CABLES, RobotParams};

/// Bit mask selecting cables (bit i = cable i).
pub type CableMask = u16;

/// Mask with the first `n` cables set.
pub fn full_mask(n: usize) -> CableMask {
    if n >= 16 { u16::MAX } else { (1u16 << n) - 1 }
}

/// `true` when cable `i` is in `mask`.
pub(crate) fn in_mask(mask: CableMask, i: usize) -> bool {
    mask & (1u16 << i) != 0
}

/// Cable lengths and unit vectors at one position.
#[derive(Debug, Clone, Copy)]
pub struct CableGeometry {
    /// Lengths L_i, m.
    pub length_m: [f64; MAX_CABLES],
    /// Unit vectors u_i (platform -> anchor, world frame).
    pub unit: [Vector3<f64>; MAX_CABLES],
}

impl Default for CableGeometry {
    fn default() -> Self {
        Self {
            length_m: [0.0; MAX_CABLES],
            unit: [Vector3::zeros(); MAX_CABLES],
        }
    }
}

/// Inverse kinematics of a point mass at `p` (world, m) into `out`.
/// Returns `false` when the platform sits on an anchor (degenerate direction).
pub fn ik(robot: &RobotParams, p: &Vector3<f64>, out: &mut CableGeometry) -> bool {
    let mut ok = true;
    for i in 0..robot.n_cables {
        let a = Vector3::from(robot.cables[i].anchor_eff_in_world_m);
        let d = a - p;
        let l = d.norm();
        out.length_m[i] = l;
        if l > 1e-9 && l.is_finite() {
            out.unit[i] = d / l;
        } else {
            out.unit[i] = Vector3::zeros();
            ok = false;
        }
    }
    ok
}

/// Result of a least-squares FK solve.
#[derive(Debug, Clone, Copy)]
pub struct FkResult {
    /// Position estimate, m.
    pub position_m: Vector3<f64>,
    /// RMS length residual over the masked cables, m.
    pub rms_residual_m: f64,
    /// `false` when the normal equations were singular or the result not finite.
    pub ok: bool,
}

fn regularise_planar(robot: &RobotParams, h: &mut Matrix3<f64>) {
    if robot.planar {
        h[(2, 2)] += 1.0;
        h[(0, 2)] = 0.0;
        h[(2, 0)] = 0.0;
        h[(1, 2)] = 0.0;
        h[(2, 1)] = 0.0;
    }
}

/// Forward kinematics by Gauss-Newton on `sum_i (|a_i - p| - L_i)^2` over the cables in `mask`,
/// starting from `p0` (closed form is not needed: from the previous estimate it converges in
/// 2-3 iterations). Allocation-free.
pub fn fk_ls(
    robot: &RobotParams,
    lengths_m: &[f64; MAX_CABLES],
    mask: CableMask,
    p0: &Vector3<f64>,
    max_iter: usize,
) -> FkResult {
    let mut p = *p0;
    if robot.planar {
        p.z = 0.0;
    }
    let mut ok = true;
    for _ in 0..max_iter {
        let mut h = Matrix3::<f64>::zeros();
        let mut g = Vector3::<f64>::zeros();
        for i in 0..robot.n_cables {
            if !in_mask(mask, i) {
                continue;
            }
            let a = Vector3::from(robot.cables[i].anchor_eff_in_world_m);
            let d = a - p;
            let l = d.norm();
            if l < 1e-9 {
                continue;
            }
            let j = -d / l; // dL/dp
            let r = lengths_m[i] - l;
            h += j * j.transpose();
            g += j * r;
        }
        regularise_planar(robot, &mut h);
        let Some(hinv) = h.try_inverse() else {
            ok = false;
            break;
        };
        let step = hinv * g;
        p += step;
        if robot.planar {
            p.z = 0.0;
        }
        if step.norm() < 1e-10 {
            break;
        }
    }
    let mut ss = 0.0;
    let mut count = 0usize;
    for i in 0..robot.n_cables {
        if in_mask(mask, i) {
            let a = Vector3::from(robot.cables[i].anchor_eff_in_world_m);
            let r = lengths_m[i] - (a - p).norm();
            ss += r * r;
            count += 1;
        }
    }
    let rms = if count > 0 {
        (ss / count as f64).sqrt()
    } else {
        f64::NAN
    };
    ok &= p.iter().all(|v| v.is_finite());
    FkResult {
        position_m: p,
        rms_residual_m: rms,
        ok,
    }
}

/// Velocity by least squares from length rates: minimises `sum_i (-u_i . v - Ldot_i)^2` over `mask`.
/// Returns `None` when the masked directions do not span the motion space.
pub(crate) fn velocity_ls(
    robot: &RobotParams,
    geom: &CableGeometry,
    length_rate_m_s: &[f64; MAX_CABLES],
    mask: CableMask,
) -> Option<Vector3<f64>> {
    let mut h = Matrix3::<f64>::zeros();
    let mut g = Vector3::<f64>::zeros();
    for i in 0..robot.n_cables {
        if in_mask(mask, i) {
            let u = geom.unit[i];
            h += u * u.transpose();
            g -= u * length_rate_m_s[i];
        }
    }
    regularise_planar(robot, &mut h);
    let v = h.try_inverse()? * g;
    v.iter().all(|x| x.is_finite()).then_some(v)
}

/// Second derivative of the cable length for a point mass:
/// `Ldd = -u . a + (|v|^2 - (u . v)^2) / L`.
pub fn length_accel(u: &Vector3<f64>, l: f64, v: &Vector3<f64>, a: &Vector3<f64>) -> f64 {
    let uv = u.dot(v);
    -u.dot(a) + (v.norm_squared() - uv * uv) / l.max(1e-9)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::square_planar;

    #[test]
    fn fk_inverts_ik_and_velocity_matches_finite_differences() {
        let robot = square_planar();
        let p = Vector3::new(0.3, -0.2, 0.0);
        let v = Vector3::new(0.5, 0.25, 0.0);
        let mut g = CableGeometry::default();
        assert!(ik(&robot, &p, &mut g));
        let fk = fk_ls(&robot, &g.length_m, full_mask(4), &Vector3::zeros(), 20);
        assert!(fk.ok);
        assert!((fk.position_m - p).norm() < 1e-9);
        // length rates by central differences of IK
        let h = 1e-6;
        let (mut gp, mut gm) = (CableGeometry::default(), CableGeometry::default());
        ik(&robot, &(p + v * h), &mut gp);
        ik(&robot, &(p - v * h), &mut gm);
        let mut ldot = [0.0; MAX_CABLES];
        for i in 0..4 {
            ldot[i] = (gp.length_m[i] - gm.length_m[i]) / (2.0 * h);
        }
        let vest = velocity_ls(&robot, &g, &ldot, full_mask(4)).unwrap();
        assert!((vest - v).norm() < 1e-6);
        // length acceleration against second differences along p(t) = p + v t + a t^2 / 2
        let a = Vector3::new(-1.0, 2.0, 0.0);
        let len = |t: f64| {
            let mut gg = CableGeometry::default();
            ik(&robot, &(p + v * t + a * (0.5 * t * t)), &mut gg);
            gg.length_m[1]
        };
        let hh = 1e-4;
        let fd = (len(hh) - 2.0 * len(0.0) + len(-hh)) / (hh * hh);
        let an = length_accel(&g.unit[1], g.length_m[1], &v, &a);
        assert!((fd - an).abs() < 1e-4, "{fd} vs {an}");
    }

    #[test]
    fn leave_one_out_isolates_a_wrong_length_with_two_redundant_cables() {
        let robot = square_planar();
        let p = Vector3::new(0.1, 0.2, 0.0);
        let mut g = CableGeometry::default();
        ik(&robot, &p, &mut g);
        let mut l = g.length_m;
        l[2] -= 0.05; // cable 2 reeled in: inconsistent
        let mut best = (usize::MAX, f64::INFINITY);
        for k in 0..4 {
            let r = fk_ls(&robot, &l, full_mask(4) & !(1 << k), &p, 20);
            if r.rms_residual_m < best.1 {
                best = (k, r.rms_residual_m);
            }
        }
        assert_eq!(best.0, 2);
        assert!(best.1 < 1e-9);
    }
}

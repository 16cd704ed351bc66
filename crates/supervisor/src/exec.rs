//! Stage 6: execution. Tension distribution over the healthy cables (force balance
//! `sum_i tau_i u_i = m (a - g)`, thesis 2.x, point mass), clamped to the (degraded) bounds, and
//! motor torques from the winch model `T = I beta_dd + C beta_d + r tau` (thesis 2.10).
//! Allocation-free; the result is always finite.

use nalgebra::{Matrix3, Vector3};

use crate::kin::{CableGeometry, CableMask, in_mask};
use crate::params::{MAX_CABLES, RobotParams};

/// Tension bounds in use for each cable (already tightened in the degraded state).
#[derive(Debug, Clone, Copy)]
pub struct Bounds {
    /// Lower bound, N.
    pub lo_n: [f64; MAX_CABLES],
    /// Upper bound, N.
    pub hi_n: [f64; MAX_CABLES],
}

impl Bounds {
    /// Bounds from the robot with the upper bound lowered by `margin` (fraction of the range):
    /// the degraded state after a break is stricter on the peak tension.
    pub fn from_robot(robot: &RobotParams, margin: f64) -> Self {
        let mut b = Bounds {
            lo_n: [0.0; MAX_CABLES],
            hi_n: [0.0; MAX_CABLES],
        };
        for i in 0..robot.n_cables {
            let c = &robot.cables[i];
            let span = c.tension_max_n - c.tension_min_n;
            b.lo_n[i] = c.tension_min_n;
            b.hi_n[i] = c.tension_max_n - margin * span;
        }
        b
    }
}

/// Distributes the force `f_n` (world, N) over the cables in `healthy`, starting from a low
/// reference tension and clamping iteratively (cables that hit a bound are fixed and the rest
/// re-solved, at most `n_cables` rounds). Writes all `n_cables` entries of `out` (0 for cables
/// outside `healthy`). Returns the residual force norm `|U tau - f|`, N (0 when feasible).
pub fn distribute(
    robot: &RobotParams,
    geom: &CableGeometry,
    healthy: CableMask,
    bounds: &Bounds,
    f_n: &Vector3<f64>,
    out: &mut [f64; MAX_CABLES],
) -> f64 {
    let n = robot.n_cables;
    let mut free = healthy;
    for i in 0..n {
        out[i] = if in_mask(healthy, i) {
            bounds.lo_n[i] + 0.1 * (bounds.hi_n[i] - bounds.lo_n[i])
        } else {
            0.0
        };
    }
    for _round in 0..=n {
        // force still needed from the free cables
        let mut need = *f_n;
        for i in 0..n {
            if in_mask(healthy, i) && !in_mask(free, i) {
                need -= geom.unit[i] * out[i];
            }
        }
        let mut h = Matrix3::<f64>::zeros();
        let mut base = Vector3::<f64>::zeros();
        for i in 0..n {
            if in_mask(free, i) {
                let u = geom.unit[i];
                h += u * u.transpose();
                base += u * (bounds.lo_n[i] + 0.1 * (bounds.hi_n[i] - bounds.lo_n[i]));
            }
        }
        if robot.planar {
            h[(2, 2)] += 1.0;
        }
        let lambda = h
            .try_inverse()
            .map(|hi| hi * (need - base))
            .unwrap_or_else(Vector3::zeros);
        let mut clamped_any = false;
        for i in 0..n {
            if in_mask(free, i) {
                let t0 = bounds.lo_n[i] + 0.1 * (bounds.hi_n[i] - bounds.lo_n[i]);
                let t = t0 + geom.unit[i].dot(&lambda);
                let c = if t.is_finite() {
                    t.clamp(bounds.lo_n[i], bounds.hi_n[i])
                } else {
                    bounds.lo_n[i]
                };
                out[i] = c;
                if c.to_bits() != t.to_bits() {
                    clamped_any = true;
                    free &= !(1u16 << i);
                }
            }
        }
        if !clamped_any || free == 0 {
            break;
        }
    }
    let mut r = residual(robot, geom, n, out, f_n).norm();
    if r > 1e-9 * (1.0 + f_n.norm()) {
        r = refine(robot, geom, healthy, bounds, f_n, out);
    }
    if r.is_finite() { r } else { f64::INFINITY }
}

fn residual(
    robot: &RobotParams,
    geom: &CableGeometry,
    n: usize,
    tau: &[f64; MAX_CABLES],
    f_n: &Vector3<f64>,
) -> Vector3<f64> {
    let mut res = -*f_n;
    for i in 0..n {
        res += geom.unit[i] * tau[i];
    }
    if robot.planar {
        res.z = 0.0;
    }
    res
}

/// Infeasible force: projected-gradient descent on `|U tau - f|^2` within the bounds
/// (the best achievable force, thesis "best braking"), warm-started from the clamped solution.
/// Fixed iteration count, allocation-free. Returns the final residual norm, N.
fn refine(
    robot: &RobotParams,
    geom: &CableGeometry,
    healthy: CableMask,
    bounds: &Bounds,
    f_n: &Vector3<f64>,
    tau: &mut [f64; MAX_CABLES],
) -> f64 {
    let n = robot.n_cables;
    // Lipschitz constant of the gradient: largest eigenvalue of U U^T <= trace = count
    let mut h = Matrix3::<f64>::zeros();
    for i in 0..n {
        if in_mask(healthy, i) {
            h += geom.unit[i] * geom.unit[i].transpose();
        }
    }
    let l = h.symmetric_eigenvalues().max().max(1e-9);
    let step = 1.0 / l;
    for _ in 0..200 {
        let res = residual(robot, geom, n, tau, f_n);
        for i in 0..n {
            if in_mask(healthy, i) {
                let g = geom.unit[i].dot(&res);
                let t = (tau[i] - step * g).clamp(bounds.lo_n[i], bounds.hi_n[i]);
                tau[i] = if t.is_finite() { t } else { bounds.lo_n[i] };
            }
        }
    }
    residual(robot, geom, n, tau, f_n).norm()
}

/// Motor torque from the winch model (thesis 2.10): `T = I beta_dd + C beta_d + r tau`,
/// with `beta_dd = -Ldd / r`. `beta_d` is the measured pulley rate, rad/s.
pub fn winch_torque(
    robot: &RobotParams,
    i: usize,
    tension_n: f64,
    ldd_m_s2: f64,
    beta_d: f64,
) -> f64 {
    let c = &robot.cables[i];
    let beta_dd = -ldd_m_s2 / c.drum_radius_m;
    let t = c.winch_inertia_kg_m2 * beta_dd
        + c.winch_damping_nm_s_per_rad * beta_d
        + c.drum_radius_m * tension_n;
    if t.is_finite() {
        t
    } else {
        c.drum_radius_m * tension_n
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kin::{full_mask, ik};
    use crate::testutil::{square_planar, stadium};

    #[test]
    fn distribution_balances_gravity_within_bounds() {
        for robot in [stadium(), square_planar()] {
            let b = Bounds::from_robot(&robot, 0.0);
            let p = if robot.planar {
                Vector3::new(0.1, -0.1, 0.0)
            } else {
                Vector3::new(60.0, -40.0, -12.0)
            };
            let mut g = CableGeometry::default();
            ik(&robot, &p, &mut g);
            let f = -Vector3::from(robot.gravity_in_world_m_s2) * robot.mass_kg;
            let mut tau = [0.0; MAX_CABLES];
            let res = distribute(&robot, &g, full_mask(robot.n_cables), &b, &f, &mut tau);
            assert!(res < 1e-6, "residual {res}");
            let mut sum = Vector3::zeros();
            for i in 0..robot.n_cables {
                assert!(tau[i] >= b.lo_n[i] && tau[i] <= b.hi_n[i]);
                sum += g.unit[i] * tau[i];
            }
            assert!((sum - f).norm() < 1e-6);
            // without cable 0: still exact for m-1 >= dof cables when statically feasible
            let mut tau2 = [0.0; MAX_CABLES];
            let healthy = full_mask(robot.n_cables) & !1;
            let r2 = distribute(&robot, &g, healthy, &b, &f, &mut tau2);
            assert!(tau2[0].abs() < f64::MIN_POSITIVE);
            assert!(r2.is_finite());
        }
    }

    #[test]
    fn torque_matches_winch_equation() {
        let robot = stadium();
        let c = robot.cables[1];
        let t = winch_torque(&robot, 1, 100.0, 0.5, 2.0);
        let expect = c.winch_inertia_kg_m2 * (-0.5 / c.drum_radius_m)
            + c.winch_damping_nm_s_per_rad * 2.0
            + c.drum_radius_m * 100.0;
        assert!((t - expect).abs() < 1e-12);
    }
}

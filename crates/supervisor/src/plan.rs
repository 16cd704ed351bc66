//! Stage 5: recovery selection on the break cycle, and the reference each plan produces.
//!
//! The fallback of the chain is a critically damped approach from the failure state
//! `(p_f, v_f)` to a hold point that is statically feasible with the remaining cables:
//! `p(t) = p* + (e0 + (v_f + w e0) t) e^{-w t}`, `e0 = p_f - p*`, `w = 1 / T_brake`. With the
//! stop point `p_f + v_f T_brake` as `p*` this is "best braking then hold".

use nalgebra::Vector3;

use cdpr_model::kinematics::IkStatus;

use crate::exec::{Bounds, distribute_at};
use crate::kin::{CableMask, Kernel};
use crate::output::PlanKind;
use crate::params::{MAX_CABLES, MAX_DOF, RobotParams};

/// A task-space reference sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference {
    /// Position, m.
    pub p: Vector3<f64>,
    /// Velocity, m/s.
    pub v: Vector3<f64>,
    /// Acceleration, m/s^2.
    pub a: Vector3<f64>,
}

/// An executing plan (fixed size, `Copy`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plan {
    /// Which branch produced the plan.
    pub kind: PlanKind,
    /// Hold point the plan ends at, m.
    pub target_m: Vector3<f64>,
    e0: Vector3<f64>,
    v0: Vector3<f64>,
    w: f64,
    ellipse: Option<recovery_ellipse::EllipsePlan>,
}

impl Plan {
    /// Holding still at `p`.
    pub fn hold(p: Vector3<f64>, kind: PlanKind) -> Self {
        Self {
            kind,
            target_m: p,
            e0: Vector3::zeros(),
            v0: Vector3::zeros(),
            w: 1.0,
            ellipse: None,
        }
    }

    /// Critically damped approach from `(p_f, v_f)` to `target` with time constant `t_s`.
    pub(crate) fn approach(
        p_f: Vector3<f64>,
        v_f: Vector3<f64>,
        target: Vector3<f64>,
        t_s: f64,
        kind: PlanKind,
    ) -> Self {
        Self {
            kind,
            target_m: target,
            e0: p_f - target,
            v0: v_f,
            w: 1.0 / t_s.max(1e-3),
            ellipse: None,
        }
    }

    /// The linear recovery (thesis ch. 4) towards `safe_point`: the tensions come from the
    /// linear planner every cycle (`crate::linear`), so the reference is the safe point at rest
    /// (used for the log and as the hold point of last resort).
    pub fn linear(safe_point: Vector3<f64>) -> Self {
        Self::hold(safe_point, PlanKind::Linear)
    }

    /// A verified elliptical recovery (thesis chapter 5) from the ellipse planner.
    pub fn ellipse(plan: recovery_ellipse::EllipsePlan) -> Self {
        Self {
            kind: PlanKind::Ellipse,
            target_m: Vector3::from(plan.landing_point_in_world()),
            e0: Vector3::zeros(),
            v0: Vector3::zeros(),
            w: 1.0,
            ellipse: Some(plan),
        }
    }

    /// Reference at plan time `t_s` (>= 0), s. Allocation-free, finite for finite inputs.
    pub fn sample(&self, t_s: f64) -> Reference {
        let t = t_s.max(0.0);
        if let Some(e) = &self.ellipse {
            let (p, v, a) = e.sample(t);
            return Reference {
                p: Vector3::from(p),
                v: Vector3::from(v),
                a: Vector3::from(a),
            };
        }
        let w = self.w;
        let k = self.v0 + self.e0 * w;
        let ex = (-w * t).exp();
        Reference {
            p: self.target_m + (self.e0 + k * t) * ex,
            v: (self.v0 - k * (w * t)) * ex,
            a: (self.v0 * (-2.0 * w) - self.e0 * (w * w) + k * (w * w * t)) * ex,
        }
    }

    /// Plan time after which the reference is within 1 mm and 1 mm/s of rest, s.
    pub fn settle_time_s(&self) -> f64 {
        if let Some(e) = &self.ellipse {
            return e.duration_s();
        }
        let mag = self.e0.norm() + self.v0.norm() / self.w;
        if mag < 1e-3 {
            return 0.0;
        }
        // (1 + w t) e^{-w t} * mag < 1e-3, solved coarsely
        let mut t = 0.0;
        while t < 120.0 && (1.0 + self.w * t) * (-self.w * t).exp() * mag * self.w.max(1.0) > 1e-3 {
            t += 0.05;
        }
        t
    }
}

/// Static hold check: can the remaining cables hold the platform still at `p` within `bounds`?
/// Returns the tension margin (min over cables of the distance to a bound over the range;
/// negative when the force balance is not met: minus the wrench residual of cdpr-model's best
/// effort over `1 + |m g|`). Uses the kernel's planning kinematics (the estimate's is kept).
pub fn hold_margin(
    kernel: &mut Kernel,
    robot: &RobotParams,
    healthy: CableMask,
    bounds: &Bounds,
    p: &Vector3<f64>,
) -> f64 {
    let n = kernel.dof();
    let m = robot.n_cables;
    if !matches!(
        kernel.kin_plan.update(&p.as_slice()[..n]),
        Ok(IkStatus::Regular)
    ) {
        return -1.0;
    }
    let f = -Vector3::from(robot.gravity_in_world_m_s2) * robot.mass_kg;
    let mut w = [0.0; MAX_DOF];
    w[..n].copy_from_slice(&f.as_slice()[..n]);
    let mut tau = [0.0; MAX_CABLES];
    let Kernel { kin_plan, dist, .. } = kernel;
    let feasible = distribute_at(dist, kin_plan, healthy, bounds, &w[..n], &mut tau[..m]);
    if !feasible {
        let mut sw = [0.0; MAX_DOF];
        let res = match kin_plan.wrench_from_tensions(&tau[..m], &mut sw[..n]) {
            Ok(()) => (0..n).map(|k| (sw[k] - w[k]).powi(2)).sum::<f64>().sqrt(),
            Err(_) => f64::INFINITY,
        };
        return -res.clamp(1e-9, 1e12) / (1.0 + f.norm());
    }
    let mut margin = f64::INFINITY;
    for i in 0..m {
        if healthy & (1u16 << i) != 0 {
            let span = (bounds.hi_n[i] - bounds.lo_n[i]).max(1e-9);
            let mg = ((tau[i] - bounds.lo_n[i]) / span).min((bounds.hi_n[i] - tau[i]) / span);
            margin = margin.min(mg);
        }
    }
    margin
}

/// Clamps `p` into the collision box shrunk by `inset` (m) on every side of the motion space.
pub(crate) fn clamp_to_box(robot: &RobotParams, p: &Vector3<f64>, inset: f64) -> Vector3<f64> {
    let mut q = *p;
    let dims = robot.dof();
    for k in 0..dims {
        let lo = robot.box_min_in_world_m[k];
        let hi = robot.box_max_in_world_m[k];
        let pad = inset.min(0.25 * (hi - lo).max(0.0));
        q[k] = q[k].clamp(lo + pad, (hi - pad).max(lo + pad));
    }
    if robot.planar {
        q.z = 0.0;
    }
    q
}

/// Chooses the fallback hold point: the braking stop point if holdable, else the holdable
/// candidate closest to it (safe points, then points on the segment towards the centroid of
/// the remaining anchors). Returns the target and whether it is holdable.
#[allow(clippy::too_many_arguments)]
pub(crate) fn fallback_target(
    kernel: &mut Kernel,
    robot: &RobotParams,
    healthy: CableMask,
    bounds: &Bounds,
    p_f: &Vector3<f64>,
    v_f: &Vector3<f64>,
    brake_t_s: f64,
    safe_points: &[Vector3<f64>],
) -> (Vector3<f64>, bool) {
    let inset = 0.05 * box_scale(robot);
    let stop = clamp_to_box(robot, &(p_f + v_f * brake_t_s), inset);
    if hold_margin(kernel, robot, healthy, bounds, &stop) >= 0.0 {
        return (stop, true);
    }
    let mut best: Option<(f64, Vector3<f64>)> = None;
    for sp in safe_points {
        if hold_margin(kernel, robot, healthy, bounds, sp) >= 0.0 {
            let d = (sp - stop).norm();
            if best.is_none_or(|(bd, _)| d < bd) {
                best = Some((d, *sp));
            }
        }
    }
    if let Some((_, p)) = best {
        return (p, true);
    }
    // walk from the stop point towards the centroid of the remaining anchors (at stop height)
    let mut c = Vector3::zeros();
    let mut k = 0.0;
    for i in 0..robot.n_cables {
        if healthy & (1u16 << i) != 0 {
            c += Vector3::from(robot.cables[i].anchor_eff_in_world_m);
            k += 1.0;
        }
    }
    if k > 0.0 {
        c /= k;
        let dims = robot.dof();
        // keep the vertical coordinate of the stop point (gravity axis)
        let vertical = if robot.planar { 1 } else { 2 };
        if dims > vertical {
            c[vertical] = stop[vertical];
        }
        for step in 1..=20 {
            let s = f64::from(step) / 20.0;
            let q = clamp_to_box(robot, &(stop + (c - stop) * s), inset);
            if hold_margin(kernel, robot, healthy, bounds, &q) >= 0.0 {
                return (q, true);
            }
        }
    }
    (stop, false)
}

/// A length scale of the robot (largest box side), m.
pub(crate) fn box_scale(robot: &RobotParams) -> f64 {
    let mut s: f64 = 0.0;
    for k in 0..robot.dof() {
        s = s.max(robot.box_max_in_world_m[k] - robot.box_min_in_world_m[k]);
    }
    s.max(1e-3)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn approach_reference_is_consistent_with_its_derivatives() {
        let p = Plan::approach(
            Vector3::new(1.0, 2.0, 3.0),
            Vector3::new(-3.0, 1.0, 0.5),
            Vector3::new(0.0, 0.0, 1.0),
            0.4,
            PlanKind::Fallback,
        );
        let r0 = p.sample(0.0);
        assert!((r0.p - Vector3::new(1.0, 2.0, 3.0)).norm() < 1e-12);
        assert!((r0.v - Vector3::new(-3.0, 1.0, 0.5)).norm() < 1e-12);
        for t in [0.0, 0.1, 0.7, 2.0] {
            let h = 1e-6;
            let (a, b, c) = (p.sample(t + h), p.sample(t), p.sample((t - h).max(0.0)));
            let dv = if t == 0.0 {
                (a.p - b.p) / h
            } else {
                (a.p - c.p) / (2.0 * h)
            };
            assert!((dv - b.v).norm() < 1e-4);
            let da = if t == 0.0 {
                (a.v - b.v) / h
            } else {
                (a.v - c.v) / (2.0 * h)
            };
            assert!((da - b.a).norm() < 1e-3);
        }
        let end = p.sample(p.settle_time_s());
        assert!((end.p - p.target_m).norm() < 2e-3);
    }
}

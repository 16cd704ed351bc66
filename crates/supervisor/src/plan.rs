//! Stage 5: recovery selection on the break cycle, and the reference each plan produces.
//!
//! The fallback of the chain is a critically damped approach from the failure state
//! `(p_f, v_f)` to a hold point that is statically feasible with the remaining cables:
//! `p(t) = p* + (e0 + (v_f + w e0) t) e^{-w t}`, `e0 = p_f - p*`, `w = 1 / T_brake`. With the
//! stop point `p_f + v_f T_brake` as `p*` this is "best braking then hold".

use nalgebra::Vector3;

use cdpr_model::MotionType;
use cdpr_model::kinematics::IkStatus;
use cdpr_model::rotation::{rotation_from_vector, twist_between, vector_from_rotation};

use crate::exec::{Bounds, distribute_at};
use crate::kin::{CableMask, Kernel};
use crate::output::PlanKind;
use crate::params::{MAX_CABLES, MAX_DOF, RobotParams};

/// A task-space reference sample. The rotational part is zero for point masses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference {
    /// Position, m.
    pub p: Vector3<f64>,
    /// Velocity, m/s.
    pub v: Vector3<f64>,
    /// Acceleration, m/s^2.
    pub a: Vector3<f64>,
    /// Orientation, platform -> world: rotation vector (axis x angle), rad; `[0, 0, phi]` for a
    /// planar rigid body (phi unwrapped), zero for point masses.
    pub rot_rad: Vector3<f64>,
    /// Angular velocity in the world frame, rad/s.
    pub omega_rad_s: Vector3<f64>,
    /// Angular acceleration in the world frame, rad/s^2.
    pub alpha_rad_s2: Vector3<f64>,
}

impl Reference {
    /// The reference pose in the convention of `motion` (first dof entries).
    pub fn pose(&self, motion: MotionType) -> [f64; MAX_DOF] {
        pack(motion, &self.p, &self.rot_rad)
    }

    /// The reference twist `[v; omega]` in the convention of `motion` (first dof entries).
    pub fn twist(&self, motion: MotionType) -> [f64; MAX_DOF] {
        pack(motion, &self.v, &self.omega_rad_s)
    }

    /// The reference twist derivative `[a; alpha]` (first dof entries).
    pub fn twist_dot(&self, motion: MotionType) -> [f64; MAX_DOF] {
        pack(motion, &self.a, &self.alpha_rad_s2)
    }
}

/// Packs a linear and an angular 3-vector into the pose / twist convention of `motion`:
/// `[x, y]`, `[x, y, z]`, `[x, y, phi]` (angular z), `[x, y, z, rx, ry, rz]`.
pub fn pack(motion: MotionType, lin: &Vector3<f64>, ang: &Vector3<f64>) -> [f64; MAX_DOF] {
    let mut x = [0.0; MAX_DOF];
    match motion {
        MotionType::PlanarPointMass => {
            x[0] = lin.x;
            x[1] = lin.y;
        }
        MotionType::PlanarRigidBody => {
            x[0] = lin.x;
            x[1] = lin.y;
            x[2] = ang.z;
        }
        MotionType::SpatialRigidBody => {
            x[..3].copy_from_slice(lin.as_slice());
            x[3..6].copy_from_slice(ang.as_slice());
        }
        _ => x[..3].copy_from_slice(lin.as_slice()),
    }
    x
}

/// Inverse of [`pack`]: the linear and angular 3-vectors of a pose or twist of `motion`.
pub fn unpack(motion: MotionType, x: &[f64; MAX_DOF]) -> (Vector3<f64>, Vector3<f64>) {
    match motion {
        MotionType::PlanarPointMass => (Vector3::new(x[0], x[1], 0.0), Vector3::zeros()),
        MotionType::PlanarRigidBody => {
            (Vector3::new(x[0], x[1], 0.0), Vector3::new(0.0, 0.0, x[2]))
        }
        MotionType::SpatialRigidBody => (
            Vector3::new(x[0], x[1], x[2]),
            Vector3::new(x[3], x[4], x[5]),
        ),
        _ => (Vector3::new(x[0], x[1], x[2]), Vector3::zeros()),
    }
}

/// An executing plan (fixed size, `Copy`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plan {
    /// Which branch produced the plan.
    pub kind: PlanKind,
    /// Hold point the plan ends at, m.
    pub target_m: Vector3<f64>,
    /// Orientation the plan ends at (rigid bodies; zero for point masses): rotation vector
    /// platform -> world, rad (`[0, 0, phi]` planar).
    pub target_rot_rad: Vector3<f64>,
    e0: Vector3<f64>,
    v0: Vector3<f64>,
    /// Initial orientation error `R(0) = exp([e0_rot]x) R_target`, rad.
    e0_rot: Vector3<f64>,
    /// Initial angular velocity, world, rad/s.
    w0_rot: Vector3<f64>,
    /// `true`: the orientation composes as spatial rotations (spatial rigid body); else it adds
    /// (planar angle, or zero).
    spatial_rot: bool,
    w: f64,
    /// Rate of the orientation profile, 1/s (the inverse of its time constant).
    w_rot: f64,
    ellipse: Option<recovery_ellipse::EllipsePlan>,
}

impl Plan {
    /// Holding still at `p`.
    pub fn hold(p: Vector3<f64>, kind: PlanKind) -> Self {
        Self {
            kind,
            target_m: p,
            target_rot_rad: Vector3::zeros(),
            e0: Vector3::zeros(),
            v0: Vector3::zeros(),
            e0_rot: Vector3::zeros(),
            w0_rot: Vector3::zeros(),
            spatial_rot: false,
            w: 1.0,
            w_rot: 1.0,
            ellipse: None,
        }
    }

    /// Holding still at the pose `x` of `motion` (first dof entries).
    pub fn hold_pose(motion: MotionType, x: &[f64; MAX_DOF], kind: PlanKind) -> Self {
        let (p, r) = unpack(motion, x);
        Self {
            target_rot_rad: r,
            spatial_rot: motion == MotionType::SpatialRigidBody,
            ..Self::hold(p, kind)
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
            target_rot_rad: Vector3::zeros(),
            e0: p_f - target,
            v0: v_f,
            e0_rot: Vector3::zeros(),
            w0_rot: Vector3::zeros(),
            spatial_rot: false,
            w: 1.0 / t_s.max(1e-3),
            w_rot: 1.0 / t_s.max(1e-3),
            ellipse: None,
        }
    }

    /// Critically damped approach of the full pose of `motion`: from the failure pose `x_f`
    /// with twist `xi_f` to the pose `target` (first dof entries), time constant `t_s` for the
    /// position and `t_rot_s` for the orientation. The orientation error `e(t)`
    /// (`R(t) = exp([e]x) R_target`) follows the profile of the position error, from `e(0)`
    /// (the rotation taking the target to `x_f`) and `omega_f`.
    pub(crate) fn approach_pose(
        motion: MotionType,
        x_f: &[f64; MAX_DOF],
        xi_f: &[f64; MAX_DOF],
        target: &[f64; MAX_DOF],
        t_s: f64,
        t_rot_s: f64,
        kind: PlanKind,
    ) -> Self {
        let (p_f, _) = unpack(motion, x_f);
        let (v_f, w_f) = unpack(motion, xi_f);
        let (p_t, r_t) = unpack(motion, target);
        let dof = motion.dof();
        let mut d = [0.0; MAX_DOF];
        twist_between(motion, &target[..dof], &x_f[..dof], &mut d[..dof]);
        let (_, e0_rot) = unpack(motion, &d);
        Self {
            target_rot_rad: r_t,
            e0_rot,
            w0_rot: w_f,
            spatial_rot: motion == MotionType::SpatialRigidBody,
            w_rot: 1.0 / t_rot_s.max(1e-3),
            ..Self::approach(p_f, v_f, p_t, t_s, kind)
        }
    }

    /// The pose the plan ends at in the convention of `motion`.
    pub fn target_pose(&self, motion: MotionType) -> [f64; MAX_DOF] {
        pack(motion, &self.target_m, &self.target_rot_rad)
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
            target_m: Vector3::from(plan.landing_point_in_world()),
            ellipse: Some(plan),
            ..Self::hold(Vector3::zeros(), PlanKind::Ellipse)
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
                rot_rad: Vector3::zeros(),
                omega_rad_s: Vector3::zeros(),
                alpha_rad_s2: Vector3::zeros(),
            };
        }
        let w = self.w;
        let k = self.v0 + self.e0 * w;
        let ex = (-w * t).exp();
        let wr = self.w_rot;
        let kr = self.w0_rot + self.e0_rot * wr;
        let exr = (-wr * t).exp();
        let er = (self.e0_rot + kr * t) * exr;
        let rot_rad = if self.spatial_rot {
            vector_from_rotation(
                &(rotation_from_vector(&er) * rotation_from_vector(&self.target_rot_rad)),
            )
        } else {
            self.target_rot_rad + er
        };
        Reference {
            p: self.target_m + (self.e0 + k * t) * ex,
            v: (self.v0 - k * (w * t)) * ex,
            a: (self.v0 * (-2.0 * w) - self.e0 * (w * w) + k * (w * w * t)) * ex,
            rot_rad,
            omega_rad_s: (self.w0_rot - kr * (wr * t)) * exr,
            alpha_rad_s2: (self.w0_rot * (-2.0 * wr) - self.e0_rot * (wr * wr)
                + kr * (wr * wr * t))
                * exr,
        }
    }

    /// Plan time after which the reference is within 1 mm and 1 mm/s of rest (and 1 mrad,
    /// 1 mrad/s for a rigid body), s.
    pub fn settle_time_s(&self) -> f64 {
        if let Some(e) = &self.ellipse {
            return e.duration_s();
        }
        let mag = (self.e0.norm() + self.v0.norm() / self.w)
            .max(self.e0_rot.norm() + self.w0_rot.norm() / self.w_rot);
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
/// Point masses (the position is the pose); rigid bodies use [`hold_margin_pose`].
pub fn hold_margin(
    kernel: &mut Kernel,
    robot: &RobotParams,
    healthy: CableMask,
    bounds: &Bounds,
    p: &Vector3<f64>,
) -> f64 {
    let n = kernel.dof();
    if n > 3 || robot.is_rigid() {
        let x = pack(robot.motion, p, &Vector3::from(robot.home_rotation_rad));
        return hold_margin_pose(kernel, robot, healthy, bounds, &x);
    }
    let mut x = [0.0; MAX_DOF];
    x[..n].copy_from_slice(&p.as_slice()[..n]);
    hold_margin_pose(kernel, robot, healthy, bounds, &x)
}

/// [`hold_margin`] at the full pose `x` (first dof entries, convention of `robot.motion`):
/// the static wrench is the weight (force `-m g`, no moment about the platform origin, which
/// is its centre of mass), for every motion type.
pub fn hold_margin_pose(
    kernel: &mut Kernel,
    robot: &RobotParams,
    healthy: CableMask,
    bounds: &Bounds,
    x: &[f64; MAX_DOF],
) -> f64 {
    let n = kernel.dof();
    let m = robot.n_cables;
    if !matches!(kernel.kin_plan.update(&x[..n]), Ok(IkStatus::Regular)) {
        return -1.0;
    }
    let f = -Vector3::from(robot.gravity_in_world_m_s2) * robot.mass_kg;
    let mut w = [0.0; MAX_DOF];
    let pd = robot.point_dim().min(n);
    w[..pd].copy_from_slice(&f.as_slice()[..pd]);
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

/// `true` when the cables in `healthy` can hold the platform still at the pose `x` (first
/// dof entries) with every tension at least `frac` of its range away from both of its
/// `bounds`: the static wrench (the weight) distributed exactly (cdpr-model's distribution,
/// exact whenever a solution exists) within the bounds shrunk by `frac` of the range. Unlike
/// [`hold_margin_pose`] (the margin of one particular distribution, 0 as soon as that
/// distribution puts a cable at a bound) this is a property of the pose: some tension vector
/// with that margin exists. Uses the kernel's planning kinematics. Allocation-free.
pub fn holds_with_margin(
    kernel: &mut Kernel,
    robot: &RobotParams,
    healthy: CableMask,
    bounds: &Bounds,
    x: &[f64; MAX_DOF],
    frac: f64,
) -> bool {
    let n = kernel.dof();
    let m = robot.n_cables;
    if !matches!(kernel.kin_plan.update(&x[..n]), Ok(IkStatus::Regular)) {
        return false;
    }
    let mut shrunk = *bounds;
    for i in 0..m {
        let pad = frac.clamp(0.0, 0.49) * (bounds.hi_n[i] - bounds.lo_n[i]).max(0.0);
        shrunk.lo_n[i] = bounds.lo_n[i] + pad;
        shrunk.hi_n[i] = bounds.hi_n[i] - pad;
    }
    let f = -Vector3::from(robot.gravity_in_world_m_s2) * robot.mass_kg;
    let mut w = [0.0; MAX_DOF];
    let pd = robot.point_dim().min(n);
    w[..pd].copy_from_slice(&f.as_slice()[..pd]);
    let mut tau = [0.0; MAX_CABLES];
    let Kernel { kin_plan, dist, .. } = kernel;
    distribute_at(dist, kin_plan, healthy, &shrunk, &w[..n], &mut tau[..m])
}

/// Clamps `p` into the collision box shrunk by `inset` (m) on every side of the motion space.
pub(crate) fn clamp_to_box(robot: &RobotParams, p: &Vector3<f64>, inset: f64) -> Vector3<f64> {
    let mut q = *p;
    let dims = robot.point_dim();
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

/// Least static tension margin of a fallback hold point, as a fraction of each remaining
/// cable's degraded tension range: some tension vector holding the weight there keeps every
/// cable at least this far from both of its bounds ([`holds_with_margin`]). A point held
/// only at a bound (a margin of 0) cannot be regulated: on the prototype, a hold point
/// where the third cable sat 0.9 N above its lower bound slackened it under the approach
/// and the platform swung (lockstep grid, cable 1 cut at 1.8 s).
pub const FALLBACK_HOLD_MARGIN_FRACTION: f64 = 0.15;

/// Cap on the static tension margin of a fallback hold point, in platform weights (`m |g|`):
/// on robots whose tension range is many weights (the 200 N prototype: 19 weights) a
/// fraction of the range would leave no hold point at all, while a few newtons keep a
/// cable off its bound. The margin is the smaller of the two.
pub const FALLBACK_HOLD_MARGIN_WEIGHTS: f64 = 0.3;

/// Points of the walk from the stop point towards the centroid of the remaining anchors
/// searched by [`fallback_target`].
pub const FALLBACK_WALK_STEPS: u32 = 40;

/// The margin fraction of the degraded ranges a fallback hold point must keep:
/// [`FALLBACK_HOLD_MARGIN_FRACTION`], lowered so that the margin of the widest remaining
/// range is at most [`FALLBACK_HOLD_MARGIN_WEIGHTS`] weights.
pub(crate) fn fallback_margin_fraction(
    robot: &RobotParams,
    healthy: CableMask,
    bounds: &Bounds,
) -> f64 {
    let weight_n = Vector3::from(robot.gravity_in_world_m_s2).norm() * robot.mass_kg;
    let mut span_n: f64 = 0.0;
    for i in 0..robot.n_cables {
        if healthy & (1u16 << i) != 0 {
            span_n = span_n.max(bounds.hi_n[i] - bounds.lo_n[i]);
        }
    }
    if weight_n <= 0.0 || span_n <= 0.0 {
        return FALLBACK_HOLD_MARGIN_FRACTION;
    }
    FALLBACK_HOLD_MARGIN_FRACTION.min(FALLBACK_HOLD_MARGIN_WEIGHTS * weight_n / span_n)
}

/// Chooses the fallback hold point: the braking stop point if the remaining cables hold it
/// statically with [`fallback_margin_fraction`] of their degraded ranges
/// ([`holds_with_margin`]), else the closest safe point that does, else the first point that
/// does on the segment from the stop point towards the centroid of the remaining anchors (at
/// the stop point's height), all inside the collision box. Returns the target and whether it
/// holds with that margin; `false`: no such point was found, and the target is the first of
/// those candidates held within the bounds at all (a cable at a bound, [`hold_margin`] >= 0),
/// else the stop point (no static hold is planned). Allocation-free.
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
    let frac = fallback_margin_fraction(robot, healthy, bounds);
    let with_margin = |kernel: &mut Kernel, q: &Vector3<f64>| {
        let x = pack(robot.motion, q, &Vector3::from(robot.home_rotation_rad));
        holds_with_margin(kernel, robot, healthy, bounds, &x, frac)
    };
    if let Some(q) = search_hold(
        kernel,
        robot,
        healthy,
        &stop,
        inset,
        safe_points,
        with_margin,
    ) {
        return (q, true);
    }
    // no point with the margin: a point held within the bounds (some cable at a bound), not
    // reported as held with margin; else the stop point (no static hold planned)
    let at_bound = |kernel: &mut Kernel, q: &Vector3<f64>| {
        hold_margin(kernel, robot, healthy, bounds, q) >= 0.0
    };
    let q = search_hold(kernel, robot, healthy, &stop, inset, safe_points, at_bound);
    (q.unwrap_or(stop), false)
}

/// The candidates of [`fallback_target`] in order (the stop point, the safe points inside
/// the box by distance to the stop point, the walk towards the centroid of the remaining
/// anchors): the first that `accept` takes.
fn search_hold(
    kernel: &mut Kernel,
    robot: &RobotParams,
    healthy: CableMask,
    stop: &Vector3<f64>,
    inset: f64,
    safe_points: &[Vector3<f64>],
    accept: impl Fn(&mut Kernel, &Vector3<f64>) -> bool,
) -> Option<Vector3<f64>> {
    if accept(kernel, stop) {
        return Some(*stop);
    }
    let mut best: Option<(f64, Vector3<f64>)> = None;
    for sp in safe_points {
        let inside = (clamp_to_box(robot, sp, 0.0) - sp).norm() < 1e-9;
        if inside && accept(kernel, sp) {
            let d = (sp - stop).norm();
            if best.is_none_or(|(bd, _)| d < bd) {
                best = Some((d, *sp));
            }
        }
    }
    if let Some((_, p)) = best {
        return Some(p);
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
        let dims = robot.point_dim();
        // keep the vertical coordinate of the stop point (gravity axis)
        let vertical = if robot.planar { 1 } else { 2 };
        if dims > vertical {
            c[vertical] = stop[vertical];
        }
        for step in 1..=FALLBACK_WALK_STEPS {
            let s = f64::from(step) / f64::from(FALLBACK_WALK_STEPS);
            let q = clamp_to_box(robot, &(stop + (c - stop) * s), inset);
            if accept(kernel, &q) {
                return Some(q);
            }
        }
    }
    None
}

/// A length scale of the robot (largest box side), m.
pub(crate) fn box_scale(robot: &RobotParams) -> f64 {
    let mut s: f64 = 0.0;
    for k in 0..robot.point_dim() {
        s = s.max(robot.box_max_in_world_m[k] - robot.box_min_in_world_m[k]);
    }
    s.max(1e-3)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 2-DOF prototype after a cut of cable 1 at rest-like speed right of anchor 0 (the
    /// lockstep case cut at 1.8 s): the braking stop and the safe point are not holdable by
    /// cables 0 and 2, so the fallback walks towards their anchors. Oracle: with 2 cables and
    /// 2 DOF the static tensions are unique; they are solved here by Cramer's rule from the
    /// robot file's anchors and must be at least the margin fraction of the degraded range from
    /// both degraded bounds, inside the collision box.
    #[test]
    fn fallback_target_is_held_statically_with_margin_prototype_cut_1() {
        let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../../configs/robots/prototype_2dof.toml");
        let robot = cdpr_model::Robot::from_toml_path(path).unwrap();
        let (params, safe) = crate::model::params_from_robot(&robot).unwrap();
        let mut kernel = Kernel::new(&robot).unwrap();
        let bounds = Bounds::from_robot(&params, 0.02);
        let healthy: CableMask = 0b101;
        let sp: Vec<Vector3<f64>> = safe.iter().map(|s| Vector3::from(*s)).collect();
        let p_f = Vector3::new(0.7443, 0.8983, 0.0);
        let v_f = Vector3::new(0.0744, 0.0178, 0.0);
        let (q, ok) = fallback_target(&mut kernel, &params, healthy, &bounds, &p_f, &v_f, 0.4, &sp);
        assert!(ok, "a holdable point exists left of anchor 0");
        let bx = robot.collision_box();
        for d in 0..2 {
            assert!(q[d] > bx.min_in_world[d] && q[d] < bx.max_in_world[d]);
        }
        let c = robot.cables();
        let u = |i: usize| (c[i].anchor_in_world - q).try_normalize(1e-12).unwrap();
        let (a, b) = (u(0), u(2));
        let mg = robot.mass_kg() * robot.gravity_in_world_m_s2().norm();
        // a t0 + b t2 = (0, m g)
        let det = a.x * b.y - b.x * a.y;
        let t0 = (0.0 * b.y - b.x * mg) / det;
        let t2 = (a.x * mg - 0.0 * a.y) / det;
        for (i, t) in [(0, t0), (2, t2)] {
            let lo = c[i].tension_min_n;
            let hi = c[i].tension_max_n - 0.02 * (c[i].tension_max_n - lo);
            let pad = fallback_margin_fraction(&params, healthy, &bounds) * (hi - lo);
            assert!(
                pad >= 0.1 * (hi - lo),
                "the 20 N prototype keeps a tenth of its range"
            );
            assert!(
                t >= lo + pad - 1e-6 && t <= hi - pad + 1e-6,
                "cable {i}: {t:.3} N outside [{:.3}, {:.3}] at {q:?}",
                lo + pad,
                hi - pad
            );
        }
    }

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

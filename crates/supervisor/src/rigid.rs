//! The rigid-body branch of the recovery (planar 3-DOF and spatial 6-DOF platforms): braking
//! pose, hold-pose search and per-cable readiness. The point-mass planners (ellipse, linear)
//! do not apply to rigid bodies.
//!
//! After the break of a cable, a robot still redundant (at least dof + 1 cables left) brakes
//! its linear and angular velocity with the remaining cables (the executed wrench is kept
//! inside their wrench-feasible set every cycle, `crate::exec::distribute_scaled`) and holds at
//! the nearest pose whose static wrench (the weight) is feasible within the degraded bounds:
//! the braking stop pose when it is, else a pose of the cable's offline candidate table
//! ([`crate::RecoveryPlanners::set_hold_candidates`]; without an offline table the core
//! fills it at start-up by [`search_hold_pose`], a pattern search on the static tension
//! margin from the home pose: the 7-cable static workspace of an 8-cable 6-DOF robot is a thin
//! region of the pose space, on `ipanema_2` away from the home pose for every cut), else a
//! pose found by a bounded on-line search (the failure pose, the safe points at the home
//! orientation, poses between the stop pose and the centroid of the remaining anchors, the
//! segment to the home pose). Robots left with dof cables or fewer get the best feasible
//! braking and the fallback (alarm). Everything here is allocation-free.

use cdpr_model::MotionType;
use cdpr_model::rotation::{apply_twist, twist_between};
use nalgebra::Vector3;

use crate::exec::Bounds;
use crate::kin::{CableMask, Kernel, in_mask};
use crate::output::RigidOutcome;
use crate::params::{MAX_DOF, RobotParams};
use crate::plan::{box_scale, clamp_to_box, holds_with_margin, pack, unpack};

/// Rotation the braking of a spin aims to stop within, rad: the orientation profile's time
/// constant is this over the angular speed (within [`MIN_TURN_TIME_S`] and the translation's),
/// so a fast spin is braked towards a nearby orientation.
pub(crate) const STOP_TURN_RAD: f64 = 0.3;

/// Shortest time constant of the orientation's braking profile, s (a few drive lags).
pub(crate) const MIN_TURN_TIME_S: f64 = 0.03;

/// Time constant of the orientation's braking profile for the angular velocity `omega_rad_s`
/// and the translation's time constant `t_s`, s.
pub(crate) fn turn_time_s(omega_rad_s: f64, t_s: f64) -> f64 {
    if omega_rad_s * t_s <= STOP_TURN_RAD {
        t_s
    } else {
        (STOP_TURN_RAD / omega_rad_s).clamp(MIN_TURN_TIME_S.min(t_s), t_s)
    }
}

/// Smallest static hold margin (fraction of the tension range, see
/// `crate::plan::hold_margin_pose`) a hold pose is chosen with at a break: a pose on the
/// boundary of the static workspace holds with a tension at its bound and no authority left.
pub(crate) const MIN_HOLD_MARGIN: f64 = 0.03;

/// Candidates of the offline table verified on-line at a break (nearest first).
pub(crate) const MAX_VERIFIED_CANDIDATES: usize = 4;

/// Points on the segment from the stop position to the centroid of the remaining anchors
/// tried by the on-line search (each with the stop and the home orientation).
pub(crate) const SEARCH_STEPS: usize = 8;

/// Distance between two poses of `motion`: `|dp| + rho |dtheta|`, m (`rho` in m/rad, the
/// platform's radius: a rotation by one radian moves the attachments by about `rho`).
pub(crate) fn pose_distance(
    motion: MotionType,
    a: &[f64; MAX_DOF],
    b: &[f64; MAX_DOF],
    rho_m: f64,
) -> f64 {
    let dof = motion.dof();
    let mut d = [0.0; MAX_DOF];
    twist_between(motion, &a[..dof], &b[..dof], &mut d[..dof]);
    let (dp, dr) = unpack(motion, &d);
    dp.norm() + rho_m * dr.norm()
}

/// The braking stop pose from the failure pose `x_f` with twist `xi_f` after braking with time
/// constants `t_s` (translation) and `t_rot_s` (orientation): the pose reached by the twist
/// over them (where the critically damped braking profile comes to rest without overshoot),
/// the position clamped into the collision box (inset 5 % of its size).
pub(crate) fn stop_pose(
    robot: &RobotParams,
    x_f: &[f64; MAX_DOF],
    xi_f: &[f64; MAX_DOF],
    t_s: f64,
    t_rot_s: f64,
) -> [f64; MAX_DOF] {
    let motion = robot.motion;
    let dof = motion.dof();
    let (v, w) = unpack(motion, xi_f);
    let d = pack(motion, &(v * t_s), &(w * t_rot_s));
    let mut x = [0.0; MAX_DOF];
    apply_twist(motion, &x_f[..dof], &d[..dof], &mut x[..dof]);
    with_position(
        robot,
        &x,
        &clamp_to_box(robot, &unpack(motion, &x).0, 0.05 * box_scale(robot)),
    )
}

/// `x` with its position replaced by `p`.
fn with_position(robot: &RobotParams, x: &[f64; MAX_DOF], p: &Vector3<f64>) -> [f64; MAX_DOF] {
    let (_, r) = unpack(robot.motion, x);
    pack(robot.motion, p, &r)
}

/// The hold pose after the break: the stop pose when statically feasible with the cables in
/// `healthy` (hold margin >= [`MIN_HOLD_MARGIN`] within `bounds`, as for every pose below), else the nearest verified pose of
/// `candidates` (pose, capacity margin N; at most [`MAX_VERIFIED_CANDIDATES`] verified, nearest
/// to the stop pose first), else the on-line search (the failure pose, the safe points at the
/// home orientation, nearest first, then [`SEARCH_STEPS`] points from the stop position away
/// from the failed cable's anchor, up to half the box size, then [`SEARCH_STEPS`] points
/// towards the centroid of the remaining anchors at the stop height, each with the stop and
/// then the home orientation), then [`SEARCH_STEPS`] poses on the segment from the stop pose
/// to the `home` pose (position and rotation interpolated). Returns the pose and the outcome
/// ([`RigidOutcome::NoHoldPose`] with the stop pose when nothing is feasible). "Feasible" is
/// `crate::plan::holds_with_margin` with [`MIN_HOLD_MARGIN`]: some tension vector holds the
/// weight that far inside the bounds. Bounded work, allocation-free.
#[allow(clippy::too_many_arguments)]
pub(crate) fn hold_target(
    kernel: &mut Kernel,
    robot: &RobotParams,
    failed: usize,
    healthy: CableMask,
    bounds: &Bounds,
    x_f: &[f64; MAX_DOF],
    stop: &[f64; MAX_DOF],
    candidates: &[([f64; MAX_DOF], f64)],
    safe_points: &[Vector3<f64>],
    home: &[f64; MAX_DOF],
    rho_m: f64,
) -> ([f64; MAX_DOF], RigidOutcome) {
    let motion = robot.motion;
    if holds(kernel, robot, healthy, bounds, stop) {
        return (*stop, RigidOutcome::BrakeHoldAtStop);
    }
    // offline table: nearest first, each pass takes the nearest farther than the last one
    let mut last = -1.0_f64;
    for _ in 0..MAX_VERIFIED_CANDIDATES {
        let mut best: Option<(f64, [f64; MAX_DOF])> = None;
        for (x, margin) in candidates {
            if !(margin.is_finite() && *margin >= 0.0) {
                continue;
            }
            let d = pose_distance(motion, stop, x, rho_m);
            if d > last && best.is_none_or(|(bd, _)| d < bd) {
                best = Some((d, *x));
            }
        }
        let Some((d, x)) = best else { break };
        last = d;
        if holds(kernel, robot, healthy, bounds, &x) {
            return (x, RigidOutcome::BrakeHoldAtCandidate);
        }
    }
    // on-line search: the failure pose (position inside the box)
    let inset = 0.05 * box_scale(robot);
    let xf = with_position(
        robot,
        x_f,
        &clamp_to_box(robot, &unpack(motion, x_f).0, inset),
    );
    if holds(kernel, robot, healthy, bounds, &xf) {
        return (xf, RigidOutcome::BrakeHoldAtSearched);
    }
    let home_rot = Vector3::from(robot.home_rotation_rad);
    let mut best: Option<(f64, [f64; MAX_DOF])> = None;
    for sp in safe_points {
        let x = pack(motion, sp, &home_rot);
        if holds(kernel, robot, healthy, bounds, &x) {
            let d = pose_distance(motion, stop, &x, rho_m);
            if best.is_none_or(|(bd, _)| d < bd) {
                best = Some((d, x));
            }
        }
    }
    if let Some((_, x)) = best {
        return (x, RigidOutcome::BrakeHoldAtSearched);
    }
    let (p_stop, r_stop) = unpack(motion, stop);
    // away from the failed cable's anchor (the cut removed its pull): up to half the box size
    if let Some(cable) = robot.cables.get(failed) {
        let mut d = p_stop - Vector3::from(cable.anchor_in_world_m);
        if robot.planar {
            d.z = 0.0;
        }
        let len = d.norm();
        if len > 1e-9 {
            let reach = 0.5 * box_scale(robot);
            for step in 1..=SEARCH_STEPS {
                let s = reach * step as f64 / SEARCH_STEPS as f64;
                let q = clamp_to_box(robot, &(p_stop + d * (s / len)), inset);
                for r in [r_stop, home_rot] {
                    let x = pack(motion, &q, &r);
                    if holds(kernel, robot, healthy, bounds, &x) {
                        return (x, RigidOutcome::BrakeHoldAtSearched);
                    }
                }
            }
        }
    }
    let mut c = Vector3::zeros();
    let mut k = 0.0;
    for i in 0..robot.n_cables {
        if in_mask(healthy, i) {
            c += Vector3::from(robot.cables[i].anchor_in_world_m);
            k += 1.0;
        }
    }
    if k > 0.0 {
        c /= k;
        let vertical = if robot.planar { 1 } else { 2 };
        if robot.point_dim() > vertical && robot.gravity_in_world_m_s2[vertical] != 0.0 {
            c[vertical] = p_stop[vertical];
        }
        for step in 1..=SEARCH_STEPS {
            let s = step as f64 / SEARCH_STEPS as f64;
            let q = clamp_to_box(robot, &(p_stop + (c - p_stop) * s), inset);
            for r in [r_stop, home_rot] {
                let x = pack(motion, &q, &r);
                if holds(kernel, robot, healthy, bounds, &x) {
                    return (x, RigidOutcome::BrakeHoldAtSearched);
                }
            }
        }
    }
    // last resort: the segment from the stop pose to the home pose (position and rotation
    // interpolated), nearest first; the home pose itself ends it
    let dof = motion.dof();
    let mut d = [0.0; MAX_DOF];
    twist_between(motion, &stop[..dof], &home[..dof], &mut d[..dof]);
    for step in 1..=SEARCH_STEPS {
        let s = step as f64 / SEARCH_STEPS as f64;
        let mut ds = [0.0; MAX_DOF];
        for k in 0..dof {
            ds[k] = d[k] * s;
        }
        let mut x = [0.0; MAX_DOF];
        apply_twist(motion, &stop[..dof], &ds[..dof], &mut x[..dof]);
        if holds(kernel, robot, healthy, bounds, &x) {
            return (x, RigidOutcome::BrakeHoldAtSearched);
        }
    }
    (*stop, RigidOutcome::NoHoldPose)
}

/// `true` when the cables in `healthy` hold the platform at `x` with every tension at least
/// [`MIN_HOLD_MARGIN`] of its range inside `bounds` (`crate::plan::holds_with_margin`).
fn holds(
    kernel: &mut Kernel,
    robot: &RobotParams,
    healthy: CableMask,
    bounds: &Bounds,
    x: &[f64; MAX_DOF],
) -> bool {
    holds_with_margin(kernel, robot, healthy, bounds, x, MIN_HOLD_MARGIN)
}

/// `true` when a rigid-body robot with the cables in `healthy` left is still redundant
/// (at least dof + 1 cables).
pub(crate) fn redundant(robot: &RobotParams, healthy: CableMask) -> bool {
    healthy.count_ones() as usize > robot.dof()
}

/// Bisection steps of [`static_margin_n`] (resolution: the tension range over `2^steps`).
pub(crate) const MARGIN_BISECTION_STEPS: usize = 7;

/// Static tension margin of the pose `x` with the cables in `healthy`, N: the largest `t`
/// (bisection over `[-span, span / 2]`, `span` the smallest tension range of those cables)
/// such that some tension vector within `[lo + t, hi - t]` holds the weight exactly
/// (cdpr-model's distribution, exact whenever a solution exists). Negative when the pose is
/// outside the static workspace of those cables (how far the bounds must be widened), and a
/// continuous function of the pose (the value of a linear program), unlike the margin of one
/// particular distribution. `-span` for a singular pose. Allocation-free.
pub(crate) fn static_margin_n(
    kernel: &mut Kernel,
    robot: &RobotParams,
    healthy: CableMask,
    bounds: &Bounds,
    x: &[f64; MAX_DOF],
) -> f64 {
    let mut span = f64::INFINITY;
    for i in 0..robot.n_cables {
        if in_mask(healthy, i) {
            span = span.min(bounds.hi_n[i] - bounds.lo_n[i]);
        }
    }
    if !span.is_finite() || span <= 0.0 {
        return f64::NEG_INFINITY;
    }
    let (mut lo, mut hi) = (-span, 0.5 * span);
    if holds_with_margin(kernel, robot, healthy, bounds, x, hi / span) {
        return hi;
    }
    for _ in 0..MARGIN_BISECTION_STEPS {
        let mid = 0.5 * (lo + hi);
        let ok = if mid >= 0.0 {
            holds_with_margin(kernel, robot, healthy, bounds, x, mid / span)
        } else {
            let mut wide = *bounds;
            for i in 0..robot.n_cables {
                wide.lo_n[i] += mid;
                wide.hi_n[i] -= mid;
            }
            holds_with_margin(kernel, robot, healthy, &wide, x, 0.0)
        };
        if ok {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// Pattern-search iterations of [`search_hold_pose`].
pub(crate) const PATTERN_ITERATIONS: usize = 60;

/// Static tension margin a start-up hold candidate is searched for, fraction of the tension
/// range (the search stops there; poses above [`MIN_HOLD_MARGIN`] are kept).
pub(crate) const CANDIDATE_MARGIN: f64 = 0.08;

/// Start-up search (not real-time) for a hold pose of the cables in `healthy`: pattern
/// search from `start` on [`static_margin_n`] over the dof coordinates (steps of 0.1 m and
/// 0.1 rad, halved when no neighbour improves, down to 1/16 of that; positions inside the
/// collision box inset by 5 % of its size, rotations within 0.6 rad of the home orientation),
/// until the margin reaches [`CANDIDATE_MARGIN`] of the tension range. Returns the pose and
/// its margin (N) when the margin is at least [`MIN_HOLD_MARGIN`] of the range.
pub(crate) fn search_hold_pose(
    kernel: &mut Kernel,
    robot: &RobotParams,
    healthy: CableMask,
    bounds: &Bounds,
    start: &[f64; MAX_DOF],
) -> Option<([f64; MAX_DOF], f64)> {
    let motion = robot.motion;
    let dof = motion.dof();
    let pd = robot.point_dim().min(dof);
    let mut span = f64::INFINITY;
    for i in 0..robot.n_cables {
        if in_mask(healthy, i) {
            span = span.min(bounds.hi_n[i] - bounds.lo_n[i]);
        }
    }
    if !span.is_finite() {
        return None;
    }
    let inset = 0.05 * box_scale(robot);
    let home_rot = Vector3::from(robot.home_rotation_rad);
    let mut x = *start;
    let mut best = static_margin_n(kernel, robot, healthy, bounds, &x);
    let mut step = 0.1;
    for _ in 0..PATTERN_ITERATIONS {
        if best >= CANDIDATE_MARGIN * span || step < 0.1 / 16.0 {
            break;
        }
        let mut improved: Option<([f64; MAX_DOF], f64)> = None;
        for k in 0..dof {
            for sgn in [-1.0, 1.0] {
                let mut y = x;
                y[k] += sgn * step;
                let (p, r) = unpack(motion, &y);
                let q = clamp_to_box(robot, &p, inset);
                if (q - p).norm() > 1e-12 || (k >= pd && (r - home_rot).norm() > 0.6) {
                    continue;
                }
                let m = static_margin_n(kernel, robot, healthy, bounds, &y);
                if m > improved.map_or(best, |(_, b)| b) {
                    improved = Some((y, m));
                }
            }
        }
        match improved {
            Some((y, m)) => {
                x = y;
                best = m;
            }
            None => step *= 0.5,
        }
    }
    (best >= MIN_HOLD_MARGIN * span).then_some((x, best))
}

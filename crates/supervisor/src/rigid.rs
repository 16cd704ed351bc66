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
use crate::params::{MAX_CABLES, MAX_DOF, RobotParams};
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

/// Points per axis of the collision-box grid (home orientation) whose best static margin
/// starts the second pattern search of [`search_hold_pose`].
pub(crate) const START_GRID_STEPS: usize = 5;

/// Static tension margin a start-up hold candidate is searched for, fraction of the tension
/// range (the search stops there; poses above [`MIN_HOLD_MARGIN`] are kept).
pub(crate) const CANDIDATE_MARGIN: f64 = 0.08;

/// Start-up search (not real-time) for a hold pose of the cables in `healthy`: pattern
/// search on [`static_margin_n`] from `start`, and when that finds no pose, again from the
/// best point of a [`START_GRID_STEPS`]-per-axis grid of the collision box at the home
/// orientation (design 15013 of the random-design property test: from its home pose the
/// search for a cut of cable 2 ended in a local maximum below [`MIN_HOLD_MARGIN`], while a
/// 7-cable hold pose with a capacity margin of 8.5 N lies elsewhere in the box), over the dof
/// coordinates (steps of 0.1 m and 0.1 rad, halved when no neighbour improves, down to 1/16
/// of that; positions inside the collision box inset by 5 % of its size, rotations within
/// 0.6 rad of the home orientation), until the margin reaches [`CANDIDATE_MARGIN`] of the
/// tension range. Returns the pose and its margin (N) when the margin is at least
/// [`MIN_HOLD_MARGIN`] of the range.
pub(crate) fn search_hold_pose(
    kernel: &mut Kernel,
    robot: &RobotParams,
    healthy: CableMask,
    bounds: &Bounds,
    start: &[f64; MAX_DOF],
) -> Option<([f64; MAX_DOF], f64)> {
    let motion = robot.motion;
    let pd = robot.point_dim().min(motion.dof());
    let mut span = f64::INFINITY;
    for i in 0..robot.n_cables {
        if in_mask(healthy, i) {
            span = span.min(bounds.hi_n[i] - bounds.lo_n[i]);
        }
    }
    if !span.is_finite() {
        return None;
    }
    let found = pattern_search(kernel, robot, healthy, bounds, start, span);
    if found.is_some() {
        return found;
    }
    // the pattern search is local: again from the best point of a coarse grid of the
    // collision box (inset) at the home orientation
    let inset = 0.05 * box_scale(robot);
    let home_rot = Vector3::from(robot.home_rotation_rad);
    let g = START_GRID_STEPS.max(2);
    let (lo, hi) = (
        clamp_to_box(robot, &Vector3::from(robot.box_min_in_world_m), inset),
        clamp_to_box(robot, &Vector3::from(robot.box_max_in_world_m), inset),
    );
    let at = |k: usize, i: usize| lo[k] + (hi[k] - lo[k]) * i as f64 / (g - 1) as f64;
    let gz = if pd > 2 { g } else { 1 };
    let mut best: Option<([f64; MAX_DOF], f64)> = None;
    for ix in 0..g {
        for iy in 0..g {
            for iz in 0..gz {
                let q = Vector3::new(at(0, ix), at(1, iy), if pd > 2 { at(2, iz) } else { 0.0 });
                let y = pack(motion, &q, &home_rot);
                let m = static_margin_n(kernel, robot, healthy, bounds, &y);
                if best.is_none_or(|(_, b)| m > b) {
                    best = Some((y, m));
                }
            }
        }
    }
    let (x, _) = best?;
    pattern_search(kernel, robot, healthy, bounds, &x, span)
}

/// The pattern search of [`search_hold_pose`] from `start` (`span`: the smallest tension
/// range of the cables in `healthy`, N).
fn pattern_search(
    kernel: &mut Kernel,
    robot: &RobotParams,
    healthy: CableMask,
    bounds: &Bounds,
    start: &[f64; MAX_DOF],
    span: f64,
) -> Option<([f64; MAX_DOF], f64)> {
    let motion = robot.motion;
    let dof = motion.dof();
    let pd = robot.point_dim().min(dof);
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

/// Time constant of the low-pass filter on the winch-model cable tensions of
/// [`StretchEstimate`], s (the drum-acceleration noise of one sample is about 0.35 N on the
/// random 6-DOF designs; the cable-drum transient after a cut lasts 20-50 ms).
pub(crate) const STRETCH_FILTER_TIME_S: f64 = 0.003;

/// Time constant of the second low-pass stage, on the rate of the filtered tensions of
/// [`StretchEstimate`], s (the rate was the filter state's one-period difference quotient).
/// On a plant whose samples come one period late (the campaign's one-sample sensor delay:
/// angles and rates of the cycle before, the motor torque of the last step) or whose winch
/// inertia is larger than the file's (x[1, 6]), the one-sample winch-model tension
/// `(T - I beta_dd) / r` follows each step of the commanded motor torque by up to `dT / r`
/// (hundreds of N for a step between the tension bounds), and its one-period rate through
/// the stretch-rate correction `L tau_dot / EA` put metres per second into the length rates
/// the twist is fitted to: the brake-and-hold command fed back into its own twist estimate
/// within one cycle, chattered between the tension bounds every cycle and diverged
/// (`tests/rigid_mismatch_recovery.rs`, oracle cuts of `ipanema_2` with the sensor delay only:
/// 12 of 12 in `SafeStop` with tensions of kN, none with this stage; 10 ms on the tensions
/// as well removed it too but put the nominal lockstep grid's pose estimate 14 mm / 77 mrad
/// off after a cut, against 6 mm / 32 mrad with this stage alone).
pub(crate) const STRETCH_RATE_FILTER_TIME_S: f64 = 0.01;

/// Dead band of the tension rate in the stretch-rate correction of [`StretchEstimate`], N/s:
/// rates below it are taken as zero and larger ones are reduced by it (soft threshold). The
/// rate of a tension estimated from one sample's drum acceleration is noisy (about 0.35 N
/// per sample from 0.002 rad/s of rate noise on a 0.005 kg m^2 drum of 4 cm radius, a few
/// hundred N/s after the filter: 10 mm/s of length rate on 3 m at EA = 40 kN, above the rest
/// threshold once mapped to the platform's angular rate); the cable-drum transient after a
/// cut changes the tensions at several thousand N/s.
pub(crate) const STRETCH_RATE_DEADBAND_N_S: f64 = 800.0;

/// Rigid bodies: the elastic stretch of each cable, for the pose estimate. The encoders give
/// the unwound (unstretched) length `L_u = L_0 - r beta`; the geometric length the pose fixes
/// is `L = L_u (1 + tau / EA)` (the plant's cable law at rest), about 1 cm more at 150 N on
/// 3 m of Dyneema at EA = 40 kN. Uncorrected, that error is absorbed by the least-squares fit
/// of the 8 cables, but after a cut the fit over the 7 left is badly conditioned in rotation
/// and the tensions change by ~100 N within a few drum periods: the estimate jumped by
/// 0.16 rad and its angular rate was off by 3 rad/s on design 15004 of the random-design
/// property test, and the brake flew on it. Allocation-free.
#[derive(Debug, Clone, Copy)]
pub(crate) struct StretchEstimate {
    /// Filtered drum-side cable force per cable, N (`Winch::mean_tension_n` over each sample
    /// interval: the motor torque is known, the drum acceleration from the rate change).
    pub(crate) tension_n: [f64; MAX_CABLES],
    /// Its rate of change, N/s (the filtered state's difference quotient, low-passed again with
    /// [`STRETCH_RATE_FILTER_TIME_S`]).
    pub(crate) tension_rate_n_s: [f64; MAX_CABLES],
    /// `false` until the first interval is seen.
    pub(crate) valid: bool,
}

impl Default for StretchEstimate {
    fn default() -> Self {
        Self {
            tension_n: [0.0; MAX_CABLES],
            tension_rate_n_s: [0.0; MAX_CABLES],
            valid: false,
        }
    }
}

impl StretchEstimate {
    /// Updates the tensions from the interval between the samples `prev` and `s` (angles
    /// rad, rates rad/s, the motor torque `s.torque_nm` held over it), `dt_s` long, with the
    /// cables' `winches` (first `n`). An interval that is not finite or not positive
    /// resets the filter to the next one.
    pub(crate) fn update(
        &mut self,
        winches: &[cdpr_model::winch::Winch; MAX_CABLES],
        prev: &crate::frame::Sample,
        s: &crate::frame::Sample,
        dt_s: f64,
        n: usize,
    ) {
        if !(dt_s > 0.0 && dt_s < 0.05) {
            self.valid = false;
            return;
        }
        let alpha = (dt_s / STRETCH_FILTER_TIME_S.max(dt_s)).min(1.0);
        let alpha_rate = (dt_s / STRETCH_RATE_FILTER_TIME_S.max(dt_s)).min(1.0);
        for i in 0..n.min(MAX_CABLES) {
            let w = &winches[i];
            let f = w
                .mean_tension_n(
                    s.torque_nm[i] * dt_s,
                    s.rate_rad_s[i] - prev.rate_rad_s[i],
                    s.angle_rad[i] - prev.angle_rad[i],
                    dt_s,
                )
                .max(0.0);
            if !f.is_finite() {
                continue;
            }
            if self.valid {
                let next = self.tension_n[i] + alpha * (f - self.tension_n[i]);
                let raw = (next - self.tension_n[i]) / dt_s;
                self.tension_rate_n_s[i] += alpha_rate * (raw - self.tension_rate_n_s[i]);
                self.tension_n[i] = next;
            } else {
                self.tension_n[i] = f;
                self.tension_rate_n_s[i] = 0.0;
            }
        }
        self.valid = true;
    }

    /// Geometric lengths and length rates from the unwound ones (first `n` cables):
    /// `L = L_u (1 + tau / EA)`, `L_dot = L_u_dot (1 + tau / EA) + L_u tau_dot / EA`
    /// (`axial_stiffness_n` = EA, N; an infinite EA leaves the cable unchanged).
    pub(crate) fn correct(
        &self,
        axial_stiffness_n: &[f64; MAX_CABLES],
        lengths_m: &mut [f64; MAX_CABLES],
        rates_m_s: &mut [f64; MAX_CABLES],
        n: usize,
    ) {
        if !self.valid {
            return;
        }
        for i in 0..n.min(MAX_CABLES) {
            let ea = axial_stiffness_n[i];
            if !(ea.is_finite() && ea > 0.0) {
                continue;
            }
            let strain = self.tension_n[i] / ea;
            let lu = lengths_m[i];
            lengths_m[i] = lu * (1.0 + strain);
            let r = self.tension_rate_n_s[i];
            let r = r.signum() * (r.abs() - STRETCH_RATE_DEADBAND_N_S).max(0.0);
            rates_m_s[i] = rates_m_s[i] * (1.0 + strain) + lu * r / ea;
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use cdpr_model::kinematics::Kinematics;
    use cdpr_model::sim::{SimParams, Simulator};
    use cdpr_model::tension::static_equilibrium;
    use cdpr_model::winch::Winch;

    /// The plant (`cdpr_model::sim`, RK4 on elastic cables and winch drums) holds
    /// `ipanema_2` near its home pose under motor torques modulated by +-10 % at 2-4 Hz; the
    /// lengths from the drum angles (unwound, the drive's encoder convention) corrected by
    /// [`StretchEstimate`] from the samples alone (angles, rates, torques) match the plant's
    /// geometric cable lengths (taut cables), which the uncorrected ones miss by millimetres.
    #[test]
    fn stretch_corrected_lengths_match_the_plants_geometric_lengths() {
        let robot = cdpr_model::Robot::from_toml_path(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../configs/robots/ipanema_2.toml"
        ))
        .unwrap();
        let m = robot.n_cables();
        let home = robot.home_pose().to_vec();
        let mut ik = Kinematics::new(&robot);
        let eq = static_equilibrium(&robot, &mut ik, &home).unwrap();
        let mut sim = Simulator::new(
            &robot,
            &home,
            &[0.0; 6],
            &eq.tension_n[..m],
            SimParams::default(),
        )
        .unwrap();
        let mut winches = [Winch::new(1.0, 1.0, 0.0); MAX_CABLES];
        let mut ea = [f64::INFINITY; MAX_CABLES];
        // unwound length at zero angle: the geometric one over the initial strain
        let mut rest = [0.0; MAX_CABLES];
        for (i, c) in robot.cables().iter().enumerate() {
            winches[i] = Winch::from_cable(c);
            ea[i] = c.axial_stiffness_n;
            rest[i] = sim.initial_lengths_m()[i] / (1.0 + eq.tension_n[i] / ea[i]);
        }
        let sample = |sim: &Simulator| {
            let mut s = crate::frame::Sample::ZERO;
            s.n_cables = m;
            s.angle_rad[..m].copy_from_slice(sim.winch_angles_rad());
            s.rate_rad_s[..m].copy_from_slice(sim.winch_rates_rad_s());
            s.torque_nm[..m].copy_from_slice(sim.torques_nm());
            s
        };
        let mut st = StretchEstimate::default();
        let mut prev = sample(&sim);
        let (mut raw_worst, mut worst) = (0.0_f64, 0.0_f64);
        let mut compared = 0;
        for k in 0..500 {
            let t = f64::from(k) * 1e-3;
            let mut torque = [0.0; MAX_CABLES];
            for i in 0..m {
                let f = 1.0 + 0.1 * (std::f64::consts::TAU * (2.0 + 0.25 * i as f64) * t).sin();
                torque[i] = winches[i].holding_torque_nm(eq.tension_n[i]) * f;
            }
            sim.set_torques(&torque[..m]).unwrap();
            sim.run_steps(10);
            // the sample after the interval carries the torque held over it
            let s = sample(&sim);
            st.update(&winches, &prev, &s, 1e-3, m);
            let mut len = [0.0; MAX_CABLES];
            let mut rate = [0.0; MAX_CABLES];
            for i in 0..m {
                len[i] = rest[i] - winches[i].drum_radius_m * s.angle_rad[i];
            }
            let raw = len;
            st.correct(&ea, &mut len, &mut rate, m);
            if k >= 10 {
                for i in (0..m).filter(|&i| sim.tensions_n()[i] > 1.0) {
                    compared += 1;
                    let geo = sim.cable_lengths_m()[i];
                    raw_worst = raw_worst.max((raw[i] - geo).abs());
                    worst = worst.max((len[i] - geo).abs());
                }
            }
            prev = s;
        }
        println!("compared {compared}, uncorrected {raw_worst:.2e} m, corrected {worst:.2e} m");
        assert!(compared > 400 * m, "{compared} taut samples");
        assert!(raw_worst > 2e-3, "uncorrected error {raw_worst:.2e} m");
        assert!(
            worst < 0.05 * raw_worst && worst < 1e-4,
            "corrected error {worst:.2e} m (uncorrected {raw_worst:.2e} m)"
        );
    }
}

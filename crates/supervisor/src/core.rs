//! The pure supervisor core: `Supervisor::step(input, now_ns, out)`.
//!
//! No I/O, no wall clock (time is injected as `now_ns`), no locks, no allocation after
//! construction, no panics; every cycle writes a finite command on every branch.

use cdpr_model::kinematics::{lengths_from_pulley_angles, twist_from_length_rates};
use cdpr_model::rotation::{apply_twist, twist_between};
use cdpr_model::sim::static_drum_force_n;
use cdpr_model::{MotionType, Robot};
use nalgebra::Vector3;

use crate::detect::{DetectInput, Detector};
use crate::error::SupervisorError;
use crate::exec::{Bounds, distribute, distribute_scaled};
use crate::frame::{CycleInput, OperatorRequest, Sample};
use crate::kin::{COLD_ITERATIONS, CableMask, Kernel, WARM_ITERATIONS, full_mask, in_mask};
use crate::output::{
    Command, CommandMode, Counters, CycleOutput, EllipseOutcome, Events, LinearOutcome, Mode,
    PlanKind, RigidOutcome, Selection,
};
use crate::params::{MAX_CABLES, MAX_DOF, RobotParams, SupervisorConfig};
use crate::plan::{Plan, Reference, fallback_target, hold_margin, hold_margin_pose, unpack};
use crate::readiness;
use crate::recovery::RecoveryPlanners;
use crate::rigid;
use crate::validate::{Rejection, SeqTracker, SeqVerdict, check_content};

/// Most nominal periods one core step may age the stale-sample watchdog by: covers a daemon
/// step up to 32 ms late (its loop descheduled by the host), not a host pause of the guard
/// itself.
pub const MAX_AGING_PERIODS: u64 = 32;

/// Rigid bodies: the position loop's proportional gain is `kp_per_s2` times this.
pub const TRANS_KP_SCALE: f64 = 4.0;
/// Rigid bodies: the position loop's derivative gain is `kd_per_s` times this.
pub const TRANS_KD_SCALE: f64 = 2.0;
/// Rigid bodies: the orientation loop's proportional gain is `kp_per_s2` times this.
pub const ROT_KP_SCALE: f64 = 16.0;
/// Rigid bodies: the orientation loop's derivative gain is `kd_per_s` times this.
pub const ROT_KD_SCALE: f64 = 4.0;

/// Rigid bodies: weight of the moment errors (over the platform radius squared) against the
/// force errors in the least-squares wrench of a pose where not even the weight can be held
/// (`crate::exec::closest_wrench`): the platform's rotational inertia is small against its
/// mass times its radius squared, so an unbalanced moment spins it up far faster than an
/// unbalanced force of the same size over the radius moves it (lockstep grid on `ipanema_2`:
/// with equal weights the platform tumbles after a cut outside the 7-cable static workspace;
/// with 10 two of 32 cases still drift at 0.04 m/s in `Hold`; 30 and 100 hold all at rest).
pub const MOMENT_PRIORITY: f64 = 30.0;

/// Rigid bodies, while a plan runs: time constant of the complementary filter giving the
/// platform twist the winch velocity damping follows, s. Each cycle the filtered twist takes
/// `dt / T` of the way to the estimate and then advances by the commanded (achievable)
/// acceleration over the period; the drum-rate reference is its image through the Jacobian.
/// Physically: the damping term `k_w (beta_dot_ref - beta_dot)` acts on the drum, between the
/// motor and the elastic cable. Referenced to the plan's twist (as the drive's nominal
/// controller does) it is a stiff velocity servo towards the plan that is not part of the
/// distributed wrench: when the plan is not achievable (a cut outside the static workspace,
/// clamped wrenches) the platform leaves the plan, the drums keep following it, and cables go
/// slack or far above their commanded tension (lockstep grid on `ipanema_2`: tumbling, intact
/// cables slack for hundreds of cycles and declared broken). Referenced to the estimate itself
/// it damps nothing (the twist estimate comes from the same drum rates, so the drum-cable mode
/// is in it). The filtered twist is smooth over the drum-cable mode (about 11 Hz on
/// `ipanema_2`) and follows the platform's achievable motion, so the term damps that mode
/// while the platform's motion is set by the distributed (bounded) wrench alone. The grid is
/// insensitive to `T` between 10 and 100 ms. Used on the brake-and-hold branch
/// (`PlanKind::RigidBrake`); the fallback of a robot left with dof cables or fewer keeps the
/// plan's twist (no hold exists there: the drums servoed to the braking profile brake harder
/// than the distributed wrench of a non-redundant cable set alone, `planar_rigid_4` stays in
/// its box only so).
pub const TWIST_FILTER_TIME_S: f64 = 0.03;

/// Maximum number of safe points kept by the core.
pub(crate) const MAX_SAFE_POINTS: usize = 16;

/// Longest wait of the rest detection for the linear landing flow after the break, s: the
/// landing law lasts at most `recovery_linear::motion_law::LANDING_MAX_DURATION_S` (60 s)
/// after braking; past this the usual rest criterion applies even if the landing has not
/// reported its end.
pub const LINEAR_LANDING_WAIT_MAX_S: f64 = 75.0;

/// Summary of one step for the caller.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StepStatus {
    /// Mode after the step.
    pub mode: Mode,
    /// `true` when a sample was accepted this cycle.
    pub accepted: bool,
    /// Rejection reason of this cycle's sample, if any.
    pub rejection: Option<Rejection>,
}

/// The supervisor state machine.
#[derive(Debug, Clone)]
pub struct Supervisor {
    robot: RobotParams,
    kernel: Kernel,
    motion: MotionType,
    cfg: SupervisorConfig,
    bounds: Bounds,
    degraded: Bounds,
    safe_points: [Vector3<f64>; MAX_SAFE_POINTS],
    n_safe: usize,
    planners: RecoveryPlanners,
    mode: Mode,
    hold_latched: bool,
    seq: SeqTracker,
    detector: Detector,
    counters: Counters,
    cycles_since_valid: u32,
    /// Core steps since the last valid sample.
    steps_since_valid: u32,
    /// Time since the last valid sample, ns (each step's share clamped at
    /// `MAX_AGING_PERIODS` periods).
    ns_since_valid: u64,
    consecutive_invalid: u32,
    last_sample: Sample,
    has_estimate: bool,
    /// Pose estimate (first dof entries, see `MotionType`).
    pose: [f64; MAX_DOF],
    /// Twist estimate (first dof entries).
    twist: [f64; MAX_DOF],
    /// Position of the platform (the point part of `pose`), m, for the point-mass planners.
    p: Vector3<f64>,
    /// Velocity of the platform (the point part of `twist`), m/s.
    v: Vector3<f64>,
    broken: CableMask,
    detected: Option<usize>,
    plan: Plan,
    plan_start_ns: u64,
    rest_count: u32,
    linear_phase: Option<recovery_linear::Phase>,
    linear_capacity_n: [f64; MAX_CABLES],
    /// Rigid bodies: per cable, the static hold margin with the other cables at the current
    /// pose (or the braking stop pose), refreshed for one cable per cycle (NaN: not yet).
    rigid_ready_margin: [f64; MAX_CABLES],
    /// Rigid bodies: length per radian weighing rotations against translations in pose
    /// distances and braking limits (the platform's radius), m/rad.
    rho_m: f64,
    /// Rigid bodies: per cable, whether the on-line hold-pose search from the home pose at
    /// rest found a statically feasible pose for a cut of that cable (start-up; readiness
    /// counts the cable as recoverable by the rigid branch then).
    searched_hold: [bool; MAX_CABLES],
    /// Rigid bodies: cable axial stiffness EA, N (the drum-side force of the elastic cable).
    axial_stiffness_n: [f64; MAX_CABLES],
    /// Rigid bodies: winch velocity gain damping the cable-drum mode, N m s/rad
    /// (`1.4 sqrt(k_drum I)`, `k_drum = EA / L_home r^2`; 0 for point masses).
    drum_damping_nm_s: [f64; MAX_CABLES],
    /// Per cable: growth of the reel-in deficit an intact cable can show while it votes, m
    /// (rigid bodies: twice its elastic stretch at the upper tension bound; 0 for point
    /// masses), see `crate::detect::DetectInput`.
    reel_in_allowance_m: [f64; MAX_CABLES],
    /// The robot's home pose (first dof entries): the hold pose of last resort of the rigid
    /// branch's search.
    home: [f64; MAX_DOF],
    /// Rigid bodies: cable tensions for the elastic-stretch correction of the lengths the
    /// pose estimate is fitted to (`crate::rigid::StretchEstimate`).
    stretch: rigid::StretchEstimate,
    /// Rigid bodies: the stretch-corrected lengths (m) and length rates (m/s) of the last
    /// accepted sample, refitted without the failed cable on the break cycle.
    fit_lengths_m: [f64; MAX_CABLES],
    /// See `fit_lengths_m`.
    fit_rates_m_s: [f64; MAX_CABLES],
    last_now_ns: u64,
    last_command: Command,
    /// Rigid bodies, while a plan runs: the platform twist the drum-rate reference of the
    /// winch damping follows (first dof entries), see [`TWIST_FILTER_TIME_S`].
    model_twist: [f64; MAX_DOF],
    /// `false` until `model_twist` is seeded from the estimate (each time a plan starts).
    model_valid: bool,
    /// A pending external fault declaration `(cable, at_seq)`, see
    /// [`Supervisor::declare_external_fault`].
    external_fault: Option<(usize, u64)>,
    /// Counterweight cables (`cdpr_model::CableKind::Counterweight`): no encoder, so they are
    /// left out of the pose fit and the detector; their release is announced by the drive
    /// ([`Supervisor::declare_external_fault`]) and takes the break branch of that cable.
    unmeasured: CableMask,
    /// Actuator faults that are not cuts (`crate::actuator`).
    actuator: crate::actuator::ActuatorMonitor,
    /// Counterweight release vs winch cut on a detector vote (`crate::counterweight`).
    release_observer: crate::counterweight::ReleaseObserver,
}

impl Supervisor {
    /// Builds the core for the validated `model`: its limits copied into [`RobotParams`]
    /// and the cdpr-model kernel workspaces (kinematics, FK, leave-one-out, tension
    /// distribution, winches); all memory is allocated here.
    ///
    /// Point masses and rigid bodies (planar 3-DOF, spatial 6-DOF) are supported; the point-mass
    /// planners (ellipse, linear) report not-applicable for rigid bodies, which use the rigid
    /// branch (`crate::rigid`).
    ///
    /// # Errors
    /// [`SupervisorError::InvalidParameter`] when the robot parameters are unusable,
    /// [`SupervisorError::Model`] when a kernel workspace cannot be built.
    pub fn new(
        model: &Robot,
        cfg: SupervisorConfig,
        safe_points: &[[f64; 3]],
        planners: RecoveryPlanners,
    ) -> Result<Self, SupervisorError> {
        let (robot, _) = crate::model::params_from_robot(model)?;
        robot.validate()?;
        let kernel = Kernel::new(model)?;
        let rho_m = model
            .cables()
            .iter()
            .map(|c| c.attachment_in_platform.norm())
            .fold(0.05_f64, f64::max);
        let mut axial_stiffness_n = [f64::INFINITY; MAX_CABLES];
        let mut drum_damping_nm_s = [0.0; MAX_CABLES];
        let mut reel_in_allowance_m = [0.0; MAX_CABLES];
        if model.motion().is_rigid() {
            for (i, c) in model.cables().iter().take(MAX_CABLES).enumerate() {
                axial_stiffness_n[i] = c.axial_stiffness_n;
                let l = kernel.length_at_zero_angle_m[i].max(1e-3);
                let k_drum = c.axial_stiffness_n / l * c.drum_radius_m * c.drum_radius_m;
                drum_damping_nm_s[i] = 1.4 * (k_drum * c.winch_inertia_kg_m2).sqrt();
                reel_in_allowance_m[i] = 2.0 * c.tension_max_n * l / c.axial_stiffness_n;
            }
        }
        let mut sp = [Vector3::zeros(); MAX_SAFE_POINTS];
        let n_safe = safe_points.len().min(MAX_SAFE_POINTS);
        for (dst, src) in sp.iter_mut().zip(safe_points) {
            *dst = Vector3::from(*src);
        }
        let degraded = Bounds::from_robot(&robot, cfg.degraded_margin);
        let actuator =
            crate::actuator::ActuatorMonitor::new(&robot, model.motion(), &kernel.winches);
        let mut sup = Self {
            bounds: Bounds::from_robot(&robot, 0.0),
            degraded,
            robot,
            kernel,
            motion: model.motion(),
            cfg,
            safe_points: sp,
            n_safe,
            planners,
            mode: Mode::Disarmed,
            hold_latched: false,
            seq: SeqTracker::default(),
            detector: Detector::default(),
            counters: Counters::default(),
            cycles_since_valid: u32::MAX / 2,
            steps_since_valid: u32::MAX / 2,
            ns_since_valid: 0,
            consecutive_invalid: 0,
            last_sample: Sample::ZERO,
            has_estimate: false,
            pose: [0.0; MAX_DOF],
            twist: [0.0; MAX_DOF],
            p: Vector3::zeros(),
            v: Vector3::zeros(),
            broken: 0,
            detected: None,
            plan: Plan::hold(Vector3::zeros(), PlanKind::None),
            plan_start_ns: 0,
            rest_count: 0,
            linear_phase: None,
            linear_capacity_n: [f64::NAN; MAX_CABLES],
            rigid_ready_margin: [f64::NAN; MAX_CABLES],
            rho_m,
            searched_hold: [false; MAX_CABLES],
            axial_stiffness_n,
            drum_damping_nm_s,
            reel_in_allowance_m,
            home: [0.0; MAX_DOF],
            stretch: rigid::StretchEstimate::default(),
            fit_lengths_m: [0.0; MAX_CABLES],
            fit_rates_m_s: [0.0; MAX_CABLES],
            last_now_ns: 0,
            last_command: Command::ZERO,
            model_twist: [0.0; MAX_DOF],
            model_valid: false,
            external_fault: None,
            unmeasured: model.counterweight_mask(),
            actuator,
            release_observer: crate::counterweight::ReleaseObserver::default(),
        };
        sup.search_hold_poses();
        Ok(sup)
    }

    /// Rigid bodies, start-up: per cable, the hold-pose search of the break cycle
    /// (`crate::rigid::hold_target`) from the home pose at rest, for readiness.
    fn search_hold_poses(&mut self) {
        if !self.motion.is_rigid() {
            return;
        }
        let n = self.robot.n_cables;
        let (p, _) = unpack(self.motion, &self.initial_guess());
        let home = crate::plan::pack(
            self.motion,
            &home_position(&self.robot, self.kernel.robot(), &p),
            &Vector3::from(self.robot.home_rotation_rad),
        );
        self.home = home;
        // cables without offline hold candidates: a start-up search from the home pose
        // (the 7-cable static workspace of a 6-DOF robot is a thin region of the pose space,
        // usually away from the home orientation: the on-line search of the break cycle, at
        // the stop and home orientations, does not reach it)
        for j in 0..n {
            let healthy = full_mask(n) & !(1u16 << j);
            if !rigid::redundant(&self.robot, healthy)
                || self
                    .planners
                    .hold_candidates(j)
                    .iter()
                    .any(|(_, m)| *m >= 0.0)
            {
                continue;
            }
            if let Some(c) = rigid::search_hold_pose(
                &mut self.kernel,
                &self.robot,
                healthy,
                &self.degraded,
                &home,
            ) {
                self.planners.set_hold_candidates(j, vec![c]);
            }
        }
        for j in 0..n {
            let healthy = full_mask(n) & !(1u16 << j);
            if !rigid::redundant(&self.robot, healthy) {
                continue;
            }
            let (_, outcome) = rigid::hold_target(
                &mut self.kernel,
                &self.robot,
                j,
                healthy,
                &self.degraded,
                &home,
                &home,
                self.planners.hold_candidates(j),
                &self.safe_points[..self.n_safe],
                &home,
                self.rho_m,
            );
            self.searched_hold[j] = outcome != RigidOutcome::NoHoldPose;
        }
    }

    /// Current mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Robot parameters in use.
    pub fn robot(&self) -> &RobotParams {
        &self.robot
    }

    /// The validated robot the kernel was built for.
    pub fn model(&self) -> &Robot {
        self.kernel.robot()
    }

    /// Counters so far.
    pub fn counters(&self) -> Counters {
        self.counters
    }

    /// Adds deadline misses observed by the adapter (wall time is not visible to the core).
    pub fn note_deadline_misses(&mut self, n: u64) {
        self.counters.deadline_misses = self.counters.deadline_misses.saturating_add(n);
    }

    /// Adds command / status publish failures observed by the adapter.
    pub fn note_publish_failures(&mut self, n: u64) {
        self.counters.publish_failures = self.counters.publish_failures.saturating_add(n);
    }

    /// Declares from outside that `cable` is broken from sample `at_seq` on (an oracle told
    /// the fault at its onset, or an external fault monitor). On the first step whose accepted
    /// sample has `seq >= at_seq` (and a state estimate), the core takes the break branch for
    /// `cable` exactly as if its detector had declared it on that cycle: `Monitor` selects and
    /// starts the recovery (`events.break_detected`, `events.selection`), `Recovery` / `Hold`
    /// treat it as a second break (safe stop), other modes consume it without effect; a cable
    /// already known broken is ignored. The
    /// detector still runs on that cycle (its residuals are published; its own vote is
    /// superseded by the declaration). A later call replaces a pending declaration. No
    /// allocation: one `Option` field.
    ///
    /// # Errors
    /// [`SupervisorError::InvalidParameter`] (field `external_fault.cable`) when `cable` is not
    /// a cable of the robot; no declaration is stored then.
    pub fn declare_external_fault(
        &mut self,
        cable: usize,
        at_seq: u64,
    ) -> Result<(), SupervisorError> {
        if cable >= self.robot.n_cables {
            return Err(SupervisorError::InvalidParameter {
                field: "external_fault.cable",
                cable: Some(cable),
                value: cable as f64,
            });
        }
        self.external_fault = Some((cable, at_seq));
        Ok(())
    }

    /// The external fault declaration still pending (not yet taken on a cycle), if any.
    pub fn pending_external_fault(&self) -> Option<(usize, u64)> {
        self.external_fault
    }

    /// The executing plan (kind `None` in nominal flight).
    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    fn set_mode(&mut self, m: Mode, ev: &mut Events) {
        if m != self.mode {
            if !ev.mode_changed {
                ev.previous_mode = self.mode;
            }
            ev.mode_changed = true;
            self.mode = m;
        }
    }

    fn handle_request(&mut self, r: OperatorRequest, ev: &mut Events) {
        match (r, self.mode) {
            (OperatorRequest::Arm, Mode::Disarmed)
                if !self.hold_latched && self.has_estimate && self.cycles_since_valid == 0 =>
            {
                self.detector.reset_history();
                self.actuator.reset();
                self.set_mode(Mode::Monitor, ev);
            }
            (OperatorRequest::Disarm, Mode::Monitor) => self.set_mode(Mode::Disarmed, ev),
            (OperatorRequest::Rearm, Mode::Hold(_) | Mode::SafeStop) => {
                // Latched: Disarmed keeps commanding Hold at the current point (no motion).
                self.hold_latched = true;
                self.plan = self.hold_here(self.plan.kind);
                self.set_mode(Mode::Disarmed, ev);
            }
            (OperatorRequest::Arm, Mode::Disarmed)
                if self.hold_latched
                    && self.broken == 0
                    && self.has_estimate
                    && self.cycles_since_valid == 0 =>
            {
                // an explicit arm after a latched hold clears the latch only when no cable is broken
                self.hold_latched = false;
                self.detector.reset_history();
                self.actuator.reset();
                self.set_mode(Mode::Monitor, ev);
            }
            _ => {}
        }
    }

    fn enter_safe_stop(&mut self, ev: &mut Events) {
        if !matches!(self.mode, Mode::Disarmed) || self.hold_latched {
            if self.mode != Mode::SafeStop {
                self.plan = self.hold_here(self.plan.kind);
            }
            self.set_mode(Mode::SafeStop, ev);
        }
    }

    /// Validation stage: returns the accepted sample, if any.
    fn validate(&mut self, input: &CycleInput, now_ns: u64, ev: &mut Events) -> Option<Sample> {
        let (s, chk) = input.sample?;
        let n = self.robot.n_cables;
        if let Err(r) = check_content(&s, chk, n, self.robot.config_hash, &self.cfg) {
            self.counters.invalid_samples = self.counters.invalid_samples.saturating_add(1);
            self.consecutive_invalid = self.consecutive_invalid.saturating_add(1);
            ev.rejection = Some(r);
            return None;
        }
        match self.seq.classify(s.session_id, s.seq) {
            SeqVerdict::DuplicateOrOld => {
                self.counters.duplicates = self.counters.duplicates.saturating_add(1);
                ev.rejection = Some(Rejection::DuplicateOrOld);
                return None;
            }
            SeqVerdict::NewSession => {
                self.counters.session_changes = self.counters.session_changes.saturating_add(1);
                self.detector.reset_history();
                self.has_estimate = false;
                match self.mode {
                    Mode::Monitor => self.set_mode(Mode::Disarmed, ev),
                    Mode::Recovery(_) | Mode::Hold(_) => self.enter_safe_stop(ev),
                    _ => {}
                }
            }
            SeqVerdict::InOrder { gap } => {
                if s.t_mono_ns < self.seq.last_t_ns() {
                    self.counters.invalid_samples = self.counters.invalid_samples.saturating_add(1);
                    self.consecutive_invalid = self.consecutive_invalid.saturating_add(1);
                    ev.rejection = Some(Rejection::TimeBackwards);
                    return None;
                }
                self.counters.gaps = self.counters.gaps.saturating_add(gap);
            }
            SeqVerdict::First => {}
        }
        if self.seq.session() == Some(s.session_id) && self.has_estimate {
            // consistent with either the timestamps or the sequence numbers at the nominal
            // period (a drive delayed by its host stamps late but integrates one period)
            let dt = s.t_mono_ns.saturating_sub(self.last_sample.t_mono_ns) as f64 * 1e-9;
            let dt_seq =
                s.seq.saturating_sub(self.last_sample.seq) as f64 * self.cfg.cycle_ns as f64 * 1e-9;
            let c1 = crate::validate::check_continuity(&self.last_sample, &s, n, dt);
            let c2 = crate::validate::check_continuity(&self.last_sample, &s, n, dt_seq);
            if let (Err(r), Err(_)) = (c1, c2) {
                self.counters.invalid_samples = self.counters.invalid_samples.saturating_add(1);
                self.consecutive_invalid = self.consecutive_invalid.saturating_add(1);
                ev.rejection = Some(r);
                return None;
            }
        }
        if now_ns.saturating_sub(s.t_mono_ns) > self.cfg.max_sample_age_ns {
            // late, not corrupt: neither an invalid sample nor a step towards `invalid_limit`
            self.counters.late_samples = self.counters.late_samples.saturating_add(1);
            ev.rejection = Some(Rejection::TooOld);
            return None;
        }
        self.seq.accept(s.session_id, s.seq, s.t_mono_ns);
        self.consecutive_invalid = 0;
        Some(s)
    }

    /// Estimation stage: lengths from angles (2.2a), FK (least squares warm-started from the
    /// last pose), twist from the length rates (least squares over the trusted cables).
    fn estimate(
        &mut self,
        s: &Sample,
        lengths: &mut [f64; MAX_CABLES],
        rates: &mut [f64; MAX_CABLES],
    ) -> f64 {
        let n = self.robot.n_cables;
        let dof = self.kernel.dof();
        if lengths_from_pulley_angles(
            self.kernel.robot(),
            &self.kernel.length_at_zero_angle_m[..n],
            &s.angle_rad[..n],
            &mut lengths[..n],
        )
        .is_err()
        {
            return f64::NAN;
        }
        for i in 0..n {
            // L_dot = -r beta_dot (2.2b)
            rates[i] = -self.kernel.winches[i].drum_radius_m * s.rate_rad_s[i];
        }
        // counterweight cables have no encoder: never in the fit
        let mut trusted = full_mask(n) & !self.broken & !self.unmeasured;
        if (trusted.count_ones() as usize) < dof {
            // fewer trusted cables than DOF (second break): use every cable rather than none
            trusted = full_mask(n) & !self.unmeasured;
        }
        // rigid bodies: the pose is fitted to the geometric (stretched) lengths and rates;
        // the detector keeps the unwound ones
        let (mut fit_lengths, mut fit_rates) = (*lengths, *rates);
        if self.motion.is_rigid() {
            // the interval the drive's samples span, as for the detector's drum acceleration
            let dt = crate::detect::sample_interval_s(
                self.last_sample.seq,
                self.last_sample.t_mono_ns,
                s.seq,
                s.t_mono_ns,
                self.cfg.cycle_ns as f64 * 1e-9,
            );
            let dt = if self.has_estimate { dt } else { 0.0 };
            self.stretch
                .update(&self.kernel.winches, &self.last_sample, s, dt, n);
            self.stretch
                .correct(&self.axial_stiffness_n, &mut fit_lengths, &mut fit_rates, n);
            self.fit_lengths_m = fit_lengths;
            self.fit_rates_m_s = fit_rates;
        }
        let start = if self.has_estimate {
            self.pose
        } else {
            self.initial_guess()
        };
        let iters = if self.has_estimate {
            WARM_ITERATIONS
        } else {
            COLD_ITERATIONS
        };
        let fk = self
            .kernel
            .estimate_pose(&fit_lengths, trusted, &start, iters);
        let pd = self.motion.point_dim();
        let jump_m = (0..pd)
            .map(|k| (fk.pose[k] - self.pose[k]).powi(2))
            .sum::<f64>()
            .sqrt();
        let jump_ok = !self.has_estimate || jump_m < 0.05 * crate::plan::box_scale(&self.robot);
        if fk.ok && jump_ok && self.kernel.kin.update(&fk.pose[..dof]).is_ok() {
            self.pose = fk.pose;
            let mut xi = [0.0; MAX_DOF];
            if matches!(
                twist_from_length_rates(&self.kernel.kin, &fit_rates[..n], trusted, &mut xi[..dof]),
                Ok(true)
            ) {
                self.twist = xi;
            }
            self.sync_point();
            self.has_estimate = true;
        }
        fk.rms_residual_m
    }

    /// Refreshes the point-mass view (`p`, `v`) from the pose and twist estimates.
    fn sync_point(&mut self) {
        let pd = self.motion.point_dim();
        self.p = Vector3::zeros();
        self.v = Vector3::zeros();
        for k in 0..pd {
            self.p[k] = self.pose[k];
            self.v[k] = self.twist[k];
        }
    }

    /// The rotational part of the pose and twist estimates as 3-vectors (world frame):
    /// rotation vector, rad, and angular velocity, rad/s; zero for point masses.
    fn orientation_and_rate(&self) -> ([f64; 3], [f64; 3]) {
        match self.motion {
            MotionType::PlanarRigidBody => ([0.0, 0.0, self.pose[2]], [0.0, 0.0, self.twist[2]]),
            MotionType::SpatialRigidBody => (
                [self.pose[3], self.pose[4], self.pose[5]],
                [self.twist[3], self.twist[4], self.twist[5]],
            ),
            _ => ([0.0; 3], [0.0; 3]),
        }
    }

    fn initial_guess(&self) -> [f64; MAX_DOF] {
        let mut c = [0.0; MAX_DOF];
        for k in 0..self.motion.point_dim() {
            c[k] = 0.5 * (self.robot.box_min_in_world_m[k] + self.robot.box_max_in_world_m[k]);
        }
        if self.motion.is_rigid() {
            // the box centre at the home orientation
            let (p, _) = unpack(self.motion, &c);
            c = crate::plan::pack(
                self.motion,
                &p,
                &Vector3::from(self.robot.home_rotation_rad),
            );
        }
        c
    }

    /// A plan holding the current pose estimate (the point for point masses).
    fn hold_here(&self, kind: PlanKind) -> Plan {
        if self.motion.is_rigid() {
            Plan::hold_pose(self.motion, &self.pose, kind)
        } else {
            Plan::hold(self.p, kind)
        }
    }

    /// Deceleration limit of the braking profiles, m/s^2: g / 2 for suspended robots, a tenth
    /// of the remaining tension capacity over the mass without gravity.
    fn brake_accel_limit(&self, healthy: CableMask) -> f64 {
        let g = Vector3::from(self.robot.gravity_in_world_m_s2).norm();
        if g > 1.0 {
            0.5 * g
        } else {
            let span: f64 = (0..self.robot.n_cables)
                .filter(|i| in_mask(healthy, *i))
                .map(|i| self.degraded.hi_n[i] - self.degraded.lo_n[i])
                .sum();
            (0.1 * span / self.robot.mass_kg).max(0.1)
        }
    }

    /// Rigid bodies, on the break cycle: the pose and twist fitted again to this sample's
    /// stretch-corrected lengths and rates over the `healthy` cables only. The cycle's
    /// estimate still used the failed cable, whose tension (and so its stretch correction)
    /// fell to zero at the cut: its length rate carries `L tau_dot / EA`, metres per second,
    /// and the braking plan starts from this twist.
    fn refit_without_failed(&mut self, healthy: CableMask) {
        let dof = self.kernel.dof();
        let n = self.robot.n_cables;
        if (healthy.count_ones() as usize) < dof {
            return;
        }
        let fk =
            self.kernel
                .estimate_pose(&self.fit_lengths_m, healthy, &self.pose, WARM_ITERATIONS);
        if !(fk.ok && self.kernel.kin.update(&fk.pose[..dof]).is_ok()) {
            let _ = self.kernel.kin.update(&self.pose[..dof]);
            return;
        }
        self.pose = fk.pose;
        let mut xi = [0.0; MAX_DOF];
        if matches!(
            twist_from_length_rates(
                &self.kernel.kin,
                &self.fit_rates_m_s[..n],
                healthy,
                &mut xi[..dof]
            ),
            Ok(true)
        ) {
            self.twist = xi;
        }
        self.sync_point();
    }

    /// Rigid-body selection on the break cycle (`crate::rigid`): redundant robots brake and
    /// hold at the nearest statically feasible pose ([`PlanKind::RigidBrake`]); with no such
    /// pose, or with dof cables or fewer left, the best braking and the fallback (alarm).
    fn select_rigid(&mut self, failed: usize, healthy: CableMask) -> Selection {
        self.planners.last_ellipse_status = None;
        let mut sel = Selection {
            ellipse: EllipseOutcome::NotApplicable,
            linear: LinearOutcome::NotApplicable,
            rigid: RigidOutcome::NotRecorded,
        };
        self.refit_without_failed(healthy);
        let (x_f, xi_f) = (self.pose, self.twist);
        let a_lim = self.brake_accel_limit(healthy);
        let alpha_lim = a_lim / self.rho_m;
        let (v_f, w_f) = unpack(self.motion, &xi_f);
        let t_brake = self.cfg.brake_time_constant_s.max(2.0 * v_f.norm() / a_lim);
        let t_turn = rigid::turn_time_s(w_f.norm(), t_brake);
        let stop = rigid::stop_pose(&self.robot, &x_f, &xi_f, t_brake, t_turn);
        let (target, outcome) = if rigid::redundant(&self.robot, healthy) {
            rigid::hold_target(
                &mut self.kernel,
                &self.robot,
                failed,
                healthy,
                &self.degraded,
                &x_f,
                &stop,
                self.planners.hold_candidates(failed),
                &self.safe_points[..self.n_safe],
                &self.home,
                self.rho_m,
            )
        } else {
            (stop, RigidOutcome::TooFewCables)
        };
        sel.rigid = outcome;
        let kind = match outcome {
            RigidOutcome::NoHoldPose | RigidOutcome::TooFewCables => PlanKind::Fallback,
            _ => PlanKind::RigidBrake,
        };
        // a hold pose away from the stop pose is approached gently: the initial acceleration
        // of the profile (|e0| / T^2) stays below half the limits
        let (dp, dr) = {
            let dof = self.motion.dof();
            let mut d = [0.0; MAX_DOF];
            twist_between(self.motion, &stop[..dof], &target[..dof], &mut d[..dof]);
            unpack(self.motion, &d)
        };
        let t = t_brake.max((2.0 * dp.norm() / a_lim).sqrt());
        let t_rot = t_turn.max((2.0 * dr.norm() / alpha_lim).sqrt());
        self.plan = Plan::approach_pose(self.motion, &x_f, &xi_f, &target, t, t_rot, kind);
        sel
    }

    /// Selects the recovery of cable `failed` along ellipse -> linear -> fallback and returns
    /// what each planner answered.
    fn select_plan(&mut self, failed: usize, now_ns: u64) -> Selection {
        let healthy = full_mask(self.robot.n_cables) & !self.broken;
        let (p_f, v_f) = (self.p, self.v);
        self.plan_start_ns = now_ns;
        if self.motion.is_rigid() {
            return self.select_rigid(failed, healthy);
        }
        let (plan, selection) = self.planners.plan(&self.robot, failed, healthy, &p_f, &v_f);
        if let Some(plan) = plan {
            self.plan = plan;
            return selection;
        }
        // braking time constant: initial deceleration ~ 2 v / T kept below a_lim (g / 2 for
        // suspended robots, a tenth of the tension capacity over the mass without gravity)
        let g = Vector3::from(self.robot.gravity_in_world_m_s2).norm();
        let a_lim = if g > 1.0 {
            0.5 * g
        } else {
            let span: f64 = (0..self.robot.n_cables)
                .filter(|i| in_mask(healthy, *i))
                .map(|i| self.degraded.hi_n[i] - self.degraded.lo_n[i])
                .sum();
            (0.1 * span / self.robot.mass_kg).max(0.1)
        };
        let t_brake = self.cfg.brake_time_constant_s.max(2.0 * v_f.norm() / a_lim);
        let (target, _holdable) = fallback_target(
            &mut self.kernel,
            &self.robot,
            healthy,
            &self.degraded,
            &p_f,
            &v_f,
            t_brake,
            &self.safe_points[..self.n_safe],
        );
        self.plan = Plan::approach(p_f, v_f, target, t_brake, PlanKind::Fallback);
        selection
    }

    /// One control cycle. See the crate docs for the stages.
    pub fn step(&mut self, input: &CycleInput, now_ns: u64, out: &mut CycleOutput) -> StepStatus {
        let mut ev = Events {
            previous_mode: self.mode,
            ..Events::default()
        };
        self.counters.cycles = self.counters.cycles.saturating_add(1);
        let dt_ns = now_ns.saturating_sub(self.last_now_ns);
        let dt_s = dt_ns as f64 * 1e-9;
        self.last_now_ns = now_ns;
        // This step's share of the stale-sample watchdog's time: the time that really passed
        // (a step that comes late because the daemon's loop was descheduled ages the watchdog
        // by it, so the watchdog measures time, not steps), at most MAX_AGING_PERIODS periods:
        // a longer single gap means the guard itself was not running (a host pause that froze
        // both processes), which is not evidence of a stale drive; the following steps keep
        // aging the watchdog if samples stay away.
        let aged_ns = dt_ns.min(MAX_AGING_PERIODS.saturating_mul(self.cfg.cycle_ns));

        // (1) validate
        let accepted = self.validate(input, now_ns, &mut ev);
        let mut lengths = [0.0; MAX_CABLES];
        let mut rates = [0.0; MAX_CABLES];
        let mut fk_res = f64::NAN;
        if let Some(s) = &accepted {
            self.cycles_since_valid = 0;
            self.steps_since_valid = 0;
            self.ns_since_valid = 0;
            // (2) estimate
            fk_res = self.estimate(s, &mut lengths, &mut rates);
            self.last_sample = *s;
        } else {
            // periods without a valid sample: the elapsed time in whole periods (rounded once,
            // over the whole gap: per-step rounding over-counted the gap when late and early
            // steps alternate), and never fewer than the steps taken (a core stepped without
            // a clock, e.g. lockstep tests, counts one period per step)
            self.steps_since_valid = self.steps_since_valid.saturating_add(1);
            self.ns_since_valid = self.ns_since_valid.saturating_add(aged_ns);
            let by_time = self
                .ns_since_valid
                .saturating_add(self.cfg.cycle_ns / 2)
                .checked_div(self.cfg.cycle_ns)
                .unwrap_or(0);
            self.cycles_since_valid = self
                .steps_since_valid
                .max(u32::try_from(by_time).unwrap_or(u32::MAX));
            self.counters.missed_samples = self.counters.missed_samples.saturating_add(1);
            if self.has_estimate && dt_s > 0.0 && dt_s < 0.1 {
                // dead reckoning between samples: the pose moved by the twist over dt
                let dof = self.kernel.dof();
                let mut d = [0.0; MAX_DOF];
                for k in 0..dof {
                    d[k] = self.twist[k] * dt_s;
                }
                let mut x = [0.0; MAX_DOF];
                apply_twist(self.motion, &self.pose[..dof], &d[..dof], &mut x[..dof]);
                self.pose = x;
                self.sync_point();
            }
            if self.cycles_since_valid > self.cfg.stale_cycles {
                self.detector.reset_history();
            }
        }
        self.handle_request(input.request, &mut ev);

        // liveness and input-health transitions
        let stale = self.cycles_since_valid > self.cfg.stale_cycles;
        if !input.drive_alive || stale || self.consecutive_invalid > self.cfg.invalid_limit {
            self.enter_safe_stop(&mut ev);
        }

        // (3) detect
        if let (Some(s), true) = (&accepted, self.has_estimate) {
            // rigid bodies: each cable's axial compliance `L / EA` at its unwound length, m/N
            let mut compliance = [0.0; MAX_CABLES];
            for (i, c) in compliance.iter_mut().enumerate().take(self.robot.n_cables) {
                let ea = self.axial_stiffness_n[i];
                if ea.is_finite() && ea > 0.0 {
                    *c = lengths[i] / ea;
                }
            }
            let d = DetectInput {
                sample: s,
                lengths_m: &lengths,
                length_rate_m_s: &rates,
                compliance_m_per_n: self.motion.is_rigid().then_some(&compliance),
                pose: &self.pose,
                // counterweights (no encoder) are not watched; their release is announced
                broken: self.broken | self.unmeasured,
                expected_n: matches!(self.mode, Mode::Recovery(_) | Mode::Hold(_))
                    .then_some(&self.last_command.tension_n),
                // (the detector shortens it when the winch reel-in confirms a second break)
                debounce_cycles: if matches!(self.mode, Mode::Recovery(_) | Mode::Hold(_)) {
                    self.cfg.recovery_debounce_cycles
                } else {
                    self.cfg.debounce_cycles
                },
                reel_in_allowance_m: &self.reel_in_allowance_m,
            };
            let mut found = self.detector.step(
                &mut self.kernel,
                &self.robot,
                &self.cfg,
                &d,
                &mut out.residuals,
            );
            // counterweights still hanging: a vote for a winch cable is checked against
            // their release by the platform's force balance (`crate::counterweight`)
            let hanging = self.unmeasured & !self.broken;
            if hanging != 0 && !self.motion.is_rigid() {
                let n = self.robot.n_cables;
                let u = self.kernel.kin.unit_vectors();
                let mut lo = [0.0; MAX_CABLES];
                for (k, l) in lo.iter_mut().enumerate().take(n) {
                    *l = self.robot.cables[k].tension_min_n;
                }
                self.release_observer.update(
                    &self.v,
                    &out.residuals.tension_est_n,
                    u,
                    full_mask(n) & !self.broken & !self.unmeasured,
                    &lo,
                    self.robot.mass_kg,
                    &Vector3::from(self.robot.gravity_in_world_m_s2),
                    self.cfg.cycle_ns as f64 * 1e-9,
                );
                let mut t = [0.0; MAX_CABLES];
                let mut l = [0.0; MAX_CABLES];
                for k in 0..n {
                    let c = &self.robot.cables[k];
                    t[k] = c.tension_max_n;
                    l[k] = (Vector3::from(c.anchor_eff_in_world_m) - self.p).norm();
                }
                let g = Vector3::from(self.robot.gravity_in_world_m_s2).norm();
                let persistent = self
                    .release_observer
                    .persistent_release(hanging, &t, u, &l, g);
                match found {
                    // a winch vote the release explains better
                    Some(i) if !in_mask(self.unmeasured, i) => {
                        if let Some(k) = self.release_observer.released(hanging, &t, u, &l, g) {
                            found = Some(k);
                        }
                    }
                    None if self.mode == Mode::Monitor => found = persistent,
                    _ => {}
                }
            }
            // an external declaration due on this sample supersedes the detector's vote
            if let Some((i, at_seq)) = self.external_fault
                && s.seq >= at_seq
            {
                self.external_fault = None;
                if self.broken & (1u16 << i) == 0 {
                    found = Some(i);
                }
            }
            // (4) mode machine on a break
            if let Some(i) = found {
                match self.mode {
                    Mode::Monitor => {
                        self.broken |= 1u16 << i;
                        self.detected = Some(i);
                        ev.break_detected = Some(i);
                        // (5) select the recovery on the break cycle
                        self.linear_phase = None;
                        ev.selection = self.select_plan(i, now_ns);
                        ev.plan_selected = true;
                        self.rest_count = 0;
                        self.set_mode(Mode::Recovery(i), &mut ev);
                    }
                    Mode::Recovery(_) | Mode::Hold(_) => {
                        // second break: most conservative branch
                        self.broken |= 1u16 << i;
                        ev.break_detected = Some(i);
                        self.enter_safe_stop(&mut ev);
                    }
                    _ => {}
                }
            }
        } else {
            out.residuals.n_cables = self.robot.n_cables;
        }

        // actuator faults that are not cuts: Monitor only, never on a break cycle
        if let (Some(s), true, Mode::Monitor, None) =
            (&accepted, self.has_estimate, self.mode, ev.break_detected)
        {
            let period_s = self.cfg.cycle_ns as f64 * 1e-9;
            self.actuator
                .step(&self.kernel, &self.robot, s, &self.twist, period_s);
        }

        // rest detection ends the recovery
        if let Mode::Recovery(i) = self.mode {
            self.detect_rest(i, now_ns, accepted.is_some(), &mut ev);
        }

        // (6) execution
        self.execute(now_ns, out);

        // (7) readiness in nominal flight
        if self.mode == Mode::Monitor && self.has_estimate && self.motion.is_rigid() {
            self.assess_rigid(&mut out.status.readiness);
        } else if self.mode == Mode::Monitor && self.has_estimate {
            let (p, v) = (self.p, self.v);
            let mut vf = [f64::NAN; MAX_CABLES];
            for j in 0..self.robot.n_cables {
                vf[j] = self.planners.vf_max(&self.robot, j, &p);
            }
            // the linear capacity (two small LPs) is refreshed for one cable per cycle, and
            // only where the ellipse does not cover that cable's break now (its branch comes
            // first; on the stadium it covers the nominal flight: no LP per cycle there)
            let j = (self.counters.cycles % self.robot.n_cables.max(1) as u64) as usize;
            self.linear_capacity_n[j] = if vf[j].is_finite() && v.norm() <= vf[j] {
                f64::NAN
            } else {
                self.planners.linear_brake_capacity_n(j, &p, &v)
            };
            let lin = self.linear_capacity_n;
            readiness::assess(
                &mut self.kernel,
                &self.robot,
                &self.cfg,
                &self.degraded,
                &p,
                &v,
                &vf,
                &lin,
                &mut out.status.readiness,
            );
        }

        self.counters.commands_sent = self.counters.commands_sent.saturating_add(1);
        out.status.mode = self.mode;
        out.status.detected_cable = self.detected;
        out.status.plan_kind = self.plan.kind;
        out.status.alarm = self.plan.kind == PlanKind::Fallback
            || self.mode == Mode::SafeStop
            || (self.mode == Mode::Monitor && out.status.readiness.warn_unrecoverable)
            || (self.mode == Mode::Monitor && self.detector.undecided())
            || (self.mode == Mode::Monitor && self.actuator.alarm());
        out.status.actuator_fault = self.actuator.fault();
        out.status.samples_stale = stale;
        out.estimate.fresh = accepted.is_some();
        out.estimate.position_m = self.p.into();
        out.estimate.velocity_m_s = self.v.into();
        let (orientation, angular_rate) = self.orientation_and_rate();
        out.estimate.orientation_rad = orientation;
        out.estimate.angular_rate_rad_s = angular_rate;
        out.estimate.fk_residual_m = fk_res;
        out.events = ev;
        out.counters = self.counters;
        StepStatus {
            mode: self.mode,
            accepted: accepted.is_some(),
            rejection: ev.rejection,
        }
    }

    /// Rest criterion (SUP-REQ-010), the same on every branch: the measured speed stays below
    /// `rest_speed_m_s` for `rest_cycles` consecutive cycles (a fresh sample at or above it
    /// restarts the count; cycles without a sample keep it), and the remaining cables can hold
    /// the platform statically within the degraded bounds at the current point (held there)
    /// or else at the plan's target (held there). The plan's own progress is not a condition:
    /// a platform that is measured at rest where it can be held is at rest (the ellipse and
    /// linear plans end at rest anyway; a plan that keeps moving its reference while the
    /// platform rests must not keep the daemon out of `Hold`). Exception: the linear landing
    /// flow (suspended robots left with n = dof cables) rests at the braking stop before its
    /// law flies to the safe point, so rest is declared only once the landing has ended (at
    /// the safe point, or reported short of it), at most [`LINEAR_LANDING_WAIT_MAX_S`] after
    /// the break.
    fn detect_rest(&mut self, i: usize, now_ns: u64, fresh: bool, ev: &mut Events) {
        if self.plan.kind == PlanKind::Linear
            && self.planners.linear_landing_pending(i)
            && (now_ns.saturating_sub(self.plan_start_ns) as f64) * 1e-9 < LINEAR_LANDING_WAIT_MAX_S
        {
            self.rest_count = 0;
            return;
        }
        if fresh && self.v.norm() >= self.cfg.rest_speed_m_s {
            self.rest_count = 0;
            return;
        }
        if fresh
            && self.motion.is_rigid()
            && unpack(self.motion, &self.twist).1.norm() >= self.cfg.rest_angular_rate_rad_s
        {
            self.rest_count = 0;
            return;
        }
        self.rest_count = self.rest_count.saturating_add(1);
        if self.rest_count < self.cfg.rest_cycles {
            return;
        }
        let healthy = full_mask(self.robot.n_cables) & !self.broken;
        if self.motion.is_rigid() {
            let target = self.plan.target_pose(self.motion);
            let hold_at = if hold_margin_pose(
                &mut self.kernel,
                &self.robot,
                healthy,
                &self.degraded,
                &self.pose,
            ) >= 0.0
            {
                Some(self.pose)
            } else if hold_margin_pose(
                &mut self.kernel,
                &self.robot,
                healthy,
                &self.degraded,
                &target,
            ) >= 0.0
            {
                Some(target)
            } else {
                None
            };
            if let Some(x) = hold_at {
                self.plan = Plan::hold_pose(self.motion, &x, self.plan.kind);
                self.plan_start_ns = now_ns;
                self.hold_latched = true;
                self.set_mode(Mode::Hold(i), ev);
            }
            return;
        }
        let hold_here = hold_margin(
            &mut self.kernel,
            &self.robot,
            healthy,
            &self.degraded,
            &self.p,
        );
        let hold_at = if hold_here >= 0.0 {
            Some(self.p)
        } else if hold_margin(
            &mut self.kernel,
            &self.robot,
            healthy,
            &self.degraded,
            &self.plan.target_m,
        ) >= 0.0
        {
            Some(self.plan.target_m)
        } else {
            None
        };
        if let Some(q) = hold_at {
            self.plan = Plan::hold(q, self.plan.kind);
            self.plan_start_ns = now_ns;
            self.hold_latched = true;
            self.set_mode(Mode::Hold(i), ev);
        }
    }

    /// Readiness of a rigid-body robot (`crate::rigid`): per cable, the branch a cut now would
    /// take and the static hold margin of the other cables at the current pose (at the braking
    /// stop pose when the current pose is not holdable). One cable is refreshed per cycle (all
    /// on the first cycle); the others keep their last value.
    fn assess_rigid(&mut self, out: &mut crate::output::Readiness) {
        let n = self.robot.n_cables;
        out.n_cables = n;
        out.warn_unrecoverable = false;
        let first = self.rigid_ready_margin[..n].iter().any(|m| m.is_nan());
        let j0 = (self.counters.cycles % n.max(1) as u64) as usize;
        for j in 0..n {
            let healthy = full_mask(n) & !(1u16 << j);
            let redundant = rigid::redundant(&self.robot, healthy);
            if redundant && (first || j == j0) {
                let here = hold_margin_pose(
                    &mut self.kernel,
                    &self.robot,
                    healthy,
                    &self.degraded,
                    &self.pose,
                );
                self.rigid_ready_margin[j] = if here >= 0.0 {
                    here
                } else {
                    let t = self.cfg.brake_time_constant_s;
                    let t_rot = rigid::turn_time_s(unpack(self.motion, &self.twist).1.norm(), t);
                    let stop = rigid::stop_pose(&self.robot, &self.pose, &self.twist, t, t_rot);
                    here.max(hold_margin_pose(
                        &mut self.kernel,
                        &self.robot,
                        healthy,
                        &self.degraded,
                        &stop,
                    ))
                };
            } else if !redundant {
                self.rigid_ready_margin[j] = f64::NEG_INFINITY;
            }
            let margin = self.rigid_ready_margin[j];
            out.hold_margin[j] = if margin.is_finite() { margin } else { -1.0 };
            out.vf_max_m_s[j] = f64::NAN;
            let table = self
                .planners
                .hold_candidates(j)
                .iter()
                .any(|(_, m)| *m >= 0.0);
            out.branch[j] = if redundant && (margin >= 0.0 || table || self.searched_hold[j]) {
                PlanKind::RigidBrake
            } else {
                PlanKind::Fallback
            };
            if out.branch[j] == PlanKind::Fallback {
                out.warn_unrecoverable = true;
            }
        }
    }

    /// The rigid-body command: acceleration on every dof (PD on the position and on the
    /// orientation error `twist_between(pose, reference)`, feed-forward from the reference),
    /// the cable wrench `M xi_dot - (w_ext - c(xi))` of `cdpr_model::dynamics::Dynamics`
    /// (gyroscopic term and weight included) distributed within `bounds`. With `scale`
    /// (an applied command) an infeasible wrench has its dynamic part scaled back
    /// ([`distribute_scaled`], counted in `wrench_clamps`) and `xi_dot` becomes the
    /// acceleration the tensions produce. Writes the tensions and the twist derivative for the
    /// winch feed-forward.
    fn rigid_command(
        &mut self,
        r: &Reference,
        scale: bool,
        bounds: &Bounds,
        healthy: CableMask,
        tau: &mut [f64; MAX_CABLES],
        xi_dot: &mut [f64; MAX_DOF],
    ) {
        let motion = self.motion;
        let dof = motion.dof();
        let n = self.robot.n_cables;
        let x_ref = r.pose(motion);
        let xi_ref = r.twist(motion);
        let xid_ref = r.twist_dot(motion);
        let mut e = [0.0; MAX_DOF];
        twist_between(motion, &self.pose[..dof], &x_ref[..dof], &mut e[..dof]);
        let pd = self.robot.point_dim();
        for k in 0..dof {
            // the orientation loop is stiffer than the position loop: it has to dominate the
            // cables' geometric (tension times lever arm) stiffness about the platform
            let (kp, kd) = if k < pd {
                (
                    self.cfg.kp_per_s2 * TRANS_KP_SCALE,
                    self.cfg.kd_per_s * TRANS_KD_SCALE,
                )
            } else {
                (
                    self.cfg.kp_per_s2 * ROT_KP_SCALE,
                    self.cfg.kd_per_s * ROT_KD_SCALE,
                )
            };
            xi_dot[k] = xid_ref[k] + e[k] * kp + (xi_ref[k] - self.twist[k]) * kd;
        }
        let g = Vector3::from(self.robot.gravity_in_world_m_s2) * self.robot.mass_kg;
        let mut w_static = [0.0; MAX_DOF];
        for k in 0..self.robot.point_dim().min(dof) {
            w_static[k] = -g[k];
        }
        let dynamics = &mut self.kernel.dynamics;
        let mut w = w_static;
        if dynamics
            .update(&self.pose[..dof], &self.twist[..dof])
            .is_ok()
        {
            let mut mm = [[0.0; MAX_DOF]; MAX_DOF];
            dynamics.mass_matrix(&mut mm);
            let mut bias = [0.0; MAX_DOF];
            dynamics.bias_wrench(&self.twist[..dof], &mut bias[..dof]);
            for p in 0..dof {
                let mut acc = -bias[p];
                for q in 0..dof {
                    acc += mm[p][q] * xi_dot[q];
                }
                w[p] = acc;
            }
        } else {
            *xi_dot = [0.0; MAX_DOF];
        }
        if scale {
            // wrench norm of the least-squares fallback: moments over the platform radius,
            // weighted by MOMENT_PRIORITY
            let mut weight = [1.0; MAX_DOF];
            let pd = self.robot.point_dim();
            for k in pd..dof {
                weight[k] = MOMENT_PRIORITY / (self.rho_m * self.rho_m);
            }
            let (clamped, _) = distribute_scaled(
                &mut self.kernel,
                healthy,
                bounds,
                &w,
                &w_static,
                &weight,
                tau,
            );
            if clamped {
                self.counters.wrench_clamps = self.counters.wrench_clamps.saturating_add(1);
                let mut acc = [0.0; MAX_DOF];
                if matches!(
                    self.kernel.dynamics.platform_acceleration(
                        &self.twist[..dof],
                        &tau[..n],
                        &mut acc[..dof]
                    ),
                    Ok(true)
                ) {
                    *xi_dot = acc;
                }
            }
        } else {
            distribute(&mut self.kernel, healthy, bounds, &w, tau);
        }
    }

    fn execute(&mut self, now_ns: u64, out: &mut CycleOutput) {
        let n = self.robot.n_cables;
        let cmd_mode = self.mode.command_mode(self.hold_latched);
        let mut cmd = Command {
            mode: cmd_mode,
            answers_seq: self.last_sample.seq,
            n_cables: n,
            ..Command::ZERO
        };
        out.reference_m = [f64::NAN; 3];
        let active_plan = matches!(
            self.mode,
            Mode::Recovery(_) | Mode::Hold(_) | Mode::SafeStop
        ) || (self.mode == Mode::Disarmed && self.hold_latched);
        let bounds = if self.broken != 0 {
            self.degraded
        } else {
            self.bounds
        };
        let healthy = full_mask(n) & !self.broken;
        if self.has_estimate {
            let reference = if active_plan {
                let t = (now_ns.saturating_sub(self.plan_start_ns)) as f64 * 1e-9;
                let r = self.plan.sample(t);
                out.reference_m = r.p.into();
                r
            } else {
                let (rot_rad, omega_rad_s) = if self.motion.is_rigid() {
                    (
                        unpack(self.motion, &self.pose).1,
                        unpack(self.motion, &self.twist).1,
                    )
                } else {
                    (Vector3::zeros(), Vector3::zeros())
                };
                Reference {
                    p: self.p,
                    v: self.v,
                    a: Vector3::zeros(),
                    rot_rad,
                    omega_rad_s,
                    alpha_rad_s2: Vector3::zeros(),
                }
            };
            let dof = self.kernel.dof();
            let mut tau = [0.0; MAX_CABLES];
            let mut xi_dot = [0.0; MAX_DOF];
            if self.motion.is_rigid() {
                self.rigid_command(
                    &reference,
                    active_plan,
                    &bounds,
                    healthy,
                    &mut tau,
                    &mut xi_dot,
                );
            } else {
                let g = Vector3::from(self.robot.gravity_in_world_m_s2);
                let mut a_cmd = reference.a
                    + (reference.p - self.p) * self.cfg.kp_per_s2
                    + (reference.v - self.v) * self.cfg.kd_per_s;
                if self.robot.planar {
                    a_cmd.z = 0.0;
                }
                let linear = match self.mode {
                    Mode::Recovery(i) if self.plan.kind == PlanKind::Linear => {
                        self.linear_phase =
                            self.planners.linear_step(i, &self.p, &self.v, &mut tau);
                        // `Infeasible`: the planner found no tensions for this cycle's problem and
                        // fell back to its box-only braking LP, which ignores the weight (a
                        // suspended robot would fall); the core then commands its own best
                        // achievable force for the plan's reference instead (the safe point,
                        // damped), gravity included. The planner retries next cycle.
                        matches!(
                            self.linear_phase,
                            Some(
                                recovery_linear::Phase::ConnectingPath
                                    | recovery_linear::Phase::StraightLine
                                    | recovery_linear::Phase::Hold
                            )
                        )
                    }
                    _ => false,
                };
                if linear {
                    // the linear planner's tensions are the command (clamped to the degraded
                    // bounds); the acceleration they produce gives the winch feed-forward
                    for i in 0..n {
                        tau[i] = if in_mask(healthy, i) && tau[i].is_finite() {
                            tau[i].clamp(bounds.lo_n[i], bounds.hi_n[i])
                        } else if in_mask(healthy, i) {
                            bounds.lo_n[i]
                        } else {
                            0.0
                        };
                    }
                    let mut w = [0.0; MAX_DOF];
                    let mut f = Vector3::zeros();
                    if self
                        .kernel
                        .kin
                        .wrench_from_tensions(&tau[..n], &mut w[..dof])
                        .is_ok()
                    {
                        for k in 0..self.motion.point_dim() {
                            f[k] = w[k];
                        }
                    }
                    a_cmd = f / self.robot.mass_kg + g;
                    if self.robot.planar {
                        a_cmd.z = 0.0;
                    }
                    out.reference_m = self.plan.target_m.into();
                } else {
                    let f = (a_cmd - g) * self.robot.mass_kg;
                    let mut w = [0.0; MAX_DOF];
                    for k in 0..self.motion.point_dim() {
                        w[k] = f[k];
                    }
                    distribute(&mut self.kernel, healthy, &bounds, &w, &mut tau);
                }
                for k in 0..self.motion.point_dim() {
                    xi_dot[k] = a_cmd[k];
                }
            }
            // drum accelerations of the commanded motion: beta_dd = J_dot xi + J xi_dot (6.14)
            let mut beta_dd = [0.0; MAX_CABLES];
            let ok = self
                .kernel
                .jac
                .update(&self.kernel.kin, &self.twist[..dof])
                .and_then(|()| {
                    self.kernel.jac.pulley_accelerations(
                        &self.twist[..dof],
                        &xi_dot[..dof],
                        &mut beta_dd[..n],
                    )
                });
            if ok.is_err() {
                beta_dd = [0.0; MAX_CABLES];
            }
            // rigid bodies: the drum rates of the platform twist the winch velocity damping
            // follows: in Monitor the estimate's (the reference is the estimate); under the
            // brake-and-hold plan the twist the platform is expected to have over the next
            // period, `TWIST_FILTER_TIME_S`; under the fallback (too few cables, no hold) the
            // plan's braking profile, as before: the drums are servoed to the braking
            let mut beta_d_ref = [0.0; MAX_CABLES];
            let rigid = self.motion.is_rigid();
            if rigid {
                let mut xi_ref = reference.twist(self.motion);
                if active_plan && self.plan.kind == PlanKind::RigidBrake {
                    let dt = self.cfg.cycle_ns as f64 * 1e-9;
                    if !self.model_valid {
                        self.model_twist = self.twist;
                        self.model_valid = true;
                    }
                    let alpha = (dt / TWIST_FILTER_TIME_S.max(dt)).min(1.0);
                    for k in 0..dof {
                        let m = self.model_twist[k] + alpha * (self.twist[k] - self.model_twist[k]);
                        xi_ref[k] = m + xi_dot[k] * dt;
                    }
                    self.model_twist = xi_ref;
                } else {
                    self.model_valid = false;
                }
                if self
                    .kernel
                    .jac
                    .pulley_rates(&xi_ref[..dof], &mut beta_d_ref[..n])
                    .is_err()
                {
                    beta_d_ref[..n].copy_from_slice(&self.last_sample.rate_rad_s[..n]);
                }
            }
            for i in 0..n {
                let beta_d = self.last_sample.rate_rad_s[i];
                let winch = &self.kernel.winches[i];
                if in_mask(healthy, i) {
                    cmd.tension_n[i] = tau[i];
                    let t = if rigid {
                        // the elastic cable's drum-side force, and damping of the cable-drum
                        // mode by the drum rate error (the drive's own controller does the same)
                        let f = static_drum_force_n(tau[i], self.axial_stiffness_n[i]);
                        winch.motor_torque_nm(f, beta_d, beta_dd[i])
                            + self.drum_damping_nm_s[i] * (beta_d_ref[i] - beta_d)
                    } else {
                        winch.motor_torque_nm(tau[i], beta_d, beta_dd[i])
                    };
                    cmd.torque_nm[i] = if t.is_finite() {
                        t
                    } else {
                        winch.holding_torque_nm(tau[i])
                    };
                } else {
                    // broken cable: no tension; brake the free drum (decelerate in ~50 ms)
                    cmd.tension_n[i] = 0.0;
                    cmd.torque_nm[i] = -(winch.inertia_kg_m2 / 0.05) * beta_d;
                }
            }
        } else {
            // no estimate: repeat the last command's tensions clamped to bounds
            for i in 0..n {
                cmd.tension_n[i] = if in_mask(healthy, i) {
                    self.last_command.tension_n[i].clamp(bounds.lo_n[i], bounds.hi_n[i])
                } else {
                    0.0
                };
                cmd.torque_nm[i] = self.kernel.winches[i].holding_torque_nm(cmd.tension_n[i]);
            }
        }
        if cmd_mode == CommandMode::Monitor && !self.has_estimate {
            cmd.tension_n = [0.0; MAX_CABLES];
            cmd.torque_nm = [0.0; MAX_CABLES];
        }
        sanitize(&mut cmd, &bounds, healthy);
        self.last_command = cmd;
        out.command = cmd;
    }
}

/// The home position of `model` (its home pose's point part; `fallback` when shorter).
fn home_position(robot: &RobotParams, model: &Robot, fallback: &Vector3<f64>) -> Vector3<f64> {
    let mut p = *fallback;
    for (k, v) in model.home_pose().iter().take(robot.point_dim()).enumerate() {
        p[k] = *v;
    }
    p
}

/// Last line of defence: replaces any non-finite value (cannot happen by construction).
fn sanitize(cmd: &mut Command, bounds: &Bounds, healthy: CableMask) {
    for i in 0..cmd.n_cables {
        if !cmd.tension_n[i].is_finite() {
            cmd.tension_n[i] = if in_mask(healthy, i) {
                bounds.lo_n[i]
            } else {
                0.0
            };
        }
        if !cmd.torque_nm[i].is_finite() {
            cmd.torque_nm[i] = 0.0;
        }
    }
}

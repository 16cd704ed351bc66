//! What the core writes every cycle: the command for the drive, the published status and the
//! diagnostics the flight recorder copies (estimate, residuals, events). All `Copy`.

use crate::params::MAX_CABLES;

/// Command mode on the wire (`TensionCommand.mode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CommandMode {
    /// The drive flies its own controller; tensions are advisory (zero).
    #[default]
    Monitor,
    /// The drive applies the commanded tensions/torques (recovery in progress).
    Recovery,
    /// The drive applies the commanded holding tensions/torques.
    Hold,
    /// The drive performs its local stop; commanded tensions are the best hold available.
    SafeStop,
}

/// Supervisor mode (the state machine, `docs/safety.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mode {
    /// Not supervising; passes control to the drive. After a latched fault it holds position.
    #[default]
    Disarmed,
    /// Nominal flight under supervision: detection and readiness active.
    Monitor,
    /// Executing a recovery after the break of the named cable.
    Recovery(usize),
    /// At rest after the recovery of the named cable; holding.
    Hold(usize),
    /// Stale/invalid input, dead drive, second break or lost plan: ask for the local stop.
    SafeStop,
}

impl Mode {
    /// The command mode that goes on the wire for this supervisor mode.
    pub(crate) fn command_mode(self, hold_latched: bool) -> CommandMode {
        match self {
            Mode::Disarmed if hold_latched => CommandMode::Hold,
            Mode::Disarmed | Mode::Monitor => CommandMode::Monitor,
            Mode::Recovery(_) => CommandMode::Recovery,
            Mode::Hold(_) => CommandMode::Hold,
            Mode::SafeStop => CommandMode::SafeStop,
        }
    }

    /// Short name used in logs and summaries.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Disarmed => "Disarmed",
            Mode::Monitor => "Monitor",
            Mode::Recovery(_) => "Recovery",
            Mode::Hold(_) => "Hold",
            Mode::SafeStop => "SafeStop",
        }
    }

    /// The cable named by the mode, if any.
    pub fn cable(self) -> Option<usize> {
        match self {
            Mode::Recovery(i) | Mode::Hold(i) => Some(i),
            _ => None,
        }
    }
}

/// Which recovery branch is executing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PlanKind {
    /// No plan (nominal flight).
    #[default]
    None,
    /// Elliptical (periodic) trajectory, thesis chapter 5.
    Ellipse,
    /// Linear trajectory to a safe point, thesis chapter 4.
    Linear,
    /// Best braking then hold with feasible tensions (alarm raised).
    Fallback,
    /// Rigid-body platform still redundant after the failure (>= dof + 1 cables left): linear
    /// and angular velocity braked with the remaining cables inside their wrench-feasible set,
    /// then held at the nearest pose whose static wrench is feasible.
    RigidBrake,
}

impl PlanKind {
    /// Name as written in `summary.json` (`"ellipse"`, `"linear"`, `"fallback"`,
    /// `"rigid_brake"`, `"none"`).
    pub fn name(self) -> &'static str {
        match self {
            PlanKind::None => "none",
            PlanKind::Ellipse => "ellipse",
            PlanKind::Linear => "linear",
            PlanKind::Fallback => "fallback",
            PlanKind::RigidBrake => "rigid_brake",
        }
    }
}

/// The command for the drive (wire `TensionCommand`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// Command mode.
    pub mode: CommandMode,
    /// Sequence number of the sample this command answers (0 before the first sample).
    pub answers_seq: u64,
    /// Number of cables.
    pub n_cables: usize,
    /// Commanded cable tensions, N (finite; within bounds for healthy cables, 0 for broken ones).
    pub tension_n: [f64; MAX_CABLES],
    /// Feed-forward motor torques from the winch model T = I beta_dd + C beta_d + r tau (2.10), N m.
    pub torque_nm: [f64; MAX_CABLES],
}

impl Command {
    /// All-zero Monitor command.
    pub const ZERO: Command = Command {
        mode: CommandMode::Monitor,
        answers_seq: 0,
        n_cables: 0,
        tension_n: [0.0; MAX_CABLES],
        torque_nm: [0.0; MAX_CABLES],
    };
}

/// Counters kept by the core (monotonic over a daemon run). The one counters type of the
/// flight log (`/counters`), the run summary and the tool reports (serde, field names as
/// below).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct Counters {
    /// Cycles stepped.
    pub cycles: u64,
    /// Samples rejected as invalid (CRC, layout, config hash, non-finite, out of range, angle
    /// jump, time going backwards).
    pub invalid_samples: u64,
    /// Well-formed samples that arrived older than `max_sample_age_ns` (late delivery, e.g. the
    /// daemon's host descheduled it and the queued backlog aged): not used, and not counted as
    /// invalid (a late sample says nothing about the drive's data; the stale watchdog covers
    /// a drive whose samples are all late).
    pub late_samples: u64,
    /// Missing sequence numbers (sum of gap sizes).
    pub gaps: u64,
    /// Duplicate or old frames ignored.
    pub duplicates: u64,
    /// Cycles without a fresh valid sample.
    pub missed_samples: u64,
    /// New drive sessions seen after the first.
    pub session_changes: u64,
    /// Commands produced (one per cycle).
    pub commands_sent: u64,
    /// Deadline misses reported by the adapter (the core cannot see wall time): loop ticks
    /// serviced more than one period after they were due.
    pub deadline_misses: u64,
    /// Command or status frames the adapter failed to publish (reported by the adapter, like
    /// `deadline_misses`; the frame of that cycle is lost, the next cycle publishes anew).
    pub publish_failures: u64,
    /// Cycles of a rigid-body platform's applied command (recovery, hold, safe stop) whose
    /// required wrench was not feasible within the (degraded) tension bounds: its dynamic part
    /// was scaled back (`w_static + s (w - w_static)`, largest feasible `s` in [0, 1]).
    pub wrench_clamps: u64,
}

/// Per-cable readiness: if this cable broke now, would a recovery be feasible?
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Readiness {
    /// Number of entries used.
    pub n_cables: usize,
    /// Best branch available per cable if it broke now.
    pub branch: [PlanKind; MAX_CABLES],
    /// Static-hold tension margin with the remaining cables (fraction of the tension range,
    /// negative when the current point is outside the after-failure static workspace).
    pub hold_margin: [f64; MAX_CABLES],
    /// Ellipse v_f,max at the current point, m/s (NaN when not computed / not applicable).
    pub vf_max_m_s: [f64; MAX_CABLES],
    /// `true` when at least one cable has no recovery (warning raised).
    pub warn_unrecoverable: bool,
}

/// Published status (wire `SupervisorStatus`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Status {
    /// Current mode.
    pub mode: Mode,
    /// Cable named by the detector (first break).
    pub detected_cable: Option<usize>,
    /// Executing plan kind.
    pub plan_kind: PlanKind,
    /// Readiness monitor output.
    pub readiness: Readiness,
    /// Alarm raised (fallback engaged, unrecoverable state, fault).
    pub alarm: bool,
    /// The stale-sample watchdog has expired: no valid sample for more than
    /// `stale_cycles` periods (the wire's `ALARM_STALE_SAMPLES`).
    pub samples_stale: bool,
    /// Declared actuator fault that is not a cut (loss of effectiveness or torque bias,
    /// `crate::actuator`): the guard stays in `Monitor` with the alarm raised.
    pub actuator_fault: Option<crate::actuator::ActuatorFault>,
}

/// Platform state estimate.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Estimate {
    /// `true` when the estimate comes from a valid sample this cycle.
    pub fresh: bool,
    /// Position in the world frame, m.
    pub position_m: [f64; 3],
    /// Velocity in the world frame, m/s.
    pub velocity_m_s: [f64; 3],
    /// Orientation of the platform frame in the world frame as a rotation vector
    /// (axis x angle), rad: `[0, 0, theta]` for a planar rigid body, zero for point masses.
    pub orientation_rad: [f64; 3],
    /// Angular velocity of the platform in the world frame, rad/s (zero for point masses).
    pub angular_rate_rad_s: [f64; 3],
    /// RMS length residual of the full FK fit, m.
    pub fk_residual_m: f64,
}

/// Per-cable detector residuals of this cycle.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Residuals {
    /// Number of entries used.
    pub n_cables: usize,
    /// Cable tension estimated from the winch model (2.10) with the measured torque and rates, N.
    pub tension_est_n: [f64; MAX_CABLES],
    /// Length-rate residual against the leave-one-out velocity estimate, m/s.
    pub rate_residual_m_s: [f64; MAX_CABLES],
    /// RMS leave-one-out FK residual with cable i excluded, m (NaN when not redundant enough).
    pub loo_residual_m: [f64; MAX_CABLES],
    /// Debounce counters.
    pub votes: [u32; MAX_CABLES],
}

/// Event flags raised this cycle (for the recorder's mode-change / alarm channel).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Events {
    /// The mode changed this cycle (from `previous_mode`).
    pub mode_changed: bool,
    /// Mode before this cycle.
    pub previous_mode: Mode,
    /// A break was declared this cycle.
    pub break_detected: Option<usize>,
    /// A plan was selected this cycle.
    pub plan_selected: bool,
    /// Why the sample was rejected this cycle, if it was.
    pub rejection: Option<crate::validate::Rejection>,
    /// Why the recovery of this cycle's plan selection was chosen (what each planner of the
    /// chain ellipse -> linear -> fallback answered). Set by the core's plan selection when
    /// `plan_selected`; [`Selection::NOT_RECORDED`] on every other cycle.
    pub selection: Selection,
}

/// What the ellipse planner answered at a plan selection (`Copy`, so the record stays
/// fixed-size).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum EllipseOutcome {
    /// Not recorded by the core.
    #[default]
    NotRecorded,
    /// No elliptic planner exists for this cable (no landing region / not applicable).
    Absent,
    /// The planner's status (`Feasible`: a verified plan was returned and selected).
    Answered(recovery_ellipse::PlanStatus),
    /// The planner reported `Feasible` without a plan (a planner defect): not flown.
    FeasibleWithoutPlan,
    /// The elliptic strategy is point-mass only: not applicable to a rigid-body platform.
    NotApplicable,
    /// Not tried: the linear landing flow, which comes first on planar suspended robots left
    /// with n = dof cables, was selected.
    NotTried,
}

impl EllipseOutcome {
    /// Name as logged (snake case; the planner's own status names).
    pub fn name(self) -> &'static str {
        match self {
            Self::NotRecorded => "not_recorded",
            Self::Absent => "absent",
            Self::Answered(s) => s.name(),
            Self::FeasibleWithoutPlan => "feasible_without_plan",
            Self::NotApplicable => "not_applicable",
            Self::NotTried => "not_tried",
        }
    }
}

/// What the linear strategy answered at a plan selection.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LinearOutcome {
    /// Not recorded by the core.
    #[default]
    NotRecorded,
    /// Not tried (the ellipse was selected first).
    NotTried,
    /// No linear branch for this cable: the failure leaves no residual static workspace
    /// (or no spare cable for the linear braking step).
    Absent,
    /// The linear branch was selected.
    Selected,
    /// The linear strategy is point-mass only: not applicable to a rigid-body platform.
    NotApplicable,
    /// A linear branch exists but the break-cycle prediction of its flow refused the failure
    /// state (the reason): the fallback runs, with its alarm.
    Refused(LinearRefusal),
}

/// Why the linear branch refused a failure state (`crate::linear::LinearBranch::admit`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinearRefusal {
    /// The predicted flight (braking within the degraded tension bounds, the weight
    /// included) leaves the collision box, or comes closer to its walls than the admission
    /// margin (`crate::linear::ADMIT_CLEARANCE_FRACTION`), before it comes to rest.
    LeavesBox,
    /// The prediction does not come to rest inside the box within its horizon.
    NoRestWithinHorizon,
    /// The planner rejected the failure state (non-finite, platform on an anchor).
    StateRejected,
    /// The failure state, or the predicted flight, is faster than
    /// `crate::linear::ADMIT_SPEED_MAX_M_S`.
    TooFast,
}

impl LinearRefusal {
    /// Name as logged (snake case).
    pub fn name(self) -> &'static str {
        match self {
            Self::LeavesBox => "leaves_box",
            Self::NoRestWithinHorizon => "no_rest_within_horizon",
            Self::StateRejected => "state_rejected",
            Self::TooFast => "too_fast",
        }
    }
}

impl LinearOutcome {
    /// Name as logged (snake case).
    pub fn name(self) -> &'static str {
        match self {
            Self::NotRecorded => "not_recorded",
            Self::NotTried => "not_tried",
            Self::Absent => "absent",
            Self::Selected => "selected",
            Self::NotApplicable => "not_applicable",
            Self::Refused(LinearRefusal::LeavesBox) => "refused_leaves_box",
            Self::Refused(LinearRefusal::NoRestWithinHorizon) => "refused_no_rest_within_horizon",
            Self::Refused(LinearRefusal::StateRejected) => "refused_state_rejected",
            Self::Refused(LinearRefusal::TooFast) => "refused_too_fast",
        }
    }
}

/// What the rigid-body branch answered at a plan selection.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RigidOutcome {
    /// Not recorded by the core (also: a point-mass robot, where the branch does not exist).
    #[default]
    NotRecorded,
    /// Braking, then hold at the braking stop pose (statically feasible there).
    BrakeHoldAtStop,
    /// Braking, then hold at a pose of the offline hold-candidate table of the cable.
    BrakeHoldAtCandidate,
    /// Braking, then hold at a pose found by the on-line search (failure pose, safe points
    /// with the home orientation, poses around the failure pose).
    BrakeHoldAtSearched,
    /// Redundant after the failure, but no statically feasible hold pose was found: best
    /// braking, then the fallback (alarm).
    NoHoldPose,
    /// `dof` cables or fewer left: no static hold exists in general; best braking, then the
    /// fallback (alarm).
    TooFewCables,
}

impl RigidOutcome {
    /// Name as logged (snake case).
    pub fn name(self) -> &'static str {
        match self {
            Self::NotRecorded => "not_recorded",
            Self::BrakeHoldAtStop => "brake_hold_at_stop",
            Self::BrakeHoldAtCandidate => "brake_hold_at_candidate",
            Self::BrakeHoldAtSearched => "brake_hold_at_searched",
            Self::NoHoldPose => "no_hold_pose",
            Self::TooFewCables => "too_few_cables",
        }
    }
}

/// The planners' answers at a plan selection (fixed-size, `Copy`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Selection {
    /// Ellipse planner.
    pub ellipse: EllipseOutcome,
    /// Linear strategy.
    pub linear: LinearOutcome,
    /// Rigid-body branch (rigid-body platforms only; `NotRecorded` for point masses).
    pub rigid: RigidOutcome,
}

impl Selection {
    /// Nothing recorded.
    pub const NOT_RECORDED: Selection = Selection {
        ellipse: EllipseOutcome::NotRecorded,
        linear: LinearOutcome::NotRecorded,
        rigid: RigidOutcome::NotRecorded,
    };
}

/// Everything the core writes in one cycle.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CycleOutput {
    /// Command for the drive.
    pub command: Command,
    /// Published status.
    pub status: Status,
    /// State estimate.
    pub estimate: Estimate,
    /// Detector residuals.
    pub residuals: Residuals,
    /// Events of this cycle.
    pub events: Events,
    /// Counters after this cycle.
    pub counters: Counters,
    /// Reference position of the executing plan, m (NaN when none).
    pub reference_m: [f64; 3],
}

impl Default for Command {
    fn default() -> Self {
        Self::ZERO
    }
}

//! Flight-recorder records: one fixed-size `Copy` [`CycleRecord`] per cycle (the core's input,
//! the injected clock and the core's output), and their JSON encodings per MCAP channel.
//!
//! The `/input` channel stores every float of the sample as its IEEE-754 bit pattern (`u64`), so
//! NaN payloads, signed zeros and subnormals replay bit for bit (issue 8, deterministic replay).

use serde::{Deserialize, Serialize};

use supervisor::frame::{CycleInput, FrameCheck, OperatorRequest, Sample};
use supervisor::output::{CommandMode, CycleOutput, Mode, PlanKind};

/// The core's counters: the one counters type of the log, the summary and the tool reports.
pub use supervisor::output::Counters;
use supervisor::params::MAX_CABLES;
use supervisor::validate::Rejection;

/// One cycle as copied into the recorder queue (no heap data).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleRecord {
    /// Injected clock of the cycle, ns.
    pub now_ns: u64,
    /// Core input.
    pub input: CycleInput,
    /// Core output.
    pub output: CycleOutput,
}

/// `/input` message: everything needed to replay the cycle.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct InputMsg {
    /// Injected clock, ns.
    pub now_ns: u64,
    /// Whether a sample arrived.
    pub has_sample: bool,
    /// Transport check code (0 ok, 1 bad CRC, 2 bad version, 3 bad layout).
    pub frame_check: u8,
    /// Sample session id.
    pub session_id: u64,
    /// Sample sequence number.
    pub seq: u64,
    /// Sample drive timestamp, ns.
    pub t_mono_ns: u64,
    /// Sample config hash.
    pub config_hash: u64,
    /// Cable count.
    pub n_cables: usize,
    /// Angle bit patterns.
    pub angle_bits: Vec<u64>,
    /// Rate bit patterns.
    pub rate_bits: Vec<u64>,
    /// Tension bit patterns.
    pub tension_bits: Vec<u64>,
    /// Torque bit patterns.
    pub torque_bits: Vec<u64>,
    /// Operator request code (0 none, 1 arm, 2 rearm, 3 disarm).
    pub request: u8,
    /// Drive liveness.
    pub drive_alive: bool,
}

fn bits(a: &[f64; MAX_CABLES], n: usize) -> Vec<u64> {
    a[..n.min(MAX_CABLES)].iter().map(|v| v.to_bits()).collect()
}

fn unbits(v: &[u64]) -> [f64; MAX_CABLES] {
    let mut a = [0.0; MAX_CABLES];
    for (d, s) in a.iter_mut().zip(v) {
        *d = f64::from_bits(*s);
    }
    a
}

impl InputMsg {
    /// Encodes a cycle's input.
    pub fn from_input(now_ns: u64, input: &CycleInput) -> Self {
        let (s, chk) = input.sample.unwrap_or((Sample::ZERO, FrameCheck::Ok));
        let n = s.n_cables.min(MAX_CABLES);
        Self {
            now_ns,
            has_sample: input.sample.is_some(),
            frame_check: match chk {
                FrameCheck::Ok => 0,
                FrameCheck::BadCrc => 1,
                FrameCheck::BadVersion => 2,
                FrameCheck::BadLayout => 3,
            },
            session_id: s.session_id,
            seq: s.seq,
            t_mono_ns: s.t_mono_ns,
            config_hash: s.config_hash,
            n_cables: n,
            angle_bits: bits(&s.angle_rad, n),
            rate_bits: bits(&s.rate_rad_s, n),
            tension_bits: bits(&s.tension_n, n),
            torque_bits: bits(&s.torque_nm, n),
            request: match input.request {
                OperatorRequest::None => 0,
                OperatorRequest::Arm => 1,
                OperatorRequest::Rearm => 2,
                OperatorRequest::Disarm => 3,
            },
            drive_alive: input.drive_alive,
        }
    }

    /// Decodes back into the exact core input.
    pub fn to_input(&self) -> CycleInput {
        let sample = self.has_sample.then(|| {
            let mut s = Sample {
                session_id: self.session_id,
                seq: self.seq,
                t_mono_ns: self.t_mono_ns,
                config_hash: self.config_hash,
                n_cables: self.n_cables,
                ..Sample::ZERO
            };
            s.angle_rad = unbits(&self.angle_bits);
            s.rate_rad_s = unbits(&self.rate_bits);
            s.tension_n = unbits(&self.tension_bits);
            s.torque_nm = unbits(&self.torque_bits);
            let chk = match self.frame_check {
                0 => FrameCheck::Ok,
                1 => FrameCheck::BadCrc,
                2 => FrameCheck::BadVersion,
                _ => FrameCheck::BadLayout,
            };
            (s, chk)
        });
        CycleInput {
            sample,
            request: match self.request {
                1 => OperatorRequest::Arm,
                2 => OperatorRequest::Rearm,
                3 => OperatorRequest::Disarm,
                _ => OperatorRequest::None,
            },
            drive_alive: self.drive_alive,
        }
    }
}

/// Name of a command mode as logged.
pub fn command_mode_name(m: CommandMode) -> &'static str {
    match m {
        CommandMode::Monitor => "Monitor",
        CommandMode::Recovery => "Recovery",
        CommandMode::Hold => "Hold",
        CommandMode::SafeStop => "SafeStop",
    }
}

/// `/command` message (finite floats only, exact through JSON).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct CommandMsg {
    /// Injected clock, ns.
    pub now_ns: u64,
    /// Command mode name.
    pub mode: String,
    /// Supervisor mode name.
    pub supervisor_mode: String,
    /// Answered sample sequence.
    pub answers_seq: u64,
    /// Tensions, N.
    pub tension_n: Vec<f64>,
    /// Torques, N m.
    pub torque_nm: Vec<f64>,
    /// Why this cycle's sample was rejected (absent when accepted or no sample arrived).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rejection: Option<RejectionMsg>,
    /// Alarm bits this cycle's output raises by itself (`cdpr_wire::ALARM_*`:
    /// [`crate::wire::cycle_alarms`]; absent when 0). The daemon's status adds the bits it
    /// derives from its own state (stale, dead drive, new-session latch).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub alarm_flags: u32,
    /// On a plan-selection cycle: what each planner of the chain answered.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub selection: Option<SelectionMsg>,
}

#[allow(clippy::trivially_copy_pass_by_ref)]
fn is_zero(v: &u32) -> bool {
    *v == 0
}

/// A sample rejection as logged (SUP-REQ-002/003/005/021).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct RejectionMsg {
    /// Reason code: `bad_crc`, `bad_version`, `bad_layout`, `config_hash`, `cable_count`,
    /// `non_finite`, `out_of_range`, `duplicate_or_old`, `too_old`, `time_backwards`,
    /// `angle_jump`.
    pub reason: String,
    /// Cable named by the reason, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cable: Option<usize>,
}

/// The planners' answers at a plan selection as logged (SUP-REQ-008/023).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct SelectionMsg {
    /// Selected plan kind (`ellipse`, `linear`, `fallback`, `rigid_brake`).
    pub kind: String,
    /// Ellipse planner answer ([`supervisor::output::EllipseOutcome::name`]).
    pub ellipse: String,
    /// Linear strategy answer ([`supervisor::output::LinearOutcome::name`]).
    pub linear: String,
    /// Rigid-body branch answer ([`supervisor::output::RigidOutcome::name`];
    /// `not_recorded` for point masses).
    pub rigid: String,
}

/// Reason code and cable of a rejection (static names: nothing is built in the cycle).
pub fn rejection_name(r: Rejection) -> (&'static str, Option<usize>) {
    match r {
        Rejection::Frame(FrameCheck::BadCrc) => ("bad_crc", None),
        Rejection::Frame(FrameCheck::BadVersion) => ("bad_version", None),
        Rejection::Frame(FrameCheck::BadLayout | FrameCheck::Ok) => ("bad_layout", None),
        Rejection::ConfigHash => ("config_hash", None),
        Rejection::CableCount => ("cable_count", None),
        Rejection::NonFinite { cable } => ("non_finite", Some(cable)),
        Rejection::OutOfRange { cable } => ("out_of_range", Some(cable)),
        Rejection::DuplicateOrOld => ("duplicate_or_old", None),
        Rejection::TooOld => ("too_old", None),
        Rejection::TimeBackwards => ("time_backwards", None),
        Rejection::AngleJump { cable } => ("angle_jump", Some(cable)),
    }
}

/// `/estimate` message.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct EstimateMsg {
    /// Injected clock, ns.
    pub now_ns: u64,
    /// Drive timestamp of the last accepted sample, ns.
    pub sample_t_ns: u64,
    /// Fresh this cycle.
    pub fresh: bool,
    /// Position, world frame, m.
    pub position_m: [f64; 3],
    /// Velocity, world frame, m/s.
    pub velocity_m_s: [f64; 3],
    /// Orientation of the platform frame in the world frame as a rotation vector (axis x
    /// angle), rad: `[0, 0, theta]` for a planar rigid body, zero for a point mass.
    pub orientation_rad: [f64; 3],
    /// Angular velocity of the platform, world frame, rad/s (zero for a point mass).
    pub angular_rate_rad_s: [f64; 3],
    /// Plan reference position, m (null when none).
    pub reference_m: [Option<f64>; 3],
    /// FK residual, m (null when not computed).
    pub fk_residual_m: Option<f64>,
}

/// `/residuals` message.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ResidualsMsg {
    /// Injected clock, ns.
    pub now_ns: u64,
    /// Winch-model tension estimates, N.
    pub tension_est_n: Vec<Option<f64>>,
    /// Length-rate residuals, m/s.
    pub rate_residual_m_s: Vec<Option<f64>>,
    /// Leave-one-out residuals, m.
    pub loo_residual_m: Vec<Option<f64>>,
    /// Debounce counters.
    pub votes: Vec<u32>,
}

/// `/mode` message (on change).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ModeMsg {
    /// Injected clock, ns.
    pub now_ns: u64,
    /// Previous mode.
    pub from: String,
    /// New mode.
    pub to: String,
    /// Cable named by the new mode.
    pub cable: Option<usize>,
    /// Break declared this cycle.
    pub break_detected: Option<usize>,
}

/// `/plan` message (on selection).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct PlanMsg {
    /// Injected clock, ns.
    pub now_ns: u64,
    /// Plan kind name.
    pub kind: String,
    /// Failed cable.
    pub cable: Option<usize>,
    /// Failure position, world frame, m.
    pub failure_position_m: [f64; 3],
    /// Failure velocity, world frame, m/s.
    pub failure_velocity_m_s: [f64; 3],
    /// Failure orientation, rotation vector platform -> world, rad.
    pub failure_orientation_rad: [f64; 3],
    /// Failure angular velocity, world frame, rad/s.
    pub failure_angular_rate_rad_s: [f64; 3],
}

/// `/readiness` message.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ReadinessMsg {
    /// Injected clock, ns.
    pub now_ns: u64,
    /// Branch per cable if it broke now.
    pub branch: Vec<String>,
    /// Hold margin per cable.
    pub hold_margin: Vec<Option<f64>>,
    /// Ellipse v_f,max per cable, m/s.
    pub vf_max_m_s: Vec<Option<f64>>,
    /// Warning: some cable has no recovery.
    pub warn_unrecoverable: bool,
}

/// `/counters` message: the core's counters (every field of [`Counters`], flattened into the
/// message under their own names) and the recorder's. Dereferences to the core's counters.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
pub struct CountersMsg {
    /// Injected clock, ns.
    pub now_ns: u64,
    /// The core's counters of the cycle (`deadline_misses`, `publish_failures`: reported
    /// into the core by the daemon).
    #[serde(flatten)]
    pub core: Counters,
    /// Records dropped by the recorder queue before this one was queued (exact: counted by
    /// the single producer at push time).
    pub recorder_drops: u64,
    /// Index of this record among all pushed (dropped ones included): consecutive logged
    /// records differ by 1 + the drops between them.
    pub record_index: u64,
}

impl std::ops::Deref for CountersMsg {
    type Target = Counters;

    fn deref(&self) -> &Counters {
        &self.core
    }
}

impl CountersMsg {
    /// Encodes the counters of a cycle: record `index`, `drops` counted before it.
    pub fn from_output(now_ns: u64, o: &CycleOutput, drops: u64, index: u64) -> Self {
        Self {
            now_ns,
            core: o.counters,
            recorder_drops: drops,
            record_index: index,
        }
    }
}

impl EstimateMsg {
    /// Encodes the estimate of a cycle whose sample (if any) was taken at `sample_t_ns`.
    pub fn from_output(now_ns: u64, sample_t_ns: u64, o: &CycleOutput) -> Self {
        Self {
            now_ns,
            sample_t_ns,
            fresh: o.estimate.fresh,
            position_m: o.estimate.position_m,
            velocity_m_s: o.estimate.velocity_m_s,
            orientation_rad: o.estimate.orientation_rad,
            angular_rate_rad_s: o.estimate.angular_rate_rad_s,
            reference_m: o.reference_m.map(opt),
            fk_residual_m: opt(o.estimate.fk_residual_m),
        }
    }
}

impl ResidualsMsg {
    /// Encodes the detector evidence of a cycle.
    pub fn from_output(now_ns: u64, o: &CycleOutput) -> Self {
        let r = &o.residuals;
        let rn = r.n_cables.min(MAX_CABLES);
        Self {
            now_ns,
            tension_est_n: r.tension_est_n[..rn].iter().map(|v| opt(*v)).collect(),
            rate_residual_m_s: r.rate_residual_m_s[..rn].iter().map(|v| opt(*v)).collect(),
            loo_residual_m: r.loo_residual_m[..rn].iter().map(|v| opt(*v)).collect(),
            votes: r.votes[..rn].to_vec(),
        }
    }
}

impl ModeMsg {
    /// The mode change of a cycle, if any, after `last_mode` (updated).
    pub fn from_output(now_ns: u64, o: &CycleOutput, last_mode: &mut Mode) -> Option<Self> {
        if !(o.events.mode_changed || o.status.mode != *last_mode) {
            return None;
        }
        let m = Self {
            now_ns,
            from: mode_name(*last_mode),
            to: mode_name(o.status.mode),
            cable: o.status.mode.cable(),
            break_detected: o.events.break_detected,
        };
        *last_mode = o.status.mode;
        Some(m)
    }
}

impl PlanMsg {
    /// The plan selection of a cycle, if any.
    pub fn from_output(now_ns: u64, o: &CycleOutput) -> Option<Self> {
        o.events.plan_selected.then(|| Self {
            now_ns,
            kind: plan_name(o.status.plan_kind),
            cable: o.status.detected_cable,
            failure_position_m: o.estimate.position_m,
            failure_velocity_m_s: o.estimate.velocity_m_s,
            failure_orientation_rad: o.estimate.orientation_rad,
            failure_angular_rate_rad_s: o.estimate.angular_rate_rad_s,
        })
    }
}

impl ReadinessMsg {
    /// Encodes the readiness of a cycle.
    pub fn from_output(now_ns: u64, o: &CycleOutput) -> Self {
        let n = o.command.n_cables.min(MAX_CABLES);
        let rd = &o.status.readiness;
        let m = rd.n_cables.min(n.max(rd.n_cables)).min(MAX_CABLES);
        Self {
            now_ns,
            branch: rd.branch[..m].iter().map(|b| plan_name(*b)).collect(),
            hold_margin: rd.hold_margin[..m].iter().map(|v| opt(*v)).collect(),
            vf_max_m_s: rd.vf_max_m_s[..m].iter().map(|v| opt(*v)).collect(),
            warn_unrecoverable: rd.warn_unrecoverable,
        }
    }
}

/// Converts a float to a JSON-safe option (NaN/Inf -> null).
pub fn opt(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// Mode name helper.
pub fn mode_name(m: Mode) -> String {
    m.name().to_string()
}

/// Plan kind name helper.
pub fn plan_name(k: PlanKind) -> String {
    k.name().to_string()
}

impl CommandMsg {
    /// Encodes the command of a cycle.
    pub fn from_output(now_ns: u64, o: &CycleOutput) -> Self {
        let n = o.command.n_cables.min(MAX_CABLES);
        Self {
            now_ns,
            mode: command_mode_name(o.command.mode).to_string(),
            supervisor_mode: mode_name(o.status.mode),
            answers_seq: o.command.answers_seq,
            tension_n: o.command.tension_n[..n].to_vec(),
            torque_nm: o.command.torque_nm[..n].to_vec(),
            rejection: o.events.rejection.map(|r| {
                let (reason, cable) = rejection_name(r);
                RejectionMsg {
                    reason: reason.to_string(),
                    cable,
                }
            }),
            alarm_flags: crate::wire::cycle_alarms(o),
            selection: o.events.plan_selected.then(|| SelectionMsg {
                kind: plan_name(o.status.plan_kind),
                ellipse: o.events.selection.ellipse.name().to_string(),
                linear: o.events.selection.linear.name().to_string(),
                rigid: o.events.selection.rigid.name().to_string(),
            }),
        }
    }
}

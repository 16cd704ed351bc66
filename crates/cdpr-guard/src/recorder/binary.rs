//! Fixed little-endian binary encoding of a [`CycleRecord`] ([`CYCLE_RECORD_BYTES`] bytes), the
//! payload of a `cdpr_wire::RecordFrame` of content `Cycle` (daemon -> recorder process).
//!
//! Every field is written in declaration order: integers and `usize` as little-endian `u64`
//! (`u32` for the vote counters), floats as their IEEE-754 bit pattern (NaN payloads and signed
//! zeros survive), `bool` as one byte 0/1, enums as a one-byte code followed by their payload
//! (an absent payload is written as zeros, so the size is fixed). Destructuring is exhaustive:
//! a field added to the record does not compile until it is encoded here. Encoding never
//! allocates and never fails (the buffer is a fixed array of at least the encoded size);
//! decoding checks every code and returns a typed [`DecodeError`] naming the field.

use recovery_ellipse::PlanStatus;

use crate::record::CycleRecord;
use supervisor::frame::{CycleInput, FrameCheck, OperatorRequest, Sample};
use supervisor::output::{
    Command, CommandMode, Counters, CycleOutput, EllipseOutcome, Estimate, Events, LinearOutcome,
    LinearRefusal, Mode, PlanKind, Readiness, Residuals, RigidOutcome, Selection, Status,
};
use supervisor::params::MAX_CABLES;
use supervisor::validate::Rejection;
use supervisor::{ActuatorFault, ActuatorFaultClass};

/// Version of this encoding, the first two bytes of every encoded record.
pub const ENCODING_VERSION: u16 = 4;

const SAMPLE_BYTES: usize = 5 * 8 + 4 * 8 * MAX_CABLES;
const INPUT_BYTES: usize = 1 + SAMPLE_BYTES + 1 + 1 + 1;
const MODE_BYTES: usize = 1 + 8;
const OPT_USIZE_BYTES: usize = 1 + 8;
const COMMAND_BYTES: usize = 1 + 8 + 8 + 2 * 8 * MAX_CABLES;
const READINESS_BYTES: usize = 8 + MAX_CABLES + 2 * 8 * MAX_CABLES + 1;
/// Present flag, cable, class, factor, bias, declared seq, classified seq (optional).
const ACTUATOR_FAULT_BYTES: usize = 1 + 8 + 1 + 8 + 8 + 8 + 1 + 8;
const STATUS_BYTES: usize =
    MODE_BYTES + OPT_USIZE_BYTES + 1 + READINESS_BYTES + 1 + 1 + ACTUATOR_FAULT_BYTES;
const ESTIMATE_BYTES: usize = 1 + 4 * 3 * 8 + 8;
const RESIDUALS_BYTES: usize = 8 + 3 * 8 * MAX_CABLES + 4 * MAX_CABLES;
const REJECTION_BYTES: usize = 1 + 1 + 8;
const EVENTS_BYTES: usize = 1 + MODE_BYTES + OPT_USIZE_BYTES + 1 + REJECTION_BYTES + 2 + 1 + 1;
const COUNTERS_BYTES: usize = 11 * 8;
const OUTPUT_BYTES: usize = COMMAND_BYTES
    + STATUS_BYTES
    + ESTIMATE_BYTES
    + RESIDUALS_BYTES
    + EVENTS_BYTES
    + COUNTERS_BYTES
    + 3 * 8;

/// Encoded size of one record, bytes.
pub const CYCLE_RECORD_BYTES: usize = 2 + 8 + INPUT_BYTES + OUTPUT_BYTES;

const _: () = assert!(CYCLE_RECORD_BYTES <= cdpr_wire::RECORD_PAYLOAD_BYTES);

/// Why bytes did not decode into a [`CycleRecord`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum DecodeError {
    /// The buffer is not [`CYCLE_RECORD_BYTES`] long.
    #[error("cycle record of {got} bytes, expected {expected}")]
    Length {
        /// Bytes given.
        got: usize,
        /// Bytes expected.
        expected: usize,
    },
    /// The leading version is not [`ENCODING_VERSION`].
    #[error("cycle record encoding version {got}, this build reads {expected}")]
    Version {
        /// Version found.
        got: u16,
        /// Version understood.
        expected: u16,
    },
    /// A code (enum tag, bool) at byte `offset` is not defined for `field`.
    #[error("bad code {code} for {field} at byte {offset}")]
    Code {
        /// Field being decoded.
        field: &'static str,
        /// The code found.
        code: u8,
        /// Byte offset in the encoded record.
        offset: usize,
    },
}

struct Out<'a> {
    buf: &'a mut [u8],
    pos: usize,
}

impl Out<'_> {
    fn put<const N: usize>(&mut self, b: [u8; N]) {
        if let Some(dst) = self.buf.get_mut(self.pos..self.pos + N) {
            dst.copy_from_slice(&b);
        }
        self.pos += N;
    }
    fn u8(&mut self, v: u8) {
        self.put([v]);
    }
    fn b(&mut self, v: bool) {
        self.u8(u8::from(v));
    }
    fn u32(&mut self, v: u32) {
        self.put(v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.put(v.to_le_bytes());
    }
    fn us(&mut self, v: usize) {
        self.u64(v as u64);
    }
    fn f(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
    fn fs(&mut self, v: &[f64]) {
        for x in v {
            self.f(*x);
        }
    }
    fn opt_us(&mut self, v: Option<usize>) {
        self.b(v.is_some());
        self.us(v.unwrap_or(0));
    }
    fn mode(&mut self, m: Mode) {
        let (code, cable) = match m {
            Mode::Disarmed => (0, 0),
            Mode::Monitor => (1, 0),
            Mode::Recovery(i) => (2, i),
            Mode::Hold(i) => (3, i),
            Mode::SafeStop => (4, 0),
        };
        self.u8(code);
        self.us(cable);
    }
    fn plan(&mut self, k: PlanKind) {
        self.u8(match k {
            PlanKind::None => 0,
            PlanKind::Ellipse => 1,
            PlanKind::Linear => 2,
            PlanKind::Fallback => 3,
            PlanKind::RigidBrake => 4,
        });
    }
}

fn frame_check_code(c: FrameCheck) -> u8 {
    match c {
        FrameCheck::Ok => 0,
        FrameCheck::BadCrc => 1,
        FrameCheck::BadVersion => 2,
        FrameCheck::BadLayout => 3,
    }
}

/// Planner status codes in declaration order; 255 for a status this build does not know
/// (decoding refuses it).
fn plan_status_code(s: PlanStatus) -> u8 {
    match s {
        PlanStatus::Feasible => 0,
        PlanStatus::OutsideCollisionBox => 1,
        PlanStatus::SpeedTooHigh => 2,
        PlanStatus::NoLandingRegion => 3,
        PlanStatus::NoFiniteTime => 4,
        PlanStatus::VerificationFailed => 5,
        PlanStatus::TransitionFailed => 6,
        _ => 255,
    }
}

/// Encodes `rec` into `out[..CYCLE_RECORD_BYTES]`; returns [`CYCLE_RECORD_BYTES`].
/// Allocation free.
pub fn encode(rec: &CycleRecord, out: &mut [u8; cdpr_wire::RECORD_PAYLOAD_BYTES]) -> usize {
    let mut w = Out {
        buf: &mut out[..],
        pos: 0,
    };
    let CycleRecord {
        now_ns,
        input,
        output,
    } = rec;
    w.put(ENCODING_VERSION.to_le_bytes());
    w.u64(*now_ns);
    encode_input(&mut w, input);
    encode_output(&mut w, output);
    CYCLE_RECORD_BYTES
}

fn encode_input(w: &mut Out<'_>, input: &CycleInput) {
    let CycleInput {
        sample,
        request,
        drive_alive,
    } = input;
    let (s, chk) = sample.unwrap_or((Sample::ZERO, FrameCheck::Ok));
    let Sample {
        session_id,
        seq,
        t_mono_ns,
        config_hash,
        n_cables,
        angle_rad,
        rate_rad_s,
        tension_n,
        torque_nm,
    } = s;
    w.b(sample.is_some());
    w.u64(session_id);
    w.u64(seq);
    w.u64(t_mono_ns);
    w.u64(config_hash);
    w.us(n_cables);
    w.fs(&angle_rad);
    w.fs(&rate_rad_s);
    w.fs(&tension_n);
    w.fs(&torque_nm);
    w.u8(frame_check_code(chk));
    w.u8(match request {
        OperatorRequest::None => 0,
        OperatorRequest::Arm => 1,
        OperatorRequest::Rearm => 2,
        OperatorRequest::Disarm => 3,
    });
    w.b(*drive_alive);
}

fn encode_output(w: &mut Out<'_>, o: &CycleOutput) {
    let CycleOutput {
        command,
        status,
        estimate,
        residuals,
        events,
        counters,
        reference_m,
    } = o;
    let Command {
        mode,
        answers_seq,
        n_cables,
        tension_n,
        torque_nm,
    } = command;
    w.u8(match mode {
        CommandMode::Monitor => 0,
        CommandMode::Recovery => 1,
        CommandMode::Hold => 2,
        CommandMode::SafeStop => 3,
    });
    w.u64(*answers_seq);
    w.us(*n_cables);
    w.fs(tension_n);
    w.fs(torque_nm);
    let Status {
        mode,
        detected_cable,
        plan_kind,
        readiness,
        alarm,
        samples_stale,
        actuator_fault,
    } = status;
    w.mode(*mode);
    w.opt_us(*detected_cable);
    w.plan(*plan_kind);
    let Readiness {
        n_cables,
        branch,
        hold_margin,
        vf_max_m_s,
        warn_unrecoverable,
    } = readiness;
    w.us(*n_cables);
    for b in branch {
        w.plan(*b);
    }
    w.fs(hold_margin);
    w.fs(vf_max_m_s);
    w.b(*warn_unrecoverable);
    w.b(*alarm);
    w.b(*samples_stale);
    let af = actuator_fault.unwrap_or_default();
    w.b(actuator_fault.is_some());
    w.us(af.cable);
    w.u8(match af.class {
        ActuatorFaultClass::Undecided => 0,
        ActuatorFaultClass::Effectiveness => 1,
        ActuatorFaultClass::Bias => 2,
    });
    w.f(af.factor);
    w.f(af.bias_nm);
    w.u64(af.declared_seq);
    w.b(af.classified_seq.is_some());
    w.u64(af.classified_seq.unwrap_or(0));
    let Estimate {
        fresh,
        position_m,
        velocity_m_s,
        orientation_rad,
        angular_rate_rad_s,
        fk_residual_m,
    } = estimate;
    w.b(*fresh);
    w.fs(position_m);
    w.fs(velocity_m_s);
    w.fs(orientation_rad);
    w.fs(angular_rate_rad_s);
    w.f(*fk_residual_m);
    let Residuals {
        n_cables,
        tension_est_n,
        rate_residual_m_s,
        loo_residual_m,
        votes,
    } = residuals;
    w.us(*n_cables);
    w.fs(tension_est_n);
    w.fs(rate_residual_m_s);
    w.fs(loo_residual_m);
    for v in votes {
        w.u32(*v);
    }
    encode_events(w, events);
    let Counters {
        cycles,
        invalid_samples,
        late_samples,
        gaps,
        duplicates,
        missed_samples,
        session_changes,
        commands_sent,
        deadline_misses,
        publish_failures,
        wrench_clamps,
    } = counters;
    for c in [
        cycles,
        invalid_samples,
        late_samples,
        gaps,
        duplicates,
        missed_samples,
        session_changes,
        commands_sent,
        deadline_misses,
        publish_failures,
        wrench_clamps,
    ] {
        w.u64(*c);
    }
    w.fs(reference_m);
}

fn encode_events(w: &mut Out<'_>, e: &Events) {
    let Events {
        mode_changed,
        previous_mode,
        break_detected,
        plan_selected,
        rejection,
        selection,
    } = e;
    w.b(*mode_changed);
    w.mode(*previous_mode);
    w.opt_us(*break_detected);
    w.b(*plan_selected);
    let (tag, chk, cable) = match rejection {
        None => (0, 0, 0),
        Some(Rejection::Frame(c)) => (1, frame_check_code(*c), 0),
        Some(Rejection::ConfigHash) => (2, 0, 0),
        Some(Rejection::CableCount) => (3, 0, 0),
        Some(Rejection::NonFinite { cable }) => (4, 0, *cable),
        Some(Rejection::OutOfRange { cable }) => (5, 0, *cable),
        Some(Rejection::DuplicateOrOld) => (6, 0, 0),
        Some(Rejection::TooOld) => (7, 0, 0),
        Some(Rejection::TimeBackwards) => (8, 0, 0),
        Some(Rejection::AngleJump { cable }) => (9, 0, *cable),
    };
    w.u8(tag);
    w.u8(chk);
    w.us(cable);
    let Selection {
        ellipse,
        linear,
        rigid,
    } = selection;
    let (tag, status) = match ellipse {
        EllipseOutcome::NotRecorded => (0, 0),
        EllipseOutcome::Absent => (1, 0),
        EllipseOutcome::Answered(s) => (2, plan_status_code(*s)),
        EllipseOutcome::FeasibleWithoutPlan => (3, 0),
        EllipseOutcome::NotApplicable => (4, 0),
        EllipseOutcome::NotTried => (5, 0),
    };
    w.u8(tag);
    w.u8(status);
    w.u8(match linear {
        LinearOutcome::NotRecorded => 0,
        LinearOutcome::NotTried => 1,
        LinearOutcome::Absent => 2,
        LinearOutcome::Selected => 3,
        LinearOutcome::NotApplicable => 4,
        LinearOutcome::Refused(LinearRefusal::LeavesBox) => 5,
        LinearOutcome::Refused(LinearRefusal::NoRestWithinHorizon) => 6,
        LinearOutcome::Refused(LinearRefusal::StateRejected) => 7,
        LinearOutcome::Refused(LinearRefusal::TooFast) => 8,
    });
    w.u8(match rigid {
        RigidOutcome::NotRecorded => 0,
        RigidOutcome::BrakeHoldAtStop => 1,
        RigidOutcome::BrakeHoldAtCandidate => 2,
        RigidOutcome::BrakeHoldAtSearched => 3,
        RigidOutcome::NoHoldPose => 4,
        RigidOutcome::TooFewCables => 5,
    });
}

struct In<'a> {
    buf: &'a [u8],
    pos: usize,
}

type R<T> = Result<T, DecodeError>;

impl In<'_> {
    fn take<const N: usize>(&mut self) -> [u8; N] {
        let mut out = [0u8; N];
        if let Some(src) = self.buf.get(self.pos..self.pos + N) {
            out.copy_from_slice(src);
        }
        self.pos += N;
        out
    }
    fn code(&mut self, field: &'static str, max: u8) -> R<u8> {
        let offset = self.pos;
        let [code] = self.take::<1>();
        if code > max {
            return Err(DecodeError::Code {
                field,
                code,
                offset,
            });
        }
        Ok(code)
    }
    fn b(&mut self, field: &'static str) -> R<bool> {
        Ok(self.code(field, 1)? == 1)
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take())
    }
    fn u64(&mut self) -> u64 {
        u64::from_le_bytes(self.take())
    }
    /// A `usize` written as `u64` (saturating on a 32-bit reader).
    fn us(&mut self) -> usize {
        usize::try_from(self.u64()).unwrap_or(usize::MAX)
    }
    fn f(&mut self) -> f64 {
        f64::from_bits(self.u64())
    }
    fn fs<const N: usize>(&mut self) -> [f64; N] {
        let mut a = [0.0; N];
        for x in &mut a {
            *x = self.f();
        }
        a
    }
    fn opt_us(&mut self, field: &'static str) -> R<Option<usize>> {
        let some = self.b(field)?;
        let v = self.us();
        Ok(some.then_some(v))
    }
    fn mode(&mut self, field: &'static str) -> R<Mode> {
        let code = self.code(field, 4)?;
        let cable = self.us();
        Ok(match code {
            0 => Mode::Disarmed,
            1 => Mode::Monitor,
            2 => Mode::Recovery(cable),
            3 => Mode::Hold(cable),
            _ => Mode::SafeStop,
        })
    }
    fn plan(&mut self, field: &'static str) -> R<PlanKind> {
        Ok(match self.code(field, 4)? {
            0 => PlanKind::None,
            1 => PlanKind::Ellipse,
            2 => PlanKind::Linear,
            3 => PlanKind::Fallback,
            _ => PlanKind::RigidBrake,
        })
    }
    fn frame_check(&mut self, field: &'static str) -> R<FrameCheck> {
        Ok(match self.code(field, 3)? {
            0 => FrameCheck::Ok,
            1 => FrameCheck::BadCrc,
            2 => FrameCheck::BadVersion,
            _ => FrameCheck::BadLayout,
        })
    }
}

/// Decodes exactly [`CYCLE_RECORD_BYTES`] bytes written by [`encode`].
///
/// # Errors
/// [`DecodeError`]: wrong length or version, or an undefined code (naming the field and
/// byte offset).
pub fn decode(bytes: &[u8]) -> Result<CycleRecord, DecodeError> {
    if bytes.len() != CYCLE_RECORD_BYTES {
        return Err(DecodeError::Length {
            got: bytes.len(),
            expected: CYCLE_RECORD_BYTES,
        });
    }
    let mut r = In { buf: bytes, pos: 0 };
    let version = u16::from_le_bytes(r.take());
    if version != ENCODING_VERSION {
        return Err(DecodeError::Version {
            got: version,
            expected: ENCODING_VERSION,
        });
    }
    let now_ns = r.u64();
    let input = decode_input(&mut r)?;
    let output = decode_output(&mut r)?;
    Ok(CycleRecord {
        now_ns,
        input,
        output,
    })
}

fn decode_input(r: &mut In<'_>) -> R<CycleInput> {
    let has_sample = r.b("input.sample")?;
    let s = Sample {
        session_id: r.u64(),
        seq: r.u64(),
        t_mono_ns: r.u64(),
        config_hash: r.u64(),
        n_cables: r.us(),
        angle_rad: r.fs(),
        rate_rad_s: r.fs(),
        tension_n: r.fs(),
        torque_nm: r.fs(),
    };
    let chk = r.frame_check("input.frame_check")?;
    let request = match r.code("input.request", 3)? {
        0 => OperatorRequest::None,
        1 => OperatorRequest::Arm,
        2 => OperatorRequest::Rearm,
        _ => OperatorRequest::Disarm,
    };
    Ok(CycleInput {
        sample: has_sample.then_some((s, chk)),
        request,
        drive_alive: r.b("input.drive_alive")?,
    })
}

fn decode_output(r: &mut In<'_>) -> R<CycleOutput> {
    let command = Command {
        mode: match r.code("command.mode", 3)? {
            0 => CommandMode::Monitor,
            1 => CommandMode::Recovery,
            2 => CommandMode::Hold,
            _ => CommandMode::SafeStop,
        },
        answers_seq: r.u64(),
        n_cables: r.us(),
        tension_n: r.fs(),
        torque_nm: r.fs(),
    };
    let mode = r.mode("status.mode")?;
    let detected_cable = r.opt_us("status.detected_cable")?;
    let plan_kind = r.plan("status.plan_kind")?;
    let n_cables = r.us();
    let mut branch = [PlanKind::None; MAX_CABLES];
    for b in &mut branch {
        *b = r.plan("status.readiness.branch")?;
    }
    let readiness = Readiness {
        n_cables,
        branch,
        hold_margin: r.fs(),
        vf_max_m_s: r.fs(),
        warn_unrecoverable: r.b("status.readiness.warn_unrecoverable")?,
    };
    let status = Status {
        mode,
        detected_cable,
        plan_kind,
        readiness,
        alarm: r.b("status.alarm")?,
        samples_stale: r.b("status.samples_stale")?,
        actuator_fault: {
            let some = r.b("status.actuator_fault")?;
            let cable = r.us();
            let class = match r.code("status.actuator_fault.class", 2)? {
                0 => ActuatorFaultClass::Undecided,
                1 => ActuatorFaultClass::Effectiveness,
                _ => ActuatorFaultClass::Bias,
            };
            let factor = r.f();
            let bias_nm = r.f();
            let declared_seq = r.u64();
            let classified = r.b("status.actuator_fault.classified_seq")?;
            let c = r.u64();
            some.then_some(ActuatorFault {
                cable,
                class,
                factor,
                bias_nm,
                declared_seq,
                classified_seq: classified.then_some(c),
            })
        },
    };
    let estimate = Estimate {
        fresh: r.b("estimate.fresh")?,
        position_m: r.fs(),
        velocity_m_s: r.fs(),
        orientation_rad: r.fs(),
        angular_rate_rad_s: r.fs(),
        fk_residual_m: r.f(),
    };
    let n_cables = r.us();
    let tension_est_n = r.fs();
    let rate_residual_m_s = r.fs();
    let loo_residual_m = r.fs();
    let mut votes = [0u32; MAX_CABLES];
    for v in &mut votes {
        *v = r.u32();
    }
    let residuals = Residuals {
        n_cables,
        tension_est_n,
        rate_residual_m_s,
        loo_residual_m,
        votes,
    };
    let events = decode_events(r)?;
    let counters = Counters {
        cycles: r.u64(),
        invalid_samples: r.u64(),
        late_samples: r.u64(),
        gaps: r.u64(),
        duplicates: r.u64(),
        missed_samples: r.u64(),
        session_changes: r.u64(),
        commands_sent: r.u64(),
        deadline_misses: r.u64(),
        publish_failures: r.u64(),
        wrench_clamps: r.u64(),
    };
    Ok(CycleOutput {
        command,
        status,
        estimate,
        residuals,
        events,
        counters,
        reference_m: r.fs(),
    })
}

fn decode_events(r: &mut In<'_>) -> R<Events> {
    let mode_changed = r.b("events.mode_changed")?;
    let previous_mode = r.mode("events.previous_mode")?;
    let break_detected = r.opt_us("events.break_detected")?;
    let plan_selected = r.b("events.plan_selected")?;
    let tag = r.code("events.rejection", 9)?;
    let chk = r.frame_check("events.rejection.frame")?;
    let cable = r.us();
    let rejection = match tag {
        0 => None,
        1 => Some(Rejection::Frame(chk)),
        2 => Some(Rejection::ConfigHash),
        3 => Some(Rejection::CableCount),
        4 => Some(Rejection::NonFinite { cable }),
        5 => Some(Rejection::OutOfRange { cable }),
        6 => Some(Rejection::DuplicateOrOld),
        7 => Some(Rejection::TooOld),
        8 => Some(Rejection::TimeBackwards),
        _ => Some(Rejection::AngleJump { cable }),
    };
    let tag = r.code("events.selection.ellipse", 5)?;
    let status = r.code("events.selection.ellipse.status", 6)?;
    let ellipse = match tag {
        0 => EllipseOutcome::NotRecorded,
        1 => EllipseOutcome::Absent,
        2 => EllipseOutcome::Answered(match status {
            0 => PlanStatus::Feasible,
            1 => PlanStatus::OutsideCollisionBox,
            2 => PlanStatus::SpeedTooHigh,
            3 => PlanStatus::NoLandingRegion,
            4 => PlanStatus::NoFiniteTime,
            5 => PlanStatus::VerificationFailed,
            _ => PlanStatus::TransitionFailed,
        }),
        3 => EllipseOutcome::FeasibleWithoutPlan,
        5 => EllipseOutcome::NotTried,
        _ => EllipseOutcome::NotApplicable,
    };
    let linear = match r.code("events.selection.linear", 8)? {
        0 => LinearOutcome::NotRecorded,
        1 => LinearOutcome::NotTried,
        2 => LinearOutcome::Absent,
        3 => LinearOutcome::Selected,
        5 => LinearOutcome::Refused(LinearRefusal::LeavesBox),
        6 => LinearOutcome::Refused(LinearRefusal::NoRestWithinHorizon),
        7 => LinearOutcome::Refused(LinearRefusal::StateRejected),
        8 => LinearOutcome::Refused(LinearRefusal::TooFast),
        _ => LinearOutcome::NotApplicable,
    };
    let rigid = match r.code("events.selection.rigid", 5)? {
        0 => RigidOutcome::NotRecorded,
        1 => RigidOutcome::BrakeHoldAtStop,
        2 => RigidOutcome::BrakeHoldAtCandidate,
        3 => RigidOutcome::BrakeHoldAtSearched,
        4 => RigidOutcome::NoHoldPose,
        _ => RigidOutcome::TooFewCables,
    };
    Ok(Events {
        mode_changed,
        previous_mode,
        break_detected,
        plan_selected,
        rejection,
        selection: Selection {
            ellipse,
            linear,
            rigid,
        },
    })
}

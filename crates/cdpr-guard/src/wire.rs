//! Adapter between the core's types and the `cdpr-wire` frames (decode -> [`Sample`] with a
//! [`FrameCheck`]; [`Command`] / [`Status`] -> sealed frames). Allocation-free.

use cdpr_wire::{
    ALARM_DRIVE_DEAD, ALARM_FALLBACK, ALARM_FOREIGN_SESSION, ALARM_INVALID_INPUT,
    ALARM_NO_RECOVERY, ALARM_STALE_SAMPLES, EncoderSample, Frame, FrameHeader, FrameKind,
    SupervisorMode, SupervisorStatus, TensionCommand, WireError,
};

use supervisor::frame::{FrameCheck, Sample};
use supervisor::output::{Command, CommandMode, CycleOutput, Estimate, Mode, PlanKind, Status};
use supervisor::params::MAX_CABLES;
use supervisor::validate::Rejection;

/// Decodes a received sample frame. Transport failures (version, kind, CRC, cable count)
/// become a [`FrameCheck`]; content problems (NaN, ranges, config hash) are left to the
/// core's validation stage so it can name the cable and count them.
pub fn decode_sample(f: &EncoderSample) -> (Sample, FrameCheck) {
    let check = match f.validate() {
        Ok(()) | Err(WireError::NonFinite { .. }) => FrameCheck::Ok,
        Err(WireError::Crc { .. }) => FrameCheck::BadCrc,
        Err(WireError::Version { .. } | WireError::Kind { .. }) => FrameCheck::BadVersion,
        Err(_) => FrameCheck::BadLayout,
    };
    let n = f.cables();
    let mut s = Sample {
        session_id: f.header.session_id,
        seq: f.header.seq,
        t_mono_ns: f.header.t_mono_ns,
        config_hash: f.header.config_hash,
        n_cables: f.n_cables as usize,
        ..Sample::ZERO
    };
    s.angle_rad[..n].copy_from_slice(&f.angle_rad[..n]);
    s.rate_rad_s[..n].copy_from_slice(&f.rate_rad_s[..n]);
    s.torque_nm[..n].copy_from_slice(&f.torque_nm[..n]);
    if f.tension_measured() {
        s.tension_n[..n].copy_from_slice(&f.tension_n[..n]);
    }
    (s, check)
}

fn wire_mode(m: CommandMode) -> cdpr_wire::CommandMode {
    match m {
        CommandMode::Monitor => cdpr_wire::CommandMode::Monitor,
        CommandMode::Recovery => cdpr_wire::CommandMode::Recovery,
        CommandMode::Hold => cdpr_wire::CommandMode::Hold,
        CommandMode::SafeStop => cdpr_wire::CommandMode::SafeStop,
    }
}

/// Encodes and seals a command frame.
pub fn encode_command(
    c: &Command,
    session_id: u64,
    seq: u64,
    t_mono_ns: u64,
    config_hash: u64,
) -> TensionCommand {
    let n = c.n_cables.min(MAX_CABLES);
    let mut f = TensionCommand::ZERO;
    f.header = FrameHeader::new(
        FrameKind::TensionCommand,
        session_id,
        seq,
        t_mono_ns,
        config_hash,
    );
    f.mode = wire_mode(c.mode) as u32;
    f.n_cables = n as u32;
    f.answers_seq = c.answers_seq;
    f.tension_n[..n].copy_from_slice(&c.tension_n[..n]);
    f.torque_nm[..n].copy_from_slice(&c.torque_nm[..n]);
    f.seal();
    f
}

fn wire_plan(k: PlanKind) -> cdpr_wire::PlanKind {
    match k {
        PlanKind::None => cdpr_wire::PlanKind::None,
        PlanKind::Ellipse => cdpr_wire::PlanKind::Ellipse,
        PlanKind::Linear => cdpr_wire::PlanKind::Linear,
        PlanKind::Fallback => cdpr_wire::PlanKind::Fallback,
        PlanKind::RigidBrake => cdpr_wire::PlanKind::RigidBrake,
    }
}

/// Alarm bits one cycle's output raises by itself (no state): `ALARM_INVALID_INPUT` when the
/// cycle's sample was rejected (a duplicate / old frame is ignored, not an alarm),
/// `ALARM_FOREIGN_SESSION` when it carried another robot's config hash (a foreign drive),
/// `ALARM_FALLBACK` while the fallback executes, `ALARM_NO_RECOVERY` when the readiness
/// monitor warns. Allocation-free. Recorded with every `/command` (SUP-REQ-021/023).
pub fn cycle_alarms(o: &CycleOutput) -> u32 {
    let mut a = 0;
    match o.events.rejection {
        None | Some(Rejection::DuplicateOrOld) => {}
        Some(Rejection::ConfigHash) => a |= ALARM_INVALID_INPUT | ALARM_FOREIGN_SESSION,
        Some(_) => a |= ALARM_INVALID_INPUT,
    }
    if o.status.plan_kind == PlanKind::Fallback {
        a |= ALARM_FALLBACK;
    }
    if o.status.readiness.warn_unrecoverable {
        a |= ALARM_NO_RECOVERY;
    }
    a
}

/// Daemon-side alarm state for the status frame: [`cycle_alarms`] plus a latched
/// `ALARM_FOREIGN_SESSION` (SUP-REQ-036).
///
/// Latch: set from the cycle the core accepts a sample of a new drive session (a restarted
/// or another drive; the core counts it in `Counters::session_changes`, the delta between
/// consecutive cycles is the event) and kept while the supervisor is not armed again
/// (Disarmed, SafeStop, a drive declared dead and alive again); cleared by the first cycle in
/// `Monitor` without a new session, i.e. by an explicit re-arm. One tracker lives for the whole
/// daemon run (it must see every cycle's counters); a restarted daemon starts unlatched.
/// `Copy`, allocation-free.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct AlarmTracker {
    session_changes: u64,
    foreign_latched: bool,
}

impl AlarmTracker {
    /// Updates the state with this cycle's output and returns the alarm bits to publish.
    pub fn update(&mut self, o: &CycleOutput) -> u32 {
        let new_session = o.counters.session_changes > self.session_changes;
        self.session_changes = o.counters.session_changes;
        if new_session {
            self.foreign_latched = true;
        } else if o.status.mode == Mode::Monitor {
            self.foreign_latched = false;
        }
        cycle_alarms(o)
            | if self.foreign_latched {
                ALARM_FOREIGN_SESSION
            } else {
                0
            }
    }
}

/// Header fields and the robot's cable count of one status frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StatusStamp {
    /// The guard's session id.
    pub session_id: u64,
    /// Frame sequence number.
    pub seq: u64,
    /// Send time, CLOCK_MONOTONIC ns.
    pub t_mono_ns: u64,
    /// The robot's config hash.
    pub config_hash: u64,
    /// The robot's cable count (the frame's `n_cables` in every mode).
    pub n_cables: usize,
}

/// Encodes and seals a status frame. Alarm bits: `extra_alarms` (the daemon passes
/// [`AlarmTracker::update`]), `ALARM_NO_RECOVERY` / `ALARM_FALLBACK` / `ALARM_STALE_SAMPLES`
/// from `st`, `ALARM_DRIVE_DEAD` from `drive_dead`. `n_cables` is the robot's cable count in
/// every mode; the per-cable readiness slots the core did not evaluate (e.g. while Disarmed)
/// stay 0 ("not evaluated") with a zero margin. The pose and twist are the core's estimate
/// (`est`: position, velocity, orientation as a rotation vector, angular rate, world frame);
/// a non-finite component (never by construction) goes out as 0 so the frame stays valid.
pub fn encode_status(
    st: &Status,
    est: &Estimate,
    counters: &supervisor::output::Counters,
    extra_alarms: u32,
    drive_dead: bool,
    stamp: &StatusStamp,
) -> SupervisorStatus {
    let mut f = SupervisorStatus::ZERO;
    f.header = FrameHeader::new(
        FrameKind::SupervisorStatus,
        stamp.session_id,
        stamp.seq,
        stamp.t_mono_ns,
        stamp.config_hash,
    );
    f.mode = match st.mode {
        Mode::Disarmed => SupervisorMode::Disarmed,
        Mode::Monitor => SupervisorMode::Monitor,
        Mode::Recovery(_) => SupervisorMode::Recovery,
        Mode::Hold(_) => SupervisorMode::Hold,
        Mode::SafeStop => SupervisorMode::SafeStop,
    } as u32;
    f.detected_cable = st.detected_cable.map_or(-1, |c| c as i32);
    f.plan_kind = wire_plan(st.plan_kind) as u32;
    let n = stamp.n_cables.min(MAX_CABLES);
    f.n_cables = n as u32;
    let mut ready = 0u32;
    for i in 0..st.readiness.n_cables.min(n) {
        let b = st.readiness.branch[i];
        if b != PlanKind::Fallback && b != PlanKind::None {
            ready |= 1 << i;
        }
        f.readiness_kind[i] = wire_plan(b) as u8;
        let m = st.readiness.hold_margin[i];
        f.margin[i] = if m.is_finite() { m } else { 0.0 };
    }
    f.ready_mask = ready;
    let mut alarm = extra_alarms;
    if st.readiness.warn_unrecoverable {
        alarm |= ALARM_NO_RECOVERY;
    }
    if st.plan_kind == PlanKind::Fallback {
        alarm |= ALARM_FALLBACK;
    }
    if st.samples_stale {
        alarm |= ALARM_STALE_SAMPLES;
    }
    if drive_dead {
        alarm |= ALARM_DRIVE_DEAD;
    }
    f.alarm_flags = alarm;
    f.invalid_samples = counters.invalid_samples;
    f.gaps = counters.gaps;
    f.duplicates = counters.duplicates;
    f.deadline_misses = counters.deadline_misses;
    f.commands_sent = counters.commands_sent;
    f.position_m = finite3(est.position_m);
    f.velocity_m_s = finite3(est.velocity_m_s);
    f.orientation_rad = finite3(est.orientation_rad);
    f.angular_rate_rad_s = finite3(est.angular_rate_rad_s);
    f.seal();
    f
}

fn finite3(v: [f64; 3]) -> [f64; 3] {
    v.map(|x| if x.is_finite() { x } else { 0.0 })
}

/// Decodes a command frame back (tests, replay tools).
pub fn decode_command(f: &TensionCommand) -> Option<Command> {
    f.validate().ok()?;
    let mode = match f.mode().ok()? {
        cdpr_wire::CommandMode::Monitor => CommandMode::Monitor,
        cdpr_wire::CommandMode::Recovery => CommandMode::Recovery,
        cdpr_wire::CommandMode::Hold => CommandMode::Hold,
        _ => CommandMode::SafeStop,
    };
    Some(Command {
        mode,
        answers_seq: f.answers_seq,
        n_cables: f.cables(),
        tension_n: f.tension_n,
        torque_nm: f.torque_nm,
    })
}

/// Inverse of [`encode_command`] into a wire command, used by in-process drives (lockstep).
pub fn to_wire_command(c: &Command, config_hash: u64) -> TensionCommand {
    encode_command(c, 1, c.answers_seq, 0, config_hash)
}

#[cfg(test)]
mod tests {
    use super::*;
    use supervisor::output::Counters;

    #[test]
    fn disarmed_status_carries_the_robots_cable_count() {
        // the core evaluates no readiness while Disarmed (readiness.n_cables = 0): the frame
        // still names the robot's 8 cables, passes check_robot for them, and marks every
        // slot "not evaluated"
        let o = out(Mode::Disarmed, None, 0);
        assert_eq!(o.status.readiness.n_cables, 0);
        let stamp = StatusStamp {
            session_id: 1,
            seq: 1,
            t_mono_ns: 5,
            config_hash: 0xabc,
            n_cables: 8,
        };
        let f = encode_status(&o.status, &o.estimate, &o.counters, 0, false, &stamp);
        assert_eq!(f.n_cables, 8);
        assert!(f.validate().is_ok());
        assert!(
            f.check_robot(0xabc, 8).is_ok(),
            "{:?}",
            f.check_robot(0xabc, 8)
        );
        assert!(f.check_robot(0xabc, 1).is_err());
        assert_eq!(f.readiness_kind, [0; MAX_CABLES]);
        assert_eq!(f.ready_mask, 0);
    }

    #[test]
    #[allow(clippy::float_cmp)] // exact: the values travel as bit patterns
    fn status_carries_the_pose_and_twist_estimate() {
        let mut o = out(Mode::Monitor, None, 0);
        o.estimate.position_m = [0.5, -1.25, 2.0];
        o.estimate.velocity_m_s = [0.1, 0.2, -0.3];
        o.estimate.orientation_rad = [0.05, -0.1, 0.7];
        o.estimate.angular_rate_rad_s = [-0.4, 0.0, 1.5];
        let stamp = StatusStamp {
            session_id: 2,
            seq: 3,
            t_mono_ns: 4,
            config_hash: 5,
            n_cables: 8,
        };
        let f = encode_status(&o.status, &o.estimate, &o.counters, 0, false, &stamp);
        assert!(f.validate().is_ok());
        // decoded from the byte image, not the struct
        let mut b = [0u8; SupervisorStatus::WIRE_SIZE];
        f.to_bytes(&mut b).unwrap();
        let back = SupervisorStatus::from_bytes(&b).unwrap();
        assert_eq!(back.position_m, [0.5, -1.25, 2.0]);
        assert_eq!(back.velocity_m_s, [0.1, 0.2, -0.3]);
        assert_eq!(back.orientation_rad, [0.05, -0.1, 0.7]);
        assert_eq!(back.angular_rate_rad_s, [-0.4, 0.0, 1.5]);
        // a non-finite component never makes the frame invalid
        o.estimate.angular_rate_rad_s[1] = f64::NAN;
        let f = encode_status(&o.status, &o.estimate, &o.counters, 0, false, &stamp);
        assert!(f.validate().is_ok());
        assert_eq!(f.angular_rate_rad_s, [-0.4, 0.0, 1.5]);
    }

    fn out(mode: Mode, rejection: Option<Rejection>, session_changes: u64) -> CycleOutput {
        let mut o = CycleOutput::default();
        o.status.mode = mode;
        o.events.rejection = rejection;
        o.counters = Counters {
            session_changes,
            ..Counters::default()
        };
        o
    }

    #[test]
    fn rejections_and_new_sessions_raise_their_alarm_bits() {
        // per cycle: a rejected sample is invalid input, a wrong hash is also foreign, a
        // duplicate is ignored silently
        let bad = out(
            Mode::Monitor,
            Some(Rejection::Frame(supervisor::frame::FrameCheck::BadCrc)),
            0,
        );
        assert_eq!(cycle_alarms(&bad), ALARM_INVALID_INPUT);
        let hash = out(Mode::Monitor, Some(Rejection::ConfigHash), 0);
        assert_eq!(
            cycle_alarms(&hash),
            ALARM_INVALID_INPUT | ALARM_FOREIGN_SESSION
        );
        assert_eq!(
            cycle_alarms(&out(Mode::Monitor, Some(Rejection::DuplicateOrOld), 0)),
            0
        );
        assert_eq!(cycle_alarms(&out(Mode::Monitor, None, 0)), 0);
        // the new-session alarm latches from the session change until the next Monitor
        let mut t = AlarmTracker::default();
        assert_eq!(t.update(&out(Mode::Monitor, None, 0)), 0);
        assert_eq!(
            t.update(&out(Mode::Disarmed, None, 1)),
            ALARM_FOREIGN_SESSION
        );
        assert_eq!(
            t.update(&out(Mode::Disarmed, None, 1)),
            ALARM_FOREIGN_SESSION
        );
        assert_eq!(
            t.update(&out(Mode::SafeStop, None, 1)),
            ALARM_FOREIGN_SESSION
        );
        assert_eq!(
            t.update(&out(Mode::Monitor, None, 1)),
            0,
            "cleared by a re-arm"
        );
        // and reaches the sealed status frame next to the stateful bits
        let mut o = out(Mode::Disarmed, None, 2);
        o.status.samples_stale = true;
        let a = t.update(&o);
        let stamp = StatusStamp {
            session_id: 7,
            seq: 1,
            t_mono_ns: 2,
            config_hash: 3,
            n_cables: 4,
        };
        let f = encode_status(&o.status, &o.estimate, &o.counters, a, false, &stamp);
        assert!(f.validate().is_ok());
        assert_eq!(f.alarm_flags, ALARM_FOREIGN_SESSION | ALARM_STALE_SAMPLES);
        let plain = encode_status(&o.status, &o.estimate, &o.counters, 0, true, &stamp);
        assert_eq!(plain.alarm_flags, ALARM_STALE_SAMPLES | ALARM_DRIVE_DEAD);
    }
}

//! Deterministic replay of a flight-recorder log (issue 8, SUP-REQ-013).
//!
//! [`replay_log`] reads a cdpr-guard MCAP, rebuilds the core exactly as the recording daemon
//! built it (robot parameters, safe points, `RecoveryPlanners::from_robot`, and the
//! [`SupervisorConfig`] written into the `supervisor_config` metadata entry), feeds every
//! recorded `/input` (raw IEEE-754 bits, injected clock `now_ns`) through
//! [`Supervisor::step`], re-encodes each cycle's outputs with the recorder's own message types
//! and compares them with the logged messages **byte for byte** (serde_json writes the
//! shortest round-trip decimal of an `f64`, so equal bytes means equal bits). Compared per
//! cycle: `/command` (modes, answered sequence, tensions, torques), `/estimate`, `/residuals`
//! (the detector's evidence), `/mode` (mode changes and the break declaration), `/plan` (the
//! recovery selected) and `/readiness`; at the end the core counters (everything except the
//! adapter-side `deadline_misses` and `recorder_drops`). The first mismatch is reported with its
//! cycle index and field.
//!
//! A log that lost records (recorder queue full, counted in `/counters.recorder_drops`) is
//! not replayable past the gap: the report says so ([`ReplayReport::contiguous`]). A rotated
//! run (segments, [`crate::recorder::segments`]) is replayed from its first segment's path
//! across every rotation as one sequence of cycles.
//! Off the real-time path (allocates).

use std::collections::BTreeMap;
use std::path::Path;

use crate::error::GuardError;
use crate::record::{
    CommandMsg, CountersMsg, EstimateMsg, InputMsg, ModeMsg, PlanMsg, ReadinessMsg, ResidualsMsg,
    mode_name, opt, plan_name,
};
use crate::recorder::segments::{META_SEGMENT, for_each_segment};
use supervisor::core::Supervisor;
use supervisor::output::{CycleOutput, Mode};
use supervisor::params::{MAX_CABLES, SupervisorConfig};
use supervisor::recovery::RecoveryPlanners;

/// Which logged message disagreed with the replay.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum MismatchField {
    /// `/command`: command mode.
    CommandMode,
    /// `/command`: supervisor mode.
    SupervisorMode,
    /// `/command`: answered sample sequence.
    AnswersSeq,
    /// `/command`: tension of the cable.
    Tension {
        /// Cable index.
        cable: usize,
    },
    /// `/command`: torque of the cable.
    Torque {
        /// Cable index.
        cable: usize,
    },
    /// `/command`: some other part (cable count, clock).
    Command,
    /// `/estimate`.
    Estimate,
    /// `/residuals` (detector evidence).
    Residuals,
    /// `/mode`: a mode change or break declaration present in one and not the other, or different.
    Mode,
    /// `/plan`: the recovery selection.
    Plan,
    /// `/readiness`.
    Readiness,
    /// Final counters (cycles, invalid, gaps, duplicates, sessions, commands).
    Counters,
}

/// The first disagreement between the log and the replay.
#[derive(Debug, Clone, PartialEq)]
pub struct Mismatch {
    /// 0-based index of the cycle in the log.
    pub cycle: usize,
    /// Injected clock of that cycle, ns.
    pub now_ns: u64,
    /// What differed.
    pub field: MismatchField,
    /// Logged message (JSON).
    pub logged: String,
    /// Replayed message (JSON).
    pub replayed: String,
}

/// Outcome of a replay.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayReport {
    /// Cycles replayed (complete cycles in the log).
    pub cycles: usize,
    /// Cycles with at least one mismatching message (0 = bit-for-bit reproduction).
    pub mismatched_cycles: usize,
    /// The first mismatch, if any.
    pub first_mismatch: Option<Mismatch>,
    /// Breaks declared in the replay (`/mode.break_detected`).
    pub breaks: usize,
    /// Mode changes in the replay.
    pub mode_changes: usize,
    /// Plans selected in the replay.
    pub plans: usize,
    /// Final mode of the replay.
    pub final_mode: Mode,
    /// `true` when the log holds every cycle from the first (no recorder drop, no gap).
    pub contiguous: bool,
    /// Records the recorder reported dropped (last `/counters`).
    pub recorder_drops: u64,
    /// The tuning the core was rebuilt with.
    pub config: SupervisorConfig,
}

impl ReplayReport {
    /// `true` when every compared message matched and the log is contiguous.
    pub fn is_exact(&self) -> bool {
        self.mismatched_cycles == 0 && self.contiguous && self.cycles > 0
    }
}

fn cfg_err(message: String) -> GuardError {
    GuardError::Config {
        path: "mcap metadata supervisor_config".into(),
        message,
    }
}

/// Parses the `supervisor_config` metadata entry: the `Debug` rendering of a
/// [`SupervisorConfig`] (`SupervisorConfig { cycle_ns: 1000000, ... }`; Rust prints floats as
/// their shortest round-trip decimal, so the values are exact). Every field must be present
/// and known.
///
/// # Errors
/// [`GuardError::Config`] naming the missing, unknown or unparsable field.
pub fn config_from_debug(text: &str) -> Result<SupervisorConfig, GuardError> {
    let body = text
        .trim()
        .strip_prefix("SupervisorConfig")
        .and_then(|s| s.trim().strip_prefix('{'))
        .and_then(|s| s.trim().strip_suffix('}'))
        .ok_or_else(|| cfg_err(format!("not a SupervisorConfig: {text:?}")))?;
    let mut kv = BTreeMap::new();
    for part in body.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let (k, v) = part
            .split_once(':')
            .ok_or_else(|| cfg_err(format!("bad entry {part:?}")))?;
        kv.insert(k.trim().to_string(), v.trim().to_string());
    }
    let mut c = SupervisorConfig::default();
    let mut take_u64 = |k: &str, dst: &mut u64| -> Result<(), GuardError> {
        let v = kv
            .remove(k)
            .ok_or_else(|| cfg_err(format!("field `{k}` missing")))?;
        *dst = v
            .parse()
            .map_err(|e| cfg_err(format!("field `{k}` = {v:?}: {e}")))?;
        Ok(())
    };
    take_u64("cycle_ns", &mut c.cycle_ns)?;
    take_u64("max_sample_age_ns", &mut c.max_sample_age_ns)?;
    let mut u32s = [
        ("stale_cycles", c.stale_cycles),
        ("invalid_limit", c.invalid_limit),
        ("debounce_cycles", c.debounce_cycles),
        ("recovery_debounce_cycles", c.recovery_debounce_cycles),
        ("rest_cycles", c.rest_cycles),
    ];
    for (k, dst) in &mut u32s {
        let mut v = 0u64;
        take_u64(k, &mut v)?;
        *dst = u32::try_from(v).map_err(|e| cfg_err(format!("field `{k}`: {e}")))?;
    }
    let mut f64s = [
        ("slack_fraction", c.slack_fraction),
        ("slack_floor_n", c.slack_floor_n),
        ("noise_factor", c.noise_factor),
        ("loo_residual_m", c.loo_residual_m),
        ("max_rate_rad_s", c.max_rate_rad_s),
        ("max_torque_nm", c.max_torque_nm),
        ("kp_per_s2", c.kp_per_s2),
        ("kd_per_s", c.kd_per_s),
        ("rest_speed_m_s", c.rest_speed_m_s),
        ("brake_time_constant_s", c.brake_time_constant_s),
        ("degraded_margin", c.degraded_margin),
    ];
    for (k, dst) in &mut f64s {
        let v = kv
            .remove(*k)
            .ok_or_else(|| cfg_err(format!("field `{k}` missing")))?;
        *dst = v
            .parse()
            .map_err(|e| cfg_err(format!("field `{k}` = {v:?}: {e}")))?;
    }
    if let Some(k) = kv.keys().next() {
        return Err(cfg_err(format!(
            "field `{k}` unknown to the replayer (update replay::config_from_debug)"
        )));
    }
    [
        c.stale_cycles,
        c.invalid_limit,
        c.debounce_cycles,
        c.recovery_debounce_cycles,
        c.rest_cycles,
    ] = u32s.map(|(_, v)| v);
    [
        c.slack_fraction,
        c.slack_floor_n,
        c.noise_factor,
        c.loo_residual_m,
        c.max_rate_rad_s,
        c.max_torque_nm,
        c.kp_per_s2,
        c.kd_per_s,
        c.rest_speed_m_s,
        c.brake_time_constant_s,
        c.degraded_margin,
    ] = f64s.map(|(_, v)| v);
    Ok(c)
}

/// Replays `path` for `robot` with the tuning recorded in the log's metadata.
///
/// # Errors
/// I/O / MCAP / JSON errors reading the log; [`GuardError::Config`] when the metadata
/// lacks a parsable `supervisor_config` or its `config_hash` is not `robot`'s.
pub fn replay_log(path: &Path, robot: &cdpr_model::Robot) -> Result<ReplayReport, GuardError> {
    let log = read_raw(path)?;
    let text = log
        .meta
        .get("supervisor_config")
        .ok_or_else(|| cfg_err("entry missing".into()))?;
    let cfg = config_from_debug(text)?;
    replay_contents(&log, robot, cfg)
}

/// Replays `path` for `robot` with an explicit tuning `cfg` (ignores the metadata's).
///
/// # Errors
/// As [`replay_log`].
pub fn replay_log_with_config(
    path: &Path,
    robot: &cdpr_model::Robot,
    cfg: SupervisorConfig,
) -> Result<ReplayReport, GuardError> {
    let log = read_raw(path)?;
    replay_contents(&log, robot, cfg)
}

/// One cycle as logged: the parsed input and the raw JSON of each output message.
#[derive(Debug, Default)]
struct RawCycle {
    input: Option<InputMsg>,
    msgs: [Option<Vec<u8>>; 7],
    counters: Option<CountersMsg>,
}

#[derive(Debug, Default)]
struct RawLog {
    meta: BTreeMap<String, String>,
    cycles: Vec<RawCycle>,
}

// index into RawCycle::msgs
const COMMAND: usize = 0;
const ESTIMATE: usize = 1;
const RESIDUALS: usize = 2;
const MODE: usize = 3;
const PLAN: usize = 4;
const READINESS: usize = 5;

fn json<T: for<'de> serde::Deserialize<'de>>(data: &[u8]) -> Result<T, GuardError> {
    serde_json::from_slice(data).map_err(|source| GuardError::Json {
        context: "decode log message",
        source,
    })
}

fn to_json<T: serde::Serialize>(t: &T) -> Result<Vec<u8>, GuardError> {
    serde_json::to_vec(t).map_err(|source| GuardError::Json {
        context: "encode replayed message",
        source,
    })
}

/// Reads the log at `path`: one file, or every segment of a rotated run from the first, in
/// order ([`crate::recorder::segments::for_each_segment`]).
fn read_raw(path: &Path) -> Result<RawLog, GuardError> {
    let mut out = RawLog::default();
    for_each_segment(path, |_, bytes, _| read_raw_segment(bytes, &mut out))?;
    // a crash can cut the last cycle short: keep complete cycles only (counters come last)
    while out.cycles.last().is_some_and(|c| c.counters.is_none()) {
        out.cycles.pop();
    }
    Ok(out)
}

/// Appends one segment's metadata and cycles (a cycle never spans two files).
fn read_raw_segment(bytes: &[u8], out: &mut RawLog) -> Result<(), GuardError> {
    let mcap_err = |source| GuardError::Mcap {
        action: "open",
        source,
    };
    for rec in mcap::read::LinearReader::new(bytes).map_err(mcap_err)? {
        match rec {
            Ok(mcap::records::Record::Metadata(m)) if m.name != META_SEGMENT => {
                out.meta.extend(m.metadata);
            }
            Ok(_) => {}
            Err(_) => break, // truncated tail of a crashed recording
        }
    }
    let mut cur: Option<RawCycle> = None;
    for msg in mcap::MessageStream::new(bytes).map_err(mcap_err)? {
        let Ok(msg) = msg else { break };
        let slot = match msg.channel.topic.as_str() {
            "/input" => {
                out.cycles.extend(cur.take());
                cur = Some(RawCycle {
                    input: Some(json(&msg.data)?),
                    ..RawCycle::default()
                });
                continue;
            }
            "/counters" => {
                if let Some(c) = cur.as_mut() {
                    c.counters = Some(json(&msg.data)?);
                }
                continue;
            }
            "/command" => COMMAND,
            "/estimate" => ESTIMATE,
            "/residuals" => RESIDUALS,
            "/mode" => MODE,
            "/plan" => PLAN,
            "/readiness" => READINESS,
            _ => continue,
        };
        if let Some(c) = cur.as_mut() {
            c.msgs[slot] = Some(msg.data.into_owned());
        }
    }
    out.cycles.extend(cur);
    Ok(())
}

/// Encodes the replayed cycle exactly as the recorder does (`recorder.rs`, `Writer::cycle`).
fn encode(
    now_ns: u64,
    input: &InputMsg,
    o: &CycleOutput,
    last_mode: &mut Mode,
) -> Result<[Option<Vec<u8>>; 6], GuardError> {
    let t = now_ns;
    let n = o.command.n_cables.min(MAX_CABLES);
    let mut m: [Option<Vec<u8>>; 6] = Default::default();
    m[COMMAND] = Some(to_json(&CommandMsg::from_output(t, o))?);
    m[ESTIMATE] = Some(to_json(&EstimateMsg {
        now_ns: t,
        sample_t_ns: if input.has_sample { input.t_mono_ns } else { 0 },
        fresh: o.estimate.fresh,
        position_m: o.estimate.position_m,
        velocity_m_s: o.estimate.velocity_m_s,
        reference_m: o.reference_m.map(opt),
        fk_residual_m: opt(o.estimate.fk_residual_m),
    })?);
    let r = &o.residuals;
    let rn = r.n_cables.min(MAX_CABLES);
    m[RESIDUALS] = Some(to_json(&ResidualsMsg {
        now_ns: t,
        tension_est_n: r.tension_est_n[..rn].iter().map(|v| opt(*v)).collect(),
        rate_residual_m_s: r.rate_residual_m_s[..rn].iter().map(|v| opt(*v)).collect(),
        loo_residual_m: r.loo_residual_m[..rn].iter().map(|v| opt(*v)).collect(),
        votes: r.votes[..rn].to_vec(),
    })?);
    if o.events.mode_changed || o.status.mode != *last_mode {
        m[MODE] = Some(to_json(&ModeMsg {
            now_ns: t,
            from: mode_name(*last_mode),
            to: mode_name(o.status.mode),
            cable: o.status.mode.cable(),
            break_detected: o.events.break_detected,
        })?);
        *last_mode = o.status.mode;
    }
    if o.events.plan_selected {
        m[PLAN] = Some(to_json(&PlanMsg {
            now_ns: t,
            kind: plan_name(o.status.plan_kind),
            cable: o.status.detected_cable,
            failure_position_m: o.estimate.position_m,
            failure_velocity_m_s: o.estimate.velocity_m_s,
        })?);
    }
    let rd = &o.status.readiness;
    let k = rd.n_cables.min(n.max(rd.n_cables)).min(MAX_CABLES);
    m[READINESS] = Some(to_json(&ReadinessMsg {
        now_ns: t,
        branch: rd.branch[..k].iter().map(|b| plan_name(*b)).collect(),
        hold_margin: rd.hold_margin[..k].iter().map(|v| opt(*v)).collect(),
        vf_max_m_s: rd.vf_max_m_s[..k].iter().map(|v| opt(*v)).collect(),
        warn_unrecoverable: rd.warn_unrecoverable,
    })?);
    Ok(m)
}

/// Names the differing part of two `/command` messages.
fn command_field(logged: &[u8], replayed: &[u8]) -> MismatchField {
    let (Ok(a), Ok(b)) = (json::<CommandMsg>(logged), json::<CommandMsg>(replayed)) else {
        return MismatchField::Command;
    };
    if a.mode != b.mode {
        return MismatchField::CommandMode;
    }
    if a.supervisor_mode != b.supervisor_mode {
        return MismatchField::SupervisorMode;
    }
    if a.answers_seq != b.answers_seq {
        return MismatchField::AnswersSeq;
    }
    let differs = |x: &[f64], y: &[f64]| {
        (0..x.len().max(y.len()))
            .find(|&i| x.get(i).map(|v| v.to_bits()) != y.get(i).map(|v| v.to_bits()))
    };
    if let Some(cable) = differs(&a.tension_n, &b.tension_n) {
        return MismatchField::Tension { cable };
    }
    if let Some(cable) = differs(&a.torque_nm, &b.torque_nm) {
        return MismatchField::Torque { cable };
    }
    MismatchField::Command
}

fn replay_contents(
    log: &RawLog,
    robot: &cdpr_model::Robot,
    cfg: SupervisorConfig,
) -> Result<ReplayReport, GuardError> {
    if let Some(h) = log.meta.get("config_hash") {
        let want = format!("{:016x}", robot.config_hash());
        if *h != want {
            return Err(GuardError::Config {
                path: "mcap metadata config_hash".into(),
                message: format!("log recorded for robot hash {h}, replaying with {want}"),
            });
        }
    }
    let (_, safe) = supervisor::model::params_from_robot(robot)?;
    let mut sup = Supervisor::new(robot, cfg, &safe, RecoveryPlanners::from_robot(robot))?;
    let mut out = CycleOutput::default();
    let mut last_mode = Mode::Disarmed;
    let mut rep = ReplayReport {
        cycles: 0,
        mismatched_cycles: 0,
        first_mismatch: None,
        breaks: 0,
        mode_changes: 0,
        plans: 0,
        final_mode: Mode::Disarmed,
        contiguous: true,
        recorder_drops: 0,
        config: cfg,
    };
    let fields = [
        (COMMAND, MismatchField::Command),
        (ESTIMATE, MismatchField::Estimate),
        (RESIDUALS, MismatchField::Residuals),
        (MODE, MismatchField::Mode),
        (PLAN, MismatchField::Plan),
        (READINESS, MismatchField::Readiness),
    ];
    for (k, c) in log.cycles.iter().enumerate() {
        let (Some(input), Some(counters)) = (&c.input, &c.counters) else {
            continue;
        };
        // the recorder's cycle counter must run 1, 2, 3, ... (a dropped record breaks it)
        if counters.cycles != k as u64 + 1 {
            rep.contiguous = false;
        }
        rep.recorder_drops = counters.recorder_drops;
        sup.step(&input.to_input(), input.now_ns, &mut out);
        rep.cycles += 1;
        let mine = encode(input.now_ns, input, &out, &mut last_mode)?;
        if out.events.break_detected.is_some() && mine[MODE].is_some() {
            rep.breaks += 1;
        }
        rep.mode_changes += usize::from(mine[MODE].is_some());
        rep.plans += usize::from(mine[PLAN].is_some());
        let mut bad = None;
        for (slot, field) in fields {
            if c.msgs[slot] != mine[slot] {
                let logged = c.msgs[slot].clone().unwrap_or_default();
                let replayed = mine[slot].clone().unwrap_or_default();
                let field = if slot == COMMAND {
                    command_field(&logged, &replayed)
                } else {
                    field
                };
                bad = Some(Mismatch {
                    cycle: k,
                    now_ns: input.now_ns,
                    field,
                    logged: String::from_utf8_lossy(&logged).into_owned(),
                    replayed: String::from_utf8_lossy(&replayed).into_owned(),
                });
                break;
            }
        }
        if bad.is_none() {
            let o = &out.counters;
            let same = o.cycles == counters.cycles
                && o.invalid_samples == counters.invalid_samples
                && o.late_samples == counters.late_samples
                && o.gaps == counters.gaps
                && o.duplicates == counters.duplicates
                && o.commands_sent == counters.commands_sent
                && o.session_changes == counters.session_changes;
            if !same {
                bad = Some(Mismatch {
                    cycle: k,
                    now_ns: input.now_ns,
                    field: MismatchField::Counters,
                    logged: format!("{counters:?}"),
                    replayed: format!("{o:?}"),
                });
            }
        }
        if let Some(m) = bad {
            rep.mismatched_cycles += 1;
            rep.first_mismatch.get_or_insert(m);
        }
    }
    rep.final_mode = sup.mode();
    Ok(rep)
}

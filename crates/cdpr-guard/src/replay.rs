//! Deterministic replay of a flight-recorder log (issue 8, SUP-REQ-013).
//!
//! [`replay_log`] reads a cdpr-guard MCAP, rebuilds the core exactly as the recording daemon
//! built it (robot parameters, safe points, `RecoveryPlanners::from_robot` with the hold-pose
//! tables of the run's `hold_tables_dir` when it had any, and the
//! [`SupervisorConfig`] written as JSON into the `supervisor_config` metadata entry,
//! [`recorded_config`]), feeds every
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
use crate::log::reader::{Cycle, Run, decode, read_run};
use crate::log::{Channel, LOG_FORMAT, META_LOG_FORMAT, META_SUPERVISOR_CONFIG, log_format};
use crate::record::{
    CommandMsg, CountersMsg, EstimateMsg, InputMsg, ModeMsg, PlanMsg, ReadinessMsg, ResidualsMsg,
};
use supervisor::core::Supervisor;
use supervisor::output::{Counters, CycleOutput, Mode};
use supervisor::params::SupervisorConfig;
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

/// The tuning recorded in merged run metadata: the `supervisor_config` entry, a
/// [`SupervisorConfig`] as JSON (serde field names; every field required, none unknown).
///
/// # Errors
/// [`GuardError::LogFormat`] when the entry is missing, when the log is of format 1 (the
/// entry is the Rust `Debug` text of the tuning: written before the JSON schema, not
/// readable by this replayer), of an older format than [`LOG_FORMAT`] (format 2: no
/// rigid-body pose and twist), of a newer one, or not the JSON of a [`SupervisorConfig`].
pub fn recorded_config(meta: &BTreeMap<String, String>) -> Result<SupervisorConfig, GuardError> {
    let what = META_SUPERVISOR_CONFIG;
    let text = meta.get(what).ok_or_else(|| GuardError::LogFormat {
        what,
        message: "entry missing from the run metadata".into(),
    })?;
    let format = log_format(meta)?;
    if format < 2 || text.trim_start().starts_with("SupervisorConfig") {
        return Err(GuardError::LogFormat {
            what,
            message: format!(
                "log format {format} stores the tuning as Rust Debug text, which this replayer \
                 (log format {LOG_FORMAT}, JSON) does not read: re-record the run, or replay it \
                 with replay_log_with_config and the tuning it was recorded with"
            ),
        });
    }
    if format < LOG_FORMAT {
        return Err(GuardError::LogFormat {
            what: META_LOG_FORMAT,
            message: format!(
                "log format {format} is older than this replayer's {LOG_FORMAT}{}",
                crate::log::old_format_note(format)
            ),
        });
    }
    if format > LOG_FORMAT {
        return Err(GuardError::LogFormat {
            what: META_LOG_FORMAT,
            message: format!("log format {format} is newer than this replayer's {LOG_FORMAT}"),
        });
    }
    serde_json::from_str(text).map_err(|e| GuardError::LogFormat {
        what,
        message: format!("not a SupervisorConfig as JSON: {e}"),
    })
}

/// Replays `path` for `robot` with the tuning recorded in the log's metadata.
///
/// # Errors
/// I/O / MCAP / JSON errors reading the log; [`GuardError::LogFormat`] when the metadata
/// lacks a readable `supervisor_config` ([`recorded_config`]); [`GuardError::Config`] when
/// its `config_hash` is not `robot`'s or its `hold_tables_dir` folder is gone;
/// [`GuardError::HoldTable`] when a table there is stale for `robot`.
pub fn replay_log(path: &Path, robot: &cdpr_model::Robot) -> Result<ReplayReport, GuardError> {
    let run = read_run(path)?;
    let cfg = recorded_config(&run.meta)?;
    replay_contents(&run, robot, cfg)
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
    let run = read_run(path)?;
    crate::log::check_format(&run.meta)?;
    replay_contents(&run, robot, cfg)
}

/// Run-metadata key of the hold-table folder a daemon was built with (written by
/// [`crate::setup::note_hold_tables`]); the replay loads the same tables.
pub const META_HOLD_TABLES_DIR: &str = "hold_tables_dir";

/// The output channels compared per cycle, with the mismatch each reports.
const COMPARED: [(Channel, MismatchField); 6] = [
    (Channel::Command, MismatchField::Command),
    (Channel::Estimate, MismatchField::Estimate),
    (Channel::Residuals, MismatchField::Residuals),
    (Channel::Mode, MismatchField::Mode),
    (Channel::Plan, MismatchField::Plan),
    (Channel::Readiness, MismatchField::Readiness),
];

fn to_json<T: serde::Serialize>(t: &T) -> Result<Vec<u8>, GuardError> {
    serde_json::to_vec(t).map_err(|source| GuardError::Json {
        context: "encode replayed message",
        source,
    })
}

/// Encodes the replayed cycle with the recorder's own encoders (`recorder.rs`,
/// `Writer::cycle`), in [`COMPARED`] order.
fn encode(
    input: &InputMsg,
    o: &CycleOutput,
    last_mode: &mut Mode,
) -> Result<[Option<Vec<u8>>; 6], GuardError> {
    let t = input.now_ns;
    let sample_t = if input.has_sample { input.t_mono_ns } else { 0 };
    Ok([
        Some(to_json(&CommandMsg::from_output(t, o))?),
        Some(to_json(&EstimateMsg::from_output(t, sample_t, o))?),
        Some(to_json(&ResidualsMsg::from_output(t, o))?),
        ModeMsg::from_output(t, o, last_mode)
            .map(|m| to_json(&m))
            .transpose()?,
        PlanMsg::from_output(t, o)
            .map(|m| to_json(&m))
            .transpose()?,
        Some(to_json(&ReadinessMsg::from_output(t, o))?),
    ])
}

/// Names the differing part of two `/command` messages.
fn command_field(logged: &[u8], replayed: &[u8]) -> MismatchField {
    let (Ok(a), Ok(b)) = (decode::<CommandMsg>(logged), decode::<CommandMsg>(replayed)) else {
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
    run: &Run,
    robot: &cdpr_model::Robot,
    cfg: SupervisorConfig,
) -> Result<ReplayReport, GuardError> {
    if let Some(h) = run.meta.get("config_hash") {
        let want = format!("{:016x}", robot.config_hash());
        if *h != want {
            return Err(GuardError::Config {
                path: "mcap metadata config_hash".into(),
                message: format!("log recorded for robot hash {h}, replaying with {want}"),
            });
        }
    }
    let (_, safe) = supervisor::model::params_from_robot(robot)?;
    let mut planners = RecoveryPlanners::from_robot(robot);
    // the hold-pose tables the daemon was built with (`--hold-tables`): the same candidates,
    // or the hold-pose choice of a rigid-body run is not repeated
    if let Some(dir) = run.meta.get(META_HOLD_TABLES_DIR) {
        let dir = Path::new(dir);
        if !dir.is_dir() {
            return Err(GuardError::Config {
                path: dir.display().to_string(),
                message: "the hold-table folder the run was recorded with is not there: the \
                          replay needs the same tables (run metadata hold_tables_dir)"
                    .into(),
            });
        }
        crate::setup::load_hold_tables(robot, dir, &mut planners)?;
    }
    let mut sup = Supervisor::new(robot, cfg, &safe, planners)?;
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
    // a crash can cut the last cycle short: complete cycles only (counters come last)
    let complete = run
        .cycles
        .iter()
        .rposition(Cycle::is_complete)
        .map_or(0, |k| k + 1);
    for (k, c) in run.cycles[..complete].iter().enumerate() {
        let (Some(input), Some(counters)) = (
            c.decode::<InputMsg>(Channel::Input)?,
            c.decode::<CountersMsg>(Channel::Counters)?,
        ) else {
            continue;
        };
        // the recorder's cycle counter must run 1, 2, 3, ... (a dropped record breaks it)
        if counters.cycles != k as u64 + 1 {
            rep.contiguous = false;
        }
        rep.recorder_drops = counters.recorder_drops;
        sup.step(&input.to_input(), input.now_ns, &mut out);
        rep.cycles += 1;
        let mine = encode(&input, &out, &mut last_mode)?;
        let mode_msg = mine[3].is_some();
        if out.events.break_detected.is_some() && mode_msg {
            rep.breaks += 1;
        }
        rep.mode_changes += usize::from(mode_msg);
        rep.plans += usize::from(mine[4].is_some());
        let mut bad = None;
        for ((ch, field), replayed) in COMPARED.iter().zip(&mine) {
            let logged = c.raw(*ch);
            if logged != replayed.as_deref() {
                let logged = logged.unwrap_or_default();
                let replayed = replayed.as_deref().unwrap_or_default();
                let field = if *ch == Channel::Command {
                    command_field(logged, replayed)
                } else {
                    *field
                };
                bad = Some(Mismatch {
                    cycle: k,
                    now_ns: input.now_ns,
                    field,
                    logged: String::from_utf8_lossy(logged).into_owned(),
                    replayed: String::from_utf8_lossy(replayed).into_owned(),
                });
                break;
            }
        }
        if bad.is_none() {
            // the core's counters, except the adapter-side deadline misses and publish
            // failures (reported into the core by the daemon, not by the replayed inputs)
            let adapter_free = |x: &Counters| Counters {
                deadline_misses: 0,
                publish_failures: 0,
                ..*x
            };
            if adapter_free(&out.counters) != adapter_free(&counters.core) {
                bad = Some(Mismatch {
                    cycle: k,
                    now_ns: input.now_ns,
                    field: MismatchField::Counters,
                    logged: format!("{:?}", counters.core),
                    replayed: format!("{:?}", out.counters),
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

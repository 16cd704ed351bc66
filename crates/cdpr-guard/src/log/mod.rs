//! The flight-log schema, in one place: the channels ([`Channel`], one table of topic names,
//! per-cycle or event, and the JSON fields of each message), the log format version and the
//! run-metadata keys, the JSON schema written into each channel's MCAP schema record
//! ([`Channel::json_schema`]), and the one reader of a (possibly rotated, possibly
//! crash-truncated) log ([`reader`]) that the summary, replay and integrity check use.
//!
//! Python (`cdpr_guard.read_log`) follows the same definition: it takes the channel list and
//! each message's required fields from the schema records of the file it reads (written from
//! this table), so a field or channel added here reaches it without a Python edit, and a
//! message missing a required field is a `LogError` there.

use std::collections::BTreeMap;

use crate::error::GuardError;

pub mod reader;

/// Version of the flight-log format written into the run metadata ([`META_LOG_FORMAT`]):
/// 3 = format 2 plus the rigid-body pose and twist (`/estimate` `orientation_rad`,
/// `angular_rate_rad_s`; `/plan` `failure_orientation_rad`, `failure_angular_rate_rad_s`) and
/// the rigid-body core's counters and tuning. Format 2 = `supervisor_config` as JSON,
/// `/counters` carrying every core counter, JSON schemas listing each channel's fields.
/// Format 1 (no [`META_LOG_FORMAT`] entry) stored the tuning as Rust `Debug` text. Older
/// formats are refused by the readers and replay ([`GuardError::LogFormat`], naming the
/// format).
pub const LOG_FORMAT: u32 = 3;

/// Run-metadata key of the log format version ([`LOG_FORMAT`]).
pub const META_LOG_FORMAT: &str = "log_format";

/// Run-metadata key of the core's tuning (`SupervisorConfig` as JSON, serde field names).
pub const META_SUPERVISOR_CONFIG: &str = "supervisor_config";

/// A channel of the flight log. The discriminant is the channel's index in [`Channel::ALL`]
/// (and in every per-channel array of the recorder and the checks).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Channel {
    /// `/input`: everything needed to replay the cycle (`record::InputMsg`).
    Input = 0,
    /// `/command`: the command of the cycle (`record::CommandMsg`).
    Command = 1,
    /// `/estimate`: the state estimate (`record::EstimateMsg`).
    Estimate = 2,
    /// `/residuals`: the detector's evidence (`record::ResidualsMsg`).
    Residuals = 3,
    /// `/mode`: a mode change (event, `record::ModeMsg`).
    Mode = 4,
    /// `/plan`: a recovery plan selection (event, `record::PlanMsg`).
    Plan = 5,
    /// `/readiness`: the readiness monitor (`record::ReadinessMsg`).
    Readiness = 6,
    /// `/counters`: the core's counters and the recorder's (`record::CountersMsg`), last
    /// message of every cycle.
    Counters = 7,
}

/// Number of channels.
pub const N_CHANNELS: usize = 8;

/// What the log says about one channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChannelSpec {
    /// The channel.
    pub channel: Channel,
    /// MCAP topic.
    pub topic: &'static str,
    /// Written once per cycle (MCAP `sequence` = record index); otherwise an event channel
    /// numbering its own messages 1, 2, 3, ...
    pub per_cycle: bool,
    /// JSON fields every message carries.
    pub required: &'static [&'static str],
    /// JSON fields a message carries only when they apply.
    pub optional: &'static [&'static str],
}

/// The channel table: topic names, kinds and message fields (the fields are checked against
/// the serde encoding of the `record` message types by this module's tests).
pub const CHANNELS: [ChannelSpec; N_CHANNELS] = [
    ChannelSpec {
        channel: Channel::Input,
        topic: "/input",
        per_cycle: true,
        required: &[
            "now_ns",
            "has_sample",
            "frame_check",
            "session_id",
            "seq",
            "t_mono_ns",
            "config_hash",
            "n_cables",
            "angle_bits",
            "rate_bits",
            "tension_bits",
            "torque_bits",
            "request",
            "drive_alive",
        ],
        optional: &[],
    },
    ChannelSpec {
        channel: Channel::Command,
        topic: "/command",
        per_cycle: true,
        required: &[
            "now_ns",
            "mode",
            "supervisor_mode",
            "answers_seq",
            "tension_n",
            "torque_nm",
        ],
        optional: &["rejection", "alarm_flags", "selection"],
    },
    ChannelSpec {
        channel: Channel::Estimate,
        topic: "/estimate",
        per_cycle: true,
        required: &[
            "now_ns",
            "sample_t_ns",
            "fresh",
            "position_m",
            "velocity_m_s",
            "orientation_rad",
            "angular_rate_rad_s",
            "reference_m",
            "fk_residual_m",
        ],
        optional: &[],
    },
    ChannelSpec {
        channel: Channel::Residuals,
        topic: "/residuals",
        per_cycle: true,
        required: &[
            "now_ns",
            "tension_est_n",
            "rate_residual_m_s",
            "loo_residual_m",
            "votes",
        ],
        optional: &[],
    },
    ChannelSpec {
        channel: Channel::Mode,
        topic: "/mode",
        per_cycle: false,
        required: &["now_ns", "from", "to", "cable", "break_detected"],
        optional: &[],
    },
    ChannelSpec {
        channel: Channel::Plan,
        topic: "/plan",
        per_cycle: false,
        required: &[
            "now_ns",
            "kind",
            "cable",
            "failure_position_m",
            "failure_velocity_m_s",
            "failure_orientation_rad",
            "failure_angular_rate_rad_s",
        ],
        optional: &[],
    },
    ChannelSpec {
        channel: Channel::Readiness,
        topic: "/readiness",
        per_cycle: true,
        required: &[
            "now_ns",
            "branch",
            "hold_margin",
            "vf_max_m_s",
            "warn_unrecoverable",
        ],
        optional: &[],
    },
    ChannelSpec {
        channel: Channel::Counters,
        topic: "/counters",
        per_cycle: true,
        required: &[
            "now_ns",
            "cycles",
            "invalid_samples",
            "late_samples",
            "gaps",
            "duplicates",
            "missed_samples",
            "session_changes",
            "commands_sent",
            "deadline_misses",
            "publish_failures",
            "wrench_clamps",
            "recorder_drops",
            "record_index",
        ],
        optional: &[],
    },
];

impl Channel {
    /// Every channel, in index order (the order the recorder registers them).
    pub const ALL: [Channel; N_CHANNELS] = [
        Channel::Input,
        Channel::Command,
        Channel::Estimate,
        Channel::Residuals,
        Channel::Mode,
        Channel::Plan,
        Channel::Readiness,
        Channel::Counters,
    ];

    /// Index into [`Channel::ALL`] and [`CHANNELS`].
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The channel's row of [`CHANNELS`].
    pub const fn spec(self) -> &'static ChannelSpec {
        &CHANNELS[self as usize]
    }

    /// MCAP topic.
    pub const fn topic(self) -> &'static str {
        self.spec().topic
    }

    /// Written once per cycle (see [`ChannelSpec::per_cycle`]).
    pub const fn per_cycle(self) -> bool {
        self.spec().per_cycle
    }

    /// The channel of a topic, if it is one of the log's.
    pub fn from_topic(topic: &str) -> Option<Self> {
        CHANNELS
            .iter()
            .find(|c| c.topic == topic)
            .map(|c| c.channel)
    }

    /// MCAP schema name (`cdpr_guard.input`, ...).
    pub fn schema_name(self) -> String {
        format!("cdpr_guard.{}", self.topic().trim_start_matches('/'))
    }

    /// The JSON schema of the channel's messages (schema encoding `jsonschema`): an object
    /// with the table's fields as properties, the required ones listed in `required`.
    pub fn json_schema(self) -> String {
        let spec = self.spec();
        let props: serde_json::Map<String, serde_json::Value> = spec
            .required
            .iter()
            .chain(spec.optional)
            .map(|f| ((*f).to_string(), serde_json::json!({})))
            .collect();
        serde_json::json!({
            "$schema": "https://json-schema.org/draft/2020-12/schema",
            "title": self.schema_name(),
            "type": "object",
            "properties": props,
            "required": spec.required,
            "additionalProperties": true,
            "x-cdpr-guard": {
                "log_format": LOG_FORMAT,
                "per_cycle": spec.per_cycle,
            },
        })
        .to_string()
    }
}

/// Repository path (from the workspace root) of the schema listing ([`schema_listing`]),
/// checked against this table by the crate's tests and read by the Python tests.
pub const SCHEMA_LISTING_PATH: &str = "docs/flight-log-schema.json";

/// The whole schema as one JSON document: the log format and, per channel in index order,
/// topic, MCAP schema name, kind, required and optional fields and the JSON schema its
/// MCAP schema record carries. Committed as [`SCHEMA_LISTING_PATH`].
pub fn schema_listing() -> String {
    let channels: Vec<serde_json::Value> = Channel::ALL
        .iter()
        .map(|c| {
            let s = c.spec();
            let schema: serde_json::Value =
                serde_json::from_str(&c.json_schema()).unwrap_or(serde_json::Value::Null);
            serde_json::json!({
                "topic": s.topic,
                "schema_name": c.schema_name(),
                "per_cycle": s.per_cycle,
                "required": s.required,
                "optional": s.optional,
                "json_schema": schema,
            })
        })
        .collect();
    let doc = serde_json::json!({
        "log_format": LOG_FORMAT,
        "run_metadata": {
            "record": crate::recorder::META_RUN,
            "log_format_key": META_LOG_FORMAT,
            "supervisor_config_key": META_SUPERVISOR_CONFIG,
        },
        "channels": channels,
    });
    let mut text = serde_json::to_string_pretty(&doc).unwrap_or_default();
    text.push('\n');
    text
}

/// The [`META_SUPERVISOR_CONFIG`] entry of `cfg`: its JSON (serde field names).
/// serde_json does not fail on a struct of numbers; should it ever, the entry names the cause
/// and replay rejects it as not a `SupervisorConfig` ([`GuardError::LogFormat`]).
pub fn config_json(cfg: &supervisor::SupervisorConfig) -> String {
    serde_json::to_string(cfg).unwrap_or_else(|e| format!("unserializable SupervisorConfig: {e}"))
}

/// The log format of merged run metadata: [`META_LOG_FORMAT`] parsed, 1 when absent.
///
/// # Errors
/// [`GuardError::LogFormat`] when the entry is present but not a number.
pub fn log_format(meta: &BTreeMap<String, String>) -> Result<u32, GuardError> {
    match meta.get(META_LOG_FORMAT) {
        None => Ok(1),
        Some(v) => v.parse().map_err(|_| GuardError::LogFormat {
            what: META_LOG_FORMAT,
            message: format!("not a format number: {v:?}"),
        }),
    }
}

/// Checks that merged run metadata is of this reader's format: when the run record was read
/// (it carries [`crate::recorder::META_START_NS`]; a file cut before it has none), its
/// [`META_LOG_FORMAT`] must be [`LOG_FORMAT`].
///
/// # Errors
/// [`GuardError::LogFormat`] naming the format found.
pub fn check_format(meta: &BTreeMap<String, String>) -> Result<(), GuardError> {
    if !meta.contains_key(crate::recorder::META_START_NS) {
        return Ok(());
    }
    let found = log_format(meta)?;
    if found == LOG_FORMAT {
        return Ok(());
    }
    Err(GuardError::LogFormat {
        what: META_LOG_FORMAT,
        message: format!(
            "log format {found}, this reader reads format {LOG_FORMAT} only{}",
            old_format_note(found)
        ),
    })
}

/// What a log of an older `format` lacks (empty for this and newer formats).
pub fn old_format_note(format: u32) -> &'static str {
    match format {
        0 | 1 => {
            " (format 1: written before the JSON schema, tuning as Rust Debug text, \
             /counters without missed_samples; re-record the run)"
        }
        2 => {
            " (format 2: /estimate and /plan without the orientation and angular rate of \
             rigid-body platforms, the tuning and /counters without the rigid-body core's \
             fields; re-record the run)"
        }
        _ => "",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::{
        CommandMsg, CountersMsg, EstimateMsg, InputMsg, ModeMsg, PlanMsg, ReadinessMsg,
        RejectionMsg, ResidualsMsg, SelectionMsg,
    };

    fn keys<T: serde::Serialize>(t: &T) -> Vec<String> {
        match serde_json::to_value(t).unwrap() {
            serde_json::Value::Object(m) => m.keys().cloned().collect(),
            v => panic!("not an object: {v}"),
        }
    }

    fn table_keys(c: Channel) -> Vec<String> {
        let s = c.spec();
        let mut v: Vec<String> = s
            .required
            .iter()
            .chain(s.optional)
            .map(|f| (*f).to_string())
            .collect();
        v.sort();
        v
    }

    /// The table lists exactly the fields serde writes (every optional field present).
    #[test]
    fn table_matches_the_message_types() {
        let cmd = CommandMsg {
            now_ns: 1,
            mode: "Monitor".into(),
            supervisor_mode: "Armed".into(),
            answers_seq: 1,
            tension_n: vec![1.0],
            torque_nm: vec![1.0],
            rejection: Some(RejectionMsg {
                reason: "bad_crc".into(),
                cable: None,
            }),
            alarm_flags: 1,
            selection: Some(SelectionMsg {
                kind: "ellipse".into(),
                ellipse: "ok".into(),
                linear: "ok".into(),
                rigid: "ok".into(),
            }),
        };
        let input = InputMsg::from_input(
            1,
            &supervisor::frame::CycleInput {
                sample: None,
                request: supervisor::frame::OperatorRequest::None,
                drive_alive: true,
            },
        );
        let est = EstimateMsg {
            now_ns: 0,
            sample_t_ns: 0,
            fresh: true,
            position_m: [0.0; 3],
            velocity_m_s: [0.0; 3],
            orientation_rad: [0.0; 3],
            angular_rate_rad_s: [0.0; 3],
            reference_m: [None; 3],
            fk_residual_m: None,
        };
        let res = ResidualsMsg {
            now_ns: 0,
            tension_est_n: vec![],
            rate_residual_m_s: vec![],
            loo_residual_m: vec![],
            votes: vec![],
        };
        let mode = ModeMsg {
            now_ns: 0,
            from: "a".into(),
            to: "b".into(),
            cable: None,
            break_detected: None,
        };
        let plan = PlanMsg {
            now_ns: 0,
            kind: "linear".into(),
            cable: None,
            failure_position_m: [0.0; 3],
            failure_velocity_m_s: [0.0; 3],
            failure_orientation_rad: [0.0; 3],
            failure_angular_rate_rad_s: [0.0; 3],
        };
        let rd = ReadinessMsg {
            now_ns: 0,
            branch: vec![],
            hold_margin: vec![],
            vf_max_m_s: vec![],
            warn_unrecoverable: false,
        };
        let got = [
            (Channel::Input, keys(&input)),
            (Channel::Command, keys(&cmd)),
            (Channel::Estimate, keys(&est)),
            (Channel::Residuals, keys(&res)),
            (Channel::Mode, keys(&mode)),
            (Channel::Plan, keys(&plan)),
            (Channel::Readiness, keys(&rd)),
            (Channel::Counters, keys(&CountersMsg::default())),
        ];
        for (c, mut k) in got {
            k.sort();
            assert_eq!(k, table_keys(c), "{}", c.topic());
        }
        // a message without its optional fields still has every required one
        let bare = CommandMsg {
            rejection: None,
            alarm_flags: 0,
            selection: None,
            ..cmd
        };
        let mut k = keys(&bare);
        k.sort();
        let mut want: Vec<String> = Channel::Command
            .spec()
            .required
            .iter()
            .map(|f| (*f).to_string())
            .collect();
        want.sort();
        assert_eq!(k, want);
    }

    #[test]
    fn table_order_is_the_enum_order() {
        for (k, c) in Channel::ALL.iter().enumerate() {
            assert_eq!(c.index(), k);
            assert_eq!(CHANNELS[k].channel, *c);
            assert_eq!(Channel::from_topic(c.topic()), Some(*c));
        }
        assert_eq!(Channel::from_topic("/nope"), None);
    }

    /// The committed listing is this table (regenerate with `CDPR_GUARD_BLESS_SCHEMA=1 cargo
    /// test -p cdpr-guard --lib log::`).
    #[test]
    fn committed_listing_is_the_table() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../..")
            .join(SCHEMA_LISTING_PATH);
        let want = schema_listing();
        if std::env::var_os("CDPR_GUARD_BLESS_SCHEMA").is_some() {
            std::fs::write(&path, &want).unwrap();
        }
        let got = std::fs::read_to_string(&path).unwrap_or_default();
        assert!(
            got == want,
            "{SCHEMA_LISTING_PATH} is stale: regenerate it with CDPR_GUARD_BLESS_SCHEMA=1 \
             cargo test -p cdpr-guard --lib log::"
        );
    }

    #[test]
    fn formats_other_than_this_one_are_refused() {
        let mut meta = BTreeMap::new();
        // a file cut before its run record: nothing to check
        assert!(check_format(&meta).is_ok());
        meta.insert(crate::recorder::META_START_NS.to_string(), "5".to_string());
        let old = check_format(&meta).unwrap_err();
        assert!(matches!(old, GuardError::LogFormat { .. }), "{old}");
        assert!(old.to_string().contains("log format 1"), "{old}");
        // format 2: before the rigid-body pose and twist
        meta.insert(META_LOG_FORMAT.to_string(), "2".to_string());
        let two = check_format(&meta).unwrap_err();
        assert!(matches!(two, GuardError::LogFormat { .. }), "{two}");
        assert!(
            two.to_string().contains("log format 2") && two.to_string().contains("orientation"),
            "{two}"
        );
        meta.insert(META_LOG_FORMAT.to_string(), LOG_FORMAT.to_string());
        assert!(check_format(&meta).is_ok());
        meta.insert(META_LOG_FORMAT.to_string(), "x".to_string());
        assert!(check_format(&meta).is_err());
    }

    #[test]
    fn json_schema_lists_the_fields() {
        let s: serde_json::Value = serde_json::from_str(&Channel::Counters.json_schema()).unwrap();
        assert_eq!(s["title"], "cdpr_guard.counters");
        assert!(s["properties"]["missed_samples"].is_object());
        assert_eq!(s["required"].as_array().unwrap().len(), 14);
        assert_eq!(s["x-cdpr-guard"]["per_cycle"], true);
    }
}

//! Run summary (`summary.json`) built from the per-cycle records, live (demo) or from an MCAP
//! log (`cdpr-guard inspect`), one file or a rotated run read segment by segment. Off the
//! real-time path (allocates).

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::GuardError;
use crate::log::Channel;
use crate::log::reader::read_run;
use crate::record::{CommandMsg, CountersMsg, EstimateMsg, InputMsg, ModeMsg, PlanMsg};
use supervisor::output::Counters;

/// `summary.json`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Default)]
pub struct Summary {
    /// Robot name.
    pub robot: String,
    /// Scenario name.
    pub scenario: String,
    /// Cable cut by the scenario.
    pub injected_cable: Option<usize>,
    /// Scenario time of the cut, s (drive clock since its start).
    pub injected_at_s: Option<f64>,
    /// Cable named by the detector.
    pub detected_cable: Option<usize>,
    /// Drive time of the detection, s (sample sequence x period, same clock as `injected_at_s`).
    pub detected_at_s: Option<f64>,
    /// Detection latency in 1 ms cycles.
    pub detection_latency_cycles: Option<i64>,
    /// Recovery branch: "ellipse", "linear" or "fallback" ("none" without a break).
    pub recovery: String,
    /// Time from detection to `Hold`, s.
    pub time_to_rest_s: Option<f64>,
    /// Per cable minimum commanded tension after the break, N.
    pub tension_min_n: Vec<f64>,
    /// Per cable maximum commanded tension after the break, N.
    pub tension_max_n: Vec<f64>,
    /// Minimum distance of the estimated platform position to the collision box faces, m.
    pub min_clearance_m: f64,
    /// Final estimated position, m.
    pub final_position_m: [f64; 3],
    /// Final estimated speed, m/s.
    pub final_speed_m_s: f64,
    /// Final estimated orientation, rotation vector platform -> world, rad (zero for a point
    /// mass).
    #[serde(default)]
    pub final_orientation_rad: [f64; 3],
    /// Final estimated angular velocity, world frame, rad/s.
    #[serde(default)]
    pub final_angular_rate_rad_s: [f64; 3],
    /// Norm of [`Summary::final_angular_rate_rad_s`], rad/s.
    #[serde(default)]
    pub final_angular_speed_rad_s: f64,
    /// Estimated position at the failure (the plan selection's `/plan`), m.
    #[serde(default)]
    pub failure_position_m: Option<[f64; 3]>,
    /// Estimated velocity at the failure, m/s.
    #[serde(default)]
    pub failure_velocity_m_s: Option<[f64; 3]>,
    /// Estimated orientation at the failure, rotation vector, rad.
    #[serde(default)]
    pub failure_orientation_rad: Option<[f64; 3]>,
    /// Estimated angular velocity at the failure, world frame, rad/s.
    #[serde(default)]
    pub failure_angular_rate_rad_s: Option<[f64; 3]>,
    /// The core's rest threshold on the speed, m/s (the recorded tuning's `rest_speed_m_s`).
    #[serde(default)]
    pub rest_speed_m_s: Option<f64>,
    /// The core's rest threshold on the angular rate, rad/s (the recorded tuning's
    /// `rest_angular_rate_rad_s`; absent for a tuning without one).
    #[serde(default)]
    pub rest_angular_rate_rad_s: Option<f64>,
    /// The final estimate is at rest by the core's criterion: speed below `rest_speed_m_s`
    /// and angular speed below `rest_angular_rate_rad_s` (when the tuning has one); `None`
    /// when the log records no rest threshold.
    #[serde(default)]
    pub final_at_rest: Option<bool>,
    /// Final supervisor mode.
    pub final_mode: String,
    /// The core's counters at the end of the run (the last `/counters`).
    pub counters: Counters,
    /// Records dropped by the recorder (the last `/counters`).
    #[serde(default)]
    pub recorder_drops: u64,
    /// Rejected samples per logged reason (`/command` `rejection.reason`).
    #[serde(default)]
    pub rejections: BTreeMap<String, u64>,
    /// The first plan selection as logged (kind and the planners' answers).
    #[serde(default)]
    pub selection: Option<crate::record::SelectionMsg>,
}

/// Incremental summary builder.
#[derive(Debug, Clone)]
pub struct SummaryBuilder {
    s: Summary,
    box_min: [f64; 3],
    box_max: [f64; 3],
    dims: usize,
    drive_t0_ns: Option<u64>,
    last_sample_t_ns: u64,
    last_sample_seq: u64,
    detect_now_ns: Option<u64>,
    broken: bool,
}

impl SummaryBuilder {
    /// Starts a summary for a robot with the given collision box (`dims` motion axes).
    pub fn new(
        robot: &str,
        scenario: &str,
        box_min: [f64; 3],
        box_max: [f64; 3],
        dims: usize,
    ) -> Self {
        Self {
            s: Summary {
                robot: robot.into(),
                scenario: scenario.into(),
                recovery: "none".into(),
                min_clearance_m: f64::INFINITY,
                ..Summary::default()
            },
            box_min,
            box_max,
            dims,
            drive_t0_ns: None,
            last_sample_t_ns: 0,
            last_sample_seq: 0,
            detect_now_ns: None,
            broken: false,
        }
    }

    /// Sets the injected fault from the scenario.
    pub fn injected(&mut self, cable: Option<usize>, at_s: Option<f64>) {
        self.s.injected_cable = cable;
        self.s.injected_at_s = at_s;
    }

    /// Feeds one cycle.
    pub fn cycle(
        &mut self,
        input: &InputMsg,
        cmd: &CommandMsg,
        est: &EstimateMsg,
        mode: Option<&ModeMsg>,
        plan: Option<&PlanMsg>,
    ) {
        if let Some(r) = &cmd.rejection {
            *self.s.rejections.entry(r.reason.clone()).or_insert(0) += 1;
        }
        if let (Some(sel), None) = (&cmd.selection, &self.s.selection) {
            self.s.selection = Some(sel.clone());
        }
        if input.has_sample && input.frame_check == 0 {
            if self.drive_t0_ns.is_none() {
                self.drive_t0_ns = Some(
                    input
                        .t_mono_ns
                        .saturating_sub(input.seq.saturating_sub(1) * 1_000_000),
                );
            }
            self.last_sample_t_ns = self.last_sample_t_ns.max(input.t_mono_ns);
            self.last_sample_seq = self.last_sample_seq.max(input.seq);
        }
        if let Some(m) = mode {
            if let (Some(c), None) = (m.break_detected, self.s.detected_cable) {
                self.s.detected_cable = Some(c);
                self.detect_now_ns = Some(m.now_ns);
                // drive time of the sample = sequence number x 1 ms period (the simulated
                // drive integrates one period per sample even when its host delays it)
                let t = self.last_sample_seq as f64 * 1e-3;
                self.s.detected_at_s = Some(t);
                self.broken = true;
                if let Some(inj) = self.s.injected_at_s {
                    self.s.detection_latency_cycles = Some(((t - inj) * 1000.0).round() as i64);
                }
            }
            if let (true, None, Some(d)) =
                (m.to == "Hold", self.s.time_to_rest_s, self.detect_now_ns)
            {
                self.s.time_to_rest_s = Some(m.now_ns.saturating_sub(d) as f64 * 1e-9);
            }
        }
        if let Some(p) = plan {
            self.s.recovery = p.kind.clone();
            if self.s.failure_position_m.is_none() {
                self.s.failure_position_m = Some(p.failure_position_m);
                self.s.failure_velocity_m_s = Some(p.failure_velocity_m_s);
                self.s.failure_orientation_rad = Some(p.failure_orientation_rad);
                self.s.failure_angular_rate_rad_s = Some(p.failure_angular_rate_rad_s);
            }
        }
        if self.broken && (cmd.supervisor_mode == "Recovery" || cmd.supervisor_mode == "Hold") {
            let n = cmd.tension_n.len();
            if self.s.tension_min_n.len() != n {
                self.s.tension_min_n = vec![f64::INFINITY; n];
                self.s.tension_max_n = vec![f64::NEG_INFINITY; n];
            }
            for (i, t) in cmd.tension_n.iter().enumerate() {
                self.s.tension_min_n[i] = self.s.tension_min_n[i].min(*t);
                self.s.tension_max_n[i] = self.s.tension_max_n[i].max(*t);
            }
        }
        if est.fresh {
            for k in 0..self.dims.min(3) {
                let p = est.position_m[k];
                let c = (p - self.box_min[k]).min(self.box_max[k] - p);
                self.s.min_clearance_m = self.s.min_clearance_m.min(c);
            }
            self.s.final_position_m = est.position_m;
            self.s.final_speed_m_s = norm3(est.velocity_m_s);
            self.s.final_orientation_rad = est.orientation_rad;
            self.s.final_angular_rate_rad_s = est.angular_rate_rad_s;
            self.s.final_angular_speed_rad_s = norm3(est.angular_rate_rad_s);
        }
        self.s.final_mode.clone_from(&cmd.supervisor_mode);
    }

    /// Sets the core's rest thresholds (speed, m/s; angular rate, rad/s, when the tuning has
    /// one) that [`Summary::final_at_rest`] is judged by.
    pub fn rest_thresholds(&mut self, speed_m_s: f64, angular_rate_rad_s: Option<f64>) {
        self.s.rest_speed_m_s = Some(speed_m_s);
        self.s.rest_angular_rate_rad_s = angular_rate_rad_s;
    }

    /// Feeds the latest counters.
    pub fn counters(&mut self, c: &CountersMsg) {
        self.s.counters = c.core;
        self.s.recorder_drops = c.recorder_drops;
    }

    /// The finished summary.
    pub fn finish(mut self) -> Summary {
        if !self.s.min_clearance_m.is_finite() {
            self.s.min_clearance_m = 0.0;
        }
        self.s.final_at_rest = self.s.rest_speed_m_s.map(|v| {
            self.s.final_speed_m_s < v
                && self
                    .s
                    .rest_angular_rate_rad_s
                    .is_none_or(|w| self.s.final_angular_speed_rad_s < w)
        });
        self.s
    }
}

fn norm3(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// The rest thresholds of a recorded tuning (`supervisor_config` JSON): `rest_speed_m_s` and,
/// when present, `rest_angular_rate_rad_s`. `None` when the entry is missing or has no
/// `rest_speed_m_s`.
fn recorded_rest_thresholds(meta: &BTreeMap<String, String>) -> Option<(f64, Option<f64>)> {
    let cfg: serde_json::Value =
        serde_json::from_str(meta.get(crate::log::META_SUPERVISOR_CONFIG)?).ok()?;
    let speed = cfg.get("rest_speed_m_s")?.as_f64()?;
    Some((
        speed,
        cfg.get("rest_angular_rate_rad_s")
            .and_then(serde_json::Value::as_f64),
    ))
}

/// One logged cycle: input, command, estimate, mode change, plan selection.
pub type LoggedCycle = (
    InputMsg,
    CommandMsg,
    EstimateMsg,
    Option<ModeMsg>,
    Option<PlanMsg>,
);

/// Everything read back from a log: metadata, per-cycle messages in order.
#[derive(Debug, Default)]
pub struct LogContents {
    /// Run metadata.
    pub meta: BTreeMap<String, String>,
    /// `(input, command, estimate, mode, plan)` per cycle with at least input, command and
    /// estimate, in log order.
    pub cycles: Vec<LoggedCycle>,
    /// Last counters.
    pub counters: Option<CountersMsg>,
    /// The run was cut short ([`crate::log::reader::Run::truncated`]).
    pub truncated: bool,
}

/// Reads a cdpr-guard MCAP log (finished or a crash-truncated prefix); `path` is the first
/// segment of a rotated run, whose following segments are read in order and concatenated
/// ([`crate::log::reader::read_run`]).
///
/// # Errors
/// I/O, MCAP or JSON errors; [`GuardError::LogFormat`] for a log of another format
/// ([`crate::log::check_format`]).
pub fn read_log(path: &Path) -> Result<LogContents, GuardError> {
    let run = read_run(path)?;
    crate::log::check_format(&run.meta)?;
    let mut out = LogContents {
        truncated: run.truncated(),
        ..LogContents::default()
    };
    for c in &run.cycles {
        if let Some(k) = c.decode(Channel::Counters)? {
            out.counters = Some(k);
        }
        let (Some(i), Some(cmd), Some(e)) = (
            c.decode(Channel::Input)?,
            c.decode(Channel::Command)?,
            c.decode(Channel::Estimate)?,
        ) else {
            continue;
        };
        out.cycles.push((
            i,
            cmd,
            e,
            c.decode(Channel::Mode)?,
            c.decode(Channel::Plan)?,
        ));
    }
    out.meta = run.meta;
    Ok(out)
}

/// Builds the summary of a log (what `cdpr-guard inspect` prints).
///
/// # Errors
/// See [`read_log`].
pub fn summarize_log(path: &Path) -> Result<Summary, GuardError> {
    let log = read_log(path)?;
    let get = |k: &str| log.meta.get(k).cloned().unwrap_or_default();
    let parse3 = |k: &str| -> [f64; 3] {
        let v: Vec<f64> = serde_json::from_str(&get(k)).unwrap_or_default();
        let mut a = [0.0; 3];
        for (d, s) in a.iter_mut().zip(v) {
            *d = s;
        }
        a
    };
    let dims = get("dims").parse().unwrap_or(3);
    let mut b = SummaryBuilder::new(
        &get("robot"),
        &get("scenario"),
        parse3("box_min_m"),
        parse3("box_max_m"),
        dims,
    );
    b.injected(
        get("injected_cable").parse().ok(),
        get("injected_at_s").parse().ok(),
    );
    if let Some((v, w)) = recorded_rest_thresholds(&log.meta) {
        b.rest_thresholds(v, w);
    }
    for (i, c, e, m, p) in &log.cycles {
        b.cycle(i, c, e, m.as_ref(), p.as_ref());
    }
    if let Some(c) = &log.counters {
        b.counters(c);
    }
    Ok(b.finish())
}

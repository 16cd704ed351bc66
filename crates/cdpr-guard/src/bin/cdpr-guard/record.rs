//! `cdpr-guard record`: the flight recorder as a separate process beside `cdpr-guard run
//! --recorder process` (see `cdpr_guard::recorder::remote`), and the `--recorder` choice of
//! `run`.

use std::path::PathBuf;
use std::time::Duration;

use cdpr_guard::GuardError;
use cdpr_guard::recorder::remote::{self, RemoteOptions};
use cdpr_guard::recorder::{RecorderMode, RecorderOptions, archive};
use clap::{Args, ValueEnum};

use cdpr_guard::rt;

/// Which flight recorder `run` feeds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ValueEnum)]
pub enum RecorderKind {
    /// The MCAP writer thread inside the daemon, writing `--mcap`.
    #[default]
    Thread,
    /// A separate `cdpr-guard record` process: each cycle is published on
    /// `cdpr-guard/<instance>/records` (`--mcap` is then unused).
    Process,
}

/// A duration in seconds: finite and >= 0 (clap refuses anything else, naming the option).
fn seconds(text: &str) -> Result<f64, String> {
    let v: f64 = text.parse().map_err(|e| format!("{text:?}: {e}"))?;
    if Duration::try_from_secs_f64(v).is_err() {
        return Err(format!("{text:?}: not a finite number of seconds >= 0"));
    }
    Ok(v)
}

/// `run`'s recorder options.
#[derive(Debug, Clone, Copy, Args)]
pub struct RecorderArg {
    /// Flight recorder: `thread` (in this process, on `--mcap`) or `process` (a `cdpr-guard
    /// record` process, which must subscribe within `--recorder-wait-s`).
    #[arg(long, value_enum, default_value_t = RecorderKind::Thread)]
    pub recorder: RecorderKind,
    /// With `--recorder process`: longest wait at start-up for the recorder to subscribe, s.
    #[arg(long, default_value_t = 10.0, value_parser = seconds)]
    pub recorder_wait_s: f64,
}

impl RecorderArg {
    /// The daemon's recorder mode.
    pub fn mode(&self) -> RecorderMode {
        match self.recorder {
            RecorderKind::Thread => RecorderMode::Thread,
            RecorderKind::Process => RecorderMode::Process {
                wait: Duration::try_from_secs_f64(self.recorder_wait_s).unwrap_or(Duration::ZERO),
            },
        }
    }
}

/// `cdpr-guard record` arguments.
#[derive(Debug, Clone, Args)]
pub struct RecordArgs {
    /// Robot description (its config hash: service attribute and frame check).
    #[arg(long)]
    pub robot: PathBuf,
    /// iceoryx2 instance name of the daemon.
    #[arg(long, default_value = cdpr_wire::ServiceNames::DEFAULT_INSTANCE)]
    pub instance: String,
    /// MCAP output. A log already at this path (with its segments) is moved into
    /// `<stem>.prev-<mtime_unix_s>/` beside it, never overwritten.
    #[arg(long)]
    pub mcap: PathBuf,
    /// Log rotation: a new MCAP segment every this many seconds (> 0).
    #[arg(long, value_name = "SECONDS")]
    pub mcap_segment_s: Option<f64>,
    /// Give up (finishing an empty log) when no daemon published within this many seconds
    /// (default: wait until a signal).
    #[arg(long, value_name = "SECONDS", value_parser = seconds)]
    pub wait_s: Option<f64>,
}

/// Runs the recorder until the daemon's run ends; prints its report (JSON) on stdout.
///
/// # Errors
/// Robot file, rotation setting, archive, iceoryx2 or file errors.
pub fn run(a: &RecordArgs) -> Result<(), GuardError> {
    let model = cdpr_model::Robot::from_toml_path(&a.robot).map_err(|e| GuardError::Config {
        path: a.robot.display().to_string(),
        message: e.to_string(),
    })?;
    let mut ro = RecorderOptions::new(1).with_thread_setup(Some(rt::recorder_thread));
    if let Some(s) = a.mcap_segment_s {
        ro = ro.with_segment_s(s)?;
    }
    if let Some(dir) = archive::archive_previous_run(&a.mcap)? {
        eprintln!(
            "cdpr-guard record: previous flight log at {} kept in {}",
            a.mcap.display(),
            dir.display()
        );
    }
    let rep = remote::record(RemoteOptions {
        instance: a.instance.clone(),
        robot_hash: model.config_hash(),
        path: a.mcap.clone(),
        recorder: ro,
        wait_for_daemon: a.wait_s.and_then(|s| Duration::try_from_secs_f64(s).ok()),
    })?;
    let js = serde_json::to_string(&rep).map_err(|source| GuardError::Json {
        context: "record report",
        source,
    })?;
    println!("{js}");
    Ok(())
}

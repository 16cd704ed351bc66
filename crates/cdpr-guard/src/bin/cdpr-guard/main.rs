//! `cdpr-guard`: the cable-break supervisor daemon and its commands.
//!
//! - `pose`: kinematics and static tensions of a robot at a pose;
//! - `run`: the daemon on iceoryx2 beside a drive process;
//! - `demo`: starts `cdpr-drive-sim` as a child, runs the daemon, writes `run.mcap` and
//!   `summary.json`;
//! - `inspect`: prints the summary of an MCAP log;
//!
//! The kill campaign and the soak are `cdpr-guard-tools kill-campaign` / `soak`.
#![forbid(unsafe_code)]

mod record;

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use cdpr_guard::GuardError;
use cdpr_guard::daemon::{self, DaemonOptions, StopPolicy};
use cdpr_guard::setup::{err, load_with_hold_tables, meta_for, note_hold_tables};
use cdpr_guard::summary::{read_log, summarize_log};
use cdpr_guard::{drive, rt};
use clap::{Parser, Subcommand};

#[derive(Debug, Parser)]
#[command(
    version,
    about = "cdpr-guard: cable-break detection and recovery supervisor"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Debug, Subcommand)]
enum Cmd {
    /// Print kinematics and static tensions of a robot at a pose.
    Pose {
        /// Robot description (configs/robots/*.toml).
        #[arg(long)]
        robot: PathBuf,
        /// Pose, comma separated (m, rad).
        #[arg(long, allow_hyphen_values = true)]
        pose: String,
    },
    /// Run the daemon beside a drive (iceoryx2, 1 kHz).
    Run {
        /// Robot description.
        #[arg(long)]
        robot: PathBuf,
        /// iceoryx2 instance name shared with the drive.
        #[arg(long, default_value = cdpr_wire::ServiceNames::DEFAULT_INSTANCE)]
        instance: String,
        /// MCAP flight-recorder output. A log already at this path (a previous run, with its
        /// segments) is moved into `<stem>.prev-<mtime_unix_s>/` beside it, never overwritten.
        #[arg(long)]
        mcap: Option<PathBuf>,
        /// Log rotation: start a new MCAP segment every this many seconds (> 0); segment
        /// k >= 1 is `<stem>.<k:04>.mcap` beside `--mcap`. Without it: no rotation, one file.
        #[arg(long, value_name = "SECONDS")]
        mcap_segment_s: Option<f64>,
        /// Arm as soon as a valid sample arrives (otherwise the daemon stays Disarmed).
        #[arg(long)]
        arm: bool,
        /// Stop after this many seconds.
        #[arg(long)]
        duration_s: Option<f64>,
        #[command(flatten)]
        recorder: record::RecorderArg,
        /// Folder of offline hold-pose tables (`cdpr-guard-tools residual-table --out`), one
        /// per cable, each verified against the robot at start-up (a stale one fails the
        /// start-up); without it, or for a missing file, a rigid-body robot's core searches its
        /// hold pose on-line after a cut (a warning says so). The same folder holds the linear
        /// landing's sector tables (`cdpr-guard sector-tables --out`), loaded and verified
        /// the same way; a missing one is computed at start-up (a line says so).
        #[arg(long, value_name = "DIR")]
        hold_tables: Option<PathBuf>,
    },
    /// The flight recorder as a separate process: subscribe to a daemon's records (`run
    /// --recorder process`), write its MCAP, finish it when the daemon stops or dies.
    Record(record::RecordArgs),
    /// Start `cdpr-drive-sim` with a scenario, supervise it, write run.mcap and summary.json.
    /// Fails (exit 2, no summary.json) when the drive cannot start or exits before its first
    /// sample, naming the drive's error.
    Demo {
        /// Robot description; default: the scenario's `robot` (if given, it must be that robot).
        #[arg(long)]
        robot: Option<PathBuf>,
        /// Scenario (configs/scenarios/*.toml).
        #[arg(long)]
        scenario: PathBuf,
        /// Output folder.
        #[arg(long, default_value = "out/demo")]
        out: PathBuf,
        /// Folder of offline hold-pose tables (`cdpr-guard-tools residual-table --out`), one
        /// per cable, each verified against the robot at start-up (a stale one fails the
        /// start-up); without it, or for a missing file, a rigid-body robot's core searches its
        /// hold pose on-line after a cut (a warning says so). The same folder holds the linear
        /// landing's sector tables (`cdpr-guard sector-tables --out`), loaded and verified
        /// the same way; a missing one is computed at start-up (a line says so).
        #[arg(long, value_name = "DIR")]
        hold_tables: Option<PathBuf>,
        /// iceoryx2 instance of the guard and its drive child (default: `demo<pid>`); an
        /// observer that knows it can subscribe to the run's services.
        #[arg(long)]
        instance: Option<String>,
    },
    /// Write the linear landing's sector tables of a robot (suspended point masses left with
    /// as many cables as DOF: one per cable, `sector-table-cable<i>.json`, stamped with the
    /// robot's config hash) into a folder; `run` / `demo --hold-tables <folder>` load them at
    /// start-up (without a file the core computes the same table at start-up).
    SectorTables {
        /// Robot description.
        #[arg(long)]
        robot: PathBuf,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
    },
    /// Print the summary of a cdpr-guard MCAP log.
    Inspect {
        /// The log.
        file: PathBuf,
    },
}

fn pose(robot: &Path, pose: &str) -> Result<(), GuardError> {
    let model = cdpr_model::Robot::from_toml_path(robot).map_err(|e| GuardError::Config {
        path: robot.display().to_string(),
        message: e.to_string(),
    })?;
    let x: Result<Vec<f64>, _> = pose.split(',').map(|s| s.trim().parse::<f64>()).collect();
    let x = x.map_err(|e| GuardError::Config {
        path: "--pose".into(),
        message: e.to_string(),
    })?;
    let text = cdpr_model::report::pose_report(&model, &x).map_err(|e| err("pose", e))?;
    println!("{text}");
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn run(
    robot: &Path,
    instance: &str,
    mcap: Option<PathBuf>,
    mcap_segment_s: Option<f64>,
    arm: bool,
    duration_s: Option<f64>,
    recorder: cdpr_guard::recorder::RecorderMode,
    hold_tables: Option<&Path>,
) -> Result<(), GuardError> {
    if let Some(s) = mcap_segment_s {
        // reject a bad value before anything starts
        cdpr_guard::recorder::RecorderOptions::new(1).with_segment_s(s)?;
    }
    let (model, mut sup, tables) = load_with_hold_tables(robot, hold_tables)?;
    for line in tables.lines(&model) {
        eprintln!("cdpr-guard: {line}");
    }
    let mut meta = meta_for(&model, robot);
    note_hold_tables(&mut meta, &tables);
    if let Some(path) = &mcap
        && let Some(dir) = cdpr_guard::recorder::archive::archive_previous_run(path)?
    {
        // a restarted daemon never overwrites the log of the run before it
        eprintln!(
            "cdpr-guard: previous flight log at {} kept in {}",
            path.display(),
            dir.display()
        );
    }
    let opts = DaemonOptions {
        instance: instance.into(),
        cycle: Duration::from_millis(1),
        mcap,
        queue_capacity: 4096,
        mcap_segment_s,
        auto_arm: arm,
        stop: StopPolicy {
            max_duration: duration_s.map(Duration::from_secs_f64),
            ..StopPolicy::default()
        },
        meta,
        realtime: Some(rt::tune_and_report),
        recorder_realtime: Some(rt::recorder_thread),
        recorder,
        drive_exited: None,
    };
    let mut timing = daemon::CycleTiming::new();
    let rep = daemon::run_timed(&mut sup, &opts, &mut timing)?;
    eprintln!(
        "cdpr-guard: stopped ({}), {} steps, {} samples, {} ticks, {} deadline misses, {} publish \
         failures, {} recorder drops, final mode {}",
        if rep.signalled { "signal" } else { "policy" },
        rep.steps,
        rep.samples,
        rep.ticks,
        rep.deadline_misses,
        rep.publish_failures,
        rep.recorder_drops,
        rep.final_mode.name()
    );
    eprintln!("cdpr-guard: {}", loop_timing_line(&timing));
    Ok(())
}

/// One line: tick period and lateness percentiles (us) of a run.
fn loop_timing_line(t: &daemon::CycleTiming) -> String {
    let (p, l) = (t.tick_interval.percentiles(), t.tick_late.percentiles());
    format!(
        "loop period p50 {:.1} us, p99 {:.1} us, max {:.1} us ({} ticks); tick lateness p50 \
         {:.1} us, p99 {:.1} us, max {:.1} us",
        p.p50_us, p.p99_us, p.max_us, p.count, l.p50_us, l.p99_us, l.max_us
    )
}

/// Exit codes a scenario scripts for its drive (`exit` faults).
fn scripted_exit_codes(sc: &cdpr_drive_sim::Scenario) -> Vec<i32> {
    sc.faults
        .iter()
        .filter_map(|f| match f.kind {
            cdpr_drive_sim::FaultKind::Exit { exit_code } => Some(exit_code),
            _ => None,
        })
        .collect()
}

fn demo(
    robot: Option<&Path>,
    scenario: &Path,
    out: &Path,
    hold_tables: Option<&Path>,
    instance: Option<&str>,
) -> Result<(), GuardError> {
    let robot = drive::resolve_robot(robot, scenario)?;
    let robot = robot.as_path();
    let (model, mut sup, tables) = load_with_hold_tables(robot, hold_tables)?;
    for line in tables.lines(&model) {
        eprintln!("cdpr-guard: {line}");
    }
    let sc =
        cdpr_drive_sim::Scenario::from_toml_path(scenario).map_err(|e| GuardError::Config {
            path: scenario.display().to_string(),
            message: e.to_string(),
        })?;
    std::fs::create_dir_all(out).map_err(|source| GuardError::Io {
        action: "create",
        path: out.display().to_string(),
        source,
    })?;
    // a summary left by an earlier run in this folder must not pass for this one's
    let summary_path = out.join("summary.json");
    match std::fs::remove_file(&summary_path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            return Err(GuardError::Io {
                action: "remove",
                path: summary_path.display().to_string(),
                source: e,
            });
        }
        _ => {}
    }
    let instance = instance.map_or_else(|| format!("demo{}", std::process::id()), str::to_string);
    let mut meta = meta_for(&model, robot);
    note_hold_tables(&mut meta, &tables);
    meta.entries.insert("scenario".into(), sc.name.clone());
    if let Some((c, t)) = sc.first_cut() {
        meta.entries.insert("injected_cable".into(), c.to_string());
        meta.entries.insert("injected_at_s".into(), t.to_string());
    }
    let mcap = out.join("run.mcap");
    let drive = drive::DriveChild::spawn(robot, scenario, &instance, &out.join("truth.json"))?;
    let opts = DaemonOptions {
        instance: instance.clone(),
        cycle: Duration::from_millis(1),
        mcap: Some(mcap.clone()),
        queue_capacity: 8192,
        mcap_segment_s: None,
        auto_arm: true,
        stop: StopPolicy {
            after_hold: Some(Duration::from_millis(500)),
            after_safe_stop: Some(Duration::from_secs(2)),
            max_duration: Some(Duration::from_secs_f64(sc.duration_s + 10.0)),
            drive_gone_for: Some(Duration::from_millis(500)),
        },
        meta,
        realtime: Some(rt::tune_and_report),
        recorder_realtime: Some(rt::recorder_thread),
        recorder: cdpr_guard::recorder::RecorderMode::Thread,
        drive_exited: Some(drive.exited()),
    };
    let mut timing = daemon::CycleTiming::new();
    let rep = daemon::run_timed(&mut sup, &opts, &mut timing);
    let end = drive.finish();
    let rep = rep?;
    eprintln!(
        "cdpr-guard: {} steps, {} samples, {} deadline misses, {} publish failures, {} recorder \
         drops, final mode {}",
        rep.steps,
        rep.samples,
        rep.deadline_misses,
        rep.publish_failures,
        rep.recorder_drops,
        rep.final_mode.name()
    );
    eprintln!("cdpr-guard: {}", loop_timing_line(&timing));
    if rep.samples == 0 {
        // the run never happened: no summary
        let why = if rep.drive_exited_early {
            end.describe()
        } else {
            format!(
                "the drive published no sample in {:.1} s",
                sc.duration_s + 10.0
            )
        };
        return Err(err(
            "demo",
            format!(
                "{why}; no summary written (scenario {})",
                scenario.display()
            ),
        ));
    }
    let js = summary_json(&mcap)?;
    write_file(&summary_path, &js)?;
    println!("{js}");
    // a drive that failed by itself mid-run (not an exit the scenario scripts) fails the demo
    if let Some(st) = end.exited_by_itself
        && !st.success()
        && !st
            .code()
            .is_some_and(|c| scripted_exit_codes(&sc).contains(&c))
    {
        return Err(err("demo", end.describe()));
    }
    Ok(())
}

fn to_json<T: serde::Serialize>(v: &T, context: &'static str) -> Result<String, GuardError> {
    serde_json::to_string_pretty(v).map_err(|source| GuardError::Json { context, source })
}

fn write_file(path: &Path, body: &str) -> Result<(), GuardError> {
    std::fs::write(path, body.as_bytes()).map_err(|source| GuardError::Io {
        action: "write",
        path: path.display().to_string(),
        source,
    })
}

/// The run summary of a log, plus `realtime`: what the daemon's real-time set-up obtained
/// (the `rt*` keys of the log's metadata).
fn summary_json(mcap: &Path) -> Result<String, GuardError> {
    let summary = summarize_log(mcap)?;
    let mut v = serde_json::to_value(&summary).map_err(|source| GuardError::Json {
        context: "summary",
        source,
    })?;
    let log = read_log(mcap)?;
    let rt: serde_json::Map<String, serde_json::Value> = log
        .meta
        .iter()
        .filter(|(k, _)| k.starts_with("rt"))
        .map(|(k, val)| (k.clone(), serde_json::Value::String(val.clone())))
        .collect();
    if let serde_json::Value::Object(m) = &mut v {
        m.insert("realtime".into(), serde_json::Value::Object(rt));
    }
    to_json(&v, "summary")
}

fn sector_tables(robot: &Path, out: &Path) -> Result<(), GuardError> {
    let model = cdpr_model::Robot::from_toml_path(robot).map_err(|e| GuardError::Config {
        path: robot.display().to_string(),
        message: e.to_string(),
    })?;
    let files = cdpr_guard::setup::write_sector_tables(&model, out)?;
    if files.is_empty() {
        println!(
            "{}: no linear landing branch (not a suspended point mass left with as many cables as DOF after a cut): no table written",
            model.name()
        );
    }
    for f in files {
        println!("wrote {}", f.display());
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let r = match cli.cmd {
        Cmd::Pose { robot, pose: p } => pose(&robot, &p),
        Cmd::Run {
            robot,
            instance,
            mcap,
            mcap_segment_s,
            arm,
            duration_s,
            recorder,
            hold_tables,
        } => run(
            &robot,
            &instance,
            mcap,
            mcap_segment_s,
            arm,
            duration_s,
            recorder.mode(),
            hold_tables.as_deref(),
        ),
        Cmd::Record(a) => record::run(&a),
        Cmd::Demo {
            robot,
            scenario,
            out,
            hold_tables,
            instance,
        } => demo(
            robot.as_deref(),
            &scenario,
            &out,
            hold_tables.as_deref(),
            instance.as_deref(),
        ),
        Cmd::SectorTables { robot, out } => sector_tables(&robot, &out),
        Cmd::Inspect { file } => summary_json(&file).map(|js| println!("{js}")),
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("cdpr-guard: {e}");
            ExitCode::from(2)
        }
    }
}

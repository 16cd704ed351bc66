//! `cdpr-guard`: the cable-break supervisor daemon and its tools.
//!
//! - `pose`: kinematics and static tensions of a robot at a pose;
//! - `run`: the daemon on iceoryx2 beside a drive process;
//! - `demo`: starts `cdpr-drive-sim` as a child, runs the daemon, writes `run.mcap` and
//!   `summary.json`;
//! - `inspect`: prints the summary of an MCAP log;
//! - `kill-campaign`: SIGKILLs the daemon at random moments while it logs and checks every
//!   recovered flight log (issue 8);
//! - `soak`: the daemon beside the drive for minutes, with cycle-time histograms and resource
//!   growth.

mod campaign;
mod drive;
mod procinfo;
mod record;
mod rt;
mod soak;
mod watch;

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use clap::{Parser, Subcommand};
use supervisor::daemon::{self, DaemonOptions, StopPolicy};
use supervisor::recorder::RunMeta;
use supervisor::summary::{read_log, summarize_log};
use supervisor::{RecoveryPlanners, Supervisor, SupervisorConfig, SupervisorError};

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
    },
    /// Print the summary of a cdpr-guard MCAP log.
    Inspect {
        /// The log.
        file: PathBuf,
    },
    /// SIGKILL the daemon at random moments while it logs beside a drive; check every
    /// recovered MCAP (contiguous prefix, loss before the kill, shared memory back to baseline).
    KillCampaign {
        /// Robot description; default: the scenario's `robot` (if given, it must be that robot).
        #[arg(long)]
        robot: Option<PathBuf>,
        /// Scenario whose trajectory is flown in a loop (faults are stripped).
        #[arg(long)]
        scenario: PathBuf,
        /// Output folder (report `campaign.json`, failing rounds' files).
        #[arg(long, default_value = "out/kill-campaign")]
        out: PathBuf,
        /// Rounds.
        #[arg(long, default_value_t = 200)]
        kills: u32,
        /// Every n-th round is a clean SIGTERM stop instead (0: never).
        #[arg(long, default_value_t = 10)]
        term_every: u32,
        /// Shortest logging time before the signal, ms.
        #[arg(long, default_value_t = 50)]
        min_ms: u64,
        /// Longest logging time before the signal, ms.
        #[arg(long, default_value_t = 2000)]
        max_ms: u64,
        /// Allowed loss before a kill, ms.
        #[arg(long, default_value_t = 100.0)]
        max_loss_ms: f64,
        /// RNG seed of the kill times.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Keep the MCAP files of passing rounds.
        #[arg(long)]
        keep: bool,
        /// Let the daemons try SCHED_FIFO / mlockall / pinning (default: CDPR_GUARD_NO_RT=1).
        #[arg(long)]
        rt: bool,
        /// Record each round with a `cdpr-guard record` process (`run --recorder process`)
        /// instead of the daemon's writer thread.
        #[arg(long)]
        recorder_process: bool,
    },
    /// Run the daemon beside the drive (two processes, 1 kHz) on a looping nominal flight and
    /// report cycle times, deadline misses and resource growth (JSON + table).
    Soak {
        /// Robot description; default: the scenario's `robot` (if given, it must be that robot).
        #[arg(long)]
        robot: Option<PathBuf>,
        /// Scenario whose trajectory is flown in a loop (faults are stripped).
        #[arg(long)]
        scenario: PathBuf,
        /// Duration, minutes.
        #[arg(long, default_value_t = 10.0)]
        minutes: f64,
        /// Warm-up before the "start" resource snapshot, s.
        #[arg(long, default_value_t = 5.0)]
        warmup_s: f64,
        /// Output folder (`soak.json`, `soak.mcap`).
        #[arg(long, default_value = "out/soak")]
        out: PathBuf,
        /// Do not record the MCAP flight log.
        #[arg(long)]
        no_record: bool,
        /// Log rotation: a new MCAP segment every this many seconds (> 0); without it: no
        /// rotation, one `soak.mcap`.
        #[arg(long, value_name = "SECONDS")]
        mcap_segment_s: Option<f64>,
    },
}

pub(crate) fn err(context: &'static str, e: impl std::fmt::Display) -> SupervisorError {
    SupervisorError::Runtime {
        context,
        message: e.to_string(),
    }
}

/// Tuning of the real daemon: the stale watchdog allows 100 ms (a shared 2-core host can stall
/// a process for tens of ms); the lockstep tests use the 20-cycle default.
fn daemon_config() -> SupervisorConfig {
    SupervisorConfig {
        stale_cycles: 100,
        max_sample_age_ns: 200_000_000,
        ..SupervisorConfig::default()
    }
}

pub(crate) fn load(robot: &Path) -> Result<(cdpr_model::Robot, Supervisor), SupervisorError> {
    let model = cdpr_model::Robot::from_toml_path(robot).map_err(|e| SupervisorError::Config {
        path: robot.display().to_string(),
        message: e.to_string(),
    })?;
    let (params, safe) = supervisor::model::params_from_robot(&model)?;
    let sup = Supervisor::new(
        params,
        daemon_config(),
        &safe,
        RecoveryPlanners::from_robot(&model),
    )?;
    Ok((model, sup))
}

pub(crate) fn meta_for(model: &cdpr_model::Robot, robot_path: &Path) -> RunMeta {
    let mut m = RunMeta::default();
    let b = model.collision_box();
    let e = &mut m.entries;
    e.insert("robot".into(), model.name().to_string());
    e.insert("robot_path".into(), robot_path.display().to_string());
    e.insert(
        "config_hash".into(),
        format!("{:016x}", model.config_hash()),
    );
    e.insert("dims".into(), model.motion().point_dim().to_string());
    e.insert(
        "box_min_m".into(),
        format!(
            "[{},{},{}]",
            b.min_in_world.x, b.min_in_world.y, b.min_in_world.z
        ),
    );
    e.insert(
        "box_max_m".into(),
        format!(
            "[{},{},{}]",
            b.max_in_world.x, b.max_in_world.y, b.max_in_world.z
        ),
    );
    e.insert(
        "supervisor_config".into(),
        // the tuning this daemon builds its core with (replay rebuilds the core from it)
        format!("{:?}", daemon_config()),
    );
    e.insert(
        "replay".into(),
        "feed /input through Supervisor::new(robot, supervisor_config, safe points, \
         RecoveryPlanners::from_robot) with now_ns (supervisor::replay::replay_log)"
            .into(),
    );
    m
}

fn pose(robot: &Path, pose: &str) -> Result<(), SupervisorError> {
    let model = cdpr_model::Robot::from_toml_path(robot).map_err(|e| SupervisorError::Config {
        path: robot.display().to_string(),
        message: e.to_string(),
    })?;
    let x: Result<Vec<f64>, _> = pose.split(',').map(|s| s.trim().parse::<f64>()).collect();
    let x = x.map_err(|e| SupervisorError::Config {
        path: "--pose".into(),
        message: e.to_string(),
    })?;
    let text = cdpr_model::report::pose_report(&model, &x).map_err(|e| err("pose", e))?;
    println!("{text}");
    Ok(())
}

fn run(
    robot: &Path,
    instance: &str,
    mcap: Option<PathBuf>,
    mcap_segment_s: Option<f64>,
    arm: bool,
    duration_s: Option<f64>,
    recorder: supervisor::recorder::RecorderMode,
) -> Result<(), SupervisorError> {
    if let Some(s) = mcap_segment_s {
        // reject a bad value before anything starts
        supervisor::recorder::RecorderOptions::new(1).with_segment_s(s)?;
    }
    let (model, mut sup) = load(robot)?;
    let meta = meta_for(&model, robot);
    if let Some(path) = &mcap
        && let Some(dir) = supervisor::recorder::archive::archive_previous_run(path)?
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

fn demo(robot: Option<&Path>, scenario: &Path, out: &Path) -> Result<(), SupervisorError> {
    let robot = drive::resolve_robot(robot, scenario)?;
    let robot = robot.as_path();
    let (model, mut sup) = load(robot)?;
    let sc = cdpr_drive_sim::Scenario::from_toml_path(scenario).map_err(|e| {
        SupervisorError::Config {
            path: scenario.display().to_string(),
            message: e.to_string(),
        }
    })?;
    std::fs::create_dir_all(out).map_err(|source| SupervisorError::Io {
        action: "create",
        path: out.display().to_string(),
        source,
    })?;
    // a summary left by an earlier run in this folder must not pass for this one's
    let summary_path = out.join("summary.json");
    match std::fs::remove_file(&summary_path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            return Err(SupervisorError::Io {
                action: "remove",
                path: summary_path.display().to_string(),
                source: e,
            });
        }
        _ => {}
    }
    let instance = format!("demo{}", std::process::id());
    let mut meta = meta_for(&model, robot);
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
        recorder: supervisor::recorder::RecorderMode::Thread,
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

fn to_json<T: serde::Serialize>(v: &T, context: &'static str) -> Result<String, SupervisorError> {
    serde_json::to_string_pretty(v).map_err(|source| SupervisorError::Json { context, source })
}

fn write_file(path: &Path, body: &str) -> Result<(), SupervisorError> {
    std::fs::write(path, body.as_bytes()).map_err(|source| SupervisorError::Io {
        action: "write",
        path: path.display().to_string(),
        source,
    })
}

/// The run summary of a log, plus `realtime`: what the daemon's real-time set-up obtained
/// (the `rt*` keys of the log's metadata).
fn summary_json(mcap: &Path) -> Result<String, SupervisorError> {
    let summary = summarize_log(mcap)?;
    let mut v = serde_json::to_value(&summary).map_err(|source| SupervisorError::Json {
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

fn kill_campaign(args: &campaign::CampaignArgs) -> Result<(), SupervisorError> {
    let rep = campaign::run(args)?;
    let js = to_json(&rep, "campaign report")?;
    write_file(&args.out.join("campaign.json"), &js)?;
    println!(
        "kill-campaign: {} rounds ({} SIGKILL, {} timed to a flush, {} SIGTERM): {} failures; \
         torn tails {}; loss (last published - last logged cycle) p50 {:.1} ms, max {:.1} ms \
         (limit {} ms; {} kills unobserved; recorder SCHED_FIFO in {} kills); silence (kill - last logged cycle) p50 {:.1} ms, \
         max {:.1} ms; \
         {} cycles recovered, {} counted drops; daemon objects left after any kill: {}; \
         drive objects ({}) left after it stopped: {}; machine-wide iceoryx2 objects \
         baseline {:?}, drive only {:?}, end {:?}",
        rep.rounds,
        rep.kills,
        rep.mid_flush_kills,
        rep.clean_stops,
        rep.failures,
        rep.torn_tails,
        rep.loss_ms_p50,
        rep.loss_ms_max,
        rep.max_loss_ms,
        rep.unobserved_kills,
        rep.recorder_rt_kills,
        rep.silence_ms_p50,
        rep.silence_ms_max,
        rep.cycles_recovered,
        rep.counted_drops,
        rep.per_round
            .iter()
            .map(|r| r.leftover_objects.len())
            .sum::<usize>(),
        rep.drive_objects,
        rep.drive_leftovers.len(),
        rep.shm_baseline,
        rep.shm_drive_only,
        rep.shm_end
    );
    if rep.failures > 0 {
        return Err(err("kill-campaign", format!("{} failures", rep.failures)));
    }
    Ok(())
}

fn run_soak(args: &soak::SoakArgs) -> Result<(), SupervisorError> {
    let rep = soak::run(args)?;
    let js = to_json(&rep, "soak report")?;
    write_file(&args.out.join("soak.json"), &js)?;
    println!("{}", soak::table(&rep));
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
        } => run(
            &robot,
            &instance,
            mcap,
            mcap_segment_s,
            arm,
            duration_s,
            recorder.mode(),
        ),
        Cmd::Record(a) => record::run(&a),
        Cmd::Demo {
            robot,
            scenario,
            out,
        } => demo(robot.as_deref(), &scenario, &out),
        Cmd::Inspect { file } => summary_json(&file).map(|js| println!("{js}")),
        Cmd::KillCampaign {
            robot,
            scenario,
            out,
            kills,
            term_every,
            min_ms,
            max_ms,
            max_loss_ms,
            seed,
            keep,
            rt,
            recorder_process,
        } => drive::resolve_robot(robot.as_deref(), &scenario).and_then(|robot| {
            kill_campaign(&campaign::CampaignArgs {
                robot,
                scenario,
                out,
                kills,
                term_every,
                min_ms,
                max_ms: max_ms.max(min_ms),
                max_loss_ms,
                seed,
                keep,
                rt,
                recorder_process,
            })
        }),
        Cmd::Soak {
            robot,
            scenario,
            minutes,
            warmup_s,
            out,
            no_record,
            mcap_segment_s,
        } => drive::resolve_robot(robot.as_deref(), &scenario).and_then(|robot| {
            run_soak(&soak::SoakArgs {
                robot,
                scenario,
                out,
                minutes,
                warmup_s,
                record: !no_record,
                mcap_segment_s,
            })
        }),
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("cdpr-guard: {e}");
            ExitCode::from(2)
        }
    }
}

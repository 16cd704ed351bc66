//! `cdpr-guard`: the cable-break supervisor daemon and its tools.
//!
//! - `pose`: kinematics and static tensions of a robot at a pose;
//! - `run`: the daemon on iceoryx2 beside a drive process;
//! - `demo`: starts `cdpr-drive-sim` as a child, runs the daemon, writes `run.mcap` and
//!   `summary.json`;
//! - `inspect`: prints the summary of an MCAP log.

mod rt;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitCode};
use std::time::Duration;

use clap::{Parser, Subcommand};
use supervisor::daemon::{self, DaemonOptions, StopPolicy};
use supervisor::recorder::RunMeta;
use supervisor::summary::summarize_log;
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
        /// MCAP flight-recorder output.
        #[arg(long)]
        mcap: Option<PathBuf>,
        /// Arm as soon as a valid sample arrives (otherwise the daemon stays Disarmed).
        #[arg(long)]
        arm: bool,
        /// Stop after this many seconds.
        #[arg(long)]
        duration_s: Option<f64>,
    },
    /// Start `cdpr-drive-sim` with a scenario, supervise it, write run.mcap and summary.json.
    Demo {
        /// Robot description.
        #[arg(long)]
        robot: PathBuf,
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
}

fn err(context: &'static str, e: impl std::fmt::Display) -> SupervisorError {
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

fn load(robot: &Path) -> Result<(cdpr_model::Robot, Supervisor), SupervisorError> {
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

fn meta_for(model: &cdpr_model::Robot, robot_path: &Path) -> RunMeta {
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
        format!("{:?}", SupervisorConfig::default()),
    );
    e
        .insert("replay".into(), "feed /input through Supervisor::new(robot, SupervisorConfig::default(), safe points, RecoveryPlanners::from_robot) with now_ns".into());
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
    arm: bool,
    duration_s: Option<f64>,
) -> Result<(), SupervisorError> {
    let (model, mut sup) = load(robot)?;
    let tuning = rt::tune();
    eprintln!("cdpr-guard: {tuning}");
    let mut meta = meta_for(&model, robot);
    meta.entries.insert("rt".into(), tuning.to_string());
    let opts = DaemonOptions {
        instance: instance.into(),
        cycle: Duration::from_millis(1),
        mcap,
        queue_capacity: 4096,
        auto_arm: arm,
        stop: StopPolicy {
            max_duration: duration_s.map(Duration::from_secs_f64),
            ..StopPolicy::default()
        },
        meta,
    };
    let rep = daemon::run(&mut sup, &opts)?;
    eprintln!(
        "cdpr-guard: stopped ({}), {} steps, {} deadline misses, {} recorder drops, final mode {}",
        if rep.signalled { "signal" } else { "policy" },
        rep.steps,
        rep.deadline_misses,
        rep.recorder_drops,
        rep.final_mode.name()
    );
    Ok(())
}

fn drive_sim_binary() -> Result<PathBuf, SupervisorError> {
    let exe = std::env::current_exe().map_err(|e| err("current_exe", e))?;
    let dir = exe.parent().map(Path::to_path_buf).unwrap_or_default();
    let candidate = dir.join("cdpr-drive-sim");
    if candidate.exists() {
        return Ok(candidate);
    }
    // built on demand with the same profile as this binary
    let release = dir.ends_with("release");
    eprintln!("cdpr-guard: building cdpr-drive-sim ...");
    let mut c = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    c.args(["build", "-p", "cdpr-drive-sim", "--bin", "cdpr-drive-sim"]);
    if release {
        c.arg("--release");
    }
    let st = c
        .status()
        .map_err(|e| err("cargo build cdpr-drive-sim", e))?;
    if st.success() && candidate.exists() {
        Ok(candidate)
    } else {
        Err(err(
            "cdpr-drive-sim",
            format!("not found next to {}", exe.display()),
        ))
    }
}

fn stop_child(child: &mut Child) {
    rt::terminate(child.id());
    for _ in 0..200 {
        if let Ok(Some(_)) = child.try_wait() {
            return;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let _ = child.kill();
    let _ = child.wait();
}

fn demo(robot: &Path, scenario: &Path, out: &Path) -> Result<(), SupervisorError> {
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
    let tuning = rt::tune();
    eprintln!("cdpr-guard: {tuning}");
    let instance = format!("demo{}", std::process::id());
    let mut meta = meta_for(&model, robot);
    meta.entries.insert("rt".into(), tuning.to_string());
    meta.entries.insert("scenario".into(), sc.name.clone());
    if let Some((c, t)) = sc.first_cut() {
        meta.entries.insert("injected_cable".into(), c.to_string());
        meta.entries.insert("injected_at_s".into(), t.to_string());
    }
    let mcap = out.join("run.mcap");
    let opts = DaemonOptions {
        instance: instance.clone(),
        cycle: Duration::from_millis(1),
        mcap: Some(mcap.clone()),
        queue_capacity: 8192,
        auto_arm: true,
        stop: StopPolicy {
            after_hold: Some(Duration::from_millis(500)),
            after_safe_stop: Some(Duration::from_secs(2)),
            max_duration: Some(Duration::from_secs_f64(sc.duration_s + 10.0)),
            drive_gone_for: Some(Duration::from_millis(500)),
        },
        meta,
    };
    let bin = drive_sim_binary()?;
    let mut child = Command::new(&bin)
        .arg("--scenario")
        .arg(scenario)
        .arg("--robot")
        .arg(robot)
        .arg("--instance")
        .arg(&instance)
        .arg("--truth-json")
        .arg(out.join("truth.json"))
        .stdout(std::process::Stdio::null())
        .spawn()
        .map_err(|e| err("spawn cdpr-drive-sim", e))?;
    let rep = daemon::run(&mut sup, &opts);
    stop_child(&mut child);
    let rep = rep?;
    eprintln!(
        "cdpr-guard: {} steps, {} deadline misses, {} recorder drops, final mode {}",
        rep.steps,
        rep.deadline_misses,
        rep.recorder_drops,
        rep.final_mode.name()
    );
    let summary = summarize_log(&mcap)?;
    let js = serde_json::to_string_pretty(&summary).map_err(|source| SupervisorError::Json {
        context: "summary",
        source,
    })?;
    let path = out.join("summary.json");
    std::fs::write(&path, js.as_bytes()).map_err(|source| SupervisorError::Io {
        action: "write",
        path: path.display().to_string(),
        source,
    })?;
    println!("{js}");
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
            arm,
            duration_s,
        } => run(&robot, &instance, mcap, arm, duration_s),
        Cmd::Demo {
            robot,
            scenario,
            out,
        } => demo(&robot, &scenario, &out),
        Cmd::Inspect { file } => summarize_log(&file).and_then(|s| {
            let js = serde_json::to_string_pretty(&s).map_err(|source| SupervisorError::Json {
                context: "summary",
                source,
            })?;
            println!("{js}");
            Ok(())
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

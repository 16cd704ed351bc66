//! The drive child process: finding `cdpr-drive-sim` (and the `cdpr-guard` binary), starting,
//! watching and stopping it ([`DriveChild`]: its exit is seen at once and its error kept, so a
//! command fails fast with the drive's own message), the robot a scenario is flown with
//! ([`resolve_robot`]), and the looping nominal scenario that soaks and kill campaigns fly.

use std::collections::VecDeque;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use crate::error::GuardError;

use crate::rt;
use crate::setup::err;

/// `cdpr-drive-sim` next to this binary (built on demand with the same profile).
pub fn drive_sim_binary() -> Result<PathBuf, GuardError> {
    sibling_binary("cdpr-drive-sim", "cargo build cdpr-drive-sim")
}

/// The `cdpr-guard` daemon binary next to this binary (built on demand with the same
/// profile): what `cdpr-guard-tools kill-campaign` starts and kills.
pub fn guard_binary() -> Result<PathBuf, GuardError> {
    sibling_binary("cdpr-guard", "cargo build cdpr-guard")
}

/// The binary `name` (of the package of the same name) in this binary's folder, built there
/// with `cargo build` (same profile) when missing.
fn sibling_binary(name: &'static str, build: &'static str) -> Result<PathBuf, GuardError> {
    let exe = std::env::current_exe().map_err(|e| err("current_exe", e))?;
    let dir = exe.parent().map(Path::to_path_buf).unwrap_or_default();
    let candidate = dir.join(name);
    if candidate.exists() {
        return Ok(candidate);
    }
    let release = dir.ends_with("release");
    eprintln!("cdpr-guard: building {name} ...");
    let mut c = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    c.args(["build", "-p", name, "--bin", name]);
    if release {
        c.arg("--release");
    }
    let st = c.status().map_err(|e| err(build, e))?;
    if st.success() && candidate.exists() {
        Ok(candidate)
    } else {
        Err(err(name, format!("not found next to {}", exe.display())))
    }
}

fn drive_command(
    robot: &Path,
    scenario: &Path,
    instance: &str,
    truth_json: &Path,
) -> Result<Command, GuardError> {
    let bin = drive_sim_binary()?;
    let mut c = Command::new(&bin);
    c.arg("--scenario")
        .arg(scenario)
        .arg("--robot")
        .arg(robot)
        .arg("--instance")
        .arg(instance)
        .arg("--truth-json")
        .arg(truth_json)
        .stdout(Stdio::null());
    Ok(c)
}

/// Lines of the drive's stderr kept for an error message.
const TAIL_LINES: usize = 20;

/// A drive child whose stderr is echoed to ours (its last lines kept) and whose exit is
/// watched by a helper thread (20 ms polls): [`Self::exited`] is the flag the daemon loop
/// reads to stop at once when the drive ended before its first sample.
pub struct DriveChild {
    child: Arc<Mutex<Child>>,
    exited: Arc<AtomicBool>,
    status: Arc<Mutex<Option<ExitStatus>>>,
    tail: Arc<Mutex<VecDeque<String>>>,
    quit: Arc<AtomicBool>,
    threads: Vec<JoinHandle<()>>,
    pid: u32,
}

/// How a watched drive ended.
#[derive(Debug, Clone)]
pub struct DriveEnd {
    /// The exit status if the drive exited by itself (before it was asked to stop).
    pub exited_by_itself: Option<ExitStatus>,
    /// Its last stderr lines.
    pub stderr_tail: String,
}

impl DriveEnd {
    /// `... exited with <status>: <stderr tail>` for an error message.
    pub fn describe(&self) -> String {
        let how = self
            .exited_by_itself
            .map_or_else(|| "was stopped".to_string(), |s| format!("exited ({s})"));
        if self.stderr_tail.is_empty() {
            format!("the drive {how}")
        } else {
            format!("the drive {how}: {}", self.stderr_tail)
        }
    }
}

impl DriveChild {
    /// Starts `cdpr-drive-sim` on `scenario` for `robot` on instance `instance` and watches it.
    ///
    /// # Errors
    /// The binary is missing or cannot be spawned.
    pub fn spawn(
        robot: &Path,
        scenario: &Path,
        instance: &str,
        truth_json: &Path,
    ) -> Result<Self, GuardError> {
        let mut child = drive_command(robot, scenario, instance, truth_json)?
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| err("spawn cdpr-drive-sim", e))?;
        let pid = child.id();
        let tail = Arc::new(Mutex::new(VecDeque::with_capacity(TAIL_LINES)));
        let mut threads = Vec::new();
        if let Some(stderr) = child.stderr.take() {
            let tail2 = Arc::clone(&tail);
            let echo = std::thread::Builder::new()
                .name("cdpr-drive-stderr".into())
                .spawn(move || {
                    for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                        eprintln!("{line}");
                        if let Ok(mut t) = tail2.lock() {
                            if t.len() == TAIL_LINES {
                                t.pop_front();
                            }
                            t.push_back(line);
                        }
                    }
                })
                .map_err(|e| err("spawn drive stderr reader", e))?;
            threads.push(echo);
        }
        let child = Arc::new(Mutex::new(child));
        let exited = Arc::new(AtomicBool::new(false));
        let status = Arc::new(Mutex::new(None));
        let quit = Arc::new(AtomicBool::new(false));
        let (c2, e2, s2, q2) = (
            Arc::clone(&child),
            Arc::clone(&exited),
            Arc::clone(&status),
            Arc::clone(&quit),
        );
        let watch = std::thread::Builder::new()
            .name("cdpr-drive-watch".into())
            .spawn(move || {
                while !q2.load(Ordering::Relaxed) {
                    let got = c2.lock().ok().and_then(|mut c| c.try_wait().ok().flatten());
                    if let Some(st) = got {
                        if let Ok(mut s) = s2.lock() {
                            *s = Some(st);
                        }
                        e2.store(true, Ordering::Release);
                        return;
                    }
                    std::thread::sleep(Duration::from_millis(20));
                }
            })
            .map_err(|e| err("spawn drive watcher", e))?;
        threads.push(watch);
        Ok(Self {
            child,
            exited,
            status,
            tail,
            quit,
            threads,
            pid,
        })
    }

    /// Set once the drive process has exited (by itself).
    pub fn exited(&self) -> Arc<AtomicBool> {
        Arc::clone(&self.exited)
    }

    /// Process id.
    pub fn id(&self) -> u32 {
        self.pid
    }

    /// Its exit status, if it already exited by itself.
    pub fn exit_status(&self) -> Option<ExitStatus> {
        self.status.lock().ok().and_then(|s| *s)
    }

    /// Stops the drive (SIGTERM, then SIGKILL after 2 s) unless it already exited, and
    /// reports how it ended.
    pub fn finish(mut self) -> DriveEnd {
        // the watcher first (it returns within one poll), so its verdict is final
        self.quit.store(true, Ordering::Relaxed);
        let mut threads = std::mem::take(&mut self.threads);
        let watch = threads.pop();
        if let Some(w) = watch {
            let _ = w.join();
        }
        let exited_by_itself = if self.exited.load(Ordering::Acquire) {
            self.exit_status()
        } else {
            if let Ok(mut c) = self.child.lock() {
                stop_child(&mut c);
            }
            None
        };
        // the stderr reader ends with the drive's stderr
        for t in threads {
            let _ = t.join();
        }
        let stderr_tail = self
            .tail
            .lock()
            .map(|t| t.iter().cloned().collect::<Vec<_>>().join(" | "))
            .unwrap_or_default();
        DriveEnd {
            exited_by_itself,
            stderr_tail,
        }
    }
}

/// The robot a scenario is flown with: `robot` if given, else the scenario's own `robot`.
/// A given robot that is not the scenario's (another config hash) is refused, naming both.
///
/// # Errors
/// Unreadable scenario or robot files; a robot that is not the scenario's.
pub fn resolve_robot(robot: Option<&Path>, scenario: &Path) -> Result<PathBuf, GuardError> {
    let sc =
        cdpr_drive_sim::Scenario::from_toml_path(scenario).map_err(|e| cfg_err(scenario, e))?;
    let Some(given) = robot else {
        return Ok(sc.robot_path);
    };
    let load = |p: &Path| cdpr_model::Robot::from_toml_path(p).map_err(|e| cfg_err(p, e));
    let (own, other) = (load(&sc.robot_path)?, load(given)?);
    if own.config_hash() != other.config_hash() {
        return Err(cfg_err(
            scenario,
            format!(
                "scenario {:?} is for robot {:?} ({}), not robot {:?} ({}); leave out --robot to \
                 fly it with its own robot",
                sc.name,
                own.name(),
                sc.robot_path.display(),
                other.name(),
                given.display()
            ),
        ));
    }
    Ok(given.to_path_buf())
}

/// SIGTERM, then SIGKILL after 2 s.
pub fn stop_child(child: &mut Child) {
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

fn cfg_err(path: &Path, message: impl std::fmt::Display) -> GuardError {
    GuardError::Config {
        path: path.display().to_string(),
        message: message.to_string(),
    }
}

/// Writes `<out>/<name>.toml`: `scenario` without its faults and expectations, its waypoints
/// flown forth and back (same segment durations) until `duration_s`, for `robot`.
pub fn write_looping_scenario(
    scenario: &Path,
    robot: &Path,
    duration_s: f64,
    out: &Path,
    name: &str,
) -> Result<PathBuf, GuardError> {
    let text = std::fs::read_to_string(scenario).map_err(|e| cfg_err(scenario, e))?;
    let mut doc: toml::Table = toml::from_str(&text).map_err(|e| cfg_err(scenario, e))?;
    doc.remove("faults");
    doc.remove("expect");
    let robot_abs = std::fs::canonicalize(robot).map_err(|e| cfg_err(robot, e))?;
    doc.insert("name".into(), toml::Value::String(name.into()));
    doc.insert(
        "description".into(),
        toml::Value::String(format!(
            "nominal flight looping (from {})",
            scenario.display()
        )),
    );
    doc.insert(
        "robot".into(),
        toml::Value::String(robot_abs.display().to_string()),
    );
    doc.insert("duration_s".into(), toml::Value::Float(duration_s));
    let wps = doc
        .get("trajectory")
        .and_then(|t| t.get("waypoints"))
        .and_then(toml::Value::as_array)
        .cloned()
        .ok_or_else(|| cfg_err(scenario, "trajectory.waypoints missing"))?;
    let times: Vec<f64> = wps
        .iter()
        .map(|w| {
            w.get("t_s")
                .and_then(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
                .unwrap_or(f64::NAN)
        })
        .collect();
    let positions: Vec<toml::Value> = wps
        .iter()
        .map(|w| {
            w.get("position_m")
                .cloned()
                .unwrap_or(toml::Value::Array(vec![]))
        })
        .collect();
    if wps.len() < 2
        || times
            .windows(2)
            .any(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
    {
        return Err(cfg_err(scenario, "need >= 2 waypoints, increasing times"));
    }
    let seg: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
    let mut looped = Vec::new();
    let mut t = times[0];
    let mut k = 0usize;
    let mut forward = true;
    let wp = |t_s: f64, p: &toml::Value| {
        let mut m = toml::Table::new();
        m.insert("t_s".into(), toml::Value::Float(t_s));
        m.insert("position_m".into(), p.clone());
        toml::Value::Table(m)
    };
    looped.push(wp(t, &positions[0]));
    while t < duration_s {
        let (next, dt) = if forward {
            (k + 1, seg[k])
        } else {
            (k - 1, seg[k - 1])
        };
        t += dt;
        looped.push(wp(t, &positions[next]));
        k = next;
        if k == positions.len() - 1 {
            forward = false;
        } else if k == 0 {
            forward = true;
        }
    }
    if let Some(toml::Value::Table(tr)) = doc.get_mut("trajectory") {
        tr.insert("waypoints".into(), toml::Value::Array(looped));
    }
    std::fs::create_dir_all(out).map_err(|e| cfg_err(out, e))?;
    let path = out.join(format!("{name}.toml"));
    let body = toml::to_string(&doc).map_err(|e| cfg_err(&path, e))?;
    std::fs::write(&path, body).map_err(|e| cfg_err(&path, e))?;
    // the drive must accept it
    cdpr_drive_sim::Scenario::from_toml_path(&path).map_err(|e| cfg_err(&path, e))?;
    Ok(path)
}

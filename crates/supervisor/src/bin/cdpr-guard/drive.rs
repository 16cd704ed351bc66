//! The drive child process: finding `cdpr-drive-sim`, starting and stopping it, and the
//! looping nominal scenario that soaks and kill campaigns fly.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use supervisor::SupervisorError;

use crate::{err, rt};

/// `cdpr-drive-sim` next to this binary (built on demand with the same profile).
pub fn drive_sim_binary() -> Result<PathBuf, SupervisorError> {
    let exe = std::env::current_exe().map_err(|e| err("current_exe", e))?;
    let dir = exe.parent().map(Path::to_path_buf).unwrap_or_default();
    let candidate = dir.join("cdpr-drive-sim");
    if candidate.exists() {
        return Ok(candidate);
    }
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

/// Starts the drive on `scenario` for `robot` on iceoryx2 instance `instance`.
pub fn spawn_drive(
    robot: &Path,
    scenario: &Path,
    instance: &str,
    truth_json: &Path,
) -> Result<Child, SupervisorError> {
    let bin = drive_sim_binary()?;
    Command::new(&bin)
        .arg("--scenario")
        .arg(scenario)
        .arg("--robot")
        .arg(robot)
        .arg("--instance")
        .arg(instance)
        .arg("--truth-json")
        .arg(truth_json)
        .stdout(Stdio::null())
        .spawn()
        .map_err(|e| err("spawn cdpr-drive-sim", e))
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

fn cfg_err(path: &Path, message: impl std::fmt::Display) -> SupervisorError {
    SupervisorError::Config {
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
) -> Result<PathBuf, SupervisorError> {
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

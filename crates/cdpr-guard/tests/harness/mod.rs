//! Process harness for the reliability tests (issue 8): runs `cdpr-guard demo`, or spawns
//! `cdpr-guard run` and `cdpr-drive-sim` as separate processes on a unique iceoryx2 instance
//! (`rel-<tag>-<pid>-<ns>`, so parallel tests never share services), sends them signals with
//! the `kill` utility (no `unsafe` in the tests), observes the wire from the test process
//! (a subscriber on the sample and command services) and reads back the daemon's MCAP.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::{Duration, Instant};

use cdpr_guard::record::CommandMsg;
use cdpr_guard::summary::{LogContents, Summary, read_log};
use cdpr_wire::{EncoderSample, TensionCommand};

/// Repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A file under `configs/`.
pub fn config(rel: &str) -> PathBuf {
    root().join("configs").join(rel)
}

/// The `cdpr-guard` binary under test.
pub fn guard_bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_cdpr-guard"))
}

/// The `cdpr-drive-sim` binary next to `cdpr-guard` (where `cdpr-guard demo` looks for it),
/// brought up to date once per test process with the same profile (`cargo build` is a no-op
/// when it is current; a stale drive binary would miss new fault kinds).
pub fn drive_bin() -> PathBuf {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| {
        let dir = guard_bin().parent().unwrap().to_path_buf();
        let mut c = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
        c.args([
            "build",
            "-q",
            "-p",
            "cdpr-drive-sim",
            "--bin",
            "cdpr-drive-sim",
        ]);
        if dir.ends_with("release") {
            c.arg("--release");
        }
        assert!(c.status().unwrap().success(), "building cdpr-drive-sim");
        let p = dir.join("cdpr-drive-sim");
        assert!(p.exists(), "{} missing", p.display());
        p
    })
    .clone()
}

/// A unique instance name.
pub fn instance(tag: &str) -> String {
    format!(
        "rel-{tag}-{}-{}",
        std::process::id(),
        cdpr_wire::monotonic_ns()
    )
}

/// A fresh output folder.
pub fn out_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "cdpr-guard-rel-{tag}-{}-{}",
        std::process::id(),
        cdpr_wire::monotonic_ns()
    ));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Result of one `cdpr-guard demo` run.
pub struct Demo {
    /// Scenario name (file stem).
    pub name: String,
    /// Output folder (run.mcap, summary.json, truth.json).
    pub out: PathBuf,
    /// The scenario's robot.
    pub robot: cdpr_model::Robot,
    /// The scenario.
    pub scenario: cdpr_drive_sim::Scenario,
    /// summary.json.
    pub summary: Summary,
    /// truth.json of the drive.
    pub truth: serde_json::Value,
}

impl Demo {
    /// Runs `cdpr-guard demo` on a scenario file (robot from the scenario).
    pub fn run(scenario: &Path) -> Demo {
        let name = scenario.file_stem().unwrap().to_string_lossy().into_owned();
        let sc = cdpr_drive_sim::Scenario::from_toml_path(scenario).unwrap();
        let robot = cdpr_model::Robot::from_toml_path(&sc.robot_path).unwrap();
        let out = out_dir(&name);
        let _ = drive_bin();
        let st = Command::new(guard_bin())
            .env("CDPR_GUARD_NO_RT", "1")
            .arg("demo")
            .arg("--robot")
            .arg(&sc.robot_path)
            .arg("--scenario")
            .arg(scenario)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert!(
            st.status.success(),
            "{name}: demo failed: {}",
            String::from_utf8_lossy(&st.stderr)
        );
        let summary: Summary =
            serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
        let truth = serde_json::from_slice(&std::fs::read(out.join("truth.json")).unwrap())
            .unwrap_or(serde_json::Value::Null);
        Demo {
            name,
            out,
            robot,
            scenario: sc,
            summary,
            truth,
        }
    }

    /// The recorded log.
    pub fn mcap(&self) -> PathBuf {
        self.out.join("run.mcap")
    }

    /// Removes the output folder.
    pub fn cleanup(&self) {
        std::fs::remove_dir_all(&self.out).ok();
    }
}

/// Spawns `cdpr-guard run` (1 kHz daemon) on `instance`, recording to `mcap`.
pub fn spawn_guard(robot: &Path, instance: &str, mcap: &Path, arm: bool, duration_s: f64) -> Child {
    // the drive binary is built (on demand, possibly for minutes on a cold target) before any
    // guard starts its run time, so a test's guard never spends it waiting for a build
    drive_bin();
    let mut c = Command::new(guard_bin());
    c.env("CDPR_GUARD_NO_RT", "1")
        .arg("run")
        .arg("--robot")
        .arg(robot)
        .args(["--instance", instance])
        .arg("--mcap")
        .arg(mcap)
        .args(["--duration-s", &duration_s.to_string()])
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    if arm {
        c.arg("--arm");
    }
    c.spawn().unwrap()
}

/// Spawns `cdpr-drive-sim` on `instance`, writing its ground truth to `truth`.
pub fn spawn_drive(
    scenario: &Path,
    robot: &Path,
    instance: &str,
    truth: &Path,
    duration_s: f64,
) -> Child {
    Command::new(drive_bin())
        .arg("--scenario")
        .arg(scenario)
        .arg("--robot")
        .arg(robot)
        .args(["--instance", instance])
        .arg("--truth-json")
        .arg(truth)
        .args(["--duration-s", &duration_s.to_string()])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Sends `sig` (`STOP`, `CONT`, `KILL`, `TERM`) to a child.
pub fn signal(child: &Child, sig: &str) {
    let st = Command::new("kill")
        .args(["-s", sig, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success(), "kill -s {sig}");
}

/// Waits up to `secs` for a child to exit; kills it otherwise. Returns the exit code.
pub fn wait_exit(child: &mut Child, secs: f64) -> Option<i32> {
    let end = Instant::now() + Duration::from_secs_f64(secs);
    while Instant::now() < end {
        if let Some(st) = child.try_wait().unwrap() {
            return st.code();
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let _ = child.kill();
    let _ = child.wait();
    None
}

/// Stops a child cleanly (SIGTERM), waiting up to 5 s.
pub fn stop(child: &mut Child) -> Option<i32> {
    if child.try_wait().unwrap().is_none() {
        signal(child, "TERM");
    }
    wait_exit(child, 5.0)
}

/// The child's stderr (after it exited).
pub fn stderr_of(child: &mut Child) -> String {
    use std::io::Read;
    let mut s = String::new();
    if let Some(e) = child.stderr.as_mut() {
        let _ = e.read_to_string(&mut s);
    }
    s
}

/// One sample seen on the wire by the observer.
#[derive(Debug, Clone, Copy)]
pub struct SeenSample {
    /// Observer receive time, ns (CLOCK_MONOTONIC).
    pub rx_ns: u64,
    /// Drive session.
    pub session: u64,
    /// Sequence.
    pub seq: u64,
    /// Drive stamp, ns.
    pub t_ns: u64,
    /// `DriveState` code (0 nominal, 1 following guard, 2 local stop).
    pub drive_state: u32,
}

/// One command seen on the wire by the observer.
#[derive(Debug, Clone, Copy)]
pub struct SeenCommand {
    /// Observer receive time, ns.
    pub rx_ns: u64,
    /// Guard session.
    pub session: u64,
    /// Answered sample sequence.
    pub answers_seq: u64,
    /// Wire mode code.
    pub mode: u32,
    /// Commanded tensions, N (the frame's slots; `n_cables` of them meaningful).
    pub tension_n: [f64; cdpr_wire::MAX_CABLES],
    /// Cable count of the frame.
    pub n_cables: u32,
    /// The frame passes its own checks (CRC, codes, finite values).
    pub valid: bool,
}

/// One supervisor status seen on the wire by the observer.
#[derive(Debug, Clone, Copy)]
pub struct SeenStatus {
    /// Observer receive time, ns.
    pub rx_ns: u64,
    /// `SupervisorMode` code (1 Disarmed, 2 Monitor, 3 Recovery, 4 Hold, 5 SafeStop).
    pub mode: u32,
    /// Alarm bits (`cdpr_wire::ALARM_*`).
    pub alarm_flags: u32,
    /// Cable count the frame names.
    pub n_cables: u32,
    /// The frame passes its own checks (CRC, codes, counts).
    pub valid: bool,
    /// Estimated position, world frame, m.
    pub position_m: [f64; 3],
    /// Estimated velocity, world frame, m/s.
    pub velocity_m_s: [f64; 3],
    /// Estimated orientation, rotation vector platform -> world, rad.
    pub orientation_rad: [f64; 3],
    /// Estimated angular velocity, world frame, rad/s.
    pub angular_rate_rad_s: [f64; 3],
    /// Per cable: 0 not evaluated, else the `PlanKind` code a break now would use.
    pub readiness_kind: [u8; cdpr_wire::MAX_CABLES],
}

/// A wire observer in the test process: a node subscribed to the sample, command and status
/// services of an instance (it publishes nothing).
pub struct Observer {
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
    /// Samples seen.
    pub samples: Arc<Mutex<Vec<SeenSample>>>,
    /// Commands seen.
    pub commands: Arc<Mutex<Vec<SeenCommand>>>,
    /// Statuses seen.
    pub statuses: Arc<Mutex<Vec<SeenStatus>>>,
    /// Observer time at which its subscribers were up, ns (CLOCK_MONOTONIC, read by the
    /// observer thread right after creating them): it can see only frames published after
    /// this, and every frame published after it reaches its queues.
    pub started_ns: u64,
}

impl Observer {
    /// Starts observing `instance` for the robot with `hash`.
    pub fn start(instance: &str, hash: u64) -> Observer {
        cdpr_wire::quiet_iceoryx2_logs();
        let stop = Arc::new(AtomicBool::new(false));
        let samples = Arc::new(Mutex::new(Vec::with_capacity(100_000)));
        let commands = Arc::new(Mutex::new(Vec::with_capacity(100_000)));
        let statuses = Arc::new(Mutex::new(Vec::with_capacity(100_000)));
        let (s2, c2, st2) = (samples.clone(), commands.clone(), stop.clone());
        let m2 = statuses.clone();
        let inst = instance.to_string();
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let thread = std::thread::Builder::new()
            .name("rel-observer".into())
            .spawn(move || {
                let names = cdpr_wire::ServiceNames::new(&inst);
                let node = cdpr_wire::create_node("rel-observer").unwrap();
                let ss = cdpr_wire::open_sample_service(&node, &names, hash).unwrap();
                let cs = cdpr_wire::open_command_service(&node, &names, hash).unwrap();
                let sub_s = ss.subscriber_builder().create().unwrap();
                let sub_c = cs.subscriber_builder().create().unwrap();
                let ms = cdpr_wire::open_status_service(&node, &names, hash).unwrap();
                let sub_m = ms.subscriber_builder().create().unwrap();
                // every frame published from now on reaches the subscribers
                ready_tx.send(cdpr_wire::monotonic_ns()).unwrap();
                while !st2.load(Ordering::Relaxed) {
                    while let Ok(Some(s)) = sub_s.receive() {
                        let f: &EncoderSample = &s;
                        s2.lock().unwrap().push(SeenSample {
                            rx_ns: cdpr_wire::monotonic_ns(),
                            session: f.header.session_id,
                            seq: f.header.seq,
                            t_ns: f.header.t_mono_ns,
                            drive_state: f.drive_state,
                        });
                    }
                    while let Ok(Some(c)) = sub_c.receive() {
                        let f: &TensionCommand = &c;
                        c2.lock().unwrap().push(SeenCommand {
                            rx_ns: cdpr_wire::monotonic_ns(),
                            session: f.header.session_id,
                            answers_seq: f.answers_seq,
                            mode: f.mode,
                            tension_n: f.tension_n,
                            n_cables: f.n_cables,
                            valid: cdpr_wire::Frame::validate(f).is_ok(),
                        });
                    }
                    while let Ok(Some(m)) = sub_m.receive() {
                        let f: &cdpr_wire::SupervisorStatus = &m;
                        m2.lock().unwrap().push(SeenStatus {
                            rx_ns: cdpr_wire::monotonic_ns(),
                            mode: f.mode,
                            alarm_flags: f.alarm_flags,
                            n_cables: f.n_cables,
                            valid: cdpr_wire::Frame::validate(f).is_ok(),
                            position_m: f.position_m,
                            velocity_m_s: f.velocity_m_s,
                            orientation_rad: f.orientation_rad,
                            angular_rate_rad_s: f.angular_rate_rad_s,
                            readiness_kind: f.readiness_kind,
                        });
                    }
                    std::thread::sleep(Duration::from_micros(200));
                }
            })
            .unwrap();
        let started_ns = ready_rx.recv_timeout(Duration::from_secs(10)).unwrap();
        Observer {
            started_ns,
            stop,
            thread: Some(thread),
            samples,
            commands,
            statuses,
        }
    }

    /// Waits (up to `secs`) until the daemon is armed and flying on the drive's samples: a
    /// status in `Monitor` and a command answering a sample (`answers_seq > 0`), both seen
    /// by this observer. Fault injection must start only after this point: the processes
    /// start at host speed, so a fixed sleep after spawning them is a race on a loaded host
    /// (the first sample may reach the daemon after the fault was injected). Returns the
    /// observer time at which it was reached, `None` on timeout.
    pub fn wait_armed(&self, secs: f64) -> Option<u64> {
        let end = Instant::now() + Duration::from_secs_f64(secs);
        while Instant::now() < end {
            let monitor = self
                .statuses
                .lock()
                .unwrap()
                .iter()
                .rfind(|s| s.mode == cdpr_wire::SupervisorMode::Monitor as u32)
                .map(|s| s.rx_ns);
            let answered = self
                .commands
                .lock()
                .unwrap()
                .iter()
                .rfind(|c| c.answers_seq > 0)
                .map(|c| c.rx_ns);
            if let (Some(a), Some(b)) = (monitor, answered) {
                return Some(a.max(b));
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        None
    }

    /// Stops the observer thread (drops its node).
    pub fn finish(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            t.join().unwrap();
        }
    }
}

impl Drop for Observer {
    fn drop(&mut self) {
        self.finish();
    }
}

/// iceoryx2 resources on this host: `(service files of instance, iceoryx2 shared-memory
/// objects host-wide)`. The static service descriptions (`<tmp>/iceoryx2/services/*.service`)
/// name their service in clear, so the first count is this instance's alone; iceoryx2 removes
/// a service's description together with its shared-memory segments when its last node goes.
/// The `/dev/shm/iox2_*` segment names carry port ids, not the service name, so the second
/// count covers every iceoryx2 user of the host (report only: other tests run in parallel).
pub fn ipc_resources(instance: &str) -> (usize, usize) {
    let dir = std::env::temp_dir().join("iceoryx2/services");
    let needle = format!("\"cdpr-guard/{instance}/");
    let services = std::fs::read_dir(&dir).map_or(0, |rd| {
        rd.flatten()
            .filter(|e| {
                std::fs::read(e.path()).is_ok_and(|t| String::from_utf8_lossy(&t).contains(&needle))
            })
            .count()
    });
    let shm = std::fs::read_dir("/dev/shm").map_or(0, |rd| {
        rd.flatten()
            .filter(|e| e.file_name().to_string_lossy().starts_with("iox2_"))
            .count()
    });
    (services, shm)
}

/// Figures of a daemon run read from its MCAP.
#[derive(Debug, Default, Clone)]
pub struct Figures {
    /// Cycles logged.
    pub cycles: usize,
    /// Commands with a non-finite tension or torque.
    pub non_finite: usize,
    /// Non-Monitor commands with a healthy cable outside its bounds or a broken cable != 0.
    pub out_of_bounds: usize,
    /// Mode sequence `(cycle, now_ns, mode)`.
    pub modes: Vec<(usize, u64, String)>,
    /// Breaks `(cycle, cable)`.
    pub breaks: Vec<(usize, usize)>,
    /// Plan selections `(cycle, kind)`.
    pub plans: Vec<(usize, String)>,
    /// Largest wall gap between consecutive daemon cycles, ms.
    pub max_cycle_gap_ms: f64,
}

/// Reads a daemon log and computes its figures (`bounds`: per cable `[min, max]`, N).
pub fn figures(log: &LogContents, bounds: &[(f64, f64)]) -> Figures {
    let mut f = Figures {
        cycles: log.cycles.len(),
        ..Figures::default()
    };
    let mut broken: Vec<usize> = Vec::new();
    let mut last_now = None;
    for (k, (input, cmd, _, mode, plan)) in log.cycles.iter().enumerate() {
        if let Some(prev) = last_now {
            let gap = (input.now_ns - prev) as f64 * 1e-6;
            f.max_cycle_gap_ms = f.max_cycle_gap_ms.max(gap);
        }
        last_now = Some(input.now_ns);
        if let Some(m) = mode {
            f.modes.push((k, m.now_ns, m.to.clone()));
            if let Some(c) = m.break_detected {
                f.breaks.push((k, c));
                broken.push(c);
            }
        }
        if let Some(p) = plan {
            f.plans.push((k, p.kind.clone()));
        }
        if cmd
            .tension_n
            .iter()
            .chain(&cmd.torque_nm)
            .any(|x| !x.is_finite())
        {
            f.non_finite += 1;
        }
        if cmd.mode != "Monitor" && out_of_bounds(cmd, bounds, &broken) {
            f.out_of_bounds += 1;
        }
    }
    f
}

fn out_of_bounds(cmd: &CommandMsg, bounds: &[(f64, f64)], broken: &[usize]) -> bool {
    cmd.tension_n.iter().enumerate().any(|(i, t)| {
        if broken.contains(&i) {
            *t != 0.0
        } else {
            let (lo, hi) = bounds[i];
            *t < lo - 1e-9 || *t > hi + 1e-9
        }
    })
}

/// Per cable tension bounds of a robot.
pub fn bounds(robot: &cdpr_model::Robot) -> Vec<(f64, f64)> {
    robot
        .cables()
        .iter()
        .map(|c| (c.tension_min_n, c.tension_max_n))
        .collect()
}

/// Reads a log (finished or crash-truncated).
pub fn log(path: &Path) -> LogContents {
    read_log(path).unwrap()
}

/// The tuning `cdpr-guard run` / `demo` build their core with (`daemon_config()` in the
/// binary's main.rs): stale after 100 empty cycles, samples older than 200 ms rejected.
pub fn daemon_tuning() -> supervisor::SupervisorConfig {
    supervisor::SupervisorConfig {
        stale_cycles: 100,
        max_sample_age_ns: 200_000_000,
        ..supervisor::SupervisorConfig::default()
    }
}

/// The tuning recorded in a log's metadata (`supervisor_config`).
pub fn recorded_tuning(path: &Path) -> Option<supervisor::SupervisorConfig> {
    let log = read_log(path).ok()?;
    cdpr_guard::replay::recorded_config(&log.meta).ok()
}

/// Asserts the log replays bit for bit (SUP-REQ-013) through a fresh core with the daemon's
/// tuning and returns its cycle count. (The recorded `supervisor_config` is checked against
/// the daemon's tuning separately by `tests/e2e_replay.rs`.)
pub fn assert_replays(path: &Path, robot: &cdpr_model::Robot, what: &str) -> usize {
    let rep = cdpr_guard::replay::replay_log_with_config(path, robot, daemon_tuning()).unwrap();
    assert!(
        rep.mismatched_cycles == 0 && rep.cycles > 0 && rep.contiguous,
        "{what}: replay: {} mismatched of {}, contiguous {}, first {:?}",
        rep.mismatched_cycles,
        rep.cycles,
        rep.contiguous,
        rep.first_mismatch
    );
    println!("{what}: replayed {} cycles bit for bit", rep.cycles);
    rep.cycles
}

/// Commands the drive itself counted (its `truth.json`), as opposed to the guard's own
/// `commands_sent` (which the core increments on every step, so `commands_sent == cycles`
/// holds by construction): `(received, span)`. `received` = command frames the drive process
/// received that pass their frame checks (`commands_received`: every frame, also one that a
/// later frame of the same drive cycle replaced); `span` = the drive cycles from the first to
/// the last valid, fresh command it took.
pub fn drive_commands(truth: &serde_json::Value, period_s: f64) -> (u64, u64) {
    let received = truth["commands_received"]
        .as_u64()
        .expect("truth.json: commands_received");
    let first = truth["first_valid_command_at_s"]
        .as_f64()
        .expect("the drive took a valid command");
    let last = truth["last_valid_command_at_s"].as_f64().unwrap();
    let span = ((last - first) / period_s).round() as u64 + 1;
    (received, span)
}

/// Asserts from the drive's ground truth that it received command frames from the guard
/// numbering at least `min_fraction` of its cycles between the first and the last valid
/// command (the guard sends one per 1 ms of wall time; the drive's cycles are simulated and
/// fall behind the wall clock on a loaded host, never ahead, so fewer frames than cycles
/// means the guard did not send: 20 missing in a row trip the drive's watchdog), no more
/// than the guard says it sent (`guard_sent`, its `commands_sent`), and that no command it
/// took failed its checks (CRC, mode, config hash, cable count).
pub fn assert_drive_received_commands(
    truth: &serde_json::Value,
    period_s: f64,
    min_fraction: f64,
    guard_sent: u64,
    what: &str,
) {
    let invalid = truth["commands_invalid"].as_u64().unwrap();
    assert_eq!(invalid, 0, "{what}: the drive rejected {invalid} commands");
    let (received, span) = drive_commands(truth, period_s);
    println!(
        "{what}: the drive received {received} commands in {span} cycles ({:.2} %), took {} \
         ({} stale)",
        100.0 * received as f64 / span as f64,
        truth["commands_valid"],
        truth["commands_stale"]
    );
    assert!(
        received as f64 >= min_fraction * span as f64,
        "{what}: the drive received {received} commands in {span} cycles"
    );
    assert!(
        received <= guard_sent,
        "{what}: the drive received {received} commands, the guard sent {guard_sent}"
    );
}

/// Asserts that the daemon of `log` published a command on (nearly) every cycle, counted by
/// the test's wire observer (`seen`: its commands; `observer_started_ns`: when it subscribed),
/// not by the core (whose `commands_sent` is incremented on every step, so
/// `cycles - commands_sent == 0` holds by construction). Window: from the later of the first
/// logged cycle and the observer's start to the last logged cycle (daemon clock =
/// CLOCK_MONOTONIC = observer clock). In the window the observer must have received at least
/// `min_fraction` of the logged cycles (it drains its queue of
/// `Qos::COMMANDS.subscriber_max_buffer_size` frames every 0.2 ms: a frame is lost only if
/// the observer thread is descheduled for longer than that queue lasts, and the last
/// commands of the window may arrive after its end) and at most the logged cycles plus one
/// queue of frames published before the window plus the records the recorder dropped (a
/// command nobody published cannot be seen). Returns `(seen, cycles)` in the window.
pub fn assert_commands_seen(
    seen: &[SeenCommand],
    observer_started_ns: u64,
    log: &LogContents,
    min_fraction: f64,
    what: &str,
) -> (usize, usize) {
    let first = log.cycles.first().expect("cycles logged").0.now_ns;
    let end = log.cycles.last().unwrap().0.now_ns;
    let start = first.max(observer_started_ns);
    assert!(
        start < end,
        "{what}: the observer started after the daemon's last cycle"
    );
    let cycles = log
        .cycles
        .iter()
        .filter(|c| (start..=end).contains(&c.0.now_ns))
        .count();
    let n_seen = seen
        .iter()
        .filter(|c| (start..=end).contains(&c.rx_ns))
        .count();
    let drops = log.counters.as_ref().map_or(0, |c| c.recorder_drops) as usize;
    let queue = cdpr_wire::Qos::COMMANDS.subscriber_max_buffer_size;
    println!(
        "{what}: the observer saw {n_seen} commands in {cycles} logged daemon cycles \
         ({:.2} %) over {:.3} s (recorder drops {drops})",
        100.0 * n_seen as f64 / cycles.max(1) as f64,
        (end - start) as f64 * 1e-9
    );
    assert!(cycles > 0, "{what}: no logged cycle while the observer ran");
    assert!(
        n_seen as f64 >= min_fraction * cycles as f64,
        "{what}: the observer saw {n_seen} commands in {cycles} daemon cycles (< {min_fraction})"
    );
    assert!(
        n_seen <= cycles + queue + drops,
        "{what}: the observer saw {n_seen} commands, the daemon logged {cycles} cycles"
    );
    (n_seen, cycles)
}

/// Independent rest-point oracle (not the core's `supervisor::plan::hold_margin`, which runs
/// the same tension distribution the core uses to decide Hold): the capacity margin, N, of
/// the available wrench zonotope of the cables still attached (all but `detached`) at the
/// true platform position `p_in_world_m` (the drive's ground truth), with gravity as the
/// external wrench, by hyperplane shifting (`wec_zonotope`). The structure matrix is built
/// here from the anchors (unit vectors from the point mass to each pulley exit point), not
/// by the core's kinematics. `Inside` with margin >= 0: the remaining cables can hold the
/// platform at rest within their tension bounds; `Outside`: margin < 0 is minus the largest
/// half-space violation. Point-mass robots only (the truth gives no orientation).
pub fn rest_capacity_margin(
    robot: &cdpr_model::Robot,
    p_in_world_m: &[f64],
    detached: &[usize],
) -> wec_zonotope::MarginResult {
    use cdpr_model::MotionType;
    assert!(
        matches!(
            robot.motion(),
            MotionType::PlanarPointMass | MotionType::SpatialPointMass
        ),
        "{}: the rest-point oracle needs a point mass",
        robot.name()
    );
    let n = robot.dof();
    let attached: Vec<&cdpr_model::Cable> = robot
        .cables()
        .iter()
        .enumerate()
        .filter(|(i, _)| !detached.contains(i))
        .map(|(_, c)| c)
        .collect();
    let m = attached.len();
    let s = nalgebra::DMatrix::from_fn(n, m, |r, c| {
        let d: Vec<f64> = (0..n)
            .map(|k| attached[c].anchor_in_world[k] - p_in_world_m[k])
            .collect();
        d[r] / d.iter().map(|x| x * x).sum::<f64>().sqrt()
    });
    let lo: Vec<f64> = attached.iter().map(|c| c.tension_min_n).collect();
    let hi: Vec<f64> = attached.iter().map(|c| c.tension_max_n).collect();
    let g = robot.gravity_in_world_m_s2() * robot.mass_kg();
    let w_ext: Vec<f64> = (0..n).map(|k| g[k]).collect();
    let mut z = wec_zonotope::WrenchZonotope::new(n, m).unwrap();
    z.compute(s.as_view(), &lo, &hi, Some(&w_ext)).unwrap();
    z.capacity_margin(None).unwrap()
}

/// Whether the oracle [`rest_capacity_margin`] holds the rest point: inside the zonotope
/// (margin >= -1e-6 (1 + |m g|) N, the relative tolerance of a solver round-off), or on a
/// flat zonotope exertable. Returns the oracle's result and the verdict.
pub fn rest_point_check(
    robot: &cdpr_model::Robot,
    p_in_world_m: &[f64],
    detached: &[usize],
) -> (wec_zonotope::MarginResult, bool) {
    let r = rest_capacity_margin(robot, p_in_world_m, detached);
    let weight_n = (robot.gravity_in_world_m_s2() * robot.mass_kg()).norm();
    let held = match r.status {
        wec_zonotope::MarginStatus::Degenerate { feasible } => feasible,
        _ => r.margin >= -1e-6 * (1.0 + weight_n),
    };
    (r, held)
}

/// Asserts [`rest_point_check`] and prints the margin; returns it, N.
pub fn assert_rest_point_held(
    robot: &cdpr_model::Robot,
    p_in_world_m: &[f64],
    detached: &[usize],
    what: &str,
) -> f64 {
    let (r, held) = rest_point_check(robot, p_in_world_m, detached);
    println!(
        "{what}: rest point {p_in_world_m:?} without cables {detached:?}: capacity margin {:.4} N \
         ({:?}, face {:?})",
        r.margin, r.status, r.face
    );
    assert!(
        held,
        "{what}: rest point {p_in_world_m:?} outside the residual workspace of the cables \
         still attached: capacity margin {} N ({:?})",
        r.margin, r.status
    );
    r.margin
}

//! The flight recorder as a separate process (`cdpr-guard record` beside `cdpr-guard run
//! --recorder process` and `cdpr-drive-sim`, three processes over iceoryx2, 1 kHz):
//! - SIGKILL of the daemon: the recorder notices the death by itself, writes every record it
//!   received and finishes its file (summary + footer, no torn tail); the file is a contiguous
//!   prefix holding exactly the cycles the recorder reports, ends at most one cycle before the
//!   last status the daemon published (status k is published just before record k) and
//!   replays bit for bit;
//! - a clean stop, the recorder rotating its log: the run (every segment) holds every cycle the
//!   daemon stepped (its own count) and replays;
//! - a daemon whose recorder never subscribes fails at start-up with the service named; a wait
//!   that is not a duration is refused.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod harness;

use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use cdpr_guard::recorder::verify::check_log;
use harness::*;

const ROBOT: &str = "robots/planar_square_4.toml";

fn spawn_recorder(inst: &str, mcap: &std::path::Path, segment_s: Option<&str>) -> Child {
    let mut c = Command::new(guard_bin());
    c.arg("record");
    if let Some(s) = segment_s {
        c.args(["--mcap-segment-s", s]);
    }
    c.env("CDPR_GUARD_NO_RT", "1")
        .arg("--robot")
        .arg(config(ROBOT))
        .args(["--instance", inst])
        .arg("--mcap")
        .arg(mcap)
        .args(["--wait-s", "60"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn spawn_guard(inst: &str, duration_s: &str) -> Child {
    Command::new(guard_bin())
        .env("CDPR_GUARD_NO_RT", "1")
        .arg("run")
        .arg("--robot")
        .arg(config(ROBOT))
        .args(["--instance", inst])
        .args(["--recorder", "process"])
        .args(["--duration-s", duration_s])
        .arg("--arm")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// The recorder's exit code and its JSON report (stdout).
fn recorder_result(r: &mut Child, secs: f64) -> (Option<i32>, serde_json::Value, String) {
    let code = wait_exit(r, secs);
    let mut out = String::new();
    std::io::Read::read_to_string(r.stdout.as_mut().unwrap(), &mut out).unwrap();
    let err = stderr_of(r);
    let v = serde_json::from_str(out.trim()).unwrap_or(serde_json::Value::Null);
    (code, v, err)
}

/// Header stamps (`t_mono_ns`) of the daemon's status frames, seen from the test process.
struct StatusStamps {
    stop: Arc<AtomicBool>,
    stamps: Arc<Mutex<Vec<u64>>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl StatusStamps {
    fn start(inst: &str, hash: u64) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let stamps = Arc::new(Mutex::new(Vec::with_capacity(100_000)));
        let (s2, st2, inst) = (stop.clone(), stamps.clone(), inst.to_string());
        let (tx, rx) = std::sync::mpsc::channel();
        let thread = std::thread::Builder::new()
            .name("recproc-status".into())
            .spawn(move || {
                let names = cdpr_wire::ServiceNames::new(&inst);
                let node = cdpr_wire::create_node("recproc-status").unwrap();
                let svc = cdpr_wire::open_status_service(&node, &names, hash).unwrap();
                let sub = svc.subscriber_builder().create().unwrap();
                tx.send(()).unwrap();
                while !s2.load(Ordering::Relaxed) {
                    while let Ok(Some(m)) = sub.receive() {
                        st2.lock().unwrap().push(m.header.t_mono_ns);
                    }
                    std::thread::sleep(Duration::from_micros(200));
                }
            })
            .unwrap();
        rx.recv_timeout(Duration::from_secs(10)).unwrap();
        Self {
            stop,
            stamps,
            thread: Some(thread),
        }
    }

    fn finish(mut self) -> Vec<u64> {
        self.stop.store(true, Ordering::Relaxed);
        self.thread.take().unwrap().join().unwrap();
        std::mem::take(&mut *self.stamps.lock().unwrap())
    }
}

#[test]
fn sigkilled_daemon_loses_nothing_the_recorder_process_received() {
    let model = cdpr_model::Robot::from_toml_path(config(ROBOT)).unwrap();
    let inst = instance("recproc");
    let out = out_dir("recproc");
    let mcap = out.join("run.mcap");
    let _ = drive_bin();
    cdpr_wire::quiet_iceoryx2_logs();
    let watch = StatusStamps::start(&inst, model.config_hash());
    let mut rec = spawn_recorder(&inst, &mcap, None);
    let mut guard = spawn_guard(&inst, "30");
    let mut drive = spawn_drive(
        &config("scenarios/rel_flight.toml"),
        &config(ROBOT),
        &inst,
        &out.join("truth.json"),
        30.0,
    );
    // log until the daemon has published for a while (its status frames reach the test)
    let t0 = Instant::now();
    while watch.stamps.lock().unwrap().len() < 1500 && t0.elapsed() < Duration::from_secs(20) {
        std::thread::sleep(Duration::from_millis(20));
    }
    signal(&guard, "KILL");
    let _ = wait_exit(&mut guard, 5.0);
    let killed_at = Instant::now();
    let (code, report, err) = recorder_result(&mut rec, 15.0);
    let noticed = killed_at.elapsed();
    std::thread::sleep(Duration::from_millis(50));
    let stamps = watch.finish();
    stop(&mut drive);
    println!("recorder ended {noticed:?} after the kill: {report}");
    assert_eq!(code, Some(0), "recorder: {err}");
    assert_eq!(report["ended"], "daemon_dead", "{report}");
    assert!(
        stamps.len() >= 1500,
        "daemon published {} statuses",
        stamps.len()
    );

    let chk = check_log(&mcap).unwrap();
    assert!(
        chk.finished && !chk.torn_tail && chk.summary_messages == Some(chk.messages),
        "the recorder finished its file: {chk:?}"
    );
    assert!(chk.is_contiguous_prefix(), "{chk:?}");
    assert_eq!(Some(chk.cycles), report["cycles_written"].as_u64());
    assert_eq!(report["lost_frames"], 0, "{report}");
    assert_eq!(report["rejected_frames"], 0, "{report}");
    let log = log(&mcap);
    let last = log.counters.as_ref().unwrap();
    assert_eq!(
        Some(last.record_index),
        report["last_record_index"].as_u64()
    );
    assert_eq!(last.record_index + 1, chk.cycles, "no record index missing");
    // what the daemon published but the file lacks: at most the cycle the kill interrupted
    // between its status and its record publish
    let last_logged_ns = log.cycles.last().unwrap().0.now_ns;
    let unlogged = stamps.iter().filter(|&&t| t > last_logged_ns).count();
    assert!(
        unlogged <= 1,
        "{unlogged} published cycles missing from the file"
    );
    assert!(
        log.cycles.iter().any(|c| c.1.supervisor_mode == "Monitor"),
        "the daemon armed and supervised"
    );
    assert!(
        log.meta.contains_key("supervisor_config"),
        "run metadata came through"
    );
    let n = assert_replays(&mcap, &model, "recorder process after SIGKILL");
    assert_eq!(n as u64, chk.cycles);
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn clean_stop_records_every_cycle_the_daemon_stepped() {
    let model = cdpr_model::Robot::from_toml_path(config(ROBOT)).unwrap();
    let inst = instance("recprocend");
    let out = out_dir("recprocend");
    let mcap = out.join("run.mcap");
    let _ = drive_bin();
    let mut rec = spawn_recorder(&inst, &mcap, Some("0.6"));
    let mut guard = spawn_guard(&inst, "2.5");
    let mut drive = spawn_drive(
        &config("scenarios/rel_flight.toml"),
        &config(ROBOT),
        &inst,
        &out.join("truth.json"),
        10.0,
    );
    let gcode = wait_exit(&mut guard, 30.0);
    let gerr = stderr_of(&mut guard);
    let (code, report, err) = recorder_result(&mut rec, 15.0);
    stop(&mut drive);
    assert_eq!(gcode, Some(0), "daemon: {gerr}");
    assert_eq!(code, Some(0), "recorder: {err}");
    assert_eq!(report["ended"], "end_of_run", "{report}");
    // the daemon's own count: "stopped (policy), N steps, ..."
    let steps: u64 = gerr
        .split(" steps")
        .next()
        .and_then(|s| s.rsplit(' ').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no step count in: {gerr}"));
    // rotated by the recorder process: read, checked and replayed from the first segment
    let segs = cdpr_guard::recorder::segments::run_segments(&mcap).unwrap();
    assert!(
        segs.len() >= 3,
        "{} segments for 2.5 s at 0.6 s",
        segs.len()
    );
    assert_eq!(report["segments"].as_u64(), Some(segs.len() as u64));
    let chk = check_log(&mcap).unwrap();
    assert!(chk.finished && chk.is_contiguous_prefix(), "{chk:?}");
    assert_eq!(chk.segments, segs.len() as u64);
    assert_eq!(chk.counted_drops, 0, "{chk:?}");
    assert_eq!(chk.cycles, steps, "every stepped cycle recorded");
    let n = assert_replays(&mcap, &model, "recorder process, clean stop");
    assert_eq!(n as u64, steps);
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn a_daemon_without_its_recorder_fails_at_start_up() {
    let inst = instance("recprocnone");
    let o = Command::new(guard_bin())
        .env("CDPR_GUARD_NO_RT", "1")
        .arg("run")
        .arg("--robot")
        .arg(config(ROBOT))
        .args(["--instance", &inst])
        .args(["--recorder", "process", "--recorder-wait-s", "0.3"])
        .args(["--duration-s", "5"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("no flight recorder subscribed"), "{err}");
    assert!(err.contains(&format!("cdpr-guard/{inst}/records")), "{err}");
    // a wait that is not a duration is refused by name before anything starts
    for bad in ["-1", "NaN", "inf"] {
        let o = Command::new(guard_bin())
            .env("CDPR_GUARD_NO_RT", "1")
            .arg("run")
            .arg("--robot")
            .arg(config(ROBOT))
            .args(["--instance", &inst, "--recorder", "process"])
            .arg(format!("--recorder-wait-s={bad}"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{bad}: {err}");
        assert!(err.contains("--recorder-wait-s"), "{bad}: {err}");
    }
}

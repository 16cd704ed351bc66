//! Log rotation end to end: `cdpr-guard run --mcap-segment-s` beside `cdpr-drive-sim` (two
//! processes over iceoryx2, 1 kHz) writes a rotated flight log; from its first segment the run
//! is checked as one contiguous finished sequence across every segment and replays bit for bit
//! (SUP-REQ-013) through a fresh core, from the file's own metadata too; a SIGKILLed rotating
//! daemon leaves a contiguous replayable prefix across its segments. A segment duration that
//! is not > 0 is refused before anything starts. Wall-time figures are printed only.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod harness;

use std::process::{Command, Stdio};

use cdpr_guard::recorder::segments::{run_segments, segment_info};
use cdpr_guard::recorder::verify::{check_bytes, check_log};
use harness::*;

const ROBOT: &str = "robots/planar_square_4.toml";

#[test]
fn daemon_run_with_rotation_replays_bit_for_bit_across_segments() {
    let rp = config(ROBOT);
    let model = cdpr_model::Robot::from_toml_path(&rp).unwrap();
    let inst = instance("rot");
    let out = out_dir("rot");
    let mcap = out.join("run.mcap");
    let sc = config("scenarios/rel_flight.toml");
    let _ = drive_bin(); // built before the daemon's clock starts
    let mut guard = spawn_rotating_guard(&rp, &inst, &mcap, "3.5");
    let mut drive = spawn_drive(&sc, &rp, &inst, &out.join("truth.json"), 8.0);
    let code = wait_exit(&mut guard, 30.0);
    let err = stderr_of(&mut guard);
    stop(&mut drive);
    assert_eq!(code, Some(0), "daemon: {err}");

    let segs = run_segments(&mcap).unwrap();
    println!("rotation: {} segments for a 3.5 s run", segs.len());
    assert!(segs.len() >= 3, "{} segments: {err}", segs.len());
    let mut per_segment = 0;
    for (k, p) in segs.iter().enumerate() {
        let bytes = std::fs::read(p).unwrap();
        let alone = check_bytes(&bytes).unwrap();
        assert!(
            alone.finished && alone.is_contiguous_prefix(),
            "segment {k}: {alone:?}"
        );
        assert_eq!(segment_info(&bytes).unwrap().segment, k as u32);
        // every segment carries what a replay needs
        assert!(alone.meta.contains_key("supervisor_config"), "segment {k}");
        assert!(alone.meta.contains_key("config_hash"), "segment {k}");
        per_segment += alone.cycles;
    }
    let run = check_log(&mcap).unwrap();
    assert!(run.finished && run.is_contiguous_prefix(), "{run:?}");
    assert_eq!(run.segments, segs.len() as u64);
    assert_eq!(run.cycles, per_segment, "each cycle in exactly one segment");
    assert_eq!(run.missing_cycles, run.counted_drops);
    let log = log(&mcap);
    assert_eq!(log.cycles.len() as u64, run.cycles);
    assert!(
        log.cycles.iter().any(|c| c.1.supervisor_mode == "Monitor"),
        "the daemon armed and supervised"
    );
    if run.counted_drops == 0 {
        let n = assert_replays(&mcap, &model, "rotated daemon run");
        assert_eq!(n as u64, run.cycles);
        let rep = cdpr_guard::replay::replay_log(&mcap, &model).unwrap();
        assert!(rep.is_exact(), "{:?}", rep.first_mismatch);
    } else {
        // a loaded machine can fill the queue: then the log is a counted-drop prefix, which
        // check_log proved above; a replay is only defined for a drop-free log
        println!(
            "recorder dropped {} records: replay skipped",
            run.counted_drops
        );
    }
    std::fs::remove_dir_all(&out).ok();
}

fn spawn_rotating_guard(
    rp: &std::path::Path,
    inst: &str,
    mcap: &std::path::Path,
    duration_s: &str,
) -> std::process::Child {
    Command::new(guard_bin())
        .env("CDPR_GUARD_NO_RT", "1")
        .arg("run")
        .arg("--robot")
        .arg(rp)
        .args(["--instance", inst])
        .arg("--mcap")
        .arg(mcap)
        .args(["--mcap-segment-s", "0.3"])
        .args(["--duration-s", duration_s])
        .arg("--arm")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// SIGKILL of a rotating daemon: the run still reads from its first segment as a contiguous
/// prefix (every segment but the last finished), is not reported as a clean stop, and what was
/// recovered replays bit for bit; `cdpr-guard inspect` on the first segment counts the cycles
/// of all segments.
#[test]
fn sigkilled_rotating_daemon_leaves_a_contiguous_replayable_prefix() {
    let rp = config(ROBOT);
    let model = cdpr_model::Robot::from_toml_path(&rp).unwrap();
    let inst = instance("rotkill");
    let out = out_dir("rotkill");
    let mcap = out.join("run.mcap");
    let sc = config("scenarios/rel_flight.toml");
    let _ = drive_bin();
    let mut guard = spawn_rotating_guard(&rp, &inst, &mcap, "20");
    let mut drive = spawn_drive(&sc, &rp, &inst, &out.join("truth.json"), 20.0);
    std::thread::sleep(std::time::Duration::from_millis(2600));
    signal(&guard, "KILL");
    let _ = wait_exit(&mut guard, 5.0);
    stop(&mut drive);

    let segs = run_segments(&mcap).unwrap();
    println!("killed rotating daemon: {} segments", segs.len());
    assert!(segs.len() >= 3, "{} segments", segs.len());
    let run = check_log(&mcap).unwrap();
    assert!(!run.finished, "a kill is not a clean stop: {run:?}");
    assert!(run.is_contiguous_prefix(), "{run:?}");
    assert_eq!(run.segment_errors, 0);
    assert_eq!(run.missing_cycles, run.counted_drops);
    for (k, p) in segs.iter().enumerate().take(segs.len() - 1) {
        let alone = check_bytes(&std::fs::read(p).unwrap()).unwrap();
        assert!(alone.finished, "segment {k} before the last is finished");
    }
    let log = log(&mcap);
    assert_eq!(log.cycles.len() as u64, run.cycles);
    if run.counted_drops == 0 {
        let n = assert_replays(&mcap, &model, "killed rotating daemon");
        assert_eq!(n as u64, run.cycles);
    }
    let inspect = Command::new(guard_bin())
        .arg("inspect")
        .arg(&mcap)
        .output()
        .unwrap();
    assert!(inspect.status.success());
    let summary: serde_json::Value = serde_json::from_slice(&inspect.stdout).unwrap();
    assert_eq!(
        summary["counters"]["cycles"].as_u64(),
        log.counters.as_ref().map(|c| c.cycles),
        "inspect reads every segment"
    );
    assert!(
        log.counters.unwrap().cycles > 1000,
        "cycles from all segments"
    );
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn a_segment_duration_that_is_not_positive_is_refused() {
    let out = out_dir("rotbad");
    let mcap = out.join("run.mcap");
    for bad in ["0", "-1", "NaN", "inf"] {
        let o = Command::new(guard_bin())
            .env("CDPR_GUARD_NO_RT", "1")
            .arg("run")
            .arg("--robot")
            .arg(config(ROBOT))
            .args(["--instance", &instance("rotbad")])
            .arg("--mcap")
            .arg(&mcap)
            .arg(format!("--mcap-segment-s={bad}"))
            .args(["--duration-s", "0.2"])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{bad}: {err}");
        assert!(err.contains("segment_s"), "{bad}: {err}");
        assert!(!mcap.exists(), "{bad}: nothing started");
    }
    let help = Command::new(guard_bin())
        .args(["run", "--help"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&help.stdout);
    assert!(text.contains("--mcap-segment-s"), "{text}");
    assert!(text.contains("no rotation"), "{text}");
    std::fs::remove_dir_all(&out).ok();
}

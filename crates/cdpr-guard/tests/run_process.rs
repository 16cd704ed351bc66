//! SUP-REQ-031: `cdpr-guard run` reports in its log line and in the recorded file what the
//! real-time set-up obtained. SUP-REQ-035: a restarted daemon keeps the previous run's flight
//! log. (Moved from the kill campaign's `mcap_integrity` tests.)
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;
use std::process::Command;

use cdpr_guard::recorder::verify::check_log;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[test]
fn run_reports_the_realtime_setup_in_its_log_line_and_the_recorded_file() {
    let dir = std::env::temp_dir().join(format!("cdpr-guard-rt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("rt.mcap");
    let st = Command::new(env!("CARGO_BIN_EXE_cdpr-guard"))
        .arg("run")
        .arg("--robot")
        .arg(root().join("configs/robots/planar_square_4.toml"))
        .arg("--instance")
        .arg(format!("rt{}", std::process::id()))
        .arg("--mcap")
        .arg(&path)
        .args(["--duration-s", "0.3"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&st.stderr);
    assert!(st.status.success(), "{stderr}");
    let line = stderr
        .lines()
        .find(|l| l.contains("real-time: SCHED_FIFO"))
        .expect("start-up log line");
    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::read::Summary::read(&bytes)
        .unwrap()
        .expect("finished");
    let idx = summary
        .metadata_indexes
        .iter()
        .find(|m| m.name == "cdpr_guard.realtime")
        .expect("realtime metadata record indexed in the summary");
    let meta = mcap::read::metadata(&bytes, idx).unwrap().metadata;
    for key in ["rt_sched_fifo", "rt_mlockall", "rt_cpu_pinning"] {
        let v = meta.get(key).unwrap();
        assert!(
            ["yes", "no", "skipped"].contains(&v.as_str()),
            "{key} = {v}"
        );
        assert!(meta.contains_key(&format!("{key}_detail")));
    }
    // the file says exactly what the log line said
    assert_eq!(
        format!("cdpr-guard: {}", meta["rt"]),
        line.trim(),
        "log line and metadata agree"
    );
    let obtained = |k: &str| meta[k] == "yes";
    assert_eq!(
        line.contains("SCHED_FIFO obtained"),
        obtained("rt_sched_fifo")
    );
    assert_eq!(line.contains("mlockall obtained"), obtained("rt_mlockall"));
    assert_eq!(
        line.contains("pinning obtained"),
        obtained("rt_cpu_pinning")
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// SUP-REQ-035: a daemon started again on the same `--mcap` path (a supervisor's restart) keeps
/// the previous run's log: every segment of it is moved, unchanged, into
/// `<stem>.prev-<mtime>/` beside the path, where it still reads as one contiguous run; the new
/// run is written at the path.
#[test]
fn restarted_run_keeps_the_previous_flight_log() {
    let dir = std::env::temp_dir().join(format!("cdpr-guard-keep-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("flight.mcap");
    let run = |secs: &str, segment: Option<&str>| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_cdpr-guard"));
        c.env("CDPR_GUARD_NO_RT", "1")
            .arg("run")
            .arg("--robot")
            .arg(root().join("configs/robots/planar_square_4.toml"))
            .arg("--instance")
            .arg(format!("keep{}", std::process::id()))
            .arg("--mcap")
            .arg(&path)
            .args(["--duration-s", secs]);
        if let Some(s) = segment {
            c.args(["--mcap-segment-s", s]);
        }
        let st = c.output().unwrap();
        let stderr = String::from_utf8_lossy(&st.stderr).into_owned();
        assert!(st.status.success(), "{stderr}");
        stderr
    };
    // first run: rotated into several segments
    run("0.9", Some("0.25"));
    let first = cdpr_guard::recorder::segments::run_segments(&path).unwrap();
    assert!(first.len() >= 2, "{first:?}");
    let before: Vec<Vec<u8>> = first.iter().map(|p| std::fs::read(p).unwrap()).collect();
    let chk1 = check_log(&path).unwrap();
    assert!(chk1.finished && chk1.is_contiguous_prefix());
    // second run on the same path, one file
    let stderr = run("0.3", None);
    assert!(stderr.contains("previous flight log"), "{stderr}");
    let kept: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_dir())
        .collect();
    assert_eq!(kept.len(), 1, "one archive folder: {kept:?}");
    let moved = kept[0].join("flight.mcap");
    let again = cdpr_guard::recorder::segments::run_segments(&moved).unwrap();
    assert_eq!(again.len(), first.len(), "every segment kept");
    for (p, b) in again.iter().zip(&before) {
        assert_eq!(&std::fs::read(p).unwrap(), b, "{} unchanged", p.display());
    }
    let chk_moved = check_log(&moved).unwrap();
    assert!(chk_moved.finished && chk_moved.is_contiguous_prefix());
    assert_eq!(
        chk_moved.cycles, chk1.cycles,
        "the archived run reads whole"
    );
    // the new run is at the path, alone (its chain does not pick up anything old)
    let new = cdpr_guard::recorder::segments::run_segments(&path).unwrap();
    assert_eq!(new.len(), 1);
    let chk2 = check_log(&path).unwrap();
    assert!(chk2.finished && chk2.is_contiguous_prefix() && chk2.cycles > 0);
    assert!(
        !dir.join("flight.0001.mcap").exists(),
        "old segments moved, not left beside the new run"
    );
    std::fs::remove_dir_all(&dir).ok();
}

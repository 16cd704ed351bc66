//! `cdpr-guard-tools campaign`: a few short randomized runs end to end. The report is
//! reproducible from the seed, its summary counts are the per-run outcomes, every interval
//! holds its point estimate, every run's draws lie in the documented mismatch ranges, and the
//! fault onset and declaration delay agree with the sequence numbers.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::PathBuf;
use std::process::Command;

use serde_json::Value;

fn robot_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../configs/robots")
        .join(name)
}

fn campaign(out: &std::path::Path, extra: &[&str]) -> (bool, String, String) {
    campaign_runs(out, "4", extra)
}

fn campaign_runs(out: &std::path::Path, runs: &str, extra: &[&str]) -> (bool, String, String) {
    let robot = robot_path("prototype_2dof.toml");
    let o = Command::new(env!("CARGO_BIN_EXE_cdpr-guard-tools"))
        .args([
            "campaign",
            "--robot",
            robot.to_str().unwrap(),
            "--runs",
            runs,
            "--seed",
            "11",
            "--jobs",
            "2",
            "--duration-s",
            "6",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ])
        .args(extra)
        .output()
        .unwrap();
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stdout).to_string(),
        String::from_utf8_lossy(&o.stderr).to_string(),
    )
}

fn report(out: &std::path::Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("campaign.json")).unwrap()).unwrap()
}

/// The per-run records without their wall times.
fn runs_without_wall(rep: &Value) -> Vec<Value> {
    rep["per_run"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            let mut r = r.clone();
            r.as_object_mut().unwrap().remove("wall_s");
            r
        })
        .collect()
}

#[test]
fn short_campaign_is_reproducible_and_self_consistent() {
    let base = std::env::temp_dir().join(format!("rand-campaign-cli-{}", std::process::id()));
    let (a, b) = (base.join("a"), base.join("b"));
    for out in [&a, &b] {
        let (ok, stdout, stderr) = campaign(out, &["--faults", "cut,none"]);
        assert!(ok, "stdout {stdout}\nstderr {stderr}");
        assert!(stdout.contains("| cut | guard |"), "{stdout}");
        assert!(stdout.contains("| cut | oracle |"), "{stdout}");
        assert!(out.join("campaign.md").is_file());
    }
    let (ra, rb) = (report(&a), report(&b));
    assert_eq!(
        runs_without_wall(&ra),
        runs_without_wall(&rb),
        "same seed, same runs"
    );
    assert_eq!(ra["runs"], 4);
    let runs = ra["per_run"].as_array().unwrap();
    assert_eq!(runs.len(), 4);
    // round robin: cut, none, cut, none
    for (k, r) in runs.iter().enumerate() {
        let want = if k % 2 == 0 { "cut" } else { "none" };
        assert_eq!(r["draw"]["class"], want);
        let m = &r["draw"]["mismatch"];
        let s = m["mass_scale"].as_f64().unwrap();
        assert!((0.9..=1.1).contains(&s), "mass scale {s}");
        for c in m["cables"].as_array().unwrap() {
            let w = c["winch_inertia_scale"].as_f64().unwrap();
            let ea = c["ea_scale"].as_f64().unwrap();
            assert!((1.0..=6.0).contains(&w) && (0.5..=2.0).contains(&ea));
        }
        for method in ["guard", "no_guard", "oracle"] {
            let o = &r[method];
            if want == "cut" {
                // the fault's first sample: seq of the step at the fault time (1 kHz, from 1)
                let at = r["draw"]["at_s"].as_f64().unwrap();
                let onset = o["onset_seq"].as_u64().unwrap();
                assert_eq!(
                    onset,
                    (at / 0.001).ceil() as u64 + 1,
                    "{method}: onset {onset} at {at}"
                );
            } else {
                assert!(o["onset_seq"].is_null());
            }
        }
        let g = &r["guard"];
        if let (Some(d), Some(o)) = (g["declared"].as_array(), g["onset_seq"].as_u64()) {
            let seq = d[1].as_u64().unwrap();
            if g["right_cable"].as_bool().unwrap() {
                let want = (seq + 1 - o) as f64;
                assert!((g["delay_ms"].as_f64().unwrap() - want).abs() < 1e-9);
            }
        }
        // the oracle names the faulted cable on the fault's first sample (delay one period);
        // on fault-free runs it is the guard
        let o = &r["oracle"];
        if want == "cut" {
            let d = o["declared"].as_array().unwrap();
            assert_eq!(d[0], r["draw"]["cable"]);
            assert_eq!(d[1], o["onset_seq"]);
            assert!((o["delay_ms"].as_f64().unwrap() - 1.0).abs() < 1e-9);
            assert!(o["right_cable"].as_bool().unwrap());
        } else {
            assert_eq!(o, g);
        }
        // the drive alone never declares anything
        assert!(r["no_guard"]["declared"].is_null());
        let lost = ["left_box", "slack", "over_limit", "not_at_rest"]
            .iter()
            .any(|k| g[*k].as_bool().unwrap());
        assert_eq!(g["lost"].as_bool().unwrap(), lost);
    }
    // the summary counts are the per-run outcomes; every interval holds its estimate
    for s in ra["summary"].as_array().unwrap() {
        let class = s["class"].as_str().unwrap();
        let method = s["method"].as_str().unwrap();
        let lost = runs
            .iter()
            .filter(|r| r["draw"]["class"] == class && r[method]["lost"].as_bool().unwrap())
            .count() as u64;
        assert_eq!(s["lost"]["k"].as_u64().unwrap(), lost, "{class} {method}");
        for key in ["lost", "right_cable"] {
            let r = &s[key];
            if r["n"].as_u64().unwrap() > 0 {
                let (p, lo, hi) = (
                    r["p"].as_f64().unwrap(),
                    r["lo"].as_f64().unwrap(),
                    r["hi"].as_f64().unwrap(),
                );
                assert!(
                    lo <= p && p <= hi && lo >= 0.0 && hi <= 1.0,
                    "{class} {method} {key}"
                );
            }
        }
    }
    let fa = &ra["false_alarms"];
    assert!(fa["armed_h"].as_f64().unwrap() > 0.0);
    assert!(fa["per_h_hi"].as_f64().unwrap() > 0.0);
    std::fs::remove_dir_all(&base).ok();
}

#[test]
fn unknown_fault_class_is_refused() {
    let out = std::env::temp_dir().join(format!("rand-campaign-bad-{}", std::process::id()));
    let (ok, _, stderr) = campaign(&out, &["--faults", "cut,melt"]);
    assert!(!ok);
    assert!(stderr.contains("unknown fault class"), "{stderr}");
}

/// `--strict` passes on fault-free flights of the nominal plant (no false alarm: the
/// lockstep campaign's SUP-REQ-007 evidence) and reports the gate in its exit status.
#[test]
fn strict_gate_passes_fault_free_nominal_flights() {
    let out = std::env::temp_dir().join(format!("rand-campaign-strict-{}", std::process::id()));
    let (ok, stdout, stderr) = campaign(&out, &["--faults", "none", "--no-mismatch", "--strict"]);
    assert!(ok, "stdout {stdout}\nstderr {stderr}");
    let rep = report(&out);
    assert_eq!(rep["false_alarms"]["count"], 0);
    // the zero ranges drew the identity plant in every run
    for r in rep["per_run"].as_array().unwrap() {
        assert_eq!(r["draw"]["mismatch"]["mass_scale"], 1.0);
        assert_eq!(r["draw"]["mismatch"]["sensor_delay"], false);
    }
    std::fs::remove_dir_all(&out).ok();
}

/// `--mcap-all`: every run's guard cycles go into an MCAP flight log that replays bit for bit
/// through a fresh core (`cdpr_guard::replay::replay_log`) and holds every cycle of the run.
#[test]
fn run_logs_replay_bit_for_bit() {
    // the replay's supervisor core does not fit a test thread's default 2 MiB stack
    std::thread::Builder::new()
        .stack_size(64 << 20)
        .spawn(run_logs_replay_bit_for_bit_body)
        .unwrap()
        .join()
        .unwrap();
}

fn run_logs_replay_bit_for_bit_body() {
    let out = std::env::temp_dir().join(format!("rand-campaign-mcap-{}", std::process::id()));
    let (ok, stdout, stderr) = campaign_runs(
        &out,
        "2",
        &["--faults", "cut", "--mcap-all", "--max-mcap", "2"],
    );
    assert!(ok, "stdout {stdout}\nstderr {stderr}");
    let rep = report(&out);
    let files = rep["mcap_files"].as_array().unwrap();
    assert_eq!(files.len(), 2);
    let robot = cdpr_model::Robot::from_toml_path(robot_path("prototype_2dof.toml")).unwrap();
    for f in files {
        let path = out.join(f.as_str().unwrap());
        let r = cdpr_guard::replay::replay_log(&path, &robot).unwrap();
        assert!(r.is_exact(), "{}: {:?}", path.display(), r.first_mismatch);
        assert_eq!(r.cycles, 6000, "6 s at 1 kHz");
    }
    std::fs::remove_dir_all(&out).ok();
}

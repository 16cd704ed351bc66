//! SUP-REQ-013 end to end: for EVERY shipped scenario (`configs/scenarios/*.toml`: the break
//! scenarios, the `fault_*` and `rel_*` fault scenarios) `cdpr-guard demo` runs the daemon
//! and `cdpr-drive-sim` as two real processes over iceoryx2 and records `run.mcap`; replaying
//! the recorded inputs through a fresh core (`cdpr_guard::replay`) must reproduce every
//! command, estimate, detector residual, mode change, break declaration, plan selection,
//! readiness output and counter byte for byte, with no recorder drop. A second test checks
//! that the log records the tuning the daemon really runs with, so a replay from the file
//! alone (`replay_log`) needs nothing else.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod harness;

use harness::{Demo, config, daemon_tuning, recorded_tuning, root};

#[test]
fn every_shipped_scenario_replays_bit_for_bit() {
    let mut names: Vec<_> = std::fs::read_dir(root().join("configs/scenarios"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    names.sort();
    assert!(names.len() >= 7, "scenarios found: {names:?}");
    let mut failures = Vec::new();
    for path in &names {
        let d = Demo::run(path);
        let rep = cdpr_guard::replay::replay_log_with_config(&d.mcap(), &d.robot, daemon_tuning())
            .unwrap();
        println!(
            "{}: cycles {} mismatched {} breaks {} mode_changes {} plans {} final {} drops {} contiguous {} | summary final {} detected {:?} latency {:?} recovery {} deadline misses {}",
            d.name,
            rep.cycles,
            rep.mismatched_cycles,
            rep.breaks,
            rep.mode_changes,
            rep.plans,
            rep.final_mode.name(),
            rep.recorder_drops,
            rep.contiguous,
            d.summary.final_mode,
            d.summary.detected_cable,
            d.summary.detection_latency_cycles,
            d.summary.recovery,
            d.summary.counters.deadline_misses,
        );
        // the replay saw the same run the summary describes
        let same_run = rep.final_mode.name() == d.summary.final_mode
            && rep.cycles as u64 == d.summary.counters.cycles
            && rep.cycles > 500;
        if !rep.is_exact() || !same_run {
            failures.push(format!(
                "{}: {} mismatched cycles of {}, contiguous {}, final {} vs summary {}, first {:?}",
                d.name,
                rep.mismatched_cycles,
                rep.cycles,
                rep.contiguous,
                rep.final_mode.name(),
                d.summary.final_mode,
                rep.first_mismatch
            ));
        } else {
            d.cleanup();
        }
    }
    assert!(
        failures.is_empty(),
        "replay mismatches:\n{}",
        failures.join("\n")
    );
}

/// The `supervisor_config` metadata must be the tuning the daemon built its core with;
/// then `replay_log(file, robot)` reproduces the run from the file alone.
#[test]
fn log_records_the_tuning_the_daemon_runs_with() {
    let d = Demo::run(&config("scenarios/fault_stall.toml"));
    let recorded = recorded_tuning(&d.mcap()).expect("supervisor_config metadata parses");
    println!("recorded {recorded:?}\ndaemon   {:?}", daemon_tuning());
    assert_eq!(
        recorded,
        daemon_tuning(),
        "the log's supervisor_config is not the daemon's tuning (cdpr-guard meta_for)"
    );
    let rep = cdpr_guard::replay::replay_log(&d.mcap(), &d.robot).unwrap();
    assert!(rep.is_exact(), "{:?}", rep.first_mismatch);
    d.cleanup();
}

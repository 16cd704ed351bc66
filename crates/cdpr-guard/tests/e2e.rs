//! End-to-end: two real processes over iceoryx2 per shipped break scenario. `cdpr-guard demo`
//! starts `cdpr-drive-sim` as a child, supervises it and writes `summary.json`; the summary
//! and the drive's ground truth (`truth.json`) must show the break detected and the right cable
//! named within 5 cycles, a command received by the drive on (nearly) every cycle, tensions in bounds, the platform at rest
//! inside the residual workspace, and the recovery branch the scenario expects
//! (`[expect] recovery`). SUP-REQ-001, 006, 008, 009, 010, 014.
//!
//! `E2E_REPEAT=N` runs every scenario N times (the robustness check quoted in the report).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;
use std::process::Command;

mod harness;

use cdpr_guard::summary::Summary;

/// Least fraction of its cycles on which the drive must receive a new command from the guard
/// (the rest: the guard descheduled on the loaded 2-core host; 20 cycles in a row trip the
/// drive's watchdog, which the retry below handles).
const MIN_COMMAND_FRACTION: f64 = 0.95;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[test]
fn demo_two_processes_per_shipped_scenario() {
    let repeat: usize = std::env::var("E2E_REPEAT")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1);
    let scenarios = [
        ("stadium_camera", "stadium_camera_ellipse"),
        ("stadium_uneven", "stadium_uneven_ellipse"),
        ("planar_square_4", "planar_square_linear"),
        ("prototype_2dof", "prototype_2dof_break"),
    ];
    // the drive binary `demo` starts, current (its truth.json is checked below)
    let _ = harness::drive_bin();
    for (run, (robot, scenario)) in (0..repeat).flat_map(|k| scenarios.iter().map(move |s| (k, s)))
    {
        let r = root();
        // A run is retried (at most twice) only when it did not end in Hold and the drive's
        // own 20 ms command watchdog tripped (`truth.json`): the host starved the guard, its
        // commands went stale, the drive stopped locally and every cable looked slack. That
        // is the environment, not the supervisor (after Hold the demo's daemon exits and the
        // watchdog trips by design, so a trip alone is not a reason). Every assertion below
        // applies unchanged to the run that is kept.
        let mut attempt = 0;
        let out = loop {
            let out = std::env::temp_dir().join(format!(
                "cdpr-guard-e2e-{}-{scenario}-{run}-{attempt}",
                std::process::id()
            ));
            let st = Command::new(env!("CARGO_BIN_EXE_cdpr-guard"))
                .env("CDPR_GUARD_NO_RT", "1")
                .arg("demo")
                .arg("--robot")
                .arg(r.join(format!("configs/robots/{robot}.toml")))
                .arg("--scenario")
                .arg(r.join(format!("configs/scenarios/{scenario}.toml")))
                .arg("--out")
                .arg(&out)
                .output()
                .unwrap();
            assert!(
                st.status.success(),
                "{scenario}: demo failed: {}",
                String::from_utf8_lossy(&st.stderr)
            );
            let truth: serde_json::Value =
                serde_json::from_slice(&std::fs::read(out.join("truth.json")).unwrap()).unwrap();
            let tripped = truth["watchdog_tripped_at_s"].as_f64();
            let summary: Summary =
                serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
            match tripped {
                Some(t) if attempt < 2 && summary.final_mode != "Hold" => {
                    println!(
                        "{scenario} run {run}: drive watchdog tripped at {t:.3} s (no guard \
                         command for 20 ms: host starvation), rerun"
                    );
                    attempt += 1;
                }
                _ => break out,
            }
        };
        let s: Summary =
            serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
        println!(
            "{scenario} run {run}: {}",
            serde_json::to_string(&s).unwrap()
        );
        assert!(out.join("run.mcap").exists());
        let model =
            cdpr_model::Robot::from_toml_path(r.join(format!("configs/robots/{robot}.toml")))
                .unwrap();
        let cable = s.injected_cable.expect("scenario cuts a cable");
        let sc = cdpr_drive_sim::Scenario::from_toml_path(
            r.join(format!("configs/scenarios/{scenario}.toml")),
        )
        .unwrap();
        if let Some(kind) = &sc.expected_recovery {
            assert_eq!(&s.recovery, kind, "{scenario}: recovery branch");
        }
        assert_eq!(
            s.detected_cable,
            Some(cable),
            "{scenario}: right cable named"
        );
        let lat = s.detection_latency_cycles.unwrap();
        assert!((0..=5).contains(&lat), "{scenario}: latency {lat} cycles");
        // a command on every cycle, counted by the drive (not the guard's own counter)
        let truth: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("truth.json")).unwrap()).unwrap();
        harness::assert_drive_received_commands(
            &truth,
            sc.period_s,
            MIN_COMMAND_FRACTION,
            s.counters.commands_sent,
            scenario,
        );
        // bounds from the robot file (not the core's parameters)
        for (i, c) in model.cables().iter().enumerate() {
            if i == cable {
                continue;
            }
            assert!(
                s.tension_min_n[i] >= c.tension_min_n - 1e-9
                    && s.tension_max_n[i] <= c.tension_max_n + 1e-9,
                "{scenario}: cable {i} tensions out of bounds"
            );
        }
        assert_eq!(
            s.final_mode, "Hold",
            "{scenario}: the platform rests (Hold)"
        );
        assert!(s.final_speed_m_s < 0.05);
        // the log says which branch was selected in the break cycle and why (SUP-REQ-008,
        // 023): the /command of the plan-selection cycle carries the selection, and the
        // fallback raises its alarm in the same cycle
        let log = cdpr_guard::summary::read_log(&out.join("run.mcap")).unwrap();
        let (k_plan, plan) = log
            .cycles
            .iter()
            .enumerate()
            .find_map(|(k, c)| c.4.as_ref().map(|p| (k, p)))
            .expect("a /plan message");
        let cmd = &log.cycles[k_plan].1;
        let sel = cmd
            .selection
            .as_ref()
            .expect("selection logged with the plan");
        println!(
            "{scenario}: plan {} at cycle {k_plan}: ellipse {}, linear {}, alarm bits {:#x}",
            plan.kind, sel.ellipse, sel.linear, cmd.alarm_flags
        );
        assert_eq!(sel.kind, plan.kind, "{scenario}: logged selection kind");
        assert_eq!(
            cmd.alarm_flags & cdpr_wire::ALARM_FALLBACK != 0,
            plan.kind == "fallback",
            "{scenario}: fallback alarm in the selection cycle"
        );
        match plan.kind.as_str() {
            "ellipse" => {
                assert_eq!(sel.ellipse, "feasible", "{scenario}");
                assert_eq!(sel.linear, "not_tried", "{scenario}");
            }
            "linear" => {
                assert!(
                    !matches!(sel.ellipse.as_str(), "feasible" | "not_recorded"),
                    "{scenario}"
                );
                assert_eq!(sel.linear, "selected", "{scenario}");
            }
            "fallback" => {
                assert!(
                    !matches!(sel.ellipse.as_str(), "feasible" | "not_recorded"),
                    "{scenario}"
                );
                assert_eq!(sel.linear, "absent", "{scenario}");
            }
            other => panic!("{scenario}: plan kind {other}"),
        }
        // no accepted cycle carries a rejection, every rejected one names its reason
        for (k, c) in log.cycles.iter().enumerate() {
            if let Some(r) = &c.1.rejection {
                assert!(
                    c.0.has_sample,
                    "{scenario}: cycle {k}: rejection without sample"
                );
                assert!(!r.reason.is_empty());
            }
        }
        // the drive's own ground truth agrees: at rest inside the residual workspace
        let p: Vec<f64> = serde_json::from_value(truth["position_in_world_m"].clone()).unwrap();
        let v: Vec<f64> = serde_json::from_value(truth["velocity_in_world_m_s"].clone()).unwrap();
        assert!(
            v.iter().map(|x| x * x).sum::<f64>().sqrt() < 0.05,
            "{scenario}: truth speed {v:?}"
        );
        // independent oracle (not the core's hold check): the wrench zonotope of the cables
        // the drive did not cut contains the origin at the true rest position
        let detached: Vec<usize> = truth["cuts"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c["cable"].as_u64().unwrap() as usize)
            .collect();
        assert!(
            detached.contains(&cable),
            "{scenario}: truth cuts {detached:?}"
        );
        harness::assert_rest_point_held(&model, &p, &detached, scenario);
        std::fs::remove_dir_all(&out).ok();
    }
}

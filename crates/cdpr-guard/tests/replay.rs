//! SUP-REQ-013 (issue 8): deterministic replay. A lockstep run is recorded to MCAP through the
//! real recorder; feeding the recorded `/input` (raw float bits + injected clock) through a
//! fresh core reproduces every command bit for bit, and the same mode changes and detections.
//! SUP-REQ-014: the log is a readable MCAP whose summary names the detected cable.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use cdpr_drive_sim::{DriveSim, Publish, Scenario};
use cdpr_guard::record::{CommandMsg, CycleRecord};
use cdpr_guard::recorder::{RecorderHandle, RunMeta};
use cdpr_guard::summary::{read_log, summarize_log};
use cdpr_guard::wire::{decode_sample, encode_command};
use cdpr_wire::{EncoderSample, TensionCommand};
use supervisor::{
    CycleInput, CycleOutput, OperatorRequest, RecoveryPlanners, Supervisor, SupervisorConfig,
};

fn build(robot: &cdpr_model::Robot) -> Supervisor {
    let (_, safe) = supervisor::model::params_from_robot(robot).unwrap();
    Supervisor::new(
        robot,
        SupervisorConfig::default(),
        &safe,
        RecoveryPlanners::from_robot(robot),
    )
    .unwrap()
}

#[test]
fn recorded_inputs_replay_to_identical_commands() {
    // two cores (the recording one and the fresh one) of a 6-DOF robot side by side are
    // larger than a test thread's default stack
    std::thread::Builder::new()
        .stack_size(64 << 20)
        .spawn(record_and_replay)
        .unwrap()
        .join()
        .unwrap();
}

fn record_and_replay() {
    // a point mass, a fault scenario, and the rigid bodies of issue 15 (6-DOF and planar
    // 3-DOF, cut while translating and rotating)
    for name in [
        "prototype_2dof_break",
        "fault_nan_sample",
        "ipanema_2_rotate_cut",
        "planar_rigid_5_rotate_cut",
    ] {
        let p = format!(
            "{}/../../configs/scenarios/{name}.toml",
            env!("CARGO_MANIFEST_DIR")
        );
        let sc = Scenario::from_toml_path(p).unwrap();
        let robot = cdpr_model::Robot::from_toml_path(&sc.robot_path).unwrap();
        let dir =
            std::env::temp_dir().join(format!("cdpr-guard-replay-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("run.mcap");
        let mut meta = RunMeta::default();
        meta.entries.insert("robot".into(), robot.name().into());
        meta.entries.insert("scenario".into(), sc.name.clone());
        if let Some((c, t)) = sc.first_cut() {
            meta.entries.insert("injected_cable".into(), c.to_string());
            meta.entries.insert("injected_at_s".into(), t.to_string());
        }
        let mut rec = RecorderHandle::start(&path, 8192, &meta).unwrap();
        let mut sim = DriveSim::new(&robot, &sc, sc.seed).unwrap();
        let mut sup = build(&robot);
        let mut out = CycleOutput::default();
        let mut frame = EncoderSample::ZERO;
        let mut cmd: Option<TensionCommand> = None;
        let mut live: Vec<CommandMsg> = Vec::new();
        let mut k = 0u64;
        loop {
            let rep = sim.step(cmd.as_ref(), &mut frame);
            let (s, chk) = decode_sample(&frame);
            let mut input = if rep.publish == Publish::Skip {
                CycleInput::EMPTY
            } else {
                CycleInput::with_sample(s)
            };
            if let Some((_, c)) = input.sample.as_mut() {
                *c = chk;
            }
            if k == 10 {
                input.request = OperatorRequest::Arm;
            }
            let now = (rep.t_s * 1e9) as u64 + 200_000;
            sup.step(&input, now, &mut out);
            assert!(rec.push(&CycleRecord {
                now_ns: now,
                input,
                output: out
            }));
            live.push(CommandMsg::from_output(now, &out));
            cmd = Some(encode_command(
                &out.command,
                1,
                k + 1,
                now,
                robot.config_hash(),
            ));
            k += 1;
            if rep.done {
                break;
            }
        }
        assert_eq!(rec.drops(), 0);
        rec.finish().unwrap();
        // the drive (not the core's own counter) took a new, valid, fresh command on every
        // cycle after the first
        let t = sim.truth();
        assert_eq!(
            (t.commands_invalid, t.commands_stale, t.commands_repeated),
            (0, 0, 0),
            "{name}: commands the drive did not take"
        );
        assert_eq!(t.commands_valid, t.cycles - 1, "{name}: commands taken");

        let log = read_log(&path).unwrap();
        assert_eq!(log.cycles.len(), live.len(), "{name}: every cycle recorded");
        let mut fresh = build(&robot);
        let mut o2 = CycleOutput::default();
        let mut breaks = 0;
        for ((input, cmd, _, mode, _), l) in log.cycles.iter().zip(&live) {
            fresh.step(&input.to_input(), input.now_ns, &mut o2);
            let replayed = CommandMsg::from_output(input.now_ns, &o2);
            assert_eq!(replayed.mode, cmd.mode);
            assert_eq!(replayed.supervisor_mode, cmd.supervisor_mode);
            assert_eq!(replayed.answers_seq, cmd.answers_seq);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(
                bits(&replayed.tension_n),
                bits(&cmd.tension_n),
                "{name}: tensions differ at {}",
                input.now_ns
            );
            assert_eq!(bits(&replayed.torque_nm), bits(&cmd.torque_nm));
            assert_eq!(
                bits(&cmd.tension_n),
                bits(&l.tension_n),
                "{name}: log differs from the live command"
            );
            if let Some(m) = mode {
                assert_eq!(m.break_detected, o2.events.break_detected);
                breaks += usize::from(m.break_detected.is_some());
            }
        }
        let s = summarize_log(&path).unwrap();
        if name == "prototype_2dof_break" {
            assert_eq!(breaks, 1);
            assert_eq!(s.detected_cable, Some(1));
            assert_eq!(s.injected_cable, Some(1));
            assert!(s.detection_latency_cycles.unwrap() <= 5);
        } else if name.contains("rigid") || name.contains("ipanema") {
            // the whole rigid-body log, estimates (orientation, angular rate) and counters
            // included, replays bit for bit through a fresh core
            let rep = cdpr_guard::replay::replay_log_with_config(
                &path,
                &robot,
                SupervisorConfig::default(),
            )
            .unwrap();
            assert!(
                rep.is_exact() && rep.breaks >= 1,
                "{name}: {} mismatched of {}, breaks {}, first {:?}",
                rep.mismatched_cycles,
                rep.cycles,
                rep.breaks,
                rep.first_mismatch
            );
            let (cut, _) = sc.first_cut().unwrap();
            assert!(breaks >= 1, "{name}: no break in the log");
            assert_eq!(s.detected_cable, Some(cut), "{name}");
            assert!(s.detection_latency_cycles.unwrap() <= 5, "{name}");
            // the log's pose and twist at the failure: cut while rotating
            let w = s.failure_angular_rate_rad_s.unwrap();
            assert!(
                w.iter().map(|x| x * x).sum::<f64>().sqrt() > 0.1,
                "{name}: angular rate at the failure {w:?}"
            );
        } else {
            assert!(s.counters.invalid_samples >= 8);
            assert_eq!(s.detected_cable, None);
        }
        std::fs::remove_dir_all(&dir).ok();
    }
}

/// The tuning is recorded as JSON and read back exactly; a log of format 1 (the tuning as the
/// Rust `Debug` text the recorder wrote before the JSON schema) is a typed error that says
/// so, as are a JSON tuning with a missing or an unknown field.
#[test]
fn recorded_tuning_is_json_and_debug_text_is_refused() {
    use cdpr_guard::GuardError;
    use cdpr_guard::replay::recorded_config;
    use std::collections::BTreeMap;
    let cfg = SupervisorConfig {
        stale_cycles: 100,
        max_sample_age_ns: 200_000_000,
        slack_fraction: 1.0 / 3.0,
        ..SupervisorConfig::default()
    };
    let meta = |cfg_text: String, format: Option<&str>| {
        let mut m = BTreeMap::from([("supervisor_config".to_string(), cfg_text)]);
        if let Some(f) = format {
            m.insert("log_format".into(), f.into());
        }
        m
    };
    let json = cdpr_guard::log::config_json(&cfg);
    assert!(
        json.starts_with('{') && json.contains("\"stale_cycles\":100"),
        "{json}"
    );
    let current = cdpr_guard::log::LOG_FORMAT.to_string();
    let cur = Some(current.as_str());
    assert_eq!(recorded_config(&meta(json.clone(), cur)).unwrap(), cfg);
    // format 2 (before the rigid-body pose and twist): refused, typed, named
    let e = recorded_config(&meta(json.clone(), Some("2"))).unwrap_err();
    assert!(
        matches!(e, GuardError::LogFormat { .. })
            && e.to_string().contains("log format 2")
            && e.to_string().contains("older"),
        "{e}"
    );
    // format 1: what the recorder wrote before (`format!("{:?}", daemon_config())`)
    for format in [None, Some("1"), Some("2")] {
        let e = recorded_config(&meta(format!("{cfg:?}"), format)).unwrap_err();
        assert!(
            matches!(e, GuardError::LogFormat { .. }) && e.to_string().contains("Debug text"),
            "{e}"
        );
    }
    let newer = (cdpr_guard::log::LOG_FORMAT + 1).to_string();
    let e = recorded_config(&meta(json.clone(), Some(newer.as_str()))).unwrap_err();
    assert!(e.to_string().contains("newer"), "{e}");
    let unknown = json.replacen('{', "{\"new_knob\":1,", 1);
    let e = recorded_config(&meta(unknown, cur)).unwrap_err();
    assert!(e.to_string().contains("new_knob"), "{e}");
    let missing = json.replacen("\"stale_cycles\":100,", "", 1);
    let e = recorded_config(&meta(missing, cur)).unwrap_err();
    assert!(e.to_string().contains("stale_cycles"), "{e}");
    assert!(matches!(
        recorded_config(&BTreeMap::new()).unwrap_err(),
        GuardError::LogFormat { .. }
    ));
}

/// A log whose run metadata holds the tuning as `Debug` text (format 1) is refused by
/// `replay_log` with the typed error (not a panic, not a default tuning).
#[test]
fn replaying_a_format_1_log_is_a_typed_error() {
    let robot = cdpr_model::Robot::from_toml_path(format!(
        "{}/../../configs/robots/planar_square_4.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    let dir = std::env::temp_dir().join(format!("cdpr-guard-replay-fmt1-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("run.mcap");
    let mut meta = RunMeta::default();
    meta.entries.insert(
        "supervisor_config".into(),
        format!("{:?}", SupervisorConfig::default()),
    );
    let mut rec = RecorderHandle::start(&path, 16, &meta).unwrap();
    let mut sup = build(&robot);
    let mut out = CycleOutput::default();
    let input = CycleInput {
        sample: None,
        request: OperatorRequest::None,
        drive_alive: true,
    };
    for k in 0..5u64 {
        let now_ns = (k + 1) * 1_000_000;
        sup.step(&input, now_ns, &mut out);
        assert!(rec.push(&CycleRecord {
            now_ns,
            input,
            output: out,
        }));
    }
    rec.finish().unwrap();
    let e = cdpr_guard::replay::replay_log(&path, &robot).unwrap_err();
    assert!(
        matches!(e, cdpr_guard::GuardError::LogFormat { .. }) && e.to_string().contains("Debug"),
        "{e}"
    );
    // with the tuning given explicitly the same log replays bit for bit
    let rep =
        cdpr_guard::replay::replay_log_with_config(&path, &robot, SupervisorConfig::default())
            .unwrap();
    assert!(rep.is_exact() && rep.cycles == 5, "{rep:?}");
    std::fs::remove_dir_all(&dir).ok();
}

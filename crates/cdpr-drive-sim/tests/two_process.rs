//! Two real processes over iceoryx2: the `cdpr-drive-sim` binary publishes samples at
//! 1 kHz; this test is the guard. Checks sequence, session and CRC, the command path with the
//! drive-side watchdog, and that a SIGKILLed drive is seen dead by polling and cleaned up.

#![allow(clippy::unwrap_used)]

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use cdpr_wire::{
    CommandMode, DriveState, EncoderSample, Frame, FrameHeader, FrameKind, GuardEndpoint,
    TensionCommand,
};

fn scenario(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(format!("../../configs/scenarios/{name}.toml"))
}

fn spawn_drive(name: &str, instance: &str, duration_s: f64) -> Child {
    Command::new(env!("CARGO_BIN_EXE_cdpr-drive-sim"))
        .arg("--scenario")
        .arg(scenario(name))
        .args([
            "--instance",
            instance,
            "--duration-s",
            &duration_s.to_string(),
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

fn robot_hash(name: &str) -> (u64, usize) {
    let sc = cdpr_drive_sim::Scenario::from_toml_path(scenario(name)).unwrap();
    let r = cdpr_model::Robot::from_toml_path(&sc.robot_path).unwrap();
    (r.config_hash(), r.n_cables())
}

/// Receives valid samples until `n` arrived (or the deadline), calling `f` on each.
fn collect(
    g: &GuardEndpoint,
    n: usize,
    secs: u64,
    mut f: impl FnMut(&EncoderSample),
) -> Vec<EncoderSample> {
    let mut out = Vec::new();
    let mut s = EncoderSample::ZERO;
    let end = Instant::now() + Duration::from_secs(secs);
    while out.len() < n && Instant::now() < end {
        g.wait_sample(Duration::from_millis(50)).unwrap();
        while g.receive_sample(&mut s).unwrap() {
            f(&s);
            out.push(s);
        }
    }
    out
}

#[test]
fn samples_over_iceoryx2_then_dead_drive_detected() {
    cdpr_wire::quiet_iceoryx2_logs();
    let name = "planar_square_linear";
    let (hash, n_cables) = robot_hash(name);
    let inst = format!("tp-{}-{}", std::process::id(), cdpr_wire::monotonic_ns());
    let guard = GuardEndpoint::new(&inst, "test-guard", hash).unwrap();
    let mut child = spawn_drive(name, &inst, 60.0);

    let got = collect(&guard, 500, 20, |_| {});
    assert!(got.len() >= 500, "only {} samples", got.len());
    let session = got[0].header.session_id;
    assert_ne!(session, 0);
    for w in got.windows(2) {
        assert!(w[1].header.seq > w[0].header.seq, "sequence must increase");
        assert!(w[1].header.t_mono_ns >= w[0].header.t_mono_ns);
    }
    let consecutive = got
        .windows(2)
        .filter(|w| w[1].header.seq == w[0].header.seq + 1)
        .count();
    assert!(
        consecutive * 10 >= got.len() * 9,
        "mostly gap free: {consecutive}/{}",
        got.len()
    );
    for s in &got {
        assert_eq!(s.validate(), Ok(()));
        assert_eq!(s.check_robot(hash, n_cables), Ok(()));
        assert_eq!(s.header.session_id, session);
        assert_eq!(s.drive_state(), Ok(DriveState::Nominal));
    }
    // timestamps are the drive's CLOCK_MONOTONIC, comparable with ours
    let now = cdpr_wire::monotonic_ns();
    assert!(got.last().unwrap().header.t_mono_ns <= now);

    assert_eq!(guard.poll_drive().alive, 1);
    child.kill().unwrap(); // SIGKILL: no chance to clean up
    child.wait().unwrap();

    // dead state must be polled; the poll that sees it cleans it up
    let end = Instant::now() + Duration::from_secs(10);
    let mut seen_dead = false;
    let mut cleaned = 0;
    while Instant::now() < end {
        let st = guard.poll_drive();
        seen_dead |= st.dead > 0;
        cleaned += st.cleaned;
        if seen_dead && cleaned > 0 && st.alive == 0 {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(seen_dead, "killed drive never showed as dead");
    assert!(cleaned > 0, "dead drive not cleaned up");
    let after = guard.poll_drive();
    assert_eq!((after.alive, after.dead), (0, 0));
    // after the cleanup the notifier-dead event wakes the guard's listener
    let end = Instant::now() + Duration::from_secs(2);
    let mut dead_event = false;
    while !dead_event && Instant::now() < end {
        dead_event = guard.wait_sample(Duration::from_millis(50)).unwrap().1;
    }
    assert!(dead_event, "no notifier-dead event after cleanup");
}

/// The drive follows `Hold` / `Recovery` commands, then the guard goes silent: the drive's
/// watchdog engages its local stop. Time to local stop, in the drive's cycles (its clock):
/// from its ground truth, `watchdog_tripped_at_s - last_valid_command_at_s` is in
/// (T_cmd, T_cmd + one period]; on the wire, the first `LocalStop` sample comes more than
/// T_cmd / period samples after the last one the guard answered (never early). The wall-clock
/// time from the last command to the first `LocalStop` sample is printed (not asserted).
#[test]
fn drive_follows_commands_then_watchdog_stops_it() {
    cdpr_wire::quiet_iceoryx2_logs();
    let name = "planar_square_linear";
    let (hash, n_cables) = robot_hash(name);
    let sc = cdpr_drive_sim::Scenario::from_toml_path(scenario(name)).unwrap();
    let t_cmd = sc.drive.command_timeout_s;
    for mode in [CommandMode::Hold, CommandMode::Recovery] {
        let inst = format!(
            "tw-{}-{}-{}",
            std::process::id(),
            mode as u32,
            cdpr_wire::monotonic_ns()
        );
        let guard = GuardEndpoint::new(&inst, "test-guard", hash).unwrap();
        let child = spawn_drive(name, &inst, 3.0);
        let session = cdpr_wire::new_session_id();
        let mut seq = 0;
        let mut last_answered = 0;
        // answer 300 samples with commands carrying the drive's own torques
        let following = collect(&guard, 300, 20, |s| {
            seq += 1;
            let mut c = TensionCommand::ZERO;
            c.header = FrameHeader::new(
                FrameKind::TensionCommand,
                session,
                seq,
                cdpr_wire::monotonic_ns(),
                hash,
            );
            c.mode = mode as u32;
            c.n_cables = n_cables as u32;
            c.answers_seq = s.header.seq;
            c.torque_nm = s.torque_nm;
            c.seal();
            guard.publish_command(&c).unwrap();
            last_answered = s.header.seq;
        });
        let silent_since = std::time::Instant::now();
        assert!(
            following
                .iter()
                .rev()
                .take(50)
                .all(|s| s.drive_state() == Ok(DriveState::FollowingGuard)),
            "{mode:?}: the drive follows"
        );
        // go silent: the drive's watchdog (T_cmd = 20 ms) must engage its local stop
        let mut stop_wall = None;
        let after = collect(&guard, 200, 10, |s| {
            if s.drive_state() == Ok(DriveState::LocalStop) && stop_wall.is_none() {
                stop_wall = Some(silent_since.elapsed());
            }
        });
        let stop_at = after
            .iter()
            .position(|s| s.drive_state() == Ok(DriveState::LocalStop))
            .unwrap_or_else(|| panic!("{mode:?}: watchdog never tripped"));
        assert!(
            after[stop_at..]
                .iter()
                .all(|s| s.drive_state() == Ok(DriveState::LocalStop)),
            "latched"
        );
        let first_stop_seq = after[stop_at].header.seq;
        let cycles = (t_cmd / sc.period_s).round() as u64;
        assert!(
            first_stop_seq > last_answered + cycles,
            "{mode:?}: local stop at seq {first_stop_seq}, last answered {last_answered}"
        );
        let out = child.wait_with_output().unwrap();
        assert!(out.status.success());
        let truth: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert!(truth["commands_valid"].as_u64().unwrap() >= 250);
        let tripped = truth["watchdog_tripped_at_s"].as_f64().unwrap();
        let last_cmd = truth["last_valid_command_at_s"].as_f64().unwrap();
        let waited = tripped - last_cmd;
        assert!(
            waited > t_cmd && waited <= t_cmd + sc.period_s + 1e-9,
            "{mode:?}: time to local stop {waited} s (drive clock), T_cmd {t_cmd} s"
        );
        assert_eq!(truth["drive_state"], "local_stop");
        assert_eq!(truth["local_stop_at_s"].as_f64(), Some(tripped));
        println!(
            "{mode:?}: time to local stop {:.1} ms in drive cycles, {:.1} ms wall clock \
             (last command -> first LocalStop sample received), {} samples after the last answered",
            waited * 1e3,
            stop_wall.map_or(f64::NAN, |d| d.as_secs_f64() * 1e3),
            first_stop_seq - last_answered
        );
    }
}

fn signal(child: &Child, sig: &str) {
    let st = Command::new("kill")
        .args(["-s", sig, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success(), "kill -s {sig}");
}

/// A drive frozen with SIGSTOP and resumed with SIGCONT keeps running (the interrupted sleep
/// is not a stop request): samples resume in the same session with increasing sequence
/// numbers; SIGTERM then stops it cleanly (exit 0, ground truth printed).
#[test]
fn sigstop_sigcont_keeps_running_sigterm_stops_cleanly() {
    cdpr_wire::quiet_iceoryx2_logs();
    let name = "planar_square_linear";
    let (hash, _) = robot_hash(name);
    let inst = format!("ts-{}-{}", std::process::id(), cdpr_wire::monotonic_ns());
    let guard = GuardEndpoint::new(&inst, "test-guard", hash).unwrap();
    let mut child = spawn_drive(name, &inst, 60.0);
    let before = collect(&guard, 100, 20, |_| {});
    assert!(before.len() >= 100);
    for ms in [1, 50, 300] {
        signal(&child, "STOP");
        std::thread::sleep(Duration::from_millis(ms));
        signal(&child, "CONT");
        let after = collect(&guard, 100, 20, |_| {});
        assert!(
            child.try_wait().unwrap().is_none(),
            "the drive exited after SIGSTOP {ms} ms + SIGCONT"
        );
        assert!(after.len() >= 100, "samples resume after {ms} ms");
        assert!(
            after
                .iter()
                .all(|s| s.header.session_id == before[0].header.session_id)
        );
        assert!(after.windows(2).all(|w| w[1].header.seq > w[0].header.seq));
    }
    signal(&child, "TERM");
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "SIGTERM: clean stop, {:?}",
        out.status
    );
    let truth: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(truth["cycles"].as_u64().unwrap() > 300);
}

//! The status frames of a real `cdpr-guard run` seen by an observer process-side (issue 17):
//!
//! - `n_cables` is the robot's cable count in every mode, Disarmed included (it was 1 while
//!   Disarmed, so an observer applying `check_robot` rejected those frames);
//! - `ALARM_STALE_SAMPLES` is set while the stale-sample watchdog is expired (the daemon
//!   passed `false`): before any drive, and from no earlier than the watchdog time (100 ms,
//!   `stale_cycles` = 100 periods) into a drive stall (SIGSTOP); it clears again once the
//!   resumed drive's samples are accepted, while the SafeStop it caused stays latched.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod harness;

use std::time::Duration;

use cdpr_wire::{ALARM_STALE_SAMPLES, SupervisorMode};
use harness::{Observer, config, instance, out_dir, signal, spawn_drive, spawn_guard, stop};

#[test]
fn status_names_the_robots_cables_in_every_mode_and_flags_stale_samples() {
    let rp = config("robots/planar_square_4.toml");
    let robot = cdpr_model::Robot::from_toml_path(&rp).unwrap();
    let inst = instance("status");
    let out = out_dir("status");
    let sc = config("scenarios/rel_flight.toml");
    harness::drive_bin();
    let obs = Observer::start(&inst, robot.config_hash());
    let mut guard = spawn_guard(&rp, &inst, &out.join("run.mcap"), true, 8.0);
    // the guard alone for a while: Disarmed, no sample ever
    std::thread::sleep(Duration::from_millis(600));
    let mut drive = spawn_drive(&sc, &rp, &inst, &out.join("truth.json"), 12.0);
    let armed_ns = obs.wait_armed(20.0).expect("armed on the drive's samples");
    std::thread::sleep(Duration::from_millis(500));
    let stall_ns = cdpr_wire::monotonic_ns();
    signal(&drive, "STOP");
    std::thread::sleep(Duration::from_millis(400));
    signal(&drive, "CONT");
    std::thread::sleep(Duration::from_millis(600));
    stop(&mut drive);
    stop(&mut guard);
    let st = obs.statuses.lock().unwrap().clone();
    let samples = obs.samples.lock().unwrap().clone();
    let disarmed = SupervisorMode::Disarmed as u32;
    let monitor = SupervisorMode::Monitor as u32;
    let safe_stop = SupervisorMode::SafeStop as u32;
    let stale = |s: &harness::SeenStatus| s.alarm_flags & ALARM_STALE_SAMPLES != 0;
    assert!(!st.is_empty());
    // every frame, whatever the mode, passes its checks and names the robot's 4 cables
    for s in &st {
        assert!(s.valid, "{s:?}");
        assert_eq!(s.n_cables as usize, robot.n_cables(), "{s:?}");
    }
    let first_sample_ns = samples.first().expect("samples seen").rx_ns;
    let before_drive: Vec<_> = st.iter().filter(|s| s.rx_ns < first_sample_ns).collect();
    assert!(
        before_drive.len() > 200,
        "statuses before the drive: {}",
        before_drive.len()
    );
    assert!(before_drive.iter().all(|s| s.mode == disarmed));
    // no sample ever: stale once the watchdog time passed since the guard's first frame
    let t0 = before_drive[0].rx_ns;
    assert!(
        before_drive
            .iter()
            .filter(|s| s.rx_ns > t0 + 200_000_000)
            .all(|s| stale(s)),
        "no sample for > 200 ms, yet a status without ALARM_STALE_SAMPLES"
    );
    // flying: not stale
    let flying: Vec<_> = st
        .iter()
        .filter(|s| s.rx_ns > armed_ns && s.rx_ns < stall_ns)
        .collect();
    assert!(flying.len() > 100);
    assert!(flying.iter().all(|s| s.mode == monitor && !stale(s)));
    // the stall: the last sample before it, then the first stale status
    let last_before = samples
        .iter()
        .filter(|x| x.rx_ns < stall_ns + 50_000_000)
        .map(|x| x.rx_ns)
        .max()
        .unwrap();
    let first_stale = st
        .iter()
        .find(|s| s.rx_ns > stall_ns && stale(s))
        .expect("the stall raises ALARM_STALE_SAMPLES");
    let after_ms = (first_stale.rx_ns - last_before) as f64 * 1e-6;
    println!(
        "stale alarm {after_ms:.1} ms after the last sample of the stall, mode {}",
        first_stale.mode
    );
    assert!(
        after_ms >= 95.0,
        "stale after {after_ms:.1} ms, before the watchdog time"
    );
    assert_eq!(first_stale.mode, safe_stop, "the stale watchdog safe-stops");
    // the drive resumed: its samples clear the stale bit, the SafeStop stays
    let resumed = samples
        .iter()
        .find(|x| x.rx_ns > first_stale.rx_ns)
        .expect("samples after SIGCONT")
        .rx_ns;
    let tail: Vec<_> = st
        .iter()
        .filter(|s| s.rx_ns > resumed + 50_000_000 && s.rx_ns < resumed + 400_000_000)
        .collect();
    assert!(tail.len() > 50, "statuses after the resume: {}", tail.len());
    assert!(tail.iter().all(|s| s.mode == safe_stop));
    assert!(
        tail.iter().any(|s| !stale(s)),
        "the stale bit never cleared after the drive resumed"
    );
    std::fs::remove_dir_all(&out).ok();
}

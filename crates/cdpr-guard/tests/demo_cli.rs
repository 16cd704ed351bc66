//! `cdpr-guard demo` refuses what cannot be a run (issue 17, item 5), as processes:
//!
//! - a scenario flown with another robot than its own is refused before anything starts,
//!   naming both robots (before: the drive exited with its scenario error while the guard ran
//!   for the whole budget, wrote a summary.json claiming the scenario's injected cut, exit 0);
//! - without `--robot` the scenario's own robot is used;
//! - a drive that cannot start (its scenario leaves the robot's box) ends the demo at once,
//!   exit code 2, with the drive's own error in the message, and no summary.json (an older
//!   one in the output folder is removed, not left to pass for this run).
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod harness;

use std::process::Command;
use std::time::Instant;

use harness::{config, drive_bin, guard_bin, out_dir};

fn demo(args: &[&std::ffi::OsStr]) -> (Option<i32>, String, f64) {
    let _ = drive_bin();
    let t0 = Instant::now();
    let o = Command::new(guard_bin())
        .env("CDPR_GUARD_NO_RT", "1")
        .arg("demo")
        .args(args)
        .output()
        .unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
        t0.elapsed().as_secs_f64(),
    )
}

#[test]
fn a_scenario_for_another_robot_is_refused_naming_both() {
    let out = out_dir("demo-mismatch");
    let robot = config("robots/planar_square_4.toml");
    let scenario = config("scenarios/stadium_camera_ellipse.toml");
    let (code, err, _) = demo(&[
        "--robot".as_ref(),
        robot.as_os_str(),
        "--scenario".as_ref(),
        scenario.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("\"stadium_camera\"") && err.contains("\"planar_square_4\""),
        "both robots named: {err}"
    );
    // refused before anything ran: no drive, no log, no summary
    assert!(!err.contains("cdpr-drive-sim:"), "{err}");
    assert!(!out.join("run.mcap").exists());
    assert!(!out.join("summary.json").exists());
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn a_drive_that_cannot_start_fails_the_demo_with_its_error_and_no_summary() {
    let out = out_dir("demo-nodrive");
    // rel_flight (planar square, 12 s) with one waypoint outside the robot's box: the
    // scenario parses, the drive refuses to fly it
    let src = std::fs::read_to_string(config("scenarios/rel_flight.toml")).unwrap();
    let robot = config("robots/planar_square_4.toml");
    let bad = src
        .replace(
            "robot = \"../robots/planar_square_4.toml\"",
            &format!("robot = {:?}", robot.display().to_string()),
        )
        .replace(
            "{ t_s = 3.0, position_m = [0.3, 0.2] }",
            "{ t_s = 3.0, position_m = [3.0, 0.2] }",
        );
    assert_ne!(bad, src);
    let scenario = out.join("outside_box.toml");
    std::fs::write(&scenario, bad).unwrap();
    let stale = out.join("summary.json");
    std::fs::write(&stale, "{\"from\": \"an earlier run\"}").unwrap();
    // no --robot: the scenario's own robot (the same file) is used
    let (code, err, wall_s) = demo(&[
        "--scenario".as_ref(),
        scenario.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    println!("demo ended after {wall_s:.2} s: {err}");
    assert_eq!(code, Some(2), "{err}");
    let last = err.lines().last().unwrap_or_default();
    assert!(
        last.contains("the drive exited") && last.contains("outside the robot's collision box"),
        "the drive's own error is the demo's: {last}"
    );
    assert!(last.contains("no summary written"), "{last}");
    assert!(!stale.exists(), "an earlier summary.json was left behind");
    // the guard stopped on the drive's exit, not at the end of its budget (12 s + 10 s)
    assert!(
        wall_s < 12.0,
        "the demo ran {wall_s:.1} s after the drive had failed"
    );
    std::fs::remove_dir_all(&out).ok();
}

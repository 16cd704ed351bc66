//! End-to-end on rigid-body robots (issue 15), two real processes per run: `cdpr-guard demo`
//! starts `cdpr-drive-sim` as a child over iceoryx2 and writes `summary.json`; a wire
//! observer in the test process subscribes to the demo's command and status services (what
//! the drive receives).
//!
//! - The 6-DOF IPAnema-class robot (`ipanema_2`) flies the shipped path that translates and
//!   rotates (`ipanema_2_rotate_cut`); one run per cable, each cut at the same point of the
//!   flight (at speed and while rotating). Every run: the drive's cut (`truth.json`) is
//!   detected and the right cable named within 5 cycles; braked and held: the core ends in
//!   `Hold` on the brake-and-hold branch, and the plant (the drive's ground truth, not the
//!   guard's estimate) is at rest (true speed below the recorded `rest_speed_m_s`, true
//!   angular rate below `rest_angular_rate_rad_s`) inside the collision box; every `Recovery`
//!   / `Hold` command frame the observer saw keeps the healthy cables inside the robot file's
//!   bounds; `summary.json` and the status frames carry the orientation and angular rate (the
//!   estimate at the end agrees with the true orientation, the failure happened while
//!   rotating); the log replays bit for bit through a fresh core with its recorded tuning.
//! - The planar 3-DOF rigid robot (`planar_rigid_4`, 4 cables: 3 = DOF left after a cut, no
//!   static hold in general): a cut during a rotating flight is detected and named within 5
//!   cycles, the fallback raises its alarm in the selection cycle (the branch the issue
//!   prescribes), healthy commanded tensions stay in bounds and the plant stays in the box
//!   (the shipped `planar_rigid_4_rotate_cut`). The redundant planar robot (`planar_rigid_5`,
//!   5 cables) flies `planar_rigid_5_rotate_cut` with an offline hold table and is braked and
//!   held like the 6-DOF robot.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod harness;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use cdpr_guard::summary::Summary;
use harness::{Observer, SeenCommand, SeenStatus, config, out_dir};

/// Detection latency bound, cycles (issue 15).
const MAX_LATENCY_CYCLES: i64 = 5;
/// Least fraction of its cycles on which the drive must receive a command (as `e2e.rs`).
const MIN_COMMAND_FRACTION: f64 = 0.95;

/// One demo run with the observer.
struct Run {
    out: PathBuf,
    summary: Summary,
    truth: serde_json::Value,
    commands: Vec<SeenCommand>,
    statuses: Vec<SeenStatus>,
}

/// Runs a test body on a thread with a 64 MiB stack: the in-process replay builds a
/// supervisor core (its fixed-capacity workspaces and per-cable planners are several hundred
/// kB), more than a test thread's default 2 MiB stack holds in the optimised debug profile.
fn on_big_stack(body: fn()) {
    std::thread::Builder::new()
        .stack_size(64 << 20)
        .spawn(body)
        .unwrap()
        .join()
        .unwrap();
}

/// `scenario` with `robot` as an absolute path (the file is written into the run's folder)
/// and its first cut re-targeted to `cable`.
fn scenario_text(base: &Path, robot: &Path, cable: usize) -> String {
    let text = std::fs::read_to_string(base).unwrap();
    let mut v: toml::Table = text.parse().unwrap();
    v.insert(
        "robot".into(),
        toml::Value::String(robot.display().to_string()),
    );
    let name = format!("{}_cut{cable}", v["name"].as_str().unwrap());
    v.insert("name".into(), toml::Value::String(name));
    let faults = v["faults"].as_array_mut().unwrap();
    let cut = faults
        .iter_mut()
        .find(|f| f["kind"].as_str() == Some("cut_cable"))
        .unwrap();
    cut.as_table_mut()
        .unwrap()
        .insert("cable".into(), toml::Value::Integer(cable as i64));
    toml::to_string(&v).unwrap()
}

/// Runs `cdpr-guard demo` on the scenario text with an observer on its instance; retried
/// (at most twice) only when the run did not end in `Hold` and the drive's own command
/// watchdog tripped (host starvation of the guard, as in `e2e.rs`).
fn demo(tag: &str, robot: &Path, scenario: &str, hash: u64) -> Run {
    demo_with(tag, robot, scenario, hash, &[])
}

/// [`demo`] with extra `cdpr-guard demo` arguments.
fn demo_with(
    tag: &str,
    robot: &Path,
    scenario: &str,
    hash: u64,
    extra: &[&std::ffi::OsStr],
) -> Run {
    let _ = harness::drive_bin();
    let mut attempt = 0;
    loop {
        let out = out_dir(&format!("{tag}-{attempt}"));
        let sc = out.join("scenario.toml");
        std::fs::write(&sc, scenario).unwrap();
        let stderr = std::fs::File::create(out.join("demo.stderr")).unwrap();
        // a fresh instance name (not the demo's `demo<pid>`: a reused pid can meet a stale
        // service of an earlier run, another build's frame types included)
        let inst = harness::instance(tag);
        let mut child = Command::new(harness::guard_bin())
            .env("CDPR_GUARD_NO_RT", "1")
            .arg("demo")
            .arg("--instance")
            .arg(&inst)
            .arg("--robot")
            .arg(robot)
            .arg("--scenario")
            .arg(&sc)
            .arg("--out")
            .arg(&out)
            .args(extra)
            .stdout(Stdio::null())
            .stderr(stderr)
            .spawn()
            .unwrap();
        let mut obs = Observer::start(&inst, hash);
        let end = Instant::now() + Duration::from_secs(120);
        let status = loop {
            if let Some(st) = child.try_wait().unwrap() {
                break st;
            }
            assert!(Instant::now() < end, "{tag}: demo did not end");
            std::thread::sleep(Duration::from_millis(20));
        };
        obs.finish();
        let err = std::fs::read_to_string(out.join("demo.stderr")).unwrap_or_default();
        assert!(status.success(), "{tag}: demo failed: {err}");
        let summary: Summary =
            serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
        let truth: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("truth.json")).unwrap()).unwrap();
        if let Some(t) = truth["watchdog_tripped_at_s"].as_f64()
            && attempt < 2
            && summary.final_mode != "Hold"
            && summary.recovery != "fallback"
        {
            println!("{tag}: drive watchdog tripped at {t:.3} s (host starvation), rerun");
            attempt += 1;
            continue;
        }
        let commands = obs.commands.lock().unwrap().clone();
        let statuses = obs.statuses.lock().unwrap().clone();
        return Run {
            out,
            summary,
            truth,
            commands,
            statuses,
        };
    }
}

fn v3(truth: &serde_json::Value, key: &str) -> [f64; 3] {
    let v: Vec<f64> = serde_json::from_value(truth[key].clone()).unwrap();
    [v[0], v[1], v.get(2).copied().unwrap_or(0.0)]
}

fn norm(v: [f64; 3]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Checks common to every run: the drive cut `cable` only, the guard named it within the
/// latency bound, the drive received commands on (nearly) every cycle, the plant ended inside
/// the collision box.
fn check_common(what: &str, r: &Run, robot: &cdpr_model::Robot, cable: usize, period_s: f64) {
    let s = &r.summary;
    let cuts: Vec<usize> = r.truth["cuts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["cable"].as_u64().unwrap() as usize)
        .collect();
    assert_eq!(cuts, vec![cable], "{what}: the drive's cuts");
    assert_eq!(s.detected_cable, Some(cable), "{what}: cable named");
    let lat = s.detection_latency_cycles.unwrap();
    assert!(
        (0..=MAX_LATENCY_CYCLES).contains(&lat),
        "{what}: latency {lat} cycles"
    );
    harness::assert_drive_received_commands(
        &r.truth,
        period_s,
        MIN_COMMAND_FRACTION,
        s.counters.commands_sent,
        what,
    );
    // readiness per cable while flying: every cable's slot evaluated on the status frame
    let n = robot.n_cables();
    let monitor = cdpr_wire::SupervisorMode::Monitor as u32;
    let evaluated = r
        .statuses
        .iter()
        .filter(|st| st.valid && st.mode == monitor)
        .filter(|st| st.readiness_kind[..n].iter().all(|&k| k != 0))
        .count();
    assert!(
        evaluated > 100,
        "{what}: only {evaluated} Monitor status frames with every cable's readiness"
    );
    // the plant inside the collision box
    let p = v3(&r.truth, "position_in_world_m");
    let dim = robot.motion().point_dim();
    assert!(
        robot.collision_box().contains(&p[..dim]),
        "{what}: true position {p:?} outside the box"
    );
}

/// Healthy commanded tensions of the Recovery / Hold frames the observer saw (the modes in
/// which the drive applies them): `(frames, smallest distance to the bounds, N)`.
fn commanded_margin(r: &Run, robot: &cdpr_model::Robot, cable: usize) -> (usize, f64) {
    let applied = [
        cdpr_wire::CommandMode::Recovery as u32,
        cdpr_wire::CommandMode::Hold as u32,
    ];
    let mut frames = 0;
    let mut margin = f64::INFINITY;
    for c in r.commands.iter().filter(|c| applied.contains(&c.mode)) {
        assert!(c.valid, "an invalid command frame on the wire");
        assert_eq!(c.n_cables as usize, robot.n_cables());
        frames += 1;
        for (i, cab) in robot.cables().iter().enumerate() {
            if i != cable {
                let t = c.tension_n[i];
                margin = margin.min((t - cab.tension_min_n).min(cab.tension_max_n - t));
            }
        }
    }
    (frames, margin)
}

/// The brake-and-hold checks of one run (`cable` cut): [`check_common`], the rigid-body
/// branch ending in `Hold`, the plant at rest by the recorded thresholds, healthy commanded
/// tensions in bounds, orientation and angular rate in `summary.json` and on the wire, and
/// the log replaying bit for bit.
fn check_braked_and_held(
    what: &str,
    r: &Run,
    robot: &cdpr_model::Robot,
    cable: usize,
    period_s: f64,
) {
    let s = &r.summary;
    println!("{what}: {}", serde_json::to_string(s).unwrap());
    check_common(what, r, robot, cable, period_s);
    assert_eq!(s.recovery, "rigid_brake", "{what}: recovery branch");
    assert_eq!(s.final_mode, "Hold", "{what}: held");
    // at rest by the plant's truth, with the core's own thresholds (recorded tuning)
    let rest_v = s.rest_speed_m_s.expect("rest_speed_m_s recorded");
    let rest_w = s
        .rest_angular_rate_rad_s
        .expect("rest_angular_rate_rad_s recorded");
    let v = norm(v3(&r.truth, "velocity_in_world_m_s"));
    let w = norm(v3(&r.truth, "angular_rate_rad_s"));
    assert!(v < rest_v, "{what}: true speed {v:.4} m/s");
    assert!(w < rest_w, "{what}: true angular rate {w:.4} rad/s");
    assert_eq!(
        s.final_at_rest,
        Some(true),
        "{what}: summary's rest verdict"
    );
    // healthy tensions as the drive received them
    let (frames, margin) = commanded_margin(r, robot, cable);
    assert!(
        frames > 100,
        "{what}: only {frames} Recovery / Hold frames seen"
    );
    assert!(
        margin >= -1e-9,
        "{what}: a healthy commanded tension {:.3} N outside its bounds",
        -margin
    );
    // orientation and angular rate: the failure happened while rotating, the estimate at
    // the end agrees with the plant's orientation, in summary.json and on the wire
    let theta = v3(&r.truth, "orientation_rad");
    let fail_w = norm(s.failure_angular_rate_rad_s.expect("failure angular rate"));
    assert!(
        fail_w > 0.1,
        "{what}: angular rate at the failure {fail_w:.3} rad/s"
    );
    let err = |a: [f64; 3]| norm([a[0] - theta[0], a[1] - theta[1], a[2] - theta[2]]);
    assert!(
        err(s.final_orientation_rad) < 0.02,
        "{what}: final orientation {:?}, true {theta:?}",
        s.final_orientation_rad
    );
    let last = r
        .statuses
        .iter()
        .rfind(|st| st.valid && st.mode == cdpr_wire::SupervisorMode::Hold as u32)
        .expect("a Hold status on the wire");
    assert!(
        err(last.orientation_rad) < 0.02 && norm(last.angular_rate_rad_s) < rest_w,
        "{what}: status frame orientation {:?} / rate {:?}, true {theta:?}",
        last.orientation_rad,
        last.angular_rate_rad_s
    );
    println!(
        "{what}: latency {} cycles, rest after {:.3} s, true |v| {v:.4} m/s, |w| {w:.4} \
         rad/s, min commanded tension margin {margin:.2} N over {frames} frames, clamps {}",
        s.detection_latency_cycles.unwrap(),
        s.time_to_rest_s.unwrap_or(f64::NAN),
        s.counters.wrench_clamps
    );
    // replay bit for bit with the recorded tuning
    let rep = cdpr_guard::replay::replay_log(&r.out.join("run.mcap"), robot).unwrap();
    assert!(
        rep.is_exact() && rep.breaks == 1,
        "{what}: replay {} mismatched of {} (contiguous {}), breaks {}, first {:?}",
        rep.mismatched_cycles,
        rep.cycles,
        rep.contiguous,
        rep.breaks,
        rep.first_mismatch
    );
}

#[test]
fn ipanema_2_every_cable_cut_while_translating_and_rotating_is_braked_and_held() {
    on_big_stack(ipanema_2_every_cable_cut_while_translating_and_rotating_is_braked_and_held_body);
}

fn ipanema_2_every_cable_cut_while_translating_and_rotating_is_braked_and_held_body() {
    let robot_path = config("robots/ipanema_2.toml");
    let robot = cdpr_model::Robot::from_toml_path(&robot_path).unwrap();
    let base = config("scenarios/ipanema_2_rotate_cut.toml");
    let period_s = cdpr_drive_sim::Scenario::from_toml_path(&base)
        .unwrap()
        .period_s;
    let mut failures = Vec::new();
    for cable in 0..robot.n_cables() {
        let what = format!("ipanema_2 cut of cable {cable}");
        let r = demo(
            &format!("ipanema2-{cable}"),
            &robot_path,
            &scenario_text(&base, &robot_path, cable),
            robot.config_hash(),
        );
        // every cable is flown and reported before the test fails
        let res = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            check_braked_and_held(&what, &r, &robot, cable, period_s);
        }));
        match res {
            Ok(()) => std::fs::remove_dir_all(&r.out).ok().unwrap_or(()),
            Err(e) => failures.push(format!(
                "{what}: {} (output kept in {})",
                e.downcast_ref::<String>()
                    .cloned()
                    .or_else(|| e.downcast_ref::<&str>().map(|m| (*m).to_string()))
                    .unwrap_or_default(),
                r.out.display()
            )),
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} cuts failed:\n{}",
        failures.len(),
        robot.n_cables(),
        failures.join("\n")
    );
}

/// The redundant planar rigid robot with an offline hold-pose table for the cut cable
/// (`demo --hold-tables`): braked and held; the replay rebuilds the core with the same table
/// (the run metadata's `hold_tables_dir`) and is refused, typed, once the folder is gone.
#[test]
fn planar_rigid_5_cut_while_rotating_is_braked_and_held() {
    on_big_stack(planar_rigid_5_cut_while_rotating_is_braked_and_held_body);
}

fn planar_rigid_5_cut_while_rotating_is_braked_and_held_body() {
    use wec_zonotope::residual_table::{
        ResidualTable, ResidualTableSettings, residual_table_file_name,
    };
    let robot_path = config("robots/planar_rigid_5.toml");
    let robot = cdpr_model::Robot::from_toml_path(&robot_path).unwrap();
    let base = config("scenarios/planar_rigid_5_rotate_cut.toml");
    let sc = cdpr_drive_sim::Scenario::from_toml_path(&base).unwrap();
    let (cable, _) = sc.first_cut().unwrap();
    let what = format!("planar_rigid_5 cut of cable {cable}");
    let tables = out_dir("planar-rigid-5-tables");
    let settings = ResidualTableSettings {
        step_m: 0.1,
        tilts_rad: vec![10f64.to_radians()],
        tension_margin_n: 1.0,
    };
    let table = ResidualTable::build(&robot, cable, &settings, &|_, _| {}).unwrap();
    assert!(table.best().is_some(), "{what}: the table holds no pose");
    table
        .save(tables.join(residual_table_file_name(cable)))
        .unwrap();
    let r = demo_with(
        "planar-rigid-5",
        &robot_path,
        &scenario_text(&base, &robot_path, cable),
        robot.config_hash(),
        &["--hold-tables".as_ref(), tables.as_os_str()],
    );
    let log = cdpr_guard::summary::read_log(&r.out.join("run.mcap")).unwrap();
    assert_eq!(
        log.meta.get(cdpr_guard::replay::META_HOLD_TABLES_DIR),
        Some(&tables.display().to_string()),
        "{what}: the run records its table folder"
    );
    // the replay loads the table and repeats the run bit for bit
    let rep = cdpr_guard::replay::replay_log(&r.out.join("run.mcap"), &robot).unwrap();
    assert!(
        rep.is_exact() && rep.breaks >= 1 && rep.plans >= 1,
        "{what}: replay with the table: {} mismatched of {}, contiguous {} (drops {}), \
         breaks {}, plans {}, first {:?}",
        rep.mismatched_cycles,
        rep.cycles,
        rep.contiguous,
        rep.recorder_drops,
        rep.breaks,
        rep.plans,
        rep.first_mismatch
    );
    let held = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        check_braked_and_held(&what, &r, &robot, cable, sc.period_s);
    }));
    std::fs::remove_dir_all(&tables).unwrap();
    let e = cdpr_guard::replay::replay_log(&r.out.join("run.mcap"), &robot).unwrap_err();
    assert!(
        matches!(e, cdpr_guard::GuardError::Config { .. }) && e.to_string().contains("hold"),
        "{what}: replay without the run's tables: {e}"
    );
    if let Err(p) = held {
        std::panic::resume_unwind(p);
    }
    std::fs::remove_dir_all(&r.out).ok();
}

#[test]
fn planar_rigid_cut_while_rotating_falls_back_with_its_alarm() {
    on_big_stack(planar_rigid_cut_while_rotating_falls_back_with_its_alarm_body);
}

fn planar_rigid_cut_while_rotating_falls_back_with_its_alarm_body() {
    let robot_path = config("robots/planar_rigid_4.toml");
    let robot = cdpr_model::Robot::from_toml_path(&robot_path).unwrap();
    // the shipped rotating flight, its cut
    let base = config("scenarios/planar_rigid_4_rotate_cut.toml");
    let sc = cdpr_drive_sim::Scenario::from_toml_path(&base).unwrap();
    let (cable, _) = sc.first_cut().unwrap();
    let what = format!("planar_rigid_4 cut of cable {cable}");
    let r = demo(
        "planar-rigid-4",
        &robot_path,
        &scenario_text(&base, &robot_path, cable),
        robot.config_hash(),
    );
    let s = &r.summary;
    println!("{what}: {}", serde_json::to_string(s).unwrap());
    check_common(&what, &r, &robot, cable, sc.period_s);
    let (frames, margin) = commanded_margin(&r, &robot, cable);
    assert!(
        margin >= -1e-9,
        "{what}: a healthy commanded tension {:.3} N outside its bounds ({frames} frames)",
        -margin
    );
    // 3 cables left for 3 DOF: the fallback, with its alarm in the selection cycle
    let log = cdpr_guard::summary::read_log(&r.out.join("run.mcap")).unwrap();
    let (k, plan) = log
        .cycles
        .iter()
        .enumerate()
        .find_map(|(k, c)| c.4.as_ref().map(|p| (k, p)))
        .expect("a /plan message");
    let cmd = &log.cycles[k].1;
    let sel = cmd.selection.as_ref().expect("selection logged");
    println!(
        "{what}: plan {} (rigid {}), alarm bits {:#x}, true |v| {:.4} m/s, |w| {:.4} rad/s",
        plan.kind,
        sel.rigid,
        cmd.alarm_flags,
        norm(v3(&r.truth, "velocity_in_world_m_s")),
        norm(v3(&r.truth, "angular_rate_rad_s"))
    );
    assert_eq!(plan.kind, "fallback", "{what}: branch");
    assert_eq!(sel.rigid, "too_few_cables", "{what}: reason");
    assert_ne!(
        cmd.alarm_flags & cdpr_wire::ALARM_FALLBACK,
        0,
        "{what}: alarm"
    );
    assert_eq!(sc.expected_recovery.as_deref(), Some("fallback"));
    std::fs::remove_dir_all(&r.out).ok();
}

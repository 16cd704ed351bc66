//! Process-level fault injection (issue 8): the daemon (`cdpr-guard run` / `demo`) and the
//! drive (`cdpr-drive-sim`) run as separate processes over iceoryx2 on a unique instance per
//! test; the harness stops, kills and restarts them with signals, observes the wire from the
//! test process and reads the daemon's MCAP back. Every test asserts and prints its figures:
//! detection cycles, commands published while alive (counted by the test's wire observer or
//! by the drive, never by the daemon itself: at least 95 % of the daemon's or the drive's
//! cycles), non-finite commands (0), commanded tensions outside bounds (0), time to safe state; and every daemon log replays bit for bit
//! (SUP-REQ-013). Requirements SUP-REQ-017..SUP-REQ-023 of `docs/safety.md`.
//!
//! Figures that depend on wall time (stall lengths, time to safe state) are printed, never
//! asserted; assertions use cycle and sequence counts.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod harness;

use std::path::PathBuf;
use std::time::Duration;

use cdpr_guard::summary::LogContents;
use harness::*;

const ROBOT: &str = "robots/planar_square_4.toml";
/// Daemon tuning of `cdpr-guard run` (`daemon_config()`): stale after 100 empty cycles.
const DAEMON_STALE_CYCLES: usize = 100;
/// Drive freshness window (`cdpr_drive_sim::COMMAND_MAX_AGE_SAMPLES`).
const MAX_AGE: u64 = cdpr_drive_sim::COMMAND_MAX_AGE_SAMPLES;

fn robot() -> (PathBuf, cdpr_model::Robot) {
    let p = config(ROBOT);
    let r = cdpr_model::Robot::from_toml_path(&p).unwrap();
    (p, r)
}

fn sleep_ms(ms: u64) {
    std::thread::sleep(Duration::from_millis(ms));
}

fn now() -> u64 {
    cdpr_wire::monotonic_ns()
}

/// Index of the first cycle at or after `t_ns` (injected clock).
fn cycle_at(log: &LogContents, t_ns: u64) -> usize {
    log.cycles
        .iter()
        .position(|c| c.0.now_ns >= t_ns)
        .unwrap_or(log.cycles.len())
}

/// Bound on the drive periods (1 ms) between the test reading its clock and a `kill -s STOP`
/// taking effect: one 10 Hz dead-node poll period (100 ms).
const STOP_LATENCY_CYCLES: usize = 100;

/// Index of the last cycle before `t_ns` that carried a sample. The fault timeline starts
/// only after [`wait_armed`], so the daemon has received samples before any `t_ns` used here.
fn last_sample_before(log: &LogContents, t_ns: u64) -> usize {
    log.cycles
        .iter()
        .rposition(|c| c.0.now_ns < t_ns && c.0.has_sample)
        .unwrap_or_else(|| {
            panic!(
                "no sample reached the daemon before t = {t_ns} ns (first cycle at {:?})",
                log.cycles.first().map(|c| c.0.now_ns)
            )
        })
}

/// Whether cycle `k` carried a sample the core accepted (no rejection logged).
fn valid_sample(log: &LogContents, k: usize) -> bool {
    log.cycles[k].0.has_sample && log.cycles[k].1.rejection.is_none()
}

/// Waits until the daemon flies Monitor on the drive's samples (seen on the wire), so a
/// fault is never injected before the processes are up (a race on a loaded host).
fn wait_armed(obs: &Observer, guard: &mut std::process::Child, drive: &mut std::process::Child) {
    if obs.wait_armed(20.0).is_none() {
        let g = stop(guard);
        let d = stop(drive);
        panic!(
            "daemon not armed on the drive's samples within 20 s (guard exit {g:?}: {}; drive exit {d:?}: {})",
            stderr_of(guard).trim(),
            stderr_of(drive).trim()
        );
    }
}

/// Share of a daemon's logged cycles whose command the wire observer must see (it loses a
/// frame only when descheduled for longer than its 8-frame queue lasts, 8 ms).
const MIN_SEEN_FRACTION: f64 = 0.95;
/// Share of the drive's cycles (first to last valid command) it must receive a command in
/// (the same tolerance as `tests/e2e.rs`).
const MIN_DRIVE_FRACTION: f64 = 0.95;

/// Commands of the daemon of `log` seen by the wire observer (see
/// [`harness::assert_commands_seen`]).
fn commands_seen(what: &str, obs: &Observer, log: &LogContents) {
    let seen = obs.commands.lock().unwrap().clone();
    assert_commands_seen(&seen, obs.started_ns, log, MIN_SEEN_FRACTION, what);
}

/// Commands of a `cdpr-guard demo` run counted by its drive (truth.json).
fn commands_received_by_drive(d: &Demo) {
    assert_drive_received_commands(
        &d.truth,
        d.scenario.period_s,
        MIN_DRIVE_FRACTION,
        d.summary.counters.commands_sent,
        &d.name,
    );
}

fn common_figures(what: &str, f: &Figures) {
    assert_eq!(f.non_finite, 0, "{what}: non-finite commands");
    assert_eq!(f.out_of_bounds, 0, "{what}: tensions outside bounds");
}

fn truth(path: &std::path::Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

fn speed(t: &serde_json::Value) -> f64 {
    let v: Vec<f64> = serde_json::from_value(t["velocity_in_world_m_s"].clone()).unwrap();
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// (a) SUP-REQ-017: the drive frozen with SIGSTOP for 1 ms and 50 ms is tolerated (the
/// daemon stays in Monitor); frozen for 2 s the stale watchdog (100 cycles) forces SafeStop
/// while the drive is still frozen, and after SIGCONT the drive's first samples receive
/// SafeStop: the drive engages its local stop and nothing resumes without a re-arm.
#[test]
fn drive_sigstop_stalls_short_tolerated_long_forces_latched_safe_stop() {
    let (rp, model) = robot();
    let inst = instance("stall");
    let out = out_dir("stall");
    let mcap = out.join("run.mcap");
    let mut guard = spawn_guard(&rp, &inst, &mcap, true, 9.0);
    let mut drive = spawn_drive(
        &config("scenarios/rel_flight.toml"),
        &rp,
        &inst,
        &out.join("truth.json"),
        12.0,
    );
    let obs = Observer::start(&inst, model.config_hash());
    wait_armed(&obs, &mut guard, &mut drive);
    sleep_ms(500);
    let mut windows = Vec::new();
    for ms in [1u64, 50, 2000] {
        let t0 = now();
        signal(&drive, "STOP");
        sleep_ms(ms);
        signal(&drive, "CONT");
        let t1 = now();
        windows.push((ms, t0, t1));
        sleep_ms(1000);
        // a resumed drive must keep running (a SIGCONT is no stop request)
        let exited = drive.try_wait().unwrap();
        if exited.is_some() {
            let _ = stop(&mut guard);
        }
        assert!(
            exited.is_none(),
            "cdpr-drive-sim exited ({exited:?}) after SIGSTOP {ms} ms + SIGCONT: {}",
            stderr_of(&mut drive).trim()
        );
    }
    stop(&mut guard);
    stop(&mut drive);
    let log = log(&mcap);
    let f = figures(&log, &bounds(&model));
    println!("stall figures: {f:?}");
    common_figures("stall", &f);
    commands_seen("stall", &obs, &log);
    let mode_at = |k: usize| log.cycles[k].1.supervisor_mode.clone();
    for (i, (ms, t0, t1)) in windows.iter().enumerate() {
        let k0 = last_sample_before(&log, *t0);
        let k1 = cycle_at(&log, *t1);
        // the stall the daemon saw: arrival (daemon clock) of the samples around the window
        let next_sample = (k0 + 1..log.cycles.len())
            .find(|&k| log.cycles[k].0.has_sample)
            .unwrap();
        let seen_ms = (log.cycles[next_sample].0.now_ns - log.cycles[k0].0.now_ns) as f64 * 1e-6;
        println!(
            "window {ms} ms: stop at {t0}, cont at {t1} ({:.1} ms); last sample before at cycle {k0} ({}), next at cycle {next_sample} ({})",
            (t1 - t0) as f64 * 1e-6,
            log.cycles[k0].0.now_ns,
            log.cycles[next_sample].0.now_ns
        );
        if *ms < 100 {
            let end = windows
                .get(i + 1)
                .map_or(log.cycles.len(), |w| cycle_at(&log, w.1));
            let bad = (k0..end).find(|&k| mode_at(k) != "Monitor");
            println!(
                "SIGSTOP {ms} ms: sample gap seen {seen_ms:.1} ms, empty cycles {}, mode kept Monitor: {}",
                next_sample - k0 - 1,
                bad.is_none()
            );
            assert!(
                bad.is_none(),
                "{ms} ms stall not tolerated: {:?} at cycle {:?}",
                bad.map(mode_at),
                bad
            );
        } else {
            let ks = (k0..log.cycles.len())
                .find(|&k| mode_at(k) == "SafeStop")
                .expect("long stall forces SafeStop");
            let cycles = ks - k0;
            let t_safe_ms = (log.cycles[ks].0.now_ns - log.cycles[k0].0.now_ns) as f64 * 1e-6;
            println!(
                "SIGSTOP {ms} ms: sample gap seen {seen_ms:.1} ms, SafeStop after {cycles} cycles, time to safe state {t_safe_ms:.1} ms (SafeStop before SIGCONT: {})",
                log.cycles[ks].0.now_ns < *t1
            );
            // The watchdog counts daemon cycles without a valid sample (1 ms period): it trips
            // at the latest on the (stale_cycles + 1)-th empty cycle after the last valid
            // sample the daemon received before the trip.
            let k_last = (0..ks)
                .rev()
                .find(|&k| valid_sample(&log, k))
                .expect("a valid sample before the trip");
            println!(
                "SIGSTOP {ms} ms: last valid sample at cycle {k_last} ({} cycles after the last sample before the STOP signal), SafeStop {} empty cycles later",
                k_last - k0,
                ks - k_last
            );
            assert!(
                ks - k_last <= DAEMON_STALE_CYCLES + 1,
                "stale watchdog late: {} empty cycles after the last valid sample",
                ks - k_last
            );
            // Counted from the wall-clock STOP (`t0`, read before the `kill` utility runs), the
            // drive keeps publishing until the signal takes effect: one sample per 1 ms period
            // for the `kill` process's start-up and delivery latency (these samples are real
            // and reset the watchdog). Bound: that latency is below one 10 Hz dead-node poll
            // period (100 ms = 100 drive periods), so the trip comes within
            // stale_cycles + 1 + STOP_LATENCY_CYCLES daemon cycles of the last sample before t0.
            assert!(
                cycles <= DAEMON_STALE_CYCLES + 1 + STOP_LATENCY_CYCLES,
                "stale watchdog cycles {cycles} after the STOP > {} + 1 + {STOP_LATENCY_CYCLES}",
                DAEMON_STALE_CYCLES
            );
            assert!(ks < k1, "SafeStop while the drive is still frozen");
            // latched: every later cycle stays SafeStop and commands SafeStop
            for k in ks..log.cycles.len() {
                assert_eq!(mode_at(k), "SafeStop", "cycle {k}");
                assert_eq!(log.cycles[k].1.mode, "SafeStop", "cycle {k}");
            }
        }
    }
    let tr = truth(&out.join("truth.json"));
    println!(
        "drive after the long stall: state {}, local stop at {} s, speed {:.4} m/s",
        tr["drive_state"],
        tr["local_stop_at_s"],
        speed(&tr)
    );
    assert_eq!(tr["drive_state"], "local_stop");
    assert!(speed(&tr) < 1e-3, "the braked platform does not move");
    assert_replays(&mcap, &model, "stall");
    drop(obs);
    std::fs::remove_dir_all(&out).ok();
}

/// (b) SUP-REQ-018: the drive SIGKILLed in flight and restarted (new process, new session):
/// the daemon reacts with SafeStop (the dead node seen by polling, or 100 empty cycles) or,
/// when the restarted drive's first sample comes first (its node creation cleans up the dead
/// node), with Disarmed (a new session in Monitor); from then on it never returns to Monitor
/// or Recovery and never re-arms by itself; after a SafeStop the restarted drive receives
/// SafeStop and engages its local stop.
#[test]
fn drive_sigkill_and_restart_safe_stops_and_never_resumes() {
    let (rp, model) = robot();
    let inst = instance("dkill");
    let out = out_dir("dkill");
    let mcap = out.join("run.mcap");
    let sc = config("scenarios/rel_flight.toml");
    let mut guard = spawn_guard(&rp, &inst, &mcap, true, 7.0);
    let mut d1 = spawn_drive(&sc, &rp, &inst, &out.join("truth1.json"), 12.0);
    let mut obs = Observer::start(&inst, model.config_hash());
    wait_armed(&obs, &mut guard, &mut d1);
    sleep_ms(1500);
    let t_kill = now();
    signal(&d1, "KILL");
    wait_exit(&mut d1, 5.0);
    sleep_ms(300);
    let mut d2 = spawn_drive(&sc, &rp, &inst, &out.join("truth2.json"), 12.0);
    sleep_ms(2500);
    stop(&mut d2);
    let _ = wait_exit(&mut guard, 10.0);
    obs.finish();
    // on the wire (status frames, `wire::AlarmTracker`): once the restarted drive's session
    // is seen, every status carries the latched ALARM_FOREIGN_SESSION (never re-armed here)
    let statuses = obs.statuses.lock().unwrap().clone();
    let seen = obs.samples.lock().unwrap().clone();
    let s1_wire = seen.iter().find(|x| x.rx_ns < t_kill).map(|x| x.session);
    let t_new = seen
        .iter()
        .find(|x| x.rx_ns > t_kill && Some(x.session) != s1_wire)
        .map(|x| x.rx_ns)
        .expect("observer saw the restarted drive");
    let after: Vec<_> = statuses
        .iter()
        .filter(|x| x.rx_ns > t_new + 50_000_000)
        .collect();
    assert!(!after.is_empty(), "statuses after the new session");
    assert!(
        after
            .iter()
            .all(|x| x.alarm_flags & cdpr_wire::ALARM_FOREIGN_SESSION != 0),
        "new-session alarm latched on the wire"
    );
    assert!(
        statuses
            .iter()
            .filter(|x| x.rx_ns < t_kill)
            .all(|x| x.alarm_flags & cdpr_wire::ALARM_FOREIGN_SESSION == 0),
        "no new-session alarm before the kill"
    );
    let log = log(&mcap);
    let f = figures(&log, &bounds(&model));
    println!("drive kill figures: {f:?}");
    common_figures("drive kill", &f);
    commands_seen("drive kill", &obs, &log);
    let k0 = last_sample_before(&log, t_kill);
    let s1 = log.cycles[k0].0.session_id;
    // first reaction: SafeStop (dead node polled, or 100 empty cycles) or, when the new
    // drive's first sample comes first, Disarmed (new session in Monitor): docs/safety.md
    let ks = (k0..log.cycles.len())
        .find(|&k| log.cycles[k].1.supervisor_mode != "Monitor")
        .expect("the daemon reacts to the kill");
    let first = log.cycles[ks].1.supervisor_mode.clone();
    let k_new = (k0..log.cycles.len())
        .find(|&k| log.cycles[k].0.has_sample && log.cycles[k].0.session_id != s1)
        .expect("samples of the restarted drive");
    println!(
        "drive SIGKILL: {first} after {} cycles ({:.1} ms); new session {:016x} first seen {} cycles after the kill; final session_changes {:?}",
        ks - k0,
        (log.cycles[ks].0.now_ns - log.cycles[k0].0.now_ns) as f64 * 1e-6,
        log.cycles[k_new].0.session_id,
        k_new - k0,
        log.counters.as_ref().map(|c| c.session_changes)
    );
    assert!(
        ks <= k_new,
        "the daemon reacts no later than the new session's first sample"
    );
    match first.as_str() {
        "SafeStop" => assert!(ks <= k0 + DAEMON_STALE_CYCLES + 1, "stale watchdog bound"),
        "Disarmed" => assert_eq!(ks, k_new, "disarmed by the new session"),
        other => panic!("{other} after the drive kill"),
    }
    assert!(log.counters.as_ref().unwrap().session_changes >= 1);
    // between the kill and the reaction the daemon still flies Monitor (it cannot know);
    // from then on it never leaves SafeStop / Disarmed and never re-arms by itself; a
    // SafeStop stays latched
    for k in ks..log.cycles.len() {
        let c = &log.cycles[k].1;
        assert!(
            matches!(c.supervisor_mode.as_str(), "Disarmed" | "SafeStop"),
            "cycle {k}: {} after the drive kill",
            c.supervisor_mode
        );
        if first == "SafeStop" {
            assert_eq!(c.mode, "SafeStop", "cycle {k}: latched");
        }
    }
    for (k, (i, ..)) in log.cycles.iter().enumerate().skip(k0 + 1) {
        assert_ne!(i.request, 1, "cycle {k}: no automatic re-arm");
    }
    let tr = truth(&out.join("truth2.json"));
    println!(
        "restarted drive: state {}, commands valid {}, local stop at {}",
        tr["drive_state"], tr["commands_valid"], tr["local_stop_at_s"]
    );
    if first == "SafeStop" {
        assert_eq!(tr["drive_state"], "local_stop", "restarted drive stopped");
    } else {
        // Disarmed: Monitor commands only, the drive keeps its own controller
        assert_ne!(tr["drive_state"], "following_guard");
    }
    assert_replays(&mcap, &model, "drive kill");
    std::fs::remove_dir_all(&out).ok();
}

/// (c) SUP-REQ-019: the daemon SIGKILLed while the drive follows its recovery / hold: the
/// drive's watchdog engages the local stop within `command_timeout_s` (counted in drive
/// cycles); the crash-truncated MCAP is a readable, replayable prefix; a restarted daemon
/// (without `--arm`) comes up Disarmed and stays there; once every process is gone the
/// instance's iceoryx2 services and shared-memory objects are back to the baseline (none).
#[test]
fn daemon_sigkill_drive_watchdog_stops_restart_is_disarmed_shm_baseline() {
    let (rp, model) = robot();
    let inst = instance("gkill");
    let out = out_dir("gkill");
    let baseline = ipc_resources(&inst);
    let mut obs = Observer::start(&inst, model.config_hash());
    let sc_path = config("scenarios/rel_cut_then_flight.toml");
    let sc = cdpr_drive_sim::Scenario::from_toml_path(&sc_path).unwrap();
    let timeout_cycles = (sc.drive.command_timeout_s / sc.period_s).round() as u64;
    let m1 = out.join("run1.mcap");
    let mut g1 = spawn_guard(&rp, &inst, &m1, true, 20.0);
    let mut drive = spawn_drive(&sc_path, &rp, &inst, &out.join("truth.json"), 8.0);
    // wait until the drive follows the guard (recovery after the cut at 1.3 s)
    let t_end = now() + 8_000_000_000;
    while now() < t_end
        && !obs
            .samples
            .lock()
            .unwrap()
            .iter()
            .any(|s| s.drive_state == 2)
    {
        sleep_ms(20);
    }
    sleep_ms(500);
    let during = ipc_resources(&inst);
    let t_kill = now();
    signal(&g1, "KILL");
    wait_exit(&mut g1, 5.0);
    sleep_ms(600);
    // restart without --arm
    let m2 = out.join("run2.mcap");
    let mut g2 = spawn_guard(&rp, &inst, &m2, false, 1.5);
    let g2_code = wait_exit(&mut g2, 15.0);
    let g2_err = stderr_of(&mut g2);
    stop(&mut drive);
    obs.finish();
    let samples = obs.samples.lock().unwrap().clone();
    let commands = obs.commands.lock().unwrap().clone();
    let observer_started_ns = obs.started_ns;
    drop(obs);
    sleep_ms(200);
    let after = ipc_resources(&inst);

    let following: Vec<_> = samples.iter().filter(|s| s.drive_state == 2).collect();
    assert!(!following.is_empty(), "the drive followed the guard");
    // the killed daemon's last command: every command of its session was published before
    // the kill (the observer may read the last ones a little later on a loaded host)
    let g1_session = commands
        .iter()
        .rfind(|c| c.rx_ns < t_kill)
        .expect("commands before the kill")
        .session;
    let last_cmd = commands.iter().rfind(|c| c.session == g1_session).unwrap();
    let tr = truth(&out.join("truth.json"));
    // The stop must come after the last command the drive took (sequence order: the observer
    // may read samples published before the kill only after it on a loaded host). A drive
    // already in its local stop at that point was stopped by something else (its watchdog
    // on a starved host): then the kill's reaction cannot be measured; say so.
    let stopped_before = samples
        .iter()
        .filter(|s| s.seq <= last_cmd.answers_seq && s.drive_state == 3)
        .map(|s| s.seq)
        .min();
    assert!(
        stopped_before.is_none(),
        "the drive was in its local stop from seq {stopped_before:?}, before the killed daemon's last command (answering seq {}); truth watchdog at {} s",
        last_cmd.answers_seq,
        tr["watchdog_tripped_at_s"]
    );
    let stop_s = samples
        .iter()
        .find(|s| s.seq > last_cmd.answers_seq && s.drive_state == 3)
        .expect("the drive engaged its local stop");
    let cycles = stop_s.seq - last_cmd.answers_seq;
    println!(
        "daemon SIGKILL: last command answered seq {} (mode {}), local stop from seq {} = {cycles} drive cycles later (timeout {timeout_cycles} cycles, freshness window {MAX_AGE}), {:.1} ms wall after the kill; truth watchdog at {} s",
        last_cmd.answers_seq,
        last_cmd.mode,
        stop_s.seq,
        (stop_s.rx_ns - t_kill) as f64 * 1e-6,
        tr["watchdog_tripped_at_s"]
    );
    assert!(
        matches!(last_cmd.mode, 2 | 3),
        "the drive followed Recovery/Hold"
    );
    // watchdog: no valid command for more than timeout_cycles after the last one it took,
    // which answered a sample at most MAX_AGE old
    assert!(cycles <= timeout_cycles + MAX_AGE + 2, "{cycles} cycles");
    assert!(tr["watchdog_tripped_at_s"].is_number());
    assert_eq!(tr["drive_state"], "local_stop");

    // the killed daemon's log is a replayable prefix
    let l1 = log(&m1);
    let f1 = figures(&l1, &bounds(&model));
    println!("killed daemon log figures: {f1:?}");
    common_figures("killed daemon", &f1);
    assert_commands_seen(
        &commands,
        observer_started_ns,
        &l1,
        MIN_SEEN_FRACTION,
        "killed daemon",
    );
    let n1 = assert_replays(&m1, &model, "killed daemon");
    let lost_ms = (t_kill - l1.cycles.last().unwrap().0.now_ns) as f64 * 1e-6;
    println!(
        "killed daemon log: {n1} cycles replayed, last record {lost_ms:.1} ms before the kill"
    );

    // the restarted daemon stays Disarmed and never commands motion
    assert_eq!(g2_code, Some(0), "restarted daemon: {g2_err}");
    let l2 = log(&m2);
    let f2 = figures(&l2, &bounds(&model));
    println!("restarted daemon figures: {f2:?}");
    common_figures("restarted daemon", &f2);
    assert_commands_seen(
        &commands,
        observer_started_ns,
        &l2,
        MIN_SEEN_FRACTION,
        "restarted daemon",
    );
    assert!(l2.cycles.len() > 500);
    for (k, (_, c, ..)) in l2.cycles.iter().enumerate() {
        assert_eq!(c.supervisor_mode, "Disarmed", "restarted daemon cycle {k}");
        // Monitor on the wire: the drive keeps its own state (here: its latched local stop);
        // the tensions of a Monitor command are advisory
        assert_eq!(c.mode, "Monitor", "restarted daemon cycle {k}");
    }
    assert_replays(&m2, &model, "restarted daemon");
    println!(
        "iceoryx2 (service files of the instance, iox2 shm objects host-wide): baseline {baseline:?}, during {during:?}, after {after:?}"
    );
    assert_eq!(baseline.0, 0);
    assert_eq!(during.0, 5, "the five services exist while running");
    assert_eq!(after.0, 0, "every service of the instance removed");
    std::fs::remove_dir_all(&out).ok();
}

/// (d) SUP-REQ-020: a second process publishing commands on the instance is refused
/// (`max_publishers(1)`): a second `cdpr-guard run` exits with an error naming the command
/// publisher, an in-process `GuardEndpoint` fails with `IpcError::Publisher { Commands }`;
/// the running daemon is unaffected. (e, part) A second drive (a foreign session on the
/// sample service) is refused the same way.
#[test]
fn second_command_publisher_and_second_drive_are_refused() {
    let (rp, model) = robot();
    let inst = instance("twopub");
    let out = out_dir("twopub");
    let mcap = out.join("run.mcap");
    let sc = config("scenarios/rel_flight.toml");
    let mut guard = spawn_guard(&rp, &inst, &mcap, true, 4.0);
    let mut drive = spawn_drive(&sc, &rp, &inst, &out.join("truth.json"), 12.0);
    let mut obs = Observer::start(&inst, model.config_hash());
    sleep_ms(1500);
    let mut g2 = spawn_guard(&rp, &inst, &out.join("intruder.mcap"), true, 2.0);
    let code = wait_exit(&mut g2, 10.0);
    let err = stderr_of(&mut g2);
    println!("second cdpr-guard: exit {code:?}: {}", err.trim());
    assert_eq!(code, Some(2));
    assert!(err.contains("Commands"), "{err}");
    let e = cdpr_wire::GuardEndpoint::new(&inst, "intruder", model.config_hash()).unwrap_err();
    println!("in-process second publisher: {e}");
    assert!(matches!(
        e,
        cdpr_wire::IpcError::Publisher {
            role: cdpr_wire::Role::Commands,
            ..
        }
    ));
    let mut d2 = spawn_drive(&sc, &rp, &inst, &out.join("truth2.json"), 2.0);
    let dcode = wait_exit(&mut d2, 10.0);
    let derr = stderr_of(&mut d2);
    println!("second drive: exit {dcode:?}: {}", derr.trim());
    assert_eq!(dcode, Some(2));
    assert!(derr.contains("Samples"), "{derr}");
    let _ = wait_exit(&mut guard, 10.0);
    stop(&mut drive);
    let log = log(&mcap);
    let f = figures(&log, &bounds(&model));
    println!("first daemon figures: {f:?}");
    common_figures("first daemon", &f);
    obs.finish();
    commands_seen("first daemon", &obs, &log);
    let sessions: std::collections::BTreeSet<u64> = log
        .cycles
        .iter()
        .filter(|c| c.0.has_sample)
        .map(|c| c.0.session_id)
        .collect();
    assert_eq!(
        sessions.len(),
        1,
        "only the first drive's session reached the daemon"
    );
    let armed = log
        .cycles
        .iter()
        .position(|c| c.1.supervisor_mode == "Monitor")
        .unwrap();
    assert!(
        log.cycles[armed..]
            .iter()
            .all(|c| c.1.supervisor_mode == "Monitor"),
        "the running daemon is unaffected (stays Monitor)"
    );
    assert_replays(&mcap, &model, "first daemon");
    std::fs::remove_dir_all(&out).ok();
}

/// (e) SUP-REQ-021: a drive with another robot description (another config hash) cannot
/// attach to the daemon's services (the `robot_config_hash` attribute differs): it exits
/// with an error and no sample of it reaches the daemon. In-stream wrong hashes and a
/// foreign (new) session from the same drive (`fault_duplicate_gap`, through `demo`): the
/// wrong-hash and bit-flipped samples are rejected and counted, the new session disarms.
#[test]
fn wrong_config_hash_and_foreign_session_are_rejected() {
    let (rp, model) = robot();
    let inst = instance("hash");
    let out = out_dir("hash");
    let mcap = out.join("run.mcap");
    let mut guard = spawn_guard(&rp, &inst, &mcap, true, 2.0);
    sleep_ms(300);
    let other = config("scenarios/prototype_2dof_break.toml");
    let other_robot = config("robots/prototype_2dof.toml");
    let mut d = spawn_drive(&other, &other_robot, &inst, &out.join("truth.json"), 2.0);
    let code = wait_exit(&mut d, 10.0);
    let err = stderr_of(&mut d);
    println!("drive with another robot: exit {code:?}: {}", err.trim());
    assert_eq!(code, Some(2));
    let _ = wait_exit(&mut guard, 10.0);
    let l = log(&mcap);
    assert!(
        l.cycles.iter().all(|c| !c.0.has_sample),
        "no foreign sample reached the daemon"
    );
    assert!(l.cycles.iter().all(|c| c.1.supervisor_mode == "Disarmed"));
    assert_replays(&mcap, &model, "no drive");

    let d = Demo::run(&config("scenarios/fault_duplicate_gap.toml"));
    let log = log(&d.mcap());
    let f = figures(&log, &bounds(&d.robot));
    println!(
        "fault_duplicate_gap figures: {f:?}, counters {:?}",
        d.summary.counters
    );
    common_figures("fault_duplicate_gap", &f);
    commands_received_by_drive(&d);
    let c = &d.summary.counters;
    // 2 bit flips + 2 wrong hashes, at least (more when the host delays the drive)
    assert!(c.invalid_samples >= 4, "{c:?}");
    assert!(c.duplicates >= 3 && c.gaps >= 5, "{c:?}");
    let wrong_hash = log
        .cycles
        .iter()
        .filter(|x| x.0.has_sample && x.0.config_hash != d.robot.config_hash())
        .count();
    assert_eq!(wrong_hash, 2, "two wrong-hash samples reached the core");
    // the log names every rejection and raises the alarm in its cycle (issue 8: rejected
    // and alarmed): a wrong hash is invalid input from a foreign description
    for (k, x) in log.cycles.iter().enumerate() {
        if x.0.has_sample && x.0.config_hash != d.robot.config_hash() {
            let r = x.1.rejection.as_ref().expect("wrong-hash sample rejected");
            assert_eq!(r.reason, "config_hash", "cycle {k}");
            let a = x.1.alarm_flags;
            assert_ne!(a & cdpr_wire::ALARM_INVALID_INPUT, 0, "cycle {k}: {a:#x}");
            assert_ne!(a & cdpr_wire::ALARM_FOREIGN_SESSION, 0, "cycle {k}: {a:#x}");
        }
        if x.1.rejection.is_none() {
            assert_eq!(
                x.1.alarm_flags & cdpr_wire::ALARM_INVALID_INPUT,
                0,
                "cycle {k}"
            );
        }
    }
    let count = |reason: &str| {
        log.cycles
            .iter()
            .filter(|x| x.1.rejection.as_ref().is_some_and(|r| r.reason == reason))
            .count() as u64
    };
    let logged_invalid = log
        .cycles
        .iter()
        .filter(|x| {
            x.1.rejection
                .as_ref()
                .is_some_and(|r| r.reason != "duplicate_or_old" && r.reason != "too_old")
        })
        .count() as u64;
    println!(
        "logged rejections: bad_crc {}, config_hash {}, duplicate_or_old {}, invalid total {logged_invalid}",
        count("bad_crc"),
        count("config_hash"),
        count("duplicate_or_old")
    );
    assert!(count("bad_crc") >= 2, "bit flips logged as bad_crc");
    // `inspect` / summary.json report the same per-reason counts
    assert_eq!(d.summary.rejections.get("config_hash"), Some(&2));
    assert_eq!(
        d.summary.rejections.get("bad_crc").copied(),
        Some(count("bad_crc"))
    );
    let drops = log.counters.as_ref().map_or(0, |c| c.recorder_drops);
    if drops == 0 {
        // every cycle is in the log: the logged reasons add up to the core's counters
        assert_eq!(logged_invalid, c.invalid_samples, "invalid samples logged");
        assert_eq!(count("duplicate_or_old"), c.duplicates, "duplicates logged");
        assert_eq!(count("too_old"), c.late_samples, "late samples logged");
    }
    let sessions: Vec<u64> = log
        .cycles
        .iter()
        .filter(|x| x.0.has_sample)
        .map(|x| x.0.session_id)
        .fold(Vec::new(), |mut v, s| {
            if v.last() != Some(&s) {
                v.push(s);
            }
            v
        });
    assert_eq!(sessions.len(), 2, "one session change");
    let k_new = log
        .cycles
        .iter()
        .position(|x| x.0.has_sample && x.0.session_id == sessions[1])
        .unwrap();
    println!(
        "new session at cycle {k_new}: mode before {}, after {}",
        log.cycles[k_new - 1].1.supervisor_mode,
        log.cycles[k_new].1.supervisor_mode
    );
    assert_eq!(log.cycles[k_new].1.supervisor_mode, "Disarmed");
    assert!(
        log.cycles[k_new..]
            .iter()
            .all(|x| x.1.supervisor_mode == "Disarmed"),
        "no re-arm after the foreign session"
    );
    assert_replays(&d.mcap(), &d.robot, "fault_duplicate_gap");
    d.cleanup();
    std::fs::remove_dir_all(&out).ok();
}

/// (f) SUP-REQ-022: a second cable cut during the recovery of the first (`rel_second_cut`,
/// two processes through `demo`): both breaks are named, and the second one puts the daemon
/// in the stricter state (SafeStop, latched) in the cycle it is declared.
#[test]
fn second_cut_during_recovery_goes_to_safe_stop() {
    // The run is repeated (at most twice) only when the drive's own command watchdog tripped
    // before the second cut could be named (`truth.json`): the host starved the guard, the
    // drive stopped locally and every cable went slack, which is the environment, not the
    // detector (the same rule as tests/e2e.rs). Every assertion applies to the kept run.
    let mut attempt = 0;
    let (d, log, f) = loop {
        let d = Demo::run(&config("scenarios/rel_second_cut.toml"));
        let log = log(&d.mcap());
        let f = figures(&log, &bounds(&d.robot));
        let cut2_s = d.truth["cuts"][1]["at_s"].as_f64().unwrap_or(f64::INFINITY);
        let tripped = d.truth["watchdog_tripped_at_s"].as_f64();
        // a discarded attempt must still be safe: no non-finite or out-of-bounds command (a
        // rerun never hides a safety failure); the commands the drive received are checked
        // on the kept run (a tripped drive watchdog, the reason for a rerun, is 20 missing)
        common_figures(&format!("rel_second_cut attempt {attempt}"), &f);
        match tripped {
            Some(t) if attempt < 2 && f.breaks.len() < 2 && t < cut2_s + 0.5 => {
                println!(
                    "rel_second_cut attempt {attempt}: drive watchdog tripped at {t:.3} s (second cut at {cut2_s} s; largest daemon cycle gap {:.1} ms): host starvation, rerun",
                    f.max_cycle_gap_ms
                );
                d.cleanup();
                attempt += 1;
            }
            _ => break (d, log, f),
        }
    };
    println!("rel_second_cut figures: {f:?}");
    common_figures("rel_second_cut", &f);
    commands_received_by_drive(&d);
    let cuts = d.truth["cuts"].as_array().unwrap();
    if f.breaks.len() < 2 {
        // say what ended the run instead (the failure below is the detector's)
        let ks = f.modes.iter().find(|m| m.2 == "SafeStop").map(|m| m.0);
        let empty_before = ks.map(|k| {
            log.cycles[..k]
                .iter()
                .rev()
                .take_while(|c| !c.0.has_sample)
                .count()
        });
        println!(
            "second cut not named: SafeStop at cycle {ks:?} after {empty_before:?} empty cycles; drive state {}, watchdog {}, cuts {}",
            d.truth["drive_state"], d.truth["watchdog_tripped_at_s"], d.truth["cuts"]
        );
    }
    assert_eq!(f.breaks.len(), 2, "both breaks named: {:?}", f.breaks);
    assert_eq!(f.breaks[0].1, 1);
    assert_eq!(f.breaks[1].1, 3);
    for (b, cut) in f.breaks.iter().zip(cuts) {
        let seq = log.cycles[..=b.0]
            .iter()
            .rev()
            .find(|c| c.0.has_sample)
            .unwrap()
            .0
            .seq;
        let first_after = cut["first_seq_after"].as_u64().unwrap();
        println!(
            "cable {} cut at {} s: named after {} samples",
            b.1,
            cut["at_s"],
            seq + 1 - first_after
        );
    }
    let k2 = f.breaks[1].0;
    assert_eq!(log.cycles[k2 - 1].1.supervisor_mode, "Recovery");
    assert_eq!(log.cycles[k2].1.supervisor_mode, "SafeStop");
    assert!(log.cycles[k2..].iter().all(|c| c.1.mode == "SafeStop"));
    assert_eq!(d.truth["drive_state"], "local_stop");
    println!(
        "time from the second cut's detection to the drive's local stop: truth local stop at {} s",
        d.truth["local_stop_at_s"]
    );
    assert_replays(&d.mcap(), &d.robot, "rel_second_cut");
    d.cleanup();
}

/// (g) SUP-REQ-023: a break where no planner applies (`prototype_2dof_late_break`: cable 1 cut
/// at 1.8 s near the end of the flight; the prototype has no elliptic planner and the linear
/// strategy's break-cycle prediction refuses the failure state, its flow swinging across the
/// box too fast): the fallback (best braking, hold at a statically feasible point,
/// alarm) is selected in the break cycle itself, and the selection log names the linear
/// refusal's reason, the same as the planners re-run on the logged failure state.
#[test]
fn infeasible_recovery_falls_back_in_the_break_cycle() {
    let d = Demo::run(&config("scenarios/prototype_2dof_late_break.toml"));
    let log = log(&d.mcap());
    let f = figures(&log, &bounds(&d.robot));
    println!("prototype figures: {f:?}");
    common_figures("prototype", &f);
    commands_received_by_drive(&d);
    let (kb, cable) = f.breaks[0];
    assert_eq!(cable, 1, "the cut cable is named first");
    let (kp, kind) = &f.plans[0];
    assert_eq!(kb, *kp, "plan selected in the break cycle");
    let plan = log.cycles[kb].4.as_ref().unwrap();
    let mut planners = supervisor::RecoveryPlanners::from_robot(&d.robot);
    let (params, _) = supervisor::model::params_from_robot(&d.robot).unwrap();
    let healthy = supervisor::kin::full_mask(params.n_cables) & !(1 << cable);
    let again = planners.plan(
        &params,
        cable,
        healthy,
        &plan.failure_position_m.into(),
        &plan.failure_velocity_m_s.into(),
    );
    println!(
        "break of cable {cable} at cycle {kb}: plan {kind} in the same cycle; reason: ellipse planner {} (status {:?}), linear planner {} ({}); failure speed {:.3} m/s; later breaks {:?}",
        if planners.has_ellipse(cable) {
            "present"
        } else {
            "absent"
        },
        planners.last_ellipse_status,
        if planners.has_linear(cable) {
            "present"
        } else {
            "absent"
        },
        again.1.linear.name(),
        nalgebra::Vector3::from(plan.failure_velocity_m_s).norm(),
        &f.breaks[1..]
    );
    assert!(
        again.0.is_none(),
        "this scenario no longer exercises an infeasible recovery (a planner applies)"
    );
    assert_eq!(kind, "fallback");
    assert_eq!(
        log.cycles[kb].1.mode, "Recovery",
        "braking starts in the break cycle"
    );
    // the reason is in the log: the /command of the break cycle carries the selection and
    // the fallback alarm
    let cmd = &log.cycles[kb].1;
    let sel = cmd
        .selection
        .as_ref()
        .expect("selection logged in the break cycle");
    println!(
        "logged selection: kind {}, ellipse {}, linear {}, alarm bits {:#x}",
        sel.kind, sel.ellipse, sel.linear, cmd.alarm_flags
    );
    assert_eq!(sel.kind, "fallback");
    assert_eq!(
        d.summary.selection.as_ref(),
        Some(sel),
        "summary.json selection"
    );
    assert_ne!(
        cmd.alarm_flags & cdpr_wire::ALARM_FALLBACK,
        0,
        "fallback alarm"
    );
    // the core's answer agrees with the planners re-run on the logged failure state
    let expect = match planners.last_ellipse_status {
        Some(st) => supervisor::output::EllipseOutcome::Answered(st),
        None => supervisor::output::EllipseOutcome::Absent,
    };
    assert_eq!(sel.ellipse, expect.name(), "ellipse answer");
    assert_eq!(sel.linear, again.1.linear.name(), "linear answer");
    assert!(
        sel.linear.starts_with("refused_"),
        "the linear branch exists and refused: {}",
        sel.linear
    );
    assert_replays(&d.mcap(), &d.robot, "prototype");
    d.cleanup();
}

/// (f, slip) SUP-REQ-024: a slipping cable (`rel_slip_cable`: from 1.3 s only 20 % of
/// cable 1's motor torque reaches its drum): the tension estimate of that cable collapses
/// below the slack threshold, the guard names cable 1 first and recovers without it.
#[test]
fn slipping_cable_is_named_and_recovered() {
    let d = Demo::run(&config("scenarios/rel_slip_cable.toml"));
    let log = log(&d.mcap());
    let f = figures(&log, &bounds(&d.robot));
    println!("rel_slip_cable figures: {f:?}");
    common_figures("rel_slip_cable", &f);
    commands_received_by_drive(&d);
    let (kb, cable) = f.breaks[0];
    let seq = log.cycles[..=kb]
        .iter()
        .rev()
        .find(|c| c.0.has_sample)
        .unwrap()
        .0
        .seq;
    // the slip starts at 1.3 s: sample 1300 is the first measured with it
    println!(
        "slip of cable 1 at 1.3 s: named cable {cable} at sample {seq} ({} samples after the slip), plan {:?}, final {}",
        seq as i64 - 1300,
        f.plans.first(),
        d.summary.final_mode
    );
    assert_eq!(cable, 1, "the slipping cable is named first");
    // a later break of another cable (seen on the loaded host) is the open false-alarm
    // defect of docs/safety.md, printed here, not part of this fault class
    println!("later breaks: {:?}", &f.breaks[1..]);
    assert_eq!(log.cycles[kb].1.supervisor_mode, "Recovery");
    assert_replays(&d.mcap(), &d.robot, "rel_slip_cable");
    d.cleanup();
}

/// (b, in place) SUP-REQ-018: an in-place drive restart (`rel_drive_restart`: down 50 ms,
/// then a new session from sequence 1) while the daemon monitors: the new session disarms
/// the daemon in the cycle its first sample arrives and nothing re-arms by itself.
#[test]
fn in_place_drive_restart_disarms() {
    let d = Demo::run(&config("scenarios/rel_drive_restart.toml"));
    let log = log(&d.mcap());
    let f = figures(&log, &bounds(&d.robot));
    println!("rel_drive_restart figures: {f:?}");
    common_figures("rel_drive_restart", &f);
    commands_received_by_drive(&d);
    let s0 = log
        .cycles
        .iter()
        .find(|c| c.0.has_sample)
        .unwrap()
        .0
        .session_id;
    let k_new = log
        .cycles
        .iter()
        .position(|c| c.0.has_sample && c.0.session_id != s0)
        .expect("the restarted drive's session");
    println!(
        "in-place restart: new session first seen at cycle {k_new} (seq {}), mode before {}, after {}",
        log.cycles[k_new].0.seq,
        log.cycles[k_new - 1].1.supervisor_mode,
        log.cycles[k_new].1.supervisor_mode
    );
    assert_eq!(log.cycles[k_new - 1].1.supervisor_mode, "Monitor");
    assert_eq!(log.cycles[k_new].1.supervisor_mode, "Disarmed");
    for (k, c) in log.cycles.iter().enumerate().skip(k_new) {
        assert_eq!(c.1.supervisor_mode, "Disarmed", "cycle {k}");
        assert_ne!(c.0.request, 1, "cycle {k}: no automatic re-arm");
    }
    assert_replays(&d.mcap(), &d.robot, "rel_drive_restart");
    d.cleanup();
}

/// SUP-REQ-033: the daemon frozen with SIGSTOP (200 ms, then 400 ms) and resumed with SIGCONT
/// keeps running: the interrupted listener wait is not a stop request (SIGINT / SIGTERM are),
/// the loop cycles on to the end of its `--duration-s` and exits 0, the frozen periods are
/// counted as deadline misses / sequence gaps, not as a stale drive or invalid samples, and the
/// log is finished and replays bit for bit.
#[test]
fn daemon_sigstop_freeze_is_survived() {
    let (rp, model) = robot();
    let inst = instance("gstop");
    let out = out_dir("gstop");
    let mcap = out.join("run.mcap");
    let sc = config("scenarios/rel_flight.toml");
    let mut guard = spawn_guard(&rp, &inst, &mcap, true, 5.0);
    let mut d = spawn_drive(&sc, &rp, &inst, &out.join("truth.json"), 10.0);
    let mut obs = Observer::start(&inst, model.config_hash());
    wait_armed(&obs, &mut guard, &mut d);
    sleep_ms(500);
    let mut freezes = Vec::new();
    for ms in [200, 400] {
        let t0 = now();
        signal(&guard, "STOP");
        sleep_ms(ms);
        signal(&guard, "CONT");
        freezes.push((t0, now()));
        sleep_ms(500);
        assert!(
            guard.try_wait().unwrap().is_none(),
            "the daemon exited after a {ms} ms SIGSTOP freeze: {}",
            stderr_of(&mut guard)
        );
    }
    let code = wait_exit(&mut guard, 15.0);
    let err = stderr_of(&mut guard);
    stop(&mut d);
    obs.finish();
    assert_eq!(code, Some(0), "daemon exit after its duration: {err}");
    let statuses = obs.statuses.lock().unwrap().clone();
    let (_, t_last_cont) = freezes[1];
    let later = statuses
        .iter()
        .filter(|x| x.rx_ns > t_last_cont + 200_000_000)
        .count();
    assert!(later > 100, "{later} statuses after the last freeze");
    let log = log(&mcap);
    let f = figures(&log, &bounds(&model));
    println!("daemon freeze figures: {f:?}, counters {:?}", log.counters);
    common_figures("daemon freeze", &f);
    commands_seen("daemon freeze", &obs, &log);
    let c = log.counters.as_ref().expect("counters logged");
    assert_eq!(
        c.invalid_samples, 0,
        "a frozen daemon sees no invalid sample"
    );
    assert!(
        c.gaps > 0,
        "the samples published during the freeze are counted as gaps"
    );
    // the daemon's own freeze is not a stale drive: it stays armed and never SafeStops
    let first_monitor = log
        .cycles
        .iter()
        .position(|x| x.1.supervisor_mode == "Monitor")
        .expect("armed");
    for (k, x) in log.cycles.iter().enumerate().skip(first_monitor) {
        assert_eq!(
            x.1.supervisor_mode, "Monitor",
            "cycle {k} after a daemon freeze"
        );
    }
    assert_replays(&mcap, &model, "daemon freeze");
    std::fs::remove_dir_all(&out).ok();
}

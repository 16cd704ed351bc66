//! The stale-sample watchdog measures time even when the daemon loop wakes late
//! (SUP-REQ-004): `cdpr-guard demo` on `fault_stall` (the drive publishes nothing for 5 ms at
//! 0.8 s and for 300 ms at 1.5 s, two real processes over iceoryx2). The daemon steps the
//! core on every tick of its 1 kHz grid while no sample arrives; a step that comes late (the
//! loop descheduled on a loaded host) ages the watchdog by the time that passed. The log must
//! show the guard going to SafeStop 100-150 ms after the last sample of the long stall
//! (stale_cycles = 100 periods, plus the lateness of descheduled wake-ups) and staying there;
//! the 5 ms stall is tolerated. (Until issue 17 the listener's timed wait woke the loop only
//! every scheduler tick, ~10 ms, while no sample arrived.)
//!
//! Before the fix the watchdog counted loop steps: a 300 ms stall gave ~30 steps and the run
//! ended in Monitor. (A 100 us polling wait fixed the count but starved the drive's process on
//! two cores: its own command watchdog tripped in the two-process e2e runs.)
//!
//! Second test (SUP-REQ-011): after the drive is SIGKILLed and restarted, the daemon's drive
//! liveness (recorded in every `/input`) comes back once the new drive's samples are
//! accepted, while the core stays Disarmed / SafeStop (no automatic re-arm).
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod harness;

use cdpr_guard::record::{InputMsg, ModeMsg};

/// The three tests each run a guard and a drive as real 1 kHz processes; on two cores, three
/// such pairs at once starve each other and the latencies under test measure the load instead.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

#[test]
fn sample_stall_trips_the_stale_watchdog_after_its_time() {
    let _serial = serial();
    let demo = harness::Demo::run(&harness::config("scenarios/fault_stall.toml"));
    let (out, s) = (demo.out.clone(), demo.summary.clone());
    let bytes = std::fs::read(out.join("run.mcap")).unwrap();
    let mut inputs = Vec::new();
    let mut modes = Vec::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        match m.channel.topic.as_str() {
            "/input" => inputs.push(serde_json::from_slice::<InputMsg>(&m.data).unwrap()),
            "/mode" => modes.push(serde_json::from_slice::<ModeMsg>(&m.data).unwrap()),
            _ => {}
        }
    }
    inputs.sort_by_key(|i| i.now_ns);
    // longest run of consecutive core steps without a sample, and the wall time it spans
    let (mut best, mut run, mut run_start, mut best_span_ns) = (0usize, 0usize, 0u64, 0u64);
    let mut best_start_ns = 0u64;
    let mut last_sample_ns = inputs[0].now_ns;
    for i in &inputs {
        if i.has_sample {
            if run > best {
                best = run;
                best_span_ns = i.now_ns - run_start;
                best_start_ns = run_start;
            }
            run = 0;
            last_sample_ns = i.now_ns;
        } else {
            if run == 0 {
                run_start = last_sample_ns;
            }
            run += 1;
        }
    }
    let span_cycles = best_span_ns / 1_000_000;
    println!(
        "longest sample gap: {best} core steps over {:.1} ms; modes {:?}; final {}",
        best_span_ns as f64 * 1e-6,
        modes.iter().map(|m| m.to.as_str()).collect::<Vec<_>>(),
        s.final_mode
    );
    // the 300 ms stall is the longest gap; the loop steps the core on every tick of it
    assert!(
        span_cycles >= 250,
        "the long stall was not seen: {span_cycles} ms"
    );
    // The watchdog measures time, not loop steps: a step that comes late ages the watchdog by
    // the periods that passed (and rounding happens once over the whole gap, so it never
    // expires before 100 ms). SafeStop must come after stale_cycles (100) periods of the
    // stall and at most a few coarse wake-ups later (each step ages it by at most
    // MAX_AGING_PERIODS = 32 periods; 150 ms bound).
    let safe_stop_ns = modes
        .iter()
        .find(|m| m.to == "SafeStop")
        .map(|m| m.now_ns)
        .expect("the stall trips the stale watchdog");
    let trip_ms = safe_stop_ns.saturating_sub(best_start_ns) as f64 * 1e-6;
    println!(
        "stale watchdog tripped {trip_ms:.1} ms after the last sample ({best} steps in the gap)"
    );
    assert!(
        (100.0..=150.0).contains(&trip_ms),
        "stale watchdog tripped {trip_ms:.1} ms after the last sample (expected 100-150 ms)"
    );
    // the stale watchdog trips: Monitor -> SafeStop, latched to the end, no break declared
    let to: Vec<&str> = modes.iter().map(|m| m.to.as_str()).collect();
    assert_eq!(to, ["Monitor", "SafeStop"], "mode changes {to:?}");
    assert_eq!(s.final_mode, "SafeStop");
    assert_eq!(s.detected_cable, None);
    // a command on (nearly) every cycle, samples or not, counted by the drive (it withholds
    // samples during a stall without advancing its sequence, so the guard's commands still
    // answer a fresh one); the guard's own `commands_sent == cycles` holds by construction
    harness::assert_drive_received_commands(
        &demo.truth,
        demo.scenario.period_s,
        0.95,
        s.counters.commands_sent,
        "fault_stall",
    );
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn restarted_drive_is_alive_again_but_the_core_stays_stopped_until_rearm() {
    let _serial = serial();
    use harness::{
        config, instance, log, out_dir, signal, spawn_drive, spawn_guard, stop, wait_exit,
    };
    let rp = config("robots/planar_square_4.toml");
    let inst = instance("alive");
    let out = out_dir("alive");
    let mcap = out.join("run.mcap");
    let sc = config("scenarios/rel_flight.toml");
    harness::drive_bin(); // built before the guard's run time starts
    let mut guard = spawn_guard(&rp, &inst, &mcap, true, 6.0);
    let mut d1 = spawn_drive(&sc, &rp, &inst, &out.join("truth1.json"), 12.0);
    std::thread::sleep(std::time::Duration::from_millis(1500));
    signal(&d1, "KILL");
    wait_exit(&mut d1, 5.0);
    // the dead node is polled at 10 Hz
    std::thread::sleep(std::time::Duration::from_millis(500));
    let mut d2 = spawn_drive(&sc, &rp, &inst, &out.join("truth2.json"), 12.0);
    std::thread::sleep(std::time::Duration::from_millis(2000));
    stop(&mut d2);
    let _ = wait_exit(&mut guard, 10.0);
    let log = log(&mcap);
    let c = &log.cycles;
    let armed = c
        .iter()
        .position(|x| x.1.supervisor_mode == "Monitor")
        .expect("armed on the first drive");
    let s1 = c[armed].0.session_id;
    let k_dead = (armed..c.len())
        .find(|&k| !c[k].0.drive_alive)
        .expect("the killed drive is declared dead");
    assert!(
        c[armed..k_dead]
            .iter()
            .all(|x| !x.0.has_sample || x.0.session_id == s1),
        "declared dead while the first drive was running"
    );
    let k_new = (k_dead..c.len())
        .find(|&k| c[k].0.has_sample && c[k].0.session_id != s1)
        .expect("samples of the restarted drive");
    let k_alive = (k_new..c.len())
        .find(|&k| c[k].0.drive_alive)
        .expect("drive_alive never comes back after the restart");
    println!(
        "dead at cycle {k_dead}, new session's first sample {} cycles later, alive again {} cycles after it",
        k_new - k_dead,
        k_alive - k_new
    );
    // once alive again it stays alive while the second drive runs; after its clean exit no
    // drive node is left, which is a drive gone too (declared within two 100 ms polls)
    let last_sample = c.iter().rposition(|x| x.0.has_sample).unwrap();
    assert!(c[k_alive..=last_sample].iter().all(|x| x.0.drive_alive));
    if let Some(k_gone) = (last_sample..c.len()).find(|&k| !c[k].0.drive_alive) {
        let dt_ms = (c[k_gone].0.now_ns - c[last_sample].0.now_ns) as f64 * 1e-6;
        assert!(
            dt_ms <= 250.0,
            "clean exit declared gone {dt_ms:.1} ms late"
        );
    }
    // the core never resumes by itself: Disarmed / SafeStop from the kill on, no re-arm
    for (k, x) in c.iter().enumerate().skip(k_dead) {
        assert!(
            matches!(x.1.supervisor_mode.as_str(), "Disarmed" | "SafeStop"),
            "cycle {k}: {}",
            x.1.supervisor_mode
        );
        assert_ne!(x.0.request, 1, "cycle {k}: automatic arm");
    }
    std::fs::remove_dir_all(&out).ok();
}

/// Third test (SUP-REQ-011, issue 17): a killed drive is declared dead even when another
/// process cleans its dead node up before the guard's next 100 ms poll (creating any iceoryx2
/// node, or `try_cleanup_dead_nodes`, cleans dead nodes host-wide). The guard used to require
/// a listed dead node, so it then saw neither an alive nor a dead drive and never raised
/// drive-dead (only the stale watchdog reported the loss).
#[test]
fn drive_death_is_seen_after_another_process_cleaned_up_its_node() {
    let _serial = serial();
    use harness::{config, instance, log, out_dir, signal, spawn_drive, spawn_guard, wait_exit};
    let rp = config("robots/planar_square_4.toml");
    let inst = instance("cleaned");
    let out = out_dir("cleaned");
    let mcap = out.join("run.mcap");
    let sc = config("scenarios/rel_flight.toml");
    harness::drive_bin();
    let mut guard = spawn_guard(&rp, &inst, &mcap, true, 2.5);
    let mut d1 = spawn_drive(&sc, &rp, &inst, &out.join("truth.json"), 12.0);
    std::thread::sleep(std::time::Duration::from_millis(1200));
    // CLOCK_MONOTONIC, the clock of the guard's `now_ns`: the drive is alive until here
    let t_kill_ns = cdpr_wire::monotonic_ns();
    signal(&d1, "KILL");
    wait_exit(&mut d1, 5.0);
    // a third process cleans the dead drive's node up at once, before the guard's poll
    cdpr_wire::quiet_iceoryx2_logs();
    let node = cdpr_wire::create_node("cleaner").unwrap();
    let cleaned = node.try_cleanup_dead_nodes();
    println!("cleanup right after the kill: {cleaned:?}");
    let _ = wait_exit(&mut guard, 10.0);
    let log = log(&mcap);
    let c = &log.cycles;
    let armed = c
        .iter()
        .position(|x| x.1.supervisor_mode == "Monitor")
        .expect("armed on the drive");
    let last_sample = c
        .iter()
        .rposition(|x| x.0.has_sample)
        .expect("samples were received");
    let k_dead = (armed..c.len()).find(|&k| !c[k].0.drive_alive).expect(
        "the killed drive is declared dead although its node was cleaned up by another process",
    );
    assert!(
        k_dead > last_sample,
        "declared dead while the drive was running"
    );
    // the 10 Hz poll declares it within two poll periods of the kill (measured from the kill,
    // not from the last sample: a drive descheduled on a loaded host stops publishing before
    // it is killed, which is the stale watchdog's business, not the liveness poll's)
    let t_from_ns = t_kill_ns.max(c[last_sample].0.now_ns);
    let dt_ms = c[k_dead].0.now_ns.saturating_sub(t_from_ns) as f64 * 1e-6;
    let gap_ms = t_kill_ns.saturating_sub(c[last_sample].0.now_ns) as f64 * 1e-6;
    println!(
        "drive declared dead {dt_ms:.1} ms after the kill (last sample {gap_ms:.1} ms before it)"
    );
    assert!(
        dt_ms <= 250.0,
        "drive declared dead {dt_ms:.1} ms after the kill"
    );
    std::fs::remove_dir_all(&out).ok();
}

//! The daemon loop ticks the core once per cycle period even when no sample arrives
//! (SUP-REQ-004): `cdpr-guard demo` on `fault_stall` (the drive publishes nothing for 5 ms at
//! 0.8 s and for 300 ms at 1.5 s, two real processes over iceoryx2). The flight log must show
//! a core step for (nearly) every period of the long stall, so the stale-sample watchdog
//! (`stale_cycles` consecutive steps without a valid sample; 100 in the daemon) trips and
//! the guard goes to SafeStop and stays there; the 5 ms stall is tolerated.
//!
//! Before the fix the loop waited for the tick with the listener's timed wait, which the
//! kernel rounds up to scheduler ticks (10 ms): a 300 ms stall gave ~30 steps and the run
//! ended in Monitor.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;
use std::process::Command;

use supervisor::record::{InputMsg, ModeMsg};
use supervisor::summary::Summary;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[test]
fn sample_stall_ticks_the_core_every_period_and_trips_the_stale_watchdog() {
    let r = root();
    let out = std::env::temp_dir().join(format!("cdpr-guard-daemon-loop-{}", std::process::id()));
    let st = Command::new(env!("CARGO_BIN_EXE_cdpr-guard"))
        .env("CDPR_GUARD_NO_RT", "1")
        .arg("demo")
        .arg("--robot")
        .arg(r.join("configs/robots/planar_square_4.toml"))
        .arg("--scenario")
        .arg(r.join("configs/scenarios/fault_stall.toml"))
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "demo failed: {}",
        String::from_utf8_lossy(&st.stderr)
    );
    let s: Summary =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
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
    let mut last_sample_ns = inputs[0].now_ns;
    for i in &inputs {
        if i.has_sample {
            if run > best {
                best = run;
                best_span_ns = i.now_ns - run_start;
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
    assert!(best > 100, "{best} steps: fewer than stale_cycles (100)");
    // the stale watchdog trips: Monitor -> SafeStop, latched to the end, no break declared
    let to: Vec<&str> = modes.iter().map(|m| m.to.as_str()).collect();
    assert_eq!(to, ["Monitor", "SafeStop"], "mode changes {to:?}");
    assert_eq!(s.final_mode, "SafeStop");
    assert_eq!(s.detected_cable, None);
    assert_eq!(s.counters.commands_sent, s.counters.cycles);
    std::fs::remove_dir_all(&out).ok();
}

//! SUP-REQ-032 (issue 8, soak): a short `cdpr-guard-tools soak` (two real processes at 1 kHz,
//! 15 s of looping nominal flight, the recorder on) shows no resource growth and no missed command:
//! open fds of both processes and their iceoryx2 objects identical at start (after warm-up) and
//! end, daemon RSS growth below 8 MiB (the mcap writer keeps ~320 B of chunk index per 25 ms
//! chunk; allocator noise), a command taken by the drive on at least 95 % of its cycles (counted
//! by the drive; it may miss some when its 8-deep buffer overflows under load), none invalid,
//! its watchdog never tripped, the log finished and contiguous. Timings are reported, never
//! asserted (the full 10-minute soak is a documented command).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;
use std::process::Command;

/// Stated tolerance on the daemon's RSS growth between the start and end snapshots, kB.
const RSS_GROWTH_TOLERANCE_KB: i64 = 8 * 1024;
/// Least share of the drive's cycles on which it must take a new command from the guard (the
/// rest: the guard descheduled on the loaded host, or the drive's 8-deep queue overflowed;
/// 20 cycles in a row trip its watchdog, asserted separately). The same tolerance as the
/// cdpr-guard end-to-end tests.
const MIN_COMMAND_FRACTION: f64 = 0.95;

#[test]
fn short_soak_has_no_growth_and_no_missed_commands() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let out = std::env::temp_dir().join(format!("cdpr-guard-soak-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let st = Command::new(env!("CARGO_BIN_EXE_cdpr-guard-tools"))
        .env("CDPR_GUARD_NO_RT", "1")
        .arg("soak")
        .arg("--robot")
        .arg(root.join("configs/robots/planar_square_4.toml"))
        .arg("--scenario")
        .arg(root.join("configs/scenarios/planar_square_linear.toml"))
        .args(["--minutes", "0.25", "--warmup-s", "4"])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&st.stderr);
    println!("{}\n{stderr}", String::from_utf8_lossy(&st.stdout));
    assert!(st.status.success(), "soak failed: {stderr}");
    let r: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("soak.json")).unwrap()).unwrap();
    let u = |v: &serde_json::Value| v.as_u64().unwrap();

    // ran at 1 kHz for the requested time (cycles ~ samples: loose bounds, not a timing check)
    let cycles = u(&r["cycles"]);
    assert!(cycles > 5_000, "{cycles} cycles in 15 s");
    assert_eq!(
        r["final_mode"], "Monitor",
        "nominal flight: armed, no alarm"
    );
    // no missed commands, counted by the drive (the core's own `commands_sent` is incremented
    // on every step, so `commands_sent == cycles` holds by construction): between the first
    // and the last valid command it took (its truth.json; period = simulated time / cycles),
    // the drive took a valid, fresh command (at most one per drive cycle) on at least
    // MIN_COMMAND_FRACTION of its cycles, never more than the guard sent, and rejected none
    let truth: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("truth.json")).unwrap()).unwrap();
    let f = |k: &str| truth[k].as_f64().unwrap();
    let period_s = f("t_s") / f("cycles");
    let span = ((f("last_valid_command_at_s") - f("first_valid_command_at_s")) / period_s).round()
        as u64
        + 1;
    let took = u(&truth["commands_valid"]);
    assert_eq!(
        took,
        u(&r["drive"]["commands_valid"]),
        "soak.json: the drive's count"
    );
    let sent = u(&r["commands_sent"]);
    println!(
        "the drive took {took} commands in the {span} cycles from its first to its last \
         ({:.2} %; {} cycles in all), the guard sent {sent} in {cycles} cycles; stale {}",
        100.0 * took as f64 / span as f64,
        truth["cycles"],
        truth["commands_stale"]
    );
    assert!(span > 5_000, "{span} drive cycles with commands in 15 s");
    assert!(
        took as f64 >= MIN_COMMAND_FRACTION * span as f64,
        "the drive took {took} commands in {span} cycles"
    );
    assert!(
        took <= sent,
        "the drive took {took} commands, the guard sent {sent}"
    );
    assert_eq!(u(&r["drive"]["commands_invalid"]), 0);
    assert!(r["drive"]["watchdog_tripped_at_s"].is_null());
    // late samples (queued while the loaded VM descheduled the daemon for > 50 ms) are not
    // invalid; they are reported, not asserted
    println!(
        "late samples {}, rejections {}",
        r["late_samples"], r["rejections"]
    );
    assert_eq!(
        u(&r["invalid_samples"]),
        0,
        "rejections: {}",
        r["rejections"]
    );
    // no growth
    let (s, e) = (&r["start"], &r["end"]);
    assert!(u(&e["t_s"]) > u(&s["t_s"]), "two distinct snapshots");
    assert_eq!(
        s["daemon"]["open_fds"], e["daemon"]["open_fds"],
        "daemon fds"
    );
    assert_eq!(s["drive"]["open_fds"], e["drive"]["open_fds"], "drive fds");
    assert_eq!(
        s["daemon"]["threads"], e["daemon"]["threads"],
        "daemon threads"
    );
    // the two processes' own iceoryx2 objects (attributed by node, port and service id; the
    // machine-wide count is blurred by other iceoryx2 users)
    assert!(u(&s["own_iceoryx2_objects"]) > 0);
    assert_eq!(
        s["own_iceoryx2_objects"], e["own_iceoryx2_objects"],
        "iceoryx2 objects"
    );
    let growth = u(&e["daemon"]["rss_kb"]) as i64 - u(&s["daemon"]["rss_kb"]) as i64;
    assert!(
        growth <= RSS_GROWTH_TOLERANCE_KB,
        "daemon RSS grew {growth} kB (> {RSS_GROWTH_TOLERANCE_KB} kB)"
    );
    let dgrowth = u(&e["drive"]["rss_kb"]) as i64 - u(&s["drive"]["rss_kb"]) as i64;
    assert!(
        dgrowth <= RSS_GROWTH_TOLERANCE_KB,
        "drive RSS grew {dgrowth} kB"
    );
    // the histogram saw every loop iteration that stepped the core
    assert!(u(&r["interval_us"]["count"]) > 5_000);
    assert!(
        r["interval_us"]["max_us"].as_f64().unwrap()
            >= r["interval_us"]["p50_us"].as_f64().unwrap()
    );
    assert_eq!(r["mcap_ok"], true, "flight log finished and contiguous");
    std::fs::remove_dir_all(&out).ok();
}

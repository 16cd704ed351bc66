//! SUP-REQ-030 (issue 8, MCAP integrity): the daemon SIGKILLed at random moments while it logs
//! beside a real drive process leaves a file that is a contiguous prefix of the run (no gap but
//! counted drops) losing at most the last 100 ms; a SIGTERM stop leaves a finished file; the
//! iceoryx2 objects return to their baseline. CI runs 10 rounds of `cdpr-guard-tools kill-campaign`
//! (the full >= 200 rounds are a documented command, results in BENCHMARKS.md).
//!
//! The campaign's own checker is not trusted here: every kept file is re-read with the mcap
//! crate directly and its sequences checked by an independent implementation.
//!
//! Issue 17, item 6: with `--recorder-process` (a `cdpr-guard record` process per round) every
//! round, SIGKILL or SIGTERM, leaves a finished file holding every cycle the recorder wrote.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Independent re-check: per-cycle record indices (MCAP sequence of `/counters`, and the
/// `record_index` field) advance by 1 + the drops counted between them.
fn recheck(path: &Path, finished: bool) -> (u64, u64) {
    let bytes = std::fs::read(path).unwrap();
    let strict = mcap::MessageStream::new(&bytes);
    let opts = mcap::read::Options::IgnoreEndMagic.into();
    let stream = if finished {
        strict.unwrap()
    } else {
        mcap::MessageStream::new_with_options(&bytes, opts).unwrap()
    };
    let mut last: Option<(u64, u64)> = None;
    let mut per_topic: BTreeMap<String, Vec<u32>> = BTreeMap::new();
    let mut cycles = 0;
    let mut errors = 0;
    for m in stream {
        let Ok(m) = m else {
            errors += 1;
            break;
        };
        per_topic
            .entry(m.channel.topic.clone())
            .or_default()
            .push(m.sequence);
        if m.channel.topic == "/counters" {
            let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
            let ix = v["record_index"].as_u64().unwrap();
            let drops = v["recorder_drops"].as_u64().unwrap();
            assert_eq!(u64::from(m.sequence), ix & 0xffff_ffff);
            if let Some((pix, pdrops)) = last {
                assert_eq!(
                    ix - pix - 1,
                    drops - pdrops,
                    "{}: gap not counted",
                    path.display()
                );
            } else {
                assert_eq!(ix, drops, "{}: first cycle", path.display());
            }
            last = Some((ix, drops));
            cycles += 1;
        }
    }
    if finished {
        assert_eq!(errors, 0, "a finished file reads to the end");
        let summary = mcap::read::Summary::read(&bytes).unwrap().expect("summary");
        let msgs: usize = per_topic.values().map(Vec::len).sum();
        assert_eq!(summary.stats.unwrap().message_count, msgs as u64);
    }
    // sparse event channels count 1, 2, 3, ...
    for t in ["/mode", "/plan"] {
        if let Some(s) = per_topic.get(t) {
            assert!(
                s.iter().enumerate().all(|(i, q)| *q as usize == i + 1),
                "{t}"
            );
        }
    }
    (cycles, errors)
}

#[test]
fn sigkill_campaign_leaves_contiguous_prefixes_and_clean_shared_memory() {
    let out = std::env::temp_dir().join(format!("cdpr-guard-kill-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let r = root();
    let st = Command::new(env!("CARGO_BIN_EXE_cdpr-guard-tools"))
        .arg("kill-campaign")
        .arg("--robot")
        .arg(r.join("configs/robots/planar_square_4.toml"))
        .arg("--scenario")
        .arg(r.join("configs/scenarios/planar_square_linear.toml"))
        .arg("--out")
        .arg(&out)
        .args([
            "--kills",
            "10",
            "--term-every",
            "5",
            "--min-ms",
            "50",
            "--max-ms",
            "700",
        ])
        // the daemons try their deployment set-up (SCHED_FIFO loop, recorder thread below it):
        // the 100 ms loss bound is a property of the deployed recorder; without the privilege
        // they run as ordinary threads and the campaign reports it (`recorder_rt_kills`)
        .args(["--seed", "7", "--keep", "--rt"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&st.stderr);
    println!("{}\n{stderr}", String::from_utf8_lossy(&st.stdout));
    assert!(st.status.success(), "campaign failed: {stderr}");
    let rep: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("campaign.json")).unwrap()).unwrap();
    assert_eq!(rep["rounds"], 10);
    assert_eq!(rep["kills"], 8);
    assert_eq!(rep["clean_stops"], 2);
    assert_eq!(rep["failures"], 0);
    assert!(rep["loss_ms_max"].as_f64().unwrap() <= 100.0);
    // the loss is measured against the last cycle the daemon published (status watcher): the
    // watcher must actually see the daemons, or the loss silently falls back to the silence
    assert!(
        rep["unobserved_kills"].as_u64().unwrap() < 8,
        "watcher saw the daemons"
    );
    // the drive's node, ports and services are gone after it stopped (attributed exactly;
    // machine-wide counts are blurred by other iceoryx2 users on a shared machine)
    assert!(rep["drive_objects"].as_u64().unwrap() > 0);
    assert_eq!(rep["drive_leftovers"].as_array().unwrap().len(), 0);
    let rounds = rep["per_round"].as_array().unwrap();
    let mut recovered = 0;
    for round in rounds {
        let k = round["round"].as_u64().unwrap();
        let path = out.join(format!("kill_{k:03}.mcap"));
        let sigterm = round["mode"] == "sigterm";
        assert_eq!(round["ok"], true, "{round}");
        assert_eq!(
            round["finished"], sigterm,
            "finished iff clean stop: {round}"
        );
        assert!(round["daemon_ports"].as_u64().unwrap() > 0, "{round}");
        assert_eq!(
            round["leftover_objects"].as_array().unwrap().len(),
            0,
            "{round}"
        );
        let (cycles, _) = recheck(&path, sigterm);
        assert_eq!(cycles, round["cycles"].as_u64().unwrap());
        recovered += cycles;
        // what the real-time set-up obtained is in every file, even a killed one
        let bytes = std::fs::read(&path).unwrap();
        let opts = mcap::read::Options::IgnoreEndMagic.into();
        let meta: BTreeMap<String, String> =
            mcap::read::LinearReader::new_with_options(&bytes, opts)
                .unwrap()
                .map_while(Result::ok)
                .filter_map(|rec| match rec {
                    mcap::records::Record::Metadata(m) => Some(m.metadata),
                    _ => None,
                })
                .flatten()
                .collect();
        // attempted (`--rt`): obtained or refused with the OS error, never silently skipped
        for key in ["rt_sched_fifo", "rt_recorder_sched_fifo"] {
            let v = meta.get(key).map(String::as_str);
            assert!(
                matches!(v, Some("yes" | "no")),
                "{key} = {v:?} in {}",
                path.display()
            );
        }
        assert_eq!(
            meta.get("rt_recorder_sched_fifo").map(String::as_str) == Some("yes"),
            round["recorder_rt"] == true,
            "the campaign reports what the file says"
        );
    }
    assert!(recovered > 0, "the daemon logged cycles");
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn sigkill_campaign_with_the_recorder_process_leaves_finished_files() {
    let out = std::env::temp_dir().join(format!("cdpr-guard-kill-proc-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let r = root();
    let st = Command::new(env!("CARGO_BIN_EXE_cdpr-guard-tools"))
        .arg("kill-campaign")
        .arg("--robot")
        .arg(r.join("configs/robots/planar_square_4.toml"))
        .arg("--scenario")
        .arg(r.join("configs/scenarios/planar_square_linear.toml"))
        .arg("--out")
        .arg(&out)
        .args(["--kills", "6", "--term-every", "3", "--min-ms", "50"])
        .args([
            "--max-ms",
            "700",
            "--seed",
            "11",
            "--keep",
            "--recorder-process",
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&st.stderr);
    println!("{}\n{stderr}", String::from_utf8_lossy(&st.stdout));
    assert!(st.status.success(), "campaign failed: {stderr}");
    let rep: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("campaign.json")).unwrap()).unwrap();
    assert_eq!(rep["recorder_process"], true);
    assert_eq!(rep["kills"], 4);
    assert_eq!(rep["failures"], 0);
    assert!(rep["loss_ms_max"].as_f64().unwrap() <= 100.0);
    for round in rep["per_round"].as_array().unwrap() {
        let k = round["round"].as_u64().unwrap();
        let path = out.join(format!("kill_{k:03}.mcap"));
        let sigterm = round["mode"] == "sigterm";
        assert_eq!(round["ok"], true, "{round}");
        // the recorder outlived the daemon, killed or not: always a finished file
        assert_eq!(round["finished"], true, "{round}");
        // a killed daemon ends the recording by its dead node, or by its publisher vanishing
        // when another process's node creation cleaned that dead node up first (iceoryx2
        // cleans dead nodes host-wide); either way nothing it received is lost (below)
        let ended = round["recorder_ended"].as_str().unwrap_or("");
        if sigterm {
            assert_eq!(ended, "end_of_run", "{round}");
        } else {
            assert!(matches!(ended, "daemon_dead" | "publisher_gone"), "{round}");
        }
        assert_eq!(round["recorder_lost"], 0, "{round}");
        // both of the daemon's nodes (loop and record publisher) were found and cleaned
        assert!(round["daemon_ports"].as_u64().unwrap() > 0, "{round}");
        assert_eq!(round["leftover_objects"].as_array().unwrap().len(), 0);
        let (cycles, errors) = recheck(&path, true);
        assert_eq!(errors, 0);
        assert_eq!(Some(cycles), round["recorder_written"].as_u64(), "{round}");
        assert_eq!(cycles, round["cycles"].as_u64().unwrap());
        assert!(cycles > 0, "{round}");
    }
    std::fs::remove_dir_all(&out).ok();
}

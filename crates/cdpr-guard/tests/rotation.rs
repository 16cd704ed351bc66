//! Log rotation of the flight recorder (issue 8: a daemon running for days must not keep one
//! growing file and an ever-growing chunk index in memory).
//!
//! - 1.5 s of synthetic cycles pushed at 1 kHz through `RecorderHandle` with 0.2 s segments:
//!   several segment files named `<stem>.<k:04>.mcap`, each finished and readable alone, each
//!   starting with the same run metadata and a segment record that chains to the previous
//!   file; read together the record indices run 0..n with no duplicate and no gap (checked
//!   independently with the mcap crate) and the content equals what was pushed;
//! - segment durations that are not finite and > 0 are typed errors;
//! - a crash-truncated last segment reads as a contiguous prefix; a torn middle segment is
//!   reported; stale segment files of an older run under the same name are not read;
//! - a segment file that cannot be created (a directory in its place) loses nothing: the
//!   current segment goes on, the failure is counted, the rotation is retried;
//! - a lockstep run recorded into a rotating and a one-file recorder at once replays bit for
//!   bit from both, and both read back to the same cycles.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use cdpr_drive_sim::{DriveSim, Publish, Scenario};
use cdpr_guard::GuardError;
use cdpr_guard::record::CycleRecord;
use cdpr_guard::recorder::segments::{
    META_SEGMENT, SegmentInfo, run_segments, segment_info, segment_path,
};
use cdpr_guard::recorder::verify::{check_bytes, check_log};
use cdpr_guard::recorder::{
    META_RECORDER_THREAD, META_RUN, RecorderHandle, RecorderOptions, RunMeta,
};
use cdpr_guard::replay::replay_log_with_config;
use cdpr_guard::summary::read_log;
use cdpr_wire::{EncoderSample, TensionCommand};
use supervisor::output::Mode;
use supervisor::{
    CycleInput, CycleOutput, OperatorRequest, RecoveryPlanners, Supervisor, SupervisorConfig,
    SupervisorError,
};

fn dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "cdpr-guard-rot-{tag}-{}-{}",
        std::process::id(),
        cdpr_wire::monotonic_ns()
    ));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Mode of synthetic cycle `k`: changes every 97 cycles, so mode changes (an event channel
/// with its own count) fall into every segment.
fn mode_of(k: u64) -> Mode {
    match (k / 97) % 3 {
        0 => Mode::Disarmed,
        1 => Mode::Monitor,
        _ => Mode::Hold(1),
    }
}

fn rec(k: u64) -> CycleRecord {
    let mut output = CycleOutput::default();
    output.counters.cycles = k + 1;
    output.counters.commands_sent = k + 1;
    output.status.mode = mode_of(k);
    CycleRecord {
        now_ns: 1_000_000 * (k + 1),
        input: CycleInput::EMPTY,
        output,
    }
}

fn setup() -> RunMeta {
    let mut m = RunMeta::default();
    m.entries.insert("setup".into(), "writer thread".into());
    m
}

fn meta() -> RunMeta {
    let mut m = RunMeta::default();
    m.entries.insert("robot".into(), "synthetic".into());
    m.entries.insert("scenario".into(), "rotation".into());
    m
}

/// Pushes `n` cycles at about 1 kHz (paced by the wall clock), waiting every 100 cycles until
/// the writer has taken them so the writer's time spans the run (liveness bound, not a timing
/// assertion).
fn push_paced(h: &mut RecorderHandle, n: u64) {
    push_range(h, 0..n);
}

fn push_range(h: &mut RecorderHandle, ks: std::ops::Range<u64>) {
    let t0 = Instant::now();
    let k0 = ks.start;
    for k in ks {
        let due = t0 + Duration::from_millis(k - k0);
        if let Some(d) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(d);
        }
        assert!(h.push(&rec(k)), "queue of 8192 never fills here");
        if k % 100 == 99 {
            let w0 = Instant::now();
            while h.written() < k + 1 {
                assert!(w0.elapsed() < Duration::from_secs(60), "writer stuck");
                std::thread::sleep(Duration::from_millis(1));
            }
        }
    }
}

/// The metadata records of one file, in order.
fn metadata_records(bytes: &[u8]) -> Vec<(String, BTreeMap<String, String>)> {
    mcap::read::LinearReader::new(bytes)
        .unwrap()
        .filter_map(|r| match r.unwrap() {
            mcap::records::Record::Metadata(m) => Some((m.name, m.metadata)),
            _ => None,
        })
        .collect()
}

/// Independent reading with the mcap crate: per topic, `(sequence, record_index or now_ns)`.
fn topic_sequences(paths: &[PathBuf]) -> BTreeMap<String, Vec<u32>> {
    let mut per: BTreeMap<String, Vec<u32>> = BTreeMap::new();
    for p in paths {
        let bytes = std::fs::read(p).unwrap();
        for m in mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            per.entry(m.channel.topic.clone())
                .or_default()
                .push(m.sequence);
        }
    }
    per
}

/// Records `n` paced cycles into `first` with `segment_s` segments, returns the handle's
/// segment count.
fn record_rotated(first: &Path, n: u64, segment_s: f64) -> u64 {
    let opts = RecorderOptions::new(8192)
        .with_thread_setup(Some(setup))
        .with_segment_s(segment_s)
        .unwrap();
    let mut h = RecorderHandle::start_with_options(first, &meta(), &opts).unwrap();
    let mut extra = RunMeta::default();
    extra
        .entries
        .insert("rt".into(), "added after start".into());
    h.add_metadata("cdpr_guard.extra", &extra).unwrap();
    push_paced(&mut h, n);
    assert_eq!(h.drops(), 0);
    let segments = h.segments();
    assert_eq!(h.finish().unwrap(), n, "every cycle written once");
    segments
}

#[test]
fn rotated_segments_are_finished_self_describing_and_contiguous_together() {
    let d = dir("basic");
    let first = d.join("flight.mcap");
    let n = 1500u64;
    let reported = record_rotated(&first, n, 0.2);

    let segs = run_segments(&first).unwrap();
    assert_eq!(segs.len() as u64, reported, "reader finds every segment");
    assert!(
        segs.len() >= 3,
        "1.5 s of cycles in 0.2 s segments: {} segments",
        segs.len()
    );
    for (k, p) in segs.iter().enumerate() {
        let want = if k == 0 {
            first.clone()
        } else {
            d.join(format!("flight.{k:04}.mcap"))
        };
        assert_eq!(*p, want);
        assert_eq!(segment_path(&first, k as u32), want);
    }
    assert!(
        !segment_path(&first, segs.len() as u32).exists(),
        "no file beyond the last segment"
    );

    // each segment alone: finished, contiguous from where its segment record says it starts
    let first_meta = metadata_records(&std::fs::read(&first).unwrap());
    let run_record = |recs: &[(String, BTreeMap<String, String>)], name: &str| {
        recs.iter().find(|(n, _)| n == name).map(|(_, m)| m.clone())
    };
    let mut total = 0u64;
    let mut next_index = 0u64;
    let mut prev_name = String::new();
    for (k, p) in segs.iter().enumerate() {
        let bytes = std::fs::read(p).unwrap();
        let chk = check_bytes(&bytes).unwrap();
        assert!(chk.finished, "segment {k} has its summary and footer");
        assert!(chk.is_contiguous_prefix(), "segment {k} alone: {chk:?}");
        assert!(chk.cycles > 0, "segment {k} holds cycles");
        assert_eq!(chk.summary_messages, Some(chk.messages));
        let info: SegmentInfo = segment_info(&bytes).unwrap();
        assert_eq!(info.segment, k as u32);
        assert_eq!(info.first_record_index, next_index, "segment {k} start");
        assert_eq!(info.previous, prev_name);
        assert_eq!(info.drops_before, 0);
        // the same run metadata (and the writer's set-up report, and the record added
        // after start) at the start of every segment, then the segment record
        let recs = metadata_records(&bytes);
        for name in [META_RUN, META_RECORDER_THREAD, "cdpr_guard.extra"] {
            assert_eq!(
                run_record(&recs, name),
                run_record(&first_meta, name),
                "segment {k}: {name}"
            );
            assert!(run_record(&recs, name).is_some());
        }
        assert_eq!(
            run_record(&recs, META_SEGMENT).unwrap(),
            info.to_meta(),
            "segment {k}"
        );
        total += chk.cycles;
        next_index += chk.cycles;
        prev_name = p.file_name().unwrap().to_string_lossy().into_owned();
    }
    assert_eq!(total, n, "the segments together hold every cycle once");

    // the run as one: check_log from the first segment
    let run = check_log(&first).unwrap();
    assert_eq!(run.segments, segs.len() as u64);
    assert!(run.finished && run.is_contiguous_prefix(), "{run:?}");
    assert_eq!(run.segment_errors, 0);
    assert_eq!(run.cycles, n);
    assert_eq!(run.missing_cycles, 0);

    // independent: every per-cycle channel's sequence is exactly 0..n across the files,
    // the /mode events are numbered 1..m across the files
    let per = topic_sequences(&segs);
    let want: Vec<u32> = (0..n as u32).collect();
    for t in [
        "/input",
        "/command",
        "/estimate",
        "/residuals",
        "/readiness",
        "/counters",
    ] {
        assert_eq!(per[t], want, "{t}: no duplicate, no gap across rotations");
    }
    // cycle 0 is Disarmed like the recorder's initial mode: no event for it
    let changes = (1..n).filter(|&k| mode_of(k) != mode_of(k - 1)).count() as u32;
    assert!(
        changes as usize > segs.len(),
        "mode events in several segments"
    );
    assert_eq!(
        per["/mode"],
        (1..=changes).collect::<Vec<u32>>(),
        "/mode counts 1, 2, 3, ... across rotations, one per change"
    );

    // content: what was pushed, in order
    let log = read_log(&first).unwrap();
    assert_eq!(log.cycles.len() as u64, n);
    for (k, (input, cmd, _, mode, _)) in log.cycles.iter().enumerate() {
        let k = k as u64;
        assert_eq!(input.now_ns, rec(k).now_ns, "cycle {k}");
        assert_eq!(cmd.supervisor_mode, mode_of(k).name(), "cycle {k}");
        let changed = k > 0 && mode_of(k) != mode_of(k - 1);
        assert_eq!(mode.is_some(), changed, "cycle {k}: mode event");
        if let Some(m) = mode {
            assert_eq!(m.to, mode_of(k).name());
            assert_eq!(m.from, mode_of(k - 1).name());
        }
    }
    let c = log.counters.unwrap();
    assert_eq!(c.record_index, n - 1);
    assert_eq!(c.cycles, n);
    assert_eq!(
        log.meta.get("setup").map(String::as_str),
        Some("writer thread")
    );
    assert!(
        !log.meta.contains_key("first_record_index"),
        "segment keys are not run metadata"
    );
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn segment_duration_must_be_finite_and_positive() {
    for bad in [
        0.0,
        -0.5,
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        1e300,
        1e-12,
    ] {
        match RecorderOptions::new(16).with_segment_s(bad) {
            Err(GuardError::Supervisor(SupervisorError::InvalidParameter {
                field, value, ..
            })) => {
                assert_eq!(field, "recorder segment_s");
                assert!(value.to_bits() == bad.to_bits(), "{value} vs {bad}");
            }
            other => panic!("{bad}: {other:?}"),
        }
    }
    assert_eq!(
        RecorderOptions::new(16).segment(),
        None,
        "no rotation by default"
    );
    let o = RecorderOptions::new(16).with_segment_s(0.25).unwrap();
    assert_eq!(o.segment(), Some(Duration::from_millis(250)));
}

#[test]
fn truncated_last_segment_is_a_contiguous_prefix_and_a_torn_middle_one_is_reported() {
    let d = dir("cut");
    let first = d.join("run.mcap");
    let n = 800u64;
    record_rotated(&first, n, 0.15);
    let segs = run_segments(&first).unwrap();
    assert!(segs.len() >= 3, "{} segments", segs.len());
    let cycles_of = |p: &Path| check_bytes(&std::fs::read(p).unwrap()).unwrap().cycles;
    let last = segs.last().unwrap().clone();
    let before: u64 = segs[..segs.len() - 1].iter().map(|p| cycles_of(p)).sum();
    let full = std::fs::read(&last).unwrap();
    let mut saw_partial = false;
    for cut in (0..full.len()).step_by(397) {
        std::fs::write(&last, &full[..cut]).unwrap();
        let alone = check_bytes(&full[..cut]);
        let run = check_log(&first).unwrap();
        assert!(!run.finished, "cut at {cut}: the run is not finished");
        assert!(run.is_contiguous_prefix(), "cut at {cut}: {run:?}");
        assert_eq!(run.segment_errors, 0);
        // the cut file counts when its segment record survived; otherwise the run ends
        // with the previous segment
        let in_last = match (&alone, segment_info(&full[..cut])) {
            (Ok(a), Some(_)) => a.cycles,
            _ => 0,
        };
        assert_eq!(run.cycles, before + in_last, "cut at {cut}");
        let log = read_log(&first).unwrap();
        assert_eq!(log.cycles.len() as u64, run.cycles, "cut at {cut}");
        assert!(
            log.cycles
                .iter()
                .enumerate()
                .all(|(k, c)| c.0.now_ns == rec(k as u64).now_ns),
            "cut at {cut}: the prefix of what was pushed"
        );
        saw_partial |= in_last > 0 && before + in_last < n;
    }
    assert!(saw_partial, "some cut kept part of the last segment");
    std::fs::write(&last, &full).unwrap();
    assert!(check_log(&first).unwrap().finished);

    // a torn segment before the last is a broken chain, not a prefix
    let mid = segs[1].clone();
    let mid_bytes = std::fs::read(&mid).unwrap();
    std::fs::write(&mid, &mid_bytes[..mid_bytes.len() * 2 / 3]).unwrap();
    let run = check_log(&first).unwrap();
    assert!(run.segment_errors > 0, "{run:?}");
    assert!(!run.is_contiguous_prefix());
    std::fs::write(&mid, &mid_bytes).unwrap();

    // a new run under the same name, without rotation: the old run's later segments stay on
    // disk but are not part of it
    let mut h = RecorderHandle::start(&first, 64, &meta()).unwrap();
    for k in 0..10 {
        assert!(h.push(&rec(k)));
    }
    h.finish().unwrap();
    assert!(segment_path(&first, 1).exists(), "stale segment left");
    assert_eq!(run_segments(&first).unwrap(), vec![first.clone()]);
    let run = check_log(&first).unwrap();
    assert!(
        run.finished && run.is_contiguous_prefix() && run.cycles == 10,
        "{run:?}"
    );
    assert_eq!(read_log(&first).unwrap().cycles.len(), 10);
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn a_segment_that_cannot_be_created_loses_nothing_and_rotation_is_retried() {
    let d = dir("blocked");
    let first = d.join("blk.mcap");
    let blocker = segment_path(&first, 1);
    std::fs::create_dir_all(&blocker).unwrap();
    let opts = RecorderOptions::new(8192).with_segment_s(0.1).unwrap();
    let mut h = RecorderHandle::start_with_options(&first, &meta(), &opts).unwrap();
    push_range(&mut h, 0..500);
    let failures = h.rotation_failures();
    assert!(failures >= 1, "the blocked rotation was tried");
    assert_eq!(
        h.segments(),
        1,
        "no segment while its file cannot be created"
    );
    std::fs::remove_dir(&blocker).unwrap();
    push_range(&mut h, 500..900);
    assert!(h.segments() >= 2, "rotation resumed once the path was free");
    assert_eq!(h.drops(), 0);
    assert_eq!(h.finish().unwrap(), 900);
    let segs = run_segments(&first).unwrap();
    assert!(segs.len() >= 2);
    let first_cycles = check_bytes(&std::fs::read(&first).unwrap()).unwrap().cycles;
    assert!(
        first_cycles >= 500,
        "segment 0 kept every cycle while blocked"
    );
    let run = check_log(&first).unwrap();
    assert!(run.finished && run.is_contiguous_prefix(), "{run:?}");
    assert_eq!((run.cycles, run.missing_cycles), (900, 0));
    std::fs::remove_dir_all(&d).ok();
}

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
fn a_rotated_lockstep_run_replays_bit_for_bit_like_one_file() {
    // the recording core and the replay's fresh one side by side exceed a test thread's
    // default stack (the core is some 300 kB)
    std::thread::Builder::new()
        .stack_size(64 << 20)
        .spawn(rotated_run_replays)
        .unwrap()
        .join()
        .unwrap();
}

fn rotated_run_replays() {
    let p = format!(
        "{}/../../configs/scenarios/prototype_2dof_break.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let sc = Scenario::from_toml_path(p).unwrap();
    let robot = cdpr_model::Robot::from_toml_path(&sc.robot_path).unwrap();
    let d = dir("replay");
    let rotated = d.join("rotated.mcap");
    let single = d.join("single.mcap");
    let mut m = meta();
    m.entries.insert(
        "config_hash".into(),
        format!("{:016x}", robot.config_hash()),
    );
    let opts = RecorderOptions::new(1 << 16).with_segment_s(0.05).unwrap();
    let mut rot = RecorderHandle::start_with_options(&rotated, &m, &opts).unwrap();
    let mut one = RecorderHandle::start(&single, 1 << 16, &m).unwrap();
    let mut sim = DriveSim::new(&robot, &sc, sc.seed).unwrap();
    let mut sup = build(&robot);
    let mut out = CycleOutput::default();
    let mut frame = EncoderSample::ZERO;
    let mut cmd: Option<TensionCommand> = None;
    let mut k = 0u64;
    loop {
        let rep = sim.step(cmd.as_ref(), &mut frame);
        let (s, chk) = cdpr_guard::wire::decode_sample(&frame);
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
        let r = CycleRecord {
            now_ns: now,
            input,
            output: out,
        };
        assert!(rot.push(&r));
        assert!(one.push(&r));
        cmd = Some(cdpr_guard::wire::encode_command(
            &out.command,
            1,
            k + 1,
            now,
            robot.config_hash(),
        ));
        k += 1;
        // give the rotating writer time to pass segment boundaries during the run
        if k.is_multiple_of(250) {
            let t0 = Instant::now();
            while rot.written() < k {
                assert!(t0.elapsed() < Duration::from_secs(60));
                std::thread::sleep(Duration::from_millis(1));
            }
            std::thread::sleep(Duration::from_millis(30));
        }
        if rep.done {
            break;
        }
    }
    assert_eq!(rot.drops() + one.drops(), 0);
    assert_eq!(rot.finish().unwrap(), k);
    assert_eq!(one.finish().unwrap(), k);

    let segs = run_segments(&rotated).unwrap();
    assert!(segs.len() >= 3, "{} segments", segs.len());
    let rep_rot = replay_log_with_config(&rotated, &robot, SupervisorConfig::default()).unwrap();
    let rep_one = replay_log_with_config(&single, &robot, SupervisorConfig::default()).unwrap();
    assert!(
        rep_rot.is_exact(),
        "rotated run: {} mismatched, first {:?}",
        rep_rot.mismatched_cycles,
        rep_rot.first_mismatch
    );
    assert!(rep_one.is_exact());
    assert_eq!(rep_rot.cycles as u64, k, "every cycle replayed");
    assert_eq!(rep_rot, rep_one, "the same replay as from one file");
    assert!(rep_rot.breaks >= 1, "the scenario's break is in the log");
    // the break happened after the first segment: replay crossed rotations with state
    let first_seg = check_bytes(&std::fs::read(&segs[0]).unwrap()).unwrap();
    let log_rot = read_log(&rotated).unwrap();
    let log_one = read_log(&single).unwrap();
    let brk = log_rot
        .cycles
        .iter()
        .position(|c| c.3.as_ref().is_some_and(|m| m.break_detected.is_some()))
        .unwrap();
    assert!(
        brk as u64 >= first_seg.cycles,
        "break at cycle {brk}, first segment holds {}",
        first_seg.cycles
    );
    assert_eq!(log_rot.cycles.len(), log_one.cycles.len());
    for (a, b) in log_rot.cycles.iter().zip(&log_one.cycles) {
        assert_eq!(
            serde_json::to_string(&(&a.0, &a.1, &a.2, &a.3, &a.4)).unwrap(),
            serde_json::to_string(&(&b.0, &b.1, &b.2, &b.3, &b.4)).unwrap()
        );
    }
    let chk = check_log(&rotated).unwrap();
    assert!(
        chk.finished && chk.is_contiguous_prefix() && chk.cycles == k,
        "{chk:?}"
    );
    std::fs::remove_dir_all(&d).ok();
}

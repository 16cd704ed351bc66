//! SUP-REQ-012 for the recorder-process mode: `RecordPublisher::push` (the cycle's side: encode
//! the record into a loaned shared-memory slot, seal, send) allocates nothing of its own: per
//! call exactly what one iceoryx2 0.10 publish costs by itself (measured here on the daemon's
//! command publish: `Publisher::loan_uninit` allocates the 48-byte shared state of every
//! loaned sample, `SampleMutUninit::new`; the daemon's command and status publishes pay the
//! same every cycle). A subscriber in the same process receives every pushed record, CRC-valid
//! and decoding to exactly the record pushed, after the run metadata; the end mark follows
//! `finish`.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::time::Duration;

use cdpr_guard::record::CycleRecord;
use cdpr_guard::recorder::binary::decode;
use cdpr_guard::recorder::publish::RecordPublisher;
use cdpr_guard::recorder::{META_RUN, META_START_NS, RunMeta};
use cdpr_wire::{
    Frame, GuardEndpoint, RecordContent, RecordFrame, RecordSubscriber, TensionCommand,
};
use supervisor::{CycleInput, CycleOutput, Sample};

mod counting_alloc;
use counting_alloc::allocs;

fn rec(k: u64) -> CycleRecord {
    let mut output = CycleOutput::default();
    output.counters.cycles = k + 1;
    output.estimate.position_m = [k as f64 * 1e-3, -0.5, f64::NAN];
    let mut s = Sample::ZERO;
    s.seq = k + 1;
    s.n_cables = 4;
    s.angle_rad[2] = k as f64 * 0.25;
    s.tension_n = [k as f64; supervisor::MAX_CABLES]; // finite: compared with ==
    CycleRecord {
        now_ns: 1_000_000 * (k + 1),
        input: CycleInput::with_sample(s),
        output,
    }
}

#[test]
fn push_allocates_nothing_and_every_record_arrives_intact() {
    cdpr_wire::quiet_iceoryx2_logs();
    let inst = format!(
        "recpub-{}-{}",
        std::process::id(),
        cdpr_wire::monotonic_ns()
    );
    let hash = 0x1234_5678_9abc_def0;
    // the recorder's side on its own thread: it reads until the end mark, then detaches (what
    // `finish` waits for)
    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    let inst2 = inst.clone();
    let reader = std::thread::Builder::new()
        .name("recpub-reader".into())
        .spawn(move || {
            let sub = RecordSubscriber::new(&inst2, "recpub-sub", hash).unwrap();
            ready_tx.send(()).unwrap();
            let mut frames = Vec::new();
            let mut f = RecordFrame::ZERO;
            let t0 = std::time::Instant::now();
            while t0.elapsed() < Duration::from_secs(20) {
                if sub.receive(&mut f).unwrap() {
                    frames.push(f);
                    if f.content == RecordContent::EndOfRun as u32 {
                        break;
                    }
                } else {
                    std::thread::sleep(Duration::from_micros(200));
                }
            }
            frames
        })
        .unwrap();
    ready_rx.recv().unwrap();
    let mut meta = RunMeta::default();
    meta.entries.insert("robot".into(), "test".into());
    // a long text forces a metadata record over several frames
    meta.entries.insert("long".into(), "x".repeat(5000));
    let mut p = RecordPublisher::start(&inst, hash, &meta, Duration::from_secs(5)).unwrap();
    // the counter sees this thread's allocations (so a zero below means something)
    let a = allocs();
    let probe: Vec<u64> = std::hint::black_box(Vec::with_capacity(16));
    assert!(allocs() > a && probe.capacity() >= 16);
    let n = 1500u64; // below the subscriber's 2048-frame queue: nothing overwritten
    let records: Vec<CycleRecord> = (0..n).map(rec).collect();
    let mut in_push = 0;
    for r in &records {
        let a = allocs();
        assert!(p.push(r));
        in_push += allocs() - a;
    }
    // the library's own cost of one publish, on the daemon's command service
    let ep = GuardEndpoint::new(&format!("{inst}-cmd"), "recpub-guard", hash).unwrap();
    let cmd = TensionCommand::ZERO;
    for _ in 0..10 {
        ep.publish_command(&cmd).unwrap();
    }
    let a = allocs();
    for _ in 0..n {
        ep.publish_command(&cmd).unwrap();
    }
    let per_publish = (allocs() - a) / n;
    println!("{n} pushes: {in_push} allocations; iceoryx2 publish alone: {per_publish} per call");
    assert!(
        per_publish <= 1,
        "iceoryx2 publish cost changed: {per_publish}"
    );
    assert_eq!(
        in_push,
        n * per_publish,
        "push allocated beyond iceoryx2's own publish"
    );
    assert_eq!(p.drops(), 0);
    p.finish().unwrap();

    let frames = reader.join().unwrap();
    let mut meta_text = Vec::new();
    let mut meta_parts = 0;
    let mut cycles = Vec::new();
    let mut ended = false;
    let mut last_seq = 0;
    for f in &frames {
        f.validate().unwrap();
        f.check_robot(hash, 0).unwrap();
        assert_eq!(f.header.seq, last_seq + 1, "frames in order, none lost");
        last_seq = f.header.seq;
        match f.content().unwrap() {
            RecordContent::Metadata => {
                assert!(cycles.is_empty(), "run metadata before any cycle");
                assert_eq!(f.part, meta_parts);
                meta_parts += 1;
                meta_text.extend_from_slice(f.used());
            }
            RecordContent::Cycle => {
                assert_eq!(f.record_index, cycles.len() as u64);
                assert_eq!(f.drops_before, 0);
                cycles.push(decode(f.used()).unwrap());
            }
            RecordContent::EndOfRun => ended = true,
            _ => unreachable!(),
        }
    }
    assert!(
        ended,
        "end mark after finish (last seq {last_seq}, {} cycles, {meta_parts} meta parts)",
        cycles.len()
    );
    assert!(
        meta_parts >= 3,
        "5 kB of metadata over several frames ({meta_parts})"
    );
    let m: serde_json::Value = serde_json::from_slice(&meta_text).unwrap();
    assert_eq!(m["name"], META_RUN);
    assert_eq!(m["entries"]["robot"], "test");
    assert_eq!(m["entries"]["long"].as_str().unwrap().len(), 5000);
    assert!(
        m["entries"][META_START_NS]
            .as_str()
            .unwrap()
            .parse::<u64>()
            .is_ok()
    );
    assert_eq!(cycles.len() as u64, n);
    for (k, (got, want)) in cycles.iter().zip(&records).enumerate() {
        assert_eq!(got.now_ns, want.now_ns, "{k}");
        assert_eq!(got.input, want.input, "{k}");
        assert_eq!(got.output.counters, want.output.counters, "{k}");
        assert_eq!(
            got.output.estimate.position_m.map(f64::to_bits),
            want.output.estimate.position_m.map(f64::to_bits),
            "{k}"
        );
    }
}

#[test]
fn start_fails_without_a_subscriber() {
    cdpr_wire::quiet_iceoryx2_logs();
    let inst = format!(
        "recpub-none-{}-{}",
        std::process::id(),
        cdpr_wire::monotonic_ns()
    );
    let e = RecordPublisher::start(&inst, 7, &RunMeta::default(), Duration::from_millis(100))
        .err()
        .expect("no recorder subscribed");
    let text = e.to_string();
    assert!(text.contains("no flight recorder subscribed"), "{text}");
    assert!(
        text.contains(&format!("cdpr-guard/{inst}/records")),
        "{text}"
    );
}

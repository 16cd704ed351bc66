//! SUP-REQ-012 / SUP-REQ-016 with log rotation: `RecorderHandle::push` (the cycle's side of
//! the recorder) allocates nothing while the writer thread rotates segments underneath it,
//! nor when the queue is full and records are dropped. Rotation (finishing a file, creating
//! the next) happens only on the writer thread, whose allocations are not counted: the counter
//! is per thread.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::time::{Duration, Instant};

use cdpr_guard::record::CycleRecord;
use cdpr_guard::recorder::segments::run_segments;
use cdpr_guard::recorder::verify::check_log;
use cdpr_guard::recorder::{RecorderHandle, RecorderOptions, RunMeta};
use supervisor::{CycleInput, CycleOutput};

mod counting_alloc;
use counting_alloc::allocs;

fn rec(k: u64) -> CycleRecord {
    let mut output = CycleOutput::default();
    output.counters.cycles = k + 1;
    CycleRecord {
        now_ns: 1_000_000 * (k + 1),
        input: CycleInput::EMPTY,
        output,
    }
}

#[test]
fn push_allocates_nothing_while_the_writer_rotates() {
    let dir = std::env::temp_dir().join(format!("cdpr-guard-rot-alloc-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let first = dir.join("alloc.mcap");
    // the counter sees this thread's allocations (so a zero below means something)
    let a = allocs();
    let probe: Vec<u64> = std::hint::black_box(Vec::with_capacity(16));
    assert!(allocs() > a && probe.capacity() >= 16);
    let opts = RecorderOptions::new(4096).with_segment_s(0.1).unwrap();
    let mut h = RecorderHandle::start_with_options(&first, &RunMeta::default(), &opts).unwrap();
    let n = 1200u64;
    let mut in_push = 0u64;
    let t0 = Instant::now();
    for k in 0..n {
        let due = t0 + Duration::from_millis(k);
        if let Some(d) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(d);
        }
        let r = rec(k);
        let a = allocs();
        let accepted = h.push(&r);
        in_push += allocs() - a;
        assert!(accepted);
    }
    let rotations_during_pushes = h.segments() - 1;
    // a burst far beyond the queue: the full-queue path (counted drops) allocates nothing too
    let burst: Vec<CycleRecord> = (n..n + 20_000).map(rec).collect();
    let a = allocs();
    let mut accepted = 0u64;
    for r in &burst {
        accepted += u64::from(h.push(r));
    }
    let in_burst = allocs() - a;
    let drops = h.drops();
    let written = h.finish().unwrap();
    println!(
        "{n} paced pushes: {in_push} allocations, {rotations_during_pushes} rotations; \
         burst: {in_burst} allocations, {drops} drops"
    );
    assert_eq!(in_push, 0, "push allocated while the writer rotated");
    assert_eq!(in_burst, 0, "push allocated on the full-queue path");
    assert!(
        rotations_during_pushes >= 2,
        "the writer rotated while the cycle pushed ({rotations_during_pushes})"
    );
    assert!(drops > 0, "the burst overflowed the queue");
    assert_eq!(written, n + accepted);
    let chk = check_log(&first).unwrap();
    assert!(chk.finished && chk.is_contiguous_prefix(), "{chk:?}");
    assert_eq!(chk.cycles, written);
    assert_eq!(chk.missing_cycles, chk.counted_drops);
    assert!(run_segments(&first).unwrap().len() >= 3);
    std::fs::remove_dir_all(&dir).ok();
}

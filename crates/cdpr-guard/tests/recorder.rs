//! SUP-REQ-016: logging never blocks the cycle, and the flight recorder keeps a crash-safe,
//! contiguous file.
//!
//! - a full queue drops and counts instead of blocking;
//! - a writer thread stalled inside `write(2)` of its sink (a sink that blocks until released,
//!   like a pipe nobody reads) does not stall `push`: it returns at once, the overflow is counted
//!   exactly, and once the sink drains the file proves the gap is exactly the counted drops;
//! - the periodic flush is real: without `finish`, another reader of the file on disk sees every
//!   drained record (a `BufWriter`-only flush would leave them in the process);
//! - a file cut at any byte offset reads back as a contiguous prefix, never a panic.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::io::{Cursor, Seek, SeekFrom, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::Duration;

use cdpr_guard::record::CycleRecord;
use cdpr_guard::recorder::verify::{check_bytes, check_log};
use cdpr_guard::recorder::{FLUSH_PERIOD, RecorderHandle, RunMeta};
use cdpr_guard::summary::read_log;
use supervisor::{CycleInput, CycleOutput};

fn rec(k: u64) -> CycleRecord {
    let mut output = CycleOutput::default();
    output.counters.cycles = k + 1;
    output.counters.commands_sent = k + 1;
    CycleRecord {
        now_ns: 1_000_000 * (k + 1),
        input: CycleInput::EMPTY,
        output,
    }
}

fn tmp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("cdpr-guard-rec-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Runs `f` on a thread and fails (instead of hanging) if it does not return within 60 s:
/// a liveness bound for "never blocks", not a timing measurement.
fn must_return<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::Builder::new()
        .name("pusher".into())
        .spawn(move || tx.send(f()).unwrap())
        .unwrap();
    rx.recv_timeout(Duration::from_secs(60))
        .expect("push blocked: the cycle would have stalled")
}

#[test]
fn full_queue_drops_and_counts_instead_of_blocking() {
    let path = tmp("burst.mcap");
    let mut rec_h = RecorderHandle::start(&path, 4, &RunMeta::default()).unwrap();
    let mut accepted = 0u64;
    let n = 20_000u64;
    for k in 0..n {
        accepted += u64::from(rec_h.push(&rec(k)));
    }
    let drops = rec_h.drops();
    assert_eq!(accepted + drops, n);
    assert!(drops > 0, "a 4-slot queue cannot absorb a 20k burst");
    let written = rec_h.finish().unwrap();
    assert_eq!(written, accepted);
    let log = read_log(&path).unwrap();
    assert_eq!(log.cycles.len() as u64, accepted);
    // accepted records are in order (a contiguous prefix plus counted drops, never reordered)
    assert!(log.cycles.windows(2).all(|w| w[0].0.now_ns < w[1].0.now_ns));
    let chk = check_log(&path).unwrap();
    assert!(chk.finished && chk.is_contiguous_prefix(), "{chk:?}");
    assert_eq!(chk.cycles, accepted);
    // every index not in the file is a counted drop, up to the last accepted record
    assert_eq!(chk.missing_cycles, chk.counted_drops);
    std::fs::remove_file(&path).ok();
}

/// An in-memory seekable sink whose writes block while the gate is closed.
#[derive(Clone)]
struct StallSink {
    buf: Arc<Mutex<Cursor<Vec<u8>>>>,
    gate: Arc<(Mutex<bool>, Condvar)>,
    blocked: Arc<AtomicBool>,
}

impl StallSink {
    fn new() -> Self {
        Self {
            buf: Arc::new(Mutex::new(Cursor::new(Vec::new()))),
            gate: Arc::new((Mutex::new(true), Condvar::new())),
            blocked: Arc::new(AtomicBool::new(false)),
        }
    }
    fn set_open(&self, open: bool) {
        *self.gate.0.lock().unwrap() = open;
        self.gate.1.notify_all();
    }
}

impl Write for StallSink {
    fn write(&mut self, data: &[u8]) -> std::io::Result<usize> {
        let mut open = self.gate.0.lock().unwrap();
        while !*open {
            self.blocked.store(true, Ordering::SeqCst);
            open = self.gate.1.wait(open).unwrap();
        }
        self.blocked.store(false, Ordering::SeqCst);
        drop(open);
        self.buf.lock().unwrap().write(data)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl Seek for StallSink {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.buf.lock().unwrap().seek(pos)
    }
}

#[test]
fn stalled_writer_never_stalls_push_and_the_gap_is_exactly_the_counted_drops() {
    let sink = StallSink::new();
    let cap = 64usize;
    let mut h =
        RecorderHandle::start_with_sink(sink.clone(), cap, &RunMeta::default(), "stall", None)
            .unwrap();
    // header written; now the sink stops accepting bytes
    sink.set_open(false);
    assert!(h.push(&rec(0)));
    // the writer takes record 0 and blocks in write(2) at its next flush
    let t0 = std::time::Instant::now();
    while !sink.blocked.load(Ordering::SeqCst) {
        assert!(t0.elapsed() < Duration::from_secs(30), "writer never wrote");
        std::thread::sleep(Duration::from_millis(1));
    }
    // record 0 is inside the writer (blocked writing its chunk), the queue is empty
    let written_at_stall = h.written();
    assert!(written_at_stall <= 1);
    // the cycle goes on pushing while the writer is stuck
    let burst = 10_000u64;
    let (h, accepted) = must_return(move || {
        let mut acc = 0u64;
        for k in 1..=burst {
            acc += u64::from(h.push(&rec(k)));
        }
        (h, acc)
    });
    let mut h = h;
    assert!(sink.blocked.load(Ordering::SeqCst), "writer still stalled");
    assert_eq!(
        accepted, cap as u64,
        "exactly the queue's slots are accepted"
    );
    assert_eq!(h.drops(), burst - cap as u64);
    assert_eq!(
        h.written(),
        written_at_stall,
        "nothing written while stalled"
    );
    // the sink drains; later records carry the drop count
    sink.set_open(true);
    let t1 = std::time::Instant::now();
    while h.written() < 1 + cap as u64 {
        assert!(
            t1.elapsed() < Duration::from_secs(30),
            "writer never resumed"
        );
        std::thread::sleep(Duration::from_millis(1));
    }
    for k in burst + 1..burst + 11 {
        assert!(h.push(&rec(k)), "queue drained: accepted again");
    }
    let pushed = h.pushed();
    let drops = h.drops();
    let written = h.finish().unwrap();
    assert_eq!(written + drops, pushed);
    let bytes = sink.buf.lock().unwrap().get_ref().clone();
    let chk = check_bytes(&bytes).unwrap();
    assert!(chk.finished && chk.is_contiguous_prefix(), "{chk:?}");
    assert_eq!(chk.cycles, written);
    assert_eq!(
        chk.missing_cycles, drops,
        "the gap is exactly the counted drops"
    );
    assert_eq!(chk.counted_drops, drops);
}

#[test]
fn periodic_flush_reaches_the_file_without_finish() {
    let path = tmp("flush.mcap");
    let mut h = RecorderHandle::start(&path, 1024, &RunMeta::default()).unwrap();
    let n = 300u64;
    for k in 0..n {
        assert!(h.push(&rec(k)));
        if k % 50 == 0 {
            std::thread::sleep(Duration::from_millis(1));
        }
    }
    // wait until the writer drained everything, then for one more flush after that
    let t0 = std::time::Instant::now();
    while h.written() < n {
        assert!(t0.elapsed() < Duration::from_secs(30));
        std::thread::sleep(Duration::from_millis(1));
    }
    let f0 = h.flushes();
    while h.flushes() < f0 + 2 {
        assert!(t0.elapsed() < Duration::from_secs(30));
        std::thread::sleep(FLUSH_PERIOD / 10);
    }
    // a second reader of the file on disk: not finished, but every record is there
    let chk = check_log(&path).unwrap();
    assert!(!chk.finished, "no footer before finish");
    assert!(chk.is_contiguous_prefix(), "{chk:?}");
    assert_eq!(
        chk.cycles, n,
        "flushed data is in the file, not only in a buffer"
    );
    assert_eq!(
        chk.channels
            .iter()
            .find(|c| c.topic == "/input")
            .unwrap()
            .messages,
        n
    );
    h.finish().unwrap();
    let done = check_log(&path).unwrap();
    assert!(done.finished && done.summary_messages == Some(done.messages));
    std::fs::remove_file(&path).ok();
}

#[test]
fn a_file_cut_at_any_offset_reads_back_as_a_contiguous_prefix() {
    let path = tmp("cut.mcap");
    let mut h = RecorderHandle::start(&path, 1024, &RunMeta::default()).unwrap();
    // several chunks: pushes spread over several flush periods
    for k in 0..240u64 {
        assert!(h.push(&rec(k)));
        if k % 40 == 39 {
            std::thread::sleep(FLUSH_PERIOD + Duration::from_millis(20));
        }
    }
    h.finish().unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let full = check_bytes(&bytes).unwrap();
    assert!(full.finished && full.cycles == 240, "{full:?}");
    let mut prev_cycles = 0;
    let mut saw_partial = false;
    let header_end = 64; // magic + header record + a bit
    for n in (header_end..bytes.len())
        .step_by(61)
        .chain(bytes.len() - 64..bytes.len())
    {
        let c = check_bytes(&bytes[..n]).unwrap();
        if c.meta_records.is_empty() {
            // cut inside the header / before the run metadata: nothing recovered
            assert_eq!(c.cycles, 0);
            continue;
        }
        assert!(c.is_contiguous_prefix(), "cut at {n}: {c:?}");
        assert!(!c.finished || n == bytes.len());
        assert!(
            c.cycles >= prev_cycles,
            "more bytes never give fewer cycles"
        );
        assert!(c.cycles <= 240);
        saw_partial |= c.cycles > 0 && c.cycles < 240;
        prev_cycles = c.cycles;
    }
    assert!(saw_partial, "some cut kept a partial run");
    std::fs::remove_file(&path).ok();
}

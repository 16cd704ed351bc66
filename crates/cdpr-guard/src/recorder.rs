//! MCAP flight recorder on its own named thread behind a bounded queue.
//!
//! The cycle calls [`RecorderHandle::push`] with a `Copy` [`CycleRecord`]: a `try_send` into a
//! preallocated `sync_channel`; when the queue is full the record is dropped and counted, the
//! cycle never blocks. The writer thread encodes JSON (schema encoding `jsonschema`, message
//! encoding `json`, so Foxglove and the Python `mcap` package read the file), finishes the open
//! chunk and flushes it to the file descriptor (`write(2)`, not only a user-space buffer) every
//! [`FLUSH_PERIOD`] (25 ms, so a crash loses at most about the last 100 ms) and finishes the file
//! (summary + footer) on [`RecorderHandle::finish`].
//!
//! Sequence numbers: every per-cycle channel carries the cycle's record index (the number of
//! records pushed before it, dropped ones included) as its MCAP `sequence`, and `/counters`
//! carries the index and the drops counted before it was queued, so a reader can prove a
//! recovered file is a contiguous prefix with only counted drops missing
//! ([`verify::check_log`]). The sparse `/mode` and `/plan` channels number their own messages
//! 1, 2, 3, ...
//!
//! The channels, their message fields and JSON schemas and the run-metadata keys are defined
//! once in [`crate::log`] (the writer registers [`crate::log::Channel::ALL`] and writes
//! through the enum; the per-message encoders are in [`crate::record`], shared with replay).
//!
//! Log rotation ([`RecorderOptions::with_segment_s`], [`segments`]): the writer thread
//! finishes the current file and continues in the next one between two cycles; indices and
//! event counts continue, so a rotated run reads, checks and replays like one file.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TryRecvError, TrySendError, sync_channel};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use serde::Serialize;

use crate::error::GuardError;
use crate::log::{Channel, N_CHANNELS};
use crate::record::{
    CommandMsg, CountersMsg, CycleRecord, EstimateMsg, InputMsg, ModeMsg, PlanMsg, ReadinessMsg,
    ResidualsMsg,
};
use supervisor::output::Mode;

pub mod archive;
pub mod binary;
mod options;
pub mod publish;
pub mod remote;
mod rotate;
pub mod segments;
pub mod sink;
pub mod verify;

pub use self::options::RecorderOptions;
use self::rotate::{OpenSegment, Rotation, open_mcap, write_preamble};
use self::segments::{SegmentInfo, segment_path};
pub use self::sink::{RecordSink, RecorderMode};

/// How often the writer thread finishes its open chunk and flushes it to the file.
///
/// Each chunk is compressed into a buffer and written in one piece at its flush (the writer
/// does not seek back to patch a chunk header), so a kill loses the records of the open chunk
/// plus whatever the writer thread had not yet taken from the queue: about one period plus
/// any stall of the writer (descheduled, or blocked in `write(2)` by dirty-page throttling on
/// a busy disk). 25 ms keeps that under the 100 ms budget of issue 8 with margin when the
/// writer gets CPU (50 ms did not: one of 45 SIGKILLs on a loaded machine lost 100.4 ms).
pub const FLUSH_PERIOD: Duration = Duration::from_millis(25);

/// Metadata record name of the static run metadata.
pub const META_RUN: &str = "cdpr_guard.run";

/// Metadata record name of what the writer thread's set-up hook obtained.
pub const META_RECORDER_THREAD: &str = "cdpr_guard.recorder_thread";

/// Metadata key (in [`META_RUN`]) with the `CLOCK_MONOTONIC` time the recorder started, ns.
pub const META_START_NS: &str = "recorder_start_mono_ns";

/// Static metadata written into the file (`/meta` metadata record).
#[derive(Debug, Clone, Default)]
pub struct RunMeta {
    /// Key/value pairs (robot path, config hash, scenario, supervisor config, ...).
    pub entries: BTreeMap<String, String>,
}

/// The run metadata as a recorder writes it: `meta` plus [`META_START_NS`] (now) and
/// [`crate::log::META_LOG_FORMAT`] ([`crate::log::LOG_FORMAT`]), and the run
/// id of the segment records (`<pid>-<start_ns>`). The in-process recorder stamps at its
/// start; the daemon's record publisher stamps once and sends both to the recorder process.
pub(crate) fn stamp_run_meta(meta: &RunMeta) -> (RunMeta, String) {
    let mut meta = meta.clone();
    let start_ns = cdpr_wire::monotonic_ns();
    meta.entries
        .insert(META_START_NS.into(), start_ns.to_string());
    meta.entries.insert(
        crate::log::META_LOG_FORMAT.into(),
        crate::log::LOG_FORMAT.to_string(),
    );
    (meta, format!("{}-{start_ns}", std::process::id()))
}

/// A writer on the file `path` (segment 0; created, truncating), rotating per `opts`.
fn file_writer(
    path: &Path,
    meta: &RunMeta,
    run_id: String,
    opts: &RecorderOptions,
) -> Result<Writer<BufWriter<File>>, GuardError> {
    let open = |p: &Path| -> Result<(BufWriter<File>, String), GuardError> {
        let file = File::create(p).map_err(|source| GuardError::Io {
            action: "create",
            path: p.display().to_string(),
            source,
        })?;
        Ok((BufWriter::new(file), p.display().to_string()))
    };
    let (sink, label) = open(path)?;
    let rotation = opts.segment().map(|every| {
        let first: PathBuf = path.to_path_buf();
        Rotation {
            every,
            opened: Instant::now(),
            open: Box::new(move |k| open(&segment_path(&first, k))) as OpenSegment<_>,
        }
    });
    Writer::new(sink, meta, &label, run_id, rotation)
}

// Records travel by value so the real-time side never allocates (the channel slots are
// preallocated); the size difference is intended.
#[allow(clippy::large_enum_variant)]
enum Msg {
    Cycle {
        rec: CycleRecord,
        index: u64,
        drops_before: u64,
    },
    Meta(String, BTreeMap<String, String>),
    Finish,
}

/// Counters shared by the cycle side and the writer thread.
#[derive(Debug, Default)]
struct Shared {
    drops: AtomicU64,
    flushes: AtomicU64,
    written: AtomicU64,
    segments: AtomicU64,
    rotation_failures: AtomicU64,
}

/// Handle held by the real-time side.
pub struct RecorderHandle {
    tx: SyncSender<Msg>,
    shared: Arc<Shared>,
    pushed: u64,
    thread: Option<JoinHandle<Result<u64, GuardError>>>,
}

impl RecorderHandle {
    /// Opens `path` and starts the writer thread `cdpr-recorder` with a queue of `capacity` records.
    ///
    /// # Errors
    /// I/O or MCAP errors while creating the file.
    pub fn start(path: &Path, capacity: usize, meta: &RunMeta) -> Result<Self, GuardError> {
        Self::start_with_setup(path, capacity, meta, None)
    }

    /// Like [`Self::start`], running `thread_setup` first on the writer thread (e.g. a low
    /// SCHED_FIFO priority, below the cycle's, so ordinary processes cannot starve the flush);
    /// its report is written as the [`META_RECORDER_THREAD`] metadata record.
    ///
    /// # Errors
    /// As [`Self::start`].
    pub fn start_with_setup(
        path: &Path,
        capacity: usize,
        meta: &RunMeta,
        thread_setup: Option<fn() -> RunMeta>,
    ) -> Result<Self, GuardError> {
        let opts = RecorderOptions::new(capacity).with_thread_setup(thread_setup);
        Self::start_with_options(path, meta, &opts)
    }

    /// Opens `path` (segment 0) and starts the writer thread with `opts`; with a segment
    /// duration the writer rotates into `<stem>.0001.mcap`, `<stem>.0002.mcap`, ... beside it
    /// ([`segments`]).
    ///
    /// # Errors
    /// As [`Self::start`].
    pub fn start_with_options(
        path: &Path,
        meta: &RunMeta,
        opts: &RecorderOptions,
    ) -> Result<Self, GuardError> {
        let (meta, run_id) = stamp_run_meta(meta);
        let w = file_writer(path, &meta, run_id, opts)?;
        Self::spawn_writer(w, opts)
    }

    /// Like [`Self::start`] but writes into any seekable sink (`label` names it in errors).
    /// The metadata gets [`META_START_NS`] added. Tests use it with a sink that stalls.
    ///
    /// # Errors
    /// MCAP errors while writing the header, thread spawn errors.
    pub fn start_with_sink<W: Write + Seek + Send + 'static>(
        sink: W,
        capacity: usize,
        meta: &RunMeta,
        label: &str,
        thread_setup: Option<fn() -> RunMeta>,
    ) -> Result<Self, GuardError> {
        let opts = RecorderOptions::new(capacity).with_thread_setup(thread_setup);
        Self::spawn(sink, &opts, meta, label, None)
    }

    fn spawn<W: Write + Seek + Send + 'static>(
        sink: W,
        opts: &RecorderOptions,
        meta: &RunMeta,
        label: &str,
        rotation: Option<Rotation<W>>,
    ) -> Result<Self, GuardError> {
        let (meta, run_id) = stamp_run_meta(meta);
        let w = Writer::new(sink, &meta, label, run_id, rotation)?;
        Self::spawn_writer(w, opts)
    }

    fn spawn_writer<W: Write + Seek + Send + 'static>(
        mut w: Writer<W>,
        opts: &RecorderOptions,
    ) -> Result<Self, GuardError> {
        let label = w.label.clone();
        let (tx, rx) = sync_channel::<Msg>(opts.capacity.max(1));
        let shared = Arc::new(Shared {
            segments: AtomicU64::new(1),
            ..Shared::default()
        });
        let s2 = Arc::clone(&shared);
        let thread_setup = opts.thread_setup;
        let thread = std::thread::Builder::new()
            .name("cdpr-recorder".into())
            .spawn(move || {
                if let Some(setup) = thread_setup {
                    let got = setup();
                    w.metadata(META_RECORDER_THREAD.into(), got.entries)?;
                    w.w.flush().map_err(mcap_err("flush"))?;
                }
                let n = w.run(&rx, &s2)?;
                w.close(&s2)?;
                Ok(n)
            })
            .map_err(|source| GuardError::Io {
                action: "spawn recorder thread for",
                path: label,
                source,
            })?;
        Ok(Self {
            tx,
            shared,
            pushed: 0,
            thread: Some(thread),
        })
    }

    /// Copies `rec` into the queue without blocking. Returns `false` (and counts a drop) when
    /// the queue is full or the writer is gone. Each call consumes one record index, dropped
    /// or not.
    ///
    /// Allocation: none (the channel's slots are preallocated by `sync_channel` and the
    /// record is moved into one by value). Never blocks (`try_send`).
    pub fn push(&mut self, rec: &CycleRecord) -> bool {
        let index = self.pushed;
        self.pushed += 1;
        // single producer: the count read here is exactly the drops before this record
        let drops_before = self.shared.drops.load(Ordering::Relaxed);
        match self.tx.try_send(Msg::Cycle {
            rec: *rec,
            index,
            drops_before,
        }) {
            Ok(()) => true,
            Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) => {
                self.shared.drops.fetch_add(1, Ordering::Relaxed);
                false
            }
        }
    }

    /// Queues one more metadata record (e.g. what the real-time set-up obtained). Off the
    /// cycle: allocates and may block while the queue is full.
    ///
    /// # Errors
    /// The writer thread is gone.
    pub fn add_metadata(&mut self, name: &str, meta: &RunMeta) -> Result<(), GuardError> {
        self.tx
            .send(Msg::Meta(name.to_string(), meta.entries.clone()))
            .map_err(|_| GuardError::Runtime {
                context: "recorder",
                message: "writer thread gone".into(),
            })
    }

    /// Records dropped so far.
    pub fn drops(&self) -> u64 {
        self.shared.drops.load(Ordering::Relaxed)
    }

    /// Records pushed so far (accepted + dropped).
    pub fn pushed(&self) -> u64 {
        self.pushed
    }

    /// Flushes to the sink completed so far by the writer thread.
    pub fn flushes(&self) -> u64 {
        self.shared.flushes.load(Ordering::Relaxed)
    }

    /// Segment files opened so far by the writer thread (1 without rotation).
    pub fn segments(&self) -> u64 {
        self.shared.segments.load(Ordering::Relaxed)
    }

    /// Rotations that could not create the next segment file (the current one went on).
    pub fn rotation_failures(&self) -> u64 {
        self.shared.rotation_failures.load(Ordering::Relaxed)
    }

    /// Cycles encoded into the file so far by the writer thread.
    pub fn written(&self) -> u64 {
        self.shared.written.load(Ordering::Relaxed)
    }

    /// Flushes and finishes the file; returns the number of cycles written.
    ///
    /// # Errors
    /// The writer thread's I/O or MCAP error.
    pub fn finish(mut self) -> Result<u64, GuardError> {
        // blocking send is fine here: shutdown, off the cycle
        let _ = self.tx.send(Msg::Finish);
        match self.thread.take().map(JoinHandle::join) {
            Some(Ok(r)) => r,
            Some(Err(_)) => Err(GuardError::Runtime {
                context: "recorder thread",
                message: "panicked".into(),
            }),
            None => Ok(0),
        }
    }
}

struct Writer<W: Write + Seek> {
    w: mcap::Writer<W>,
    /// MCAP channel id per [`Channel`] (index order).
    channels: [u16; N_CHANNELS],
    /// Messages each event channel numbered so far.
    event_seq: [u32; N_CHANNELS],
    last_mode: Mode,
    written: u64,
    /// Metadata records written so far (repeated at the start of every segment).
    meta_log: Vec<(String, BTreeMap<String, String>)>,
    /// The current segment.
    seg: SegmentInfo,
    /// Cycles written into the current segment.
    seg_cycles: u64,
    /// Label (path) of the current segment.
    label: String,
    rotation: Option<Rotation<W>>,
}

fn mcap_err(action: &'static str) -> impl Fn(mcap::McapError) -> GuardError {
    move |source| GuardError::Mcap { action, source }
}

impl<W: Write + Seek> Writer<W> {
    fn new(
        out: W,
        meta: &RunMeta,
        label: &str,
        run_id: String,
        rotation: Option<Rotation<W>>,
    ) -> Result<Self, GuardError> {
        let (mut w, channels) = open_mcap(out)?;
        let meta_log = vec![(META_RUN.to_string(), meta.entries.clone())];
        let seg = SegmentInfo {
            run_id,
            ..SegmentInfo::default()
        };
        write_preamble(&mut w, &meta_log, &seg)?;
        Ok(Self {
            w,
            channels,
            event_seq: [0; N_CHANNELS],
            last_mode: Mode::Disarmed,
            written: 0,
            meta_log,
            seg,
            seg_cycles: 0,
            label: label.to_string(),
            rotation,
        })
    }

    /// Writes a metadata record and remembers it for the next segments.
    fn metadata(
        &mut self,
        name: String,
        metadata: BTreeMap<String, String>,
    ) -> Result<(), GuardError> {
        let rec = mcap::records::Metadata { name, metadata };
        self.w
            .write_metadata(&rec)
            .map_err(mcap_err("write_metadata"))?;
        self.meta_log.push((rec.name, rec.metadata));
        Ok(())
    }

    /// Writes one message on channel `ch`: per-cycle channels carry the record index (low 32
    /// bits), event channels their own 1-based count.
    fn put<T: Serialize>(
        &mut self,
        ch: Channel,
        index: u64,
        t_ns: u64,
        msg: &T,
    ) -> Result<(), GuardError> {
        let data = serde_json::to_vec(msg).map_err(|source| GuardError::Json {
            context: "encode record",
            source,
        })?;
        let k = ch.index();
        let sequence = if ch.per_cycle() {
            // MCAP sequences are u32: the index wraps, readers compare with wrapping arithmetic
            (index & u64::from(u32::MAX)) as u32
        } else {
            self.event_seq[k] = self.event_seq[k].wrapping_add(1);
            self.event_seq[k]
        };
        let header = mcap::records::MessageHeader {
            channel_id: self.channels[k],
            sequence,
            log_time: t_ns,
            publish_time: t_ns,
        };
        self.w
            .write_to_known_channel(&header, &data)
            .map_err(mcap_err("write"))
    }

    fn cycle(&mut self, r: &CycleRecord, ix: u64, drops: u64) -> Result<(), GuardError> {
        let t = r.now_ns;
        let o = &r.output;
        let sample_t = r.input.sample.map_or(0, |(s, _)| s.t_mono_ns);
        self.put(Channel::Input, ix, t, &InputMsg::from_input(t, &r.input))?;
        self.put(Channel::Command, ix, t, &CommandMsg::from_output(t, o))?;
        let est = EstimateMsg::from_output(t, sample_t, o);
        self.put(Channel::Estimate, ix, t, &est)?;
        self.put(Channel::Residuals, ix, t, &ResidualsMsg::from_output(t, o))?;
        if let Some(m) = ModeMsg::from_output(t, o, &mut self.last_mode) {
            self.put(Channel::Mode, ix, t, &m)?;
        }
        if let Some(p) = PlanMsg::from_output(t, o) {
            self.put(Channel::Plan, ix, t, &p)?;
        }
        self.put(Channel::Readiness, ix, t, &ReadinessMsg::from_output(t, o))?;
        let c = CountersMsg::from_output(t, o, drops, ix);
        self.put(Channel::Counters, ix, t, &c)?;
        self.written += 1;
        self.seg_cycles += 1;
        Ok(())
    }

    /// Writes one cycle (record `index`, `drops` counted before it), rotating first when the
    /// segment is due: what both the writer thread and the recorder process call per cycle.
    fn record(
        &mut self,
        rec: &CycleRecord,
        index: u64,
        drops: u64,
        shared: &Shared,
    ) -> Result<(), GuardError> {
        if self.rotation_due() {
            self.rotate(index, drops, shared)?;
        }
        self.cycle(rec, index, drops)?;
        shared.written.store(self.written, Ordering::Relaxed);
        Ok(())
    }

    /// Finishes the open chunk and hands every byte to `write(2)` (see [`FLUSH_PERIOD`]).
    fn flush(&mut self, shared: &Shared) -> Result<(), GuardError> {
        self.w.flush().map_err(mcap_err("flush"))?;
        shared.flushes.fetch_add(1, Ordering::Relaxed);
        Ok(())
    }

    /// Polls the queue (never blocks in `recv`, so the sender's `try_send` never has a
    /// registered waiter to wake: no lock on the real-time side), flushing every
    /// [`FLUSH_PERIOD`]: `mcap::Writer::flush` finishes the open chunk (rewriting its header)
    /// and flushes the sink, i.e. the `BufWriter` hands every byte to `write(2)`; the kernel
    /// keeps them when the process is killed.
    fn run(&mut self, rx: &Receiver<Msg>, shared: &Shared) -> Result<u64, GuardError> {
        let mut last_flush = Instant::now();
        'outer: loop {
            loop {
                match rx.try_recv() {
                    Ok(Msg::Cycle {
                        rec,
                        index,
                        drops_before,
                    }) => {
                        self.record(&rec, index, drops_before, shared)?;
                    }
                    Ok(Msg::Meta(name, metadata)) => self.metadata(name, metadata)?,
                    Ok(Msg::Finish) | Err(TryRecvError::Disconnected) => break 'outer,
                    Err(TryRecvError::Empty) => break,
                }
                if last_flush.elapsed() >= FLUSH_PERIOD {
                    break;
                }
            }
            if last_flush.elapsed() >= FLUSH_PERIOD {
                self.flush(shared)?;
                last_flush = Instant::now();
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        self.w.finish().map_err(mcap_err("finish"))?;
        Ok(self.written)
    }

    /// Hands the summary and footer (written by `finish` into the sink) to the file: the
    /// sink's drop would flush too but ignore errors.
    fn close(self, shared: &Shared) -> Result<(), GuardError> {
        let label = self.label;
        let mut inner = self.w.into_inner();
        inner.flush().map_err(|source| GuardError::Io {
            action: "flush",
            path: label,
            source,
        })?;
        shared.flushes.fetch_add(1, Ordering::Relaxed);
        Ok(())
    }
}

//! The flight recorder as a separate process (`cdpr-guard record`): subscribes to the daemon's
//! records service (`cdpr-guard/<instance>/records`, [`super::publish`]), decodes each frame and
//! writes the same MCAP as the in-process writer thread, through the same [`super::Writer`]
//! (channels, schemas, metadata, rotation, flush period). A SIGKILL of the daemon does not
//! touch this process: every frame already in its queue is still written, then the file is
//! finished (summary + footer).
//!
//! Loop: poll the queue every millisecond, validate each frame (CRC, kind, config hash), and
//! write it; flush every [`super::FLUSH_PERIOD`]; every 20 ms look at the nodes attached to the
//! service. The run ends on the daemon's `EndOfRun` frame, when the daemon's node is seen dead
//! (SIGKILL) or its publisher is gone, or on SIGINT / SIGTERM of the recorder; in every case
//! the queue is drained first and the file finished.
//!
//! Drops: the file's `/counters.recorder_drops` of a cycle is its record index minus the
//! cycles this recorder wrote before it, i.e. every index it never wrote (the daemon's failed
//! publishes, frames the full queue overwrote, frames that failed validation), so
//! [`super::verify::check_log`] proves the file a contiguous prefix with every gap counted.

use std::fs::File;
use std::io::BufWriter;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use cdpr_wire::{Frame, RecordContent, RecordFrame, RecordSubscriber, termination_requested};
use serde::Serialize;

use super::publish::MetaMsg;
use super::{
    FLUSH_PERIOD, META_RECORDER_THREAD, META_RUN, RecorderOptions, RunMeta, Shared, Writer, binary,
    file_writer, mcap_err,
};
use crate::error::GuardError;

/// Metadata key (in [`META_RUN`]) set when the recorder saw cycles before the run metadata
/// (it attached after the daemon started).
pub const META_MISSED_RUN: &str = "recorder_missed_run_meta";

/// Recorder-process settings.
#[derive(Debug, Clone)]
pub struct RemoteOptions {
    /// iceoryx2 instance of the daemon.
    pub instance: String,
    /// `config_hash` of the robot (service attribute and frame check).
    pub robot_hash: u64,
    /// First MCAP file (segment 0).
    pub path: PathBuf,
    /// Rotation and set-up hook (run on this thread before subscribing; logged as
    /// [`META_RECORDER_THREAD`]); the capacity is unused.
    pub recorder: RecorderOptions,
    /// Give up when no daemon published within this time (`None`: wait until a signal).
    pub wait_for_daemon: Option<Duration>,
}

/// Why the recording ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EndReason {
    /// The daemon stopped cleanly and said so.
    EndOfRun,
    /// The daemon's node died (killed).
    DaemonDead,
    /// The daemon's publisher went away without an end mark.
    PublisherGone,
    /// A frame of another daemon session arrived (a new daemon run on this instance).
    NewSession,
    /// SIGINT / SIGTERM of the recorder.
    Signal,
    /// No daemon published within [`RemoteOptions::wait_for_daemon`].
    NoDaemon,
}

/// What the recorder process did.
#[derive(Debug, Clone, Serialize)]
pub struct RemoteReport {
    /// Why it ended.
    pub ended: EndReason,
    /// Frames received (all contents, valid or not).
    pub frames: u64,
    /// Cycles written.
    pub cycles_written: u64,
    /// Record index of the last cycle written.
    pub last_record_index: Option<u64>,
    /// Frames lost between received ones (header `seq` gaps: the queue overflowed).
    pub lost_frames: u64,
    /// Frames that failed validation or decoding (not written).
    pub rejected_frames: u64,
    /// Cycles the daemon reported as not published (the last frame's `drops_before`).
    pub daemon_drops: u64,
    /// Segment files written.
    pub segments: u64,
    /// Flushes to the file.
    pub flushes: u64,
}

struct State {
    opts: RemoteOptions,
    setup: Option<RunMeta>,
    w: Option<Writer<BufWriter<File>>>,
    shared: Shared,
    /// Metadata parts being assembled and records waiting for the run metadata.
    parts: Vec<u8>,
    waiting_meta: Vec<MetaMsg>,
    session: Option<u64>,
    last_seq: u64,
    report: RemoteReport,
}

fn ipc(e: impl std::fmt::Display) -> GuardError {
    GuardError::Runtime {
        context: "recorder process",
        message: e.to_string(),
    }
}

impl State {
    fn open(&mut self, meta: &RunMeta, run_id: String) -> Result<(), GuardError> {
        let mut w = file_writer(&self.opts.path, meta, run_id, &self.opts.recorder)?;
        if let Some(got) = self.setup.take() {
            w.metadata(META_RECORDER_THREAD.into(), got.entries)?;
        }
        for m in std::mem::take(&mut self.waiting_meta) {
            w.metadata(m.name, m.entries)?;
        }
        w.flush(&self.shared)?;
        self.w = Some(w);
        Ok(())
    }

    fn meta(&mut self, msg: MetaMsg) -> Result<(), GuardError> {
        match (&mut self.w, msg.name == META_RUN) {
            (None, true) => {
                let run_id = msg.run_id.unwrap_or_else(|| "unknown".into());
                self.open(
                    &RunMeta {
                        entries: msg.entries,
                    },
                    run_id,
                )
            }
            (None, false) => {
                self.waiting_meta.push(msg);
                Ok(())
            }
            (Some(w), _) => w.metadata(msg.name, msg.entries),
        }
    }

    /// Handles one frame; returns the end reason when it ends the run.
    fn frame(&mut self, f: &RecordFrame) -> Result<Option<EndReason>, GuardError> {
        self.report.frames += 1;
        if f.validate().is_err() || f.check_robot(self.opts.robot_hash, 0).is_err() {
            self.report.rejected_frames += 1;
            return Ok(None);
        }
        let session = f.header.session_id;
        match self.session {
            None => self.session = Some(session),
            Some(s) if s != session => return Ok(Some(EndReason::NewSession)),
            Some(_) => {
                self.report.lost_frames += f.header.seq.saturating_sub(self.last_seq + 1);
            }
        }
        self.last_seq = f.header.seq;
        self.report.daemon_drops = f.drops_before;
        match f.content() {
            Ok(RecordContent::Cycle) => self.cycle(f)?,
            Ok(RecordContent::Metadata) => {
                if f.part == 0 {
                    self.parts.clear();
                }
                self.parts.extend_from_slice(f.used());
                if f.part + 1 == f.parts {
                    match serde_json::from_slice::<MetaMsg>(&self.parts) {
                        Ok(msg) => self.meta(msg)?,
                        Err(_) => self.report.rejected_frames += 1,
                    }
                    self.parts.clear();
                }
            }
            Ok(RecordContent::EndOfRun) => return Ok(Some(EndReason::EndOfRun)),
            Ok(_) | Err(_) => self.report.rejected_frames += 1,
        }
        Ok(None)
    }

    fn cycle(&mut self, f: &RecordFrame) -> Result<(), GuardError> {
        let Ok(rec) = binary::decode(f.used()) else {
            self.report.rejected_frames += 1;
            return Ok(());
        };
        let next = self.report.last_record_index.map_or(0, |i| i + 1);
        if f.record_index < next {
            self.report.rejected_frames += 1;
            return Ok(());
        }
        if self.w.is_none() {
            // attached after the daemon started: no run metadata will come
            let mut meta = RunMeta::default();
            meta.entries.insert(META_MISSED_RUN.into(), "true".into());
            self.open(&meta, format!("unknown-{:016x}", f.header.session_id))?;
        }
        if let Some(w) = self.w.as_mut() {
            // every index not written before this one is a drop (see the module doc)
            let drops = f.record_index - self.report.cycles_written;
            w.record(&rec, f.record_index, drops, &self.shared)?;
            self.report.cycles_written += 1;
            self.report.last_record_index = Some(f.record_index);
        }
        Ok(())
    }

    fn finish(mut self) -> Result<RemoteReport, GuardError> {
        if self.w.is_none() {
            // nothing came: still leave a valid (empty) log
            self.open(&RunMeta::default(), "none".into())?;
        }
        if let Some(mut w) = self.w.take() {
            w.w.finish().map_err(mcap_err("finish"))?;
            w.close(&self.shared)?;
        }
        self.report.segments = self
            .shared
            .segments
            .load(std::sync::atomic::Ordering::Relaxed);
        self.report.flushes = self
            .shared
            .flushes
            .load(std::sync::atomic::Ordering::Relaxed);
        Ok(self.report)
    }
}

/// Runs the recorder process's loop until the daemon's run ends (see the module doc).
///
/// # Errors
/// iceoryx2 set-up or receive failures, file and MCAP errors.
pub fn record(opts: RemoteOptions) -> Result<RemoteReport, GuardError> {
    cdpr_wire::quiet_iceoryx2_logs();
    let setup = opts.recorder.thread_setup.map(|f| f());
    let sub = RecordSubscriber::new(&opts.instance, "cdpr-guard-recorder", opts.robot_hash)
        .map_err(ipc)?;
    let mut st = State {
        setup,
        w: None,
        shared: Shared {
            segments: std::sync::atomic::AtomicU64::new(1),
            ..Shared::default()
        },
        parts: Vec::new(),
        waiting_meta: Vec::new(),
        session: None,
        last_seq: 0,
        report: RemoteReport {
            ended: EndReason::Signal,
            frames: 0,
            cycles_written: 0,
            last_record_index: None,
            lost_frames: 0,
            rejected_frames: 0,
            daemon_drops: 0,
            segments: 0,
            flushes: 0,
        },
        opts,
    };
    let mut frame = Box::new(RecordFrame::ZERO);
    let started = Instant::now();
    let mut last_flush = Instant::now();
    let mut last_poll = Instant::now();
    let mut dirty = false;
    // dead nodes already attached when the daemon's publisher was first seen
    let mut dead_baseline: Option<u32> = None;
    let ended = 'run: loop {
        if termination_requested(sub.node()) {
            break 'run EndReason::Signal;
        }
        while sub.receive(&mut frame).map_err(ipc)? {
            dirty = true;
            if let Some(end) = st.frame(&frame)? {
                break 'run end;
            }
            if last_flush.elapsed() >= FLUSH_PERIOD {
                break;
            }
        }
        if last_flush.elapsed() >= FLUSH_PERIOD {
            if dirty && let Some(w) = st.w.as_mut() {
                w.flush(&st.shared)?;
                dirty = false;
            }
            last_flush = Instant::now();
        }
        if last_poll.elapsed() >= Duration::from_millis(20) {
            last_poll = Instant::now();
            let peers = sub.poll_peers();
            let publishers = sub.publishers();
            match dead_baseline {
                None if publishers > 0 => dead_baseline = Some(peers.dead),
                None => {
                    if st
                        .opts
                        .wait_for_daemon
                        .is_some_and(|d| started.elapsed() >= d)
                    {
                        break 'run EndReason::NoDaemon;
                    }
                }
                Some(base) if peers.dead > base => break 'run EndReason::DaemonDead,
                Some(_) if publishers == 0 => break 'run EndReason::PublisherGone,
                Some(_) => {}
            }
        }
        std::thread::sleep(Duration::from_millis(1));
    };
    let mut ended = ended;
    if matches!(
        ended,
        EndReason::DaemonDead | EndReason::PublisherGone | EndReason::Signal
    ) {
        // what the daemon published before it went is still queued: write all of it
        while sub.receive(&mut frame).map_err(ipc)? {
            if let Some(end) = st.frame(&frame)? {
                if end == EndReason::EndOfRun {
                    ended = end;
                }
                break;
            }
        }
    }
    st.report.ended = ended;
    // detach first: a cleanly stopping daemon waits for it before dropping its publisher
    drop(sub);
    st.finish()
}

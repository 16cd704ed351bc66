//! MCAP flight recorder on its own named thread behind a bounded queue.
//!
//! The cycle calls [`RecorderHandle::push`] with a `Copy` [`CycleRecord`]: a `try_send` into a
//! preallocated `sync_channel`; when the queue is full the record is dropped and counted, the
//! cycle never blocks. The writer thread encodes JSON (schema encoding `jsonschema`, message
//! encoding `json`, so Foxglove and the Python `mcap` package read the file), finishes a chunk at
//! least every 100 ms (so a crash loses at most the last 100 ms) and finishes the file on
//! [`RecorderHandle::finish`].

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TryRecvError, TrySendError, sync_channel};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use serde::Serialize;

use crate::error::SupervisorError;
use crate::output::Mode;
use crate::params::MAX_CABLES;
use crate::record::{
    CommandMsg, CountersMsg, CycleRecord, EstimateMsg, InputMsg, ModeMsg, PlanMsg, ReadinessMsg,
    ResidualsMsg, mode_name, opt, plan_name,
};

/// Topics written by the recorder.
pub const TOPICS: [&str; 8] = [
    "/input",
    "/command",
    "/estimate",
    "/residuals",
    "/mode",
    "/plan",
    "/readiness",
    "/counters",
];

/// Static metadata written into the file (`/meta` metadata record).
#[derive(Debug, Clone, Default)]
pub struct RunMeta {
    /// Key/value pairs (robot path, config hash, scenario, supervisor config, ...).
    pub entries: BTreeMap<String, String>,
}

// Records travel by value so the real-time side never allocates (the channel slots are
// preallocated); the size difference is intended.
#[allow(clippy::large_enum_variant)]
enum Msg {
    Cycle(CycleRecord),
    Finish,
}

/// Handle held by the real-time side.
pub struct RecorderHandle {
    tx: SyncSender<Msg>,
    drops: Arc<AtomicU64>,
    thread: Option<JoinHandle<Result<u64, SupervisorError>>>,
}

impl RecorderHandle {
    /// Opens `path` and starts the writer thread `cdpr-recorder` with a queue of `capacity` records.
    ///
    /// # Errors
    /// I/O or MCAP errors while creating the file.
    pub fn start(path: &Path, capacity: usize, meta: &RunMeta) -> Result<Self, SupervisorError> {
        let file = File::create(path).map_err(|source| SupervisorError::Io {
            action: "create",
            path: path.display().to_string(),
            source,
        })?;
        let mut w = Writer::new(BufWriter::new(file), meta)?;
        let (tx, rx) = sync_channel::<Msg>(capacity.max(1));
        let drops = Arc::new(AtomicU64::new(0));
        let d2 = Arc::clone(&drops);
        let thread = std::thread::Builder::new()
            .name("cdpr-recorder".into())
            .spawn(move || w.run(&rx, &d2))
            .map_err(|source| SupervisorError::Io {
                action: "spawn recorder thread for",
                path: path.display().to_string(),
                source,
            })?;
        Ok(Self {
            tx,
            drops,
            thread: Some(thread),
        })
    }

    /// Copies `rec` into the queue without blocking. Returns `false` (and counts a drop) when
    /// the queue is full or the writer is gone.
    ///
    /// Allocation: none (the channel's slots are preallocated by `sync_channel` and the
    /// record is moved into one by value).
    pub fn push(&mut self, rec: &CycleRecord) -> bool {
        match self.tx.try_send(Msg::Cycle(*rec)) {
            Ok(()) => true,
            Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) => {
                self.drops.fetch_add(1, Ordering::Relaxed);
                false
            }
        }
    }

    /// Records dropped so far.
    pub fn drops(&self) -> u64 {
        self.drops.load(Ordering::Relaxed)
    }

    /// Flushes and finishes the file; returns the number of cycles written.
    ///
    /// # Errors
    /// The writer thread's I/O or MCAP error.
    pub fn finish(mut self) -> Result<u64, SupervisorError> {
        // blocking send is fine here: shutdown, off the cycle
        let _ = self.tx.send(Msg::Finish);
        match self.thread.take().map(JoinHandle::join) {
            Some(Ok(r)) => r,
            Some(Err(_)) => Err(SupervisorError::Runtime {
                context: "recorder thread",
                message: "panicked".into(),
            }),
            None => Ok(0),
        }
    }
}

struct Writer {
    w: mcap::Writer<BufWriter<File>>,
    channels: [u16; 8],
    seq: u32,
    last_mode: Mode,
    written: u64,
}

fn schema_for(topic: &str) -> String {
    let title = topic.trim_start_matches('/');
    format!(
        r#"{{"$schema":"https://json-schema.org/draft/2020-12/schema","title":"cdpr_guard.{title}","type":"object","additionalProperties":true}}"#
    )
}

fn mcap_err(action: &'static str) -> impl Fn(mcap::McapError) -> SupervisorError {
    move |source| SupervisorError::Mcap { action, source }
}

impl Writer {
    fn new(out: BufWriter<File>, meta: &RunMeta) -> Result<Self, SupervisorError> {
        let opts = mcap::WriteOptions::new()
            .profile("cdpr-guard")
            .chunk_size(Some(256 * 1024));
        let mut w = opts.create(out).map_err(mcap_err("create"))?;
        let mut channels = [0u16; 8];
        for (k, topic) in TOPICS.iter().enumerate() {
            let schema = schema_for(topic);
            let sid = w
                .add_schema(
                    &format!("cdpr_guard{}", topic.replace('/', ".")),
                    "jsonschema",
                    schema.as_bytes(),
                )
                .map_err(mcap_err("add_schema"))?;
            channels[k] = w
                .add_channel(sid, topic, "json", &BTreeMap::new())
                .map_err(mcap_err("add_channel"))?;
        }
        w.write_metadata(&mcap::records::Metadata {
            name: "cdpr_guard.run".into(),
            metadata: meta.entries.clone(),
        })
        .map_err(mcap_err("write_metadata"))?;
        w.flush().map_err(mcap_err("flush"))?;
        Ok(Self {
            w,
            channels,
            seq: 0,
            last_mode: Mode::Disarmed,
            written: 0,
        })
    }

    fn put<T: Serialize>(&mut self, k: usize, t_ns: u64, msg: &T) -> Result<(), SupervisorError> {
        let data = serde_json::to_vec(msg).map_err(|source| SupervisorError::Json {
            context: "encode record",
            source,
        })?;
        self.seq = self.seq.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id: self.channels[k],
            sequence: self.seq,
            log_time: t_ns,
            publish_time: t_ns,
        };
        self.w
            .write_to_known_channel(&header, &data)
            .map_err(mcap_err("write"))
    }

    fn cycle(&mut self, r: &CycleRecord, drops: u64) -> Result<(), SupervisorError> {
        let t = r.now_ns;
        let o = &r.output;
        let n = o.command.n_cables.min(MAX_CABLES);
        self.put(0, t, &InputMsg::from_input(t, &r.input))?;
        self.put(1, t, &CommandMsg::from_output(t, o))?;
        let sample_t = r.input.sample.map_or(0, |(s, _)| s.t_mono_ns);
        self.put(
            2,
            t,
            &EstimateMsg {
                now_ns: t,
                sample_t_ns: sample_t,
                fresh: o.estimate.fresh,
                position_m: o.estimate.position_m,
                velocity_m_s: o.estimate.velocity_m_s,
                reference_m: o.reference_m.map(opt),
                fk_residual_m: opt(o.estimate.fk_residual_m),
            },
        )?;
        let rn = o.residuals.n_cables.min(MAX_CABLES);
        self.put(
            3,
            t,
            &ResidualsMsg {
                now_ns: t,
                tension_est_n: o.residuals.tension_est_n[..rn]
                    .iter()
                    .map(|v| opt(*v))
                    .collect(),
                rate_residual_m_s: o.residuals.rate_residual_m_s[..rn]
                    .iter()
                    .map(|v| opt(*v))
                    .collect(),
                loo_residual_m: o.residuals.loo_residual_m[..rn]
                    .iter()
                    .map(|v| opt(*v))
                    .collect(),
                votes: o.residuals.votes[..rn].to_vec(),
            },
        )?;
        if o.events.mode_changed || o.status.mode != self.last_mode {
            self.put(
                4,
                t,
                &ModeMsg {
                    now_ns: t,
                    from: mode_name(self.last_mode),
                    to: mode_name(o.status.mode),
                    cable: o.status.mode.cable(),
                    break_detected: o.events.break_detected,
                },
            )?;
            self.last_mode = o.status.mode;
        }
        if o.events.plan_selected {
            self.put(
                5,
                t,
                &PlanMsg {
                    now_ns: t,
                    kind: plan_name(o.status.plan_kind),
                    cable: o.status.detected_cable,
                    failure_position_m: o.estimate.position_m,
                    failure_velocity_m_s: o.estimate.velocity_m_s,
                },
            )?;
        }
        let rd = &o.status.readiness;
        let m = rd.n_cables.min(n.max(rd.n_cables)).min(MAX_CABLES);
        self.put(
            6,
            t,
            &ReadinessMsg {
                now_ns: t,
                branch: rd.branch[..m].iter().map(|b| plan_name(*b)).collect(),
                hold_margin: rd.hold_margin[..m].iter().map(|v| opt(*v)).collect(),
                vf_max_m_s: rd.vf_max_m_s[..m].iter().map(|v| opt(*v)).collect(),
                warn_unrecoverable: rd.warn_unrecoverable,
            },
        )?;
        {
            let c = &o.counters;
            self.put(
                7,
                t,
                &CountersMsg {
                    now_ns: t,
                    cycles: c.cycles,
                    invalid_samples: c.invalid_samples,
                    gaps: c.gaps,
                    duplicates: c.duplicates,
                    deadline_misses: c.deadline_misses,
                    commands_sent: c.commands_sent,
                    session_changes: c.session_changes,
                    recorder_drops: drops,
                },
            )?;
        }
        self.written += 1;
        Ok(())
    }

    /// Polls the queue (never blocks in `recv`, so the sender's `try_send` never has a
    /// registered waiter to wake: no lock on the real-time side), flushing every 50 ms.
    fn run(&mut self, rx: &Receiver<Msg>, drops: &AtomicU64) -> Result<u64, SupervisorError> {
        let flush_every = Duration::from_millis(50);
        let mut last_flush = Instant::now();
        'outer: loop {
            loop {
                match rx.try_recv() {
                    Ok(Msg::Cycle(r)) => self.cycle(&r, drops.load(Ordering::Relaxed))?,
                    Ok(Msg::Finish) | Err(TryRecvError::Disconnected) => break 'outer,
                    Err(TryRecvError::Empty) => break,
                }
                if last_flush.elapsed() >= flush_every {
                    break;
                }
            }
            if last_flush.elapsed() >= flush_every {
                self.w.flush().map_err(mcap_err("flush"))?;
                last_flush = Instant::now();
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        self.w.finish().map_err(mcap_err("finish"))?;
        Ok(self.written)
    }
}

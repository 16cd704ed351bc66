//! Where the daemon's cycles go: the in-process writer thread ([`super::RecorderHandle`], the
//! default) or the recorder process over iceoryx2 ([`super::publish::RecordPublisher`],
//! [`RecorderMode::Process`]). Same calls either way, so the daemon loop does not care.

use std::time::Duration;

use super::publish::RecordPublisher;
use super::{RecorderHandle, RecorderOptions, RunMeta};
use crate::daemon::DaemonOptions;
use crate::error::GuardError;
use crate::record::CycleRecord;

/// Which flight recorder the daemon feeds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RecorderMode {
    /// The MCAP writer thread inside the daemon (`DaemonOptions::mcap` is its file).
    #[default]
    Thread,
    /// A separate `cdpr-guard record` process subscribed to the records service; the daemon
    /// waits up to `wait` at start-up for it to subscribe (`DaemonOptions::mcap` is unused:
    /// the recorder process names its file).
    Process {
        /// Longest wait for the recorder's subscription.
        wait: Duration,
    },
}

/// The daemon's recorder, either kind.
pub enum RecordSink {
    /// Writer thread behind a bounded queue.
    Thread(RecorderHandle),
    /// Records published to the recorder process.
    Process(RecordPublisher),
}

impl RecordSink {
    /// The recorder `opts` ask for (`None`: thread mode without a file).
    ///
    /// # Errors
    /// Recorder start-up failures (file, rotation setting, records service, no subscriber).
    pub fn open(opts: &DaemonOptions, robot_hash: u64) -> Result<Option<Self>, GuardError> {
        match (opts.recorder, &opts.mcap) {
            (RecorderMode::Process { wait }, _) => Ok(Some(Self::Process(RecordPublisher::start(
                &opts.instance,
                robot_hash,
                &opts.meta,
                wait,
            )?))),
            (RecorderMode::Thread, Some(p)) => {
                let mut ro = RecorderOptions::new(opts.queue_capacity)
                    .with_thread_setup(opts.recorder_realtime);
                if let Some(s) = opts.mcap_segment_s {
                    ro = ro.with_segment_s(s)?;
                }
                Ok(Some(Self::Thread(RecorderHandle::start_with_options(
                    p, &opts.meta, &ro,
                )?)))
            }
            (RecorderMode::Thread, None) => Ok(None),
        }
    }

    /// Hands one cycle over without blocking or allocating; `false` when it was dropped.
    pub fn push(&mut self, rec: &CycleRecord) -> bool {
        match self {
            Self::Thread(h) => h.push(rec),
            Self::Process(p) => p.push(rec),
        }
    }

    /// One more metadata record (off the cycle).
    ///
    /// # Errors
    /// The writer thread is gone / the frame could not be published.
    pub fn add_metadata(&mut self, name: &str, meta: &RunMeta) -> Result<(), GuardError> {
        match self {
            Self::Thread(h) => h.add_metadata(name, meta),
            Self::Process(p) => p.add_metadata(name, meta),
        }
    }

    /// Records dropped (queue full / publish failed) so far.
    pub fn drops(&self) -> u64 {
        match self {
            Self::Thread(h) => h.drops(),
            Self::Process(p) => p.drops(),
        }
    }

    /// Finishes: the thread's file, or the end-of-run mark to the recorder process.
    ///
    /// # Errors
    /// The writer thread's I/O error, or the end mark's publish failure.
    pub fn finish(self) -> Result<u64, GuardError> {
        match self {
            Self::Thread(h) => h.finish(),
            Self::Process(p) => p.finish(),
        }
    }
}

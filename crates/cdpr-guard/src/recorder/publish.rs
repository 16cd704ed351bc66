//! Daemon side of the flight recorder as a separate process: each cycle's record is published
//! on the iceoryx2 service `cdpr-guard/<instance>/records` ([`cdpr_wire::RecordFrame`], content
//! `Cycle`, payload [`super::binary`]) instead of being queued to a writer thread, so a SIGKILL
//! of the daemon loses nothing the recorder process already received.
//!
//! Order on the service: the run metadata ([`super::META_RUN`] with [`super::META_START_NS`]
//! and the run id) first, as `Metadata` frames, then cycles and any later metadata record in
//! the order the daemon produced them, then `EndOfRun` on a clean stop (the daemon then waits
//! for the recorder to detach before it drops its publisher). The daemon waits at
//! start-up until a subscriber (the recorder) is attached, because the service keeps no
//! history: a recorder that attaches later would miss the run metadata.

use std::collections::BTreeMap;
use std::time::Duration;

use cdpr_wire::{RECORD_PAYLOAD_BYTES, RecordContent, new_session_id, records_service_name};
use serde::{Deserialize, Serialize};

use super::{META_RUN, RunMeta, binary, stamp_run_meta};
use crate::error::GuardError;
use crate::record::CycleRecord;

/// How long [`RecordPublisher::start`] waits for the recorder to subscribe by default.
pub const DEFAULT_SUBSCRIBER_WAIT: Duration = Duration::from_secs(10);

/// How long [`RecordPublisher::finish`] waits for the recorder to detach after the end mark.
pub const DETACH_WAIT: Duration = Duration::from_secs(2);

/// One metadata record as sent in `Metadata` frames (JSON, split into parts).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub(crate) struct MetaMsg {
    /// Record name ([`META_RUN`], `cdpr_guard.realtime`, ...).
    pub(crate) name: String,
    /// Key/value pairs.
    pub(crate) entries: BTreeMap<String, String>,
    /// Run id of the segment records (only with [`META_RUN`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) run_id: Option<String>,
}

fn ipc(e: impl std::fmt::Display) -> GuardError {
    GuardError::Runtime {
        context: "recorder publisher",
        message: e.to_string(),
    }
}

/// The daemon's record publisher (the cycle side of the recorder-process mode).
pub struct RecordPublisher {
    inner: cdpr_wire::RecordPublisher,
    pushed: u64,
    failures: u64,
}

impl RecordPublisher {
    /// Opens the records service of `instance`, waits up to `wait` for a subscriber (the
    /// recorder process) and publishes the run metadata (`meta` stamped with the start time).
    /// Start-up only (allocates, sleeps).
    ///
    /// # Errors
    /// [`GuardError::Runtime`]: the service or publisher could not be created (e.g.
    /// another daemon publishes records of this instance), no recorder subscribed within
    /// `wait`, or the metadata could not be sent.
    pub fn start(
        instance: &str,
        robot_hash: u64,
        meta: &RunMeta,
        wait: Duration,
    ) -> Result<Self, GuardError> {
        let inner = cdpr_wire::RecordPublisher::new(
            instance,
            "cdpr-guard-records",
            robot_hash,
            new_session_id(),
        )
        .map_err(ipc)?;
        if !inner.wait_for_subscriber(wait) {
            return Err(GuardError::Runtime {
                context: "recorder publisher",
                message: format!(
                    "no flight recorder subscribed to {} within {:.1} s (start \
                     `cdpr-guard record` first)",
                    records_service_name(instance),
                    wait.as_secs_f64()
                ),
            });
        }
        let mut p = Self {
            inner,
            pushed: 0,
            failures: 0,
        };
        let (meta, run_id) = stamp_run_meta(meta);
        p.send_meta(&MetaMsg {
            name: META_RUN.into(),
            entries: meta.entries,
            run_id: Some(run_id),
        })?;
        Ok(p)
    }

    fn send_meta(&mut self, msg: &MetaMsg) -> Result<(), GuardError> {
        let text = serde_json::to_vec(&msg).map_err(|source| GuardError::Json {
            context: "encode metadata frame",
            source,
        })?;
        let chunks: Vec<&[u8]> = text.chunks(RECORD_PAYLOAD_BYTES).collect();
        let parts = u32::try_from(chunks.len()).map_err(|_| GuardError::Runtime {
            context: "recorder publisher",
            message: format!("metadata record {} too large", msg.name),
        })?;
        for (k, chunk) in (0u32..).zip(&chunks) {
            self.inner
                .publish_with(
                    RecordContent::Metadata,
                    self.pushed,
                    self.failures,
                    (k, parts),
                    |buf| {
                        buf[..chunk.len()].copy_from_slice(chunk);
                        chunk.len()
                    },
                )
                .map_err(ipc)?;
        }
        Ok(())
    }

    /// Publishes `rec` (encoded in place in the shared-memory slot). Returns `false` (and
    /// counts a drop) when the publish failed. Each call consumes one record index.
    ///
    /// Allocation: none. Never blocks (the service overflows safely).
    pub fn push(&mut self, rec: &CycleRecord) -> bool {
        let index = self.pushed;
        self.pushed += 1;
        let ok = self
            .inner
            .publish_with(RecordContent::Cycle, index, self.failures, (0, 0), |buf| {
                binary::encode(rec, buf)
            })
            .is_ok();
        if !ok {
            self.failures += 1;
        }
        ok
    }

    /// Publishes one more metadata record (e.g. the real-time report). Off the cycle
    /// (allocates).
    ///
    /// # Errors
    /// As [`Self::start`]'s metadata send.
    pub fn add_metadata(&mut self, name: &str, meta: &RunMeta) -> Result<(), GuardError> {
        self.send_meta(&MetaMsg {
            name: name.to_string(),
            entries: meta.entries.clone(),
            run_id: None,
        })
    }

    /// Records whose publish failed so far.
    pub fn drops(&self) -> u64 {
        self.failures
    }

    /// Records pushed so far (published + failed).
    pub fn pushed(&self) -> u64 {
        self.pushed
    }

    /// Publishes `EndOfRun` and waits up to [`DETACH_WAIT`] for the recorder to read every
    /// frame and detach (iceoryx2 drops the frames still queued when the publisher goes);
    /// returns the records published. Shutdown only.
    ///
    /// # Errors
    /// The end mark could not be published, or the recorder did not detach in time (its
    /// file may then miss the last frames; it finishes the file when it sees the daemon gone).
    pub fn finish(mut self) -> Result<u64, GuardError> {
        self.inner
            .publish_with(
                RecordContent::EndOfRun,
                self.pushed,
                self.failures,
                (0, 0),
                |_| 0,
            )
            .map_err(ipc)?;
        if !self.inner.wait_for_no_subscriber(DETACH_WAIT) {
            return Err(GuardError::Runtime {
                context: "recorder publisher",
                message: format!(
                    "the flight recorder did not detach within {:.1} s of the end mark: its \
                     last frames may be lost",
                    DETACH_WAIT.as_secs_f64()
                ),
            });
        }
        Ok(self.pushed - self.failures)
    }
}

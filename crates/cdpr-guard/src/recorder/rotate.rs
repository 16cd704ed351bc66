//! The writer thread's side of log rotation: opening a segment file (schemas, channels, the
//! run's metadata records and the segment record) and switching to the next one between two
//! cycles ([`super::segments`] describes the files). Never called on the real-time side.

use std::collections::BTreeMap;
use std::io::{Seek, Write};
use std::path::Path;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use super::segments::{META_SEGMENT, SegmentInfo, file_name};
use super::{Shared, Writer, mcap_err};
use crate::error::GuardError;
use crate::log::{Channel, N_CHANNELS};

/// Opens segment `k` (>= 1): the sink and its label (path) for errors.
pub(super) type OpenSegment<W> = Box<dyn FnMut(u32) -> Result<(W, String), GuardError> + Send>;

/// Rotation state of the writer thread.
pub(super) struct Rotation<W> {
    pub(super) every: Duration,
    pub(super) opened: Instant,
    pub(super) open: OpenSegment<W>,
}

/// A new MCAP on `out` with the schemas and channels of [`Channel::ALL`] (nothing flushed yet).
pub(super) fn open_mcap<W: Write + Seek>(
    out: W,
) -> Result<(mcap::Writer<W>, [u16; N_CHANNELS]), GuardError> {
    // single-threaded zstd: the recorder is one thread, not a pool competing with the cycle.
    // No seeking: each chunk is compressed into a preallocated buffer and reaches the file in
    // one piece at its flush, so a kill never leaves a chunk whose header is still the
    // placeholder (with seeking, the header is rewritten last and a kill mid-chunk loses the
    // whole chunk).
    let opts = mcap::WriteOptions::new()
        .profile("cdpr-guard")
        .compression_threads(0)
        .chunk_size(Some(256 * 1024))
        .disable_seeking(true);
    let mut w = opts.create(out).map_err(mcap_err("create"))?;
    let mut channels = [0u16; N_CHANNELS];
    for ch in Channel::ALL {
        let sid = w
            .add_schema(&ch.schema_name(), "jsonschema", ch.json_schema().as_bytes())
            .map_err(mcap_err("add_schema"))?;
        channels[ch.index()] = w
            .add_channel(sid, ch.topic(), "json", &BTreeMap::new())
            .map_err(mcap_err("add_channel"))?;
    }
    Ok((w, channels))
}

/// Writes the metadata records so far and the segment record, then flushes to the sink.
pub(super) fn write_preamble<W: Write + Seek>(
    w: &mut mcap::Writer<W>,
    meta_log: &[(String, BTreeMap<String, String>)],
    seg: &SegmentInfo,
) -> Result<(), GuardError> {
    for (name, metadata) in meta_log {
        w.write_metadata(&mcap::records::Metadata {
            name: name.clone(),
            metadata: metadata.clone(),
        })
        .map_err(mcap_err("write_metadata"))?;
    }
    w.write_metadata(&mcap::records::Metadata {
        name: META_SEGMENT.into(),
        metadata: seg.to_meta(),
    })
    .map_err(mcap_err("write_metadata"))?;
    w.flush().map_err(mcap_err("flush"))
}

impl<W: Write + Seek> Writer<W> {
    /// The current segment is due to end (rotation on, its time is up, it holds a cycle).
    pub(super) fn rotation_due(&self) -> bool {
        self.seg_cycles > 0
            && self
                .rotation
                .as_ref()
                .is_some_and(|r| r.opened.elapsed() >= r.every)
    }

    /// Finishes the current segment and continues in the next, whose first cycle will be
    /// record `index` (with `drops_before` drops counted before it). Order on disk: the next
    /// file is created (empty: its header stays in the buffer), the current one is finished
    /// and flushed, then the next one gets its metadata and is flushed; so a kill at any
    /// moment leaves every segment but the last finished, and the last readable or empty.
    ///
    /// When the next file cannot be created (a full or read-only folder, a directory in its
    /// place) nothing is lost: the current segment goes on, the failure is counted
    /// ([`super::RecorderHandle::rotation_failures`]) and the rotation is tried again one
    /// segment duration later.
    pub(super) fn rotate(
        &mut self,
        index: u64,
        drops_before: u64,
        shared: &Shared,
    ) -> Result<(), GuardError> {
        let Some(rot) = self.rotation.as_mut() else {
            return Ok(());
        };
        let k = self.seg.segment.saturating_add(1);
        let (sink, label) = match (rot.open)(k) {
            Ok(opened) => opened,
            Err(_) => {
                rot.opened = Instant::now();
                shared.rotation_failures.fetch_add(1, Ordering::Relaxed);
                return Ok(());
            }
        };
        let (next, channels) = open_mcap(sink)?;
        let mut done = std::mem::replace(&mut self.w, next);
        done.finish().map_err(mcap_err("finish"))?;
        let mut inner = done.into_inner();
        inner.flush().map_err(|source| GuardError::Io {
            action: "flush",
            path: self.label.clone(),
            source,
        })?;
        drop(inner);
        shared.flushes.fetch_add(1, Ordering::Relaxed);
        self.channels = channels;
        self.seg = SegmentInfo {
            segment: k,
            first_record_index: index,
            drops_before,
            previous: file_name(Path::new(&self.label)),
            run_id: std::mem::take(&mut self.seg.run_id),
            event_seq_before: self.event_seq,
        };
        write_preamble(&mut self.w, &self.meta_log, &self.seg)?;
        self.label = label;
        self.seg_cycles = 0;
        if let Some(rot) = self.rotation.as_mut() {
            rot.opened = Instant::now();
        }
        shared.segments.fetch_add(1, Ordering::Relaxed);
        Ok(())
    }
}

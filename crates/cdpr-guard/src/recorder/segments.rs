//! Log rotation: the segment files of one recorded run and their self-description.
//!
//! With a maximum segment duration ([`super::RecorderOptions::with_segment_s`]) the writer thread
//! finishes the current file (summary + footer, as a clean stop) and continues in the next one,
//! between two cycles, so no record is lost or written twice. Naming: segment 0 is the path
//! given to the recorder; segment `k >= 1` is `<stem>.<k:04>.mcap` in the same folder
//! ([`segment_path`]: `run.mcap`, `run.0001.mcap`, `run.0002.mcap`, ...). Every segment starts
//! with the same metadata records as the first (the run metadata, the writer thread's and the
//! real-time set-up's reports) followed by a [`META_SEGMENT`] record ([`SegmentInfo`]: segment
//! number, first record index, previous segment's file name, run id). Record indices (MCAP
//! `sequence` of the per-cycle channels, `/counters.record_index`) and the event channels'
//! counts continue across segments, so the concatenation of a run's segments is checked and
//! replayed exactly like one file.
//!
//! Readers start from segment 0 and follow the chain ([`for_each_segment`]): `k = 1, 2, ...`
//! while the file exists and its segment record names the same run and number `k`, so files
//! left by an older run under the same name are not mistaken for this run's. A file without a
//! segment record (written before rotation existed) is a run of one file. Off the real-time
//! path (allocates).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::error::GuardError;
use crate::log::N_CHANNELS;

/// Metadata record name of the segment description ([`SegmentInfo`]).
pub const META_SEGMENT: &str = "cdpr_guard.segment";

/// What a segment file says about itself (the [`META_SEGMENT`] metadata record).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct SegmentInfo {
    /// Segment number, 0 for the first file of the run.
    pub segment: u32,
    /// Record index of the first cycle this segment holds (0 for segment 0; records with
    /// lower indices are in earlier segments or were counted as dropped).
    pub first_record_index: u64,
    /// Recorder drops counted before that first cycle.
    pub drops_before: u64,
    /// File name (no folder) of the previous segment; empty for segment 0.
    pub previous: String,
    /// Identifies the run (process id and recorder start time): equal in all its segments.
    pub run_id: String,
    /// Messages each channel (in [`crate::log::Channel::ALL`] order) numbered before this segment: the
    /// event channels' next sequence is this plus one.
    pub event_seq_before: [u32; N_CHANNELS],
}

const K_SEGMENT: &str = "segment";
const K_FIRST: &str = "first_record_index";
const K_DROPS: &str = "drops_before";
const K_PREVIOUS: &str = "previous_segment";
const K_RUN: &str = "run_id";
const K_EVENTS: &str = "event_seq_before";

impl SegmentInfo {
    /// The metadata record's key/value pairs.
    pub fn to_meta(&self) -> BTreeMap<String, String> {
        let events: Vec<String> = self.event_seq_before.iter().map(u32::to_string).collect();
        BTreeMap::from([
            (K_SEGMENT.to_string(), self.segment.to_string()),
            (K_FIRST.to_string(), self.first_record_index.to_string()),
            (K_DROPS.to_string(), self.drops_before.to_string()),
            (K_PREVIOUS.to_string(), self.previous.clone()),
            (K_RUN.to_string(), self.run_id.clone()),
            (K_EVENTS.to_string(), events.join(",")),
        ])
    }

    /// Parses the metadata record; `None` when a key is missing or unparsable.
    pub fn from_meta(m: &BTreeMap<String, String>) -> Option<Self> {
        let mut event_seq_before = [0u32; N_CHANNELS];
        let events = m.get(K_EVENTS)?;
        let mut n = 0;
        for (dst, v) in event_seq_before.iter_mut().zip(events.split(',')) {
            *dst = v.parse().ok()?;
            n += 1;
        }
        if n != N_CHANNELS {
            return None;
        }
        Some(Self {
            segment: m.get(K_SEGMENT)?.parse().ok()?,
            first_record_index: m.get(K_FIRST)?.parse().ok()?,
            drops_before: m.get(K_DROPS)?.parse().ok()?,
            previous: m.get(K_PREVIOUS)?.clone(),
            run_id: m.get(K_RUN)?.clone(),
            event_seq_before,
        })
    }
}

/// Path of segment `k` of the run whose first segment is `first`: `first` itself for `k = 0`,
/// `<stem>.<k:04>.mcap` beside it otherwise (`logs/run.mcap` -> `logs/run.0003.mcap`).
pub fn segment_path(first: &Path, k: u32) -> PathBuf {
    if k == 0 {
        return first.to_path_buf();
    }
    let stem = first
        .file_stem()
        .map_or_else(|| "run".into(), |s| s.to_string_lossy().into_owned());
    first.with_file_name(format!("{stem}.{k:04}.mcap"))
}

/// The file name of `path` (no folder), for the `previous_segment` entry.
pub(crate) fn file_name(path: &Path) -> String {
    path.file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// The [`META_SEGMENT`] record of an MCAP in memory (finished or cut short), if it has one.
pub fn segment_info(bytes: &[u8]) -> Option<SegmentInfo> {
    let opts = mcap::read::Options::IgnoreEndMagic.into();
    let reader = mcap::read::LinearReader::new_with_options(bytes, opts).ok()?;
    let mut seen_run = false;
    for rec in reader {
        match rec {
            Ok(mcap::records::Record::Metadata(m)) if m.name == META_SEGMENT => {
                return SegmentInfo::from_meta(&m.metadata);
            }
            Ok(mcap::records::Record::Metadata(m)) => seen_run |= m.name == super::META_RUN,
            // the segment record directly follows the run metadata: a chunk after the run
            // metadata means there is none (a file written before rotation existed)
            Ok(mcap::records::Record::Chunk { .. }) if seen_run => return None,
            Err(_) => return None,
            Ok(_) => {}
        }
    }
    None
}

fn read(path: &Path) -> Result<Vec<u8>, GuardError> {
    std::fs::read(path).map_err(|source| GuardError::Io {
        action: "read",
        path: path.display().to_string(),
        source,
    })
}

/// Calls `f(path, bytes, info)` on every segment of the run whose first segment is `first`, in
/// order, one file in memory at a time; returns the number of segments visited. The chain
/// stops at the first `k` whose file is missing or whose segment record does not name this run
/// and number `k` (a stale file of an older run, or a file the writer was killed creating).
///
/// # Errors
/// The first segment cannot be read; any error `f` returns; a later segment that exists but
/// cannot be read.
pub fn for_each_segment(
    first: &Path,
    mut f: impl FnMut(&Path, &[u8], Option<&SegmentInfo>) -> Result<(), GuardError>,
) -> Result<u32, GuardError> {
    let bytes = read(first)?;
    let info0 = segment_info(&bytes);
    f(first, &bytes, info0.as_ref())?;
    drop(bytes);
    let Some(info0) = info0 else {
        return Ok(1);
    };
    let mut k = 1u32;
    loop {
        let path = segment_path(first, k);
        if !path.exists() {
            break;
        }
        let bytes = read(&path)?;
        let info = segment_info(&bytes);
        if !info
            .as_ref()
            .is_some_and(|i| i.run_id == info0.run_id && i.segment == k)
        {
            break;
        }
        f(&path, &bytes, info.as_ref())?;
        k += 1;
    }
    Ok(k)
}

/// The segment files of the run whose first segment is `first`, in order (see
/// [`for_each_segment`]; reads every file).
///
/// # Errors
/// As [`for_each_segment`].
pub fn run_segments(first: &Path) -> Result<Vec<PathBuf>, GuardError> {
    let mut out = Vec::new();
    for_each_segment(first, |p, _, _| {
        out.push(p.to_path_buf());
        Ok(())
    })?;
    Ok(out)
}

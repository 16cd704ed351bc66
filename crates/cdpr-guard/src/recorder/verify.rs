//! Integrity check of a flight-recorder file, finished or cut short by a crash (issue 8).
//!
//! A file whose writer was killed has no summary and no footer: [`check_log`] reads records
//! front to back with the mcap crate's streaming reader (end magic not required) until the
//! first truncated or unreadable record, then checks that what was recovered is a contiguous
//! prefix of the run: on every per-cycle channel the record index (MCAP `sequence`) advances by
//! exactly one plus the drops the recorder counted in between (from `/counters`), the event
//! channels count 1, 2, 3, ..., log times never go backwards, and every per-cycle channel holds
//! the same cycles (the last one may be cut mid-cycle). Off the real-time path (allocates).
//!
//! A rotated run ([`super::segments`]) is checked as one sequence: [`check_log`] on the first
//! segment reads the following ones in order and concatenates their records, so the indices
//! must run on across every rotation; every segment but the last must be finished and whole,
//! and each segment record must chain (number, previous file name, first record index and
//! drops equal to its first cycle's). [`check_bytes`] checks one file alone, from the start
//! its segment record names.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Serialize;

use crate::error::GuardError;
use crate::log::reader::{Message, Segment, SegmentEnd, Visitor, visit_bytes, visit_run};
use crate::log::{Channel, N_CHANNELS};
use crate::record::CountersMsg;
use crate::recorder::segments::{META_SEGMENT, SegmentInfo, file_name, segment_info, segment_path};
use crate::recorder::{META_RUN, META_START_NS};

/// Per-channel result.
#[derive(Debug, Clone, Default, Serialize, PartialEq, Eq)]
pub struct ChannelCheck {
    /// Topic.
    pub topic: String,
    /// Messages recovered.
    pub messages: u64,
    /// Sequence steps that skipped numbers.
    pub gaps: u64,
    /// Numbers skipped in total.
    pub missing: u64,
    /// Steps that went backwards or repeated.
    pub out_of_order: u64,
}

/// What [`check_log`] found.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Integrity {
    /// File size, bytes.
    pub bytes: u64,
    /// The file ends with a valid footer and a summary section (a clean stop).
    pub finished: bool,
    /// Messages in the summary statistics (finished files only).
    pub summary_messages: Option<u64>,
    /// Reading stopped at a truncated or unreadable record before the end of the file.
    pub torn_tail: bool,
    /// The error that ended reading, if any.
    pub stop_reason: Option<String>,
    /// Messages recovered.
    pub messages: u64,
    /// Cycles recovered (`/counters` messages).
    pub cycles: u64,
    /// Record indices missing between recovered cycles.
    pub missing_cycles: u64,
    /// Missing record indices not explained by the recorder's drop counter (must be 0).
    pub unexplained_missing: u64,
    /// Drops the recorder counted before the last recovered cycle.
    pub counted_drops: u64,
    /// Per-cycle channels whose recovered cycles differ from `/counters` (beyond a last
    /// cycle cut in the middle).
    pub mismatched_channels: u64,
    /// Log times that went backwards.
    pub time_reversals: u64,
    /// Longest log-time step between consecutive recovered cycles, ns (a stalled loop, not a
    /// lost record: every index is accounted for).
    pub max_cycle_step_ns: u64,
    /// Log time of the first recovered message, ns (`CLOCK_MONOTONIC`).
    pub first_log_time_ns: Option<u64>,
    /// Log time of the last recovered message, ns.
    pub last_log_time_ns: Option<u64>,
    /// `CLOCK_MONOTONIC` time the recorder started, ns (from the run metadata).
    pub recorder_start_ns: Option<u64>,
    /// Metadata records recovered, merged (later records override earlier keys).
    pub meta: BTreeMap<String, String>,
    /// Names of the metadata records recovered.
    pub meta_records: Vec<String>,
    /// Per-channel sequence checks, in [`Channel::ALL`] order.
    pub channels: Vec<ChannelCheck>,
    /// Segment files read (1 for a run without rotation).
    #[serde(default)]
    pub segments: u64,
    /// Broken links of the segment chain: a segment before the last that is unfinished or
    /// torn, or a segment record whose number, previous file or first record index and drops
    /// disagree with the files and records around it (must be 0).
    #[serde(default)]
    pub segment_errors: u64,
}

impl Integrity {
    /// The recovered data is a contiguous prefix: no sequence gap that the drop counter does
    /// not explain, nothing out of order, channels consistent, the run metadata present.
    pub fn is_contiguous_prefix(&self) -> bool {
        self.unexplained_missing == 0
            && self.segment_errors == 0
            && self.mismatched_channels == 0
            && self.time_reversals == 0
            && self.channels.iter().all(|c| c.out_of_order == 0)
            && self
                .channels
                .iter()
                .zip(Channel::ALL)
                .all(|(c, ch)| ch.per_cycle() || c.missing == 0)
            && self.meta_records.iter().any(|n| n == META_RUN)
    }

    /// Data lost before `kill_ns` (same clock): the time since the last recovered message, or
    /// since the recorder started when nothing was recovered, ns (0 if the kill came earlier).
    pub fn loss_before_ns(&self, kill_ns: u64) -> Option<u64> {
        let last = self.last_log_time_ns.or(self.recorder_start_ns)?;
        Some(kill_ns.saturating_sub(last))
    }
}

/// Reads the run whose first segment is `path` (every segment of a rotated run, in order)
/// and checks it (see the module docs).
///
/// # Errors
/// A file cannot be read, or the first does not even start with the MCAP magic and header.
pub fn check_log(path: &Path) -> Result<Integrity, GuardError> {
    let mut scan = Scan::default();
    let n = visit_run(path, &mut scan)?;
    let chained = scan.chained;
    let mut out = scan.finish();
    // the writer creates the next segment's file before it finishes the current one: a next
    // file without any segment record means it was stopped between the two, not a clean stop
    // (a file of another run has a segment record naming that run and is ignored)
    let next = segment_path(path, n);
    if chained && next.exists() && std::fs::read(&next).map_or(true, |b| segment_info(&b).is_none())
    {
        out.finished = false;
        out.torn_tail = true;
        out.stop_reason = Some(format!(
            "{} exists without a segment record (stopped while rotating)",
            file_name(&next)
        ));
    }
    Ok(out)
}

/// [`check_log`] on one file already in memory (e.g. a file truncated at an arbitrary
/// offset); a later segment of a rotated run is checked from the first record index and
/// event counts its segment record names.
///
/// # Errors
/// The bytes do not start with the MCAP magic.
pub fn check_bytes(bytes: &[u8]) -> Result<Integrity, GuardError> {
    let mut scan = Scan::default();
    visit_bytes(bytes, &mut scan)?;
    Ok(scan.finish())
}

/// Accumulated records of the segments read so far (a [`Visitor`] of the log reader).
#[derive(Default)]
struct Scan {
    out: Integrity,
    seqs: [Vec<u32>; N_CHANNELS],
    counters: Vec<CountersMsg>,
    last_t: Option<u64>,
    last_cycle_t: Option<u64>,
    /// Where the first segment read starts (zeros for segment 0).
    base: SegmentInfo,
    /// Previous segment: file name, finished and whole.
    previous: Option<(String, bool)>,
    summary_messages: Option<u64>,
    /// Some segment read had a segment record.
    chained: bool,
    /// The current segment: its record and file name, and the count of `/counters` before it.
    info: Option<SegmentInfo>,
    name: String,
    first_counter: usize,
}

impl Visitor for Scan {
    fn segment(&mut self, seg: &Segment<'_>) -> Result<(), GuardError> {
        let info = seg.info;
        self.chained |= info.is_some();
        if self.out.segments == 0 {
            self.base = info.cloned().unwrap_or_default();
        }
        let out = &mut self.out;
        out.segments += 1;
        out.bytes += seg.bytes;
        if let Some((prev, whole)) = &self.previous {
            let chained = info.is_some_and(|i| {
                u64::from(i.segment) + 1 == out.segments + u64::from(self.base.segment)
                    && i.previous == *prev
            });
            out.segment_errors += u64::from(!whole) + u64::from(!chained);
        }
        for m in seg.metadata {
            out.meta_records.push(m.name.clone());
            if m.name != META_SEGMENT {
                out.meta
                    .extend(m.metadata.iter().map(|(k, v)| (k.clone(), v.clone())));
            }
        }
        if out.recorder_start_ns.is_none() {
            out.recorder_start_ns = out.meta.get(META_START_NS).and_then(|v| v.parse().ok());
        }
        out.finished = seg.finished;
        self.summary_messages = match (self.previous.is_none(), self.summary_messages) {
            (true, _) => seg.summary_messages,
            (false, Some(a)) => seg.summary_messages.map(|b| a + b),
            (false, None) => None,
        };
        out.torn_tail = false;
        out.stop_reason = None;
        self.first_counter = self.counters.len();
        self.info = info.cloned();
        seg.name.clone_into(&mut self.name);
        Ok(())
    }

    fn message(&mut self, msg: &Message<'_>) -> Result<(), GuardError> {
        let out = &mut self.out;
        out.messages += 1;
        if self.last_t.is_some_and(|t| msg.log_time_ns < t) {
            out.time_reversals += 1;
        }
        self.last_t = Some(msg.log_time_ns);
        out.first_log_time_ns.get_or_insert(msg.log_time_ns);
        out.last_log_time_ns = Some(msg.log_time_ns);
        let Some(ch) = msg.channel else {
            return Ok(());
        };
        self.seqs[ch.index()].push(msg.sequence);
        if ch == Channel::Counters {
            if let Some(p) = self.last_cycle_t {
                out.max_cycle_step_ns =
                    out.max_cycle_step_ns.max(msg.log_time_ns.saturating_sub(p));
            }
            self.last_cycle_t = Some(msg.log_time_ns);
            match serde_json::from_slice::<CountersMsg>(msg.data) {
                Ok(c) => self.counters.push(c),
                Err(e) => {
                    out.stop_reason = Some(format!("undecodable /counters: {e}"));
                    out.mismatched_channels += 1;
                }
            }
        }
        Ok(())
    }

    fn segment_end(&mut self, end: &SegmentEnd) -> Result<(), GuardError> {
        let out = &mut self.out;
        if end.torn_tail {
            out.torn_tail = true;
            out.stop_reason.clone_from(&end.stop_reason);
        }
        // the segment record names its first cycle exactly
        if let (Some(i), Some(c)) = (&self.info, self.counters.get(self.first_counter))
            && i.segment > 0
            && (c.record_index != i.first_record_index || c.recorder_drops != i.drops_before)
        {
            out.segment_errors += 1;
        }
        self.previous = Some((
            std::mem::take(&mut self.name),
            out.finished && !out.torn_tail,
        ));
        Ok(())
    }
}

impl Scan {
    fn finish(mut self) -> Integrity {
        self.out.summary_messages = if self.out.finished {
            self.summary_messages
        } else {
            None
        };
        check_sequences(&mut self.out, &self.seqs, &self.counters, &self.base);
        self.out
    }
}

fn check_sequences(
    out: &mut Integrity,
    seqs: &[Vec<u32>],
    counters: &[CountersMsg],
    base: &SegmentInfo,
) {
    for (ch, s) in Channel::ALL.iter().zip(seqs) {
        let mut c = ChannelCheck {
            topic: ch.topic().to_string(),
            messages: s.len() as u64,
            ..ChannelCheck::default()
        };
        let first_event = base.event_seq_before[ch.index()].wrapping_add(1);
        if !ch.per_cycle() && s.first().is_some_and(|f| *f != first_event) {
            c.gaps += 1;
            c.missing += u64::from(s[0].wrapping_sub(first_event));
        }
        for w in s.windows(2) {
            let d = w[1].wrapping_sub(w[0]);
            if d == 0 || d > u32::MAX / 2 {
                c.out_of_order += 1;
            } else if d > 1 {
                c.gaps += 1;
                c.missing += u64::from(d - 1);
            }
        }
        out.channels.push(c);
    }
    // cycles: record index steps explained by the drop counter
    out.cycles = counters.len() as u64;
    if let Some(first) = counters.first() {
        // drops before the first recovered cycle explain the indices before it
        let missing = first.record_index.wrapping_sub(base.first_record_index);
        let drops = first.recorder_drops.wrapping_sub(base.drops_before);
        if missing > u64::MAX / 2 {
            out.unexplained_missing += 1;
        } else {
            out.missing_cycles += missing;
            out.unexplained_missing += missing.abs_diff(drops);
        }
    }
    for w in counters.windows(2) {
        let step = w[1].record_index.wrapping_sub(w[0].record_index);
        let drops = w[1].recorder_drops.wrapping_sub(w[0].recorder_drops);
        if step == 0 || step > u64::MAX / 2 {
            out.unexplained_missing += 1;
            continue;
        }
        out.missing_cycles += step - 1;
        out.unexplained_missing += (step - 1).abs_diff(drops);
    }
    out.counted_drops = counters.last().map_or(0, |c| c.recorder_drops);
    // every per-cycle channel holds the cycles of /counters (its sequence = index low bits);
    // the last cycle may be cut after some of its channels
    let reference: Vec<u32> = counters
        .iter()
        .map(|c| (c.record_index & u64::from(u32::MAX)) as u32)
        .collect();
    for (ch, s) in Channel::ALL.iter().zip(seqs) {
        if !ch.per_cycle() || *ch == Channel::Counters {
            continue;
        }
        let same = s.as_slice() == reference.as_slice()
            || (s.len() == reference.len() + 1 && s[..reference.len()] == reference[..]);
        if !same {
            out.mismatched_channels += 1;
        }
    }
}

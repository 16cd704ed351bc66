//! The one reader of a flight log: a run of one file or of rotated segments (followed from the
//! first segment, [`crate::recorder::segments`]), finished or cut short by a crash, read front
//! to back with the mcap crate's streaming reader (end magic not required) up to the first
//! truncated or unreadable record.
//!
//! Two levels: [`visit_run`] / [`visit_bytes`] call a [`Visitor`] per segment (its metadata
//! records, whether it is finished), per message in log order, and at each segment's end
//! (whether it was torn and why), for the integrity check that needs every sequence number;
//! [`read_run`] groups the messages into cycles (an `/input` starts one, the messages up to
//! the next `/input` belong to it, a cycle never spans two files) with the run metadata
//! merged, for the summary and replay. Off the real-time path (allocates).

use std::collections::BTreeMap;
use std::path::Path;

use serde::Deserialize;

use super::{Channel, N_CHANNELS};
use crate::error::GuardError;
use crate::recorder::segments::{
    META_SEGMENT, SegmentInfo, file_name, for_each_segment, segment_info,
};

/// One segment file as the reader opened it (before its messages).
#[derive(Debug)]
pub struct Segment<'a> {
    /// File name (no folder); empty for bytes read from memory.
    pub name: &'a str,
    /// File size, bytes.
    pub bytes: u64,
    /// Its segment record, if it has one (files of a rotated run).
    pub info: Option<&'a SegmentInfo>,
    /// Its metadata records in file order, the segment record included (up to the first
    /// unreadable record).
    pub metadata: &'a [mcap::records::Metadata],
    /// The file ends with a valid summary section and footer (a clean stop).
    pub finished: bool,
    /// Messages in the summary statistics (finished files only).
    pub summary_messages: Option<u64>,
}

/// One message, in log order.
#[derive(Debug, Clone, Copy)]
pub struct Message<'a> {
    /// The log's channel, `None` for a topic the schema does not know.
    pub channel: Option<Channel>,
    /// MCAP topic.
    pub topic: &'a str,
    /// MCAP sequence (record index low 32 bits on per-cycle channels, 1-based count on
    /// event channels).
    pub sequence: u32,
    /// Log time, ns (`CLOCK_MONOTONIC` of the recording daemon).
    pub log_time_ns: u64,
    /// The JSON message.
    pub data: &'a [u8],
}

/// How a segment's messages ended.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SegmentEnd {
    /// Reading stopped at a truncated or unreadable record before the end of the file.
    pub torn_tail: bool,
    /// The error that ended reading, if any.
    pub stop_reason: Option<String>,
}

/// What a reader of the log does with what [`visit_run`] finds.
pub trait Visitor {
    /// A segment was opened (called before its messages).
    ///
    /// # Errors
    /// Whatever the visitor rejects; reading stops.
    fn segment(&mut self, seg: &Segment<'_>) -> Result<(), GuardError> {
        let _ = seg;
        Ok(())
    }

    /// The next message.
    ///
    /// # Errors
    /// Whatever the visitor rejects (e.g. undecodable JSON); reading stops.
    fn message(&mut self, msg: &Message<'_>) -> Result<(), GuardError>;

    /// The segment's messages ended.
    ///
    /// # Errors
    /// Whatever the visitor rejects; reading stops.
    fn segment_end(&mut self, end: &SegmentEnd) -> Result<(), GuardError> {
        let _ = end;
        Ok(())
    }
}

fn mcap_err(source: mcap::McapError) -> GuardError {
    GuardError::Mcap {
        action: "open",
        source,
    }
}

/// Reads one segment in memory: metadata, finish state, messages.
fn visit_segment(
    bytes: &[u8],
    info: Option<&SegmentInfo>,
    name: &str,
    v: &mut impl Visitor,
) -> Result<(), GuardError> {
    let opts = mcap::read::Options::IgnoreEndMagic.into();
    let mut metadata = Vec::new();
    for rec in mcap::read::LinearReader::new_with_options(bytes, opts).map_err(mcap_err)? {
        match rec {
            Ok(mcap::records::Record::Metadata(m)) => metadata.push(m),
            Ok(_) => {}
            Err(_) => break, // truncated tail of a crashed recording
        }
    }
    let (finished, summary_messages) = match mcap::read::Summary::read(bytes) {
        Ok(Some(s)) => (
            mcap::read::footer(bytes).is_ok(),
            s.stats.map(|st| st.message_count),
        ),
        _ => (false, None),
    };
    v.segment(&Segment {
        name,
        bytes: bytes.len() as u64,
        info,
        metadata: &metadata,
        finished,
        summary_messages,
    })?;
    let mut end = SegmentEnd::default();
    for msg in mcap::MessageStream::new_with_options(bytes, opts).map_err(mcap_err)? {
        let msg = match msg {
            Ok(m) => m,
            Err(e) => {
                end.torn_tail = true;
                end.stop_reason = Some(e.to_string());
                break;
            }
        };
        v.message(&Message {
            channel: Channel::from_topic(&msg.channel.topic),
            topic: &msg.channel.topic,
            sequence: msg.sequence,
            log_time_ns: msg.log_time,
            data: &msg.data,
        })?;
    }
    v.segment_end(&end)
}

/// Reads the run whose first segment is `first` (every segment of a rotated run, in order,
/// one file in memory at a time); returns the number of segments read.
///
/// # Errors
/// A file cannot be read; a file does not start with the MCAP magic and header; whatever
/// the visitor returns.
pub fn visit_run(first: &Path, v: &mut impl Visitor) -> Result<u32, GuardError> {
    for_each_segment(first, |p, bytes, info| {
        visit_segment(bytes, info, &file_name(p), v)
    })
}

/// Reads one file already in memory (e.g. cut at an arbitrary offset) as one segment.
///
/// # Errors
/// As [`visit_run`].
pub fn visit_bytes(bytes: &[u8], v: &mut impl Visitor) -> Result<(), GuardError> {
    visit_segment(bytes, segment_info(bytes).as_ref(), "", v)
}

/// One logged cycle: the JSON message of each channel written in it (events only when they
/// happened; the last cycle of a crashed run may miss its later channels).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Cycle {
    msgs: [Option<Vec<u8>>; N_CHANNELS],
}

impl Cycle {
    /// The raw JSON of channel `c` in this cycle.
    pub fn raw(&self, c: Channel) -> Option<&[u8]> {
        self.msgs[c.index()].as_deref()
    }

    /// The message of channel `c` decoded as `T`.
    ///
    /// # Errors
    /// [`GuardError::Json`] when the message is not a `T`.
    pub fn decode<T: for<'de> Deserialize<'de>>(
        &self,
        c: Channel,
    ) -> Result<Option<T>, GuardError> {
        self.raw(c).map(decode).transpose()
    }

    /// Every channel of the cycle was written (`/counters` comes last).
    pub fn is_complete(&self) -> bool {
        self.msgs[Channel::Counters.index()].is_some()
    }
}

/// Decodes one logged JSON message.
///
/// # Errors
/// [`GuardError::Json`].
pub fn decode<T: for<'de> Deserialize<'de>>(data: &[u8]) -> Result<T, GuardError> {
    serde_json::from_slice(data).map_err(|source| GuardError::Json {
        context: "decode log message",
        source,
    })
}

/// A run read back by [`read_run`].
#[derive(Debug, Clone, Default)]
pub struct Run {
    /// The run metadata records merged in file order (later keys override; segment records
    /// excluded: they describe a file, not the run).
    pub meta: BTreeMap<String, String>,
    /// The cycles in log order (every `/input` starts one).
    pub cycles: Vec<Cycle>,
    /// Segment files read.
    pub segments: u32,
    /// The last segment's reading stopped at a truncated or unreadable record.
    pub torn_tail: bool,
    /// The error that ended reading, if any.
    pub stop_reason: Option<String>,
}

impl Run {
    /// The run was cut short: a torn last segment or a last cycle without `/counters`.
    pub fn truncated(&self) -> bool {
        self.torn_tail || self.cycles.last().is_some_and(|c| !c.is_complete())
    }
}

#[derive(Default)]
struct Grouper {
    run: Run,
    cur: Option<Cycle>,
}

impl Visitor for Grouper {
    fn segment(&mut self, seg: &Segment<'_>) -> Result<(), GuardError> {
        self.run.segments += 1;
        for m in seg.metadata.iter().filter(|m| m.name != META_SEGMENT) {
            self.run
                .meta
                .extend(m.metadata.iter().map(|(k, v)| (k.clone(), v.clone())));
        }
        Ok(())
    }

    fn message(&mut self, msg: &Message<'_>) -> Result<(), GuardError> {
        let Some(ch) = msg.channel else {
            return Ok(());
        };
        if ch == Channel::Input {
            self.run.cycles.extend(self.cur.take());
            self.cur = Some(Cycle::default());
        }
        if let Some(c) = self.cur.as_mut() {
            c.msgs[ch.index()] = Some(msg.data.to_vec());
        }
        Ok(())
    }

    fn segment_end(&mut self, end: &SegmentEnd) -> Result<(), GuardError> {
        self.run.cycles.extend(self.cur.take());
        self.run.torn_tail = end.torn_tail;
        self.run.stop_reason.clone_from(&end.stop_reason);
        Ok(())
    }
}

/// Reads the run whose first segment is `first` into metadata and cycles.
///
/// # Errors
/// As [`visit_run`].
pub fn read_run(first: &Path) -> Result<Run, GuardError> {
    let mut g = Grouper::default();
    visit_run(first, &mut g)?;
    Ok(g.run)
}

//! [`RecordFrame`]: guard -> flight-recorder process, one per guard cycle (plus the run's
//! metadata and an end-of-run mark), on the service `cdpr-guard/<instance>/records`.
//!
//! The frame carries an opaque payload of at most [`RECORD_PAYLOAD_BYTES`] bytes whose
//! meaning is given by [`RecordContent`]: for a cycle, the guard's fixed little-endian
//! encoding of its cycle record (defined by the cdpr-guard crate, which owns the record);
//! for metadata, one part of a UTF-8 text. The header's `seq` counts the frames of this
//! session from 1, so a subscriber sees any frame it lost (a full queue overwrote it) as a
//! sequence gap; `record_index` and `drops_before` say which cycle the frame is and how many
//! cycles the guard could not publish before it.
//!
//! Service settings ([`Qos::RECORDS`]): one publisher (the guard), up to two subscribers (the
//! recorder and one observer), a subscriber queue of 2048 frames (about 2 s at 1 kHz) with
//! safe overflow (a recorder that falls behind loses its oldest frames, never blocks the
//! guard), no history (the recorder must be subscribed before the guard starts its loop: the
//! guard waits for it, [`RecordPublisher::wait_for_subscriber`]), the `robot_config_hash`
//! attribute of the other services.

use std::time::{Duration, Instant};

use iceoryx2::node::NodeView;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe as ps_factory;

use crate::codec::{Frame, Reader, Writer};
use crate::endpoint::PeerState;
use crate::error::WireError;
use crate::header::{CRC_OFFSET, FrameHeader, FrameKind};
use crate::service::{IpcError, Qos, Role, create_node, service_name, verifier};

/// Capacity of [`RecordFrame::payload`], bytes.
pub const RECORD_PAYLOAD_BYTES: usize = 1968;

/// Offset of [`RecordFrame::payload`] in the frame, bytes.
pub const RECORD_PAYLOAD_OFFSET: usize = 80;

/// What a [`RecordFrame`]'s payload holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
#[non_exhaustive]
pub enum RecordContent {
    /// One cycle record (the guard's fixed binary encoding).
    Cycle = 1,
    /// Part `part` of `parts` of one metadata record (UTF-8 text; the parts concatenated in
    /// order are the whole record).
    Metadata = 2,
    /// The guard stopped cleanly: no frame follows (empty payload).
    EndOfRun = 3,
}

impl RecordContent {
    /// Checked decode of the raw code.
    pub const fn from_code(code: u32) -> Result<Self, WireError> {
        match code {
            1 => Ok(Self::Cycle),
            2 => Ok(Self::Metadata),
            3 => Ok(Self::EndOfRun),
            _ => Err(WireError::BadRecordContent { code }),
        }
    }
}

/// One record frame (2048 bytes, `#[repr(C)]`, no padding).
///
/// | offset | size | field |
/// |---|---|---|
/// | 0 | 48 | `header` (kind 4; `seq` +1 per frame from 1; `t_mono_ns` publish time) |
/// | 48 | 4 | `content` ([`RecordContent`] code) |
/// | 52 | 4 | `len` (payload bytes used, <= 1968) |
/// | 56 | 8 | `record_index` (cycle: its index among all cycles; else the next cycle's) |
/// | 64 | 8 | `drops_before` (cycles the guard could not publish before this frame) |
/// | 72 | 4 | `part` (metadata: 0-based part number; else 0) |
/// | 76 | 4 | `parts` (metadata: number of parts; else 0) |
/// | 80 | 1968 | `payload` |
#[allow(unsafe_code)] // the derive emits `unsafe impl ZeroCopySend`: sound, all fields are plain numbers
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("cdpr_wire::RecordFrame.v1")]
pub struct RecordFrame {
    /// Common header.
    pub header: FrameHeader,
    /// [`RecordContent`] code.
    pub content: u32,
    /// Payload bytes used.
    pub len: u32,
    /// Cycle record index (the number of cycles before it, unpublished ones included).
    pub record_index: u64,
    /// Cycles the guard failed to publish before this frame.
    pub drops_before: u64,
    /// Metadata part number (0-based).
    pub part: u32,
    /// Metadata part count.
    pub parts: u32,
    /// Payload (`len` bytes used, the rest zero).
    pub payload: [u8; RECORD_PAYLOAD_BYTES],
}

impl RecordFrame {
    /// All-zero frame (invalid until filled and sealed).
    pub const ZERO: Self = Self {
        header: FrameHeader::ZERO,
        content: 0,
        len: 0,
        record_index: 0,
        drops_before: 0,
        part: 0,
        parts: 0,
        payload: [0; RECORD_PAYLOAD_BYTES],
    };

    /// The used payload bytes (clamped to the capacity, so safe before validation).
    pub fn used(&self) -> &[u8] {
        let n = (self.len as usize).min(RECORD_PAYLOAD_BYTES);
        &self.payload[..n]
    }

    /// Decoded [`RecordContent`].
    pub const fn content(&self) -> Result<RecordContent, WireError> {
        RecordContent::from_code(self.content)
    }

    fn write_fixed(&self, w: &mut Writer<'_>) {
        self.header.write(w);
        w.u32(self.content);
        w.u32(self.len);
        w.u64(self.record_index);
        w.u64(self.drops_before);
        w.u32(self.part);
        w.u32(self.parts);
    }
}

impl Frame for RecordFrame {
    const KIND: FrameKind = FrameKind::RecordFrame;
    const WIRE_SIZE: usize = 2048;

    fn header(&self) -> &FrameHeader {
        &self.header
    }
    fn header_mut(&mut self) -> &mut FrameHeader {
        &mut self.header
    }
    fn write_fields(&self, out: &mut [u8]) {
        let mut w = Writer::new(out);
        self.write_fixed(&mut w);
        if let Some(dst) = out.get_mut(RECORD_PAYLOAD_OFFSET..Self::WIRE_SIZE) {
            dst.copy_from_slice(&self.payload);
        }
    }
    fn read_fields(bytes: &[u8]) -> Self {
        let mut r = Reader::new(bytes);
        let mut f = Self {
            header: FrameHeader::read(&mut r),
            content: r.u32(),
            len: r.u32(),
            record_index: r.u64(),
            drops_before: r.u64(),
            part: r.u32(),
            parts: r.u32(),
            payload: [0; RECORD_PAYLOAD_BYTES],
        };
        if let Some(src) = bytes.get(RECORD_PAYLOAD_OFFSET..Self::WIRE_SIZE) {
            f.payload.copy_from_slice(src);
        }
        f
    }
    /// Over the fixed fields' image and the payload, without a 2 KB scratch image.
    fn compute_crc(&self) -> u32 {
        let mut fixed = [0u8; RECORD_PAYLOAD_OFFSET];
        self.write_fixed(&mut Writer::new(&mut fixed));
        // the same bytes as CRC32 over the whole image without the CRC field
        let mut h = crc32fast::Hasher::new();
        h.update(&fixed[..CRC_OFFSET]);
        h.update(&fixed[CRC_OFFSET + 4..]);
        h.update(&self.payload);
        h.finalize()
    }
    /// Content code, payload length, part numbering (metadata parts `part < parts`; other
    /// contents carry `0 / 0`).
    fn validate_body(&self) -> Result<(), WireError> {
        let content = self.content()?;
        if self.len as usize > RECORD_PAYLOAD_BYTES {
            return Err(WireError::RecordPayload {
                len: self.len,
                max: RECORD_PAYLOAD_BYTES,
            });
        }
        let parts_ok = match content {
            RecordContent::Metadata => self.part < self.parts,
            RecordContent::Cycle | RecordContent::EndOfRun => self.part == 0 && self.parts == 0,
        };
        if !parts_ok {
            return Err(WireError::RecordPart {
                part: self.part,
                parts: self.parts,
            });
        }
        Ok(())
    }
    /// Config hash only (a record frame names no cable count; `n_cables` is not checked).
    fn check_robot(&self, config_hash: u64, _n_cables: usize) -> Result<(), WireError> {
        if self.header.config_hash != config_hash {
            return Err(WireError::ConfigHash {
                expected: config_hash,
                got: self.header.config_hash,
            });
        }
        Ok(())
    }
}

impl Qos {
    /// Records: the guard publishes one frame per cycle; the recorder process (and at most
    /// one observer) subscribes with a deep queue; safe overflow, never blocking the guard.
    pub const RECORDS: Self = Self {
        max_publishers: 1,
        max_subscribers: 2,
        subscriber_max_buffer_size: 2048,
        history_size: 0,
        subscriber_max_borrowed_samples: 2,
        max_nodes: 4,
        safe_overflow: true,
    };
}

/// Name of the records service of `instance`: `cdpr-guard/<instance>/records`.
pub fn records_service_name(instance: &str) -> String {
    format!("cdpr-guard/{instance}/records")
}

/// Port factory of the records service.
pub type RecordService = ps_factory::PortFactory<ipc::Service, RecordFrame, ()>;

/// Opens (or creates) the records service of `instance` with [`Qos::RECORDS`] and the
/// `robot_config_hash` attribute (allocates; start-up only).
pub fn open_record_service(
    node: &Node<ipc::Service>,
    instance: &str,
    robot_hash: u64,
) -> Result<RecordService, IpcError> {
    let q = Qos::RECORDS;
    node.service_builder(&service_name(&records_service_name(instance))?)
        .publish_subscribe::<RecordFrame>()
        .max_publishers(q.max_publishers)
        .max_subscribers(q.max_subscribers)
        .subscriber_max_buffer_size(q.subscriber_max_buffer_size)
        .history_size(q.history_size)
        .subscriber_max_borrowed_samples(q.subscriber_max_borrowed_samples)
        .max_nodes(q.max_nodes)
        .enable_safe_overflow(q.safe_overflow)
        .open_or_create_with_attributes(&verifier(robot_hash)?)
        .map_err(|source| IpcError::OpenPubSub {
            role: Role::Records,
            source,
        })
}

/// Nodes attached to `service` other than `node`, without cleaning dead ones up (a
/// subscriber still drains a dead publisher's queued frames; the next node creation of a
/// guard cleans up).
fn peers(node: &Node<ipc::Service>, service: &RecordService) -> PeerState {
    let own = *node.id();
    let mut st = PeerState::default();
    let _ = service.nodes(|state| {
        match state {
            NodeState::Alive(v) if *v.id() != own => st.alive += 1,
            NodeState::Dead(_) => st.dead += 1,
            _ => {}
        }
        CallbackProgression::Continue
    });
    st
}

/// Guard side of the records service: publishes frames in place, never blocks.
#[derive(Debug)]
pub struct RecordPublisher {
    publisher: Publisher<ipc::Service, RecordFrame, ()>,
    service: RecordService,
    node: Node<ipc::Service>,
    session_id: u64,
    config_hash: u64,
    seq: u64,
}

impl RecordPublisher {
    /// Creates the node `node_name`, opens the records service of `instance` and its only
    /// publisher (allocates; start-up only). Fails with [`IpcError::Publisher`] when another
    /// guard publishes records of this instance.
    pub fn new(
        instance: &str,
        node_name: &str,
        robot_hash: u64,
        session_id: u64,
    ) -> Result<Self, IpcError> {
        let node = create_node(node_name)?;
        let service = open_record_service(&node, instance, robot_hash)?;
        let publisher =
            service
                .publisher_builder()
                .create()
                .map_err(|source| IpcError::Publisher {
                    role: Role::Records,
                    source,
                })?;
        Ok(Self {
            publisher,
            service,
            node,
            session_id,
            config_hash: robot_hash,
            seq: 0,
        })
    }

    /// Subscribers attached to the records service now.
    pub fn subscribers(&self) -> usize {
        self.service.dynamic_config().number_of_subscribers()
    }

    /// Waits (polling every 5 ms; start-up only) until at least one subscriber is attached;
    /// returns whether one was within `timeout`.
    pub fn wait_for_subscriber(&self, timeout: Duration) -> bool {
        let until = Instant::now() + timeout;
        loop {
            if self.subscribers() > 0 {
                return true;
            }
            if Instant::now() >= until {
                return false;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// Waits (polling every 1 ms; shutdown only) until no subscriber is attached; returns
    /// whether that happened within `timeout`. iceoryx2 drops the frames still queued for a
    /// subscriber when their publisher goes away, so a guard that stops cleanly publishes
    /// `EndOfRun` and waits here for the recorder to detach (it does after reading the mark)
    /// before dropping its publisher.
    pub fn wait_for_no_subscriber(&self, timeout: Duration) -> bool {
        let until = Instant::now() + timeout;
        loop {
            if self.subscribers() == 0 {
                return true;
            }
            if Instant::now() >= until {
                return false;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    /// Frames published so far (the last header `seq`).
    pub fn published(&self) -> u64 {
        self.seq
    }

    /// Loans a slot, lets `fill` write the payload into it (returns the bytes used, clamped
    /// to [`RECORD_PAYLOAD_BYTES`]), fills the header (next `seq`, `t_mono_ns`), seals and
    /// sends. `fill` is not called when no slot could be loaned. Allocation free, never
    /// blocks (safe overflow): the guard calls it every cycle.
    pub fn publish_with(
        &mut self,
        content: RecordContent,
        record_index: u64,
        drops_before: u64,
        part: (u32, u32),
        fill: impl FnOnce(&mut [u8; RECORD_PAYLOAD_BYTES]) -> usize,
    ) -> Result<(), IpcError> {
        let slot = self
            .publisher
            .loan_uninit()
            .map_err(|source| IpcError::Loan {
                role: Role::Records,
                source,
            })?;
        let mut slot = slot.write_payload(RecordFrame::ZERO);
        let f = slot.payload_mut();
        let used = fill(&mut f.payload).min(RECORD_PAYLOAD_BYTES);
        f.content = content as u32;
        f.len = u32::try_from(used).unwrap_or(0);
        f.record_index = record_index;
        f.drops_before = drops_before;
        (f.part, f.parts) = part;
        self.seq += 1;
        f.header = FrameHeader::new(
            FrameKind::RecordFrame,
            self.session_id,
            self.seq,
            crate::monotonic_ns(),
            self.config_hash,
        );
        f.seal();
        slot.send().map_err(|source| IpcError::Send {
            role: Role::Records,
            source,
        })?;
        Ok(())
    }

    /// The publisher's node.
    pub fn node(&self) -> &Node<ipc::Service> {
        &self.node
    }
}

/// Recorder side of the records service: a deep queue drained by polling.
#[derive(Debug)]
pub struct RecordSubscriber {
    subscriber: Subscriber<ipc::Service, RecordFrame, ()>,
    service: RecordService,
    node: Node<ipc::Service>,
}

impl RecordSubscriber {
    /// Creates the node `node_name`, opens (or creates) the records service of `instance` and
    /// subscribes with the service's full queue ([`Qos::RECORDS`]; allocates, start-up only).
    pub fn new(instance: &str, node_name: &str, robot_hash: u64) -> Result<Self, IpcError> {
        let node = create_node(node_name)?;
        let service = open_record_service(&node, instance, robot_hash)?;
        let subscriber = service
            .subscriber_builder()
            .buffer_size(Qos::RECORDS.subscriber_max_buffer_size)
            .create()
            .map_err(|source| IpcError::Subscriber {
                role: Role::Records,
                source,
            })?;
        Ok(Self {
            subscriber,
            service,
            node,
        })
    }

    /// Copies the next queued frame (unvalidated: run [`Frame::validate`]) into `out`;
    /// `Ok(false)` when none is queued.
    pub fn receive(&self, out: &mut RecordFrame) -> Result<bool, IpcError> {
        match self
            .subscriber
            .receive()
            .map_err(|source| IpcError::Receive {
                role: Role::Records,
                source,
            })? {
            Some(s) => {
                *out = *s;
                Ok(true)
            }
            None => Ok(false),
        }
    }

    /// Publishers attached to the records service now (a killed guard's publisher counts
    /// until its node is cleaned up).
    pub fn publishers(&self) -> usize {
        self.service.dynamic_config().number_of_publishers()
    }

    /// Other nodes attached to the records service: a killed guard shows as `dead` at once.
    /// Never cleans up (the queued frames of a dead guard stay readable).
    pub fn poll_peers(&self) -> PeerState {
        peers(&self.node, &self.service)
    }

    /// The subscriber's node (for `node.wait` loops and signal handling).
    pub fn node(&self) -> &Node<ipc::Service> {
        &self.node
    }
}

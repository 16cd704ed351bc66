//! Wire types and iceoryx2 service setup shared by the `cdpr-guard` daemon and a drive.
//!
//! A drive process (real, or `cdpr-drive-sim`) publishes one [`EncoderSample`] per cycle;
//! the guard answers each with one [`TensionCommand`] and publishes a [`SupervisorStatus`].
//! All three are fixed-size `#[repr(C)]` frames ([`MAX_CABLES`] = 12 slots) that travel
//! zero-copy through iceoryx2 shared memory. Every frame starts with a [`FrameHeader`]:
//! wire version, frame kind, a random session id per process start, a sequence number, a
//! `CLOCK_MONOTONIC` timestamp, the robot's `config_hash` and a CRC32 over all other bytes.
//!
//! Decoding never trusts the bytes: [`Frame::validate`] / [`Frame::from_bytes`] return a
//! typed [`WireError`] for any corruption and never panic; all calls on the per-cycle path
//! are allocation free. `docs/ipc.md` documents the byte layout for C, C++ and Python drives.
//!
//! ```
//! use cdpr_wire::{EncoderSample, Frame, FrameHeader, FrameKind, WireError};
//!
//! let mut s = EncoderSample::ZERO;
//! s.header = FrameHeader::new(FrameKind::EncoderSample, 42, 1, 1_000, 0xfeed);
//! s.n_cables = 4;
//! s.drive_state = cdpr_wire::DriveState::Nominal as u32;
//! s.seal();
//! assert_eq!(s.validate(), Ok(()));
//!
//! let mut bytes = [0u8; EncoderSample::WIRE_SIZE];
//! s.to_bytes(&mut bytes).unwrap();
//! bytes[100] ^= 0x10; // a bit flip on the way
//! assert!(matches!(EncoderSample::from_bytes(&bytes), Err(WireError::Crc { .. })));
//! ```
//!
//! `unsafe` is denied in this crate except on the four frame structs and the header, where
//! `#[derive(ZeroCopySend)]` emits `unsafe impl ZeroCopySend`: sound because each type is
//! `#[repr(C)]`, self-contained (no pointers, references or heap data) and every bit pattern
//! of every field is valid (only integers and floats; enums travel as checked `u32` codes).
#![deny(unsafe_code)]

mod clock;
mod codec;
mod command;
mod endpoint;
mod error;
mod header;
mod record;
mod sample;
mod service;
mod status;

/// Fixed capacity of every per-cable array (equal to `cdpr_model::MAX_CABLES`).
pub const MAX_CABLES: usize = 12;

pub use clock::{monotonic_ns, new_session_id};
pub use codec::{Frame, MAX_FRAME_BYTES};
pub use command::{CommandMode, TensionCommand};
pub use endpoint::{DriveEndpoint, GuardEndpoint, PeerState, SampleWaitError, SampleWaiter};
pub use error::{Field, WireError};
pub use header::{CRC_OFFSET, FLAG_TENSION_MEASURED, FrameHeader, FrameKind, WIRE_VERSION};
pub use record::{
    RECORD_PAYLOAD_BYTES, RECORD_PAYLOAD_OFFSET, RecordContent, RecordFrame, RecordPublisher,
    RecordService, RecordSubscriber, open_record_service, records_service_name,
};
pub use sample::{DriveState, EncoderSample};
pub use service::{
    CommandService, EVENT_NEW_FRAME, EVENT_NOTIFIER_DEAD, EVENT_NOTIFIER_DROPPED, EventService,
    IpcError, Qos, Role, SampleService, ServiceNames, StatusService, create_node, iceoryx2_config,
    open_command_event, open_command_service, open_sample_event, open_sample_service,
    open_status_service, quiet_iceoryx2_logs, termination_requested,
};
pub use status::{
    ALARM_DRIVE_DEAD, ALARM_FALLBACK, ALARM_FOREIGN_SESSION, ALARM_INVALID_INPUT,
    ALARM_NO_RECOVERY, ALARM_STALE_SAMPLES, PlanKind, SupervisorMode, SupervisorStatus,
};

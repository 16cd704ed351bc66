//! The common 48-byte frame header, CRC sealing and frame kinds.

use iceoryx2::prelude::ZeroCopySend;

use crate::error::WireError;

/// Wire format version carried in every header; bumped on any layout change.
pub const WIRE_VERSION: u16 = 2;

/// Byte offset of [`FrameHeader::crc32`] inside every frame (the header is always first).
pub const CRC_OFFSET: usize = 40;

/// Frame type tag stored in [`FrameHeader::kind`], so a frame read from the wrong slot is
/// rejected before any field is trusted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u16)]
#[non_exhaustive]
pub enum FrameKind {
    /// [`crate::EncoderSample`] (drive -> guard).
    EncoderSample = 1,
    /// [`crate::TensionCommand`] (guard -> drive).
    TensionCommand = 2,
    /// [`crate::SupervisorStatus`] (guard -> observers).
    SupervisorStatus = 3,
    /// [`crate::RecordFrame`] (guard -> flight-recorder process).
    RecordFrame = 4,
}

/// Header flag: `EncoderSample::tension_n` holds measured tensions (else NaN, ignored).
pub const FLAG_TENSION_MEASURED: u32 = 1 << 0;

/// Header shared by all frames (48 bytes, 8-byte aligned, no padding).
///
/// | offset | size | field |
/// |---|---|---|
/// | 0 | 2 | `version` |
/// | 2 | 2 | `kind` |
/// | 4 | 4 | `flags` |
/// | 8 | 8 | `session_id` |
/// | 16 | 8 | `seq` |
/// | 24 | 8 | `t_mono_ns` |
/// | 32 | 8 | `config_hash` |
/// | 40 | 4 | `crc32` |
/// | 44 | 4 | `reserved` |
#[allow(unsafe_code)] // the derive emits `unsafe impl ZeroCopySend`
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("cdpr_wire::FrameHeader.v1")]
pub struct FrameHeader {
    /// [`WIRE_VERSION`] of the writer.
    pub version: u16,
    /// [`FrameKind`] as `u16`.
    pub kind: u16,
    /// Frame flags (e.g. [`FLAG_TENSION_MEASURED`]).
    pub flags: u32,
    /// Random id drawn once per process start of the writer (never 0).
    pub session_id: u64,
    /// Sequence number, +1 per frame of this session and service, starting at 1.
    pub seq: u64,
    /// Writer's `CLOCK_MONOTONIC` time when the frame was filled, ns.
    pub t_mono_ns: u64,
    /// `cdpr_model::Robot::config_hash()` of the robot description the writer uses.
    pub config_hash: u64,
    /// CRC32 (IEEE, as `crc32fast`) over all other bytes of the frame, see [`crate::seal`].
    pub crc32: u32,
    /// Zero on write; covered by the CRC.
    pub reserved: u32,
}

impl FrameHeader {
    /// An all-zero header (not a valid frame until filled and sealed).
    pub const ZERO: Self = Self {
        version: 0,
        kind: 0,
        flags: 0,
        session_id: 0,
        seq: 0,
        t_mono_ns: 0,
        config_hash: 0,
        crc32: 0,
        reserved: 0,
    };

    /// A header for `kind` with the current [`WIRE_VERSION`] and no CRC yet.
    pub const fn new(
        kind: FrameKind,
        session_id: u64,
        seq: u64,
        t_mono_ns: u64,
        config_hash: u64,
    ) -> Self {
        Self {
            version: WIRE_VERSION,
            kind: kind as u16,
            flags: 0,
            session_id,
            seq,
            t_mono_ns,
            config_hash,
            crc32: 0,
            reserved: 0,
        }
    }

    pub(crate) fn write(&self, w: &mut crate::codec::Writer<'_>) {
        w.u16(self.version);
        w.u16(self.kind);
        w.u32(self.flags);
        w.u64(self.session_id);
        w.u64(self.seq);
        w.u64(self.t_mono_ns);
        w.u64(self.config_hash);
        w.u32(self.crc32);
        w.u32(self.reserved);
    }

    pub(crate) fn read(r: &mut crate::codec::Reader<'_>) -> Self {
        Self {
            version: r.u16(),
            kind: r.u16(),
            flags: r.u32(),
            session_id: r.u64(),
            seq: r.u64(),
            t_mono_ns: r.u64(),
            config_hash: r.u64(),
            crc32: r.u32(),
            reserved: r.u32(),
        }
    }

    /// Checks version and kind (not the CRC, which needs the whole frame).
    pub fn check(&self, expected: FrameKind) -> Result<(), WireError> {
        if self.version != WIRE_VERSION {
            return Err(WireError::Version {
                expected: WIRE_VERSION,
                got: self.version,
            });
        }
        if self.kind != expected as u16 {
            return Err(WireError::Kind {
                expected,
                got: self.kind,
            });
        }
        Ok(())
    }
}

/// CRC32 of an encoded frame, skipping the 4 CRC bytes at [`CRC_OFFSET`].
pub(crate) fn crc_of(bytes: &[u8]) -> u32 {
    let mut h = crc32fast::Hasher::new();
    let (a, rest) = bytes.split_at(CRC_OFFSET.min(bytes.len()));
    h.update(a);
    h.update(rest.get(4..).unwrap_or(&[]));
    h.finalize()
}

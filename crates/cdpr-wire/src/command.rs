//! [`TensionCommand`]: guard -> drive, one per guard cycle.

use iceoryx2::prelude::ZeroCopySend;

use crate::MAX_CABLES;
use crate::codec::{Frame, Reader, Writer, check_count, check_finite, check_hash_count};
use crate::error::{Field, WireError};
use crate::header::{FrameHeader, FrameKind};

/// What the guard asks of the drive.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
#[non_exhaustive]
pub enum CommandMode {
    /// Nominal flight: the drive keeps its own controller; tensions are informative.
    Monitor = 1,
    /// A cable broke: apply `tension_n` / `torque_nm` of this command.
    Recovery = 2,
    /// Recovery finished, platform at rest: apply the holding tensions of this command.
    Hold = 3,
    /// Engage the drive's local stop (brakes); ignore the arrays.
    SafeStop = 4,
}

impl CommandMode {
    /// Checked decode of the raw `u32` code.
    pub const fn from_code(code: u32) -> Result<Self, WireError> {
        match code {
            1 => Ok(Self::Monitor),
            2 => Ok(Self::Recovery),
            3 => Ok(Self::Hold),
            4 => Ok(Self::SafeStop),
            _ => Err(WireError::BadMode { code }),
        }
    }

    /// Whether the drive must follow the command's tensions / torques.
    pub const fn drive_follows(self) -> bool {
        matches!(self, Self::Recovery | Self::Hold)
    }
}

/// One tension / torque command (256 bytes, `#[repr(C)]`, no padding).
///
/// | offset | size | field |
/// |---|---|---|
/// | 0 | 48 | `header` (kind 2) |
/// | 48 | 4 | `mode` ([`CommandMode`] code) |
/// | 52 | 4 | `n_cables` |
/// | 56 | 8 | `answers_seq` |
/// | 64 | 96 | `tension_n[12]` |
/// | 160 | 96 | `torque_nm[12]` |
#[allow(unsafe_code)] // the derive emits `unsafe impl ZeroCopySend`: sound, all fields are plain numbers
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("cdpr_wire::TensionCommand.v1")]
pub struct TensionCommand {
    /// Common header (the guard's session, seq and clock).
    pub header: FrameHeader,
    /// [`CommandMode`] code.
    pub mode: u32,
    /// Number of cables, 1..=12.
    pub n_cables: u32,
    /// `header.seq` of the [`crate::EncoderSample`] this command answers.
    pub answers_seq: u64,
    /// Cable tension set-points, N, within each cable's bounds (0 for a broken cable).
    pub tension_n: [f64; MAX_CABLES],
    /// Motor torque feed-forward, N m (winch model, thesis 2.10).
    pub torque_nm: [f64; MAX_CABLES],
}

impl TensionCommand {
    /// All-zero command (invalid until filled and sealed).
    pub const ZERO: Self = Self {
        header: FrameHeader::ZERO,
        mode: 0,
        n_cables: 0,
        answers_seq: 0,
        tension_n: [0.0; MAX_CABLES],
        torque_nm: [0.0; MAX_CABLES],
    };

    /// Number of meaningful slots, clamped to [`MAX_CABLES`].
    pub fn cables(&self) -> usize {
        (self.n_cables as usize).min(MAX_CABLES)
    }

    /// Decoded [`CommandMode`].
    pub const fn mode(&self) -> Result<CommandMode, WireError> {
        CommandMode::from_code(self.mode)
    }
}

impl Frame for TensionCommand {
    const KIND: FrameKind = FrameKind::TensionCommand;
    const WIRE_SIZE: usize = 256;

    fn header(&self) -> &FrameHeader {
        &self.header
    }
    fn header_mut(&mut self) -> &mut FrameHeader {
        &mut self.header
    }
    fn write_fields(&self, out: &mut [u8]) {
        let mut w = Writer::new(out);
        self.header.write(&mut w);
        w.u32(self.mode);
        w.u32(self.n_cables);
        w.u64(self.answers_seq);
        w.f64s(&self.tension_n);
        w.f64s(&self.torque_nm);
    }
    fn read_fields(bytes: &[u8]) -> Self {
        let mut r = Reader::new(bytes);
        Self {
            header: FrameHeader::read(&mut r),
            mode: r.u32(),
            n_cables: r.u32(),
            answers_seq: r.u64(),
            tension_n: r.f64s(),
            torque_nm: r.f64s(),
        }
    }
    /// Mode code, cable count, finite tensions and torques in the first `n_cables` slots.
    fn validate_body(&self) -> Result<(), WireError> {
        CommandMode::from_code(self.mode)?;
        let n = check_count(self.n_cables)?;
        check_finite(&self.tension_n[..n], Field::TensionN)?;
        check_finite(&self.torque_nm[..n], Field::TorqueNm)
    }
    fn check_robot(&self, config_hash: u64, n_cables: usize) -> Result<(), WireError> {
        check_hash_count(&self.header, self.n_cables, config_hash, n_cables)
    }
}

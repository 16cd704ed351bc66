//! [`EncoderSample`]: drive -> guard, one per drive cycle (1 kHz).

use iceoryx2::prelude::ZeroCopySend;

use crate::MAX_CABLES;
use crate::codec::{Frame, Reader, Writer, check_count, check_finite, check_hash_count};
use crate::error::{Field, WireError};
use crate::header::{FLAG_TENSION_MEASURED, FrameHeader, FrameKind};

/// What the drive is doing, reported in every sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
#[non_exhaustive]
pub enum DriveState {
    /// The drive flies its own nominal controller (guard in `Monitor` or absent).
    Nominal = 1,
    /// The drive applies the guard's tension / torque commands (`Recovery`, `Hold`).
    FollowingGuard = 2,
    /// The drive's local stop is engaged (watchdog tripped or `SafeStop` commanded):
    /// winches held by their brakes.
    LocalStop = 3,
}

impl DriveState {
    /// Checked decode of the raw `u32` code.
    pub const fn from_code(code: u32) -> Result<Self, WireError> {
        match code {
            1 => Ok(Self::Nominal),
            2 => Ok(Self::FollowingGuard),
            3 => Ok(Self::LocalStop),
            _ => Err(WireError::BadDriveState { code }),
        }
    }
}

/// One encoder sample of all winches (440 bytes, `#[repr(C)]`, no padding).
///
/// Arrays have [`MAX_CABLES`] slots; only the first `n_cables` are meaningful (the rest are
/// written as 0 and still covered by the CRC). Cables are numbered from 0 in config order.
///
/// | offset | size | field |
/// |---|---|---|
/// | 0 | 48 | `header` (kind 1) |
/// | 48 | 4 | `n_cables` |
/// | 52 | 4 | `drive_state` ([`DriveState`] code) |
/// | 56 | 96 | `angle_rad[12]` |
/// | 152 | 96 | `rate_rad_s[12]` |
/// | 248 | 96 | `tension_n[12]` |
/// | 344 | 96 | `torque_nm[12]` |
#[allow(unsafe_code)] // the derive emits `unsafe impl ZeroCopySend`: sound, all fields are plain numbers
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("cdpr_wire::EncoderSample.v1")]
pub struct EncoderSample {
    /// Common header; `flags` may carry [`FLAG_TENSION_MEASURED`].
    pub header: FrameHeader,
    /// Number of cables / winches, 1..=12.
    pub n_cables: u32,
    /// [`DriveState`] code.
    pub drive_state: u32,
    /// Pulley (drum) angle beta_i from the encoder, rad (thesis 2.10: beta_i = (L_i0 - L_i)/r).
    pub angle_rad: [f64; MAX_CABLES],
    /// Pulley angular rate, rad/s.
    pub rate_rad_s: [f64; MAX_CABLES],
    /// Measured cable tension, N; NaN when the flag [`FLAG_TENSION_MEASURED`] is clear.
    pub tension_n: [f64; MAX_CABLES],
    /// Motor torque applied this cycle, N m.
    pub torque_nm: [f64; MAX_CABLES],
}

impl EncoderSample {
    /// All-zero sample (invalid until filled and sealed).
    pub const ZERO: Self = Self {
        header: FrameHeader::ZERO,
        n_cables: 0,
        drive_state: 0,
        angle_rad: [0.0; MAX_CABLES],
        rate_rad_s: [0.0; MAX_CABLES],
        tension_n: [0.0; MAX_CABLES],
        torque_nm: [0.0; MAX_CABLES],
    };

    /// Number of meaningful slots, clamped to [`MAX_CABLES`] (safe to slice with even before
    /// validation).
    pub fn cables(&self) -> usize {
        (self.n_cables as usize).min(MAX_CABLES)
    }

    /// Whether `tension_n` holds measurements.
    pub const fn tension_measured(&self) -> bool {
        self.header.flags & FLAG_TENSION_MEASURED != 0
    }

    /// Decoded [`DriveState`].
    pub const fn drive_state(&self) -> Result<DriveState, WireError> {
        DriveState::from_code(self.drive_state)
    }
}

impl Frame for EncoderSample {
    const KIND: FrameKind = FrameKind::EncoderSample;
    const WIRE_SIZE: usize = 440;

    fn header(&self) -> &FrameHeader {
        &self.header
    }
    fn header_mut(&mut self) -> &mut FrameHeader {
        &mut self.header
    }
    fn write_fields(&self, out: &mut [u8]) {
        let mut w = Writer::new(out);
        self.header.write(&mut w);
        w.u32(self.n_cables);
        w.u32(self.drive_state);
        w.f64s(&self.angle_rad);
        w.f64s(&self.rate_rad_s);
        w.f64s(&self.tension_n);
        w.f64s(&self.torque_nm);
    }
    fn read_fields(bytes: &[u8]) -> Self {
        let mut r = Reader::new(bytes);
        Self {
            header: FrameHeader::read(&mut r),
            n_cables: r.u32(),
            drive_state: r.u32(),
            angle_rad: r.f64s(),
            rate_rad_s: r.f64s(),
            tension_n: r.f64s(),
            torque_nm: r.f64s(),
        }
    }
    /// Cable count, drive state, and finiteness of angle, rate, torque (and tension when
    /// measured) for the first `n_cables` slots. Ranges are the reader's business.
    fn validate_body(&self) -> Result<(), WireError> {
        let n = check_count(self.n_cables)?;
        DriveState::from_code(self.drive_state)?;
        check_finite(&self.angle_rad[..n], Field::AngleRad)?;
        check_finite(&self.rate_rad_s[..n], Field::RateRadS)?;
        if self.tension_measured() {
            check_finite(&self.tension_n[..n], Field::TensionN)?;
        }
        check_finite(&self.torque_nm[..n], Field::TorqueNm)
    }
    fn check_robot(&self, config_hash: u64, n_cables: usize) -> Result<(), WireError> {
        check_hash_count(&self.header, self.n_cables, config_hash, n_cables)
    }
}

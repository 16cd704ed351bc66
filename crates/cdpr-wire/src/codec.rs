//! Little-endian field codec and the [`Frame`] trait (seal, validate, bytes).
//!
//! The byte image of a frame is its `#[repr(C)]` memory image on a little-endian machine
//! (the types have no padding; `tests/layout.rs` checks every offset), so a C, C++ or Python
//! drive may compute the CRC directly over the struct's memory.

use crate::error::WireError;
use crate::header::{FrameHeader, FrameKind, crc_of};

/// Largest [`Frame::WIRE_SIZE`] of all frame types (bytes).
pub const MAX_FRAME_BYTES: usize = 512;

/// Sequential little-endian writer over a fixed buffer. Writes past the end are dropped
/// (never happens for the frame types here: buffers are sized by `WIRE_SIZE`).
pub(crate) struct Writer<'a> {
    buf: &'a mut [u8],
    pos: usize,
}

impl<'a> Writer<'a> {
    pub(crate) fn new(buf: &'a mut [u8]) -> Self {
        Self { buf, pos: 0 }
    }
    fn put<const N: usize>(&mut self, b: [u8; N]) {
        if let Some(dst) = self.buf.get_mut(self.pos..self.pos + N) {
            dst.copy_from_slice(&b);
        }
        self.pos += N;
    }
    pub(crate) fn u8(&mut self, v: u8) {
        self.put([v]);
    }
    pub(crate) fn u16(&mut self, v: u16) {
        self.put(v.to_le_bytes());
    }
    pub(crate) fn u32(&mut self, v: u32) {
        self.put(v.to_le_bytes());
    }
    pub(crate) fn i32(&mut self, v: i32) {
        self.put(v.to_le_bytes());
    }
    pub(crate) fn u64(&mut self, v: u64) {
        self.put(v.to_le_bytes());
    }
    pub(crate) fn f64s(&mut self, v: &[f64]) {
        for x in v {
            self.put(x.to_bits().to_le_bytes());
        }
    }
}

/// Sequential little-endian reader; reads past the end yield zeros (callers check the
/// length first, so this only keeps the decoder panic free).
pub(crate) struct Reader<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    pub(crate) fn new(buf: &'a [u8]) -> Self {
        Self { buf, pos: 0 }
    }
    fn take<const N: usize>(&mut self) -> [u8; N] {
        let mut out = [0u8; N];
        if let Some(src) = self.buf.get(self.pos..self.pos + N) {
            out.copy_from_slice(src);
        }
        self.pos += N;
        out
    }
    pub(crate) fn u8(&mut self) -> u8 {
        self.take::<1>()[0]
    }
    pub(crate) fn u16(&mut self) -> u16 {
        u16::from_le_bytes(self.take())
    }
    pub(crate) fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take())
    }
    pub(crate) fn i32(&mut self) -> i32 {
        i32::from_le_bytes(self.take())
    }
    pub(crate) fn u64(&mut self) -> u64 {
        u64::from_le_bytes(self.take())
    }
    pub(crate) fn f64s<const N: usize>(&mut self) -> [f64; N] {
        let mut out = [0.0; N];
        for x in &mut out {
            *x = f64::from_bits(self.u64());
        }
        out
    }
}

/// Behaviour shared by the three frame types: CRC sealing, validation and a byte codec.
///
/// All methods are allocation free and never panic, whatever the frame contents
/// (they are called in the 1 kHz cycle on both sides).
pub trait Frame: Copy + Sized {
    /// Header `kind` tag of this type.
    const KIND: FrameKind;
    /// Encoded size in bytes (== `size_of::<Self>()`).
    const WIRE_SIZE: usize;

    /// The header.
    fn header(&self) -> &FrameHeader;
    /// The header, mutable.
    fn header_mut(&mut self) -> &mut FrameHeader;
    /// Writes the little-endian image into `out[..WIRE_SIZE]` (`out` must be that long).
    #[doc(hidden)]
    fn write_fields(&self, out: &mut [u8]);
    /// Reads a frame from exactly `WIRE_SIZE` bytes without any validation.
    #[doc(hidden)]
    fn read_fields(bytes: &[u8]) -> Self;
    /// Checks of the type-specific fields (cable count, codes, finiteness).
    fn validate_body(&self) -> Result<(), WireError>;

    /// CRC32 over the frame's byte image without the CRC field itself.
    fn compute_crc(&self) -> u32 {
        let mut buf = [0u8; MAX_FRAME_BYTES];
        let img = &mut buf[..Self::WIRE_SIZE.min(MAX_FRAME_BYTES)];
        self.write_fields(img);
        crc_of(img)
    }

    /// Stores [`Frame::compute_crc`] in the header; call last, after every field is set.
    fn seal(&mut self) {
        let crc = self.compute_crc();
        self.header_mut().crc32 = crc;
    }

    /// Full validation: version, kind, CRC, then [`Frame::validate_body`].
    fn validate(&self) -> Result<(), WireError> {
        self.header().check(Self::KIND)?;
        let computed = self.compute_crc();
        let stored = self.header().crc32;
        if computed != stored {
            return Err(WireError::Crc { stored, computed });
        }
        self.validate_body()
    }

    /// Encodes into `out` (at least `WIRE_SIZE` bytes); returns the number of bytes written.
    fn to_bytes(&self, out: &mut [u8]) -> Result<usize, WireError> {
        let Some(dst) = out.get_mut(..Self::WIRE_SIZE) else {
            return Err(WireError::Length {
                frame: Self::KIND,
                expected: Self::WIRE_SIZE,
                got: out.len(),
            });
        };
        self.write_fields(dst);
        Ok(Self::WIRE_SIZE)
    }

    /// Decodes and fully validates a frame from exactly `WIRE_SIZE` bytes.
    fn from_bytes(bytes: &[u8]) -> Result<Self, WireError> {
        if bytes.len() != Self::WIRE_SIZE {
            return Err(WireError::Length {
                frame: Self::KIND,
                expected: Self::WIRE_SIZE,
                got: bytes.len(),
            });
        }
        let f = Self::read_fields(bytes);
        f.validate()?;
        Ok(f)
    }

    /// Checks the frame belongs to our robot: config hash and cable count.
    fn check_robot(&self, config_hash: u64, n_cables: usize) -> Result<(), WireError>;
}

pub(crate) fn check_count(n: u32) -> Result<usize, WireError> {
    let n_us = n as usize;
    if n == 0 || n_us > crate::MAX_CABLES {
        return Err(WireError::CableCount {
            got: n,
            max: crate::MAX_CABLES,
        });
    }
    Ok(n_us)
}

pub(crate) fn check_finite(v: &[f64], field: crate::Field) -> Result<(), WireError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(cable) => Err(WireError::NonFinite { field, cable }),
        None => Ok(()),
    }
}

pub(crate) fn check_hash_count(
    h: &FrameHeader,
    n_frame: u32,
    config_hash: u64,
    n_cables: usize,
) -> Result<(), WireError> {
    if h.config_hash != config_hash {
        return Err(WireError::ConfigHash {
            expected: config_hash,
            got: h.config_hash,
        });
    }
    if n_frame as usize != n_cables {
        return Err(WireError::CableMismatch {
            expected: n_cables as u32,
            got: n_frame,
        });
    }
    Ok(())
}

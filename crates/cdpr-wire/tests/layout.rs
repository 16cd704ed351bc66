//! The documented byte layout (docs/ipc.md) equals the `#[repr(C)]` memory layout: every
//! offset, every size, no padding, and the little-endian codec writes each field at its
//! struct offset.

#![allow(clippy::unwrap_used, clippy::float_cmp)] // test helpers outside #[test] fns

use core::mem::{offset_of, size_of};

use cdpr_wire::{EncoderSample, Frame, FrameHeader, SupervisorStatus, TensionCommand};

#[test]
fn header_offsets() {
    assert_eq!(size_of::<FrameHeader>(), 48);
    assert_eq!(offset_of!(FrameHeader, version), 0);
    assert_eq!(offset_of!(FrameHeader, kind), 2);
    assert_eq!(offset_of!(FrameHeader, flags), 4);
    assert_eq!(offset_of!(FrameHeader, session_id), 8);
    assert_eq!(offset_of!(FrameHeader, seq), 16);
    assert_eq!(offset_of!(FrameHeader, t_mono_ns), 24);
    assert_eq!(offset_of!(FrameHeader, config_hash), 32);
    assert_eq!(offset_of!(FrameHeader, crc32), cdpr_wire::CRC_OFFSET);
    assert_eq!(offset_of!(FrameHeader, reserved), 44);
}

#[test]
fn sample_offsets() {
    assert_eq!(size_of::<EncoderSample>(), EncoderSample::WIRE_SIZE);
    assert_eq!(offset_of!(EncoderSample, n_cables), 48);
    assert_eq!(offset_of!(EncoderSample, drive_state), 52);
    assert_eq!(offset_of!(EncoderSample, angle_rad), 56);
    assert_eq!(offset_of!(EncoderSample, rate_rad_s), 152);
    assert_eq!(offset_of!(EncoderSample, tension_n), 248);
    assert_eq!(offset_of!(EncoderSample, torque_nm), 344);
}

#[test]
fn command_offsets() {
    assert_eq!(size_of::<TensionCommand>(), TensionCommand::WIRE_SIZE);
    assert_eq!(offset_of!(TensionCommand, mode), 48);
    assert_eq!(offset_of!(TensionCommand, n_cables), 52);
    assert_eq!(offset_of!(TensionCommand, answers_seq), 56);
    assert_eq!(offset_of!(TensionCommand, tension_n), 64);
    assert_eq!(offset_of!(TensionCommand, torque_nm), 160);
}

#[test]
fn status_offsets() {
    assert_eq!(size_of::<SupervisorStatus>(), SupervisorStatus::WIRE_SIZE);
    assert_eq!(offset_of!(SupervisorStatus, mode), 48);
    assert_eq!(offset_of!(SupervisorStatus, detected_cable), 52);
    assert_eq!(offset_of!(SupervisorStatus, plan_kind), 56);
    assert_eq!(offset_of!(SupervisorStatus, n_cables), 60);
    assert_eq!(offset_of!(SupervisorStatus, ready_mask), 64);
    assert_eq!(offset_of!(SupervisorStatus, alarm_flags), 68);
    assert_eq!(offset_of!(SupervisorStatus, readiness_kind), 72);
    assert_eq!(offset_of!(SupervisorStatus, reserved), 84);
    assert_eq!(offset_of!(SupervisorStatus, margin), 88);
    assert_eq!(offset_of!(SupervisorStatus, invalid_samples), 184);
    assert_eq!(offset_of!(SupervisorStatus, gaps), 192);
    assert_eq!(offset_of!(SupervisorStatus, duplicates), 200);
    assert_eq!(offset_of!(SupervisorStatus, deadline_misses), 208);
    assert_eq!(offset_of!(SupervisorStatus, commands_sent), 216);
    assert_eq!(offset_of!(SupervisorStatus, position_m), 224);
    assert_eq!(offset_of!(SupervisorStatus, velocity_m_s), 248);
    assert_eq!(offset_of!(SupervisorStatus, orientation_rad), 272);
    assert_eq!(offset_of!(SupervisorStatus, angular_rate_rad_s), 296);
    assert_eq!(SupervisorStatus::WIRE_SIZE, 320);
}

/// The codec puts each field at its struct offset: write distinct values and read them back
/// from the byte image at the documented offsets.
#[test]
fn codec_writes_at_struct_offsets() {
    let mut s = EncoderSample::ZERO;
    s.header.session_id = 0x1122_3344_5566_7788;
    s.header.seq = 7;
    s.n_cables = 5;
    s.angle_rad[3] = 1.25;
    s.torque_nm[11] = -3.5;
    s.seal();
    let mut b = [0u8; EncoderSample::WIRE_SIZE];
    s.to_bytes(&mut b).unwrap();
    let u64_at = |o: usize| u64::from_le_bytes(b[o..o + 8].try_into().unwrap());
    assert_eq!(
        u64_at(offset_of!(FrameHeader, session_id)),
        0x1122_3344_5566_7788
    );
    assert_eq!(u64_at(offset_of!(FrameHeader, seq)), 7);
    assert_eq!(u32::from_le_bytes(b[48..52].try_into().unwrap()), 5);
    assert_eq!(
        f64::from_bits(u64_at(offset_of!(EncoderSample, angle_rad) + 3 * 8)),
        1.25
    );
    assert_eq!(
        f64::from_bits(u64_at(offset_of!(EncoderSample, torque_nm) + 11 * 8)),
        -3.5
    );
    let crc = u32::from_le_bytes(b[40..44].try_into().unwrap());
    assert_eq!(crc, s.header.crc32);
    // CRC covers bytes [0, 40) and [44, 440), computed independently here
    let mut h = crc32fast::Hasher::new();
    h.update(&b[..40]);
    h.update(&b[44..]);
    assert_eq!(h.finalize(), crc);
}

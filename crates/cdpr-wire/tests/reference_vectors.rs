//! The reference frames of `docs/ipc.md` ("Reference vectors"): fixed field values whose
//! sealed CRC-32 is documented. The same frames are built by the C check
//! (`include/cdpr_wire_check.c`, its own table-free CRC over the C struct's memory) and by
//! the Python drive's tests (`zlib.crc32`), each against the same constants, so a frame
//! sealed in any of the three languages validates in the others.

#![allow(clippy::unwrap_used)] // test code

use cdpr_wire::{
    CommandMode, DriveState, EncoderSample, FLAG_TENSION_MEASURED, Frame, FrameHeader, FrameKind,
    SupervisorMode, SupervisorStatus, TensionCommand,
};

/// `config_hash` of `configs/robots/stadium_camera.toml`.
const REF_CONFIG_HASH: u64 = 0x9530_5152_db29_d3c5;
/// Documented CRCs (docs/ipc.md).
const SAMPLE_CRC: u32 = 0xc8a9_9460;
const COMMAND_CRC: u32 = 0xf916_49de;
const STATUS_CRC: u32 = 0xd246_465e;

fn reference_sample() -> EncoderSample {
    let mut f = EncoderSample::ZERO;
    f.header = FrameHeader::new(
        FrameKind::EncoderSample,
        0x0123_4567_89ab_cdef,
        42,
        1_000_000_007,
        REF_CONFIG_HASH,
    );
    f.header.flags = FLAG_TENSION_MEASURED;
    f.n_cables = 4;
    f.drive_state = DriveState::Nominal as u32;
    for i in 0..4 {
        let k = (i + 1) as f64;
        f.angle_rad[i] = 0.125 * k;
        f.rate_rad_s[i] = -0.5 * k;
        f.tension_n[i] = 1000.0 + i as f64;
        f.torque_nm[i] = 150.25 + i as f64;
    }
    f.seal();
    f
}

fn reference_command() -> TensionCommand {
    let mut f = TensionCommand::ZERO;
    f.header = FrameHeader::new(
        FrameKind::TensionCommand,
        0xfedc_ba98_7654_3210,
        7,
        2_000_000_000,
        REF_CONFIG_HASH,
    );
    f.mode = CommandMode::Hold as u32;
    f.n_cables = 4;
    f.answers_seq = 41;
    for i in 0..4 {
        f.tension_n[i] = 500.0 + i as f64;
        f.torque_nm[i] = 75.5 + i as f64;
    }
    f.seal();
    f
}

fn reference_status() -> SupervisorStatus {
    let mut f = SupervisorStatus::ZERO;
    f.header = FrameHeader::new(
        FrameKind::SupervisorStatus,
        0xfedc_ba98_7654_3210,
        8,
        2_000_000_500,
        REF_CONFIG_HASH,
    );
    f.mode = SupervisorMode::Monitor as u32;
    f.detected_cable = -1;
    f.plan_kind = 1;
    f.n_cables = 4;
    f.ready_mask = 0b1111;
    f.alarm_flags = cdpr_wire::ALARM_STALE_SAMPLES | cdpr_wire::ALARM_DRIVE_DEAD;
    for (i, k) in [2u8, 2, 3, 4].into_iter().enumerate() {
        f.readiness_kind[i] = k;
        f.margin[i] = 0.5 * (i + 1) as f64;
    }
    f.invalid_samples = 1;
    f.gaps = 2;
    f.duplicates = 3;
    f.deadline_misses = 4;
    f.commands_sent = 5;
    f.position_m = [0.25, -0.5, 1.75];
    f.velocity_m_s = [0.125, 0.0, -0.0625];
    f.orientation_rad = [0.0, 0.0, 0.5];
    f.angular_rate_rad_s = [-0.25, 0.125, 1.0];
    f.seal();
    f
}

/// Bitwise CRC-32 (reflected, polynomial 0xEDB88320), written from the definition: the
/// oracle for the crate's `crc32fast`-based sealing.
fn crc32_bitwise(parts: &[&[u8]]) -> u32 {
    let mut c = 0xffff_ffffu32;
    for p in parts {
        for &b in *p {
            c ^= u32::from(b);
            for _ in 0..8 {
                c = if c & 1 != 0 {
                    (c >> 1) ^ 0xedb8_8320
                } else {
                    c >> 1
                };
            }
        }
    }
    !c
}

fn check<F: Frame>(f: &F, documented: u32) {
    assert_eq!(f.header().crc32, documented, "{:?}", F::KIND);
    let mut buf = [0u8; cdpr_wire::MAX_FRAME_BYTES];
    let n = f.to_bytes(&mut buf).unwrap();
    let img = &buf[..n];
    assert_eq!(crc32_bitwise(&[&img[..40], &img[44..]]), documented);
    // the stored CRC sits little-endian at offset 40
    assert_eq!(img[40..44], documented.to_le_bytes());
    assert!(f.validate().is_ok());
    assert!(F::from_bytes(img).is_ok());
}

#[test]
fn reference_sample_crc_is_the_documented_one() {
    check(&reference_sample(), SAMPLE_CRC);
}

#[test]
fn reference_command_crc_is_the_documented_one() {
    check(&reference_command(), COMMAND_CRC);
}

#[test]
fn reference_status_crc_is_the_documented_one() {
    check(&reference_status(), STATUS_CRC);
}

#[test]
fn the_bitwise_oracle_matches_the_standard_check_value() {
    // CRC-32/ISO-HDLC check value of "123456789"
    assert_eq!(crc32_bitwise(&[b"123456789"]), 0xcbf4_3926);
}

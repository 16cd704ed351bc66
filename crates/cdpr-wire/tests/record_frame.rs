//! `RecordFrame` (guard -> flight-recorder process): the documented layout equals the
//! `#[repr(C)]` memory layout, the CRC is CRC32 over the byte image without the CRC field (as
//! for the other frames, computed here with `crc32fast` directly), and every corruption or
//! inconsistent field is a typed error.
#![allow(clippy::unwrap_used)]

use core::mem::{offset_of, size_of};

use cdpr_wire::{
    CRC_OFFSET, Frame, FrameHeader, FrameKind, RECORD_PAYLOAD_BYTES, RECORD_PAYLOAD_OFFSET,
    RecordContent, RecordFrame, WireError,
};

fn frame(content: RecordContent, used: usize) -> RecordFrame {
    let mut f = RecordFrame::ZERO;
    f.header = FrameHeader::new(FrameKind::RecordFrame, 0x5eed, 7, 123_456, 0xfeed_beef);
    f.content = content as u32;
    f.len = used as u32;
    f.record_index = 41;
    f.drops_before = 2;
    for (k, b) in f.payload[..used].iter_mut().enumerate() {
        *b = (k * 31 % 251) as u8;
    }
    f.seal();
    f
}

#[test]
fn layout_is_the_documented_one() {
    assert_eq!(size_of::<RecordFrame>(), RecordFrame::WIRE_SIZE);
    assert_eq!(RecordFrame::WIRE_SIZE, 2048);
    assert_eq!(offset_of!(RecordFrame, header), 0);
    assert_eq!(offset_of!(RecordFrame, content), 48);
    assert_eq!(offset_of!(RecordFrame, len), 52);
    assert_eq!(offset_of!(RecordFrame, record_index), 56);
    assert_eq!(offset_of!(RecordFrame, drops_before), 64);
    assert_eq!(offset_of!(RecordFrame, part), 72);
    assert_eq!(offset_of!(RecordFrame, parts), 76);
    assert_eq!(offset_of!(RecordFrame, payload), RECORD_PAYLOAD_OFFSET);
    assert_eq!(RECORD_PAYLOAD_OFFSET + RECORD_PAYLOAD_BYTES, 2048);
}

#[test]
fn byte_image_and_crc_match_an_independent_computation() {
    let f = frame(RecordContent::Cycle, 1419);
    let mut img = [0u8; 2048];
    assert_eq!(f.to_bytes(&mut img).unwrap(), 2048);
    // fields at their documented offsets, little endian
    assert_eq!(u16::from_le_bytes([img[2], img[3]]), 4, "kind");
    assert_eq!(u32::from_le_bytes(img[48..52].try_into().unwrap()), 1);
    assert_eq!(u32::from_le_bytes(img[52..56].try_into().unwrap()), 1419);
    assert_eq!(u64::from_le_bytes(img[56..64].try_into().unwrap()), 41);
    assert_eq!(u64::from_le_bytes(img[64..72].try_into().unwrap()), 2);
    assert_eq!(img[RECORD_PAYLOAD_OFFSET + 9], 28); // (9 * 31) mod 251
    // CRC32 of the image with the CRC field left out
    let mut h = crc32fast::Hasher::new();
    h.update(&img[..CRC_OFFSET]);
    h.update(&img[CRC_OFFSET + 4..]);
    assert_eq!(h.finalize(), f.header.crc32);
    assert_eq!(
        u32::from_le_bytes(img[CRC_OFFSET..CRC_OFFSET + 4].try_into().unwrap()),
        f.header.crc32
    );
    let back = RecordFrame::from_bytes(&img).unwrap();
    assert_eq!(back, f);
    assert_eq!(back.used().len(), 1419);
}

#[test]
fn any_single_bit_flip_is_a_crc_error() {
    let f = frame(RecordContent::Metadata, 300);
    let mut img = [0u8; 2048];
    f.to_bytes(&mut img).unwrap();
    // every byte of the header (bar the CRC itself), the fixed fields and a payload sample
    for byte in (0..120).chain([500, 1000, 2047]) {
        let mut bad = img;
        bad[byte] ^= 0x04;
        match RecordFrame::from_bytes(&bad) {
            Err(WireError::Crc { .. } | WireError::Version { .. } | WireError::Kind { .. }) => {}
            other if (CRC_OFFSET..CRC_OFFSET + 4).contains(&byte) => {
                assert!(
                    matches!(other, Err(WireError::Crc { .. })),
                    "{byte}: {other:?}"
                );
            }
            other => panic!("flip of byte {byte} not caught: {other:?}"),
        }
    }
}

#[test]
fn inconsistent_fields_are_typed_errors() {
    let mut f = frame(RecordContent::Cycle, 10);
    f.content = 9;
    f.seal();
    assert_eq!(f.validate(), Err(WireError::BadRecordContent { code: 9 }));
    let mut f = frame(RecordContent::Cycle, 10);
    f.len = RECORD_PAYLOAD_BYTES as u32 + 1;
    f.seal();
    assert_eq!(
        f.validate(),
        Err(WireError::RecordPayload {
            len: RECORD_PAYLOAD_BYTES as u32 + 1,
            max: RECORD_PAYLOAD_BYTES
        })
    );
    assert_eq!(
        f.used().len(),
        RECORD_PAYLOAD_BYTES,
        "clamped before validation"
    );
    // metadata parts must satisfy part < parts; other contents carry 0 / 0
    let mut f = frame(RecordContent::Metadata, 10);
    (f.part, f.parts) = (2, 2);
    f.seal();
    assert_eq!(
        f.validate(),
        Err(WireError::RecordPart { part: 2, parts: 2 })
    );
    (f.part, f.parts) = (1, 2);
    f.seal();
    assert_eq!(f.validate(), Ok(()));
    let mut f = frame(RecordContent::EndOfRun, 0);
    f.parts = 1;
    f.seal();
    assert_eq!(
        f.validate(),
        Err(WireError::RecordPart { part: 0, parts: 1 })
    );
    // robot check: the config hash only
    let f = frame(RecordContent::Cycle, 10);
    assert_eq!(f.check_robot(0xfeed_beef, 99), Ok(()));
    assert!(matches!(
        f.check_robot(0xfeed_beee, 4),
        Err(WireError::ConfigHash { .. })
    ));
}

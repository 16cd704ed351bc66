//! iceoryx2 endpoints in one process: frames cross unchanged, only one guard may publish
//! commands, and a different robot config hash cannot open the services.

#![allow(clippy::unwrap_used)]

use std::time::Duration;

use cdpr_wire::{
    CommandMode, DriveEndpoint, DriveState, EncoderSample, Frame, FrameHeader, FrameKind,
    GuardEndpoint, IpcError, Role, TensionCommand,
};

fn instance(tag: &str) -> String {
    format!(
        "wiretest-{tag}-{}-{}",
        std::process::id(),
        cdpr_wire::monotonic_ns()
    )
}

#[test]
fn loopback_sample_and_command() {
    cdpr_wire::quiet_iceoryx2_logs();
    let inst = instance("loop");
    let guard = GuardEndpoint::new(&inst, "guard", 0xabc).unwrap();
    let drive = DriveEndpoint::new(&inst, "drive", 0xabc).unwrap();

    let mut s = EncoderSample::ZERO;
    s.header = FrameHeader::new(
        FrameKind::EncoderSample,
        5,
        1,
        cdpr_wire::monotonic_ns(),
        0xabc,
    );
    s.n_cables = 3;
    s.drive_state = DriveState::Nominal as u32;
    s.angle_rad[..3].copy_from_slice(&[0.1, -0.2, 0.3]);
    s.seal();
    drive.publish_sample(&s).unwrap();
    let (new, dead) = guard.wait_sample(Duration::from_secs(2)).unwrap();
    assert!(new && !dead);
    let mut got = EncoderSample::ZERO;
    assert!(guard.receive_sample(&mut got).unwrap());
    assert_eq!(got.validate(), Ok(()));
    assert_eq!(got.compute_crc(), s.compute_crc());
    assert_eq!(got.header, s.header);
    assert!(
        !guard.receive_sample(&mut got).unwrap(),
        "exactly one sample queued"
    );

    let mut c = TensionCommand::ZERO;
    c.header = FrameHeader::new(
        FrameKind::TensionCommand,
        6,
        1,
        cdpr_wire::monotonic_ns(),
        0xabc,
    );
    c.mode = CommandMode::Hold as u32;
    c.n_cables = 3;
    c.answers_seq = got.header.seq;
    c.seal();
    guard.publish_command(&c).unwrap();
    assert!(drive.wait_command(Duration::from_secs(2)).unwrap());
    let mut rc = TensionCommand::ZERO;
    assert!(drive.receive_command(&mut rc).unwrap());
    assert_eq!(rc.validate(), Ok(()));
    assert_eq!(rc.answers_seq, 1);
    assert_eq!(rc.mode(), Ok(CommandMode::Hold));
}

#[test]
fn only_one_command_publisher() {
    cdpr_wire::quiet_iceoryx2_logs();
    let inst = instance("pub1");
    let _g1 = GuardEndpoint::new(&inst, "guard-a", 7).unwrap();
    match GuardEndpoint::new(&inst, "guard-b", 7) {
        Err(IpcError::Publisher {
            role: Role::Commands,
            ..
        }) => {}
        other => panic!("second guard must be refused, got {other:?}"),
    }
}

#[test]
fn foreign_robot_hash_cannot_open() {
    cdpr_wire::quiet_iceoryx2_logs();
    let inst = instance("hash");
    let _g = GuardEndpoint::new(&inst, "guard", 1).unwrap();
    match DriveEndpoint::new(&inst, "drive", 2) {
        Err(IpcError::OpenPubSub {
            role: Role::Samples,
            ..
        }) => {}
        other => panic!("a drive for another robot must not connect, got {other:?}"),
    }
}

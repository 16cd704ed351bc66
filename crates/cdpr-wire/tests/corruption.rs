//! Property tests: round trip, random bytes, bit flips, and field-level validation against a
//! reference model. Decoding must never panic on any byte pattern.

#![allow(clippy::unwrap_used, clippy::float_cmp)] // test helpers outside #[test] fns

use cdpr_wire::{
    CommandMode, DriveState, EncoderSample, FLAG_TENSION_MEASURED, Field, Frame, FrameHeader,
    FrameKind, MAX_CABLES, PlanKind, SupervisorMode, SupervisorStatus, TensionCommand,
    WIRE_VERSION, WireError,
};
use proptest::prelude::*;

fn arb_f64s() -> impl Strategy<Value = [f64; MAX_CABLES]> {
    prop::array::uniform12(-1.0e4f64..1.0e4)
}

fn arb_header(kind: FrameKind) -> impl Strategy<Value = FrameHeader> {
    (any::<u64>(), any::<u64>(), any::<u64>(), any::<u64>())
        .prop_map(move |(sid, seq, t, h)| FrameHeader::new(kind, sid, seq, t, h))
}

prop_compose! {
    fn arb_sample()(header in arb_header(FrameKind::EncoderSample), n in 1u32..=12,
                    st in 1u32..=3, measured in any::<bool>(),
                    a in arb_f64s(), r in arb_f64s(), t in arb_f64s(), q in arb_f64s()) -> EncoderSample {
        let mut s = EncoderSample { header, n_cables: n, drive_state: st,
            angle_rad: a, rate_rad_s: r, tension_n: t, torque_nm: q };
        if measured { s.header.flags |= FLAG_TENSION_MEASURED } else { s.tension_n = [f64::NAN; MAX_CABLES] }
        s.seal();
        s
    }
}

prop_compose! {
    fn arb_command()(header in arb_header(FrameKind::TensionCommand), n in 1u32..=12, mode in 1u32..=4,
                     ans in any::<u64>(), t in arb_f64s(), q in arb_f64s()) -> TensionCommand {
        let mut c = TensionCommand { header, mode, n_cables: n, answers_seq: ans, tension_n: t, torque_nm: q };
        c.seal();
        c
    }
}

prop_compose! {
    fn arb_status()(header in arb_header(FrameKind::SupervisorStatus), n in 1u32..=12, mode in 1u32..=6,
                    plan in 1u32..=5, det in -1i32..12, mask in any::<u32>(), kinds in prop::array::uniform12(0u8..=5),
                    m in arb_f64s(), c in prop::array::uniform5(any::<u64>()), pose in arb_f64s()) -> SupervisorStatus {
        let v3 = |k: usize| [pose[k], pose[k + 1], pose[k + 2]];
        let mut s = SupervisorStatus { header, mode, detected_cable: det.min(n as i32 - 1), plan_kind: plan,
            n_cables: n, ready_mask: mask, alarm_flags: mask.rotate_left(7), readiness_kind: kinds, reserved: 0,
            margin: m, invalid_samples: c[0], gaps: c[1], duplicates: c[2], deadline_misses: c[3], commands_sent: c[4],
            position_m: v3(0), velocity_m_s: v3(3), orientation_rad: v3(6), angular_rate_rad_s: v3(9) };
        s.seal();
        s
    }
}

/// Encode, decode, re-encode: the byte images are identical (compares NaN slots too).
fn round_trip<F: Frame + core::fmt::Debug>(f: &F) {
    assert_eq!(f.validate(), Ok(()));
    let mut a = [0u8; 512];
    let n = f.to_bytes(&mut a).unwrap();
    assert_eq!(n, F::WIRE_SIZE);
    let g = F::from_bytes(&a[..n]).unwrap();
    let mut b = [0u8; 512];
    g.to_bytes(&mut b).unwrap();
    assert_eq!(a[..n], b[..n]);
}

/// Every single- and (sampled) double-bit flip of a valid image is rejected.
fn flips_rejected<F: Frame + core::fmt::Debug>(f: &F, i: usize, j: usize) {
    let mut img = [0u8; 512];
    let n = f.to_bytes(&mut img).unwrap();
    let bits = n * 8;
    let (i, j) = (i % bits, j % bits);
    let mut one = img;
    one[i / 8] ^= 1 << (i % 8);
    assert!(
        F::from_bytes(&one[..n]).is_err(),
        "single flip at bit {i} accepted"
    );
    if i != j {
        let mut two = one;
        two[j / 8] ^= 1 << (j % 8);
        assert!(
            F::from_bytes(&two[..n]).is_err(),
            "double flip at bits {i},{j} accepted"
        );
    }
}

/// Arbitrary bytes of any length never panic; an accepted frame re-encodes to the same bytes.
fn random_bytes<F: Frame + core::fmt::Debug>(bytes: &[u8]) {
    if let Ok(f) = F::from_bytes(bytes) {
        let mut b = [0u8; 512];
        let n = f.to_bytes(&mut b).unwrap();
        assert_eq!(&b[..n], bytes);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn sample_round_trip(s in arb_sample()) { round_trip(&s) }
    #[test]
    fn command_round_trip(c in arb_command()) { round_trip(&c) }
    #[test]
    fn status_round_trip(s in arb_status()) { round_trip(&s) }

    #[test]
    fn sample_flips(s in arb_sample(), i in any::<usize>(), j in any::<usize>()) { flips_rejected(&s, i, j) }
    #[test]
    fn command_flips(c in arb_command(), i in any::<usize>(), j in any::<usize>()) { flips_rejected(&c, i, j) }
    #[test]
    fn status_flips(s in arb_status(), i in any::<usize>(), j in any::<usize>()) { flips_rejected(&s, i, j) }

    #[test]
    fn random_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..600)) {
        random_bytes::<EncoderSample>(&bytes);
        random_bytes::<TensionCommand>(&bytes);
        random_bytes::<SupervisorStatus>(&bytes);
    }

    #[test]
    fn random_exact_length_rejected(bytes in prop::collection::vec(any::<u8>(), 440)) {
        // a random image passes only with a 2^-32 chance, plus version/kind/count checks
        prop_assert!(EncoderSample::from_bytes(&bytes).is_err());
        prop_assert!(TensionCommand::from_bytes(&bytes[..256]).is_err());
        prop_assert!(SupervisorStatus::from_bytes(&bytes[..320]).is_err());
    }

    /// Sealed frames with arbitrary raw fields: `validate` agrees with a reference model of
    /// the rules, field by field.
    #[test]
    fn command_validation_matches_model(mode in any::<u32>(), n in any::<u32>(),
                                        t in prop::array::uniform12(any::<f64>()),
                                        q in prop::array::uniform12(any::<f64>())) {
        let mut c = TensionCommand { header: FrameHeader::new(FrameKind::TensionCommand, 1, 1, 1, 1),
            mode, n_cables: n, answers_seq: 0, tension_n: t, torque_nm: q };
        c.seal();
        let nn = n as usize;
        let expected = if !(1..=4).contains(&mode) {
            Err(WireError::BadMode { code: mode })
        } else if n == 0 || nn > MAX_CABLES {
            Err(WireError::CableCount { got: n, max: MAX_CABLES })
        } else if let Some(i) = t[..nn].iter().position(|x| !x.is_finite()) {
            Err(WireError::NonFinite { field: Field::TensionN, cable: i })
        } else if let Some(i) = q[..nn].iter().position(|x| !x.is_finite()) {
            Err(WireError::NonFinite { field: Field::TorqueNm, cable: i })
        } else { Ok(()) };
        prop_assert_eq!(c.validate(), expected);
        prop_assert_eq!(c.mode().is_ok(), (1..=4).contains(&mode));
    }

    #[test]
    fn sample_validation_matches_model(st in any::<u32>(), n in 0u32..=14, measured in any::<bool>(),
                                       a in prop::array::uniform12(any::<f64>()),
                                       t in prop::array::uniform12(any::<f64>())) {
        let mut s = EncoderSample::ZERO;
        s.header = FrameHeader::new(FrameKind::EncoderSample, 1, 1, 1, 1);
        if measured { s.header.flags = FLAG_TENSION_MEASURED; }
        s.n_cables = n; s.drive_state = st; s.angle_rad = a; s.tension_n = t;
        s.seal();
        let nn = n as usize;
        let expected = if n == 0 || nn > MAX_CABLES {
            Err(WireError::CableCount { got: n, max: MAX_CABLES })
        } else if !(1..=3).contains(&st) {
            Err(WireError::BadDriveState { code: st })
        } else if let Some(i) = a[..nn].iter().position(|x| !x.is_finite()) {
            Err(WireError::NonFinite { field: Field::AngleRad, cable: i })
        } else if let Some(i) = t[..nn].iter().position(|x| measured && !x.is_finite()) {
            Err(WireError::NonFinite { field: Field::TensionN, cable: i })
        } else { Ok(()) };
        prop_assert_eq!(s.validate(), expected);
    }
}

#[test]
fn header_checks_come_first() {
    let mut c = TensionCommand::ZERO;
    c.header = FrameHeader::new(FrameKind::TensionCommand, 9, 2, 3, 4);
    c.mode = CommandMode::Hold as u32;
    c.n_cables = 3;
    c.seal();
    assert_eq!(c.validate(), Ok(()));

    let mut v = c;
    v.header.version = WIRE_VERSION + 1;
    v.seal();
    assert_eq!(
        v.validate(),
        Err(WireError::Version {
            expected: WIRE_VERSION,
            got: WIRE_VERSION + 1
        })
    );

    let mut k = c;
    k.header.kind = FrameKind::EncoderSample as u16;
    k.seal();
    assert_eq!(
        k.validate(),
        Err(WireError::Kind {
            expected: FrameKind::TensionCommand,
            got: 1
        })
    );

    let mut unsealed = c;
    unsealed.tension_n[0] = 1.0;
    assert!(matches!(unsealed.validate(), Err(WireError::Crc { .. })));

    assert_eq!(c.check_robot(4, 3), Ok(()));
    assert_eq!(
        c.check_robot(5, 3),
        Err(WireError::ConfigHash {
            expected: 5,
            got: 4
        })
    );
    assert_eq!(
        c.check_robot(4, 4),
        Err(WireError::CableMismatch {
            expected: 4,
            got: 3
        })
    );

    let mut buf = [0u8; 10];
    assert_eq!(
        c.to_bytes(&mut buf),
        Err(WireError::Length {
            frame: FrameKind::TensionCommand,
            expected: 256,
            got: 10
        })
    );
}

#[test]
fn status_codes_and_detected_cable() {
    let mut s = SupervisorStatus::ZERO;
    s.header = FrameHeader::new(FrameKind::SupervisorStatus, 1, 1, 1, 1);
    s.mode = SupervisorMode::Recovery as u32;
    s.plan_kind = PlanKind::Ellipse as u32;
    s.n_cables = 8;
    s.detected_cable = 8;
    s.seal();
    assert_eq!(
        s.validate(),
        Err(WireError::DetectedCable {
            got: 8,
            n_cables: 8
        })
    );
    s.detected_cable = 7;
    s.readiness_kind[2] = 9;
    s.seal();
    assert_eq!(s.validate(), Err(WireError::BadPlanKind { code: 9 }));
    s.readiness_kind[2] = 6;
    s.seal();
    assert_eq!(s.validate(), Err(WireError::BadPlanKind { code: 6 }));
    s.readiness_kind[2] = PlanKind::RigidBrake as u8;
    s.plan_kind = PlanKind::RigidBrake as u32;
    s.seal();
    assert_eq!(s.validate(), Ok(()));
    s.plan_kind = PlanKind::Ellipse as u32;
    s.readiness_kind[2] = PlanKind::Linear as u8;
    s.margin[7] = f64::INFINITY;
    s.seal();
    assert_eq!(
        s.validate(),
        Err(WireError::NonFinite {
            field: Field::Margin,
            cable: 7
        })
    );
    s.margin[7] = 0.5;
    s.seal();
    assert_eq!(s.validate(), Ok(()));
    assert_eq!(s.detected_cable(), Some(7));
    // the pose and twist must be finite too, each named with its axis
    let fields = [
        Field::PositionM,
        Field::VelocityMS,
        Field::OrientationRad,
        Field::AngularRateRadS,
    ];
    for (k, field) in fields.into_iter().enumerate() {
        for axis in 0..3 {
            let mut bad = s;
            let v = match k {
                0 => &mut bad.position_m,
                1 => &mut bad.velocity_m_s,
                2 => &mut bad.orientation_rad,
                _ => &mut bad.angular_rate_rad_s,
            };
            v[axis] = f64::NAN;
            bad.seal();
            assert_eq!(
                bad.validate(),
                Err(WireError::NonFinite { field, cable: axis })
            );
        }
    }
    assert_eq!(
        DriveState::from_code(0),
        Err(WireError::BadDriveState { code: 0 })
    );
}

#[test]
fn session_ids_differ_and_clock_advances() {
    let a = cdpr_wire::new_session_id();
    let b = cdpr_wire::new_session_id();
    assert_ne!(a, 0);
    assert_ne!(a, b);
    let t0 = cdpr_wire::monotonic_ns();
    let t1 = cdpr_wire::monotonic_ns();
    assert!(t0 > 0 && t1 >= t0);
}

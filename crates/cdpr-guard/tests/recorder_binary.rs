//! The recorder process's cycle encoding (`cdpr_guard::recorder::binary`): every field of
//! random records (every enum variant, NaN payloads, signed zeros, subnormals, extreme
//! integers) survives encode -> decode bit for bit; the encoded size is the documented one; an
//! undefined code is a typed error naming the field and its byte offset; corrupted bytes never
//! panic the decoder.
#![allow(clippy::unwrap_used, clippy::float_cmp)]

use cdpr_guard::record::CycleRecord;
use cdpr_guard::recorder::binary::{CYCLE_RECORD_BYTES, DecodeError, decode, encode};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use recovery_ellipse::PlanStatus;
use supervisor::output::{
    CommandMode, EllipseOutcome, LinearOutcome, Mode, PlanKind, RigidOutcome, Selection,
};
use supervisor::validate::Rejection;
use supervisor::{CycleInput, CycleOutput, FrameCheck, MAX_CABLES, OperatorRequest, Sample};

fn f(rng: &mut ChaCha8Rng) -> f64 {
    match rng.random_range(0..8) {
        0 => f64::from_bits(0x7ff8_0000_0000_0000 | rng.random_range(1..1u64 << 50)), // NaN payload
        1 => -0.0,
        2 => f64::from_bits(rng.random_range(1..1u64 << 52)), // subnormal
        3 => f64::INFINITY,
        4 => f64::NEG_INFINITY,
        _ => rng.random_range(-1e6..1e6),
    }
}

fn fs<const N: usize>(rng: &mut ChaCha8Rng) -> [f64; N] {
    std::array::from_fn(|_| f(rng))
}

fn u(rng: &mut ChaCha8Rng) -> u64 {
    if rng.random_bool(0.2) {
        u64::MAX - rng.random_range(0..3)
    } else {
        rng.random()
    }
}

fn mode(rng: &mut ChaCha8Rng) -> Mode {
    match rng.random_range(0..5) {
        0 => Mode::Disarmed,
        1 => Mode::Monitor,
        2 => Mode::Recovery(rng.random_range(0..MAX_CABLES)),
        3 => Mode::Hold(rng.random_range(0..MAX_CABLES)),
        _ => Mode::SafeStop,
    }
}

fn plan(rng: &mut ChaCha8Rng) -> PlanKind {
    [
        PlanKind::None,
        PlanKind::Ellipse,
        PlanKind::Linear,
        PlanKind::Fallback,
        PlanKind::RigidBrake,
    ][rng.random_range(0..5)]
}

fn check(rng: &mut ChaCha8Rng) -> FrameCheck {
    [
        FrameCheck::Ok,
        FrameCheck::BadCrc,
        FrameCheck::BadVersion,
        FrameCheck::BadLayout,
    ][rng.random_range(0..4)]
}

fn opt(rng: &mut ChaCha8Rng) -> Option<usize> {
    rng.random_bool(0.5)
        .then(|| rng.random_range(0..usize::MAX))
}

const STATUSES: [PlanStatus; 7] = [
    PlanStatus::Feasible,
    PlanStatus::OutsideCollisionBox,
    PlanStatus::SpeedTooHigh,
    PlanStatus::NoLandingRegion,
    PlanStatus::NoFiniteTime,
    PlanStatus::VerificationFailed,
    PlanStatus::TransitionFailed,
];

fn record(rng: &mut ChaCha8Rng) -> CycleRecord {
    let sample = Sample {
        session_id: u(rng),
        seq: u(rng),
        t_mono_ns: u(rng),
        config_hash: u(rng),
        n_cables: rng.random_range(0..=MAX_CABLES),
        angle_rad: fs(rng),
        rate_rad_s: fs(rng),
        tension_n: fs(rng),
        torque_nm: fs(rng),
    };
    let input = CycleInput {
        sample: rng.random_bool(0.7).then(|| (sample, check(rng))),
        request: [
            OperatorRequest::None,
            OperatorRequest::Arm,
            OperatorRequest::Rearm,
            OperatorRequest::Disarm,
        ][rng.random_range(0..4)],
        drive_alive: rng.random(),
    };
    let mut o = CycleOutput::default();
    o.command.mode = [
        CommandMode::Monitor,
        CommandMode::Recovery,
        CommandMode::Hold,
        CommandMode::SafeStop,
    ][rng.random_range(0..4)];
    o.command.answers_seq = u(rng);
    o.command.n_cables = rng.random_range(0..=MAX_CABLES);
    o.command.tension_n = fs(rng);
    o.command.torque_nm = fs(rng);
    o.status.mode = mode(rng);
    o.status.detected_cable = opt(rng);
    o.status.plan_kind = plan(rng);
    o.status.readiness.n_cables = rng.random_range(0..=MAX_CABLES);
    o.status.readiness.branch = std::array::from_fn(|_| plan(rng));
    o.status.readiness.hold_margin = fs(rng);
    o.status.readiness.vf_max_m_s = fs(rng);
    o.status.readiness.warn_unrecoverable = rng.random();
    o.status.alarm = rng.random();
    o.status.samples_stale = rng.random();
    o.status.actuator_fault = if rng.random_bool(0.5) {
        let classes = [
            supervisor::ActuatorFaultClass::Undecided,
            supervisor::ActuatorFaultClass::Effectiveness,
            supervisor::ActuatorFaultClass::Bias,
        ];
        let classified = rng.random_bool(0.5);
        Some(supervisor::ActuatorFault {
            cable: rng.random_range(0..MAX_CABLES),
            class: classes[rng.random_range(0..3)],
            factor: rng.random(),
            bias_nm: rng.random::<f64>() - 0.5,
            declared_seq: rng.random(),
            classified_seq: classified.then_some(rng.random()),
        })
    } else {
        None
    };
    o.estimate.fresh = rng.random();
    o.estimate.position_m = fs(rng);
    o.estimate.velocity_m_s = fs(rng);
    o.estimate.orientation_rad = fs(rng);
    o.estimate.angular_rate_rad_s = fs(rng);
    o.estimate.fk_residual_m = f(rng);
    o.residuals.n_cables = rng.random_range(0..=MAX_CABLES);
    o.residuals.tension_est_n = fs(rng);
    o.residuals.rate_residual_m_s = fs(rng);
    o.residuals.loo_residual_m = fs(rng);
    o.residuals.votes = std::array::from_fn(|_| rng.random());
    o.events.mode_changed = rng.random();
    o.events.previous_mode = mode(rng);
    o.events.break_detected = opt(rng);
    o.events.plan_selected = rng.random();
    let cable = rng.random_range(0..MAX_CABLES);
    o.events.rejection = match rng.random_range(0..11) {
        0 => None,
        1 => Some(Rejection::Frame(check(rng))),
        2 => Some(Rejection::ConfigHash),
        3 => Some(Rejection::CableCount),
        4 => Some(Rejection::NonFinite { cable }),
        5 => Some(Rejection::OutOfRange { cable }),
        6 => Some(Rejection::DuplicateOrOld),
        7 => Some(Rejection::TooOld),
        8 => Some(Rejection::TimeBackwards),
        _ => Some(Rejection::AngleJump { cable }),
    };
    o.events.selection = Selection {
        ellipse: match rng.random_range(0..6) {
            0 => EllipseOutcome::NotRecorded,
            1 => EllipseOutcome::Absent,
            2 => EllipseOutcome::Answered(STATUSES[rng.random_range(0..7)]),
            3 => EllipseOutcome::FeasibleWithoutPlan,
            4 => EllipseOutcome::NotTried,
            _ => EllipseOutcome::NotApplicable,
        },
        linear: [
            LinearOutcome::NotRecorded,
            LinearOutcome::NotTried,
            LinearOutcome::Absent,
            LinearOutcome::Selected,
            LinearOutcome::NotApplicable,
            LinearOutcome::Refused(supervisor::output::LinearRefusal::LeavesBox),
            LinearOutcome::Refused(supervisor::output::LinearRefusal::NoRestWithinHorizon),
            LinearOutcome::Refused(supervisor::output::LinearRefusal::StateRejected),
            LinearOutcome::Refused(supervisor::output::LinearRefusal::TooFast),
        ][rng.random_range(0..9)],
        rigid: [
            RigidOutcome::NotRecorded,
            RigidOutcome::BrakeHoldAtStop,
            RigidOutcome::BrakeHoldAtCandidate,
            RigidOutcome::BrakeHoldAtSearched,
            RigidOutcome::NoHoldPose,
            RigidOutcome::TooFewCables,
        ][rng.random_range(0..6)],
    };
    let c = &mut o.counters;
    (
        c.cycles,
        c.invalid_samples,
        c.late_samples,
        c.gaps,
        c.duplicates,
    ) = (u(rng), u(rng), u(rng), u(rng), u(rng));
    (
        c.missed_samples,
        c.session_changes,
        c.commands_sent,
        c.deadline_misses,
    ) = (u(rng), u(rng), u(rng), u(rng));
    c.publish_failures = u(rng);
    c.wrench_clamps = u(rng);
    o.reference_m = fs(rng);
    CycleRecord {
        now_ns: u(rng),
        input,
        output: o,
    }
}

/// Bit-level equality: `Debug` of a record with every float replaced by its bit pattern
/// (`{:?}` of f64 prints `NaN` for every payload, so compare bits separately).
fn same_bits(a: &CycleRecord, b: &CycleRecord) -> bool {
    fn floats(r: &CycleRecord) -> Vec<u64> {
        let mut v = Vec::new();
        let mut put = |xs: &[f64]| v.extend(xs.iter().map(|x| x.to_bits()));
        if let Some((s, _)) = &r.input.sample {
            put(&s.angle_rad);
            put(&s.rate_rad_s);
            put(&s.tension_n);
            put(&s.torque_nm);
        }
        let o = &r.output;
        put(&o.command.tension_n);
        put(&o.command.torque_nm);
        put(&o.status.readiness.hold_margin);
        put(&o.status.readiness.vf_max_m_s);
        if let Some(a) = &o.status.actuator_fault {
            put(&[a.factor, a.bias_nm]);
        }
        put(&o.estimate.position_m);
        put(&o.estimate.velocity_m_s);
        put(&o.estimate.orientation_rad);
        put(&o.estimate.angular_rate_rad_s);
        put(&[o.estimate.fk_residual_m]);
        put(&o.residuals.tension_est_n);
        put(&o.residuals.rate_residual_m_s);
        put(&o.residuals.loo_residual_m);
        put(&o.reference_m);
        v
    }
    // with every float zeroed, the derived PartialEq compares all other fields
    fn zeroed(r: &CycleRecord) -> CycleRecord {
        let mut z = *r;
        if let Some((s, _)) = &mut z.input.sample {
            s.angle_rad = [0.0; MAX_CABLES];
            s.rate_rad_s = [0.0; MAX_CABLES];
            s.tension_n = [0.0; MAX_CABLES];
            s.torque_nm = [0.0; MAX_CABLES];
        }
        let o = &mut z.output;
        o.command.tension_n = [0.0; MAX_CABLES];
        o.command.torque_nm = [0.0; MAX_CABLES];
        o.status.readiness.hold_margin = [0.0; MAX_CABLES];
        o.status.readiness.vf_max_m_s = [0.0; MAX_CABLES];
        if let Some(a) = &mut o.status.actuator_fault {
            a.factor = 0.0;
            a.bias_nm = 0.0;
        }
        o.estimate.position_m = [0.0; 3];
        o.estimate.velocity_m_s = [0.0; 3];
        o.estimate.orientation_rad = [0.0; 3];
        o.estimate.angular_rate_rad_s = [0.0; 3];
        o.estimate.fk_residual_m = 0.0;
        o.residuals.tension_est_n = [0.0; MAX_CABLES];
        o.residuals.rate_residual_m_s = [0.0; MAX_CABLES];
        o.residuals.loo_residual_m = [0.0; MAX_CABLES];
        o.reference_m = [0.0; 3];
        z
    }
    floats(a) == floats(b) && zeroed(a) == zeroed(b)
}

#[test]
fn random_records_round_trip_bit_for_bit() {
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let mut buf = [0u8; cdpr_wire::RECORD_PAYLOAD_BYTES];
    let mut nan_payloads = 0;
    for k in 0..5000 {
        let r = record(&mut rng);
        buf.fill(0xA5);
        let n = encode(&r, &mut buf);
        assert_eq!(n, CYCLE_RECORD_BYTES);
        // nothing written past the record
        assert!(buf[n..].iter().all(|&b| b == 0xA5), "record {k}");
        let back = decode(&buf[..n]).unwrap();
        assert!(same_bits(&r, &back), "record {k}:\n{r:?}\n{back:?}");
        nan_payloads += usize::from(
            r.input
                .sample
                .is_some_and(|(s, _)| s.angle_rad.iter().any(|x| x.is_nan())),
        );
    }
    assert!(
        nan_payloads > 1000,
        "the generator produced NaN payloads ({nan_payloads})"
    );
}

#[test]
fn encoded_size_is_the_field_sum() {
    // counted by hand from the module doc: u64 per integer / usize, 1 byte per bool and enum
    // tag (+ u64 payload for Mode, Option<usize>, a rejection's cable), f64 bit patterns
    let m = MAX_CABLES;
    let sample = 5 * 8 + 4 * 8 * m;
    let input = 1 + sample + 3;
    let command = 1 + 8 + 8 + 2 * 8 * m;
    // (+ the actuator fault: present flag, cable, class tag, factor, bias, declared seq,
    // classified-seq flag and value)
    let status = 9 + 9 + 1 + (8 + m + 2 * 8 * m + 1) + 1 + 1 + (1 + 8 + 1 + 8 + 8 + 8 + 1 + 8);
    let estimate = 1 + 4 * 3 * 8 + 8;
    let residuals = 8 + 3 * 8 * m + 4 * m;
    let events = 1 + 9 + 9 + 1 + 10 + 4;
    let counters = 11 * 8;
    let total = 2 + 8 + input + command + status + estimate + residuals + events + counters + 24;
    assert_eq!(CYCLE_RECORD_BYTES, total);
    assert_eq!(total, 1519);
}

#[test]
fn an_undefined_code_names_its_field_and_offset() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let r = record(&mut rng);
    let mut buf = [0u8; cdpr_wire::RECORD_PAYLOAD_BYTES];
    let n = encode(&r, &mut buf);
    // byte 10: the input's "has sample" flag (after the 2-byte version and now_ns)
    let mut bad = buf;
    bad[10] = 2;
    assert_eq!(
        decode(&bad[..n]),
        Err(DecodeError::Code {
            field: "input.sample",
            code: 2,
            offset: 10
        })
    );
    // the command mode follows the 428-byte input
    let mut bad = buf;
    bad[10 + 428] = 4;
    assert_eq!(
        decode(&bad[..n]),
        Err(DecodeError::Code {
            field: "command.mode",
            code: 4,
            offset: 438
        })
    );
    let mut bad = buf;
    bad[0] = 9;
    assert_eq!(
        decode(&bad[..n]),
        Err(DecodeError::Version {
            got: 9,
            expected: cdpr_guard::recorder::binary::ENCODING_VERSION
        })
    );
    assert_eq!(
        decode(&buf[..n - 1]),
        Err(DecodeError::Length {
            got: n - 1,
            expected: n
        })
    );
}

#[test]
fn corrupted_bytes_never_panic_the_decoder() {
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    let mut buf = [0u8; cdpr_wire::RECORD_PAYLOAD_BYTES];
    let (mut ok, mut err) = (0, 0);
    for _ in 0..20_000 {
        let r = record(&mut rng);
        let n = encode(&r, &mut buf);
        for _ in 0..rng.random_range(1..8) {
            let i = rng.random_range(2..n);
            buf[i] = rng.random();
        }
        match decode(&buf[..n]) {
            Ok(_) => ok += 1,
            Err(DecodeError::Code { offset, .. }) => {
                assert!(offset < n);
                err += 1;
            }
            Err(e) => panic!("unexpected {e:?}"),
        }
    }
    assert!(ok > 0 && err > 0, "both outcomes exercised ({ok} / {err})");
}

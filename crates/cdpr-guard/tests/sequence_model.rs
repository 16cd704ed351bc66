//! SUP-REQ-005 (issue 8: "property / state-machine tests of sequence handling against a
//! reference model"): random transport streams built from a real drive simulation (drops,
//! duplicates, late (reordered) frames, bit flips, a wrong config hash, empty cycles) are fed
//! through the core, and every cycle's verdict (accepted, or the rejection reason) and the
//! counters (`duplicates`, `gaps`, `invalid_samples`) are compared with a small reference
//! model of the sequence rules written from `docs/ipc.md`:
//! - a frame whose CRC fails or whose config hash differs is invalid, whatever its sequence
//!   number, and does not move the sequence state;
//! - the first valid frame is accepted;
//! - a valid frame with a sequence number not above the last accepted one is a duplicate / old
//!   frame: ignored and counted;
//! - a valid frame above it is accepted and the skipped numbers are counted as gaps.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use cdpr_drive_sim::{DriveSim, Publish, Scenario};
use cdpr_guard::wire::decode_sample;
use cdpr_wire::{EncoderSample, Frame};
use proptest::prelude::*;
use supervisor::validate::Rejection;
use supervisor::{
    CycleInput, CycleOutput, OperatorRequest, RecoveryPlanners, Supervisor, SupervisorConfig,
};

/// One transport event of a cycle.
#[derive(Debug, Clone, Copy)]
enum Op {
    /// The next frame of the drive.
    Next,
    /// The drive's next `k` frames are lost, the one after arrives.
    Drop(u64),
    /// The last delivered frame again.
    Duplicate,
    /// A frame from `k` frames before the newest one published (a late, reordered frame).
    Late(u64),
    /// The next frame with one payload bit flipped (CRC no longer matches).
    BitFlip(u32),
    /// The next frame re-sealed with another robot's config hash.
    WrongHash,
    /// No frame this cycle.
    Empty,
}

fn op() -> impl Strategy<Value = Op> {
    prop_oneof![
        8 => Just(Op::Next),
        2 => (1u64..6).prop_map(Op::Drop),
        1 => Just(Op::Duplicate),
        1 => (1u64..8).prop_map(Op::Late),
        1 => (0u32..64).prop_map(Op::BitFlip),
        1 => Just(Op::WrongHash),
        1 => Just(Op::Empty),
    ]
}

/// What the reference model expects of one delivered frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Verdict {
    Accepted,
    Invalid,
    DuplicateOrOld,
}

#[derive(Default, Debug)]
struct Reference {
    last_seq: Option<u64>,
    duplicates: u64,
    gaps: u64,
    invalid: u64,
}

impl Reference {
    fn deliver(&mut self, seq: u64, valid: bool) -> Verdict {
        if !valid {
            self.invalid += 1;
            return Verdict::Invalid;
        }
        match self.last_seq {
            Some(last) if seq <= last => {
                self.duplicates += 1;
                Verdict::DuplicateOrOld
            }
            Some(last) => {
                self.gaps += seq - last - 1;
                self.last_seq = Some(seq);
                Verdict::Accepted
            }
            None => {
                self.last_seq = Some(seq);
                Verdict::Accepted
            }
        }
    }
}

/// The drive's frames for `n` cycles of a nominal flight (no guard commands).
fn frames(n: usize) -> (Vec<EncoderSample>, cdpr_model::Robot) {
    let p = format!(
        "{}/../../configs/scenarios/rel_flight.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let sc = Scenario::from_toml_path(p).unwrap();
    let robot = cdpr_model::Robot::from_toml_path(&sc.robot_path).unwrap();
    let mut sim = DriveSim::new(&robot, &sc, sc.seed).unwrap();
    let mut out = Vec::with_capacity(n);
    let mut f = EncoderSample::ZERO;
    while out.len() < n {
        let rep = sim.step(None, &mut f);
        if rep.publish != Publish::Skip {
            out.push(f);
        }
    }
    (out, robot)
}

fn run(ops: &[Op], all: &[EncoderSample], robot: &cdpr_model::Robot) -> Result<(), TestCaseError> {
    let (_, safe) = supervisor::model::params_from_robot(robot).unwrap();
    let mut sup = Supervisor::new(
        robot,
        SupervisorConfig::default(),
        &safe,
        RecoveryPlanners::from_robot(robot),
    )
    .unwrap();
    let mut out = CycleOutput::default();
    let mut model = Reference::default();
    // next frame index the drive will publish; the last valid frame delivered (a duplicate
    // re-delivers it)
    let (mut next, mut last): (usize, Option<EncoderSample>) = (0, None);
    let mut now_ns = 0u64;
    for (k, op) in ops.iter().enumerate() {
        let frame = match *op {
            Op::Next => {
                next += 1;
                Some(all[next - 1])
            }
            Op::Drop(n) => {
                next += n as usize + 1;
                Some(all[next - 1])
            }
            Op::Duplicate => last,
            Op::Late(n) => next.checked_sub(1 + n as usize).map(|i| all[i]),
            Op::BitFlip(bit) => {
                next += 1;
                let mut f = all[next - 1];
                f.angle_rad[0] = f64::from_bits(f.angle_rad[0].to_bits() ^ (1u64 << bit));
                Some(f)
            }
            Op::WrongHash => {
                next += 1;
                let mut f = all[next - 1];
                f.header.config_hash ^= 0x5a5a;
                f.seal();
                Some(f)
            }
            Op::Empty => None,
        };
        // the cycle runs just after the newest frame the drive has published (a late or
        // duplicated frame is 1-8 periods old: inside the 50 ms freshness window)
        if next > 0 {
            now_ns = now_ns.max(all[next - 1].header.t_mono_ns + 300_000);
        }
        let mut input = CycleInput {
            drive_alive: true,
            request: if k == 0 {
                OperatorRequest::Arm
            } else {
                OperatorRequest::None
            },
            ..CycleInput::EMPTY
        };
        let expect = frame.map(|f| {
            let (s, chk) = decode_sample(&f);
            input.sample = Some((s, chk));
            let valid = matches!(*op, Op::Next | Op::Drop(_) | Op::Duplicate | Op::Late(_));
            model.deliver(f.header.seq, valid)
        });
        sup.step(&input, now_ns, &mut out);
        let got = out.events.rejection;
        match expect {
            None => prop_assert!(
                got.is_none(),
                "cycle {k}: rejection {got:?} without a frame"
            ),
            Some(Verdict::Accepted) => {
                prop_assert!(
                    got.is_none(),
                    "cycle {k} {op:?}: expected accepted, got {got:?}"
                )
            }
            Some(Verdict::DuplicateOrOld) => {
                prop_assert_eq!(got, Some(Rejection::DuplicateOrOld), "cycle {} {:?}", k, op)
            }
            Some(Verdict::Invalid) => prop_assert!(
                matches!(got, Some(Rejection::Frame(_) | Rejection::ConfigHash)),
                "cycle {k} {op:?}: expected invalid, got {got:?}"
            ),
        }
        let c = out.counters;
        prop_assert_eq!(
            c.duplicates,
            model.duplicates,
            "duplicates after cycle {}",
            k
        );
        prop_assert_eq!(c.gaps, model.gaps, "gaps after cycle {}", k);
        prop_assert_eq!(
            c.invalid_samples,
            model.invalid,
            "invalid after cycle {}",
            k
        );
        prop_assert_eq!(c.late_samples, 0, "late after cycle {}", k);
        if let Some(f) = frame
            && matches!(*op, Op::Next | Op::Drop(_))
        {
            last = Some(f);
        }
    }
    Ok(())
}

/// A frame of this robot whose CRC holds.
fn frame_is_valid(f: &EncoderSample, robot: &cdpr_model::Robot) -> bool {
    f.validate().is_ok() && f.header.config_hash == robot.config_hash()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    #[test]
    fn core_sequence_handling_matches_the_reference_model(
        ops in proptest::collection::vec(op(), 20..300)
    ) {
        // enough frames for the worst case (every op a Drop(5))
        let (all, robot) = frames(ops.len() * 6 + 8);
        prop_assert!(all.iter().all(|f| frame_is_valid(f, &robot)));
        run(&ops, &all, &robot)?;
    }
}

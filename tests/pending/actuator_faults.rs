//! PENDING (belongs in crates/cdpr-guard/tests/, next to counting_alloc): fails today, the
//! monitor is off (`supervisor::actuator::ENABLED`), and with it on the torque bias is not
//! named (see tests/pending/README.md).
//!
//! Actuator faults that are not cuts (`supervisor::actuator`), against the drive simulator as
//! the oracle: a mismatched plant (`cdpr_drive_sim::Mismatch` drawn from the default ranges)
//! flies the prototype's scenario flight, the simulator injects a loss of effectiveness
//! (`slip_cable`) or a motor torque bias (`torque_bias`) mid-flight, and the guard core in
//! lockstep (encoders and reported motor torques only) must name the faulted cable soon after
//! the onset, stay in `Monitor` with the alarm raised, decide the injected class and estimate
//! its size; a fault-free flight of the same plant names nothing. The per-cycle step, the
//! actuator monitor included, allocates nothing.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use cdpr_drive_sim::{DriveSim, Fault, FaultKind, Mismatch, MismatchRanges, Publish, Scenario};
use cdpr_guard::wire::{decode_sample, encode_command};
use cdpr_model::kinematics::Kinematics;
use cdpr_model::tension::static_equilibrium;
use cdpr_wire::{EncoderSample, TensionCommand};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use supervisor::{
    ActuatorFault, ActuatorFaultClass, CycleInput, CycleOutput, Mode, OperatorRequest,
    RecoveryPlanners, Supervisor, SupervisorConfig,
};

mod counting_alloc;
use counting_alloc::allocs;

const FAULT_AT_S: f64 = 1.1;

struct Flight {
    /// First actuator fault reported and the sequence number of its sample.
    first: Option<(ActuatorFault, u64)>,
    /// The last reported fault (class decided later).
    last: Option<ActuatorFault>,
    onset_seq: Option<u64>,
    end_mode: Mode,
    alarm_after_naming: bool,
    allocs_in_step: u64,
}

fn fly(kind: Option<FaultKind>, mismatch_seed: u64) -> Flight {
    let p = format!(
        "{}/../../configs/scenarios/prototype_2dof_break.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let mut sc = Scenario::from_toml_path(&p).unwrap();
    let robot_path = sc.robot_path.clone();
    let robot = cdpr_model::Robot::from_toml_path(&robot_path).unwrap();
    let toml = std::fs::read_to_string(&robot_path).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(mismatch_seed);
    let m = Mismatch::draw(&robot, &MismatchRanges::default(), &mut rng).unwrap();
    let plant = m.plant_robot(&toml, robot.name()).unwrap();
    sc.faults = kind
        .map(|kind| {
            vec![Fault {
                at_s: FAULT_AT_S,
                kind,
            }]
        })
        .unwrap_or_default();
    sc.expected_recovery = None;
    let (params, safe) = supervisor::model::params_from_robot(&robot).unwrap();
    let mut sim = DriveSim::with_mismatch(&robot, &plant, &sc, sc.seed, &m).unwrap();
    let mut sup = Supervisor::new(
        &robot,
        SupervisorConfig::default(),
        &safe,
        RecoveryPlanners::from_robot(&robot),
    )
    .unwrap();
    let mut out = CycleOutput::default();
    let mut frame = EncoderSample::ZERO;
    let mut cmd: Option<TensionCommand> = None;
    let mut f = Flight {
        first: None,
        last: None,
        onset_seq: None,
        end_mode: Mode::Disarmed,
        alarm_after_naming: true,
        allocs_in_step: 0,
    };
    for k in 0..(sc.duration_s * 1000.0) as u64 {
        let t_before = sim.t_s();
        let rep = sim.step(cmd.as_ref(), &mut frame);
        if f.onset_seq.is_none() && kind.is_some() && t_before + 1e-12 >= FAULT_AT_S {
            f.onset_seq = Some(frame.header.seq);
        }
        let (s, chk) = decode_sample(&frame);
        let mut input = if rep.publish == Publish::Skip {
            CycleInput::EMPTY
        } else {
            CycleInput::with_sample(s)
        };
        if let Some((_, c)) = input.sample.as_mut() {
            *c = chk;
        }
        if k == 10 {
            input.request = OperatorRequest::Arm;
        }
        let before = allocs();
        sup.step(&input, (rep.t_s * 1e9) as u64 + 200_000, &mut out);
        f.allocs_in_step += allocs() - before;
        if let Some(a) = out.status.actuator_fault {
            f.first.get_or_insert((a, s.seq));
            f.last = Some(a);
            f.alarm_after_naming &= out.status.alarm;
        }
        cmd = Some(encode_command(
            &out.command,
            1,
            k + 1,
            0,
            params.config_hash,
        ));
        if rep.done {
            break;
        }
    }
    f.end_mode = out.status.mode;
    f
}

/// Static motor torque of cable `i` at home on the nominal robot, N m.
fn static_torque_nm(i: usize) -> f64 {
    let p = format!(
        "{}/../../configs/robots/prototype_2dof.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let robot = cdpr_model::Robot::from_toml_path(p).unwrap();
    let mut ik = Kinematics::new(&robot);
    let eq = static_equilibrium(&robot, &mut ik, &robot.home_pose()[..robot.dof()]).unwrap();
    robot.cables()[i].drum_radius_m * eq.tension_n[i]
}

fn named_soon(f: &Flight, cable: usize) -> ActuatorFault {
    let (a, seq) = f.first.expect("an actuator fault was named");
    let onset = f.onset_seq.unwrap();
    assert!(seq >= onset, "named before the onset ({seq} < {onset})");
    assert_eq!(a.cable, cable, "the faulted cable is named");
    assert!(
        seq - onset <= 30,
        "named {} ms after the onset",
        seq + 1 - onset
    );
    // not a cut: the drive keeps control, the guard stays in Monitor with the alarm
    assert_eq!(f.end_mode, Mode::Monitor);
    assert!(f.alarm_after_naming, "the alarm stays raised");
    assert_eq!(f.allocs_in_step, 0, "the cycle allocated");
    f.last.unwrap()
}

#[test]
fn loss_of_effectiveness_is_named_classified_and_sized() {
    let k = 0.5;
    let f = fly(
        Some(FaultKind::SlipCable {
            cable: 1,
            factor: k,
        }),
        3,
    );
    let a = named_soon(&f, 1);
    assert_eq!(a.class, ActuatorFaultClass::Effectiveness, "{a:?}");
    assert!((a.factor - k).abs() < 0.15, "factor {} vs {k}", a.factor);
    assert!(a.classified_seq.is_some());
}

#[test]
fn positive_torque_bias_is_named_classified_and_sized() {
    let b = 0.25 * static_torque_nm(0);
    let f = fly(
        Some(FaultKind::TorqueBias {
            cable: 0,
            bias_nm: b,
        }),
        3,
    );
    let a = named_soon(&f, 0);
    assert_eq!(a.class, ActuatorFaultClass::Bias, "{a:?}");
    assert!(
        (a.bias_nm - b).abs() < 0.35 * b.abs(),
        "bias {} vs {b} N m",
        a.bias_nm
    );
}

#[test]
fn fault_free_flight_names_nothing() {
    for seed in [3, 4] {
        let f = fly(None, seed);
        assert!(f.first.is_none(), "seed {seed}: {:?}", f.first);
        assert_eq!(f.allocs_in_step, 0, "the cycle allocated");
    }
}

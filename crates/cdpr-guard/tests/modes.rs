//! Mode machine: latching and re-arm (SUP-REQ-011), dead drive (SUP-REQ-015), new session
//! during a recovery (SUP-REQ-005), on lockstep runs with the drive simulator.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use cdpr_drive_sim::{DriveSim, Publish, Scenario};
use cdpr_guard::wire::{decode_sample, encode_command};
use cdpr_wire::{EncoderSample, TensionCommand};
use supervisor::{
    CommandMode, CycleInput, CycleOutput, Mode, OperatorRequest, RecoveryPlanners, Supervisor,
    SupervisorConfig,
};

/// Runs a test body on a thread with a 64 MiB stack: a rig holds the supervisor core (its
/// fixed-capacity workspaces, rigid-body branch included, are several hundred kB) and some
/// tests clone it beside the rig, more than a test thread's default 2 MiB stack holds in the
/// optimised debug profile.
fn on_big_stack(body: fn()) {
    std::thread::Builder::new()
        .stack_size(64 << 20)
        .spawn(body)
        .unwrap()
        .join()
        .unwrap();
}

struct Rig {
    sim: DriveSim,
    sup: Supervisor,
    out: CycleOutput,
    frame: EncoderSample,
    cmd: Option<TensionCommand>,
    k: u64,
    hash: u64,
}

impl Rig {
    fn new(name: &str) -> Self {
        let p = format!(
            "{}/../../configs/scenarios/{name}.toml",
            env!("CARGO_MANIFEST_DIR")
        );
        let sc = Scenario::from_toml_path(p).unwrap();
        let robot = cdpr_model::Robot::from_toml_path(&sc.robot_path).unwrap();
        let (params, safe) = supervisor::model::params_from_robot(&robot).unwrap();
        Self {
            sim: DriveSim::new(&robot, &sc, sc.seed).unwrap(),
            sup: Supervisor::new(
                &robot,
                SupervisorConfig::default(),
                &safe,
                RecoveryPlanners::from_robot(&robot),
            )
            .unwrap(),
            out: CycleOutput::default(),
            frame: EncoderSample::ZERO,
            cmd: None,
            k: 0,
            hash: params.config_hash,
        }
    }

    fn cycle(&mut self, request: OperatorRequest, drive_alive: bool) -> Mode {
        let rep = self.sim.step(self.cmd.as_ref(), &mut self.frame);
        let (s, chk) = decode_sample(&self.frame);
        let mut input = if rep.publish == Publish::Skip {
            CycleInput::EMPTY
        } else {
            CycleInput::with_sample(s)
        };
        if let Some((_, c)) = input.sample.as_mut() {
            *c = chk;
        }
        input.request = request;
        input.drive_alive = drive_alive;
        self.sup
            .step(&input, (rep.t_s * 1e9) as u64 + 200_000, &mut self.out);
        self.k += 1;
        self.cmd = Some(encode_command(&self.out.command, 1, self.k, 0, self.hash));
        self.sup.mode()
    }

    fn run_until(&mut self, pred: impl Fn(Mode) -> bool, max: u64) -> Mode {
        for _ in 0..max {
            let m = self.cycle(OperatorRequest::None, true);
            if pred(m) {
                return m;
            }
        }
        self.sup.mode()
    }
}

#[test]
fn hold_is_latched_and_rearm_never_starts_motion() {
    on_big_stack(hold_is_latched_and_rearm_never_starts_motion_body);
}

fn hold_is_latched_and_rearm_never_starts_motion_body() {
    let mut r = Rig::new("planar_square_linear");
    for _ in 0..10 {
        r.cycle(OperatorRequest::None, true);
    }
    assert_eq!(r.cycle(OperatorRequest::Arm, true), Mode::Monitor);
    let m = r.run_until(|m| matches!(m, Mode::Hold(_)), 5000);
    assert_eq!(m, Mode::Hold(1));
    // Arm in Hold does nothing
    assert_eq!(r.cycle(OperatorRequest::Arm, true), Mode::Hold(1));
    // Rearm: Disarmed, but the command keeps holding at the current point
    let p_before = r.out.estimate.position_m;
    assert_eq!(r.cycle(OperatorRequest::Rearm, true), Mode::Disarmed);
    assert_eq!(r.out.command.mode, CommandMode::Hold);
    for _ in 0..500 {
        assert_eq!(r.cycle(OperatorRequest::None, true), Mode::Disarmed);
        assert_eq!(r.out.command.mode, CommandMode::Hold);
    }
    let p_after = r.out.estimate.position_m;
    let moved = ((p_after[0] - p_before[0]).powi(2) + (p_after[1] - p_before[1]).powi(2)).sqrt();
    assert!(moved < 0.01, "platform moved {moved} m while disarmed");
    // Arm with a broken cable is refused: the latch stays
    assert_eq!(r.cycle(OperatorRequest::Arm, true), Mode::Disarmed);
    assert_eq!(r.out.command.mode, CommandMode::Hold);
}

#[test]
fn dead_drive_forces_safe_stop_and_arm_needs_a_fresh_sample() {
    on_big_stack(dead_drive_forces_safe_stop_and_arm_needs_a_fresh_sample_body);
}

fn dead_drive_forces_safe_stop_and_arm_needs_a_fresh_sample_body() {
    let mut r = Rig::new("planar_square_linear");
    // arming before any sample is refused
    let mut sup2 = r.sup.clone();
    let mut o = CycleOutput::default();
    sup2.step(
        &CycleInput {
            request: OperatorRequest::Arm,
            ..CycleInput::EMPTY
        },
        1,
        &mut o,
    );
    assert_eq!(sup2.mode(), Mode::Disarmed);
    for _ in 0..10 {
        r.cycle(OperatorRequest::None, true);
    }
    assert_eq!(r.cycle(OperatorRequest::Arm, true), Mode::Monitor);
    for _ in 0..100 {
        r.cycle(OperatorRequest::None, true);
    }
    assert_eq!(r.cycle(OperatorRequest::None, false), Mode::SafeStop);
    assert_eq!(r.out.command.mode, CommandMode::SafeStop);
    assert!(r.out.status.alarm);
    // still SafeStop while the drive stays dead, whatever is requested
    assert_eq!(r.cycle(OperatorRequest::Arm, false), Mode::SafeStop);
}

#[test]
fn new_session_during_recovery_stops() {
    on_big_stack(new_session_during_recovery_stops_body);
}

fn new_session_during_recovery_stops_body() {
    let mut r = Rig::new("planar_square_linear");
    for _ in 0..10 {
        r.cycle(OperatorRequest::None, true);
    }
    r.cycle(OperatorRequest::Arm, true);
    assert!(matches!(
        r.run_until(|m| matches!(m, Mode::Recovery(_)), 5000),
        Mode::Recovery(1)
    ));
    r.sim.set_session_id(0xDEAD_BEEF);
    assert_eq!(r.cycle(OperatorRequest::None, true), Mode::SafeStop);
    assert_eq!(r.sup.counters().session_changes, 1);
}

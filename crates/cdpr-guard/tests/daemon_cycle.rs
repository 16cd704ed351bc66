//! The daemon's per-cycle output ([`cdpr_guard::daemon::cycle::CycleEmitter`], the code the
//! daemon loop runs for every core step) on a simulated drive, with the published frames
//! captured by a test double of the iceoryx2 endpoint:
//!
//! - the new-session alarm (`ALARM_FOREIGN_SESSION`) across a drive restart and a re-arm
//!   (SUP-REQ-036): set from the first sample of the restarted drive, kept while Disarmed,
//!   cleared by the re-arm. Before the fix the daemon built a fresh `AlarmTracker` every
//!   cycle: the bit stayed set for good after the first restart.
//! - status `n_cables` is the robot's cable count in every mode (it was 1 while Disarmed).
//! - failed publishes are counted (`Counters::publish_failures`, in the cycle's output that
//!   the flight log records); before, the results were discarded.
//! - the stale-sample alarm bit is set once the watchdog expired (the daemon passed `false`).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::cell::{Cell, RefCell};

use cdpr_drive_sim::{DriveSim, Publish, Scenario};
use cdpr_guard::daemon::cycle::{CycleEmitter, CyclePorts};
use cdpr_guard::wire::decode_sample;
use cdpr_wire::{
    ALARM_FOREIGN_SESSION, ALARM_STALE_SAMPLES, EncoderSample, Frame, SupervisorMode,
    SupervisorStatus, TensionCommand,
};
use supervisor::{
    CycleInput, CycleOutput, OperatorRequest, RecoveryPlanners, Supervisor, SupervisorConfig,
};

/// Captures the frames; fails the command publish of the cycles listed in `fail_cmd_at`
/// (1-based frame sequence numbers) and counts what it refused.
#[derive(Default)]
struct Capture {
    statuses: RefCell<Vec<SupervisorStatus>>,
    commands: RefCell<Vec<TensionCommand>>,
    fail_cmd_at: Vec<u64>,
    fail_status_at: Vec<u64>,
    refused: Cell<u64>,
}

impl CyclePorts for Capture {
    type Error = ();
    fn publish_command(&self, cmd: &TensionCommand) -> Result<(), ()> {
        if self.fail_cmd_at.contains(&cmd.header.seq) {
            self.refused.set(self.refused.get() + 1);
            return Err(());
        }
        self.commands.borrow_mut().push(*cmd);
        Ok(())
    }
    fn publish_status(&self, status: &SupervisorStatus) -> Result<(), ()> {
        if self.fail_status_at.contains(&status.header.seq) {
            self.refused.set(self.refused.get() + 1);
            return Err(());
        }
        self.statuses.borrow_mut().push(*status);
        Ok(())
    }
}

const PERIOD_NS: u64 = 1_000_000;

struct Rig {
    robot: cdpr_model::Robot,
    sc: Scenario,
    sup: Supervisor,
    emit: CycleEmitter,
    out: CycleOutput,
    now_ns: u64,
    cmd: Option<TensionCommand>,
}

impl Rig {
    fn new() -> Self {
        let p = format!(
            "{}/../../configs/scenarios/rel_flight.toml",
            env!("CARGO_MANIFEST_DIR")
        );
        let sc = Scenario::from_toml_path(p).unwrap();
        let robot = cdpr_model::Robot::from_toml_path(&sc.robot_path).unwrap();
        let (_, safe) = supervisor::model::params_from_robot(&robot).unwrap();
        let sup = Supervisor::new(
            &robot,
            SupervisorConfig::default(),
            &safe,
            RecoveryPlanners::from_robot(&robot),
        )
        .unwrap();
        let emit = CycleEmitter::new(&sup, 0xC0DE);
        Self {
            robot,
            sc,
            sup,
            emit,
            out: CycleOutput::default(),
            now_ns: 5_000_000_000,
            cmd: None,
        }
    }

    fn drive(&self, session: u64) -> DriveSim {
        let mut d = DriveSim::new(&self.robot, &self.sc, self.sc.seed).unwrap();
        d.set_session_id(session);
        d
    }

    /// One cycle: the drive's sample (if `drive` is given) and an operator request.
    fn cycle(
        &mut self,
        drive: Option<&mut DriveSim>,
        request: OperatorRequest,
        ports: &Capture,
    ) -> Option<u64> {
        self.cycle_after(PERIOD_NS, drive, request, ports)
    }

    /// [`Self::cycle`] `dt_ns` after the previous one.
    fn cycle_after(
        &mut self,
        dt_ns: u64,
        drive: Option<&mut DriveSim>,
        request: OperatorRequest,
        ports: &Capture,
    ) -> Option<u64> {
        self.now_ns += dt_ns;
        let mut input = CycleInput {
            request,
            ..CycleInput::EMPTY
        };
        let mut session = None;
        if let Some(d) = drive {
            let mut frame = EncoderSample::ZERO;
            let rep = d.step_at(self.cmd.as_ref(), self.now_ns - 200_000, &mut frame);
            if rep.publish != Publish::Skip {
                let (s, chk) = decode_sample(&frame);
                input.sample = Some((s, chk));
                session = Some(s.session_id);
            }
        }
        self.emit
            .step(&mut self.sup, &input, self.now_ns, &mut self.out, ports);
        self.cmd = ports.commands.borrow().last().copied();
        session
    }
}

#[test]
fn new_session_alarm_latches_across_a_drive_restart_until_the_re_arm() {
    let mut rig = Rig::new();
    let ports = Capture::default();
    let mut d1 = rig.drive(0x1111);
    // per status: (frame seq, session of the sample fed in that cycle)
    let mut fed: Vec<Option<u64>> = Vec::new();
    for k in 0..400 {
        let req = if k == 20 {
            OperatorRequest::Arm
        } else {
            OperatorRequest::None
        };
        fed.push(rig.cycle(Some(&mut d1), req, &ports));
    }
    // the drive restarts: a new process, a new session, from the start of its flight
    let mut d2 = rig.drive(0x2222);
    for k in 0..800 {
        // the operator re-arms once the new drive has flown for a while
        let req = if k == 500 {
            OperatorRequest::Arm
        } else {
            OperatorRequest::None
        };
        fed.push(rig.cycle(Some(&mut d2), req, &ports));
    }
    let st = ports.statuses.borrow();
    assert_eq!(st.len(), fed.len());
    let monitor = SupervisorMode::Monitor as u32;
    let disarmed = SupervisorMode::Disarmed as u32;
    // the scenario went as planned: armed on the first drive, disarmed by the restart,
    // armed again by the operator
    let first_monitor = st.iter().position(|s| s.mode == monitor).unwrap();
    let restart = fed.iter().position(|s| *s == Some(0x2222)).unwrap();
    assert!(first_monitor < restart);
    assert_eq!(st[restart].mode, disarmed, "the restart disarms");
    let rearmed = (restart..st.len())
        .find(|&k| st[k].mode == monitor)
        .expect("re-armed on the new drive");
    assert!(rearmed >= 400 + 500);
    // reference: the bit is set from a cycle whose sample opened a session other than the
    // first one, until (excluding) the first Monitor cycle after it
    let mut sessions_seen: Vec<u64> = Vec::new();
    let mut latched = false;
    for (k, s) in st.iter().enumerate() {
        assert!(s.validate().is_ok(), "cycle {k}");
        let mut new_session = false;
        if let Some(id) = fed[k]
            && !sessions_seen.contains(&id)
        {
            new_session = !sessions_seen.is_empty();
            sessions_seen.push(id);
        }
        if new_session {
            latched = true;
        } else if s.mode == monitor {
            latched = false;
        }
        assert_eq!(
            s.alarm_flags & ALARM_FOREIGN_SESSION != 0,
            latched,
            "cycle {k} (restart at {restart}, re-armed at {rearmed}, mode {})",
            s.mode
        );
        // the robot's 4 cables in every mode (Disarmed included)
        assert_eq!(s.n_cables, 4, "cycle {k} mode {}", s.mode);
        assert!(s.check_robot(rig.robot.config_hash(), 4).is_ok());
    }
    // the latch was seen set while Disarmed and cleared after the re-arm
    assert!(st[restart..rearmed].iter().all(|s| s.mode != monitor));
    assert!(st[rearmed - 1].alarm_flags & ALARM_FOREIGN_SESSION != 0);
    assert!(
        st[rearmed..]
            .iter()
            .all(|s| s.alarm_flags & ALARM_FOREIGN_SESSION == 0)
    );
}

#[test]
fn failed_publishes_are_counted_and_the_stale_bit_follows_the_watchdog() {
    let mut rig = Rig::new();
    let ports = Capture {
        fail_cmd_at: vec![3, 50, 51, 300],
        fail_status_at: vec![51, 120],
        ..Capture::default()
    };
    let mut d = rig.drive(0x3333);
    let stale_cycles = u64::from(SupervisorConfig::default().stale_cycles);
    let mut seen_failures = Vec::new();
    for k in 0..200 {
        let req = if k == 20 {
            OperatorRequest::Arm
        } else {
            OperatorRequest::None
        };
        rig.cycle(Some(&mut d), req, &ports);
        seen_failures.push(rig.out.counters.publish_failures);
    }
    // the drive goes silent: the daemon steps the core on its ticks without a sample
    for _ in 0..(stale_cycles + 150) {
        rig.cycle(None, OperatorRequest::None, &ports);
        seen_failures.push(rig.out.counters.publish_failures);
    }
    // counted: every refused frame, in the cycle it was refused (the record of that cycle)
    let want: Vec<u64> = (1..=seen_failures.len() as u64)
        .map(|seq| {
            (ports.fail_cmd_at.iter().filter(|&&s| s <= seq).count()
                + ports.fail_status_at.iter().filter(|&&s| s <= seq).count()) as u64
        })
        .collect();
    assert_eq!(seen_failures, want);
    assert_eq!(rig.sup.counters().publish_failures, ports.refused.get());
    assert_eq!(ports.refused.get(), 6);
    // stale bit: clear while samples flow, set on every status once more than stale_cycles
    // periods passed without a sample (the watchdog's own definition), never before
    let st = ports.statuses.borrow();
    let seqs: Vec<u64> = st.iter().map(|s| s.header.seq).collect();
    for (s, seq) in st.iter().zip(&seqs) {
        let silent_periods = seq.saturating_sub(200);
        let stale = s.alarm_flags & ALARM_STALE_SAMPLES != 0;
        assert_eq!(
            stale,
            silent_periods > stale_cycles,
            "frame {seq}: {silent_periods} silent periods, mode {}",
            s.mode
        );
        if stale {
            assert_eq!(s.mode, SupervisorMode::SafeStop as u32);
        }
    }
}

#[test]
fn stale_watchdog_measures_the_gap_when_tick_steps_jitter() {
    // a loaded host: after the drive falls silent the daemon's empty steps come alternately
    // 0.6 ms late and on time (1.6 ms, 0.4 ms apart: one period on average). The watchdog
    // must expire after stale_cycles periods of real time, not earlier (rounding each step
    // to at least one period counted 3 periods per 2 ms)
    let mut rig = Rig::new();
    let ports = Capture::default();
    let mut d = rig.drive(0x4444);
    for k in 0..200 {
        let req = if k == 20 {
            OperatorRequest::Arm
        } else {
            OperatorRequest::None
        };
        rig.cycle(Some(&mut d), req, &ports);
    }
    assert_eq!(rig.sup.mode(), supervisor::Mode::Monitor);
    let last_sample_ns = rig.now_ns;
    let stale_ns = u64::from(SupervisorConfig::default().stale_cycles) * PERIOD_NS;
    let mut tripped = None;
    for k in 0..200u64 {
        let dt = if k % 2 == 0 { 1_600_000 } else { 400_000 };
        rig.cycle_after(dt, None, OperatorRequest::None, &ports);
        let st = *ports.statuses.borrow().last().unwrap();
        if st.mode == SupervisorMode::SafeStop as u32 {
            tripped = Some(rig.now_ns - last_sample_ns);
            assert!(st.alarm_flags & ALARM_STALE_SAMPLES != 0);
            break;
        }
    }
    let after_ns = tripped.expect("the silent drive trips the watchdog");
    println!(
        "tripped {:.1} ms after the last sample (stale after {:.1} ms)",
        after_ns as f64 * 1e-6,
        stale_ns as f64 * 1e-6
    );
    assert!(
        after_ns > stale_ns && after_ns <= stale_ns + 2 * PERIOD_NS,
        "tripped {after_ns} ns after the last sample"
    );
}

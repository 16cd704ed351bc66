//! DriveSim physics, encoder, watchdog, command handling and fault injection.

#![allow(clippy::unwrap_used, clippy::float_cmp)] // test helpers outside #[test] fns

use cdpr_drive_sim::{DriveSim, Publish, Scenario, trajectory::reference};
use cdpr_model::Robot;
use cdpr_wire::{
    CommandMode, DriveState, EncoderSample, Field, Frame, FrameHeader, FrameKind, TensionCommand,
    WireError,
};

fn root() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/scenarios")
}

fn load(name: &str) -> (Robot, Scenario) {
    let sc = Scenario::from_toml_path(root().join(format!("{name}.toml"))).unwrap();
    let robot = Robot::from_toml_path(&sc.robot_path).unwrap();
    (robot, sc)
}

fn run_until(sim: &mut DriveSim, t_s: f64, out: &mut EncoderSample) {
    while sim.t_s() < t_s - 1e-9 {
        sim.step(None, out);
    }
}

/// Every shipped scenario loads, its robot loads, and a simulator builds and steps.
#[test]
fn all_shipped_scenarios_build() {
    let mut n = 0;
    for e in std::fs::read_dir(root()).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            let sc = Scenario::from_toml_path(&p).unwrap();
            let robot = Robot::from_toml_path(&sc.robot_path).unwrap();
            let mut sim = DriveSim::new(&robot, &sc, sc.seed).unwrap();
            let mut s = EncoderSample::ZERO;
            sim.step(None, &mut s);
            assert_eq!(s.validate(), Ok(()), "{}", p.display());
            assert_eq!(s.check_robot(robot.config_hash(), robot.n_cables()), Ok(()));
            n += 1;
        }
    }
    assert!(n >= 7);
}

/// The nominal controller flies the trajectory (before any cut) within a few millimetres.
#[test]
fn nominal_flight_tracks_reference() {
    let (robot, mut sc) = load("planar_square_linear");
    sc.faults.clear();
    let mut sim = DriveSim::new(&robot, &sc, 2).unwrap();
    let mut s = EncoderSample::ZERO;
    let mut worst: f64 = 0.0;
    while sim.t_s() < 3.0 {
        let rep = sim.step(None, &mut s);
        let r = reference(&sc.waypoints, rep.t_s);
        let p = sim.truth().position_in_world_m;
        worst = worst.max(((p[0] - r.p[0]).powi(2) + (p[1] - r.p[1]).powi(2)).sqrt());
    }
    assert!(worst < 5e-3, "tracking error {worst} m");
    let end = sc.waypoints[1].position_in_world_m;
    let p = sim.truth().position_in_world_m;
    assert!((p[0] - end[0]).abs() < 1e-3 && (p[1] - end[1]).abs() < 1e-3);
}

/// Encoder angles are whole counts and, without noise, within half a count of the truth.
#[test]
fn encoder_quantisation() {
    let (robot, mut sc) = load("planar_square_linear");
    sc.encoder.angle_noise_counts = 0.0;
    let mut sim = DriveSim::new(&robot, &sc, 3).unwrap();
    let mut s = EncoderSample::ZERO;
    run_until(&mut sim, 1.0, &mut s);
    for (i, c) in robot.cables().iter().enumerate() {
        let q = 2.0 * std::f64::consts::PI / f64::from(c.encoder_counts_per_rev);
        let counts = s.angle_rad[i] / q;
        assert!((counts - counts.round()).abs() < 1e-6);
        let truth = sim.plant().state().beta_rad[i];
        assert!((s.angle_rad[i] - truth).abs() <= 0.5 * q + 1e-12);
    }
}

/// After a cut the cable carries no tension and its winch obeys the pulley equation with no
/// cable load (thesis 2.10 with tau = 0): I beta_dd = T - C beta_d, solved exactly over the
/// cycle's constant torque: w1 = T/C + (w0 - T/C) exp(-C dt / I).
#[test]
fn cut_cable_unloads_and_winch_accelerates() {
    let (robot, sc) = load("stadium_camera_ellipse");
    let (cable, at_s) = sc.first_cut().unwrap();
    let mut sim = DriveSim::new(&robot, &sc, 4).unwrap();
    let mut s = EncoderSample::ZERO;
    run_until(&mut sim, at_s + 0.1, &mut s);
    assert_eq!(sim.truth().tension_n[cable], 0.0);
    assert_eq!(sim.truth().cuts.len(), 1);
    assert_eq!(sim.truth().cuts[0].cable, cable);
    let c = &robot.cables()[cable];
    let w0 = sim.plant().state().beta_rate_rad_s[cable];
    sim.step(None, &mut s);
    let st = sim.plant().state();
    let torque = st.motor_torque_nm[cable];
    let dt = sc.period_s;
    let (inertia, damp) = (c.winch_inertia_kg_m2, c.winch_damping_nm_s_per_rad);
    let predicted = torque / damp + (w0 - torque / damp) * (-damp * dt / inertia).exp();
    let w1 = st.beta_rate_rad_s[cable];
    assert!(
        (w1 - predicted).abs() < 1e-9 * (1.0 + w1.abs()),
        "{w1} vs {predicted}"
    );
    assert!(
        torque > 0.0 && w1 > w0,
        "the unloaded winch reels in faster"
    );
    // the other cables still pull
    for i in (0..robot.n_cables()).filter(|&i| i != cable) {
        assert!(sim.truth().tension_n[i] > 0.0);
    }
}

fn command_for(
    sim: &DriveSim,
    robot: &Robot,
    s: &EncoderSample,
    mode: CommandMode,
    seq: u64,
) -> TensionCommand {
    let mut c = TensionCommand::ZERO;
    c.header = FrameHeader::new(FrameKind::TensionCommand, 77, seq, 0, robot.config_hash());
    c.mode = mode as u32;
    c.n_cables = robot.n_cables() as u32;
    c.answers_seq = s.header.seq;
    let st = sim.plant().state();
    for i in 0..robot.n_cables() {
        c.tension_n[i] = st.tension_n[i];
        c.torque_nm[i] = st.motor_torque_nm[i];
    }
    c.seal();
    c
}

/// Following the guard (in `Hold` and in `Recovery`), then silence: the watchdog engages the
/// local stop after T_cmd, measured from the last valid command (never earlier, at most one
/// cycle later); the brakes stop the drums (within 5 mm of cable) and then hold them (within
/// 0.05 mm of cable from 0.1 s on, rates decaying to zero), and the platform comes to rest; later commands cannot
/// release it. A repeated (not newer) command does not keep the drive alive.
#[test]
fn watchdog_local_stop_after_command_timeout() {
    for mode in [CommandMode::Hold, CommandMode::Recovery] {
        let (robot, mut sc) = load("planar_square_linear");
        sc.faults.clear();
        let mut sim = DriveSim::new(&robot, &sc, 5).unwrap();
        let mut s = EncoderSample::ZERO;
        run_until(&mut sim, 1.0, &mut s); // in flight
        let mut last = command_for(&sim, &robot, &s, mode, 1);
        for k in 0..10 {
            last = command_for(&sim, &robot, &s, mode, k + 1);
            sim.step(Some(&last), &mut s);
        }
        assert_eq!(sim.drive_state(), DriveState::FollowingGuard);
        let last_cmd_t = sim.truth().last_valid_command_at_s.unwrap();
        // the guard hangs, re-sending its last frame: not a new command
        while sim.drive_state() != DriveState::LocalStop && sim.t_s() < 2.0 {
            sim.step(Some(&last), &mut s);
        }
        assert!(sim.truth().commands_repeated > 0);
        let tripped = sim.truth().watchdog_tripped_at_s.unwrap();
        let waited = tripped - last_cmd_t;
        let t_cmd = sc.drive.command_timeout_s;
        assert!(
            waited > t_cmd && waited <= t_cmd + sc.period_s + 1e-9,
            "{mode:?}: time to local stop {waited} s, T_cmd {t_cmd} s"
        );
        assert_eq!(sim.truth().local_stop_at_s, Some(tripped));
        sim.step(None, &mut s);
        assert_eq!(s.drive_state(), Ok(DriveState::LocalStop));
        assert!(sim.plant().state().braked);
        // the brakes stop the drums within 0.1 s, then hold them
        let engaged = sim.plant().state().beta_rad;
        run_until(&mut sim, tripped + 0.1, &mut s);
        let lock = sim.plant().state().beta_rad;
        let stopping: f64 = robot
            .cables()
            .iter()
            .enumerate()
            .map(|(i, c)| (lock[i] - engaged[i]).abs() * c.drum_radius_m)
            .fold(0.0, f64::max);
        assert!(
            stopping < 5e-3,
            "{mode:?}: stopping travel {stopping} m of cable"
        );
        let mut worst: f64 = 0.0;
        while sim.t_s() < tripped + 1.0 {
            sim.step(None, &mut s);
            let st = sim.plant().state();
            for (i, c) in robot.cables().iter().enumerate() {
                worst = worst.max((st.beta_rad[i] - lock[i]).abs() * c.drum_radius_m);
                assert_eq!(st.motor_torque_nm[i], 0.0, "motors off");
            }
        }
        assert!(worst < 5e-5, "{mode:?}: drums moved {worst} m of cable");
        let st = sim.plant().state();
        for (i, c) in robot.cables().iter().enumerate() {
            assert!(st.beta_rate_rad_s[i].abs() * c.drum_radius_m < 1e-4);
        }
        let v = st.velocity_in_world_m_s;
        assert!(
            (v[0] * v[0] + v[1] * v[1]).sqrt() < 1e-3,
            "platform at rest: {v:?}"
        );
        let c = command_for(&sim, &robot, &s, CommandMode::Recovery, 99);
        sim.step(Some(&c), &mut s);
        assert_eq!(sim.drive_state(), DriveState::LocalStop);
    }
}

/// Corrupt, foreign, non-finite and stale commands are rejected and counted; `SafeStop`
/// engages the local stop at once.
#[test]
fn command_validation_at_the_drive() {
    let (robot, mut sc) = load("planar_square_linear");
    sc.faults.clear();
    let mut sim = DriveSim::new(&robot, &sc, 6).unwrap();
    let mut s = EncoderSample::ZERO;
    run_until(&mut sim, 0.2, &mut s);
    let mut bad_crc = command_for(&sim, &robot, &s, CommandMode::Recovery, 1);
    bad_crc.torque_nm[0] += 1.0;
    let mut foreign = command_for(&sim, &robot, &s, CommandMode::Recovery, 2);
    foreign.header.config_hash ^= 1;
    foreign.seal();
    let mut nan = command_for(&sim, &robot, &s, CommandMode::Recovery, 3);
    nan.tension_n[1] = f64::NAN;
    nan.seal();
    assert_eq!(
        nan.validate(),
        Err(WireError::NonFinite {
            field: Field::TensionN,
            cable: 1
        })
    );
    for c in [bad_crc, foreign, nan] {
        sim.step(Some(&c), &mut s);
    }
    assert_eq!(sim.truth().commands_invalid, 3);
    let stale = command_for(&sim, &robot, &s, CommandMode::Recovery, 4);
    run_until(&mut sim, 0.2 + 0.1, &mut s);
    sim.step(Some(&stale), &mut s);
    assert_eq!(sim.truth().commands_stale, 1);
    assert_eq!(sim.drive_state(), DriveState::Nominal);
    let stop = command_for(&sim, &robot, &s, CommandMode::SafeStop, 5);
    sim.step(Some(&stop), &mut s);
    assert_eq!(sim.drive_state(), DriveState::LocalStop);
    assert_eq!(sim.truth().commands_valid, 1);
}

/// Drop leaves a sequence gap, duplicate asks to send twice, bit flips break the CRC, a
/// wrong hash fails the robot check, a new session restarts the sequence.
#[test]
fn sequence_faults() {
    let (robot, sc) = load("fault_duplicate_gap");
    let mut sim = DriveSim::new(&robot, &sc, 7).unwrap();
    let mut s = EncoderSample::ZERO;
    let (mut dups, mut skipped, mut crc, mut hash) = (0, 0, 0, 0);
    let mut last_seq = 0;
    let mut gaps = 0;
    let first_session = sim.session_id();
    let mut new_session_seen = false;
    while sim.t_s() < sc.duration_s - 1e-9 {
        let rep = sim.step(None, &mut s);
        match rep.publish {
            Publish::Skip => {
                skipped += 1;
                continue;
            }
            Publish::SendTwice => dups += 1,
            Publish::Send => {}
        }
        match s.validate() {
            Err(WireError::Crc { .. }) => crc += 1,
            Err(e) => panic!("unexpected {e}"),
            Ok(()) => {}
        }
        if s.check_robot(robot.config_hash(), robot.n_cables())
            .is_err()
        {
            hash += 1;
        }
        if s.header.session_id != first_session {
            if !new_session_seen {
                assert_eq!(s.header.seq, 1);
                new_session_seen = true;
            }
        } else if s.header.seq != last_seq + 1 {
            gaps += s.header.seq - last_seq - 1;
        }
        last_seq = s.header.seq;
    }
    assert_eq!((dups, skipped, crc, hash, gaps), (3, 5, 2, 2, 5));
    assert!(new_session_seen);
}

/// A stall withholds samples for its duration without consuming sequence numbers.
#[test]
fn stall_and_exit_faults() {
    let (robot, sc) = load("fault_stall");
    let mut sim = DriveSim::new(&robot, &sc, 8).unwrap();
    let mut s = EncoderSample::ZERO;
    let mut skipped = 0;
    let mut last = 0;
    while sim.t_s() < sc.duration_s - 1e-9 {
        if sim.step(None, &mut s).publish == Publish::Skip {
            skipped += 1;
        } else {
            assert_eq!(s.header.seq, last + 1);
            last = s.header.seq;
        }
    }
    assert_eq!(skipped, 5 + 300);

    let (robot, sc) = load("fault_drive_exit");
    let mut sim = DriveSim::new(&robot, &sc, 9).unwrap();
    let exit = loop {
        let rep = sim.step(None, &mut s);
        if rep.exit.is_some() || rep.done {
            break (rep.exit, rep.t_s);
        }
    };
    assert_eq!(exit.0, Some(3));
    assert!((exit.1 - 1.5).abs() < 1.5e-3);
}

/// NaN / Inf / 1e308 / subnormal / step faults reach the wire sealed (valid CRC): NaN and
/// Inf fail content validation, the finite ones pass it (range checks are the guard's).
#[test]
fn bad_value_faults() {
    let (robot, sc) = load("fault_nan_sample");
    let mut sim = DriveSim::new(&robot, &sc, 10).unwrap();
    let mut s = EncoderSample::ZERO;
    let (mut nonfinite, mut huge, mut sub) = (0, 0, 0);
    while sim.t_s() < sc.duration_s - 1e-9 {
        sim.step(None, &mut s);
        match s.validate() {
            Err(WireError::NonFinite { .. }) => nonfinite += 1,
            Err(e) => panic!("{e}"),
            Ok(()) => {
                huge += s.torque_nm.iter().filter(|x| **x == 1e308).count();
                sub += s.angle_rad.iter().filter(|x| x.is_subnormal()).count();
            }
        }
    }
    assert_eq!((nonfinite, huge, sub), (3 + 1, 2, 1));
}

/// Same seed, same bytes; another seed, other noise.
#[test]
fn deterministic_per_seed() {
    let (robot, sc) = load("planar_square_linear");
    let run = |seed| {
        let mut sim = DriveSim::new(&robot, &sc, seed).unwrap();
        let mut s = EncoderSample::ZERO;
        let mut acc = Vec::new();
        for _ in 0..300 {
            sim.step(None, &mut s);
            let mut b = [0u8; EncoderSample::WIRE_SIZE];
            s.to_bytes(&mut b).unwrap();
            acc.extend_from_slice(&b);
        }
        acc
    };
    assert_eq!(run(1), run(1));
    assert_ne!(run(1), run(2));
}

/// Scenario validation names the offending field.
#[test]
fn scenario_errors_name_the_field() {
    let base = std::path::Path::new(".");
    let ok = r#"
name = "x"
robot = "r.toml"
duration_s = 1.0
[trajectory]
waypoints = [{ t_s = 0.0, position_m = [0.0, 0.0] }]
"#;
    assert!(Scenario::from_toml_str(ok, "ok", base).is_ok());
    let cases = [
        (
            ok.replace("duration_s = 1.0", "duration_s = -1.0"),
            "duration_s",
        ),
        (
            format!("{ok}\n[[faults]]\nat_s = 0.1\nkind = \"cut_cable\"\n"),
            "faults[0].cable",
        ),
        (
            format!("{ok}\n[[faults]]\nat_s = 0.1\nkind = \"melt\"\n"),
            "faults[0].kind",
        ),
        (
            format!(
                "{ok}\n[[faults]]\nat_s = 0.1\nkind = \"bad_value\"\nfield = \"angle_rad\"\ncable = 0\nvalue = \"oops\"\n"
            ),
            "faults[0].value",
        ),
        (
            ok.replace(
                "waypoints = [",
                "waypoints = [{ t_s = 0.0, position_m = [1.0, 1.0] },",
            ),
            "trajectory.waypoints[1].t_s",
        ),
    ];
    for (text, field) in cases {
        match Scenario::from_toml_str(&text, "t", base) {
            Err(cdpr_drive_sim::SimError::Invalid { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{field}: {other:?}"),
        }
    }
    let unknown = ok.replace("duration_s", "speed = 3\nduration_s");
    assert!(matches!(
        Scenario::from_toml_str(&unknown, "t", base),
        Err(cdpr_drive_sim::SimError::Parse { .. })
    ));
    // a cable index beyond the robot is caught when the simulator is built
    let (robot, mut sc) = load("planar_square_linear");
    sc.faults[0].kind = cdpr_drive_sim::FaultKind::CutCable { cable: 4 };
    assert!(matches!(
        DriveSim::new(&robot, &sc, 1),
        Err(cdpr_drive_sim::SimError::Invalid { .. })
    ));
}

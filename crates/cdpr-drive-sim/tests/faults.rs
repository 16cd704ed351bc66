//! The reliability campaign's fault kinds (issue 8), each against its effect on the plant or
//! on the published stream: slipping cable, a second cut while following a recovery,
//! reordered samples, step jumps (values and timestamp), -inf, an in-place drive restart.
//! Scenarios are written inline in the TOML syntax the campaign uses.

#![allow(clippy::unwrap_used, clippy::float_cmp, clippy::panic)]

use cdpr_drive_sim::{DriveSim, Publish, Scenario, SimError};
use cdpr_model::Robot;
use cdpr_wire::{
    CommandMode, DriveState, EncoderSample, Field, Frame, FrameHeader, FrameKind, TensionCommand,
    WireError,
};

fn dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/scenarios")
}

/// The planar square (horizontal plane) flying (-0.4, -0.3) -> (0.5, 0.4) in 0.5..2.5 s,
/// no noise, with `faults` appended (TOML `[[faults]]` tables).
fn planar(faults: &str, measure_tension: bool) -> (Robot, Scenario) {
    let text = format!(
        r#"
name = "inline"
robot = "../robots/planar_square_4.toml"
duration_s = 4.0
[trajectory]
waypoints = [{{ t_s = 0.5, position_m = [-0.4, -0.3] }}, {{ t_s = 2.5, position_m = [0.5, 0.4] }}]
[encoder]
angle_noise_counts = 0.0
measure_tension = {measure_tension}
[drive]
bandwidth_hz = 2.0
{faults}
"#
    );
    let sc = Scenario::from_toml_str(&text, "inline", &dir()).unwrap();
    let robot = Robot::from_toml_path(&sc.robot_path).unwrap();
    (robot, sc)
}

fn run_until(sim: &mut DriveSim, t_s: f64, out: &mut EncoderSample) {
    while sim.t_s() < t_s - 1e-9 {
        sim.step(None, out);
    }
}

/// A slipping cable transmits `factor` of its motor torque: after the flight its tension
/// satisfies the pulley equation with the reduced torque (`r f + C w = k T`, f the drum-side
/// force), the others the full one, and the published (measured) tension shows the loss against the
/// same run without slip; the slipping drum has paid cable out.
#[test]
fn slipping_cable_loses_tension() {
    let slip = "[[faults]]\nat_s = 0.1\nkind = \"slip_cable\"\ncable = 2\nfactor = 0.5\n";
    let (robot, sc) = planar(slip, true);
    let (_, clean) = planar("", true);
    let mut sim = DriveSim::new(&robot, &sc, 1).unwrap();
    let mut base = DriveSim::new(&robot, &clean, 1).unwrap();
    let (mut s, mut s0) = (EncoderSample::ZERO, EncoderSample::ZERO);
    run_until(&mut sim, 3.5, &mut s); // after the flight, at rest at the end point
    run_until(&mut base, 3.5, &mut s0);
    let st = sim.plant().state();
    assert_eq!(st.slip_factor[2], 0.5);
    // quasi-static (the platform still creeps towards its offset equilibrium, the drive's
    // winch velocity damping against its position gain): 2.10 with beta_dd ~ 0
    let v = st.velocity_in_world_m_s;
    assert!((v[0] * v[0] + v[1] * v[1]).sqrt() < 0.02, "slow: {v:?}");
    for (i, c) in robot.cables().iter().enumerate() {
        let k = if i == 2 { 0.5 } else { 1.0 };
        let tau = st.tension_n[i];
        let drum = c.drum_radius_m * tau * (1.0 + 0.5 * tau / c.axial_stiffness_n);
        let t = st.motor_torque_nm[i];
        let damping = c.winch_damping_nm_s_per_rad * st.beta_rate_rad_s[i];
        assert!(
            (drum + damping - k * t).abs() < 1e-3 * t.abs(),
            "cable {i}: r f + C w = {}, k T = {}",
            drum + damping,
            k * t
        );
    }
    // on the wire: the measured tension of cable 2 is clearly below the unslipped run's
    assert_eq!(s.validate(), Ok(()));
    assert!(
        s.tension_n[2] < 0.8 * s0.tension_n[2],
        "{} vs {}",
        s.tension_n[2],
        s0.tension_n[2]
    );
    // the slipping drum paid cable out (beta smaller: less wound in)
    assert!(s.angle_rad[2] < s0.angle_rad[2] - 1e-3);
}

fn command(robot: &Robot, s: &EncoderSample, torque: &[f64], seq: u64) -> TensionCommand {
    let mut c = TensionCommand::ZERO;
    c.header = FrameHeader::new(FrameKind::TensionCommand, 77, seq, 0, robot.config_hash());
    c.mode = CommandMode::Recovery as u32;
    c.n_cables = robot.n_cables() as u32;
    c.answers_seq = s.header.seq;
    c.torque_nm[..torque.len()].copy_from_slice(torque);
    c.seal();
    c
}

/// Two cuts, the second while the drive follows the guard's `Recovery` commands: both cables
/// go slack at once, both cut drums obey the unloaded pulley equation under the commanded
/// torque, both cuts are recorded with their times and first sequence numbers, and the
/// drive keeps following the guard.
#[test]
fn second_cut_during_recovery() {
    let faults = "[[faults]]\nat_s = 1.3\nkind = \"cut_cable\"\ncable = 1\n\
                  [[faults]]\nat_s = 1.45\nkind = \"cut_cable\"\ncable = 3\n";
    let (robot, sc) = planar(faults, false);
    let mut sim = DriveSim::new(&robot, &sc, 2).unwrap();
    let mut s = EncoderSample::ZERO;
    run_until(&mut sim, 1.32, &mut s);
    assert_eq!(sim.plant().state().tension_n[1], 0.0);
    // the guard takes over, commanding the static holding torques of the remaining cables
    let torque: Vec<f64> = (0..robot.n_cables())
        .map(|i| {
            if i == 1 {
                0.0
            } else {
                sim.plant().state().motor_torque_nm[i]
            }
        })
        .collect();
    let mut seq = 0;
    let dt = sc.period_s;
    while sim.t_s() < 1.6 {
        seq += 1;
        let c = command(&robot, &s, &torque, seq);
        let w0 = sim.plant().state().beta_rate_rad_s;
        let before_cut = sim.plant().state().cut;
        sim.step(Some(&c), &mut s);
        assert_eq!(sim.drive_state(), DriveState::FollowingGuard);
        let st = sim.plant().state();
        for i in [1, 3] {
            if before_cut[i] {
                assert_eq!(st.tension_n[i], 0.0);
                let cb = &robot.cables()[i];
                let (inertia, damp) = (cb.winch_inertia_kg_m2, cb.winch_damping_nm_s_per_rad);
                let w_inf = torque[i] / damp;
                let w1 = w_inf + (w0[i] - w_inf) * (-damp * dt / inertia).exp();
                assert!((st.beta_rate_rad_s[i] - w1).abs() < 1e-9 * (1.0 + w1.abs()));
            }
        }
        if sim.t_s() < 1.45 - 1e-9 {
            assert!(st.tension_n[3] > 0.0, "cable 3 intact until its cut");
        }
    }
    let cuts = &sim.truth().cuts;
    assert_eq!(cuts.len(), 2);
    assert_eq!((cuts[0].cable, cuts[1].cable), (1, 3));
    assert!((cuts[1].at_s - 1.45).abs() < 0.5 * dt);
    assert!(cuts[1].first_seq_after > cuts[0].first_seq_after + 100);
    let st = sim.plant().state();
    assert!(st.cut[1] && st.cut[3] && !st.cut[0] && !st.cut[2]);
    assert!(st.tension_n[0] > 0.0 || st.tension_n[2] > 0.0);
    // cutting the same cable twice is a scenario error
    let twice = "[[faults]]\nat_s = 1.0\nkind = \"cut_cable\"\ncable = 1\n\
                 [[faults]]\nat_s = 2.0\nkind = \"cut_cable\"\ncable = 1\n";
    let text = format!(
        "name = \"x\"\nrobot = \"r.toml\"\nduration_s = 3.0\n[trajectory]\n\
         waypoints = [{{ t_s = 0.0, position_m = [0.0, 0.0] }}]\n{twice}"
    );
    match Scenario::from_toml_str(&text, "t", &dir()) {
        Err(SimError::Invalid { field, .. }) => assert_eq!(field, "faults[1].cable"),
        other => panic!("{other:?}"),
    }
}

/// What a guard receives, in order: each step's sample per `publish`, then the late one.
fn received(sim: &mut DriveSim, until_s: f64) -> Vec<EncoderSample> {
    let mut got = Vec::new();
    let mut s = EncoderSample::ZERO;
    while sim.t_s() < until_s - 1e-9 {
        let rep = sim.step(None, &mut s);
        match rep.publish {
            Publish::Send => got.push(s),
            Publish::SendTwice => got.extend([s, s]),
            Publish::Skip => {}
        }
        if rep.late {
            got.push(*sim.late_sample());
        }
    }
    got
}

/// `reorder` swaps consecutive samples: exactly `count` adjacent inversions (k+1 before k),
/// nothing lost or duplicated, every frame intact (CRC), each late frame keeps its own
/// (earlier) timestamp and measurement.
#[test]
fn reorder_swaps_consecutive_samples() {
    let (robot, sc) = planar(
        "[[faults]]\nat_s = 0.7\nkind = \"reorder\"\ncount = 3\n",
        false,
    );
    let mut sim = DriveSim::new(&robot, &sc, 3).unwrap();
    let got = received(&mut sim, 1.0);
    let (_, clean) = planar("", false);
    let mut base = DriveSim::new(&robot, &clean, 3).unwrap();
    let in_order = received(&mut base, 1.0);
    assert_eq!(got.len(), in_order.len(), "nothing lost, nothing added");
    let seqs: Vec<u64> = got.iter().map(|s| s.header.seq).collect();
    let inversions: Vec<usize> = (1..seqs.len()).filter(|&k| seqs[k] < seqs[k - 1]).collect();
    assert_eq!(inversions.len(), 3);
    for &k in &inversions {
        assert_eq!(seqs[k] + 1, seqs[k - 1], "adjacent swap");
        assert!(got[k].header.t_mono_ns < got[k - 1].header.t_mono_ns);
    }
    let bytes = |v: &[EncoderSample]| -> Vec<Vec<u8>> {
        v.iter()
            .map(|s| {
                let mut b = vec![0u8; EncoderSample::WIRE_SIZE];
                s.to_bytes(&mut b).unwrap();
                b
            })
            .collect()
    };
    let mut sorted = got.clone();
    sorted.sort_by_key(|s| s.header.seq);
    assert_eq!(
        bytes(&sorted),
        bytes(&in_order),
        "the same frames, only reordered"
    );
    assert!(got.iter().all(|s| s.validate() == Ok(())));
    assert_eq!(sim.truth().samples_reordered, 3);
    assert_eq!(sim.truth().samples_withheld, 0);
}

/// Step jumps: `step:X` adds exactly X to the field for `count` samples (a persistent jump
/// with a large count); on `t_mono_ns` it moves the timestamp (here backwards); `neg_inf` is
/// non-finite. All sealed with a valid CRC.
#[test]
fn step_jumps_and_neg_inf() {
    let faults = "[[faults]]\nat_s = 0.6\nkind = \"bad_value\"\nfield = \"rate_rad_s\"\ncable = 1\nvalue = \"step:-2.5\"\ncount = 4\n\
        [[faults]]\nat_s = 0.7\nkind = \"bad_value\"\nfield = \"tension_n\"\ncable = 0\nvalue = \"step:40.0\"\ncount = 100000\n\
        [[faults]]\nat_s = 0.8\nkind = \"bad_value\"\nfield = \"t_mono_ns\"\ncable = 0\nvalue = \"step:-0.25\"\ncount = 2\n\
        [[faults]]\nat_s = 0.9\nkind = \"bad_value\"\nfield = \"angle_rad\"\ncable = 3\nvalue = \"neg_inf\"\n";
    let (robot, sc) = planar(faults, true);
    let (_, clean) = planar("", true);
    let mut sim = DriveSim::new(&robot, &sc, 4).unwrap();
    let mut base = DriveSim::new(&robot, &clean, 4).unwrap();
    let a = received(&mut sim, 1.2);
    let b = received(&mut base, 1.2);
    assert_eq!(a.len(), b.len());
    let (mut rate, mut tension, mut time, mut neg) = (0, 0, 0, 0);
    for (x, y) in a.iter().zip(&b) {
        if x.rate_rad_s[1] != y.rate_rad_s[1] {
            assert!((x.rate_rad_s[1] - y.rate_rad_s[1] + 2.5).abs() < 1e-12);
            rate += 1;
        }
        if x.tension_n[0] != y.tension_n[0] {
            assert!((x.tension_n[0] - y.tension_n[0] - 40.0).abs() < 1e-9);
            tension += 1;
        }
        if x.header.t_mono_ns != y.header.t_mono_ns {
            assert_eq!(y.header.t_mono_ns - x.header.t_mono_ns, 250_000_000);
            time += 1;
        }
        match x.validate() {
            Ok(()) => {}
            Err(WireError::NonFinite {
                field: Field::AngleRad,
                cable: 3,
            }) => {
                assert_eq!(x.angle_rad[3], f64::NEG_INFINITY);
                neg += 1;
            }
            Err(e) => panic!("{e}"),
        }
    }
    // the persistent tension step lasts from 0.7 s to the end (0.5 s at 1 kHz)
    assert_eq!((rate, time, neg), (4, 2, 1));
    assert_eq!(tension, 500);
    // the timestamp takes step:X only
    let bad = "[[faults]]\nat_s = 0.8\nkind = \"bad_value\"\nfield = \"t_mono_ns\"\ncable = 0\nvalue = \"nan\"\n";
    let text = format!(
        "name = \"x\"\nrobot = \"r.toml\"\nduration_s = 3.0\n[trajectory]\n\
         waypoints = [{{ t_s = 0.0, position_m = [0.0, 0.0] }}]\n{bad}"
    );
    assert!(matches!(
        Scenario::from_toml_str(&text, "t", &dir()),
        Err(SimError::Invalid { field, .. }) if field == "faults[0].value"
    ));
}

/// An in-place restart: down for 50 ms (no samples, brakes holding the drums, commands not
/// read), then a fresh process: new session id, sequence from 1, `Nominal`, the old guard's
/// commands stale, and its own controller holding the platform where it came up (not
/// resuming the trajectory).
#[test]
fn in_place_restart() {
    let (robot, sc) = planar(
        "[[faults]]\nat_s = 1.2\nkind = \"restart\"\nduration_s = 0.05\n",
        false,
    );
    let mut sim = DriveSim::new(&robot, &sc, 5).unwrap();
    let mut s = EncoderSample::ZERO;
    let mut seq = 0;
    while sim.t_s() < 1.2 - 1e-9 {
        let rep = sim.step(None, &mut s);
        assert_eq!(rep.publish, Publish::Send);
    }
    let old_session = s.header.session_id;
    let last_seq = s.header.seq;
    let torque: Vec<f64> = sim.plant().state().motor_torque_nm[..robot.n_cables()].to_vec();
    let last_before = s;
    let mut skipped = 0;
    let mut first_after = None;
    while sim.t_s() < 1.4 {
        seq += 1;
        // a guard that missed the restart keeps answering the old session's last sample
        let c = command(&robot, &last_before, &torque, seq);
        let rep = sim.step(Some(&c), &mut s);
        if rep.publish == Publish::Skip {
            skipped += 1;
            assert!(
                sim.plant().state().braked,
                "brakes hold while the drive is down"
            );
            continue;
        }
        first_after.get_or_insert(s);
    }
    assert_eq!(skipped, 50);
    let f = first_after.unwrap();
    assert_ne!(f.header.session_id, old_session);
    assert_eq!(f.header.seq, 1);
    assert_eq!(f.drive_state(), Ok(DriveState::Nominal));
    assert!(f.validate().is_ok());
    assert_eq!(sim.truth().restarts, 1);
    assert_eq!(sim.truth().session_id, f.header.session_id);
    assert_eq!(
        sim.drive_state(),
        DriveState::Nominal,
        "old-session commands ignored"
    );
    assert_eq!(sim.truth().commands_valid, 0);
    assert!(
        sim.truth().commands_stale > 100,
        "answers a sequence the new process never sent"
    );
    assert!(last_seq > 1000);
    // holds where it came up while the trajectory would have moved on
    let p_up = sim.plant().state().position_in_world_m;
    run_until(&mut sim, 2.5, &mut s);
    let p = sim.truth().position_in_world_m;
    let moved = ((p[0] - p_up[0]).powi(2) + (p[1] - p_up[1]).powi(2)).sqrt();
    assert!(moved < 5e-3, "moved {moved} m after coming up");
    let end = sc.waypoints[1].position_in_world_m;
    assert!(((p[0] - end[0]).powi(2) + (p[1] - end[1]).powi(2)).sqrt() > 0.1);
}

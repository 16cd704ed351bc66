//! Lockstep tests against the real drive simulator (`cdpr_drive_sim::DriveSim`, in process,
//! simulated time): the shipped scenarios, a grid cable x break time x speed, and the
//! sample-stream faults. Requirements: SUP-REQ-003..SUP-REQ-011 (see `docs/safety.md`).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod harness;

use cdpr_drive_sim::{DriveSim, Fault, FaultKind, Publish, Scenario};
use cdpr_guard::wire::{decode_sample, encode_command};
use cdpr_wire::{EncoderSample, TensionCommand};
use nalgebra::Vector3;
use supervisor::validate::Rejection;
use supervisor::{
    CycleInput, CycleOutput, Mode, OperatorRequest, RecoveryPlanners, Supervisor, SupervisorConfig,
};

fn scenario(name: &str) -> Scenario {
    let p = format!(
        "{}/../../configs/scenarios/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    Scenario::from_toml_path(p).unwrap()
}

#[derive(Debug, Default)]
struct Run {
    detected: Option<(usize, u64)>,
    cut: Option<(usize, u64)>,
    /// every break event: (cable, seq of the sample it was declared on, mode after)
    breaks: Vec<(usize, u64, Mode)>,
    /// every cut: (cable, first seq after)
    cuts: Vec<(usize, u64)>,
    final_mode: Mode,
    plan: String,
    cycles: u64,
    /// drive cycles simulated (its ground truth)
    drive_cycles: u64,
    /// commands the drive took: new, passing its frame checks, answering a fresh sample
    drive_took: u64,
    /// commands the drive received that answered a sample older than its freshness window
    drive_stale: u64,
    /// commands the drive rejected (frame checks) or ignored as not newer than the last one
    drive_rejected: u64,
    non_finite: u64,
    out_of_bounds: u64,
    invalid: u64,
    gaps: u64,
    duplicates: u64,
    rejections: Vec<Rejection>,
    modes: Vec<Mode>,
    final_p: Vector3<f64>,
    final_v: f64,
    /// capacity margin of the rest point, N, by the independent oracle
    /// (`harness::rest_point_check`: wrench zonotope of the cables the drive did not cut, at
    /// the drive's true position)
    margin: f64,
    /// the oracle's verdict: the remaining cables hold the platform at its true rest point
    rest_held: bool,
}

fn run(sc: &Scenario, seed: u64) -> Run {
    let robot = cdpr_model::Robot::from_toml_path(&sc.robot_path).unwrap();
    let (params, safe) = supervisor::model::params_from_robot(&robot).unwrap();
    let mut sim = DriveSim::new(&robot, sc, seed).unwrap();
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
    let mut r = Run::default();
    let n = params.n_cables;
    let mut k = 0u64;
    loop {
        let rep = sim.step(cmd.as_ref(), &mut frame);
        let (s, chk) = decode_sample(&frame);
        let feeds = match rep.publish {
            Publish::Send => 1,
            Publish::SendTwice => 2,
            Publish::Skip => 0,
        };
        for f in 0..feeds.max(1) {
            let mut input = if feeds == 0 {
                CycleInput::EMPTY
            } else {
                CycleInput::with_sample(s)
            };
            if let Some((_, c)) = input.sample.as_mut() {
                *c = chk;
            }
            if k == 10 && f == 0 {
                input.request = OperatorRequest::Arm;
            }
            let now = (rep.t_s * 1e9) as u64 + 200_000;
            let st = sup.step(&input, now, &mut out);
            r.cycles += 1;
            if let Some(rj) = st.rejection {
                r.rejections.push(rj);
            }
            if std::env::var("DBG").is_ok()
                && (out.events.mode_changed
                    || k.is_multiple_of(
                        std::env::var("DBG")
                            .ok()
                            .and_then(|d| d.parse().ok())
                            .unwrap_or(500),
                    ))
            {
                println!(
                    "{k} {:?} brk={:?} rej={:?} p={:.3?} v={:.3?} ref={:.3?} est={:.1?} cmd={:.1?} truth={:.1?} votes={:?} rr={:.2?}",
                    out.status.mode,
                    out.events.break_detected,
                    st.rejection,
                    out.estimate.position_m,
                    out.estimate.velocity_m_s,
                    out.reference_m,
                    &out.residuals.tension_est_n[..n],
                    &out.command.tension_n[..n],
                    &sim.truth().tension_n[..n],
                    &out.residuals.votes[..n],
                    &out.residuals.rate_residual_m_s[..n]
                );
            }
            if r.modes.last() != Some(&out.status.mode) {
                r.modes.push(out.status.mode);
            }
            let c = &out.command;
            if c.tension_n[..n]
                .iter()
                .chain(&c.torque_nm[..n])
                .any(|x| !x.is_finite())
            {
                r.non_finite += 1;
            }
            if let (Some(i), None) = (out.events.break_detected, r.detected) {
                r.detected = Some((i, s.seq));
            }
            if let Some(i) = out.events.break_detected {
                r.breaks.push((i, s.seq, out.status.mode));
            }
            if matches!(out.status.mode, Mode::Recovery(_) | Mode::Hold(_)) {
                // bounds from the robot file, cables the drive cut (its ground truth, not the
                // core's detected cable) exempt
                for (i, cp) in robot.cables().iter().enumerate() {
                    let t = c.tension_n[i];
                    if !sim.truth().cuts.iter().any(|cut| cut.cable == i)
                        && (t < cp.tension_min_n - 1e-9 || t > cp.tension_max_n + 1e-9)
                    {
                        r.out_of_bounds += 1;
                    }
                }
            }
            cmd = Some(encode_command(c, 7, k + 1, now, params.config_hash));
        }
        k += 1;
        if rep.done || rep.exit.is_some() {
            break;
        }
    }
    let t = sim.truth();
    r.drive_cycles = t.cycles;
    r.drive_took = t.commands_valid;
    r.drive_stale = t.commands_stale;
    r.drive_rejected = t.commands_invalid + t.commands_repeated;
    r.cut = t.cuts.first().map(|c| (c.cable, c.first_seq_after));
    r.cuts = t
        .cuts
        .iter()
        .map(|c| (c.cable, c.first_seq_after))
        .collect();
    r.final_mode = sup.mode();
    r.plan = sup.plan().kind.name().to_string();
    let ct = sup.counters();
    r.invalid = ct.invalid_samples;
    r.gaps = ct.gaps;
    r.duplicates = ct.duplicates;
    r.final_p = Vector3::from(t.position_in_world_m);
    r.final_v = Vector3::from(t.velocity_in_world_m_s).norm();
    if r.cut.is_some() {
        let detached: Vec<usize> = r.cuts.iter().map(|c| c.0).collect();
        let (m, held) =
            harness::rest_point_check(&robot, &t.position_in_world_m[..robot.dof()], &detached);
        r.margin = m.margin;
        r.rest_held = held;
    }
    r
}

/// The drive took a new, valid, fresh command on every cycle after its first (counted by the
/// drive: the core's own `commands_sent`, like a per-step counter here, equals its step count
/// by construction).
fn assert_commands_taken_every_cycle(name: &str, r: &Run) {
    assert_eq!(
        (r.drive_rejected, r.drive_stale),
        (0, 0),
        "{name}: commands rejected / stale at the drive"
    );
    assert_eq!(
        r.drive_took,
        r.drive_cycles - 1,
        "{name}: the drive took a command on every cycle"
    );
}

fn check_break_run(name: &str, r: &Run) -> u64 {
    let (cable, first_seq) = r.cut.unwrap_or_else(|| panic!("{name}: no cut happened"));
    let (found, seq) = r
        .detected
        .unwrap_or_else(|| panic!("{name}: break of cable {cable} not detected"));
    assert_eq!(found, cable, "{name}: wrong cable named");
    let latency = seq + 1 - first_seq;
    assert!(latency <= 5, "{name}: detection latency {latency} cycles");
    assert_eq!(
        r.breaks.len(),
        1,
        "{name}: a second break declared: {:?}",
        r.breaks
    );
    assert_eq!(r.non_finite, 0, "{name}: non-finite command");
    assert_eq!(r.out_of_bounds, 0, "{name}: tension out of bounds");
    assert_commands_taken_every_cycle(name, r);
    assert!(
        matches!(r.final_mode, Mode::Hold(c) if c == cable),
        "{name}: final mode {:?} (modes {:?})",
        r.final_mode,
        r.modes
    );
    assert!(r.final_v < 0.05, "{name}: final speed {}", r.final_v);
    assert!(
        r.rest_held,
        "{name}: rest point {:?} outside the residual workspace of the cables not cut \
         (capacity margin {} N)",
        r.final_p, r.margin
    );
    latency
}

#[test]
fn shipped_break_scenarios_detect_name_recover_and_rest() {
    let only = std::env::var("ONLY").ok();
    for name in [
        "stadium_camera_ellipse",
        "planar_square_linear",
        "prototype_2dof_break",
    ] {
        if only.as_deref().is_some_and(|o| o != name) {
            continue;
        }
        let sc = scenario(name);
        let r = run(&sc, sc.seed);
        let lat = check_break_run(name, &r);
        println!(
            "{name}: latency {lat} cycles, plan {}, final {:?}, rest capacity margin {:.4} N",
            r.plan, r.final_p, r.margin
        );
        if let Some(kind) = &sc.expected_recovery {
            assert_eq!(&r.plan, kind, "{name}: recovery branch");
        }
    }
}

fn percentile(v: &mut [u64], q: f64) -> u64 {
    v.sort_unstable();
    v[((v.len() - 1) as f64 * q).round() as usize]
}

#[test]
fn grid_cable_x_break_time_x_speed() {
    let mut lat = Vec::new();
    let only = std::env::var("ONLY").ok();
    for name in [
        "stadium_camera_ellipse",
        "planar_square_linear",
        "prototype_2dof_break",
    ] {
        if only.as_deref().is_some_and(|o| o != name) {
            continue;
        }
        let base = scenario(name);
        let robot = cdpr_model::Robot::from_toml_path(&base.robot_path).unwrap();
        let (t0, t1) = (base.waypoints[0].t_s, base.waypoints[1].t_s);
        for cable in 0..robot.n_cables() {
            for frac in [0.3, 0.55] {
                for slow in [1.0, 2.0] {
                    let mut sc = base.clone();
                    sc.waypoints[1].t_s = t0 + (t1 - t0) * slow;
                    sc.duration_s = base.duration_s + (t1 - t0) * (slow - 1.0) + 10.0;
                    let at_s = t0 + (t1 - t0) * slow * frac;
                    sc.faults = vec![Fault {
                        at_s,
                        kind: FaultKind::CutCable { cable },
                    }];
                    if std::env::var("GRID_CABLE").is_ok_and(|c| c != cable.to_string()) {
                        continue;
                    }
                    let r = run(&sc, 100 + cable as u64);
                    lat.push(check_break_run(
                        &format!("{name} cable {cable} at {at_s:.2} s slow x{slow}"),
                        &r,
                    ));
                }
            }
        }
    }
    let (p50, p100) = (percentile(&mut lat, 0.5), percentile(&mut lat, 1.0));
    println!(
        "grid: {} runs, detection latency p50 = {p50} cycles, p100 = {p100} cycles",
        lat.len()
    );
    assert!(p100 <= 5);
}

#[test]
fn nan_inf_huge_and_step_samples_are_rejected_without_false_alarm() {
    let r = run(&scenario("fault_nan_sample"), 41);
    assert!(r.detected.is_none(), "false alarm: {:?}", r.detected);
    assert_eq!(r.non_finite, 0);
    assert_commands_taken_every_cycle("fault_nan_sample", &r);
    // 3 NaN + 1 Inf + 2 huge + 2 step samples rejected; the subnormal angle is a valid number
    assert!(r.invalid >= 8, "invalid counted: {}", r.invalid);
    assert!(
        r.rejections
            .iter()
            .any(|x| matches!(x, Rejection::NonFinite { cable: 2 }))
    );
    assert!(
        r.rejections
            .iter()
            .any(|x| matches!(x, Rejection::OutOfRange { cable: 3 }))
    );
    assert!(
        r.rejections
            .iter()
            .any(|x| matches!(x, Rejection::AngleJump { cable: 0 }))
    );
    assert_eq!(r.final_mode, Mode::Monitor);
}

#[test]
fn stalls_below_threshold_are_tolerated_and_long_stalls_force_safe_stop() {
    let r = run(&scenario("fault_stall"), 42);
    assert!(r.detected.is_none());
    // a command on every cycle, samples or not (the drive withholds samples during a stall
    // without advancing its sequence, so the guard's commands still answer a fresh one)
    assert_commands_taken_every_cycle("fault_stall", &r);
    assert_eq!(r.non_finite, 0);
    // the 5 ms stall is tolerated (still Monitor afterwards), the 300 ms stall is not
    let first_safe = r
        .modes
        .iter()
        .position(|m| *m == Mode::SafeStop)
        .expect("SafeStop after the long stall");
    assert!(r.modes[..first_safe].contains(&Mode::Monitor));
    assert_eq!(
        r.final_mode,
        Mode::SafeStop,
        "no motion resumes without re-arm"
    );
}

#[test]
fn duplicates_gaps_bit_flips_wrong_hash_and_new_session() {
    let r = run(&scenario("fault_duplicate_gap"), 43);
    assert!(r.detected.is_none());
    assert_eq!(r.non_finite, 0);
    assert!(r.duplicates >= 3, "duplicates {}", r.duplicates);
    assert!(r.gaps >= 5, "gaps {}", r.gaps);
    assert!(
        r.rejections
            .iter()
            .any(|x| matches!(x, Rejection::Frame(supervisor::FrameCheck::BadCrc)))
    );
    assert!(r.rejections.contains(&Rejection::ConfigHash));
    // the new session disarms (the restarted drive is not supervised until re-armed)
    assert_eq!(r.final_mode, Mode::Disarmed);
}

/// SUP-REQ-022: a second cable cut while the recovery of the first executes (the shipped
/// `rel_second_cut` scenario, then every remaining cable cut inside the switch-over window,
/// during the recovery and during the hold) is named within `SECOND_CUT_MAX_CYCLES` of the
/// cut, and the guard goes to SafeStop and stays there (latched: no motion resumes without
/// a re-arm).
#[test]
fn second_cut_during_recovery_is_named_and_latches_safe_stop() {
    // debounce SETTLED_RECOVERY_DEBOUNCE_CYCLES (10) plus the reel-in confirmation
    const SECOND_CUT_MAX_CYCLES: u64 = 20;
    let base = scenario("rel_second_cut");
    let first_at = base.faults[0].at_s;
    let mut cases = vec![(base.faults[1].at_s, 3usize)];
    for second in [0usize, 2, 3] {
        for dt in [0.05, 0.4, 1.4] {
            cases.push((first_at + dt, second));
        }
    }
    let mut lat = Vec::new();
    for (k, (at_s, second)) in cases.into_iter().enumerate() {
        let mut sc = base.clone();
        sc.faults[1] = Fault {
            at_s,
            kind: FaultKind::CutCable { cable: second },
        };
        let r = run(&sc, base.seed + k as u64);
        let name = format!("second cut of cable {second} at {at_s:.2} s");
        assert_eq!(r.cuts.len(), 2, "{name}: cuts {:?}", r.cuts);
        let (c1, s1) = r.cuts[0];
        let (c2, s2) = r.cuts[1];
        assert_eq!(c2, second);
        assert!(
            r.breaks.len() >= 2,
            "{name}: second break never declared: {:?}",
            r.breaks
        );
        let (b1, q1, m1) = r.breaks[0];
        assert_eq!(b1, c1, "{name}: first break named {b1}, cut {c1}");
        assert!(
            q1 + 1 - s1 <= 5,
            "{name}: first break latency {}",
            q1 + 1 - s1
        );
        assert!(matches!(m1, Mode::Recovery(c) if c == c1));
        let (b2, q2, m2) = r.breaks[1];
        assert_eq!(b2, c2, "{name}: second break named {b2}, cut {c2}");
        assert!(q2 >= s2, "{name}: second break declared before the cut");
        let latency = q2 + 1 - s2;
        assert!(
            latency <= SECOND_CUT_MAX_CYCLES,
            "{name}: second break latency {latency} cycles (cut {} cycles after the first)",
            s2 - s1
        );
        assert_eq!(m2, Mode::SafeStop, "{name}: mode after the second break");
        assert_eq!(
            r.breaks.len(),
            2,
            "{name}: extra break events {:?}",
            r.breaks
        );
        assert_eq!(r.final_mode, Mode::SafeStop, "{name}: modes {:?}", r.modes);
        let after = r.modes.iter().position(|m| *m == Mode::SafeStop).unwrap();
        assert_eq!(
            after,
            r.modes.len() - 1,
            "{name}: left SafeStop: {:?}",
            r.modes
        );
        assert_eq!(r.non_finite, 0, "{name}: non-finite command");
        assert_commands_taken_every_cycle(&name, &r);
        println!(
            "{name} ({} cycles after the first): named after {latency} cycles",
            s2 - s1
        );
        lat.push(latency);
    }
    println!("second cut latencies (cycles): {lat:?}");
}

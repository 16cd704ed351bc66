//! The thesis prototype's linear tests A-D (ch. 7.1) end to end: the prototype as built
//! (`prototype_2dof_counterweight`: A1, A2 winches, A3 a counterweight m3 = 0.513 kg held by an
//! electromagnet), scenarios `configs/scenarios/thesis_test_{a,b,c,d}.toml`, the supervisor core
//! against the drive simulator in process (wire frames, as over iceoryx2; no supervisor code in
//! the plant).
//!
//! The break is the release of the counterweight by the drive (the thesis's electromagnet):
//! the drive knows it and announces it with the first sample after it
//! (`cdpr_drive_sim::GroundTruth::cuts`), and the harness hands that announcement to the core
//! (`Supervisor::declare_external_fault(cable, at_seq)`), as the daemon's drive adapter would.
//! The counterweight has no encoder, so the core never watches it (it is left out of the pose
//! fit and the detector): the release is not detected from motor data.
//!
//! Every test must: take the break branch of A3 on the release sample; select the linear
//! recovery (no fallback alarm); command the two winches only tensions inside the robot file's
//! bounds [1, 20] N on every `Recovery` / `Hold` cycle; keep the platform inside the collision
//! box; end in `Hold` at rest (true speed below the core's `rest_speed_m_s`) within
//! [`SAFE_POINT_TOLERANCE_M`] of the branch's safe point (the thesis's SP (0.65, 0.85) when it
//! holds). The table (release state, first commanded tensions, time to rest, distance,
//! tension margins, peak true tensions) is printed for BENCHMARKS.md.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use cdpr_drive_sim::{DriveSim, Publish, Scenario};
use cdpr_guard::wire::{cycle_alarms, decode_sample, encode_command};
use cdpr_wire::{ALARM_FALLBACK, CommandMode as WireMode, EncoderSample, TensionCommand};
use supervisor::{
    CycleInput, CycleOutput, Mode, OperatorRequest, PlanKind, RecoveryPlanners, Supervisor,
    SupervisorConfig,
};

/// The core is armed on this drive cycle.
const ARM_CYCLE: u64 = 10;
/// Cycles in `Hold` before the end state is judged.
const HOLD_CYCLES: u64 = 300;
/// Largest distance of the true rest point from the safe point, m.
const SAFE_POINT_TOLERANCE_M: f64 = 0.01;
/// Detection latency bound without the drive's announcement, cycles (lockstep_linear's bound).
const MAX_UNANNOUNCED_DELAY_CYCLES: u64 = 10;
/// Simulated time after the release at which a run ends anyway, s.
const MAX_AFTER_RELEASE_S: f64 = 8.0;

fn root() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn norm(v: [f64; 3]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

#[derive(Debug)]
struct Outcome {
    name: &'static str,
    release_p: [f64; 3],
    release_v: [f64; 3],
    release_seq: u64,
    /// First time after the release the true speed is below 1 cm/s (where braking ends, the
    /// thesis's "steady position"), s after the release.
    brake_end_s: f64,
    /// True position there, m.
    brake_end_p: [f64; 3],
    detected: Option<(usize, u64)>,
    early: Option<(usize, u64)>,
    second: Option<usize>,
    plan: PlanKind,
    linear_answer: &'static str,
    fallback_alarm: bool,
    first_tau_n: [f64; 2],
    hold_seq: Option<u64>,
    final_mode: Mode,
    min_margin_n: f64,
    max_cmd_n: f64,
    max_true_n: f64,
    min_box_clearance_m: f64,
    p: [f64; 3],
    v: [f64; 3],
    safe_point_m: [f64; 3],
}

fn run(name: &'static str, seed: u64, announce: bool) -> Outcome {
    let sc =
        Scenario::from_toml_path(root().join(format!("configs/scenarios/{name}.toml"))).unwrap();
    let robot = cdpr_model::Robot::from_toml_path(&sc.robot_path).unwrap();
    assert_eq!(robot.name(), "prototype_2dof_counterweight");
    let (cable, release_s) = sc.first_cut().unwrap();
    assert!(robot.cables()[cable].is_counterweight());
    let mut sc = sc.clone();
    sc.duration_s = release_s + MAX_AFTER_RELEASE_S;
    let (params, safe) = supervisor::model::params_from_robot(&robot).unwrap();
    let planners = RecoveryPlanners::from_robot(&robot);
    let safe_point_m: [f64; 3] = planners
        .linear(cable)
        .map(|l| l.safe_point_m.into())
        .expect("a linear branch for the release of A3");
    let mut sup = Supervisor::new(&robot, SupervisorConfig::default(), &safe, planners).unwrap();
    let mut sim = DriveSim::new(&robot, &sc, seed).unwrap();
    let mut out = CycleOutput::default();
    let mut frame = EncoderSample::ZERO;
    let mut cmd: Option<TensionCommand> = None;
    let mut o = Outcome {
        name,
        release_p: [0.0; 3],
        release_v: [0.0; 3],
        release_seq: 0,
        brake_end_s: f64::NAN,
        brake_end_p: [0.0; 3],
        detected: None,
        early: None,
        second: None,
        plan: PlanKind::None,
        linear_answer: "-",
        fallback_alarm: false,
        first_tau_n: [f64::NAN; 2],
        hold_seq: None,
        final_mode: Mode::Disarmed,
        min_margin_n: f64::INFINITY,
        max_cmd_n: 0.0,
        max_true_n: 0.0,
        min_box_clearance_m: f64::INFINITY,
        p: [0.0; 3],
        v: [0.0; 3],
        safe_point_m,
    };
    let cbox = robot.collision_box();
    let mut announced = false;
    let mut k = 0u64;
    loop {
        let rep = sim.step(cmd.as_ref(), &mut frame);
        assert_eq!(rep.publish, Publish::Send, "no stream fault is scheduled");
        let truth = sim.truth();
        let released = !truth.cuts.is_empty();
        if released && !announced && !announce {
            announced = true;
            o.release_seq = truth.cuts[0].first_seq_after;
            o.release_p = truth.position_in_world_m;
            o.release_v = truth.velocity_in_world_m_s;
        }
        if released && !announced {
            // the drive released the electromagnet: its announcement reaches the core with
            // the first sample after the release
            let ev = truth.cuts[0];
            sup.declare_external_fault(ev.cable, ev.first_seq_after)
                .unwrap();
            announced = true;
            o.release_seq = ev.first_seq_after;
            o.release_p = truth.position_in_world_m;
            o.release_v = truth.velocity_in_world_m_s;
        }
        let (s, chk) = decode_sample(&frame);
        let mut input = CycleInput::with_sample(s);
        if let Some((_, ck)) = input.sample.as_mut() {
            *ck = chk;
        }
        if k == ARM_CYCLE {
            input.request = OperatorRequest::Arm;
        }
        let now = (rep.t_s * 1e9) as u64 + 200_000;
        sup.step(&input, now, &mut out);
        if let Some(b) = out.events.break_detected {
            if o.detected.is_some() {
                o.second.get_or_insert(b);
            } else if released {
                o.detected = Some((b, s.seq));
            } else {
                o.early.get_or_insert((b, s.seq));
            }
        }
        if out.events.plan_selected && o.plan == PlanKind::None {
            o.plan = out.status.plan_kind;
            o.linear_answer = out.events.selection.linear.name();
        }
        if cycle_alarms(&out) & ALARM_FALLBACK != 0 {
            o.fallback_alarm = true;
        }
        if matches!(out.status.mode, Mode::Hold(_)) && o.hold_seq.is_none() {
            o.hold_seq = Some(s.seq);
        }
        let f = encode_command(&out.command, 7, k + 1, now, params.config_hash);
        if released {
            let truth = sim.truth();
            if o.brake_end_s.is_nan() && norm(truth.velocity_in_world_m_s) < 0.01 {
                o.brake_end_s = (s.seq - o.release_seq) as f64 * 1e-3;
                o.brake_end_p = truth.position_in_world_m;
            }
            for d in 0..2 {
                let q = truth.position_in_world_m[d];
                o.min_box_clearance_m = o
                    .min_box_clearance_m
                    .min(q - cbox.min_in_world[d])
                    .min(cbox.max_in_world[d] - q);
            }
            let in_recovery =
                f.mode == WireMode::Recovery as u32 || f.mode == WireMode::Hold as u32;
            if in_recovery && o.first_tau_n[0].is_nan() {
                o.first_tau_n = [f.tension_n[0], f.tension_n[1]];
            }
            for (i, c) in robot.cables().iter().enumerate().take(2) {
                let t = f.tension_n[i];
                assert!(t.is_finite() && f.torque_nm[i].is_finite(), "{name}: {f:?}");
                if in_recovery {
                    o.min_margin_n = o
                        .min_margin_n
                        .min((t - c.tension_min_n).min(c.tension_max_n - t));
                    o.max_cmd_n = o.max_cmd_n.max(t);
                }
                o.max_true_n = o.max_true_n.max(truth.tension_n[i]);
            }
        }
        cmd = Some(f);
        k += 1;
        let held_long = o.hold_seq.is_some_and(|h| s.seq >= h + HOLD_CYCLES);
        if rep.done || held_long || o.early.is_some() {
            break;
        }
    }
    let truth = sim.truth();
    o.final_mode = out.status.mode;
    o.p = truth.position_in_world_m;
    o.v = truth.velocity_in_world_m_s;
    o
}

/// Runs the four tests (announced or not) and checks them; the printed table is the
/// BENCHMARKS.md one. `max_delay` bounds the cycles from the release to the declaration.
fn check_all(announce: bool, max_delay: u64) {
    let names = [
        "thesis_test_a",
        "thesis_test_b",
        "thesis_test_c",
        "thesis_test_d",
    ];
    let outcomes: Vec<Outcome> = std::thread::scope(|scope| {
        let hs: Vec<_> = names
            .iter()
            .enumerate()
            .map(|(i, name)| {
                // the supervisor core and its planners overflow a test thread's 2 MiB stack
                std::thread::Builder::new()
                    .stack_size(64 << 20)
                    .spawn_scoped(scope, move || run(name, 1700 + i as u64, announce))
                    .unwrap()
            })
            .collect();
        hs.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let cfg = SupervisorConfig::default();
    println!(
        "\nrelease announced by the drive: {announce}\n| test | release x m | v m/s | detected (cable, delay cycles) | strategy | first command A1, A2 N | braking ends s (at x m) | time to rest s | distance to SP m | min tension margin N | max commanded N | max true N | min box clearance m | end |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut failures = Vec::new();
    for o in &outcomes {
        let dist =
            ((o.p[0] - o.safe_point_m[0]).powi(2) + (o.p[1] - o.safe_point_m[1]).powi(2)).sqrt();
        let rest_s = match (o.detected, o.hold_seq) {
            (Some((_, d)), Some(h)) => (h - d) as f64 * 1e-3,
            _ => f64::NAN,
        };
        println!(
            "| {} | ({:.3}, {:.3}) | ({:.3}, {:.3}) | {:?} | {} ({}) | {:.2}, {:.2} | {:.3} ({:.3}, {:.3}) | {:.3} | {:.4} | {:.2} | {:.2} | {:.2} | {:.3} | {:?} |",
            o.name,
            o.release_p[0],
            o.release_p[1],
            o.release_v[0],
            o.release_v[1],
            o.detected.map(|(c, s)| (c, s - o.release_seq)),
            o.plan.name(),
            o.linear_answer,
            o.first_tau_n[0],
            o.first_tau_n[1],
            o.brake_end_s,
            o.brake_end_p[0],
            o.brake_end_p[1],
            rest_s,
            dist,
            o.min_margin_n,
            o.max_cmd_n,
            o.max_true_n,
            o.min_box_clearance_m,
            o.final_mode
        );
        let ok = o.early.is_none()
            && o.detected.is_some_and(|(c, s)| {
                c == 2 && s >= o.release_seq && s - o.release_seq <= max_delay
            })
            && o.second.is_none()
            && o.plan == PlanKind::Linear
            && !o.fallback_alarm
            && o.min_margin_n >= -1e-9
            && o.min_box_clearance_m > 0.0
            && matches!(o.final_mode, Mode::Hold(_))
            && norm(o.v) < cfg.rest_speed_m_s
            && dist < SAFE_POINT_TOLERANCE_M;
        if !ok {
            failures.push(format!("{o:?} distance {dist}"));
        }
    }
    assert!(failures.is_empty(), "failed:\n{}", failures.join("\n"));
}

/// The drive announces the release (the thesis's electromagnet is commanded): the core takes
/// A3's break branch on the first sample after it.
#[test]
fn thesis_tests_a_to_d_release_the_counterweight_and_land_at_the_safe_point() {
    check_all(true, 0);
}

/// Without the drive's announcement: the detector names a winch cable whose tension stepped
/// down when the counterweight's pull vanished, and the core's force-balance check
/// (`supervisor::counterweight`) re-assigns the vote to the release of A3 (within
/// [`MAX_UNANNOUNCED_DELAY_CYCLES`]); the same recovery follows.
#[test]
fn without_the_announcement_the_release_is_told_from_a_winch_break() {
    check_all(false, MAX_UNANNOUNCED_DELAY_CYCLES);
}

/// Drives `name` with the given faults (no announcement) and returns the first break the core
/// declared, as (cable, cycles after the first fault's sample), and whether any came before it.
fn first_declaration(
    name: &str,
    faults: Vec<cdpr_drive_sim::Fault>,
    seed: u64,
) -> Option<(usize, i64)> {
    let sc =
        Scenario::from_toml_path(root().join(format!("configs/scenarios/{name}.toml"))).unwrap();
    let robot = cdpr_model::Robot::from_toml_path(&sc.robot_path).unwrap();
    let mut sc = sc.clone();
    let fault_s = faults.first().map(|f| f.at_s);
    sc.faults = faults;
    let (params, safe) = supervisor::model::params_from_robot(&robot).unwrap();
    let planners = RecoveryPlanners::from_robot(&robot);
    let mut sup = Supervisor::new(&robot, SupervisorConfig::default(), &safe, planners).unwrap();
    let mut sim = DriveSim::new(&robot, &sc, seed).unwrap();
    let mut out = CycleOutput::default();
    let mut frame = EncoderSample::ZERO;
    let mut cmd: Option<TensionCommand> = None;
    let mut k = 0u64;
    let fault_seq = fault_s.map(|t| (t * 1e3).round() as i64);
    loop {
        let rep = sim.step(cmd.as_ref(), &mut frame);
        let (s, chk) = decode_sample(&frame);
        let mut input = CycleInput::with_sample(s);
        if let Some((_, ck)) = input.sample.as_mut() {
            *ck = chk;
        }
        if k == ARM_CYCLE {
            input.request = OperatorRequest::Arm;
        }
        let now = (rep.t_s * 1e9) as u64 + 200_000;
        sup.step(&input, now, &mut out);
        if let Some(b) = out.events.break_detected {
            return Some((b, s.seq as i64 - fault_seq.unwrap_or(0)));
        }
        cmd = Some(encode_command(
            &out.command,
            7,
            k + 1,
            now,
            params.config_hash,
        ));
        k += 1;
        if rep.done {
            return None;
        }
    }
}

/// The release check stays quiet in nominal flight with the counterweight hanging (the four
/// flights, no fault, 5 s each): no break is declared. A cut of A1 or A2 mid-flight on this
/// robot is printed, not asserted: with two measured winches for two DOF the detector has no
/// redundancy and names few of them, and the release check takes some for a release (a known
/// limit, BENCHMARKS.md issue 16; the thesis's tests break only A3).
#[test]
fn no_release_is_declared_in_nominal_flight_and_winch_cuts_are_reported() {
    for (i, name) in [
        "thesis_test_a",
        "thesis_test_b",
        "thesis_test_c",
        "thesis_test_d",
    ]
    .iter()
    .enumerate()
    {
        let d = first_declaration(name, Vec::new(), 1800 + i as u64);
        assert_eq!(d, None, "{name}: nominal flight");
        let sc = Scenario::from_toml_path(root().join(format!("configs/scenarios/{name}.toml")))
            .unwrap();
        let at_s = sc.faults[0].at_s;
        for cable in [0, 1] {
            let cut = vec![cdpr_drive_sim::Fault {
                at_s,
                kind: cdpr_drive_sim::FaultKind::CutCable { cable },
            }];
            let d = first_declaration(name, cut, 1900 + i as u64);
            println!("{name}: cut of winch {cable} declared as {d:?}");
        }
    }
}

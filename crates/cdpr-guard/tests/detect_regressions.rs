//! Issue 14 detection regressions, lockstep against the real drive simulator
//! (`cdpr_drive_sim::DriveSim`: `cdpr-model`'s simulator as the plant, the drive's own
//! controller, encoder noise; nothing of the supervisor's code in the plant):
//!
//! * `stadium_camera`: a cut at ~9 m/s while flying towards the box corner away from the cut
//!   cable's anchor, for every cable (0 of 4 were detected before the winch-model residual:
//!   the other three cables hold the platform there, the drive keeps reeling the free drum
//!   along the geometric length and no kinematic residual appears);
//! * `prototype_2dof_200n` from its home pose: no break before the cut (cable 0 was declared
//!   broken at cycle 3: the drive's clamped tension distribution left it slack at the start),
//!   then the cut cable named;
//! * a grid of mismatched plants (the drive's robot file differs from the guard's: winch
//!   inertia and damping, platform mass) with fault-free flights (no false alarm) and cuts
//!   (right cable named).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use cdpr_drive_sim::{DriveSim, Fault, FaultKind, Publish, Scenario, Waypoint};
use cdpr_guard::wire::{decode_sample, encode_command};
use cdpr_wire::{EncoderSample, Frame, TensionCommand};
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
    /// every break event: (cable, seq of the sample it was declared on)
    breaks: Vec<(usize, u64)>,
    /// every cut: (cable, first seq after)
    cuts: Vec<(usize, u64)>,
    /// lowest and highest tension estimate of the first cut cable from the cut to the
    /// declaration (or the end), N
    est_after_cut_n: (f64, f64),
    final_mode: Mode,
    cycles: u64,
    /// smallest and largest true tension of the first cut cable over the 50 ms before the cut, N
    truth_before_cut_n: (f64, f64),
}

/// Runs the guard built from `guard_robot` against a drive simulating `plant_robot`.
fn run_with(
    guard_robot: &cdpr_model::Robot,
    plant_robot: &cdpr_model::Robot,
    sc: &Scenario,
    seed: u64,
) -> Run {
    let (params, safe) = supervisor::model::params_from_robot(guard_robot).unwrap();
    let mut sim = DriveSim::new(plant_robot, sc, seed).unwrap();
    let plant_hash = plant_robot.config_hash();
    let mut sup = Supervisor::new(
        guard_robot,
        SupervisorConfig::default(),
        &safe,
        RecoveryPlanners::from_robot(guard_robot),
    )
    .unwrap();
    let mut out = CycleOutput::default();
    let mut frame = EncoderSample::ZERO;
    let mut cmd: Option<TensionCommand> = None;
    let mut r = Run {
        est_after_cut_n: (f64::INFINITY, f64::NEG_INFINITY),
        truth_before_cut_n: (f64::INFINITY, f64::NEG_INFINITY),
        ..Run::default()
    };
    let cut_cable = sc.faults.iter().find_map(|f| match f.kind {
        FaultKind::CutCable { cable } => Some((cable, f.at_s)),
        _ => None,
    });
    let mut k = 0u64;
    loop {
        let rep = sim.step(cmd.as_ref(), &mut frame);
        if plant_hash != params.config_hash {
            // a mismatched plant is another robot file: the drive stamps its hash; the guard
            // expects its own (a real drive is configured with the guard's robot file)
            frame.header.config_hash = params.config_hash;
            frame.seal();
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
        if k == 1 {
            input.request = OperatorRequest::Arm;
        }
        let now = (rep.t_s * 1e9) as u64 + 200_000;
        sup.step(&input, now, &mut out);
        r.cycles += 1;
        if let Some(i) = out.events.break_detected {
            r.breaks.push((i, s.seq));
        }
        if let Some((c, at)) = cut_cable
            && rep.t_s <= at
            && rep.t_s > at - 0.05
        {
            let t = sim.truth().tension_n[c];
            r.truth_before_cut_n = (r.truth_before_cut_n.0.min(t), r.truth_before_cut_n.1.max(t));
        }
        if let Some((c, at)) = cut_cable
            && rep.t_s > at
            && r.breaks.is_empty()
        {
            let e = out.residuals.tension_est_n[c];
            r.est_after_cut_n = (r.est_after_cut_n.0.min(e), r.est_after_cut_n.1.max(e));
        }
        if std::env::var("DBG").is_ok()
            && (k.is_multiple_of(250) || out.events.break_detected.is_some())
        {
            let n = params.n_cables;
            println!(
                "{k} {:?} est={:.1?} truth={:.1?} votes={:?}",
                out.status.mode,
                &out.residuals.tension_est_n[..n],
                &sim.truth().tension_n[..n],
                &out.residuals.votes[..n],
            );
        }
        cmd = Some(encode_command(
            &out.command,
            7,
            k + 1,
            now,
            params.config_hash,
        ));
        k += 1;
        if rep.done || rep.exit.is_some() {
            break;
        }
    }
    r.cuts = sim
        .truth()
        .cuts
        .iter()
        .map(|c| (c.cable, c.first_seq_after))
        .collect();
    r.final_mode = sup.mode();
    r
}

fn run(sc: &Scenario, seed: u64) -> Run {
    let robot = cdpr_model::Robot::from_toml_path(&sc.robot_path).unwrap();
    run_with(&robot, &robot, sc, seed)
}

/// Declaration delay of the first break in cycles after the cut (panics with `name` when the
/// cut is missed, the wrong cable is named or a break is declared before the cut).
fn first_break_delay(name: &str, r: &Run) -> u64 {
    let (cable, first_seq) = *r.cuts.first().unwrap_or_else(|| panic!("{name}: no cut"));
    let (found, seq) = *r.breaks.first().unwrap_or_else(|| {
        panic!(
            "{name}: cut of cable {cable} not detected (estimate after the cut {:.1?} N)",
            r.est_after_cut_n
        )
    });
    assert!(
        seq >= first_seq,
        "{name}: cable {found} declared broken at seq {seq}, before the cut at seq {first_seq}"
    );
    assert_eq!(found, cable, "{name}: wrong cable named");
    seq + 1 - first_seq
}

/// The stadium corner flight of `stadium_camera_corner_cut` aimed at the box corner farthest
/// from `cable`'s anchor (40 % of the way from home), rest to rest in `flight_s`, `cable`
/// cut `frac` of the way through the flight (`None`: no fault).
fn corner_flight(
    robot: &cdpr_model::Robot,
    cable: usize,
    flight_s: f64,
    cut: Option<f64>,
) -> Scenario {
    let base = scenario("stadium_camera_corner_cut");
    let home = base.waypoints[0].position_in_world_m;
    let bmin = robot.collision_box().min_in_world;
    let bmax = robot.collision_box().max_in_world;
    let a = robot.cables()[cable].anchor_in_world;
    let mut target = [0.0; 3];
    for k in 0..3 {
        // the farther face on each axis
        let corner = if (bmin[k] - a[k]).abs() > (bmax[k] - a[k]).abs() {
            bmin[k]
        } else {
            bmax[k]
        };
        target[k] = home[k] + 0.4 * (corner - home[k]);
    }
    let mut sc = base.clone();
    let t0 = sc.waypoints[0].t_s;
    sc.waypoints[1] = Waypoint {
        t_s: t0 + flight_s,
        position_in_world_m: target,
    };
    sc.faults = cut
        .map(|frac| Fault {
            at_s: t0 + frac * flight_s,
            kind: FaultKind::CutCable { cable },
        })
        .into_iter()
        .collect();
    sc.duration_s = match cut {
        Some(frac) => t0 + frac * flight_s + 0.5,
        None => t0 + flight_s + 1.0,
    };
    sc
}

/// Issue 14 (a): every cable of the stadium camera cut while flying 40 % of the way from home
/// towards the box corner farthest from its anchor (flights of 4.5 s and 6 s, peak 12.3 and
/// 9.2 m/s; cuts 30, 50, 70 and 85 % into the flight, 2.4-12 m/s, the cut cable carrying
/// 54-207 N). Before the windowed winch-model estimates 18 of these 32 cuts were named (the
/// one-sample estimate's ~38 N of noise hid every cut of a cable below ~120 N).
#[test]
fn stadium_corner_flight_cut_of_every_cable_is_named() {
    let robot = cdpr_model::Robot::from_toml_path(scenario("stadium_camera_corner_cut").robot_path)
        .unwrap();
    let mut delays = Vec::new();
    for cable in 0..robot.n_cables() {
        for flight_s in [4.5, 6.0] {
            for frac in [0.3, 0.5, 0.7, 0.85] {
                let sc = corner_flight(&robot, cable, flight_s, Some(frac));
                let r = run(&sc, 300 + cable as u64);
                let name =
                    format!("stadium corner flight {flight_s} s, cable {cable} cut at {frac}");
                let d = first_break_delay(&name, &r);
                assert!(d <= 10, "{name}: declared after {d} cycles");
                delays.push(d);
            }
        }
    }
    delays.sort_unstable();
    println!(
        "stadium corner cuts: {} of {} named, delay p50 {} max {} cycles",
        delays.len(),
        delays.len(),
        delays[delays.len() / 2],
        delays[delays.len() - 1]
    );
}

/// The same corner flights without a fault, to the corner and back, on every cable's
/// corner: the cable whose anchor is left behind unloads to its lower limit (0 N) on the
/// way; no break may be declared.
#[test]
fn stadium_corner_flights_without_fault_raise_no_alarm() {
    let robot = cdpr_model::Robot::from_toml_path(scenario("stadium_camera_corner_cut").robot_path)
        .unwrap();
    for cable in 0..robot.n_cables() {
        for flight_s in [4.5, 6.0] {
            let mut sc = corner_flight(&robot, cable, flight_s, None);
            let back = Waypoint {
                t_s: sc.waypoints[1].t_s + flight_s,
                position_in_world_m: sc.waypoints[0].position_in_world_m,
            };
            sc.waypoints.push(back);
            sc.duration_s = back.t_s + 1.0;
            let r = run(&sc, 400 + cable as u64);
            assert!(
                r.breaks.is_empty(),
                "corner flight of cable {cable} ({flight_s} s): false alarm {:?}",
                r.breaks
            );
            assert_eq!(r.final_mode, Mode::Monitor);
        }
    }
}

/// A robot file with every winch inertia scaled by `inertia`, every winch damping by
/// `damping` and the platform mass by `mass` (the plant the drive simulates; the guard keeps
/// the shipped file).
fn mismatched(path: &std::path::Path, inertia: f64, damping: f64, mass: f64) -> cdpr_model::Robot {
    let text = std::fs::read_to_string(path).unwrap();
    let mut out = String::new();
    for line in text.lines() {
        let scaled = [
            ("winch_inertia_kg_m2", inertia),
            ("winch_damping_nm_s_per_rad", damping),
            ("mass_kg", mass),
        ]
        .iter()
        .find_map(|(key, f)| {
            let rest = line
                .trim_start()
                .strip_prefix(key)?
                .trim_start()
                .strip_prefix('=')?;
            let v: f64 = rest.split('#').next()?.trim().parse().ok()?;
            Some(format!("{key} = {:e}", v * f))
        });
        out.push_str(scaled.as_deref().unwrap_or(line));
        out.push('\n');
    }
    let robot = cdpr_model::Robot::from_toml_str(&out, "mismatched plant").unwrap();
    assert_ne!(
        robot.config_hash(),
        cdpr_model::Robot::from_toml_str(&text, "x")
            .unwrap()
            .config_hash()
    );
    robot
}

/// Lockstep grid on mismatched plants (the drive's `cdpr-model` simulator runs a robot file
/// whose winch inertia (x0.8, x1.25), winch damping (x0.8, x1.25) and platform mass (x0.9,
/// x1.1) differ from the guard's): fault-free flights raise no alarm and cuts are named, on
/// the stadium corner flights and the 200 N prototype from its home pose. (A damping error
/// `dC` biases the winch-model estimate by `dC beta_d / r`: x0.5 on the stadium camera is
/// +100 N at 60 rad/s, so a cut leaves the estimate at 40 % of its level, above the slack
/// threshold; see `docs/detection.md`, not handled yet.)
#[test]
fn mismatched_plants_grid_no_false_alarm_and_cuts_named() {
    let stadium_path = scenario("stadium_camera_corner_cut").robot_path;
    let proto = scenario("prototype_2dof_200n_home_flight");
    let guard_stadium = cdpr_model::Robot::from_toml_path(&stadium_path).unwrap();
    let guard_proto = cdpr_model::Robot::from_toml_path(&proto.robot_path).unwrap();
    let mut delays = Vec::new();
    let mut cases = 0;
    for (k, (inertia, damping, mass)) in [
        (1.25, 1.25, 1.1),
        (0.8, 0.8, 0.9),
        (1.25, 0.8, 0.9),
        (0.8, 1.25, 1.1),
    ]
    .into_iter()
    .enumerate()
    {
        let plant = mismatched(&stadium_path, inertia, damping, mass);
        for cable in 0..guard_stadium.n_cables() {
            let name = format!("stadium x({inertia}, {damping}, {mass}) cable {cable}");
            let sc = corner_flight(&guard_stadium, cable, 6.0, None);
            let r = run_with(&guard_stadium, &plant, &sc, 500 + k as u64);
            assert!(r.breaks.is_empty(), "{name}: false alarm {:?}", r.breaks);
            let sc = corner_flight(&guard_stadium, cable, 6.0, Some(0.5));
            let r = run_with(&guard_stadium, &plant, &sc, 600 + k as u64);
            delays.push(first_break_delay(&name, &r));
            cases += 2;
        }
        let plant = mismatched(&proto.robot_path, inertia, damping, mass);
        let name = format!("prototype_2dof_200n x({inertia}, {damping}, {mass})");
        let r = run_with(&guard_proto, &plant, &proto, 700 + k as u64);
        delays.push(first_break_delay(&name, &r));
        let mut nominal = proto.clone();
        nominal.faults.clear();
        let r = run_with(&guard_proto, &plant, &nominal, 800 + k as u64);
        assert!(r.breaks.is_empty(), "{name}: false alarm {:?}", r.breaks);
        cases += 2;
    }
    delays.sort_unstable();
    println!(
        "mismatched plants: {cases} runs, {} cuts named, delay p50 {} max {} cycles",
        delays.len(),
        delays[delays.len() / 2],
        delays[delays.len() - 1]
    );
    assert!(delays[delays.len() - 1] <= 10, "delays {delays:?}");
}

/// Issue 14 (b): the 200 N prototype started at its home pose flies without a break until
/// its cut, then the cut cable is named.
#[test]
fn prototype_200n_from_home_has_no_break_before_the_cut() {
    let sc = scenario("prototype_2dof_200n_home_flight");
    let r = run(&sc, sc.seed);
    let d = first_break_delay("prototype_2dof_200n_home_flight", &r);
    println!("prototype_2dof_200n_home_flight: named after {d} cycles");
    assert!(d <= 10);
    let mut nominal = sc.clone();
    nominal.faults.clear();
    let r = run(&nominal, sc.seed + 1);
    assert!(r.breaks.is_empty(), "false alarm: {:?}", r.breaks);
    assert_eq!(r.final_mode, Mode::Monitor);
}

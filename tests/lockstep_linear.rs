//! Lockstep grid of the linear recovery with landing (issue 16): suspended robots left with as
//! many cables as DOF after a cut (`prototype_2dof`, `prototype_2dof_200n`, `spatial_cube_4`),
//! every cable cut at several points of a flight, the supervisor core against the drive
//! simulator in process.
//!
//! The plant is `cdpr_drive_sim::DriveSim` (simulated time): `cdpr-model`'s RK4 simulator of the
//! point mass on elastic unilateral cables with the winches, the drive's own nominal controller
//! flying the flight, its encoder model and its cut. No supervisor code is in the plant.
//! Samples and commands travel as wire frames (`cdpr_guard::wire`), as over iceoryx2.
//!
//! Every run must: name the cut cable (within [`MAX_LATENCY_CYCLES`]); select the linear
//! recovery in the break cycle without the fallback alarm, unless the linear branch's
//! break-cycle prediction refused the failure state (logged `refused_*`: the flow would come
//! too close to the box's walls or swing faster than its admission limit), where the fallback
//! must run with its alarm (the safe-point distance is then reported, not required); send the
//! drive only commands whose healthy-cable tensions are inside the robot file's bounds (every
//! `Recovery` / `Hold` command from the cut to the end); keep the plant (the drive's ground
//! truth) inside the collision box; end in `Hold` at rest (true speed below the core's
//! `rest_speed_m_s`), on the linear branch within [`SAFE_POINT_TOLERANCE_M`] of the branch's
//! safe point, at a point the remaining cables hold statically within the robot file's
//! bounds (capacity margin of their wrench zonotope >= 0, structure matrix built here from the
//! robot file's anchors at the true position, `wec_zonotope`). The table (robot, cable, cut time, speed at the cut, strategy, delay, time
//! to rest, distance to the safe point, min tension margin) is printed.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use cdpr_drive_sim::{DriveSim, Publish, Scenario};
use cdpr_guard::wire::{cycle_alarms, decode_sample, encode_command};
use cdpr_wire::{ALARM_FALLBACK, CommandMode as WireMode, EncoderSample, TensionCommand};
use nalgebra::{DMatrix, Vector3};
use supervisor::{
    CycleInput, CycleOutput, Mode, OperatorRequest, PlanKind, RecoveryPlanners, Supervisor,
    SupervisorConfig,
};

/// The core is armed on this drive cycle.
const ARM_CYCLE: u64 = 10;
/// Detection latency bound, cycles (issue 15's harder grids: 10).
const MAX_LATENCY_CYCLES: u64 = 10;
/// Cycles in `Hold` before the end state is judged.
const HOLD_CYCLES: u64 = 300;
/// Simulated time after the cut at which a run ends anyway, s.
const MAX_AFTER_CUT_S: f64 = 12.0;
/// Largest distance of the true rest point from the safe point, m.
const SAFE_POINT_TOLERANCE_M: f64 = 0.01;

fn root() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn robot(name: &str) -> cdpr_model::Robot {
    cdpr_model::Robot::from_toml_path(root().join(format!("configs/robots/{name}.toml"))).unwrap()
}

/// The flight of each robot: a shipped scenario (prototypes) or, for the cube, a rest-to-rest
/// flight of 0.4 m around its home pose written here; and the cut times along it, s.
fn flight(robot_name: &str) -> (Scenario, Vec<f64>) {
    match robot_name {
        "prototype_2dof" => (
            Scenario::from_toml_path(root().join("configs/scenarios/prototype_2dof_break.toml"))
                .unwrap(),
            vec![0.8, 1.1, 1.4, 1.8],
        ),
        "prototype_2dof_200n" => (
            Scenario::from_toml_path(
                root().join("configs/scenarios/prototype_2dof_200n_home_flight.toml"),
            )
            .unwrap(),
            vec![0.9, 1.3, 1.9, 2.3],
        ),
        "spatial_cube_4" => {
            let text = r#"
name = "spatial_cube_4_flight"
description = "cube: home to 0.4 m away and back, one cable cut"
robot = "../robots/spatial_cube_4.toml"
duration_s = 4.0
period_s = 0.001
seed = 41

[trajectory]
waypoints = [
  { t_s = 0.5, position_m = [1.0, -1.0, -1.0] },
  { t_s = 1.7, position_m = [1.3, -0.75, -1.1] },
  { t_s = 2.9, position_m = [1.0, -1.0, -1.0] },
]

[encoder]
angle_noise_counts = 0.5
rate_noise_rad_s = 0.005

[drive]
command_timeout_s = 0.02
bandwidth_hz = 2.0

[[faults]]
at_s = 1.1
kind = "cut_cable"
cable = 0
"#;
            (
                Scenario::from_toml_str(text, "lockstep_linear", &root().join("configs/scenarios"))
                    .unwrap(),
                vec![0.9, 1.3, 2.1, 2.5],
            )
        }
        other => panic!("no flight for {other}"),
    }
}

/// Capacity margin (N) at the true position `p` of the wrench zonotope of the cables not in
/// `detached` within the robot file's bounds, gravity as the external force: the structure
/// matrix is built here from the robot file's anchors, not by the core's kinematics.
fn hold_margin_at(robot: &cdpr_model::Robot, p: [f64; 3], detached: usize) -> f64 {
    let planar = robot.motion().is_planar();
    let n = if planar { 2 } else { 3 };
    let pos = Vector3::from(p);
    let cables: Vec<&cdpr_model::Cable> = robot
        .cables()
        .iter()
        .enumerate()
        .filter(|(i, _)| *i != detached)
        .map(|(_, c)| c)
        .collect();
    let mut s = DMatrix::zeros(n, cables.len());
    for (j, c) in cables.iter().enumerate() {
        let u = (c.anchor_in_world - pos - c.attachment_in_platform)
            .try_normalize(1e-12)
            .expect("platform on an anchor");
        for k in 0..n {
            s[(k, j)] = u[k];
        }
    }
    let lo: Vec<f64> = cables.iter().map(|c| c.tension_min_n).collect();
    let hi: Vec<f64> = cables.iter().map(|c| c.tension_max_n).collect();
    let g = robot.gravity_in_world_m_s2() * robot.mass_kg();
    let w_ext: Vec<f64> = (0..n).map(|k| g[k]).collect();
    let mut z = wec_zonotope::WrenchZonotope::new(n, cables.len()).unwrap();
    z.compute(s.as_view(), &lo, &hi, Some(&w_ext)).unwrap();
    z.capacity_margin(None).unwrap().margin
}

fn norm(v: [f64; 3]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

#[derive(Debug)]
struct Case {
    robot: &'static str,
    cable: usize,
    cut_s: f64,
    cut: Option<(usize, u64)>,
    detected: Option<(usize, u64)>,
    early: Option<(usize, u64)>,
    second: Option<(usize, u64)>,
    plan: PlanKind,
    linear_answer: &'static str,
    fallback_alarm: bool,
    hold_seq: Option<u64>,
    final_mode: Mode,
    min_margin_n: f64,
    non_finite: u64,
    p: [f64; 3],
    v: [f64; 3],
    speed_at_cut: f64,
    min_box_clearance_m: f64,
    safe_point_m: Option<[f64; 3]>,
}

fn run(robot_name: &'static str, cable: usize, cut_s: f64, seed: u64) -> Case {
    let robot = robot(robot_name);
    let (base, _) = flight(robot_name);
    let mut sc = base.with_cut_cable(cable, Some(cut_s)).unwrap();
    sc.duration_s = cut_s + MAX_AFTER_CUT_S;
    let (params, safe) = supervisor::model::params_from_robot(&robot).unwrap();
    let planners = RecoveryPlanners::from_robot(&robot);
    let safe_point_m = planners.linear(cable).map(|l| l.safe_point_m.into());
    let mut sup = Supervisor::new(&robot, SupervisorConfig::default(), &safe, planners).unwrap();
    let mut sim = DriveSim::new(&robot, &sc, seed).unwrap();
    let mut out = CycleOutput::default();
    let mut frame = EncoderSample::ZERO;
    let mut cmd: Option<TensionCommand> = None;
    let mut c = Case {
        robot: robot_name,
        cable,
        cut_s,
        cut: None,
        detected: None,
        early: None,
        second: None,
        plan: PlanKind::None,
        linear_answer: "-",
        fallback_alarm: false,
        hold_seq: None,
        final_mode: Mode::Disarmed,
        min_margin_n: f64::INFINITY,
        non_finite: 0,
        p: [0.0; 3],
        v: [0.0; 3],
        speed_at_cut: 0.0,
        min_box_clearance_m: f64::INFINITY,
        safe_point_m,
    };
    let cbox = robot.collision_box();
    let dims = robot.motion().point_dim();
    // diagnostics: LOCKSTEP_LINEAR_TRACE="robot,cable,cut_s" prints that case's true state
    // and the command every 50 cycles after the cut
    let trace = std::env::var("LOCKSTEP_LINEAR_TRACE").is_ok_and(|v| {
        let f: Vec<&str> = v.split(',').map(str::trim).collect();
        f.len() == 3
            && f[0] == robot_name
            && f[1].parse::<usize>().ok() == Some(cable)
            && f[2].parse::<f64>().is_ok_and(|t| (t - cut_s).abs() < 1e-9)
    });
    let mut k = 0u64;
    loop {
        let rep = sim.step(cmd.as_ref(), &mut frame);
        assert_eq!(rep.publish, Publish::Send, "no stream fault is scheduled");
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
        let truth = sim.truth();
        let cut_done = !truth.cuts.is_empty();
        if cut_done && c.cut.is_none() {
            c.cut = Some((truth.cuts[0].cable, truth.cuts[0].first_seq_after));
            c.speed_at_cut = norm(truth.velocity_in_world_m_s);
        }
        if let Some(b) = out.events.break_detected {
            if let Some((_, first)) = c.detected {
                c.second.get_or_insert((b, s.seq - first));
            } else if cut_done {
                c.detected = Some((b, s.seq));
            } else {
                c.early.get_or_insert((b, s.seq));
            }
        }
        if out.events.plan_selected && c.plan == PlanKind::None {
            c.plan = out.status.plan_kind;
            c.linear_answer = out.events.selection.linear.name();
        }
        if cycle_alarms(&out) & ALARM_FALLBACK != 0 {
            c.fallback_alarm = true;
        }
        if matches!(out.status.mode, Mode::Hold(_)) && c.hold_seq.is_none() {
            c.hold_seq = Some(s.seq);
        }
        let f = encode_command(&out.command, 7, k + 1, now, params.config_hash);
        if cut_done && trace && k.is_multiple_of(50) {
            println!(
                "trace t {:.3} {:?} p {:.4?} v {:.4?} tau {:.2?} mode {} ref {:.3?}",
                rep.t_s,
                out.status.mode,
                truth.position_in_world_m,
                truth.velocity_in_world_m_s,
                &f.tension_n[..robot.n_cables()],
                f.mode,
                out.reference_m
            );
        }
        if cut_done {
            for d in 0..dims {
                let q = truth.position_in_world_m[d];
                c.min_box_clearance_m = c
                    .min_box_clearance_m
                    .min(q - cbox.min_in_world[d])
                    .min(cbox.max_in_world[d] - q);
            }
            for (i, cab) in robot.cables().iter().enumerate() {
                if truth.cuts.iter().any(|x| x.cable == i) {
                    continue;
                }
                let t = f.tension_n[i];
                if !t.is_finite() || !f.torque_nm[i].is_finite() {
                    c.non_finite += 1;
                }
                if f.mode == WireMode::Recovery as u32 || f.mode == WireMode::Hold as u32 {
                    c.min_margin_n = c
                        .min_margin_n
                        .min((t - cab.tension_min_n).min(cab.tension_max_n - t));
                }
            }
        }
        cmd = Some(f);
        k += 1;
        let held_long = c.hold_seq.is_some_and(|h| s.seq >= h + HOLD_CYCLES);
        if rep.done || held_long || c.early.is_some() {
            break;
        }
    }
    let truth = sim.truth();
    c.final_mode = out.status.mode;
    c.p = truth.position_in_world_m;
    c.v = truth.velocity_in_world_m_s;
    c
}

#[test]
fn every_cable_several_cut_times_three_suspended_robots_land_at_the_safe_point() {
    let names: [&'static str; 3] = ["prototype_2dof", "prototype_2dof_200n", "spatial_cube_4"];
    let mut jobs = Vec::new();
    for (ri, name) in names.iter().enumerate() {
        let n = robot(name).n_cables();
        let (_, cuts) = flight(name);
        for cable in 0..n {
            for (ci, &t) in cuts.iter().enumerate() {
                jobs.push((*name, cable, t, 1600 + (ri * 100 + cable * 10 + ci) as u64));
            }
        }
    }
    let filter = std::env::var("LOCKSTEP_LINEAR_ONLY").ok();
    if let Some(f) = &filter {
        jobs.retain(|j| format!("{}:{}", j.0, j.1).starts_with(f.as_str()));
    }
    let cases: Vec<Case> = std::thread::scope(|scope| {
        let hs: Vec<_> = (0..2)
            .map(|w| {
                let jobs = &jobs;
                // the supervisor core and its planners overflow a test thread's 2 MiB stack
                std::thread::Builder::new()
                    .stack_size(64 << 20)
                    .spawn_scoped(scope, move || {
                        jobs.iter()
                            .skip(w)
                            .step_by(2)
                            .map(|&(r, cable, t, seed)| run(r, cable, t, seed))
                            .collect::<Vec<_>>()
                    })
                    .unwrap()
            })
            .collect();
        hs.into_iter().flat_map(|h| h.join().unwrap()).collect()
    });
    let cfg = SupervisorConfig::default();
    println!(
        "| robot | cable | cut s | v at cut m/s | strategy | linear answer | delay cycles | \
         time to rest s | distance to SP m | end |v| m/s | min tension margin N | hold margin N | \
         min box clearance m | end mode |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut failures = Vec::new();
    let mut refusals = Vec::new();
    for c in &cases {
        let robot = robot(c.robot);
        let what = format!("{} cable {} cut at {:.2} s", c.robot, c.cable, c.cut_s);
        let (cut_cable, first_seq) = c
            .cut
            .unwrap_or_else(|| panic!("{what}: the drive never cut"));
        assert_eq!(cut_cable, c.cable, "{what}: the drive cut another cable");
        let delay = c.detected.map(|(_, q)| q + 1 - first_seq);
        let rest_s = match (c.hold_seq, c.detected) {
            (Some(h), Some((_, d))) => Some((h - d) as f64 * 1e-3),
            _ => None,
        };
        let dist = c
            .safe_point_m
            .map(|sp| (Vector3::from(c.p) - Vector3::from(sp)).norm());
        let margin = hold_margin_at(&robot, c.p, c.cable);
        println!(
            "| {} | {} | {:.2} | {:.3} | {} | {} | {} | {} | {} | {:.4} | {:.2} | {:.2} | {:.3} | {} |",
            c.robot,
            c.cable,
            c.cut_s,
            c.speed_at_cut,
            c.plan.name(),
            c.linear_answer,
            delay.map_or("-".into(), |d| d.to_string()),
            rest_s.map_or("-".into(), |t| format!("{t:.3}")),
            dist.map_or("-".into(), |d| format!("{d:.4}")),
            norm(c.v),
            c.min_margin_n,
            margin,
            c.min_box_clearance_m,
            c.final_mode.name(),
        );
        let mut check = |ok: bool, msg: String| {
            if !ok {
                failures.push(format!("{what}: {msg}"));
            }
        };
        check(
            c.early.is_none(),
            format!("break before the cut {:?}", c.early),
        );
        check(
            c.second.is_none(),
            format!("a second break {:?} with one cable cut", c.second),
        );
        check(
            c.detected.map(|d| d.0) == Some(c.cable),
            format!("named {:?}", c.detected),
        );
        check(
            delay.is_some_and(|d| d <= MAX_LATENCY_CYCLES),
            format!("delay {delay:?} cycles"),
        );
        check(c.non_finite == 0, format!("{} non-finite", c.non_finite));
        check(
            c.min_margin_n >= -1e-9,
            format!("healthy tension out of bounds by {:.3} N", -c.min_margin_n),
        );
        check(
            c.min_box_clearance_m >= 0.0,
            format!("left the box by {:.3} m", -c.min_box_clearance_m),
        );
        // the linear strategy applies unless its break-cycle prediction refused the failure
        // state (a logged reason): then the fallback with its alarm, at rest in the box
        let refused = c.linear_answer.starts_with("refused_");
        check(
            (c.plan == PlanKind::Linear && c.linear_answer == "selected" && !c.fallback_alarm)
                || (refused && c.plan == PlanKind::Fallback && c.fallback_alarm),
            format!(
                "plan {} (linear: {}), fallback alarm {}",
                c.plan.name(),
                c.linear_answer,
                c.fallback_alarm
            ),
        );
        check(
            matches!(c.final_mode, Mode::Hold(i) if i == c.cable),
            format!("final mode {:?}", c.final_mode),
        );
        check(
            norm(c.v) < cfg.rest_speed_m_s,
            format!("true speed {:.4} m/s at the end", norm(c.v)),
        );
        check(
            refused || dist.is_some_and(|d| d <= SAFE_POINT_TOLERANCE_M),
            format!("{dist:?} m from the safe point"),
        );
        if refused {
            refusals.push(what.clone());
        }
        check(
            margin >= 0.0,
            format!("the remaining cables do not hold the true rest point (margin {margin:.3})"),
        );
    }
    println!(
        "{} of {} cases refused by the linear prediction (fallback with alarm): {refusals:?}",
        refusals.len(),
        cases.len()
    );
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
    if filter.is_none() {
        assert_eq!(cases.len(), (3 + 3 + 4) * 4);
    }
}

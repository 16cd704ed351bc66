//! Lockstep grid on the 6-DOF IPAnema-class robot (issue 15: every cable x 2 break times x 2
//! speeds): the supervisor core against the drive simulator in process.
//!
//! The plant is `cdpr_drive_sim::DriveSim` (simulated time): `cdpr-model`'s RK4 simulator of
//! the rigid platform on elastic unilateral cables, the drive's own nominal controller flying
//! the shipped path that translates and rotates (`ipanema_2_rotate_cut`), its encoder model
//! and its cut. No supervisor code is in the plant. Samples and commands travel as wire frames
//! (`cdpr_guard::wire`), as over iceoryx2.
//!
//! Every run must: name the cable the drive cut within 5 cycles of its cut (`truth.cuts`);
//! send the drive only commands whose healthy-cable tensions are inside the robot file's
//! bounds (the frames as the drive receives them, every `Recovery` / `Hold` command from the
//! cut to the end: the modes in which the drive applies them); end
//! with the plant (the drive's ground truth, not the core's estimate) inside the collision box
//! and, on the brake-and-hold branch, in `Hold` at rest (true speed below the core's
//! `rest_speed_m_s`, true angular rate below its `rest_angular_rate_rad_s`) at a pose where
//! the 7 remaining cables hold the platform: the capacity margin of their wrench zonotope
//! (structure matrix built here from the robot file's anchors and attachments at the true
//! pose, `wec_zonotope`) is >= 0; the core's pose estimate stays within
//! `MAX_POSITION_ERROR_M` and `MAX_ORIENTATION_ERROR_RAD` of the plant's true pose from the
//! arming to the end. The fallback is accepted only with its alarm
//! (`ALARM_FALLBACK`), as the issue allows. The table (cable, break time, speed, delay cycles,
//! time to rest, min tension margin) is printed.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use cdpr_drive_sim::{DriveSim, Publish, Scenario};
use cdpr_guard::wire::{cycle_alarms, decode_sample, encode_command};
use cdpr_wire::{ALARM_FALLBACK, CommandMode as WireMode, EncoderSample, TensionCommand};
use nalgebra::{DMatrix, Rotation3, Vector3};
use supervisor::{
    CycleInput, CycleOutput, Mode, OperatorRequest, PlanKind, RecoveryPlanners, Supervisor,
    SupervisorConfig,
};

const ROBOT: &str = "ipanema_2";
const BASE: &str = "ipanema_2_rotate_cut";
/// Speed factors of the shipped path (1: as shipped, about 1 m/s and 0.4 rad/s at the peaks;
/// 0.5: the same path in twice the time).
const SPEEDS: [f64; 2] = [1.0, 0.5];
/// Break times on the shipped path's clock, s (scaled with the speed): the middle of the
/// first segment (peak speed, rotating out of home) and the middle of the second (peak
/// speed, rotating through the home orientation).
const BREAKS_S: [f64; 2] = [1.5, 3.5];
/// Start of the path (first waypoint), s: the time scaling keeps it.
const T0_S: f64 = 0.5;
/// The core is armed on this drive cycle.
const ARM_CYCLE: u64 = 10;
/// Detection latency bound, cycles (issue 15).
const MAX_LATENCY_CYCLES: u64 = 5;
/// Cycles in `Hold` before the end state is judged.
const HOLD_CYCLES: u64 = 500;
/// Simulated time after the cut at which a run ends anyway, s.
const MAX_AFTER_CUT_S: f64 = 8.0;
/// Largest distance of the core's position estimate to the plant's true position allowed
/// over a run (flight, cut, braking with slack cables, hold), m. Measured at most 4.3 mm
/// (an estimate fitted to the unwound lengths was off by 1-2 cm, and by 0.16 rad in
/// orientation, after a cut: it ignored the cables' elastic stretch).
const MAX_POSITION_ERROR_M: f64 = 0.01;
/// Largest angle between the core's orientation estimate and the true orientation allowed
/// over a run, rad (measured at most 23 mrad, in the slack transients after upper-cable cuts).
const MAX_ORIENTATION_ERROR_RAD: f64 = 0.05;

fn root() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn robot() -> cdpr_model::Robot {
    cdpr_model::Robot::from_toml_path(root().join(format!("configs/robots/{ROBOT}.toml"))).unwrap()
}

/// The shipped scenario at `speed` (waypoint times stretched by `1 / speed` from `T0_S`),
/// cutting `cable` at `break_s` (shipped clock, stretched the same way).
fn scenario(speed: f64, cable: usize, break_s: f64) -> (Scenario, f64) {
    let base =
        Scenario::from_toml_path(root().join(format!("configs/scenarios/{BASE}.toml"))).unwrap();
    let stretch = |t: f64| T0_S + (t - T0_S) / speed;
    let mut sc = base.clone();
    for w in &mut sc.waypoints {
        w.t_s = stretch(w.t_s);
    }
    let cut_s = stretch(break_s);
    sc.duration_s = cut_s + MAX_AFTER_CUT_S;
    let sc = sc.with_cut_cable(cable, Some(cut_s)).unwrap();
    (sc, cut_s)
}

/// Capacity margin (N, N m) at the true pose `[x, y, z]`, `theta` (rotation vector) of the
/// wrench zonotope of the cables not in `detached`, gravity as the external wrench: the
/// structure matrix is built here from the robot file (unit vector from the attachment point
/// to the anchor, and its moment about the platform origin), not by the core's kinematics.
fn hold_margin_at(
    robot: &cdpr_model::Robot,
    p: [f64; 3],
    theta: [f64; 3],
    detached: &[usize],
) -> f64 {
    let r = Rotation3::new(Vector3::from(theta));
    let pos = Vector3::from(p);
    let attached: Vec<&cdpr_model::Cable> = robot
        .cables()
        .iter()
        .enumerate()
        .filter(|(i, _)| !detached.contains(i))
        .map(|(_, c)| c)
        .collect();
    let m = attached.len();
    let mut s = DMatrix::zeros(6, m);
    for (j, c) in attached.iter().enumerate() {
        let b = r * c.attachment_in_platform;
        let u = (c.anchor_in_world - pos - b)
            .try_normalize(1e-12)
            .expect("platform on an anchor");
        let mom = b.cross(&u);
        for k in 0..3 {
            s[(k, j)] = u[k];
            s[(3 + k, j)] = mom[k];
        }
    }
    let lo: Vec<f64> = attached.iter().map(|c| c.tension_min_n).collect();
    let hi: Vec<f64> = attached.iter().map(|c| c.tension_max_n).collect();
    let g = robot.gravity_in_world_m_s2() * robot.mass_kg();
    let w_ext = [g[0], g[1], g[2], 0.0, 0.0, 0.0];
    let mut z = wec_zonotope::WrenchZonotope::new(6, m).unwrap();
    z.compute(s.as_view(), &lo, &hi, Some(&w_ext)).unwrap();
    z.capacity_margin(None).unwrap().margin
}

fn norm(v: [f64; 3]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

#[derive(Debug)]
struct Case {
    cable: usize,
    break_s: f64,
    speed: f64,
    /// The drive's cut: (cable, first sample seq measured after it).
    cut: Option<(usize, u64)>,
    /// First break declared at or after the cut: (cable, seq).
    detected: Option<(usize, u64)>,
    /// Any break declared before the cut (a false alarm).
    early: Option<(usize, u64)>,
    /// A second break declared after the first (the cut cable is the only one cut): (cable,
    /// cycles after the first).
    second: Option<(usize, u64)>,
    plan: PlanKind,
    fallback_alarm: bool,
    /// Seq of the first sample in `Hold`.
    hold_seq: Option<u64>,
    final_mode: Mode,
    /// Smallest distance of a healthy cable's commanded tension to its bounds, from the cut
    /// to the end, N (negative: out of bounds).
    min_margin_n: f64,
    /// Commands after the cut with a non-finite entry.
    non_finite: u64,
    /// True state at the end.
    p: [f64; 3],
    v: [f64; 3],
    theta: [f64; 3],
    omega: [f64; 3],
    /// True speed / angular rate at the cut.
    speed_at_cut: f64,
    omega_at_cut: f64,
    wrench_clamps: u64,
    /// Wrench clamps counted by the core at the first `Hold` cycle (those after it were
    /// counted while holding).
    clamps_at_hold: Option<u64>,
    /// Smallest distance of the true position to the collision box's walls from the cut to
    /// the end, m (negative: outside).
    min_box_clearance_m: f64,
    /// Largest distance of the core's position estimate to the true position, from the arming
    /// to the end, m.
    max_position_error_m: f64,
    /// Largest angle of the rotation between the core's orientation estimate and the true
    /// orientation, from the arming to the end, rad.
    max_orientation_error_rad: f64,
}

fn run(cable: usize, break_s: f64, speed: f64, seed: u64) -> Case {
    let robot = robot();
    let (sc, cut_s) = scenario(speed, cable, break_s);
    let (params, safe) = supervisor::model::params_from_robot(&robot).unwrap();
    let mut sup = Supervisor::new(
        &robot,
        SupervisorConfig::default(),
        &safe,
        RecoveryPlanners::from_robot(&robot),
    )
    .unwrap();
    let mut sim = DriveSim::new(&robot, &sc, seed).unwrap();
    let mut out = CycleOutput::default();
    let mut frame = EncoderSample::ZERO;
    let mut cmd: Option<TensionCommand> = None;
    let mut c = Case {
        cable,
        break_s: cut_s,
        speed,
        cut: None,
        detected: None,
        early: None,
        second: None,
        plan: PlanKind::None,
        fallback_alarm: false,
        hold_seq: None,
        final_mode: Mode::Disarmed,
        min_margin_n: f64::INFINITY,
        non_finite: 0,
        p: [0.0; 3],
        v: [0.0; 3],
        theta: [0.0; 3],
        omega: [0.0; 3],
        speed_at_cut: 0.0,
        omega_at_cut: 0.0,
        wrench_clamps: 0,
        clamps_at_hold: None,
        min_box_clearance_m: f64::INFINITY,
        max_position_error_m: 0.0,
        max_orientation_error_rad: 0.0,
    };
    let cbox = robot.collision_box();
    // diagnostics: LOCKSTEP_RIGID_TRACE="cable,break_s,speed" (break time on the shipped
    // clock) prints the true state of that case every 50 cycles after the cut
    let trace = std::env::var("LOCKSTEP_RIGID_TRACE").is_ok_and(|v| {
        let f: Vec<f64> = v.split(',').filter_map(|x| x.trim().parse().ok()).collect();
        f.len() == 3
            && f[0] as usize == cable
            && (f[1] - break_s).abs() < 1e-9
            && (f[2] - speed).abs() < 1e-9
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
            c.omega_at_cut = norm(truth.angular_rate_rad_s);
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
        }
        if cycle_alarms(&out) & ALARM_FALLBACK != 0 {
            c.fallback_alarm = true;
        }
        if matches!(out.status.mode, Mode::Hold(_)) && c.hold_seq.is_none() {
            c.hold_seq = Some(s.seq);
            c.clamps_at_hold = Some(out.counters.wrench_clamps);
        }
        // the estimate against the plant's truth (rotation of the estimate relative to it)
        if k > ARM_CYCLE {
            let dp: f64 = (0..3)
                .map(|d| (out.estimate.position_m[d] - truth.position_in_world_m[d]).powi(2))
                .sum::<f64>()
                .sqrt();
            let r_est = Rotation3::new(Vector3::from(out.estimate.orientation_rad));
            let r_true = Rotation3::new(Vector3::from(truth.orientation_rad));
            let dr = (r_true.inverse() * r_est).angle();
            c.max_position_error_m = c.max_position_error_m.max(dp);
            c.max_orientation_error_rad = c.max_orientation_error_rad.max(dr);
        }
        // the frame the drive receives next cycle
        let f = encode_command(&out.command, 7, k + 1, now, params.config_hash);
        if cut_done && trace && k.is_multiple_of(50) {
            println!(
                "trace cable {cable} cut {cut_s:.2} s: t {:.3} {:?} p {:.3?} v {:.3?} theta {:.3?} \
                 omega {:.3?} ref {:.3?} clamps {}",
                rep.t_s,
                out.status.mode,
                truth.position_in_world_m,
                truth.velocity_in_world_m_s,
                truth.orientation_rad,
                truth.angular_rate_rad_s,
                out.reference_m,
                out.counters.wrench_clamps
            );
        }
        if cut_done {
            for d in 0..3 {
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
                // the drive applies the tensions in Recovery / Hold only (Monitor: advisory
                // zeros before the detection; SafeStop: its local stop)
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
    c.theta = truth.orientation_rad;
    c.omega = truth.angular_rate_rad_s;
    c.wrench_clamps = out.counters.wrench_clamps;
    c
}

#[test]
fn every_cable_two_break_times_two_speeds_on_the_6dof_robot() {
    let robot = robot();
    let cfg = SupervisorConfig::default();
    let cb = robot.collision_box();
    let mut jobs = Vec::new();
    for cable in 0..robot.n_cables() {
        for (bi, &b) in BREAKS_S.iter().enumerate() {
            for (si, &v) in SPEEDS.iter().enumerate() {
                jobs.push((cable, b, v, 1500 + (cable * 4 + bi * 2 + si) as u64));
            }
        }
    }
    // two workers (the CI host's cores); each takes every other job
    let cases: Vec<Case> = std::thread::scope(|scope| {
        let hs: Vec<_> = (0..2)
            .map(|w| {
                let jobs = &jobs;
                scope.spawn(move || {
                    jobs.iter()
                        .skip(w)
                        .step_by(2)
                        .map(|&(cable, b, v, seed)| run(cable, b, v, seed))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        hs.into_iter().flat_map(|h| h.join().unwrap()).collect()
    });
    println!(
        "| cable | break s | speed x | v at cut m/s | w at cut rad/s | plan | delay cycles | \
         time to rest s | min tension margin N | end |v| m/s | end |w| rad/s | hold margin N | \
         wrench clamps | clamps in Hold | min box clearance m | end mode | \
         2nd break (cable, cycles after) | max est. position error mm | \
         max est. orientation error mrad |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut failures = Vec::new();
    for c in &cases {
        let what = format!(
            "cable {} cut at {:.2} s, speed x{}",
            c.cable, c.break_s, c.speed
        );
        let (cut_cable, first_seq) = c
            .cut
            .unwrap_or_else(|| panic!("{what}: the drive never cut"));
        assert_eq!(cut_cable, c.cable, "{what}: the drive cut another cable");
        let delay = c.detected.map(|(_, q)| q + 1 - first_seq);
        let rest_s = match (c.hold_seq, c.detected) {
            (Some(h), Some((_, d))) => Some((h - d) as f64 * 1e-3),
            _ => None,
        };
        let detached = [c.cable];
        let margin = hold_margin_at(&robot, c.p, c.theta, &detached);
        println!(
            "| {} | {:.2} | {} | {:.2} | {:.2} | {} | {} | {} | {:.1} | {:.4} | {:.4} | {:.2} | {} | {} | {:.3} | {} | {} | {:.2} | {:.2} |",
            c.cable,
            c.break_s,
            c.speed,
            c.speed_at_cut,
            c.omega_at_cut,
            c.plan.name(),
            delay.map_or("-".into(), |d| d.to_string()),
            rest_s.map_or("-".into(), |t| format!("{t:.3}")),
            c.min_margin_n,
            norm(c.v),
            norm(c.omega),
            margin,
            c.wrench_clamps,
            c.clamps_at_hold
                .map_or("-".into(), |h| (c.wrench_clamps - h).to_string()),
            c.min_box_clearance_m,
            c.final_mode.name(),
            c.second.map_or("-".into(), |(b, k)| format!("{b}, {k}")),
            c.max_position_error_m * 1e3,
            c.max_orientation_error_rad * 1e3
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
        check(
            c.non_finite == 0,
            format!("{} non-finite commands", c.non_finite),
        );
        check(
            c.max_position_error_m <= MAX_POSITION_ERROR_M
                && c.max_orientation_error_rad <= MAX_ORIENTATION_ERROR_RAD,
            format!(
                "pose estimate off the truth by {:.1} mm, {:.1} mrad",
                c.max_position_error_m * 1e3,
                c.max_orientation_error_rad * 1e3
            ),
        );
        check(
            c.min_margin_n >= -1e-9,
            format!("healthy tension out of bounds by {:.3} N", -c.min_margin_n),
        );
        check(
            cb.contains(&c.p),
            format!("true position {:?} outside the box", c.p),
        );
        match c.plan {
            PlanKind::RigidBrake => {
                check(
                    matches!(c.final_mode, Mode::Hold(i) if i == c.cable),
                    format!("final mode {:?}", c.final_mode),
                );
                check(
                    norm(c.v) < cfg.rest_speed_m_s,
                    format!("true speed {:.4} m/s at the end", norm(c.v)),
                );
                check(
                    norm(c.omega) < cfg.rest_angular_rate_rad_s,
                    format!("true angular rate {:.4} rad/s at the end", norm(c.omega)),
                );
                check(
                    margin >= -1e-6 * (1.0 + robot.mass_kg() * 9.81),
                    format!("the 7 cables do not hold the true rest pose (margin {margin:.3})"),
                );
            }
            PlanKind::Fallback => check(c.fallback_alarm, "fallback without its alarm".into()),
            other => check(false, format!("plan {}", other.name())),
        }
    }
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
    assert_eq!(cases.len(), robot.n_cables() * 4);
}

//! Property test of issue 15 on random 8-cable 6-DOF designs: the supervisor core in lockstep
//! with the drive simulator, a random flight that translates and rotates, a random cut.
//!
//! Designs (seeded, `DESIGNS` accepted ones): anchors on a rectangular frame (half widths
//! `FRAME_X_M` x `FRAME_Y_M`, height `FRAME_H_M`), each anchor slid from its corner along one
//! of the frame's horizontal edges by up to `ANCHOR_SLIDE_M`; attachments on a box platform
//! (half sizes `BOX_XY_M` x `BOX_XY_M` x `BOX_Z_M`) on the edge of its bottom face (upper
//! cables) or top face (lower cables), turned by `+-TWIST_DEG` (alternating) from the
//! direction of the cable's anchor, as the shipped `ipanema_2`; mass `MASS_KG` (solid box
//! inertia), tension bounds `T_MIN_N` / `T_MAX_N`. Each design is written as a robot file and
//! loaded through the config validator (`Robot::from_toml_str`).
//!
//! Feasibility oracle (independent of the supervisor): at the home pose the platform's weight
//! is held with every tension inside its bounds by `cdpr-model`'s tension distribution
//! (`static_equilibrium`) and the capacity margin of the 8-cable wrench zonotope
//! (`wec-zonotope`, structure matrix built here from the robot file) is >= 0; along the whole
//! random flight (every 10 ms of the drive's reference, `cdpr_drive_sim::trajectory`) the
//! wrench the motion needs (`M xi_dot + c - w_ext`, `cdpr-model`'s dynamics) is distributed
//! with every tension at least `FLIGHT_MARGIN` of its range from its bounds. Draws that fail
//! are rejected and counted (printed).
//!
//! Each accepted design flies its random path (3 random waypoints, random orientations up to
//! `ROT_MAX_RAD` per axis, random segment times) on `cdpr_drive_sim::DriveSim` (the plant: no
//! supervisor code), samples and commands as wire frames, with a random cable cut at a random
//! time. Asserted per design: the cut cable is the one named, and no other break is declared
//! (one cable is cut); every command the drive
//! receives in `Recovery` / `Hold` after the cut has every healthy-cable tension inside the
//! robot file's bounds; no non-finite command; at the end either the platform (the drive's
//! ground truth) in `Hold` at rest (true speed and angular rate below the core's rest
//! thresholds), inside the collision box, held by the 7 remaining cables (capacity margin of
//! their wrench zonotope at the true pose >= 0), or the fallback plan with `ALARM_FALLBACK`
//! raised. The table is printed (run with `--nocapture`).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::fmt::Write as _;

use cdpr_drive_sim::trajectory::reference_pose;
use cdpr_drive_sim::{DriveSim, Publish, Scenario};
use cdpr_guard::wire::{cycle_alarms, decode_sample, encode_command};
use cdpr_model::dynamics::Dynamics;
use cdpr_model::kinematics::Kinematics;
use cdpr_model::tension::{DistributionStatus, distribute_tensions_over, static_equilibrium};
use cdpr_model::{MAX_DOF, Robot};
use cdpr_wire::{ALARM_FALLBACK, CommandMode as WireMode, EncoderSample, TensionCommand};
use nalgebra::{DMatrix, Rotation3, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use supervisor::{
    CycleInput, CycleOutput, Mode, OperatorRequest, PlanKind, RecoveryPlanners, Supervisor,
    SupervisorConfig,
};

/// Accepted designs (one random flight and cut each).
const DESIGNS: usize = 16;
/// Draws allowed in all (accepted + rejected).
const MAX_DRAWS: usize = 400;
/// Base seed of the design draws (draw `k` uses `SEED + k`).
const SEED: u64 = 15_000;
/// Frame half width along x, m.
const FRAME_X_M: (f64, f64) = (1.5, 2.5);
/// Frame half width along y, m.
const FRAME_Y_M: (f64, f64) = (1.2, 2.0);
/// Frame height, m (lower anchors at z = 0).
const FRAME_H_M: (f64, f64) = (2.5, 3.5);
/// Slide of an anchor from its corner along a horizontal frame edge, m.
const ANCHOR_SLIDE_M: (f64, f64) = (0.0, 0.25);
/// Platform half size in x and y, m.
const BOX_XY_M: (f64, f64) = (0.15, 0.25);
/// Platform half height, m.
const BOX_Z_M: (f64, f64) = (0.07, 0.12);
/// Turn of an attachment from its anchor's direction, deg (sign alternates cable to cable).
const TWIST_DEG: (f64, f64) = (30.0, 60.0);
/// Platform mass, kg.
const MASS_KG: (f64, f64) = (6.0, 14.0);
/// Lower tension bound, N.
const T_MIN_N: (f64, f64) = (5.0, 15.0);
/// Upper tension bound, N.
const T_MAX_N: (f64, f64) = (150.0, 300.0);
/// Largest waypoint rotation per axis, rad.
const ROT_MAX_RAD: f64 = 0.2;
/// Smallest distance of a flight tension to its bounds, fraction of the range (oracle).
const FLIGHT_MARGIN: f64 = 0.03;
/// The core is armed on this drive cycle.
const ARM_CYCLE: u64 = 10;
/// Cycles in `Hold` before the end state is judged.
const HOLD_CYCLES: u64 = 500;
/// Simulated time after the cut at which a run ends anyway, s.
const MAX_AFTER_CUT_S: f64 = 8.0;

fn uni(rng: &mut ChaCha8Rng, (lo, hi): (f64, f64)) -> f64 {
    lo + (hi - lo) * rng.random::<f64>()
}

/// One random design with its flight and cut.
#[derive(Debug, Clone)]
struct Draw {
    seed: u64,
    robot_toml: String,
    scenario_toml: String,
    cut_cable: usize,
    cut_s: f64,
    /// Design summary for the table.
    summary: String,
}

fn draw(seed: u64) -> Draw {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let ax = uni(&mut rng, FRAME_X_M);
    let ay = uni(&mut rng, FRAME_Y_M);
    let h = uni(&mut rng, FRAME_H_M);
    let bx = uni(&mut rng, BOX_XY_M);
    let by = uni(&mut rng, BOX_XY_M);
    let bz = uni(&mut rng, BOX_Z_M);
    let twist = uni(&mut rng, TWIST_DEG).to_radians();
    let mass = uni(&mut rng, MASS_KG);
    let tmin = uni(&mut rng, T_MIN_N);
    let tmax = uni(&mut rng, T_MAX_N);
    let (ix, iy, iz) = (
        mass * (4.0 * by * by + 4.0 * bz * bz) / 12.0,
        mass * (4.0 * bx * bx + 4.0 * bz * bz) / 12.0,
        mass * (4.0 * bx * bx + 4.0 * by * by) / 12.0,
    );
    let mut t = String::new();
    writeln!(t, "name = \"random_{seed}\"").unwrap();
    writeln!(t, "motion = \"spatial_rigid_body\"").unwrap();
    writeln!(t, "home_pose = [0.0, 0.0, {}, 0.0, 0.0, 0.0]", h / 2.0).unwrap();
    writeln!(t, "[platform]\nmass_kg = {mass}").unwrap();
    writeln!(
        t,
        "inertia_in_platform_kg_m2 = [[{ix}, 0.0, 0.0], [0.0, {iy}, 0.0], [0.0, 0.0, {iz}]]"
    )
    .unwrap();
    writeln!(t, "gravity_in_world_m_s2 = [0.0, 0.0, -9.81]").unwrap();
    writeln!(
        t,
        "[collision_box]\nmin_corner_in_world_m = [{}, {}, {}]\nmax_corner_in_world_m = [{}, {}, {}]",
        -0.4 * ax,
        -0.4 * ay,
        0.27 * h,
        0.4 * ax,
        0.4 * ay,
        0.73 * h
    )
    .unwrap();
    writeln!(
        t,
        "[[safe_points]]\nname = \"centre\"\nposition_in_world_m = [0.0, 0.0, {}]",
        h / 2.0
    )
    .unwrap();
    // corners in the order of ipanema_2: upper (+,+) (-,+) (-,-) (+,-), then lower
    let corners = [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)];
    for i in 0..8 {
        let (sx, sy) = corners[i % 4];
        let upper = i < 4;
        let slide = uni(&mut rng, ANCHOR_SLIDE_M);
        let (mut x, mut y) = (sx * ax, sy * ay);
        // slide towards the frame's middle along the x edge or the y edge
        if rng.random::<bool>() {
            x -= sx * slide;
        } else {
            y -= sy * slide;
        }
        let z = if upper { h } else { 0.0 };
        // attachment: on the edge of the platform face, turned from the anchor direction
        let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
        let psi = y.atan2(x) + sign * twist;
        let (s, c) = psi.sin_cos();
        let r = (bx / c.abs().max(1e-9)).min(by / s.abs().max(1e-9));
        let za = if upper { -bz } else { bz };
        writeln!(
            t,
            "[[cables]]\nname = \"c{i}\"\nanchor_in_world_m = [{x}, {y}, {z}]\n\
             attachment_in_platform_m = [{}, {}, {za}]\ntension_min_n = {tmin}\n\
             tension_max_n = {tmax}\ndrum_radius_m = 0.04\nwinch_inertia_kg_m2 = 0.005\n\
             winch_damping_nm_s_per_rad = 0.01\nencoder_counts_per_rev = 5242880\n\
             axial_stiffness_n = 40000.0\naxial_damping_n_s = 40.0",
            r * c,
            r * s
        )
        .unwrap();
    }
    // the flight: home -> 2 random poses -> home, random segment times
    let mut wps = vec![(0.5, [0.0, 0.0, h / 2.0], [0.0; 3])];
    let mut tw = 0.5;
    for _ in 0..2 {
        tw += uni(&mut rng, (1.6, 2.6));
        let p = [
            uni(&mut rng, (-0.2, 0.2)) * ax,
            uni(&mut rng, (-0.2, 0.2)) * ay,
            h / 2.0 + uni(&mut rng, (-0.12, 0.12)) * h,
        ];
        let th = [
            uni(&mut rng, (-ROT_MAX_RAD, ROT_MAX_RAD)),
            uni(&mut rng, (-ROT_MAX_RAD, ROT_MAX_RAD)),
            uni(&mut rng, (-ROT_MAX_RAD, ROT_MAX_RAD)),
        ];
        wps.push((tw, p, th));
    }
    tw += uni(&mut rng, (1.6, 2.6));
    wps.push((tw, [0.0, 0.0, h / 2.0], [0.0; 3]));
    let cut_cable = rng.random_range(0..8usize);
    // inside the flight, after the first second of motion
    let cut_s = uni(&mut rng, (1.0, tw - 0.5));
    let mut sc = String::new();
    writeln!(sc, "name = \"random_{seed}_flight\"").unwrap();
    writeln!(sc, "robot = \"random_{seed}.toml\"").unwrap();
    writeln!(sc, "duration_s = {}", cut_s + MAX_AFTER_CUT_S).unwrap();
    writeln!(sc, "seed = {seed}").unwrap();
    writeln!(sc, "[trajectory]\nwaypoints = [").unwrap();
    for (ts, p, th) in &wps {
        writeln!(
            sc,
            "  {{ t_s = {ts}, position_m = [{}, {}, {}], orientation_rad = [{}, {}, {}] }},",
            p[0], p[1], p[2], th[0], th[1], th[2]
        )
        .unwrap();
    }
    writeln!(sc, "]").unwrap();
    writeln!(
        sc,
        "[encoder]\nangle_noise_counts = 0.5\nrate_noise_rad_s = 0.002\n\
         [drive]\nbandwidth_hz = 2.0\ndamping_ratio = 1.0\n\
         [[faults]]\nat_s = {cut_s}\nkind = \"cut_cable\"\ncable = {cut_cable}"
    )
    .unwrap();
    Draw {
        seed,
        robot_toml: t,
        scenario_toml: sc,
        cut_cable,
        cut_s,
        summary: format!(
            "{:.2}x{:.2}x{:.2} m, box {:.2}x{:.2}x{:.2} m, {:.0} deg, {:.1} kg, [{:.1}, {:.0}] N",
            2.0 * ax,
            2.0 * ay,
            h,
            2.0 * bx,
            2.0 * by,
            2.0 * bz,
            twist.to_degrees(),
            mass,
            tmin,
            tmax
        ),
    }
}

/// Capacity margin (N, N m) at pose `[x, y, z]`, `theta` (rotation vector) of the wrench
/// zonotope of the cables not in `detached`, gravity as the external wrench; the structure
/// matrix is built here from the robot file (unit vector from the attachment to the anchor,
/// its moment about the platform origin).
/// `-inf` when the pose is not finite (a platform that flew off) or on an anchor.
fn hold_margin_at(robot: &Robot, p: [f64; 3], theta: [f64; 3], detached: &[usize]) -> f64 {
    if p.iter().chain(theta.iter()).any(|x| !x.is_finite()) {
        return f64::NEG_INFINITY;
    }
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
        let Some(u) = (c.anchor_in_world - pos - b).try_normalize(1e-12) else {
            return f64::NEG_INFINITY;
        };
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

/// Why a draw is rejected, if it is (the feasibility oracle).
fn reject_reason(robot: &Robot, sc: &Scenario) -> Option<String> {
    let n = robot.dof();
    let m = robot.n_cables();
    let home: Vec<f64> = robot.home_pose().to_vec();
    let mut ik = Kinematics::new(robot);
    let eq = static_equilibrium(robot, &mut ik, &home).unwrap();
    if eq.status != DistributionStatus::Feasible {
        return Some("home: no static equilibrium within bounds".into());
    }
    let cm = hold_margin_at(
        robot,
        [home[0], home[1], home[2]],
        [home[3], home[4], home[5]],
        &[],
    );
    if cm < 0.0 {
        return Some(format!("home: capacity margin {cm:.2} < 0"));
    }
    let mut dynm = Dynamics::new(robot);
    let all = (1u16 << m) - 1;
    let t_end = sc.waypoints.last().unwrap().t_s;
    let mut t = sc.waypoints[0].t_s;
    while t <= t_end {
        let r = reference_pose(
            &sc.waypoints,
            &sc.waypoint_orientations_rad,
            robot.motion(),
            t,
        );
        let (x, xi, xd) = (
            r.pose(robot.motion()),
            r.twist(robot.motion()),
            r.twist_rate(robot.motion()),
        );
        dynm.update(&x[..n], &xi[..n]).unwrap();
        let mut mm = [[0.0; MAX_DOF]; MAX_DOF];
        dynm.mass_matrix(&mut mm);
        let mut bias = [0.0; MAX_DOF];
        dynm.bias_wrench(&xi[..n], &mut bias[..n]);
        let mut w = [0.0; MAX_DOF];
        for p in 0..n {
            w[p] = (0..n).map(|q| mm[p][q] * xd[q]).sum::<f64>() - bias[p];
        }
        let mut tau = [0.0; 12];
        let st = distribute_tensions_over(robot, dynm.kinematics(), &w[..n], all, &mut tau[..m])
            .unwrap();
        if st != DistributionStatus::Feasible {
            return Some(format!("flight at {t:.2} s: no tension distribution"));
        }
        for (i, c) in robot.cables().iter().enumerate() {
            let d = (tau[i] - c.tension_min_n).min(c.tension_max_n - tau[i]);
            let need = FLIGHT_MARGIN * (c.tension_max_n - c.tension_min_n);
            if d < need {
                return Some(format!(
                    "flight at {t:.2} s: cable {i} {:.1} N from its bounds (< {need:.1})",
                    d
                ));
            }
        }
        t += 0.01;
    }
    None
}

/// The largest capacity margin of the cables other than `cut` over a 7 x 7 x 7 grid of the
/// collision box at the identity orientation (the oracle's answer to "is there a pose where
/// the remaining cables hold the platform"), N; printed beside the outcome.
fn best_hold_margin_in_box(robot: &Robot, cut: usize) -> f64 {
    let b = robot.collision_box();
    let mut best = f64::NEG_INFINITY;
    for ix in 0..7 {
        for iy in 0..7 {
            for iz in 0..7 {
                let f = |k: usize, i: usize| {
                    b.min_in_world[k] + (b.max_in_world[k] - b.min_in_world[k]) * i as f64 / 6.0
                };
                let p = [f(0, ix), f(1, iy), f(2, iz)];
                best = best.max(hold_margin_at(robot, p, [0.0; 3], &[cut]));
            }
        }
    }
    best
}

fn norm(v: [f64; 3]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

#[derive(Debug)]
struct Case {
    seed: u64,
    summary: String,
    cable: usize,
    cut_s: f64,
    cut: Option<(usize, u64)>,
    detected: Option<(usize, u64)>,
    early: Option<(usize, u64)>,
    second: Option<(usize, u64)>,
    plan: PlanKind,
    fallback_alarm: bool,
    hold_seq: Option<u64>,
    final_mode: Mode,
    /// Smallest distance of a healthy cable's commanded tension to its bounds in the
    /// `Recovery` / `Hold` commands after the cut, N (negative: out of bounds).
    min_margin_n: f64,
    /// `Recovery` / `Hold` commands after the cut with a healthy tension out of bounds.
    out_of_bounds: u64,
    non_finite: u64,
    p: [f64; 3],
    v: [f64; 3],
    theta: [f64; 3],
    omega: [f64; 3],
    speed_at_cut: f64,
    omega_at_cut: f64,
    wrench_clamps: u64,
    robot: Robot,
}

fn run(d: &Draw, robot: &Robot, sc: &Scenario) -> Case {
    let (params, safe) = supervisor::model::params_from_robot(robot).unwrap();
    let mut sup = Supervisor::new(
        robot,
        SupervisorConfig::default(),
        &safe,
        RecoveryPlanners::from_robot(robot),
    )
    .unwrap();
    let mut sim = DriveSim::new(robot, sc, d.seed).unwrap();
    let mut out = CycleOutput::default();
    let mut frame = EncoderSample::ZERO;
    let mut cmd: Option<TensionCommand> = None;
    let mut c = Case {
        seed: d.seed,
        summary: d.summary.clone(),
        cable: d.cut_cable,
        cut_s: d.cut_s,
        cut: None,
        detected: None,
        early: None,
        second: None,
        plan: PlanKind::None,
        fallback_alarm: false,
        hold_seq: None,
        final_mode: Mode::Disarmed,
        min_margin_n: f64::INFINITY,
        out_of_bounds: 0,
        non_finite: 0,
        p: [0.0; 3],
        v: [0.0; 3],
        theta: [0.0; 3],
        omega: [0.0; 3],
        speed_at_cut: 0.0,
        omega_at_cut: 0.0,
        wrench_clamps: 0,
        robot: robot.clone(),
    };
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
        }
        // the frame the drive receives next cycle
        let f = encode_command(&out.command, 7, k + 1, now, params.config_hash);
        if cut_done {
            let applied = f.mode == WireMode::Recovery as u32 || f.mode == WireMode::Hold as u32;
            let mut oob = false;
            for (i, cab) in robot.cables().iter().enumerate() {
                if truth.cuts.iter().any(|x| x.cable == i) {
                    continue;
                }
                let t = f.tension_n[i];
                if !t.is_finite() || !f.torque_nm[i].is_finite() {
                    c.non_finite += 1;
                }
                // the drive applies the tensions in Recovery / Hold only
                if applied {
                    let mg = (t - cab.tension_min_n).min(cab.tension_max_n - t);
                    c.min_margin_n = c.min_margin_n.min(mg);
                    oob |= mg < -1e-9;
                }
            }
            c.out_of_bounds += u64::from(oob);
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
fn random_feasible_6dof_designs_brake_and_hold_or_fall_back_with_the_alarm() {
    let cfg = SupervisorConfig::default();
    // draw until DESIGNS pass the feasibility oracle
    let mut accepted: Vec<(Draw, Robot, Scenario)> = Vec::new();
    let mut rejected: Vec<(u64, String)> = Vec::new();
    let mut seed = SEED;
    while accepted.len() < DESIGNS {
        assert!(
            ((seed - SEED) as usize) < MAX_DRAWS,
            "only {} feasible designs in {MAX_DRAWS} draws",
            accepted.len()
        );
        let d = draw(seed);
        seed += 1;
        // every generated design must pass the config validator
        let robot = Robot::from_toml_str(&d.robot_toml, &format!("random_{}.toml", d.seed))
            .unwrap_or_else(|e| panic!("design {}: validator: {e}\n{}", d.seed, d.robot_toml));
        let sc = Scenario::from_toml_str(
            &d.scenario_toml,
            &format!("random_{}_flight.toml", d.seed),
            std::path::Path::new("."),
        )
        .unwrap_or_else(|e| panic!("design {}: scenario: {e}\n{}", d.seed, d.scenario_toml));
        match reject_reason(&robot, &sc) {
            Some(why) => rejected.push((d.seed, why)),
            None => accepted.push((d, robot, sc)),
        }
    }
    println!(
        "{} draws: {} accepted, {} rejected by the feasibility oracle",
        seed - SEED,
        accepted.len(),
        rejected.len()
    );
    for (s, why) in &rejected {
        println!("  rejected {s}: {why}");
    }
    // two workers (the CI host's cores), each on a large stack (a rigid core is ~0.3 MB)
    let cases: Vec<Case> = std::thread::scope(|scope| {
        let hs: Vec<_> = (0..2)
            .map(|w| {
                let accepted = &accepted;
                std::thread::Builder::new()
                    .stack_size(64 << 20)
                    .spawn_scoped(scope, move || {
                        accepted
                            .iter()
                            .skip(w)
                            .step_by(2)
                            .map(|(d, r, sc)| run(d, r, sc))
                            .collect::<Vec<_>>()
                    })
                    .unwrap()
            })
            .collect();
        hs.into_iter().flat_map(|h| h.join().unwrap()).collect()
    });
    println!(
        "| seed | design (frame, platform, twist, mass, bounds) | cable | cut s | v at cut m/s | \
         w at cut rad/s | plan | alarm | named (delay cycles) | min tension margin N | oob cmds | \
         end |v| m/s | end |w| rad/s | in box | hold margin N | best hold margin in box N | clamps | \
         end mode | 2nd break |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut failures = Vec::new();
    for c in &cases {
        let what = format!(
            "design {} (cable {} cut at {:.2} s)",
            c.seed, c.cable, c.cut_s
        );
        let (cut_cable, first_seq) = c
            .cut
            .unwrap_or_else(|| panic!("{what}: the drive never cut"));
        assert_eq!(cut_cable, c.cable, "{what}: the drive cut another cable");
        let delay = c.detected.map(|(_, q)| q + 1 - first_seq);
        let margin = hold_margin_at(&c.robot, c.p, c.theta, &[c.cable]);
        let inside = c.robot.collision_box().contains(&c.p);
        println!(
            "| {} | {} | {} | {:.2} | {:.2} | {:.2} | {} | {} | {} | {:.1} | {} | {:.4} | {:.4} | {} | {:.2} | {:.2} | {} | {} | {} |",
            c.seed,
            c.summary,
            c.cable,
            c.cut_s,
            c.speed_at_cut,
            c.omega_at_cut,
            c.plan.name(),
            if c.fallback_alarm { "FALLBACK" } else { "-" },
            c.detected
                .map_or("-".into(), |(b, _)| format!("{b} ({})", delay.unwrap_or(0))),
            c.min_margin_n,
            c.out_of_bounds,
            norm(c.v),
            norm(c.omega),
            inside,
            margin,
            best_hold_margin_in_box(&c.robot, c.cable),
            c.wrench_clamps,
            c.final_mode.name(),
            c.second.map_or("-".into(), |(b, k)| format!("{b}, {k}"))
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
            c.detected.map(|d| d.0) == Some(c.cable),
            format!("named {:?}", c.detected),
        );
        check(
            c.second.is_none(),
            format!(
                "a second break (cable, cycles after the first) {:?} with one cable cut",
                c.second
            ),
        );
        check(
            c.non_finite == 0,
            format!("{} non-finite commands", c.non_finite),
        );
        check(
            c.out_of_bounds == 0,
            format!(
                "{} Recovery/Hold commands with a healthy tension out of bounds (worst by {:.3} N)",
                c.out_of_bounds, -c.min_margin_n
            ),
        );
        match c.plan {
            PlanKind::RigidBrake => {
                check(
                    matches!(c.final_mode, Mode::Hold(i) if i == c.cable),
                    format!("final mode {:?}", c.final_mode),
                );
                check(inside, format!("true position {:?} outside the box", c.p));
                check(
                    norm(c.v) < cfg.rest_speed_m_s,
                    format!("true speed {:.4} m/s at the end", norm(c.v)),
                );
                check(
                    norm(c.omega) < cfg.rest_angular_rate_rad_s,
                    format!("true angular rate {:.4} rad/s at the end", norm(c.omega)),
                );
                check(
                    margin >= -1e-6 * (1.0 + c.robot.mass_kg() * 9.81),
                    format!("the 7 cables do not hold the true rest pose (margin {margin:.3})"),
                );
            }
            PlanKind::Fallback => check(c.fallback_alarm, "fallback without its alarm".into()),
            other => check(false, format!("plan {}", other.name())),
        }
    }
    assert_eq!(cases.len(), DESIGNS);
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

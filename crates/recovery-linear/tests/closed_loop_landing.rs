//! Closed loop of the full linear recovery with landing (Fig. 4.2 flow: braking /
//! connecting path, then the sector table and the polynomial law of 4.2.3 to rest at
//! the safe point) on `cdpr_model::sim::Simulator` (elastic unilateral cables,
//! torque-driven winches, RK4 at 0.1 ms; nothing of the plant comes from
//! recovery-linear), for the suspended robots left with as many cables as DOF:
//! `prototype_2dof`, `prototype_2dof_200n` and `spatial_cube_4`, every cable cut at
//! three points of seeded random flights.
//!
//! The planner's tensions become motor torques through
//! `cdpr_model::dynamics::Dynamics::motor_torques` with the planned acceleration, plus
//! the drive's inner loop (tension feedback, winch-rate tracking), as in
//! `closed_loop_model_sim.rs`.
//!
//! Oracles (independent of the planner): every commanded tension in the degraded
//! bounds, the broken cable at 0; the inverse dynamics `tau = S^-1 (m a - m g)` (the
//! robots are left with `n = dof` cables: `S` square, `tau` unique, solved here by LU)
//! along the planned landing law (200 samples) in the bounds; the same inverse
//! dynamics along the flown trajectory (acceleration from the simulator's velocity
//! over each 1 ms cycle) reported as a margin (N); at the end: at rest, holding, at
//! the safe point (distance reported) or short of it with the reason. Reported, not
//! asserted: whether the platform left the collision box during the braking transient
//! (the braking step of 6.2 is not box-aware).
#![allow(
    clippy::needless_range_loop,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::too_many_lines,
    clippy::float_cmp // exact copies of the bounds (tau_min) are expected
)]

use cdpr_model::Robot;
use cdpr_model::dynamics::Dynamics;
use cdpr_model::kinematics::Kinematics;
use cdpr_model::sim::{SimParams, Simulator};
use nalgebra::{DMatrix, DVector};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use recovery_linear::{
    LandingStatus, LinearRecovery, Phase, PlatformState, RecoverySettings, ScenarioAnalyzer,
    SectorTable,
};

/// Inner tension loop gain (dimensionless) and winch-rate loop gain (1/s) of the drive.
const K_TAU: f64 = 2.0;
const K_RATE_1_S: f64 = 200.0;

fn config(name: &str) -> Robot {
    Robot::from_toml_path(format!(
        "{}/../../configs/robots/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

/// Inverse dynamics of the point mass with the intact cables (`n = dof`): tensions
/// `tau` with `S tau = m a - m g` at `x`, all cables (broken: 0). `None` if singular.
fn inverse_dynamics(
    robot: &Robot,
    kin: &mut Kinematics,
    broken: usize,
    x: &[f64],
    a: &[f64],
) -> Option<Vec<f64>> {
    let dof = robot.dof();
    let m = robot.n_cables();
    kin.update(x).ok()?;
    let s = kin.structure_matrix();
    let active: Vec<usize> = (0..m).filter(|i| *i != broken).collect();
    assert_eq!(active.len(), dof, "n = dof cables after the cut");
    let sm = DMatrix::from_fn(dof, dof, |r, c| s[(r, active[c])]);
    let g = robot.gravity_in_world_m_s2();
    let gv = [g.x, g.y, g.z];
    let rhs = DVector::from_fn(dof, |r, _| robot.mass_kg() * (a[r] - gv[r]));
    let t = sm.lu().solve(&rhs)?;
    let mut out = vec![0.0; m];
    for (k, i) in active.iter().enumerate() {
        out[*i] = t[k];
    }
    Some(out)
}

/// Smallest distance (N) of `tau` to the bounds over the intact cables (negative: outside).
fn margin(tau: &[f64], lo: &[f64], hi: &[f64], broken: usize) -> f64 {
    (0..tau.len())
        .filter(|i| *i != broken)
        .map(|i| (tau[i] - lo[i]).min(hi[i] - tau[i]))
        .fold(f64::INFINITY, f64::min)
}

#[derive(Debug)]
struct Outcome {
    time_to_rest_s: Option<f64>,
    landing: LandingStatus,
    end_distance_m: f64,
    end_speed_m_s: f64,
    held: bool,
    left_box: bool,
    /// Smallest commanded-tension margin (N).
    cmd_margin_n: f64,
    /// Smallest inverse-dynamics margin along the planned landing law (N; NaN: no law).
    planned_margin_n: f64,
    /// Smallest inverse-dynamics margin along the flown trajectory (N).
    flown_margin_n: f64,
    /// Same, after the landing law started (N; NaN: no law).
    flown_margin_landing_n: f64,
    landing_duration_s: f64,
    /// Tensions commanded on the first cycle after the cut (N).
    first_tau_n: Vec<f64>,
    /// Cycles in the connecting path.
    cp_cycles: usize,
    /// Phase of the first cycle after the cut.
    first_phase: Phase,
    /// Time when braking ended and the landing began (s; NaN: never).
    brake_end_s: f64,
}

#[derive(Clone, Copy)]
struct Case<'a> {
    robot: &'a Robot,
    broken: usize,
    settings: RecoverySettings,
    table: &'a SectorTable,
}

fn fly(c: &Case<'_>, x0: &[f64], v0: &[f64], t_max: f64) -> Outcome {
    let robot = c.robot;
    let broken = c.broken;
    let settings = c.settings;
    let dof = robot.dof();
    let m = robot.n_cables();
    let mut planner = LinearRecovery::new(robot, &[broken], settings).unwrap();
    planner.attach_sector_table(c.table.clone()).unwrap();
    let (lo, hi) = (
        planner.tension_min_n().to_vec(),
        planner.tension_max_n().to_vec(),
    );
    let sp = settings.safe_point_in_world_m;
    let mut tau = vec![0.0; m];
    planner
        .step(&PlatformState::from_slices(x0, v0).unwrap(), &mut tau)
        .unwrap();
    planner.reset();
    let mut sim = Simulator::new(robot, x0, v0, &tau, SimParams::default()).unwrap();
    sim.cut_cable(broken).unwrap();
    let mut dynm = Dynamics::new(robot);
    let mut kin = Kinematics::new(robot);
    let substeps = (settings.cycle_s / sim.dt_s()).round() as usize;
    let (mut x, mut v) = (vec![0.0; dof], vec![0.0; dof]);
    let mut torque = vec![0.0; m];
    let mut w = vec![0.0; dof];
    let mut bd_geom = vec![0.0; m];
    let g = robot.gravity_in_world_m_s2();
    let gv = [g.x, g.y, g.z];
    let bx = robot.collision_box();
    let (mut rest_since, mut hold_time, mut left_box) = (None, 0.0, false);
    let (mut cmd_margin, mut flown_margin, mut flown_landing) =
        (f64::INFINITY, f64::INFINITY, f64::INFINITY);
    let mut planned_margin = f64::NAN;
    let mut landing_duration = f64::NAN;
    let mut law_seen = false;
    let mut landing_now = false;
    let mut phase = Phase::ConnectingPath;
    let mut first_tau: Vec<f64> = Vec::new();
    let mut cp_cycles = 0;
    let mut first_phase = Phase::Infeasible;
    let mut brake_end = f64::NAN;
    let mut t = 0.0;
    while t < t_max {
        sim.pose(&mut x).unwrap();
        sim.twist(&mut v).unwrap();
        let st = PlatformState::from_slices(&x, &v).unwrap();
        phase = planner.step(&st, &mut tau).unwrap();
        let rep = *planner.report();
        if first_tau.is_empty() {
            first_tau = tau.clone();
            first_phase = phase;
        }
        if phase == Phase::ConnectingPath {
            cp_cycles += 1;
        }
        if brake_end.is_nan() && rep.landing != LandingStatus::NotStarted {
            brake_end = t;
        }
        for i in 0..m {
            if i == broken {
                assert!(tau[i] == 0.0, "broken cable commanded {}", tau[i]);
            } else {
                assert!(
                    tau[i] >= lo[i] && tau[i] <= hi[i],
                    "cable {i} commanded {} outside [{}, {}] at t = {t}",
                    tau[i],
                    lo[i],
                    hi[i]
                );
            }
        }
        cmd_margin = cmd_margin.min(margin(&tau, &lo, &hi, broken));
        if let LandingStatus::Flying { .. } = rep.landing {
            landing_now = true;
            if !law_seen {
                law_seen = true;
                // inverse dynamics along the planned law (the reference the planner tracks)
                let (law, dir) = planner.landing_law().unwrap();
                landing_duration = law.duration_s;
                let mut mg = f64::INFINITY;
                for k in 0..=200 {
                    let (d, _, dd) = law.sample(law.duration_s * f64::from(k) / 200.0);
                    let p: Vec<f64> = (0..dof).map(|r| sp[r] + dir[r] * d).collect();
                    let a: Vec<f64> = (0..dof).map(|r| dir[r] * dd).collect();
                    let tid = inverse_dynamics(robot, &mut kin, broken, &p, &a).unwrap();
                    mg = mg.min(margin(&tid, &lo, &hi, broken));
                }
                planned_margin = mg;
            }
        }
        // planned acceleration (point mass): (S tau + m g) / m, the drive's feed-forward
        dynm.update(&x, &v).unwrap();
        dynm.kinematics()
            .wrench_from_tensions(&tau, &mut w)
            .unwrap();
        let acc: Vec<f64> = (0..dof)
            .map(|k| (w[k] + robot.mass_kg() * gv[k]) / robot.mass_kg())
            .collect();
        dynm.motor_torques(&v, &acc, &tau, &mut torque).unwrap();
        dynm.jacobian().pulley_rates(&v, &mut bd_geom).unwrap();
        for (i, cab) in robot.cables().iter().enumerate() {
            let meas = sim.tensions_n()[i];
            torque[i] += cab.drum_radius_m * K_TAU * (tau[i] - meas)
                + cab.winch_inertia_kg_m2 * K_RATE_1_S * (bd_geom[i] - sim.winch_rates_rad_s()[i]);
        }
        sim.set_torques(&torque).unwrap();
        sim.run_steps(substeps);
        // inverse dynamics of the flown cycle: mean acceleration over the cycle
        let mut v1 = vec![0.0; dof];
        sim.twist(&mut v1).unwrap();
        let a: Vec<f64> = (0..dof)
            .map(|r| (v1[r] - v[r]) / settings.cycle_s)
            .collect();
        if let Some(tid) = inverse_dynamics(robot, &mut kin, broken, &x, &a) {
            let mg = margin(&tid, &lo, &hi, broken);
            // the first cycles after the cut carry the cut transient (elastic cables)
            if t > 0.02 {
                flown_margin = flown_margin.min(mg);
                if landing_now {
                    flown_landing = flown_landing.min(mg);
                }
            }
        }
        if !bx.contains(&x) {
            left_box = true;
        }
        let speed = v.iter().map(|a| a * a).sum::<f64>().sqrt();
        if speed < 1e-3 {
            rest_since.get_or_insert(t);
        } else {
            rest_since = None;
        }
        let done = matches!(
            rep.landing,
            LandingStatus::AtSafePoint | LandingStatus::ShortOfSafePoint { .. }
        );
        if phase == Phase::Hold && done {
            hold_time += settings.cycle_s;
            if hold_time > 0.5 && rest_since.is_some_and(|t0| t - t0 > 0.5) {
                break;
            }
        } else {
            hold_time = 0.0;
        }
        t += settings.cycle_s;
    }
    let end_distance_m = (0..dof).map(|r| (x[r] - sp[r]).powi(2)).sum::<f64>().sqrt();
    Outcome {
        time_to_rest_s: rest_since,
        landing: planner.report().landing,
        end_distance_m,
        end_speed_m_s: v.iter().map(|a| a * a).sum::<f64>().sqrt(),
        held: phase == Phase::Hold,
        left_box,
        cmd_margin_n: cmd_margin,
        planned_margin_n: planned_margin,
        flown_margin_n: flown_margin,
        flown_margin_landing_n: if law_seen { flown_landing } else { f64::NAN },
        landing_duration_s: landing_duration,
        first_tau_n: first_tau,
        cp_cycles,
        first_phase,
        brake_end_s: brake_end,
    }
}

/// Least distance of an analyzer safe point from the intact anchors (m).
const SP_CLEARANCE_M: f64 = 0.2;

/// Settings of the scenario: the thesis's quadrant rule with (6.43) for the planar
/// 2-cable prototypes (6.2; v_max = 1.5 m/s of Table 4) and the radial-force cap of
/// half the weight (the exact LP's bang-bang at 200 N on a 1 kg platform slackens the
/// elastic cables), the exact LP (4.7) for the cube.
fn settings_for(robot: &Robot, sp: [f64; 3]) -> RecoverySettings {
    let mut s = RecoverySettings::new(sp);
    if robot.motion().is_planar() {
        s.method = recovery_linear::ConnectingPathMethod::QuadrantRule { v_max_m_s: 1.5 };
        s.radial_force_max_n = Some(0.5 * robot.mass_kg() * 9.81);
    }
    s
}

/// Safe point of the scenario: the configured one when it holds statically with the
/// cable cut (positive capacity margin), else the analyzer's maximum-margin point.
fn safe_point(robot: &Robot, broken: usize) -> [f64; 3] {
    let mut an = ScenarioAnalyzer::new(robot, &[broken], None).unwrap();
    let planar = robot.motion().is_planar();
    for s in robot.safe_points() {
        let mut q: [f64; 3] = s.position_in_world.into();
        if planar {
            q[2] = 0.0;
        }
        if an.margin(&q).is_some_and(|m| m > 0.0) {
            return q;
        }
    }
    an.safe_point_with_clearance(if planar { 15 } else { 7 }, SP_CLEARANCE_M)
        .unwrap()
        .position_in_world_m
}

/// Table resolution: planar 72 sectors of 5 deg, 1 cm bins; spatial 24 x 12 sectors
/// of 15 deg, 2.5 cm bins.
fn table(robot: &Robot, broken: usize, s: &RecoverySettings) -> SectorTable {
    if robot.motion().is_planar() {
        SectorTable::compute(robot, &[broken], s, 72, 1, 0.01).unwrap()
    } else {
        SectorTable::compute(robot, &[broken], s, 24, 1, 0.025).unwrap()
    }
}

/// Seeded random flights: quintic rest-to-rest lines between two points of the
/// collision box shrunk by 25 % (nominal robot, all cables), duration for a peak speed of
/// 0.3..0.7 m/s; the state at 30, 50 and 70 % of the flight.
fn flight_states(robot: &Robot, rng: &mut ChaCha8Rng, n: usize) -> Vec<(Vec<f64>, Vec<f64>)> {
    let dof = robot.dof();
    let bx = robot.collision_box();
    let mut out = Vec::new();
    for _ in 0..n {
        let pick = |rng: &mut ChaCha8Rng| -> Vec<f64> {
            (0..dof)
                .map(|k| {
                    let (a, b) = (bx.min_in_world[k], bx.max_in_world[k]);
                    let c = 0.5 * (a + b);
                    c + 0.75 * (b - a) * (rng.random::<f64>() - 0.5)
                })
                .collect()
        };
        let (p0, p1) = (pick(rng), pick(rng));
        let dist = (0..dof)
            .map(|k| (p1[k] - p0[k]).powi(2))
            .sum::<f64>()
            .sqrt();
        let vpeak = 0.3 + 0.4 * rng.random::<f64>();
        let dur = (1.875 * dist / vpeak).max(0.2);
        for frac in [0.3, 0.5, 0.7] {
            let x: f64 = frac;
            let s = x * x * x * (10.0 + x * (-15.0 + 6.0 * x));
            let sd = 30.0 * x * x * (1.0 - x) * (1.0 - x) / dur;
            let p = (0..dof).map(|k| p0[k] + s * (p1[k] - p0[k])).collect();
            let v = (0..dof).map(|k| sd * (p1[k] - p0[k])).collect();
            out.push((p, v));
        }
    }
    out
}

struct Summary {
    runs: usize,
    /// Runs whose platform left the collision box at some cycle (braking transients).
    left_box: usize,
    at_sp: usize,
    short: usize,
    not_done: Vec<String>,
    max_end_distance_at_sp_m: f64,
    max_time_to_rest_s: f64,
    min_cmd_margin_n: f64,
    min_planned_margin_n: f64,
    min_flown_margin_n: f64,
    min_flown_landing_margin_n: f64,
}

fn campaign(name: &str, seed: u64, n_flights: usize) -> Summary {
    let robot = config(name);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let states = flight_states(&robot, &mut rng, n_flights);
    let mut sum = Summary {
        runs: 0,
        left_box: 0,
        at_sp: 0,
        short: 0,
        not_done: Vec::new(),
        max_end_distance_at_sp_m: 0.0,
        max_time_to_rest_s: 0.0,
        min_cmd_margin_n: f64::INFINITY,
        min_planned_margin_n: f64::INFINITY,
        min_flown_margin_n: f64::INFINITY,
        min_flown_landing_margin_n: f64::INFINITY,
    };
    println!(
        "\n{name} | cut | failure x | v | landing | T law s | time to rest s | final distance mm | margins N: cmd, planned ID, flown ID (landing)"
    );
    for broken in 0..robot.n_cables() {
        let sp = safe_point(&robot, broken);
        let settings = settings_for(&robot, sp);
        let tab = table(&robot, broken, &settings);
        let case = Case {
            robot: &robot,
            broken,
            settings,
            table: &tab,
        };
        for (x0, v0) in &states {
            let o = fly(&case, x0, v0, 20.0);
            sum.runs += 1;
            println!(
                "{name} | {broken} | {x0:.3?} | {v0:.3?} | {:?} | {:.3} | {:?} | {:.2} | {:.2}, {:.2}, {:.2} ({:.2})",
                o.landing,
                o.landing_duration_s,
                o.time_to_rest_s.map(|t| (t * 1e3).round() / 1e3),
                o.end_distance_m * 1e3,
                o.cmd_margin_n,
                o.planned_margin_n,
                o.flown_margin_n,
                o.flown_margin_landing_n
            );
            sum.min_cmd_margin_n = sum.min_cmd_margin_n.min(o.cmd_margin_n);
            let ok_rest = o.held && o.end_speed_m_s < 1e-3;
            if o.left_box {
                sum.left_box += 1;
            }
            match o.landing {
                LandingStatus::AtSafePoint if ok_rest => {
                    sum.at_sp += 1;
                    sum.max_end_distance_at_sp_m =
                        sum.max_end_distance_at_sp_m.max(o.end_distance_m);
                    sum.max_time_to_rest_s = sum
                        .max_time_to_rest_s
                        .max(o.time_to_rest_s.unwrap_or(f64::NAN));
                    if o.planned_margin_n.is_finite() {
                        sum.min_planned_margin_n = sum.min_planned_margin_n.min(o.planned_margin_n);
                    }
                    sum.min_flown_margin_n = sum.min_flown_margin_n.min(o.flown_margin_n);
                    if o.flown_margin_landing_n.is_finite() {
                        sum.min_flown_landing_margin_n =
                            sum.min_flown_landing_margin_n.min(o.flown_margin_landing_n);
                    }
                }
                LandingStatus::ShortOfSafePoint { .. } if ok_rest => sum.short += 1,
                _ => sum
                    .not_done
                    .push(format!("cut {broken} x0 {x0:.3?} v0 {v0:.3?}: {o:?}")),
            }
        }
    }
    println!(
        "{name}: {} runs, {} at the SP (max final distance {:.2} mm, max time to rest {:.2} s), {} short of it, {} not at rest, {} left the collision box on the way; margins N: cmd {:.3}, planned ID {:.3}, flown ID {:.3} (landing {:.3})",
        sum.runs,
        sum.at_sp,
        sum.max_end_distance_at_sp_m * 1e3,
        sum.max_time_to_rest_s,
        sum.short,
        sum.not_done.len(),
        sum.left_box,
        sum.min_cmd_margin_n,
        sum.min_planned_margin_n,
        sum.min_flown_margin_n,
        sum.min_flown_landing_margin_n
    );
    for s in &sum.not_done {
        println!("NOT AT REST: {s}");
    }
    sum
}

fn assert_summary(name: &str, s: &Summary) {
    assert!(
        s.not_done.is_empty(),
        "{name}: runs not at rest: {:?}",
        s.not_done
    );
    assert!(s.at_sp > 0, "{name}: no run landed at the safe point");
    assert!(
        s.max_end_distance_at_sp_m < 5e-3,
        "{name}: landed {} m from the SP",
        s.max_end_distance_at_sp_m
    );
    assert!(
        s.min_cmd_margin_n >= 0.0,
        "{name}: commanded tension out of bounds"
    );
    assert!(
        s.min_planned_margin_n >= 0.0,
        "{name}: planned landing law needs tensions outside the bounds ({} N)",
        s.min_planned_margin_n
    );
}

#[test]
fn prototype_2dof_every_cut_lands() {
    let s = campaign("prototype_2dof", 16, 3);
    assert_summary("prototype_2dof", &s);
}

#[test]
fn prototype_2dof_200n_every_cut_lands() {
    let s = campaign("prototype_2dof_200n", 17, 3);
    assert_summary("prototype_2dof_200n", &s);
}

#[test]
fn spatial_cube_4_every_cut_lands() {
    let s = campaign("spatial_cube_4", 18, 2);
    assert_summary("spatial_cube_4", &s);
}

/// The thesis's prototype tests A-D of 7.1 (A3 cut, SP (0.65, 0.85) of Table 4). The
/// thesis prints no numeric failure state (only the quadrant of the velocity, Figs.
/// 7.9-7.12, and "less than 1 s from the detection to a steady position"): the states
/// here put the velocity in the printed quadrant (0.5 m/s) at two failure points below
/// the SP. Checked against the thesis's description of each test: A and B select A1 at
/// the proportional tension (6.43) and A2 at `tau_min`; C selects the weight (both
/// cables at `tau_min`); D brakes at once (no connecting path). Printed: the time to the
/// end of braking (the thesis's end: steady where braking ends) and to rest at the SP
/// after the landing law (not in the thesis).
#[test]
fn prototype_thesis_tests_a_to_d() {
    let robot = config("prototype_2dof");
    let sp = [0.65, 0.85, 0.0];
    let settings = settings_for(&robot, sp);
    let tab = table(&robot, 2, &settings);
    let case = Case {
        robot: &robot,
        broken: 2,
        settings,
        table: &tab,
    };
    let s = 0.5 / 2f64.sqrt();
    println!(
        "\nthesis test | failure x | v | first-cycle tensions N | first phase | CP cycles | braking ends s | law s | at rest s | final distance mm | margins N: cmd, planned ID, flown ID"
    );
    // failure points: A, B below-left of the SP (no braking force exists at the cut: the
    // connecting path runs, as in Figs. 7.9-7.10); C above the SP (the weight both brakes
    // v_o and pushes towards the SP, Fig. 7.11); D below-left, moving away from the SP
    for (name, v0, points) in [
        (
            "A (4th quadrant)",
            [0.45, -0.218],
            [[0.40, 0.70], [0.35, 0.75]],
        ),
        (
            "B (4th quadrant, steep)",
            [0.218, -0.45],
            [[0.40, 0.70], [0.35, 0.75]],
        ),
        ("C (1st quadrant)", [s, s], [[0.60, 1.00], [0.50, 0.98]]),
        ("D (3rd quadrant)", [-s, -s], [[0.40, 0.70], [0.55, 0.60]]),
    ] {
        for x0 in points {
            let o = fly(&case, &x0, &v0, 20.0);
            println!(
                "{name} | {x0:?} | {v0:.3?} | {:.2?} | {:?} | {} | {:.3} | {:.3} | {:?} | {:.3} | {:.2}, {:.2}, {:.2}",
                o.first_tau_n,
                o.first_phase,
                o.cp_cycles,
                o.brake_end_s,
                o.landing_duration_s,
                o.time_to_rest_s,
                o.end_distance_m * 1e3,
                o.cmd_margin_n,
                o.planned_margin_n,
                o.flown_margin_n
            );
            let ctx = format!("test {name} at {x0:?}");
            assert_eq!(o.landing, LandingStatus::AtSafePoint, "{ctx}: {o:?}");
            assert!(
                o.held && o.end_speed_m_s < 1e-3 && o.end_distance_m < 5e-3,
                "{ctx}: {o:?}"
            );
            assert!(o.planned_margin_n >= 0.0, "{ctx}: {o:?}");
            let (lo, hi) = (1.0, 20.0);
            match name.as_bytes()[0] {
                b'A' | b'B' => assert!(
                    o.first_phase == Phase::ConnectingPath
                        && o.first_tau_n[0] > lo
                        && o.first_tau_n[0] < hi
                        && o.first_tau_n[1] == lo,
                    "{ctx}: A1 proportional, A2 at tau_min: {:?}",
                    o.first_tau_n
                ),
                b'C' => {
                    // moving up, the weight with the cables gives a force opposing v here: 6.2
                    // phase 1 brakes at once; the connecting path of Fig. 7.11 is the flow
                    // without that test (chapter 4: connecting path first), where the rule
                    // must select the weight
                    let mut s4 = settings;
                    s4.brake_first_if_possible = false;
                    let c4 = Case {
                        settings: s4,
                        ..case
                    };
                    let o4 = fly(&c4, &x0, &v0, 20.0);
                    println!(
                        "{name}, connecting path first | {x0:?} | {v0:.3?} | {:.2?} | {:?} | {} | {:.3} | {:.3} | {:?} | {:.3}",
                        o4.first_tau_n,
                        o4.first_phase,
                        o4.cp_cycles,
                        o4.brake_end_s,
                        o4.landing_duration_s,
                        o4.time_to_rest_s,
                        o4.end_distance_m * 1e3
                    );
                    assert!(
                        o4.first_phase == Phase::ConnectingPath
                            && o4.first_tau_n[0] == lo
                            && o4.first_tau_n[1] == lo,
                        "{ctx}: the weight selected: {:?}",
                        o4.first_tau_n
                    );
                    assert_eq!(o4.landing, LandingStatus::AtSafePoint, "{ctx}: {o4:?}");
                    assert!(
                        o4.end_distance_m < 5e-3 && o4.end_speed_m_s < 1e-3,
                        "{ctx}: {o4:?}"
                    );
                }
                _ => assert_eq!(
                    o.first_phase,
                    Phase::StraightLine,
                    "{ctx}: test D brakes at once"
                ),
            }
        }
    }
}

/// The spatial cube of 4.3.3: cable D cut at 60 % of the line (0.4, -0.8, -0.5) ->
/// (1.7, -1, -1.6) m flown in T = 1 s at constant velocity, the safe point of 4.3.3
/// (x_S = 1 - sqrt3/3, y_S = -1 + sqrt3/3, z = -1.169 m; anchor D at (a, -a, 0), not the
/// printed (a, a, 0): see the config). The thesis stops where braking ends ("the end
/// effector will not stop exactly in the Safe Point", 4.3.2) and prints no times; here
/// the landing law then flies to the SP.
#[test]
fn spatial_cube_thesis_failure_lands_at_the_safe_point() {
    let robot = config("spatial_cube_4");
    let sp: [f64; 3] = robot.safe_points()[0].position_in_world.into();
    let settings = settings_for(&robot, sp);
    let tab = table(&robot, 3, &settings);
    let case = Case {
        robot: &robot,
        broken: 3,
        settings,
        table: &tab,
    };
    let (xi, xf) = ([0.4, -0.8, -0.5], [1.7, -1.0, -1.6]);
    let x0: Vec<f64> = (0..3).map(|k| xi[k] + 0.6 * (xf[k] - xi[k])).collect();
    let v0: Vec<f64> = (0..3).map(|k| xf[k] - xi[k]).collect();
    let o = fly(&case, &x0, &v0, 20.0);
    println!(
        "\n4.3.3 cube, D cut at 60 % T: first phase {:?}, CP cycles {}, braking ends {:.3} s, landing law {:.3} s, at rest {:?} s, final distance {:.3} mm, margins N: cmd {:.2}, planned ID {:.2}, flown ID {:.2} (landing {:.2}), left the box {}",
        o.first_phase,
        o.cp_cycles,
        o.brake_end_s,
        o.landing_duration_s,
        o.time_to_rest_s,
        o.end_distance_m * 1e3,
        o.cmd_margin_n,
        o.planned_margin_n,
        o.flown_margin_n,
        o.flown_margin_landing_n,
        o.left_box
    );
    assert!(
        o.cp_cycles > 0,
        "4.3.3: the failure needs a connecting path"
    );
    assert_eq!(o.landing, LandingStatus::AtSafePoint, "{o:?}");
    assert!(
        o.held && o.end_speed_m_s < 1e-3 && o.end_distance_m < 5e-3,
        "{o:?}"
    );
    assert!(o.planned_margin_n >= 0.0, "{o:?}");
}

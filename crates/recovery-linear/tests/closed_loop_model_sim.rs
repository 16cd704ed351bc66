//! Closed loop on `cdpr_model::sim::Simulator` (elastic unilateral cables,
//! torque-driven winches T = i beta_dd + c beta_dot + r f, RK4 at 0.1 ms): the
//! planner's tensions become motor torques through
//! `cdpr_model::dynamics::Dynamics::motor_torques` (2.10 / 6.25 / 6.26) with the
//! planned acceleration `(S tau + w_ext) / m`. The planner sees the simulator's
//! pose and twist. A drive-level inner loop (tension feedback, winch-rate
//! tracking) sits under the planner, as on a real torque-controlled drive. Every sample: commanded tensions in bounds, broken cable at
//! 0; every run: at rest (|v| < 1 mm/s) inside the residual workspace.
#![allow(
    clippy::needless_range_loop,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic
)]

mod common;

use cdpr_model::Robot;
use cdpr_model::dynamics::Dynamics;
use cdpr_model::sim::{SimParams, Simulator};
use common::config;
use recovery_linear::{
    ConnectingPathMethod, LinearRecovery, Phase, PlatformState, RecoverySettings,
};

/// Inner tension loop gain (dimensionless) and winch-rate loop gain (1/s) of the drive.
const K_TAU: f64 = 2.0;
const K_RATE_1_S: f64 = 200.0;

struct Outcome {
    time_to_rest_s: Option<f64>,
    peak_cmd_n: Vec<f64>,
    peak_sim_n: Vec<f64>,
    end: Vec<f64>,
    end_speed: f64,
    in_ws: bool,
    left_box: bool,
}

fn run(
    robot: &Robot,
    settings: RecoverySettings,
    broken: usize,
    x0: &[f64],
    v0: &[f64],
    t_max: f64,
) -> Outcome {
    let dof = robot.dof();
    let m = robot.n_cables();
    let mut planner = LinearRecovery::new(robot, &[broken], settings).unwrap();
    let (lo, hi) = (
        planner.tension_min_n().to_vec(),
        planner.tension_max_n().to_vec(),
    );
    let mut tau = vec![0.0; m];
    planner
        .step(&PlatformState::from_slices(x0, v0).unwrap(), &mut tau)
        .unwrap();
    planner.reset();
    let mut sim = Simulator::new(robot, x0, v0, &tau, SimParams::default()).unwrap();
    sim.cut_cable(broken).unwrap();
    let mut dynm = Dynamics::new(robot);
    let substeps = (settings.cycle_s / sim.dt_s()).round() as usize;
    let (mut x, mut v) = (vec![0.0; dof], vec![0.0; dof]);
    let mut torque = vec![0.0; m];
    let (mut peak_cmd, mut peak_sim) = (vec![0.0_f64; m], vec![0.0_f64; m]);
    let (mut rest_since, mut hold_time, mut in_ws, mut left_box) = (None, 0.0, false, false);
    let g = robot.gravity_in_world_m_s2();
    let bx = robot.collision_box();
    let mut t = 0.0;
    while t < t_max {
        sim.pose(&mut x).unwrap();
        sim.twist(&mut v).unwrap();
        let st = PlatformState::from_slices(&x, &v).unwrap();
        let phase = planner.step(&st, &mut tau).unwrap();
        in_ws = planner.report().in_residual_workspace;
        for i in 0..m {
            if i == broken {
                assert!(tau[i] == 0.0);
            } else {
                assert!(
                    tau[i] >= lo[i] && tau[i] <= hi[i],
                    "cable {i} {} at t={t}",
                    tau[i]
                );
            }
            peak_cmd[i] = peak_cmd[i].max(tau[i]);
        }
        // planned acceleration (point mass): (S tau + m g) / m
        dynm.update(&x, &v).unwrap();
        let mut w = vec![0.0; dof];
        dynm.kinematics()
            .wrench_from_tensions(&tau, &mut w)
            .unwrap();
        let gv = [g.x, g.y, g.z];
        let acc: Vec<f64> = (0..dof)
            .map(|k| (w[k] + robot.mass_kg() * gv[k]) / robot.mass_kg())
            .collect();
        dynm.motor_torques(&v, &acc, &tau, &mut torque).unwrap();
        // drive-level inner loop (the planner commands tensions): tension feedback from the
        // load cell and winch-rate tracking of the geometric rate J xdot keep the elastic
        // cables taut and the tensions on command
        let mut bd_geom = vec![0.0; m];
        dynm.jacobian().pulley_rates(&v, &mut bd_geom).unwrap();
        for (i, c) in robot.cables().iter().enumerate() {
            let meas = sim.tensions_n()[i];
            torque[i] += c.drum_radius_m * K_TAU * (tau[i] - meas)
                + c.winch_inertia_kg_m2 * K_RATE_1_S * (bd_geom[i] - sim.winch_rates_rad_s()[i]);
        }
        sim.set_torques(&torque).unwrap();
        for _ in 0..substeps {
            sim.step();
            for i in 0..m {
                peak_sim[i] = peak_sim[i].max(sim.tensions_n()[i]);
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
        if phase == Phase::Hold {
            hold_time += settings.cycle_s;
            if hold_time > 1.0 && rest_since.is_some_and(|t0| t - t0 > 1.0) {
                break;
            }
        } else {
            hold_time = 0.0;
        }
        t += settings.cycle_s;
    }
    let end_speed = v.iter().map(|a| a * a).sum::<f64>().sqrt();
    Outcome {
        time_to_rest_s: rest_since,
        peak_cmd_n: peak_cmd,
        peak_sim_n: peak_sim,
        end: x,
        end_speed,
        in_ws,
        left_box,
    }
}

fn check(ctx: &str, o: &Outcome) -> f64 {
    let t = o.time_to_rest_s.unwrap_or_else(|| {
        panic!(
            "{ctx}: never at rest, end {:?} speed {}",
            o.end, o.end_speed
        )
    });
    assert!(
        o.end_speed < 1e-3 && o.in_ws && !o.left_box,
        "{ctx}: end {:?} speed {} ws {} left {}",
        o.end,
        o.end_speed,
        o.in_ws,
        o.left_box
    );
    t
}

#[test]
fn model_simulator_closed_loop_all_three_robots() {
    println!(
        "\ncdpr-model simulator | case | time to rest s | peak commanded N | peak simulated N | end pose"
    );
    // planar square (4.2.4 limits, 7.5 N cap): each cable broken, four failure states
    let sq = config("planar_square_4_ch4");
    for broken in 0..4 {
        let sp = sq.safe_points()[broken].position_in_world;
        let mut s = RecoverySettings::new([sp.x, sp.y, 0.0]);
        s.tension_max_after_failure_n = Some(7.5);
        for (x0, v0) in [
            ([0.378, 0.125], [0.694, -0.251]),
            ([0.0, 0.0], [0.5, 0.0]),
            ([-0.4, 0.3], [0.0, -0.6]),
            ([0.5, -0.5], [-0.3, 0.4]),
        ] {
            let o = run(&sq, s, broken, &x0, &v0, 20.0);
            let t = check(&format!("square broken {broken} {x0:?} {v0:?}"), &o);
            println!(
                "square | broken {broken}, x0 {x0:?}, v0 {v0:?} | {t:.3} | {:.2?} | {:.2?} | {:.3?}",
                o.peak_cmd_n, o.peak_sim_n, o.end
            );
        }
    }
    // spatial cube of 4.3.3, cable D broken, failure at 60 % of the line in 1 s (constant velocity)
    let cube = config("spatial_cube_4");
    let sp = cube.safe_points()[0].position_in_world;
    let o = run(
        &cube,
        RecoverySettings::new([sp.x, sp.y, sp.z]),
        3,
        &[1.18, -0.92, -1.16],
        &[1.3, -0.2, -1.1],
        20.0,
    );
    let t = check("cube thesis failure", &o);
    println!(
        "cube | D broken, 4.3.3 failure | {t:.3} | {:.2?} | {:.2?} | {:.3?}",
        o.peak_cmd_n, o.peak_sim_n, o.end
    );
    // prototype, A3 broken, tests A-D (+ 2nd quadrant), quadrant rule
    let proto = config("prototype_2dof");
    let sp = proto.safe_points()[0].position_in_world;
    let mut s = RecoverySettings::new([sp.x, sp.y, 0.0]);
    s.method = ConnectingPathMethod::QuadrantRule { v_max_m_s: 1.5 };
    s.radial_force_max_n = Some(5.0);
    for (name, v0) in [
        ("A", [0.45, -0.25]),
        ("B", [0.25, -0.45]),
        ("C", [0.35, 0.35]),
        ("D", [-0.35, -0.35]),
        ("Q2", [-0.35, 0.35]),
    ] {
        for x0 in [[0.30, 0.70], [0.55, 0.55]] {
            let o = run(&proto, s, 2, &x0, &v0, 20.0);
            let t = check(&format!("prototype test {name} {x0:?}"), &o);
            println!(
                "prototype | test {name}, x0 {x0:?}, v0 {v0:?} | {t:.3} | {:.2?} | {:.2?} | {:.3?}",
                o.peak_cmd_n, o.peak_sim_n, o.end
            );
        }
    }
}

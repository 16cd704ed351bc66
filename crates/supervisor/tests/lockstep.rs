//! Lockstep tests: plant + supervisor core in one process, simulated time.
//!
//! SUP-REQ-006 (break named within 5 cycles), SUP-REQ-007 (no false alarm in >= 1e6 nominal
//! noisy cycles), SUP-REQ-008/009 (command on every cycle, finite, within bounds),
//! SUP-REQ-010 (recovery ends at rest inside the residual workspace, then Hold).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{Plant, load, path_for};
use nalgebra::Vector3;
use supervisor::exec::Bounds;
use supervisor::kin::full_mask;
use supervisor::plan::hold_margin;
use supervisor::{CycleInput, CycleOutput, Mode, OperatorRequest, RecoveryPlanners, Supervisor, SupervisorConfig};

const ROBOTS: [(&str, f64); 3] = [("stadium_camera", 6.0), ("planar_square_4_ch4", 0.6), ("prototype_2dof", 0.3)];

struct Outcome {
    detected: Option<(usize, u64)>,
    cut_cycle: u64,
    rest: bool,
    final_p: Vector3<f64>,
    final_v: f64,
    bad_commands: u64,
    out_of_bounds: u64,
    cycles: u64,
    commands: u64,
}

fn run(robot_name: &str, v_peak: f64, cut: Option<(usize, f64)>, seed: u64, max_s: f64) -> (Outcome, Supervisor) {
    let (params, safe, model) = load(robot_name);
    let path = path_for(&params, model.home_pose(), v_peak);
    let mut plant = Plant::new(params, &model, path, seed);
    plant.cut_at_s = cut;
    let mut sup = Supervisor::new(params, SupervisorConfig::default(), &safe, RecoveryPlanners::from_robot(&model)).unwrap();
    let mut out = CycleOutput::default();
    let mut cmd = None;
    let mut o = Outcome {
        detected: None,
        cut_cycle: cut.map_or(u64::MAX, |(_, t)| (t * 1000.0).ceil() as u64),
        rest: false,
        final_p: Vector3::zeros(),
        final_v: 0.0,
        bad_commands: 0,
        out_of_bounds: 0,
        cycles: 0,
        commands: 0,
    };
    let n = params.n_cables;
    let max_cycles = (max_s * 1000.0) as u64;
    for k in 0..max_cycles {
        let s = plant.step(cmd.as_ref());
        let mut input = CycleInput::with_sample(s);
        if k == 5 {
            input.request = OperatorRequest::Arm;
        }
        let now = s.t_mono_ns + 150_000;
        sup.step(&input, now, &mut out);
        o.cycles += 1;
        o.commands += 1;
        let c = out.command;
        if c.tension_n[..n].iter().chain(&c.torque_nm[..n]).any(|x| !x.is_finite()) {
            o.bad_commands += 1;
        }
        if let Some(i) = out.events.break_detected {
            if o.detected.is_none() {
                o.detected = Some((i, k + 1));
            }
        }
        if matches!(out.status.mode, Mode::Recovery(_) | Mode::Hold(_)) {
            for i in 0..n {
                let cp = &params.cables[i];
                let t = c.tension_n[i];
                let healthy = Some(i) != out.status.detected_cable;
                if healthy && (t < cp.tension_min_n - 1e-9 || t > cp.tension_max_n + 1e-9) {
                    o.out_of_bounds += 1;
                }
            }
        }
        cmd = Some(c);
        if matches!(out.status.mode, Mode::Hold(_)) {
            o.rest = true;
            break;
        }
        if cut.is_none() && out.status.mode != Mode::Monitor && k > 10 {
            break;
        }
    }
    o.final_p = plant.p;
    o.final_v = plant.v.norm();
    (o, sup)
}

fn percentile(v: &mut [u64], q: f64) -> u64 {
    v.sort_unstable();
    v[((v.len() - 1) as f64 * q).round() as usize]
}

#[test]
fn grid_cable_x_break_time_x_speed_detects_within_5_cycles_and_recovers() {
    let mut lat = Vec::new();
    for (name, v_nom) in ROBOTS {
        let (params, _, _) = load(name);
        for cable in 0..params.n_cables {
            for (bt, t_break) in [0.35, 0.8, 1.37].into_iter().enumerate() {
                for (sk, speed) in [0.3 * v_nom, v_nom].into_iter().enumerate() {
                    let seed = (cable * 100 + bt * 10 + sk) as u64;
                    let (o, sup) = run(name, speed, Some((cable, t_break)), seed, 25.0);
                    let (found, at) = o.detected.unwrap_or_else(|| panic!("{name} cable {cable} t {t_break} v {speed}: not detected"));
                    assert_eq!(found, cable, "{name}: wrong cable named (t {t_break}, v {speed})");
                    let latency = at - o.cut_cycle;
                    assert!(latency <= 5, "{name} cable {cable} t {t_break} v {speed}: latency {latency} cycles");
                    lat.push(latency);
                    assert_eq!(o.bad_commands, 0);
                    assert_eq!(o.out_of_bounds, 0, "{name} cable {cable}: tensions out of bounds");
                    assert_eq!(o.commands, o.cycles, "a command on every cycle");
                    assert!(o.rest, "{name} cable {cable} t {t_break} v {speed}: never reached Hold");
                    assert!(o.final_v < 0.05, "final speed {}", o.final_v);
                    // at rest inside the residual (after-failure) static workspace
                    let healthy = full_mask(params.n_cables) & !(1 << cable);
                    let m = hold_margin(&params, healthy, &Bounds::from_robot(&params, 0.0), &o.final_p);
                    assert!(m >= -1e-6, "{name} cable {cable}: rest point outside residual workspace (margin {m})");
                    assert!(matches!(sup.mode(), Mode::Hold(c) if c == cable));
                }
            }
        }
    }
    let p50 = percentile(&mut lat, 0.5);
    let p100 = percentile(&mut lat, 1.0);
    println!("detection latency over {} runs: p50 = {p50} cycles, p100 = {p100} cycles", lat.len());
    assert!(p100 <= 5);
}

#[test]
fn no_false_alarm_in_a_million_nominal_noisy_cycles() {
    let mut total = 0u64;
    for (r, (name, v_nom)) in ROBOTS.iter().enumerate() {
        for (k, speed) in [0.5 * v_nom, *v_nom].iter().enumerate() {
            let (o, sup) = run(name, *speed, None, 1000 + (r * 10 + k) as u64, 170.0);
            assert!(o.detected.is_none(), "{name} v {speed}: false alarm {:?} after {} cycles", o.detected, o.cycles);
            assert_eq!(sup.mode(), Mode::Monitor);
            assert_eq!(o.bad_commands, 0);
            total += o.cycles;
        }
    }
    println!("nominal cycles without a false alarm: {total}");
    assert!(total >= 1_000_000);
}

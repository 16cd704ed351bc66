//! Lockstep false-alarm campaign on the test plant of `common` (elastic cables, winches,
//! quantised encoders, rate noise, sinusoidal paths at two speeds on three robots):
//! SUP-REQ-007, no false alarm in >= 1e6 nominal noisy cycles.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{Plant, load, path_for};
use nalgebra::Vector3;
use supervisor::{
    CycleInput, CycleOutput, Mode, OperatorRequest, RecoveryPlanners, Supervisor, SupervisorConfig,
};

const ROBOTS: [(&str, f64); 3] = [
    ("stadium_camera", 6.0),
    ("planar_square_4_ch4", 0.6),
    ("prototype_2dof", 0.3),
];

#[allow(dead_code)] // fields kept for failure messages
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

fn run(
    robot_name: &str,
    v_peak: f64,
    cut: Option<(usize, f64)>,
    seed: u64,
    max_s: f64,
) -> (Outcome, Supervisor) {
    let (params, safe, model) = load(robot_name);
    let path = path_for(&params, model.home_pose(), v_peak);
    let mut plant = Plant::new(params, &model, path, seed);
    plant.cut_at_s = cut;
    let mut sup = Supervisor::new(
        params,
        SupervisorConfig::default(),
        &safe,
        RecoveryPlanners::from_robot(&model),
    )
    .unwrap();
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
        if c.tension_n[..n]
            .iter()
            .chain(&c.torque_nm[..n])
            .any(|x| !x.is_finite())
        {
            o.bad_commands += 1;
        }
        if let (Some(i), None) = (out.events.break_detected, o.detected) {
            o.detected = Some((i, k + 1));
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

#[allow(dead_code)]
fn percentile(v: &mut [u64], q: f64) -> u64 {
    v.sort_unstable();
    v[((v.len() - 1) as f64 * q).round() as usize]
}

#[test]
fn no_false_alarm_in_a_million_nominal_noisy_cycles() {
    let mut total = 0u64;
    for (r, (name, v_nom)) in ROBOTS.iter().enumerate() {
        for (k, speed) in [0.5 * v_nom, *v_nom].iter().enumerate() {
            let (o, sup) = run(name, *speed, None, 1000 + (r * 10 + k) as u64, 170.0);
            assert!(
                o.detected.is_none(),
                "{name} v {speed}: false alarm {:?} after {} cycles",
                o.detected,
                o.cycles
            );
            assert_eq!(sup.mode(), Mode::Monitor);
            assert_eq!(o.bad_commands, 0);
            total += o.cycles;
        }
    }
    println!("nominal cycles without a false alarm: {total}");
    assert!(total >= 1_000_000);
}

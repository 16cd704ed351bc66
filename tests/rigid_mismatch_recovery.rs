//! Rigid-body brake-and-hold on mismatched plants (issue 14 on `ipanema_2`): the guard core,
//! told the cut at its onset (`Supervisor::declare_external_fault`, the campaign's oracle,
//! so detection plays no part), in lockstep with `cdpr_drive_sim::DriveSim` on a plant drawn
//! from the campaign's default mismatch ranges (`MismatchRanges::default`: mass +-10 %,
//! inertia +-20 %, winch inertia x[1, 6], friction, EA x[0.5, 2], geometry errors, noise,
//! one-sample delay), flying the shipped path that translates and rotates
//! (`ipanema_2_rotate_cut`) with a cut of a random cable at a random time.
//!
//! The endpoints are the campaign's, measured on the plant's ground truth (not the core's
//! estimate): the platform leaves the collision box; a healthy cable below `tau_min - max(10 %
//! tau_min, 1 % tau_max)` or above `tau_max` for more than 20 ms; not at rest at the end
//! (speed >= 20 mm/s or angular rate >= 0.05 rad/s). Every command the core sends after the
//! cut must keep the healthy tensions inside the robot file's bounds.
//!
//! Asserted (16 draws): every command after the cut keeps the healthy tensions inside the
//! robot file's bounds; every run ends in `Hold` at rest (true speed and angular rate below
//! the core's rest thresholds).
//! Before the stretch-rate filter (`STRETCH_RATE_FILTER_TIME_S` in `supervisor::rigid`)
//! none of the first 12 draws passed: 7 ended in `SafeStop` with the plant pulling kN (the
//! command chattered between the bounds and diverged), 5 still in `Recovery` (4 of them
//! moving). Not asserted, printed: the campaign's
//! endpoints (box, slack and over-limit > 20 ms), still lost in most draws (see
//! BENCHMARKS.md, issue 14, "Rigid recovery on mismatched plants").
//!
//! `RIGID_MISMATCH_TRACE=<case>` prints that case's true state after the cut;
//! `RIGID_MISMATCH_ONLY=<component>[,..]` keeps one mismatch component (diagnostics, nothing
//! asserted); `RIGID_MISMATCH_CASES=<n>` sets the number of draws.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use cdpr_drive_sim::{DriveSim, Mismatch, MismatchRanges, Scenario};
use cdpr_guard::wire::{decode_sample, encode_command};
use cdpr_wire::{EncoderSample, TensionCommand};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use supervisor::{
    CycleInput, CycleOutput, Mode, OperatorRequest, RecoveryPlanners, Supervisor, SupervisorConfig,
};

const ROBOT: &str = "ipanema_2";
const BASE: &str = "ipanema_2_rotate_cut";
const ARM_CYCLE: u64 = 10;
const AFTER_CUT_S: f64 = 6.0;
const VIOLATION_CYCLES: u32 = 20;

fn root() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[derive(Debug, Default)]
struct Case {
    index: u32,
    cable: usize,
    cut_s: f64,
    left_box: Option<(f64, [f64; 3])>,
    min_z_below_box_m: f64,
    slack: Option<(usize, f64)>,
    over: Option<(usize, f64)>,
    not_at_rest: bool,
    end_speed: f64,
    end_rate: f64,
    end_mode: String,
    outcome: String,
    cmd_margin_n: f64,
    max_true_n: f64,
    min_true_n: f64,
    mismatch: String,
}

fn run(index: u32, robot_toml: &str, robot: &cdpr_model::Robot, trace: bool) -> Case {
    let mut rng = ChaCha8Rng::seed_from_u64(0x5eed_0000 + u64::from(index));
    let n = robot.n_cables();
    let cable = rng.random_range(0..n);
    let cut_s = rng.random_range(1.0..6.0);
    let m = Mismatch::draw(robot, &ranges(), &mut rng).unwrap();
    let plant = m.plant_robot(robot_toml, "ipanema_2 plant").unwrap();
    let base =
        Scenario::from_toml_path(root().join(format!("configs/scenarios/{BASE}.toml"))).unwrap();
    let mut sc = base.clone();
    sc.duration_s = cut_s + AFTER_CUT_S;
    let sc = sc.with_cut_cable(cable, Some(cut_s)).unwrap();
    let mut sim = DriveSim::with_mismatch(robot, &plant, &sc, 7 + u64::from(index), &m).unwrap();
    let (_, safe) = supervisor::model::params_from_robot(robot).unwrap();
    let mut sup = Supervisor::new(
        robot,
        SupervisorConfig::default(),
        &safe,
        RecoveryPlanners::from_robot(robot),
    )
    .unwrap();
    let mut c = Case {
        index,
        cable,
        cut_s,
        cmd_margin_n: f64::INFINITY,
        min_true_n: f64::INFINITY,
        mismatch: format!(
            "mass x{:.2} winch x[{}]",
            m.mass_scale,
            m.cables
                .iter()
                .map(|c| format!("{:.1}", c.winch_inertia_scale))
                .collect::<Vec<_>>()
                .join(",")
        ),
        ..Case::default()
    };
    let cbox = robot.collision_box();
    let lo: Vec<f64> = robot.cables().iter().map(|c| c.tension_min_n).collect();
    let hi: Vec<f64> = robot.cables().iter().map(|c| c.tension_max_n).collect();
    let tlow: Vec<f64> = robot
        .cables()
        .iter()
        .map(|c| (c.tension_min_n - (0.1 * c.tension_min_n).max(0.01 * c.tension_max_n)).max(1e-3))
        .collect();
    let mut slack_run = vec![0u32; n];
    let mut over_run = vec![0u32; n];
    let mut out = CycleOutput::default();
    let mut frame = EncoderSample::ZERO;
    let mut cmd: Option<TensionCommand> = None;
    let mut declared = false;
    let mut last_moving = 0.0;
    let mut k = 0u64;
    let hash = robot.config_hash();
    loop {
        let t_before = sim.t_s();
        let injecting = !declared && t_before + 1e-12 >= cut_s;
        let rep = sim.step(cmd.as_ref(), &mut frame);
        if injecting {
            sup.declare_external_fault(cable, frame.header.seq).unwrap();
            declared = true;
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
        if out.events.plan_selected && c.outcome.is_empty() {
            c.outcome = format!(
                "{:?}/{:?}",
                out.events.selection.rigid, out.status.plan_kind
            );
        }
        cmd = Some(encode_command(&out.command, 7, k + 1, now, hash));
        let st = *sim.plant().state();
        if declared {
            if matches!(out.status.mode, Mode::Recovery(_) | Mode::Hold(_)) {
                for i in (0..n).filter(|&i| i != cable) {
                    let t = out.command.tension_n[i];
                    c.cmd_margin_n = c.cmd_margin_n.min(t - lo[i]).min(hi[i] - t);
                }
            }
            let p = st.position_in_world_m;
            if !cbox.contains(&p) && c.left_box.is_none() {
                c.left_box = Some((st.t_s - cut_s, p));
            }
            let bmin = cbox.min_in_world[2];
            c.min_z_below_box_m = c.min_z_below_box_m.max(bmin - p[2]);
            for i in (0..n).filter(|&i| i != cable) {
                let t = st.tension_n[i];
                c.max_true_n = c.max_true_n.max(t);
                c.min_true_n = c.min_true_n.min(t);
                slack_run[i] = if t < tlow[i] { slack_run[i] + 1 } else { 0 };
                over_run[i] = if t > hi[i] { over_run[i] + 1 } else { 0 };
                if slack_run[i] > VIOLATION_CYCLES && c.slack.is_none() {
                    c.slack = Some((i, st.t_s - cut_s));
                }
                if over_run[i] > VIOLATION_CYCLES && c.over.is_none() {
                    c.over = Some((i, st.t_s - cut_s));
                }
            }
            if trace
                && (if st.t_s - cut_s < 0.1 {
                    k.is_multiple_of(2)
                } else {
                    k.is_multiple_of(50)
                })
            {
                let tt: Vec<String> = (0..n).map(|i| format!("{:.0}", st.tension_n[i])).collect();
                let tc: Vec<String> = (0..n)
                    .map(|i| format!("{:.0}", out.command.tension_n[i]))
                    .collect();
                println!(
                    "t+{:.3} {:?} p [{:.3} {:.3} {:.3}] th [{:.2} {:.2} {:.2}] v {:.2} w {:.2} est [{:.3} {:.3} {:.3}] ref [{:.3} {:.3} {:.3}] true [{}] cmd [{}]",
                    st.t_s - cut_s,
                    out.status.mode,
                    p[0],
                    p[1],
                    p[2],
                    st.orientation_rad[0],
                    st.orientation_rad[1],
                    st.orientation_rad[2],
                    norm(st.velocity_in_world_m_s),
                    norm(st.angular_rate_rad_s),
                    out.estimate.position_m[0],
                    out.estimate.position_m[1],
                    out.estimate.position_m[2],
                    out.reference_m[0],
                    out.reference_m[1],
                    out.reference_m[2],
                    tt.join(" "),
                    tc.join(" "),
                );
            }
        }
        if norm(st.velocity_in_world_m_s) >= 0.02 || norm(st.angular_rate_rad_s) >= 0.05 {
            last_moving = st.t_s;
        }
        c.end_speed = norm(st.velocity_in_world_m_s);
        c.end_rate = norm(st.angular_rate_rad_s);
        k += 1;
        if rep.done {
            c.not_at_rest = last_moving >= st.t_s - 0.0015;
            break;
        }
    }
    c.end_mode = format!("{:?}", sup.mode());
    c
}

/// The campaign's default ranges; `RIGID_MISMATCH_ONLY=<field>[,<field>]` keeps only those
/// (diagnostics: one mismatch component at a time).
fn ranges() -> MismatchRanges {
    let d = MismatchRanges::default();
    let Ok(only) = std::env::var("RIGID_MISMATCH_ONLY") else {
        return d;
    };
    let mut r = MismatchRanges::zero();
    for f in only.split(',') {
        match f.trim() {
            "mass" => r.mass_scale = d.mass_scale,
            "inertia" => r.inertia_scale = d.inertia_scale,
            "com" => r.com_offset_m = d.com_offset_m,
            "winch" => r.winch_inertia_scale = d.winch_inertia_scale,
            "viscous" => r.winch_viscous_scale = d.winch_viscous_scale,
            "coulomb" => r.winch_coulomb_frac = d.winch_coulomb_frac,
            "ea" => r.ea_scale = d.ea_scale,
            "damping" => r.cable_damping_scale = d.cable_damping_scale,
            "anchor" => r.anchor_error_m = d.anchor_error_m,
            "attach" => r.attachment_error_m = d.attachment_error_m,
            "drum" => r.drum_radius_rel = d.drum_radius_rel,
            "noise" => r.encoder_noise_scale = d.encoder_noise_scale,
            "torque" => r.torque_noise_frac = d.torque_noise_frac,
            "delay" => r.sensor_delay_probability = 1.0,
            "none" => {}
            other => panic!("unknown mismatch component {other}"),
        }
    }
    r
}

fn norm(v: [f64; 3]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn cases() -> u32 {
    std::env::var("RIGID_MISMATCH_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(16)
}

#[test]
fn oracle_cuts_on_mismatched_plants_end_held_inside_bounds() {
    std::thread::Builder::new()
        .stack_size(64 << 20)
        .spawn(body)
        .unwrap()
        .join()
        .unwrap();
}

fn body() {
    let path = root().join(format!("configs/robots/{ROBOT}.toml"));
    let robot_toml = std::fs::read_to_string(&path).unwrap();
    let robot = cdpr_model::Robot::from_toml_path(&path).unwrap();
    let trace: Option<u32> = std::env::var("RIGID_MISMATCH_TRACE")
        .ok()
        .and_then(|v| v.parse().ok());
    let mut lost = 0;
    let mut all = Vec::new();
    for index in 0..cases() {
        if trace.is_some_and(|t| t != index) {
            continue;
        }
        let c = run(index, &robot_toml, &robot, trace == Some(index));
        let is_lost =
            c.left_box.is_some() || c.slack.is_some() || c.over.is_some() || c.not_at_rest;
        lost += u32::from(is_lost);
        println!(
            "case {:2} cable {} cut {:.2}s {} | box {:?} below {:.3} | slack {:?} over {:?} | rest {} ({:.3} m/s {:.3} rad/s) {} | cmd margin {:.2} true [{:.1}, {:.1}] | {}",
            c.index,
            c.cable,
            c.cut_s,
            c.outcome,
            c.left_box.map(|(t, p)| (
                format!("{t:.3}"),
                format!("[{:.2} {:.2} {:.2}]", p[0], p[1], p[2])
            )),
            c.min_z_below_box_m,
            c.slack.map(|(i, t)| (i, format!("{t:.3}"))),
            c.over.map(|(i, t)| (i, format!("{t:.3}"))),
            !c.not_at_rest,
            c.end_speed,
            c.end_rate,
            c.end_mode,
            c.cmd_margin_n,
            c.min_true_n,
            c.max_true_n,
            c.mismatch,
        );
        all.push(c);
    }
    println!("lost {lost} of {} (campaign endpoints)", all.len());
    if trace.is_some() || std::env::var("RIGID_MISMATCH_ONLY").is_ok() {
        return;
    }
    let cfg = SupervisorConfig::default();
    let mut failures = Vec::new();
    for c in &all {
        if c.cmd_margin_n < -1e-9 {
            failures.push(format!(
                "case {}: commanded tension {:.3} N outside the bounds",
                c.index, c.cmd_margin_n
            ));
        }
        if !c.end_mode.starts_with("Hold") {
            failures.push(format!("case {}: ends in {}", c.index, c.end_mode));
        }
        if !(c.end_speed < cfg.rest_speed_m_s && c.end_rate < cfg.rest_angular_rate_rad_s) {
            failures.push(format!(
                "case {}: not at rest at the end ({:.4} m/s, {:.4} rad/s)",
                c.index, c.end_speed, c.end_rate
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

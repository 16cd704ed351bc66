//! Lockstep false-alarm campaign on an independent plant (SUP-REQ-007: no false alarm in
//! >= 1e6 nominal noisy cycles).
//!
//! The plant is the drive simulator (`cdpr_drive_sim::DriveSim`, in process, simulated time):
//! `cdpr-model`'s RK4 simulator (elastic unilateral cables, winches with inertia and viscous
//! damping), the drive's own nominal controller, and its encoder model (quantisation, seeded
//! Gaussian angle and rate noise). None of it comes from the supervisor crate, so a bug in the
//! core's kinematics or winch model is not mirrored by the plant. Samples and commands go
//! through the wire frames (`cdpr_guard::wire`), as over iceoryx2.
//!
//! Three robots (`stadium_camera`, `planar_square_4_ch4`, `prototype_2dof`) at two peak
//! speeds each fly back and forth through the collision box (rest-to-rest quintic segments
//! between `home +- d`) for 170 s of simulated time with the core armed and in `Monitor`.
//! The guard runs the daemon's default `SupervisorConfig` (its declared winch-model
//! uncertainty included), as shipped.
//! Every run must end its nominal part without a break event and without leaving `Monitor`,
//! on a command that is finite in every cycle. As a positive control the run then cuts one
//! cable mid-segment: the core must name it within 5 cycles (the campaign would pass
//! vacuously on a detector that never fires).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use cdpr_drive_sim::{DriveSim, Fault, FaultKind, Publish, Scenario, Waypoint};
use cdpr_guard::wire::{decode_sample, encode_command};
use cdpr_wire::{EncoderSample, TensionCommand};
use supervisor::{
    CycleInput, CycleOutput, Mode, OperatorRequest, RecoveryPlanners, RobotParams, Supervisor,
    SupervisorConfig,
};

/// `(robot, shipped scenario whose encoder and drive settings are used, nominal peak speed
/// m/s)`; every robot also runs at half its nominal speed.
const ROBOTS: [(&str, &str, f64); 3] = [
    ("stadium_camera", "stadium_camera_ellipse", 6.0),
    ("planar_square_4_ch4", "planar_square_linear", 0.6),
    ("prototype_2dof", "prototype_2dof_break", 0.3),
];

/// Simulated time of the nominal part of a run, s.
const NOMINAL_S: f64 = 165.0;
/// The core is armed on this drive cycle.
const ARM_CYCLE: u64 = 10;
/// Detection latency bound of the positive control, cycles (SUP-REQ-006).
const MAX_LATENCY_CYCLES: u64 = 5;

fn root() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The core for a robot (one place to adapt when its constructor changes).
fn core_for(robot: &cdpr_model::Robot) -> (RobotParams, Supervisor) {
    let (params, safe) = supervisor::model::params_from_robot(robot).unwrap();
    let sup = Supervisor::new(
        robot,
        // the daemon's default configuration (the shipped one, with its declared winch-model
        // uncertainty, `WinchUncertainty::default()`), although the plant is the robot file:
        // the guard does not know that its plant is nominal
        SupervisorConfig::default(),
        &safe,
        RecoveryPlanners::from_robot(robot),
    )
    .unwrap();
    (params, sup)
}

/// The nominal scenario: the base scenario's encoder and drive settings on `robot`, flying
/// `home -> home + d -> home - d -> home + d ...` (peak speed `v_peak_m_s` on the long
/// segments), then a cut of `cable` in the middle of the first long segment after
/// `NOMINAL_S`. Returns the scenario and the cut time, s.
fn scenario(
    base: &str,
    robot: &cdpr_model::Robot,
    v_peak_m_s: f64,
    cable: usize,
) -> (Scenario, f64) {
    let mut sc =
        Scenario::from_toml_path(root().join(format!("configs/scenarios/{base}.toml"))).unwrap();
    sc.robot_path = root().join(format!("configs/robots/{}.toml", robot.name()));
    let dim = robot.motion().point_dim();
    let cb = robot.collision_box();
    let mut c = [0.0; 3];
    let mut span = [0.0; 3];
    for k in 0..dim {
        c[k] = robot.home_pose()[k];
        span[k] = cb.max_in_world[k] - cb.min_in_world[k];
    }
    let d = if dim == 2 {
        [0.25 * span[0], 0.1 * span[1], 0.0]
    } else {
        [0.2 * span[0], -0.15 * span[1], 0.05 * span[2]]
    };
    let d_norm = d.iter().map(|x| x * x).sum::<f64>().sqrt();
    // a quintic rest-to-rest segment of length L in T peaks at 1.875 L / T
    let t_long = 1.875 * 2.0 * d_norm / v_peak_m_s;
    let at = |s: f64| [c[0] + s * d[0], c[1] + s * d[1], c[2] + s * d[2]];
    let t0 = 0.5;
    let mut wps = vec![
        Waypoint {
            t_s: t0,
            position_in_world_m: c,
        },
        Waypoint {
            t_s: t0 + 0.5 * t_long,
            position_in_world_m: at(1.0),
        },
    ];
    let mut sign = -1.0;
    let mut t = t0 + 0.5 * t_long;
    let cut_s = loop {
        t += t_long;
        wps.push(Waypoint {
            t_s: t,
            position_in_world_m: at(sign),
        });
        sign = -sign;
        if t - 0.5 * t_long > NOMINAL_S {
            break t - 0.5 * t_long;
        }
    };
    sc.name = format!("{}_nominal_{v_peak_m_s}", robot.name());
    sc.waypoints = wps;
    sc.duration_s = cut_s + 0.5;
    sc.faults = vec![Fault {
        at_s: cut_s,
        kind: FaultKind::CutCable { cable },
    }];
    sc.expected_recovery = None;
    (sc, cut_s)
}

#[derive(Debug, Default)]
struct Run {
    /// Core steps on a sample from arming to the cut (the nominal cycles).
    nominal_cycles: u64,
    /// First break before the cut: `(cable, seq)`.
    false_alarm: Option<(usize, u64)>,
    /// First mode other than `Monitor` after arming and before the cut: `(mode, seq)`.
    left_monitor: Option<(Mode, u64)>,
    /// Core steps that produced a non-finite command.
    non_finite: u64,
    /// First break at or after the cut: `(cable, seq)`.
    detected: Option<(usize, u64)>,
    /// The drive's cut: `(cable, first seq measured after it)`.
    cut: Option<(usize, u64)>,
    /// Mode when the core was armed (one cycle after the request).
    armed_mode: Mode,
    /// Peak true platform speed of the nominal part, m/s.
    peak_speed_m_s: f64,
}

fn run(robot_name: &str, base: &str, v_peak_m_s: f64, cable: usize, seed: u64) -> Run {
    let robot =
        cdpr_model::Robot::from_toml_path(root().join(format!("configs/robots/{robot_name}.toml")))
            .unwrap();
    let (params, mut sup) = core_for(&robot);
    let (sc, cut_s) = scenario(base, &robot, v_peak_m_s, cable);
    let mut sim = DriveSim::new(&robot, &sc, seed).unwrap();
    let n = params.n_cables;
    let mut out = CycleOutput::default();
    let mut frame = EncoderSample::ZERO;
    let mut cmd: Option<TensionCommand> = None;
    let mut r = Run::default();
    let mut k = 0u64;
    loop {
        let t_before = sim.t_s();
        let rep = sim.step(cmd.as_ref(), &mut frame);
        assert_eq!(rep.publish, Publish::Send, "no stream fault is scheduled");
        let (s, chk) = decode_sample(&frame);
        let mut input = CycleInput::with_sample(s);
        if let Some((_, c)) = input.sample.as_mut() {
            *c = chk;
        }
        if k == ARM_CYCLE {
            input.request = OperatorRequest::Arm;
        }
        let now = (rep.t_s * 1e9) as u64 + 200_000;
        sup.step(&input, now, &mut out);
        let c = &out.command;
        if c.tension_n[..n]
            .iter()
            .chain(&c.torque_nm[..n])
            .any(|x| !x.is_finite())
        {
            r.non_finite += 1;
        }
        let cut_done = !sim.truth().cuts.is_empty();
        if k == ARM_CYCLE + 1 {
            r.armed_mode = out.status.mode;
        }
        if !cut_done && t_before < cut_s {
            let v = sim.truth().velocity_in_world_m_s;
            let speed = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            r.peak_speed_m_s = r.peak_speed_m_s.max(speed);
            if k > ARM_CYCLE {
                r.nominal_cycles += 1;
                if out.status.mode != Mode::Monitor && r.left_monitor.is_none() {
                    r.left_monitor = Some((out.status.mode, s.seq));
                }
            }
            if let (Some(i), None) = (out.events.break_detected, r.false_alarm) {
                r.false_alarm = Some((i, s.seq));
            }
        } else if let (Some(i), None) = (out.events.break_detected, r.detected) {
            r.detected = Some((i, s.seq));
        }
        // a false alarm ends the nominal part: the rest of the run is no longer nominal
        if r.false_alarm.is_some() || r.left_monitor.is_some() {
            break;
        }
        cmd = Some(encode_command(c, 7, k + 1, now, params.config_hash));
        k += 1;
        if rep.done || r.detected.is_some() {
            break;
        }
    }
    r.cut = sim
        .truth()
        .cuts
        .first()
        .map(|c| (c.cable, c.first_seq_after));
    r
}

/// One run of the campaign: `(robot index, speed index)` and its outcome.
struct Case {
    name: &'static str,
    speed_m_s: f64,
    cable: usize,
    seed: u64,
    run: Run,
}

#[test]
fn no_false_alarm_in_a_million_nominal_noisy_cycles_on_the_drive_simulator() {
    let t_start = std::time::Instant::now();
    // the six runs are independent: one thread each (the campaign's wall time on a CI host)
    let cases: Vec<Case> = std::thread::scope(|scope| {
        let handles: Vec<_> = ROBOTS
            .iter()
            .enumerate()
            .flat_map(|(ri, (name, base, v_nom))| {
                [0.5 * v_nom, *v_nom]
                    .into_iter()
                    .enumerate()
                    .map(move |(si, speed)| (ri, si, *name, *base, speed))
            })
            .map(|(ri, si, name, base, speed)| {
                scope.spawn(move || {
                    let seed = 1000 + (ri * 10 + si) as u64;
                    let n = cdpr_model::Robot::from_toml_path(
                        root().join(format!("configs/robots/{name}.toml")),
                    )
                    .unwrap()
                    .n_cables();
                    let cable = (ri + si) % n;
                    Case {
                        name,
                        speed_m_s: speed,
                        cable,
                        seed,
                        run: run(name, base, speed, cable, seed),
                    }
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let mut total = 0u64;
    let mut latencies = Vec::new();
    for Case {
        name,
        speed_m_s: speed,
        cable,
        seed,
        run: r,
    } in cases
    {
        let what = format!("{name} at {speed} m/s (seed {seed})");
        assert_eq!(r.armed_mode, Mode::Monitor, "{what}: not armed");
        assert!(
            r.false_alarm.is_none() && r.left_monitor.is_none(),
            "{what}: false alarm {:?} / left Monitor {:?} (seq) after {} nominal cycles",
            r.false_alarm,
            r.left_monitor,
            r.nominal_cycles
        );
        assert_eq!(r.non_finite, 0, "{what}: non-finite command");
        // the drive's controller really flew the path at (close to) the requested speed
        assert!(
            r.peak_speed_m_s >= 0.8 * speed,
            "{what}: true peak speed only {:.3} m/s",
            r.peak_speed_m_s
        );
        // positive control: the cut at the end is named within the latency bound
        let (cut_cable, first_seq) = r.cut.unwrap_or_else(|| panic!("{what}: no cut"));
        assert_eq!(cut_cable, cable);
        let (found, seq) = r
            .detected
            .unwrap_or_else(|| panic!("{what}: the control cut of cable {cable} missed"));
        assert_eq!(found, cable, "{what}: control cut: wrong cable named");
        let latency = seq + 1 - first_seq;
        assert!(
            latency <= MAX_LATENCY_CYCLES,
            "{what}: control cut named after {latency} cycles"
        );
        println!(
            "{what}: {} nominal cycles (true peak speed {:.3} m/s), no false alarm; control \
             cut of cable {cable} named after {latency} cycles",
            r.nominal_cycles, r.peak_speed_m_s
        );
        latencies.push(latency);
        total += r.nominal_cycles;
    }
    println!(
        "nominal cycles without a false alarm: {total} ({:.1} s); control latencies {latencies:?}",
        t_start.elapsed().as_secs_f64()
    );
    assert!(total >= 1_000_000, "only {total} nominal cycles");
}

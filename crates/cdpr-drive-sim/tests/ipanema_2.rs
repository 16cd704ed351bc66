//! The IPAnema-class robot `ipanema_2` (issue 15): statics of the robot file (home pose,
//! flight envelope, a hold pose after any single cut) checked with the model's tension
//! distribution and the `wec-zonotope` capacity margin, and the drive alone flying the
//! rotating scenario `ipanema_2_rotate_cut` on `cdpr-model`'s simulator (the oracle is the
//! simulated plant's true pose, not the controller): tracking within tolerance, every
//! commanded tension within its bounds; and what a cut does to the drive alone.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
#![allow(clippy::needless_range_loop, clippy::float_cmp, clippy::cast_lossless)]

use cdpr_drive_sim::trajectory::reference_pose;
use cdpr_drive_sim::{DriveSim, Scenario};
use cdpr_model::kinematics::Kinematics;
use cdpr_model::rotation::twist_between;
use cdpr_model::tension::{DistributionStatus, distribute_tensions_over};
use cdpr_model::{MAX_DOF, MotionType, Robot};
use cdpr_wire::EncoderSample;
use nalgebra::DMatrix;
use wec_zonotope::{MarginStatus, WrenchZonotope};

fn root() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs")
}

fn robot() -> Robot {
    Robot::from_toml_path(root().join("robots/ipanema_2.toml")).unwrap()
}

fn scenario() -> Scenario {
    Scenario::from_toml_path(root().join("scenarios/ipanema_2_rotate_cut.toml")).unwrap()
}

/// Capacity margin (N, N m mixed) of the static wrench at `pose` over the cables in `active`
/// (the others carry nothing), gravity as the external wrench.
fn static_margin(r: &Robot, ik: &mut Kinematics, pose: &[f64], active: &[bool]) -> (f64, bool) {
    ik.update(pose).unwrap();
    let m = r.n_cables();
    let s_full = ik.structure_matrix().clone_owned();
    let idx: Vec<usize> = (0..m).filter(|i| active[*i]).collect();
    let s = DMatrix::from_fn(6, idx.len(), |row, k| s_full[(row, idx[k])]);
    let lo: Vec<f64> = idx.iter().map(|i| r.cables()[*i].tension_min_n).collect();
    let hi: Vec<f64> = idx.iter().map(|i| r.cables()[*i].tension_max_n).collect();
    let g = r.gravity_in_world_m_s2() * r.mass_kg();
    let w_ext = [g.x, g.y, g.z, 0.0, 0.0, 0.0];
    let mut z = WrenchZonotope::new(6, idx.len()).unwrap();
    z.compute(s.as_view(), &lo, &hi, Some(&w_ext)).unwrap();
    let res = z.capacity_margin(None).unwrap();
    let inside = matches!(res.status, MarginStatus::Inside);
    (res.margin, inside)
}

fn pose(p: [f64; 3], th: [f64; 3]) -> [f64; 6] {
    [p[0], p[1], p[2], th[0], th[1], th[2]]
}

#[test]
fn home_envelope_and_single_cut_hold_poses_are_wrench_feasible() {
    let r = robot();
    assert_eq!(r.motion(), MotionType::SpatialRigidBody);
    assert_eq!((r.n_cables(), r.dof()), (8, 6));
    let mut ik = Kinematics::new(&r);
    let all = [true; 8];
    // home: static capacity margin > 0 (the gravity wrench strictly inside the set)
    let (home_margin, inside) = static_margin(&r, &mut ik, r.home_pose(), &all);
    assert!(inside && home_margin > 1.0, "home margin {home_margin}");
    println!("ipanema_2 home static capacity margin: {home_margin:.2}");
    // flight envelope x rotations up to 15 deg x accelerations of 2 m/s^2 along each axis (the
    // scenario's peak is about 1.2 m/s^2 per axis, 1.6 m/s^2 in norm): the model's
    // tension distribution is feasible (every tension within [10, 200] N)
    let deg = 15f64.to_radians();
    let mut rots = vec![[0.0; 3]];
    for k in 0..3 {
        for s in [-1.0, 1.0] {
            let mut th = [0.0; 3];
            th[k] = s * deg;
            rots.push(th);
        }
    }
    let m = r.mass_kg();
    let g = r.gravity_in_world_m_s2();
    let mut worst = f64::INFINITY;
    let mut min_envelope_margin = f64::INFINITY;
    for &x in &[-0.5, 0.0, 0.5] {
        for &y in &[-0.4, 0.0, 0.4] {
            for &z in &[1.1, 1.5, 1.9] {
                for th in &rots {
                    let x6 = pose([x, y, z], *th);
                    let (cm, ins) = static_margin(&r, &mut ik, &x6, &all);
                    assert!(ins, "static margin {cm} at {x6:?}");
                    min_envelope_margin = min_envelope_margin.min(cm);
                    for k in 0..4 {
                        for sg in [-1.0, 1.0] {
                            let mut w = [0.0; MAX_DOF];
                            for j in 0..3 {
                                w[j] = -m * g[j];
                            }
                            if k < 3 {
                                w[k] += sg * m * 2.0;
                            }
                            ik.update(&x6).unwrap();
                            let mut tau = [0.0; 8];
                            let st =
                                distribute_tensions_over(&r, &ik, &w[..6], 0xff, &mut tau).unwrap();
                            assert_eq!(st, DistributionStatus::Feasible, "at {x6:?} w {w:?}");
                            for t in tau {
                                worst = worst.min(t - 10.0).min(200.0 - t);
                            }
                        }
                    }
                }
            }
        }
    }
    println!(
        "ipanema_2 envelope: min static capacity margin {min_envelope_margin:.2}, distribution \
         tensions at least {worst:.1} N from their limits"
    );
    assert!(worst >= 0.0);
    // after a cut of any one cable, some pose inside the collision box holds the platform
    // with the other 7 (static capacity margin > 0)
    let bx = r.collision_box();
    let (lo, hi) = (bx.min_in_world, bx.max_in_world);
    for cut in 0..8 {
        let mut active = [true; 8];
        active[cut] = false;
        let mut best = (f64::NEG_INFINITY, [0.0; 3]);
        for i in 0..=4 {
            for j in 0..=4 {
                for k in 0..=4 {
                    let p = [
                        lo[0] + (hi[0] - lo[0]) * i as f64 / 4.0,
                        lo[1] + (hi[1] - lo[1]) * j as f64 / 4.0,
                        lo[2] + (hi[2] - lo[2]) * k as f64 / 4.0,
                    ];
                    let (cm, ins) = static_margin(&r, &mut ik, &pose(p, [0.0; 3]), &active);
                    if ins && cm > best.0 {
                        best = (cm, p);
                    }
                }
            }
        }
        println!(
            "ipanema_2 cut {cut}: best hold pose {:?} static capacity margin {:.2}",
            best.1, best.0
        );
        assert!(best.0 > 0.0, "cut {cut}: no hold pose in the box");
    }
}

/// Orientation error angle between two rotation vectors, rad.
fn angle_between(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    let mut d = [0.0; 6];
    twist_between(
        MotionType::SpatialRigidBody,
        &pose([0.0; 3], *a),
        &pose([0.0; 3], *b),
        &mut d,
    );
    (d[3] * d[3] + d[4] * d[4] + d[5] * d[5]).sqrt()
}

/// Without a fault the drive's own controller flies the rotating path: the simulated
/// plant's true pose stays within 2 mm and 0.6 deg of the reference (tolerances of the
/// scenario's 2 Hz task-space loop on an elastic-cable plant with reflected winch inertia and
/// encoder noise; measured about 0.7 mm and 0.45 deg), it ends at rest
/// (speed < 1 mm/s, angular rate < 0.002 rad/s), and every tension set-point of the drive
/// stays within [tension_min_n, tension_max_n].
#[test]
fn drive_alone_tracks_the_rotating_flight_with_tensions_in_bounds() {
    let r = robot();
    let mut sc = scenario();
    sc.faults.clear();
    let mut sim = DriveSim::new(&r, &sc, 7).unwrap();
    let mut s = EncoderSample::ZERO;
    let (mut e_pos, mut e_rot) = (0.0f64, 0.0f64);
    let (mut t_lo, mut t_hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut true_lo, mut true_hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut max_rot = 0.0f64;
    while !sim.step(None, &mut s).done {
        let t = sim.t_s();
        let st = sim.plant().state();
        let rf = reference_pose(
            &sc.waypoints,
            &sc.waypoint_orientations_rad,
            MotionType::SpatialRigidBody,
            t,
        );
        let d: f64 = (0..3)
            .map(|k| (st.position_in_world_m[k] - rf.p[k]).powi(2))
            .sum::<f64>()
            .sqrt();
        e_pos = e_pos.max(d);
        e_rot = e_rot.max(angle_between(&st.orientation_rad, &rf.theta_rad));
        max_rot = max_rot.max(angle_between(&st.orientation_rad, &[0.0; 3]));
        for i in 0..8 {
            let c = &r.cables()[i];
            let sp = sim.tension_setpoint_n()[i];
            assert!(
                sp >= c.tension_min_n - 1e-9 && sp <= c.tension_max_n + 1e-9,
                "t {t}: set-point {sp} N of cable {i}"
            );
            t_lo = t_lo.min(sp);
            t_hi = t_hi.max(sp);
            true_lo = true_lo.min(st.tension_n[i]);
            true_hi = true_hi.max(st.tension_n[i]);
        }
    }
    let st = sim.plant().state();
    let speed = st
        .velocity_in_world_m_s
        .iter()
        .map(|v| v * v)
        .sum::<f64>()
        .sqrt();
    let rate = st
        .angular_rate_rad_s
        .iter()
        .map(|v| v * v)
        .sum::<f64>()
        .sqrt();
    println!(
        "ipanema_2 flight: max position error {:.3} mm, max orientation error {:.4} deg, \
         largest rotation {:.1} deg, set-points [{t_lo:.1}, {t_hi:.1}] N, true tensions \
         [{true_lo:.1}, {true_hi:.1}] N, end speed {speed:.2e} m/s, angular rate {rate:.2e} rad/s",
        e_pos * 1e3,
        e_rot.to_degrees(),
        max_rot.to_degrees()
    );
    assert!(max_rot.to_degrees() > 14.0, "the flight rotates");
    assert!(e_pos < 2e-3, "position error {e_pos} m");
    assert!(e_rot < 0.6f64.to_radians(), "orientation error {e_rot} rad");
    assert!(
        speed < 1e-3 && rate < 2e-3,
        "not at rest: {speed} m/s, {rate} rad/s"
    );
    // the truth JSON carries orientation and angular rate of the true plant
    let js = serde_json::to_value(sim.truth()).unwrap();
    let th = js["orientation_rad"].as_array().unwrap();
    assert_eq!(th.len(), 3);
    assert!((th[0].as_f64().unwrap() - st.orientation_rad[0]).abs() < 1e-15);
    assert_eq!(js["angular_rate_rad_s"].as_array().unwrap().len(), 3);
}

/// A cut with no guard: from the cut on, the cut cable carries exactly 0 N in the plant
/// (the model's cut), the drive's own controller (which does not know about the cut) keeps
/// commanding it, and the other cables never push (tension >= 0). Reports where the
/// platform ends up.
#[test]
fn cut_without_guard_leaves_the_cut_cable_slack() {
    let r = robot();
    let sc = scenario();
    let (cable, at_s) = sc.first_cut().unwrap();
    let mut sim = DriveSim::new(&r, &sc, 9).unwrap();
    let mut s = EncoderSample::ZERO;
    let mut dev = 0.0f64;
    let mut min_other = f64::INFINITY;
    let mut after = 0;
    while !sim.step(None, &mut s).done {
        let st = sim.plant().state();
        if sim.t_s() > at_s + 1e-9 {
            after += 1;
            assert!(st.cut[cable]);
            assert_eq!(st.tension_n[cable], 0.0, "cut cable carries tension");
            assert!(sim.tension_setpoint_n()[cable] >= r.cables()[cable].tension_min_n);
            for i in (0..8).filter(|i| *i != cable) {
                assert!(st.tension_n[i] >= 0.0);
                min_other = min_other.min(st.tension_n[i]);
            }
            let rf = reference_pose(
                &sc.waypoints,
                &sc.waypoint_orientations_rad,
                MotionType::SpatialRigidBody,
                sim.t_s(),
            );
            let d: f64 = (0..3)
                .map(|k| (st.position_in_world_m[k] - rf.p[k]).powi(2))
                .sum::<f64>()
                .sqrt();
            dev = dev.max(d);
        }
    }
    assert!(after > 1000);
    let st = sim.plant().state();
    println!(
        "ipanema_2 cut of cable {cable} at {at_s} s, no guard: max deviation from the reference \
         {:.1} mm, smallest other tension {min_other:.1} N, end position {:?} m, orientation \
         {:?} rad",
        dev * 1e3,
        st.position_in_world_m,
        st.orientation_rad
    );
    assert_eq!(sim.truth().cuts.len(), 1);
}

/// An in-place drive restart mid-flight on the rigid body: down 20 ms on the brakes, then
/// the fresh drive holds the pose it finds, orientation included: at the end the platform
/// rests within 5 mm and 0.5 deg of the pose at the come-up.
#[test]
fn restart_holds_the_rigid_pose_it_comes_up_in() {
    let r = robot();
    let mut sc = scenario();
    sc.faults = vec![cdpr_drive_sim::Fault {
        at_s: 1.5,
        kind: cdpr_drive_sim::FaultKind::Restart { duration_s: 0.02 },
    }];
    sc.duration_s = 4.0;
    let mut sim = DriveSim::new(&r, &sc, 4).unwrap();
    let mut s = EncoderSample::ZERO;
    let mut up: Option<([f64; 3], [f64; 3])> = None;
    while !sim.step(None, &mut s).done {
        if up.is_none() && sim.truth().restarts == 1 {
            let st = sim.plant().state();
            up = Some((st.position_in_world_m, st.orientation_rad));
        }
    }
    let (p_up, th_up) = up.expect("the drive came up");
    let st = sim.plant().state();
    let d: f64 = (0..3)
        .map(|k| (st.position_in_world_m[k] - p_up[k]).powi(2))
        .sum::<f64>()
        .sqrt();
    let a = angle_between(&st.orientation_rad, &th_up);
    println!(
        "ipanema_2 restart: held {:.2} mm / {:.3} deg from the come-up pose",
        d * 1e3,
        a.to_degrees()
    );
    assert!(angle_between(&th_up, &[0.0; 3]) > 0.05, "came up rotated");
    assert!(d < 5e-3 && a < 0.5f64.to_radians(), "{d} m, {a} rad");
    let speed = st
        .velocity_in_world_m_s
        .iter()
        .map(|v| v * v)
        .sum::<f64>()
        .sqrt();
    assert!(speed < 1e-3);
}

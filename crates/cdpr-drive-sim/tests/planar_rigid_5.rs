//! The redundant planar rigid-body robot `planar_rigid_5` (issue 15): statics of the robot
//! file (home, flight envelope, a hold pose after any single cut) with the model's tension
//! distribution and the `wec-zonotope` capacity margin, and the drive alone flying the
//! rotating scenario `planar_rigid_5_rotate_cut` (oracle: the simulated plant's true pose).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::float_cmp
)]

use cdpr_drive_sim::trajectory::reference_pose;
use cdpr_drive_sim::{DriveSim, Scenario};
use cdpr_model::kinematics::Kinematics;
use cdpr_model::tension::{DistributionStatus, distribute_tensions_over};
use cdpr_model::{MotionType, Robot};
use cdpr_wire::EncoderSample;
use nalgebra::DMatrix;
use wec_zonotope::{MarginStatus, WrenchZonotope};

fn root() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs")
}

fn robot() -> Robot {
    Robot::from_toml_path(root().join("robots/planar_rigid_5.toml")).unwrap()
}

fn scenario() -> Scenario {
    Scenario::from_toml_path(root().join("scenarios/planar_rigid_5_rotate_cut.toml")).unwrap()
}

/// Static capacity margin (N, N m mixed) at `pose` over the cables in `active`.
fn static_margin(r: &Robot, ik: &mut Kinematics, pose: &[f64], active: &[bool]) -> f64 {
    ik.update(pose).unwrap();
    let s_full = ik.structure_matrix().clone_owned();
    let idx: Vec<usize> = (0..r.n_cables()).filter(|i| active[*i]).collect();
    let s = DMatrix::from_fn(3, idx.len(), |row, k| s_full[(row, idx[k])]);
    let lo: Vec<f64> = idx.iter().map(|i| r.cables()[*i].tension_min_n).collect();
    let hi: Vec<f64> = idx.iter().map(|i| r.cables()[*i].tension_max_n).collect();
    let mut z = WrenchZonotope::new(3, idx.len()).unwrap();
    z.compute(s.as_view(), &lo, &hi, Some(&[0.0; 3])).unwrap();
    let res = z.capacity_margin(None).unwrap();
    if matches!(res.status, MarginStatus::Inside) {
        res.margin
    } else {
        -1.0
    }
}

#[test]
fn home_envelope_and_single_cut_hold_poses_are_wrench_feasible() {
    let r = robot();
    assert_eq!(r.motion(), MotionType::PlanarRigidBody);
    assert_eq!((r.n_cables(), r.dof()), (5, 3));
    let mut ik = Kinematics::new(&r);
    let all = [true; 5];
    let home = static_margin(&r, &mut ik, r.home_pose(), &all);
    assert!(home > 1.0, "home margin {home}");
    let mut env = f64::INFINITY;
    for x in [-0.2, 0.0, 0.2] {
        for y in [-0.2, 0.0, 0.2] {
            for phi in [-15f64, 0.0, 15.0] {
                let pose = [x, y, phi.to_radians()];
                env = env.min(static_margin(&r, &mut ik, &pose, &all));
                // 1 m/s^2 in every axis direction: the distribution stays within the limits
                for k in 0..2 {
                    for sg in [-1.0, 1.0] {
                        let mut w = [0.0; 3];
                        w[k] = sg * r.mass_kg();
                        ik.update(&pose).unwrap();
                        let mut tau = [0.0; 5];
                        let st = distribute_tensions_over(&r, &ik, &w, 0x1f, &mut tau).unwrap();
                        assert_eq!(st, DistributionStatus::Feasible, "{pose:?} {w:?}");
                    }
                }
            }
        }
    }
    println!("planar_rigid_5: home static capacity margin {home:.2}, envelope min {env:.2}");
    assert!(env > 0.0);
    let bx = r.collision_box();
    for cut in 0..5 {
        let mut active = [true; 5];
        active[cut] = false;
        let mut best = (f64::NEG_INFINITY, [0.0; 3]);
        for i in 0..=8 {
            for j in 0..=8 {
                for phi in [-20f64, -10.0, 0.0, 10.0, 20.0] {
                    let p = [
                        bx.min_in_world[0]
                            + (bx.max_in_world[0] - bx.min_in_world[0]) * f64::from(i) / 8.0,
                        bx.min_in_world[1]
                            + (bx.max_in_world[1] - bx.min_in_world[1]) * f64::from(j) / 8.0,
                        phi.to_radians(),
                    ];
                    let m = static_margin(&r, &mut ik, &p, &active);
                    if m > best.0 {
                        best = (m, p);
                    }
                }
            }
        }
        println!(
            "planar_rigid_5 cut {cut}: best hold pose {:?} static capacity margin {:.2}",
            best.1, best.0
        );
        assert!(best.0 > 0.0, "cut {cut}: no hold pose");
    }
}

/// The drive alone flies the rotating path without a fault: the true pose within 2 mm and
/// 0.6 deg of the reference (2 Hz task-space loop), every tension set-point within
/// [10, 70] N, at rest at the end; with the scenario's cut the cut cable carries 0 N from
/// the cut on.
#[test]
fn drive_alone_tracks_the_rotating_flight_and_a_cut_slackens_the_cable() {
    let r = robot();
    for with_cut in [false, true] {
        let mut sc = scenario();
        let cut = sc.first_cut().unwrap();
        if !with_cut {
            sc.faults.clear();
        }
        let mut sim = DriveSim::new(&r, &sc, 3).unwrap();
        let mut s = EncoderSample::ZERO;
        let (mut e_pos, mut e_rot, mut max_phi) = (0.0f64, 0.0f64, 0.0f64);
        while !sim.step(None, &mut s).done {
            let st = sim.plant().state();
            let rf = reference_pose(
                &sc.waypoints,
                &sc.waypoint_orientations_rad,
                MotionType::PlanarRigidBody,
                sim.t_s(),
            );
            let d = ((st.position_in_world_m[0] - rf.p[0]).powi(2)
                + (st.position_in_world_m[1] - rf.p[1]).powi(2))
            .sqrt();
            e_pos = e_pos.max(d);
            e_rot = e_rot.max((st.orientation_rad[2] - rf.theta_rad[2]).abs());
            max_phi = max_phi.max(st.orientation_rad[2].abs());
            assert_eq!(st.pose[2], st.orientation_rad[2]);
            for i in 0..5 {
                let sp = sim.tension_setpoint_n()[i];
                assert!((10.0 - 1e-9..=70.0 + 1e-9).contains(&sp), "set-point {sp}");
            }
            if with_cut && sim.t_s() > cut.1 + 1e-9 {
                assert_eq!(st.tension_n[cut.0], 0.0);
            }
        }
        let st = sim.plant().state();
        println!(
            "planar_rigid_5 (cut: {with_cut}): max position error {:.3} mm, max angle error \
             {:.3} deg, largest angle {:.1} deg, end position {:?}, angle {:.2} deg",
            e_pos * 1e3,
            e_rot.to_degrees(),
            max_phi.to_degrees(),
            st.position_in_world_m,
            st.orientation_rad[2].to_degrees()
        );
        if !with_cut {
            assert!(max_phi.to_degrees() > 14.0);
            assert!(e_pos < 2e-3, "position error {e_pos}");
            assert!(e_rot < 0.6f64.to_radians(), "angle error {e_rot}");
            let speed = st.velocity_in_world_m_s[0].hypot(st.velocity_in_world_m_s[1]);
            assert!(speed < 1e-3 && st.angular_rate_rad_s[2].abs() < 2e-3);
        }
    }
}

/// The non-redundant planar rigid robot (`planar_rigid_4`, 4 cables) flies its rotating
/// scenario without a fault within 2 mm and 0.6 deg, set-points within [10, 70] N; after its
/// cut the 3 remaining cables hold no pose with tensions within the limits (the capacity
/// margin is negative everywhere in the box: the fallback case).
#[test]
fn planar_rigid_4_flies_and_has_no_hold_pose_after_a_cut() {
    let r = Robot::from_toml_path(root().join("robots/planar_rigid_4.toml")).unwrap();
    let mut sc =
        Scenario::from_toml_path(root().join("scenarios/planar_rigid_4_rotate_cut.toml")).unwrap();
    let (cut, _) = sc.first_cut().unwrap();
    sc.faults.clear();
    let mut sim = DriveSim::new(&r, &sc, 5).unwrap();
    let mut s = EncoderSample::ZERO;
    let (mut e_pos, mut e_rot) = (0.0f64, 0.0f64);
    while !sim.step(None, &mut s).done {
        let st = sim.plant().state();
        let rf = reference_pose(
            &sc.waypoints,
            &sc.waypoint_orientations_rad,
            MotionType::PlanarRigidBody,
            sim.t_s(),
        );
        e_pos = e_pos
            .max((st.position_in_world_m[0] - rf.p[0]).hypot(st.position_in_world_m[1] - rf.p[1]));
        e_rot = e_rot.max((st.orientation_rad[2] - rf.theta_rad[2]).abs());
        for i in 0..4 {
            let sp = sim.tension_setpoint_n()[i];
            assert!((10.0 - 1e-9..=70.0 + 1e-9).contains(&sp), "set-point {sp}");
        }
    }
    println!(
        "planar_rigid_4: max position error {:.3} mm, angle error {:.3} deg",
        e_pos * 1e3,
        e_rot.to_degrees()
    );
    assert!(e_pos < 2e-3 && e_rot < 0.6f64.to_radians());
    let mut ik = Kinematics::new(&r);
    let mut active = [true; 4];
    active[cut] = false;
    let bx = r.collision_box();
    for i in 0..=6 {
        for j in 0..=6 {
            for phi in [-20f64, -10.0, 0.0, 10.0, 20.0] {
                let p = [
                    bx.min_in_world[0]
                        + (bx.max_in_world[0] - bx.min_in_world[0]) * f64::from(i) / 6.0,
                    bx.min_in_world[1]
                        + (bx.max_in_world[1] - bx.min_in_world[1]) * f64::from(j) / 6.0,
                    phi.to_radians(),
                ];
                assert!(
                    static_margin(&r, &mut ik, &p, &active) < 0.0,
                    "hold at {p:?}"
                );
            }
        }
    }
}

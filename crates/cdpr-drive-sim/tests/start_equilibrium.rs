//! The drive refuses to start a robot out of static equilibrium (issue 14 item 5): a start
//! pose where no tensions within the limits hold the platform is a typed configuration error
//! naming the robot, the cable and its tension range; the shipped 200 N prototype's home pose
//! starts at rest with every cable taut.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::float_cmp
)]

use cdpr_drive_sim::{DriveSim, Scenario, SimError, Waypoint};
use cdpr_model::Robot;
use cdpr_wire::EncoderSample;

fn load(name: &str) -> (Robot, Scenario) {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/scenarios");
    let sc = Scenario::from_toml_path(root.join(format!("{name}.toml"))).unwrap();
    let robot = Robot::from_toml_path(&sc.robot_path).unwrap();
    (robot, sc)
}

#[test]
fn start_pose_without_static_equilibrium_is_a_typed_error() {
    let (robot, mut sc) = load("prototype_2dof_break");
    // every anchor lies left of x = 0.95 m: the cables cannot balance the x force
    assert!(robot.cables().iter().all(|c| c.anchor_in_world.x < 0.95));
    sc.waypoints[0] = Waypoint {
        t_s: sc.waypoints[0].t_s,
        position_in_world_m: [0.95, 0.1, 0.0],
    };
    let err = DriveSim::new(&robot, &sc, 1).expect_err("no static equilibrium");
    match &err {
        SimError::NoStaticEquilibrium(e) => {
            assert_eq!(e.robot, "prototype_2dof");
            assert_eq!(e.pose_m[..2], [0.95, 0.1]);
            let c = &robot.cables()[e.cable.expect("a blocking cable")];
            assert_eq!(
                (e.tension_min_n, e.tension_max_n),
                (c.tension_min_n, c.tension_max_n)
            );
            assert!(e.tension_n >= c.tension_min_n && e.tension_n <= c.tension_max_n);
        }
        other => panic!("wrong error {other:?}"),
    }
    let msg = err.to_string();
    assert!(
        msg.contains("prototype_2dof") && msg.contains("cable Some("),
        "{msg}"
    );
}

/// At rest at the home pose of the 200 N prototype: the platform stays within 0.1 mm over
/// 0.4 s under the drive's own controller (before the fix it started with 29 N unbalanced and
/// cable 0 slack), and no cable is slack.
#[test]
fn prototype_200n_starts_at_rest_with_taut_cables() {
    let (robot, mut sc) = load("prototype_2dof_200n_home_flight");
    sc.faults.clear();
    let p0 = sc.waypoints[0].position_in_world_m;
    let mut sim = DriveSim::new(&robot, &sc, 3).unwrap();
    let mut s = EncoderSample::ZERO;
    let mut worst: f64 = 0.0;
    let mut min_tension = f64::INFINITY;
    while sim.t_s() < 0.4 {
        sim.step(None, &mut s);
        let st = sim.plant().state();
        let d = ((st.position_in_world_m[0] - p0[0]).powi(2)
            + (st.position_in_world_m[1] - p0[1]).powi(2))
        .sqrt();
        worst = worst.max(d);
        for t in &st.tension_n[..robot.n_cables()] {
            min_tension = min_tension.min(*t);
        }
    }
    assert!(worst < 1e-4, "platform moved {worst} m at rest");
    assert!(min_tension > 0.5, "a cable went slack: {min_tension} N");
}

/// Rigid bodies too: the IPAnema-class robot started turned 60 deg about z (outside what its
/// cables can hold within [10, 200] N) is refused with the robot, the start orientation
/// and the blocking cable named; the shipped start (identity) is accepted.
#[test]
fn rigid_start_orientation_without_static_equilibrium_is_a_typed_error() {
    let (robot, mut sc) = load("ipanema_2_rotate_cut");
    assert!(DriveSim::new(&robot, &sc, 1).is_ok());
    sc.waypoint_orientations_rad[0] = [0.0, 0.0, 60f64.to_radians()];
    let err = DriveSim::new(&robot, &sc, 1).expect_err("no static equilibrium");
    match &err {
        SimError::NoStaticEquilibrium(e) => {
            assert_eq!(e.robot, "ipanema_2");
            assert_eq!(e.pose_m, [0.0, 0.0, 1.5]);
            assert!((e.orientation_rad[2] - 60f64.to_radians()).abs() < 1e-12);
            let i = e.cable.expect("a blocking cable");
            assert!(i < 8);
            assert_eq!(e.tension_min_n, robot.cables()[i].tension_min_n);
        }
        other => panic!("wrong error {other:?}"),
    }
    assert!(err.to_string().contains("orientation"), "{err}");
}

/// Issue 14 item 5: every shipped robot starts at its home pose in static equilibrium with
/// every cable taut within its limits (a one-waypoint scenario at the home pose).
#[test]
fn every_shipped_robot_starts_at_home_in_equilibrium() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/robots");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_none_or(|x| x != "toml") {
            continue;
        }
        let robot = Robot::from_toml_path(&p).unwrap();
        let h = robot.home_pose();
        let motion = robot.motion();
        let d = motion.point_dim();
        let pos: Vec<String> = h[..d].iter().map(|x| format!("{x:?}")).collect();
        let ori = match motion {
            cdpr_model::MotionType::PlanarRigidBody => format!(", orientation_rad = {:?}", h[2]),
            cdpr_model::MotionType::SpatialRigidBody => {
                format!(", orientation_rad = [{:?}, {:?}, {:?}]", h[3], h[4], h[5])
            }
            _ => String::new(),
        };
        let text = format!(
            "name = \"home\"\nrobot = {:?}\nduration_s = 0.1\n[trajectory]\nwaypoints = [{{ t_s = 0.0, position_m = [{}]{ori} }}]\n",
            p.display().to_string(),
            pos.join(", ")
        );
        let sc = Scenario::from_toml_str(&text, "home", &dir).unwrap();
        let sim = DriveSim::new(&robot, &sc, 1).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        let st = sim.plant().state();
        for i in 0..robot.n_cables() {
            assert!(st.tension_n[i] > 0.0, "{}: cable {i} slack", p.display());
        }
        n += 1;
    }
    assert!(n >= 10);
}

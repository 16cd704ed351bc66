//! The drive refuses to start a robot out of static equilibrium (issue 14 item 5): a start
//! pose where no tensions within the limits hold the platform is a typed configuration error
//! naming the robot, the cable and its tension range; the shipped 200 N prototype's home pose
//! starts at rest with every cable taut.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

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
        SimError::NoStaticEquilibrium {
            robot: name,
            pose_m,
            cable: Some(i),
            tension_min_n,
            tension_max_n,
            ..
        } => {
            assert_eq!(name, "prototype_2dof");
            assert_eq!(pose_m[..2], [0.95, 0.1]);
            let c = &robot.cables()[*i];
            assert_eq!(
                (*tension_min_n, *tension_max_n),
                (c.tension_min_n, c.tension_max_n)
            );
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

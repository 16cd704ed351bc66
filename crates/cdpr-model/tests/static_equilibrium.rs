//! `cdpr_model::tension::static_equilibrium` (the start-up check of the drive, issue 14 item
//! 5) against independent force balances: every shipped robot is in static equilibrium at
//! its home pose within its tension limits with every cable taut; the 200 N prototype's home
//! pose is, although a one-shot clamp of the minimum-norm solution about the mid tensions is
//! not; a pose where every cable pulls the same way is reported infeasible with the blocking
//! lower limit.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use cdpr_model::kinematics::Kinematics;
use cdpr_model::tension::{DistributionStatus, static_equilibrium};
use cdpr_model::{MotionType, Robot};
use nalgebra::{DMatrix, DVector, Vector3};

fn robots_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/robots")
}

fn load(name: &str) -> Robot {
    Robot::from_toml_path(robots_dir().join(format!("{name}.toml"))).unwrap()
}

/// Net wrench of gravity and the cable tensions on the platform at `pose`, summed here from
/// the anchors, the attachment points and the rotation (force, moment about the centre of
/// mass), world frame.
fn net_wrench(robot: &Robot, pose: &[f64], tau: &[f64]) -> (Vector3<f64>, Vector3<f64>) {
    let dim = robot.motion().point_dim();
    let mut p = Vector3::zeros();
    p.as_mut_slice()[..dim].copy_from_slice(&pose[..dim]);
    let rot = match robot.motion() {
        MotionType::PlanarRigidBody => {
            nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), pose[2]).into_inner()
        }
        MotionType::SpatialRigidBody => {
            nalgebra::Rotation3::new(Vector3::new(pose[3], pose[4], pose[5])).into_inner()
        }
        _ => nalgebra::Matrix3::identity(),
    };
    let mut f = robot.gravity_in_world_m_s2() * robot.mass_kg();
    let mut m = Vector3::zeros();
    for (c, t) in robot.cables().iter().zip(tau) {
        let rho = rot * c.attachment_in_platform;
        let d = c.anchor_in_world - p - rho;
        let force = d / d.norm() * *t;
        f += force;
        m += rho.cross(&force);
    }
    (f, m)
}

#[test]
fn every_shipped_robot_is_in_static_equilibrium_at_its_home_pose() {
    let mut n = 0;
    for e in std::fs::read_dir(robots_dir()).unwrap() {
        let path = e.unwrap().path();
        if path.extension().is_none_or(|x| x != "toml") {
            continue;
        }
        let robot = Robot::from_toml_path(&path).unwrap();
        let mut ik = Kinematics::new(&robot);
        let eq = static_equilibrium(&robot, &mut ik, robot.home_pose()).unwrap();
        let name = robot.name();
        assert_eq!(eq.status, DistributionStatus::Feasible, "{name}: {eq:?}");
        let m = robot.n_cables();
        for (i, c) in robot.cables().iter().enumerate() {
            let t = eq.tension_n[i];
            assert!(
                t > 0.0 && t >= c.tension_min_n - 1e-9 && t <= c.tension_max_n + 1e-9,
                "{name}: cable {i} at {t} N outside [{}, {}] N or slack",
                c.tension_min_n,
                c.tension_max_n
            );
        }
        let (f, mo) = net_wrench(&robot, robot.home_pose(), &eq.tension_n[..m]);
        let scale = robot.mass_kg() * robot.gravity_in_world_m_s2().norm().max(1.0);
        assert!(f.norm() < 1e-6 * scale, "{name}: net force {f:?}");
        if matches!(
            robot.motion(),
            MotionType::PlanarRigidBody | MotionType::SpatialRigidBody
        ) {
            let mz = if robot.motion() == MotionType::PlanarRigidBody {
                Vector3::new(0.0, 0.0, mo.z)
            } else {
                mo
            };
            assert!(mz.norm() < 1e-6, "{name}: net moment {mo:?}");
        }
        assert!(eq.residual < 1e-6, "{name}: residual {}", eq.residual);
        n += 1;
    }
    assert!(n >= 8, "robot files checked: {n}");
}

/// The 200 N prototype at its home pose: the mid tensions (100.5 N) are far from the static
/// ones (a few N). The minimum-norm correction about them sends cable 0 to about -28 N; a
/// single clamp to [1, 200] N then leaves ~29 N of the weight unbalanced (what the drive's own
/// distribution did, so the platform started falling and cable 0 went slack). The model's
/// distribution re-solves with cable 0 at its limit and holds the platform.
#[test]
fn prototype_200n_home_needs_the_resolved_distribution() {
    let robot = load("prototype_2dof_200n");
    let p = robot.home_pose();
    // one-shot clamp, computed here
    let mut s = DMatrix::<f64>::zeros(2, 3);
    for (i, c) in robot.cables().iter().enumerate() {
        let d = Vector3::new(c.anchor_in_world.x - p[0], c.anchor_in_world.y - p[1], 0.0);
        let u = d / d.norm();
        s[(0, i)] = u.x;
        s[(1, i)] = u.y;
    }
    let w = DVector::from_vec(vec![0.0, robot.mass_kg() * 9.81]);
    let mid = DVector::from_element(3, 100.5);
    let lam = (&s * s.transpose()).try_inverse().unwrap() * (&w - &s * &mid);
    let one_shot = &mid + s.transpose() * lam;
    assert!(one_shot[0] < -20.0, "one-shot tension {}", one_shot[0]);
    let clamped = one_shot.map(|t| t.clamp(1.0, 200.0));
    let (f_clamped, _) = net_wrench(&robot, p, clamped.as_slice());
    assert!(f_clamped.norm() > 20.0, "{f_clamped:?}");
    // the model's distribution
    let mut ik = Kinematics::new(&robot);
    let eq = static_equilibrium(&robot, &mut ik, p).unwrap();
    assert_eq!(eq.status, DistributionStatus::Feasible);
    assert!((eq.tension_n[0] - 1.0).abs() < 1e-9, "{:?}", eq.tension_n);
    let (f, _) = net_wrench(&robot, p, &eq.tension_n[..3]);
    assert!(f.norm() < 1e-9, "{f:?}");
}

/// At [0.95, 0.1] m every cable of the prototype pulls towards -x (all anchors lie to the
/// left), so no tensions >= 1 N balance the x force: infeasible, blocked by a lower limit.
#[test]
fn pose_where_every_cable_pulls_one_way_is_infeasible() {
    let robot = load("prototype_2dof");
    let p = [0.95, 0.1];
    assert!(robot.cables().iter().all(|c| c.anchor_in_world.x < p[0]));
    let mut ik = Kinematics::new(&robot);
    let eq = static_equilibrium(&robot, &mut ik, &p).unwrap();
    assert_eq!(eq.status, DistributionStatus::Infeasible);
    let (i, lower) = eq.blocking.expect("a blocking limit");
    assert!(lower, "blocked by the upper limit of cable {i}");
    assert!(i < 3);
    assert!(eq.residual > 1.0, "residual {}", eq.residual);
    // wrong pose length: a typed error, not a panic
    assert!(static_equilibrium(&robot, &mut ik, &[0.5]).is_err());
}

//! Rotating waypoints (issue 15): parsing of `orientation_rad`, the interpolated orientation
//! (relative rotation with the quintic time scaling), point-mass references unchanged, and
//! re-targeting the scenario's cut.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::float_cmp
)]

use cdpr_drive_sim::trajectory::{reference, reference_pose};
use cdpr_drive_sim::{FaultKind, Scenario, SimError};
use cdpr_model::MotionType;
use cdpr_model::rotation::{rotation_from_vector, twist_between};
use nalgebra::Vector3;

fn root() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/scenarios")
}

fn parse(wps: &str) -> Result<Scenario, SimError> {
    let text = format!(
        "name = \"t\"\nrobot = \"../robots/ipanema_2.toml\"\nduration_s = 1.0\n[trajectory]\nwaypoints = [{wps}]\n"
    );
    Scenario::from_toml_str(&text, "t", &root())
}

#[test]
fn orientation_keys_parse_and_are_validated() {
    let sc = parse(
        "{ t_s = 0.0, position_m = [0.0, 0.0, 1.5] }, { t_s = 1.0, position_m = [0.1, 0.0, 1.5], orientation_rad = [0.1, 0.0, -0.2] }",
    )
    .unwrap();
    assert_eq!(
        sc.waypoint_orientations_rad,
        vec![[0.0; 3], [0.1, 0.0, -0.2]]
    );
    let sc = parse("{ t_s = 0.0, position_m = [0.0, 0.0], orientation_rad = 0.25 }").unwrap();
    assert_eq!(sc.waypoint_orientations_rad, vec![[0.0, 0.0, 0.25]]);
    // no orientation anywhere: empty (the point-mass files are unchanged)
    let sc = parse("{ t_s = 0.0, position_m = [0.0, 0.0, 1.5] }").unwrap();
    assert!(sc.waypoint_orientations_rad.is_empty());
    for bad in [
        "{ t_s = 0.0, position_m = [0.0, 0.0, 1.5], orientation_rad = [0.1, 0.2] }",
        "{ t_s = 0.0, position_m = [0.0, 0.0, 1.5], orientation_rad = [4.0, 0.0, 0.0] }",
        "{ t_s = 0.0, position_m = [0.0, 0.0, 1.5], orientation_rad = nan }",
    ] {
        match parse(bad) {
            Err(SimError::Invalid { field, .. }) => {
                assert_eq!(field, "trajectory.waypoints[0].orientation_rad", "{bad}");
            }
            other => panic!("{bad}: {other:?}"),
        }
    }
    // a point-mass robot refuses an orientation; a planar one refuses a tilt
    let pm = Scenario::from_toml_str(
        "name = \"t\"\nrobot = \"../robots/planar_square_4.toml\"\nduration_s = 1.0\n[trajectory]\nwaypoints = [{ t_s = 0.0, position_m = [0.0, 0.0], orientation_rad = 0.1 }]\n",
        "t",
        &root(),
    )
    .unwrap();
    let robot = cdpr_model::Robot::from_toml_path(&pm.robot_path).unwrap();
    assert!(matches!(
        cdpr_drive_sim::DriveSim::new(&robot, &pm, 1),
        Err(SimError::Invalid { .. })
    ));
    let pl = Scenario::from_toml_str(
        "name = \"t\"\nrobot = \"../robots/planar_rigid_5.toml\"\nduration_s = 1.0\n[trajectory]\nwaypoints = [{ t_s = 0.0, position_m = [0.0, 0.0], orientation_rad = [0.1, 0.0, 0.0] }]\n",
        "t",
        &root(),
    )
    .unwrap();
    let robot = cdpr_model::Robot::from_toml_path(&pl.robot_path).unwrap();
    assert!(matches!(
        cdpr_drive_sim::DriveSim::new(&robot, &pl, 1),
        Err(SimError::Invalid { .. })
    ));
}

/// The orientation follows the relative rotation of each segment: at the quintic's
/// midpoint it is half of it (a rotation about the segment's one fixed world axis), the
/// angular velocity and acceleration equal finite differences of the orientation
/// (`twist_between`, world), rest at the waypoints, holds outside.
#[test]
fn orientation_interpolates_the_relative_rotation() {
    let sc = Scenario::from_toml_path(root().join("ipanema_2_rotate_cut.toml")).unwrap();
    let (w, o) = (&sc.waypoints, &sc.waypoint_orientations_rad);
    let m = MotionType::SpatialRigidBody;
    // h: the rotation-vector log loses relative precision for tiny angles (acos near 1)
    let h = 1e-4;
    for &t in &[0.9, 1.5, 2.2, 3.1, 4.0, 5.7] {
        let (r0, rm, rp) = (
            reference_pose(w, o, m, t),
            reference_pose(w, o, m, t - h),
            reference_pose(w, o, m, t + h),
        );
        let mut d = [0.0; 6];
        twist_between(m, &rm.pose(m)[..6], &rp.pose(m)[..6], &mut d);
        for k in 0..3 {
            assert!(
                (d[3 + k] / (2.0 * h) - r0.omega_rad_s[k]).abs() < 1e-6,
                "omega at {t}: {:?} vs {:?}",
                d.map(|x| x / (2.0 * h)),
                r0.omega_rad_s
            );
            let a_fd = (rp.omega_rad_s[k] - rm.omega_rad_s[k]) / (2.0 * h);
            assert!((a_fd - r0.alpha_rad_s2[k]).abs() < 1e-4, "alpha at {t}");
        }
    }
    // midpoint of segment 1: R = exp(phi / 2) R_a with phi = log(R_b R_a^T)
    let (ta, tb) = (w[1].t_s, w[2].t_s);
    let ra = rotation_from_vector(&Vector3::from(o[1]));
    let rb = rotation_from_vector(&Vector3::from(o[2]));
    let mid = reference_pose(w, o, m, 0.5 * (ta + tb));
    let r_mid = rotation_from_vector(&Vector3::from(mid.theta_rad));
    // R_mid R_a^T and R_b R_mid^T are the same half rotation
    let e = (r_mid * ra.transpose()) - (rb * r_mid.transpose());
    assert!(e.norm() < 1e-12, "{e}");
    assert_eq!(reference_pose(w, o, m, 0.0).theta_rad, o[0]);
    assert_eq!(reference_pose(w, o, m, tb).omega_rad_s, [0.0; 3]);
    assert_eq!(reference_pose(w, o, m, 99.0).theta_rad, o[3]);
}

/// Point masses get exactly the position-only reference (bit for bit).
#[test]
fn point_mass_reference_is_unchanged() {
    let sc = Scenario::from_toml_path(root().join("planar_square_linear.toml")).unwrap();
    assert!(sc.waypoint_orientations_rad.is_empty());
    for k in 0..3000 {
        let t = f64::from(k) * 1e-3;
        let a = reference(&sc.waypoints, t);
        let b = reference_pose(&sc.waypoints, &[], MotionType::PlanarPointMass, t);
        assert_eq!(a, b);
        let c = reference_pose(
            &sc.waypoints,
            &[[0.0, 0.0, 0.3]],
            MotionType::SpatialPointMass,
            t,
        );
        assert_eq!(a, c);
    }
}

#[test]
fn the_cut_can_be_retargeted() {
    let sc = Scenario::from_toml_path(root().join("ipanema_2_rotate_cut.toml")).unwrap();
    let (c0, t0) = sc.first_cut().unwrap();
    let sc5 = sc.clone().with_cut_cable(5, None).unwrap();
    assert_eq!(sc5.first_cut(), Some((5, t0)));
    assert_ne!(c0, 5);
    let sc6 = sc.clone().with_cut_cable(6, Some(2.0)).unwrap();
    assert_eq!(sc6.first_cut(), Some((6, 2.0)));
    assert!(sc.clone().with_cut_cable(1, Some(-1.0)).is_err());
    let mut none = sc;
    none.faults
        .retain(|f| !matches!(f.kind, FaultKind::CutCable { .. }));
    assert!(none.with_cut_cable(1, None).is_err());
}

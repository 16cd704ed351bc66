//! The uneven stadium rig (issue 18, `configs/robots/stadium_uneven.toml`): it starts in static
//! equilibrium within its tension bounds, the core builds an ellipse planner for every cable
//! (any 4-cable suspended point-mass layout, docs/ellipse-derivation.md D.13), readiness gets a
//! `v_f,max` from it, and the shipped cut selects the ellipse. The two-process demo of the same
//! scenario runs in `e2e.rs`.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use nalgebra::{Matrix3x4, Vector3};
use supervisor::kin::full_mask;
use supervisor::output::PlanKind;
use supervisor::recovery::RecoveryPlanners;

fn root() -> PathBuf {
    // the root package: its manifest directory is the repository root
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn robot() -> cdpr_model::Robot {
    cdpr_model::Robot::from_toml_path(root().join("configs/robots/stadium_uneven.toml")).unwrap()
}

fn scenario() -> cdpr_drive_sim::Scenario {
    cdpr_drive_sim::Scenario::from_toml_path(
        root().join("configs/scenarios/stadium_uneven_ellipse.toml"),
    )
    .unwrap()
}

#[test]
fn the_rig_is_uneven_and_not_a_rectangle() {
    let r = robot();
    let a: Vec<Vector3<f64>> = r.cables().iter().map(|c| c.anchor_in_world).collect();
    let (zmin, zmax) = a
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| {
            (l.min(p.z), h.max(p.z))
        });
    let span = (0..4)
        .map(|i| (a[i] - a[(i + 1) % 4]).xy().norm())
        .fold(0.0_f64, f64::max);
    assert!((30.0..=120.0).contains(&span), "span {span}");
    assert!(zmax - zmin > 0.1 * span && zmax - zmin <= 0.2 * span);
    // no corner of the footprint is a right angle
    for i in 0..4 {
        let (e1, e2) = (
            (a[(i + 1) % 4] - a[i]).xy().try_normalize(1e-9).unwrap(),
            (a[(i + 3) % 4] - a[i]).xy().try_normalize(1e-9).unwrap(),
        );
        assert!(e1.dot(&e2).abs() > 0.05, "corner {i} is a right angle");
    }
    assert!((10.0..100.0).contains(&r.mass_kg()));
}

/// The drive starts at rest at the first waypoint (and the home pose is the reference pose):
/// its static tensions hold the weight exactly (independent force balance) inside the bounds.
#[test]
fn starts_in_static_equilibrium_within_tension_bounds() {
    let r = robot();
    let sc = scenario();
    let ctl =
        cdpr_drive_sim::NominalController::new(&r, sc.drive.bandwidth_hz, sc.drive.damping_ratio);
    let home = r.home_pose();
    for p in [
        sc.waypoints[0].position_in_world_m,
        [home[0], home[1], home[2]],
    ] {
        let tau = ctl.static_tensions(&p);
        let pv = Vector3::from(p);
        let mut s = Matrix3x4::zeros();
        for (i, c) in r.cables().iter().enumerate() {
            assert!(
                tau[i] > c.tension_min_n + 1.0 && tau[i] < c.tension_max_n,
                "{p:?}: cable {i} static tension {} N",
                tau[i]
            );
            s.set_column(i, &(c.anchor_in_world - pv).try_normalize(1e-9).unwrap());
        }
        let f = s * nalgebra::Vector4::new(tau[0], tau[1], tau[2], tau[3]);
        let w = r.mass_kg() * r.gravity_in_world_m_s2();
        assert!(
            (f + w).norm() < 1e-6 * w.norm(),
            "{p:?}: net force {:?}",
            f + w
        );
    }
}

#[test]
fn the_core_selects_the_ellipse_on_the_uneven_rig() {
    let r = robot();
    let sc = scenario();
    let (params, _) = supervisor::model::params_from_robot(&r).unwrap();
    let mut rp = RecoveryPlanners::from_robot(&r);
    let home = Vector3::from_row_slice(&r.home_pose()[..3]);
    for i in 0..4 {
        assert!(rp.has_ellipse(i), "no ellipse planner for cable {i}");
    }
    // readiness input: the ellipse v_f,max where the cut cable's plane leaves room
    let v = rp.vf_max(&params, 3, &home);
    assert!(v.is_finite() && v > 1.0, "v_f,max {v}");
    // the nominal state at the shipped cut (quintic rest-to-rest between the two waypoints)
    let (cable, t_cut) = sc.first_cut().unwrap();
    let (w0, w1) = (&sc.waypoints[0], &sc.waypoints[1]);
    let s = (t_cut - w0.t_s) / (w1.t_s - w0.t_s);
    let u = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
    let du = 30.0 * s * s * (1.0 - s) * (1.0 - s) / (w1.t_s - w0.t_s);
    let d = Vector3::from(w1.position_in_world_m) - Vector3::from(w0.position_in_world_m);
    let p = Vector3::from(w0.position_in_world_m) + u * d;
    let vel = du * d;
    assert!(vel.norm() > 8.0, "the cut is mid-pass at speed");
    let healthy = full_mask(4) & !(1u16 << cable);
    let (plan, sel) = rp.plan(&params, cable, healthy, &p, &vel);
    let plan = plan.expect("a plan");
    assert_eq!(plan.kind, PlanKind::Ellipse, "selection {sel:?}");
}

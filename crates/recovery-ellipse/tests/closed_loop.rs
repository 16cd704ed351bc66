//! Chapter 7.2 tests E-H-like failures on the prototype (tau_max = 200 N): closed loop with
//! the cdpr-model simulator (elastic cables, winch inertia/damping), tensions in bounds at
//! every simulator step, landing reached at rest.
#![allow(clippy::unwrap_used, clippy::needless_range_loop, clippy::float_cmp)]
use recovery_ellipse::closed_loop::{ClosedLoopScenario, run_closed_loop};
use recovery_ellipse::*;

fn prototype() -> (cdpr_model::Robot, EllipsePlanner) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../configs/robots/prototype_2dof_200n.toml");
    let robot = cdpr_model::Robot::from_toml_path(path).unwrap();
    let geo = EllipseGeometry::from_robot(&robot, 2, None).unwrap();
    (
        robot,
        EllipsePlanner::new(geo, PlannerSettings::thesis(true)).unwrap(),
    )
}

/// Pre-failure static tensions with the third cable at m3 g (the thesis's hanging mass).
fn pre_failure(robot: &cdpr_model::Robot, p: [f64; 3]) -> [f64; 4] {
    let t3 = 0.513 * 9.81;
    let c = robot.cables();
    let u = |i: usize| {
        let d = [
            c[i].anchor_in_world[0] - p[0],
            c[i].anchor_in_world[1] - p[1],
        ];
        let n = d[0].hypot(d[1]);
        [d[0] / n, d[1] / n]
    };
    let (u0, u1, u2) = (u(0), u(1), u(2));
    let f = [-t3 * u2[0], robot.mass_kg() * 9.81 - t3 * u2[1]];
    let det = u0[0] * u1[1] - u1[0] * u0[1];
    [
        (f[0] * u1[1] - u1[0] * f[1]) / det,
        (u0[0] * f[1] - f[0] * u0[1]) / det,
        t3,
        0.0,
    ]
}

#[test]
fn tests_e_to_h_keep_tensions_in_bounds_in_closed_loop() {
    let (robot, pl) = prototype();
    let (tmin, tmax) = (pl.geometry().tension_min_n, pl.geometry().tension_max_n);
    // four velocity orientations as in tests A-D / E-H (4th quadrant twice, 1st, 3rd)
    let cases = [
        ([0.65, 0.85, 0.0], [0.60, -0.40, 0.0]),
        ([0.65, 0.85, 0.0], [0.30, -0.60, 0.0]),
        ([0.60, 0.80, 0.0], [0.50, 0.40, 0.0]),
        ([0.70, 0.85, 0.0], [-0.50, -0.40, 0.0]),
    ];
    for (name, (p, v)) in ["E", "F", "G", "H"].iter().zip(cases) {
        let sc = ClosedLoopScenario {
            position_in_world: p,
            velocity_in_world: v,
            pre_failure_tensions_n: pre_failure(&robot, p),
            detection_delay_s: 0.02,
            control_dt_s: 1e-3,
            kp_per_s2: 100.0,
            kd_per_s: 20.0,
            settle_s: 1.0,
        };
        let r = run_closed_loop(&robot, &pl, &sc, Strategy::Heuristic).unwrap();
        eprintln!("test {name}: {r:?}");
        assert_eq!(r.status, PlanStatus::Feasible, "test {name}");
        assert!(r.samples > 10_000);
        assert!(
            r.min_tension_n >= tmin - 1e-6 && r.max_tension_n <= tmax + 1e-6,
            "test {name}: {r:?}"
        );
        assert!(
            r.final_error_m < 5e-3 && r.final_speed_m_s < 1e-2,
            "test {name}: {r:?}"
        );
    }
}

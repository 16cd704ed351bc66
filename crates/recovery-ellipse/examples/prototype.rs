//! Thesis 6.3 / 7.2 on the prototype (tau_max = 200 N): y_max, feasible x_c interval and the
//! closed-loop tests E-H with the cdpr-model simulator.
#![allow(clippy::unwrap_used, clippy::expect_used)]
use recovery_ellipse::closed_loop::{ClosedLoopScenario, run_closed_loop};
use recovery_ellipse::gamma::gamma_interval;
use recovery_ellipse::*;

fn main() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../configs/robots/prototype_2dof_200n.toml");
    let robot = cdpr_model::Robot::from_toml_path(path).unwrap();
    let geo = EllipseGeometry::from_robot(&robot, 2, None).unwrap();
    let pl = EllipsePlanner::new(geo, PlannerSettings::thesis(true)).unwrap();
    let lim = pl.limits();
    println!(
        "cos(beta_max) = {:.5}, y_max (rel. anchors) = {:.4} m, world y_max = {:.4} m",
        lim.cos_beta_max,
        lim.z_max,
        pl.z_max_in_world()
    );
    // thesis frame: box x in [0, b] -> d = b
    let mut g2 = geo;
    g2.box_min_in_world[0] = 0.0;
    g2.box_max_in_world[0] = 0.865;
    let pl2 = EllipsePlanner::new(g2, PlannerSettings::thesis(true)).unwrap();
    println!(
        "thesis box x in [0, b]: y_max (rel. anchors) = {:.4} m",
        pl2.limits().z_max
    );
    let t3 = 0.513 * 9.81;
    let c = robot.cables();
    let pre = |p: [f64; 3]| {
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
    };
    let cases = [
        ("E", [0.65, 0.85, 0.0], [0.60, -0.40, 0.0]),
        ("F", [0.65, 0.85, 0.0], [0.30, -0.60, 0.0]),
        ("G", [0.60, 0.80, 0.0], [0.50, 0.40, 0.0]),
        ("H", [0.70, 0.85, 0.0], [-0.50, -0.40, 0.0]),
    ];
    println!(
        "| test | v at break [m/s] | detected p [m] | v_f,max [m/s] | omega window [rad/s] | x_c interval at chosen omega [m] | landing [m] | T [s] | exact T [s] | tau min/max closed loop [N] | final error [mm] |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for (name, p, v) in cases {
        let sc = ClosedLoopScenario {
            position_in_world: p,
            velocity_in_world: v,
            pre_failure_tensions_n: pre(p),
            detection_delay_s: 0.02,
            control_dt_s: 1e-3,
            kp_per_s2: 100.0,
            kd_per_s: 20.0,
            settle_s: 1.0,
        };
        let r = run_closed_loop(&robot, &pl, &sc, Strategy::Heuristic).unwrap();
        let d = r.detected;
        let cn = pl.canonical();
        let (pc, vc) = (
            cn.to_canonical(d.position_in_world),
            cn.vec_to_canonical(d.velocity_in_world),
        );
        let range = pl.omega_range(&d).unwrap();
        let out = pl.plan(&d, Strategy::Heuristic);
        let plan = out.plan.unwrap();
        let om = plan.ellipse().omega;
        let iv = gamma_interval(cn, lim, pc, vc, om).unwrap();
        let te = exact_min_duration(&plan, &pl.verify_bounds(), 1e-3);
        println!(
            "| {name} | [{:.2}, {:.2}] | [{:.4}, {:.4}] | {:.3} | [{:.3}, {:.3}] | [{:.4}, {:.4}] | [{:.4}, {:.4}] | {:.3} | {:.3} | {:.2} / {:.2} | {:.4} |",
            v[0],
            v[1],
            d.position_in_world[0],
            d.position_in_world[1],
            pl.max_failure_speed_m_s(d.position_in_world),
            range.w2_min.sqrt(),
            range.w2_max.sqrt(),
            iv.0,
            iv.1,
            r.landing_in_world[0],
            r.landing_in_world[1],
            r.plan_duration_s,
            te,
            r.min_tension_n,
            r.max_tension_n,
            1e3 * r.final_error_m
        );
    }
}

//! Closed loop: the spatial 4-cable cube of 4.3.3 (cable D broken) and the
//! 2-DOF prototype of Table 4 (cable 2 = A3 broken, tests A-D of 7.1 plus the
//! 2nd quadrant), tensions through the winch model. Same checks as the planar
//! campaign: every sample in bounds with the broken cable at 0, every run at
//! rest (|v| < 1 mm/s) inside the residual workspace, inside the collision box.
#![allow(
    clippy::needless_range_loop,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic
)]

mod common;

use common::{RunResult, config, run};
use recovery_linear::{ConnectingPathMethod, LinearRecovery, RecoverySettings};

fn check(ctx: &str, r: &RunResult) -> f64 {
    let t = r
        .time_to_rest_s
        .unwrap_or_else(|| panic!("never at rest: {ctx}: {r:?}"));
    assert!(r.end_speed < 1e-3, "{ctx}: {r:?}");
    assert!(
        r.end_in_residual_ws,
        "not in the residual workspace: {ctx}: {r:?}"
    );
    assert!(!r.left_box, "left the collision box: {ctx}: {r:?}");
    t
}

#[test]
fn spatial_cube_thesis_failure_and_grid() {
    let robot = config("spatial_cube_4");
    let sp = robot.safe_points()[0].position_in_world;
    let settings = RecoverySettings::new([sp.x, sp.y, sp.z]);
    let broken = [3usize]; // D
    // 4.3.3: linear trajectory (0.4,-0.8,-0.5) -> (1.7,-1,-1.6) m in T = 1 s, failure at 60 % T.
    let xi = [0.4, -0.8, -0.5];
    let xf = [1.7, -1.0, -1.6];
    println!(
        "\nspatial_cube_4, cable D broken: law | failure p | v | CP end t, p, |v''_y| | time to rest s | peak tensions N | end p"
    );
    for (law, s, sd) in [("constant velocity", 0.6, 1.0), ("quintic", 0.68256, 1.728)] {
        let p0 = [
            xi[0] + s * (xf[0] - xi[0]),
            xi[1] + s * (xf[1] - xi[1]),
            xi[2] + s * (xf[2] - xi[2]),
        ];
        let v0 = [
            sd * (xf[0] - xi[0]),
            sd * (xf[1] - xi[1]),
            sd * (xf[2] - xi[2]),
        ];
        let mut planner = LinearRecovery::new(&robot, &broken, settings).unwrap();
        let r = run(&robot, &mut planner, &broken, p0, v0, 30.0);
        let t = check(law, &r);
        println!(
            "{law} | {p0:.3?} | {v0:.3?} | {:?} | {t:.3} | {:.2?} | {:.3?}",
            r.cp_end.map(|(t, p, _)| (t, p)),
            r.peak_tension_n,
            r.end_position
        );
        assert!(r.cp_steps > 0, "the thesis failure needs a connecting path");
    }
    // grid of failure positions and velocities
    let (mut n, mut tmax, mut peak) = (0, 0.0_f64, [0.0_f64; 4]);
    for &px in &[0.4, 1.0, 1.5] {
        for &py in &[-1.5, -1.0, -0.4] {
            for &pz in &[-1.5, -1.0] {
                for dir in 0..6 {
                    let mut v0 = [0.0; 3];
                    v0[dir / 2] = if dir % 2 == 0 { 0.5 } else { -0.5 };
                    let mut planner = LinearRecovery::new(&robot, &broken, settings).unwrap();
                    let r = run(&robot, &mut planner, &broken, [px, py, pz], v0, 30.0);
                    let t = check(&format!("cube p=({px},{py},{pz}) v={v0:?}"), &r);
                    n += 1;
                    tmax = tmax.max(t);
                    for i in 0..4 {
                        peak[i] = peak[i].max(r.peak_tension_n[i]);
                    }
                }
            }
        }
    }
    println!("cube grid: {n} runs, max time to rest {tmax:.2} s, peak tensions {peak:.2?} N");
}

#[test]
fn prototype_tests_a_to_d_all_quadrants() {
    let robot = config("prototype_2dof");
    let sp = robot.safe_points()[0].position_in_world;
    let broken = [2usize]; // A3
    let cases = [
        ("A (4th quadrant)", [0.45, -0.25]),
        ("B (4th quadrant, steep)", [0.25, -0.45]),
        ("C (1st quadrant)", [0.35, 0.35]),
        ("D (3rd quadrant)", [-0.35, -0.35]),
        ("2nd quadrant", [-0.35, 0.35]),
    ];
    println!(
        "\nprototype_2dof, A3 broken: method | failure p | test | CP steps | time to rest s | peak tensions N | end p"
    );
    for (mname, method) in [
        (
            "quadrant rule (6.43)",
            ConnectingPathMethod::QuadrantRule { v_max_m_s: 1.5 },
        ),
        ("exact LP", ConnectingPathMethod::ExactLp),
    ] {
        for p0 in [[0.30, 0.70], [0.55, 0.55], [0.75, 0.45]] {
            for (name, v) in cases {
                let mut settings = RecoverySettings::new([sp.x, sp.y, 0.0]);
                settings.method = method;
                settings.radial_force_max_n = Some(5.0); // ~0.5 m g: see BENCHMARKS.md
                let mut planner = LinearRecovery::new(&robot, &broken, settings).unwrap();
                let r = run(
                    &robot,
                    &mut planner,
                    &broken,
                    [p0[0], p0[1], 0.0],
                    [v[0], v[1], 0.0],
                    30.0,
                );
                let t = check(&format!("{mname} {name} p0={p0:?}"), &r);
                println!(
                    "{mname} | {p0:?} | {name} | {} | {t:.3} | {:.2?} | [{:.3}, {:.3}]",
                    r.cp_steps, r.peak_tension_n, r.end_position[0], r.end_position[1]
                );
            }
        }
    }
}

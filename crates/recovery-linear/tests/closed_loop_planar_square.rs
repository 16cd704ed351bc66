//! Closed loop, planar 4-cable square (ch. 4.2.4): each cable broken in turn,
//! from a grid of failure positions and velocities, tensions through the
//! winch model. Every sample: tensions in the after-failure bounds, broken
//! cable at 0; every run: at rest (|v| < 1 mm/s) inside the residual
//! workspace, inside the collision box throughout.
#![allow(
    clippy::needless_range_loop,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic
)]

mod common;

use common::{config, run};
use recovery_linear::{LinearRecovery, RecoverySettings};

fn campaign(name: &str, cap: Option<f64>, speeds: &[f64]) {
    let robot = config(name);
    println!(
        "\n{name} (cap {cap:?} N): broken | runs | time to rest s (mean / max) | peak tension N per cable | CP steps max"
    );
    for broken in 0..4 {
        let sp = robot.safe_points()[broken].position_in_world;
        let mut settings = RecoverySettings::new([sp.x, sp.y, 0.0]);
        settings.tension_max_after_failure_n = cap;
        let (mut n, mut sum_t, mut max_t, mut cp_max) = (0, 0.0, 0.0_f64, 0);
        let mut peak = [0.0_f64; 4];
        for &px in &[-0.5, 0.0, 0.5] {
            for &py in &[-0.5, 0.0, 0.5] {
                for &speed in speeds {
                    for dir in 0..8 {
                        let th = f64::from(dir) * std::f64::consts::FRAC_PI_4;
                        let v0 = [speed * th.cos(), speed * th.sin(), 0.0];
                        let mut planner = LinearRecovery::new(&robot, &[broken], settings).unwrap();
                        let r = run(&robot, &mut planner, &[broken], [px, py, 0.0], v0, 30.0);
                        let ctx = format!("{name} broken {broken} p=({px},{py}) v={v0:?}: {r:?}");
                        let t = r
                            .time_to_rest_s
                            .unwrap_or_else(|| panic!("never at rest: {ctx}"));
                        assert!(r.end_speed < 1e-3, "{ctx}");
                        assert!(r.end_in_residual_ws, "not in the residual workspace: {ctx}");
                        assert!(!r.left_box, "left the collision box: {ctx}");
                        n += 1;
                        sum_t += t;
                        max_t = max_t.max(t);
                        cp_max = cp_max.max(r.cp_steps);
                        for i in 0..4 {
                            peak[i] = peak[i].max(r.peak_tension_n[i]);
                        }
                    }
                }
            }
        }
        println!(
            "{broken} | {n} | {:.2} / {:.2} | [{:.2}, {:.2}, {:.2}, {:.2}] | {cp_max}",
            sum_t / f64::from(n),
            max_t,
            peak[0],
            peak[1],
            peak[2],
            peak[3]
        );
        assert!(peak[broken] == 0.0);
    }
}

#[test]
fn planar_square_ch4_each_cable_broken_grid() {
    campaign("planar_square_4_ch4", Some(7.5), &[0.3, 0.6]);
}

#[test]
fn planar_square_ch3_limits_each_cable_broken_grid() {
    campaign("planar_square_4", None, &[0.3, 0.6]);
}

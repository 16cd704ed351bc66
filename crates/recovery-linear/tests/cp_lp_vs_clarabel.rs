//! The connecting-path LPs (4.2)/(4.7) built by the planner for the real
//! configurations (2x4 planar, 3x4 cube, 6x8 rigid body) at seeded random
//! states: exact solver vs clarabel (objective and status), and the exact
//! solution satisfies every constraint.
#![allow(
    clippy::needless_range_loop,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic
)]

mod common;

use common::config;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use recovery_linear::reference::clarabel_solve;
use recovery_linear::{LinearRecovery, LpStatus, PlatformState, RecoverySettings};

#[test]
fn planner_lps_match_clarabel_on_real_robots() {
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    println!("\nrobot | broken | states | optimal | infeasible | max |obj diff|");
    for (name, broken) in [
        ("planar_square_4_ch4", 1usize),
        ("spatial_cube_4", 3),
        ("ipanema_8", 0),
    ] {
        let robot = config(name);
        let sp = robot.safe_points()[0].position_in_world;
        let mut planner =
            LinearRecovery::new(&robot, &[broken], RecoverySettings::new([sp.x, sp.y, sp.z]))
                .unwrap();
        let bx = robot.collision_box();
        let dof = robot.dof();
        let (mut n_opt, mut n_inf, mut worst) = (0, 0, 0.0_f64);
        for _ in 0..300 {
            let mut pose = robot.home_pose().to_vec();
            let mut twist = vec![0.0; dof];
            let nf = if robot.motion().is_planar() { 2 } else { 3 };
            for k in 0..nf {
                pose[k] = rng.random_range(bx.min_in_world[k]..bx.max_in_world[k]);
                twist[k] = rng.random_range(-1.0..1.0);
            }
            for k in nf..dof {
                pose[k] = rng.random_range(-0.1..0.1);
                twist[k] = rng.random_range(-0.2..0.2);
            }
            let st = PlatformState::from_slices(&pose, &twist).unwrap();
            let Some(lp) = planner.connecting_path_lp(&st) else {
                continue;
            };
            let exact = lp.solve();
            let Some(reference) = clarabel_solve(&lp) else {
                continue;
            };
            assert_eq!(
                exact.status, reference.status,
                "{name}: status differs at {pose:?}"
            );
            if exact.status == LpStatus::Optimal {
                n_opt += 1;
                let diff = (exact.objective - reference.objective).abs();
                assert!(
                    diff < 1e-5 * (1.0 + exact.objective.abs()),
                    "{name}: {} vs {}",
                    exact.objective,
                    reference.objective
                );
                worst = worst.max(diff);
                let gx: f64 = (0..lp.n).map(|j| lp.g_ineq[j] * exact.x[j]).sum();
                assert!(gx >= lp.h_ineq - 1e-7);
                for r in 0..lp.k_eq {
                    let ax: f64 = (0..lp.n).map(|j| lp.a_eq[r][j] * exact.x[j]).sum();
                    assert!((ax - lp.b_eq[r]).abs() < 1e-7);
                }
                for j in 0..lp.n {
                    assert!(exact.x[j] >= lp.lo[j] && exact.x[j] <= lp.hi[j]);
                }
            } else {
                n_inf += 1;
            }
        }
        println!("{name} | {broken} | 300 | {n_opt} | {n_inf} | {worst:.1e}");
        assert!(n_opt > 0);
    }
}

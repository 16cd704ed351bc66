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
            let exact = lp.solve().unwrap();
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

/// Random pose and twist inside the collision box (small attitudes for rigid bodies).
fn random_state(rng: &mut ChaCha8Rng, robot: &cdpr_model::Robot) -> PlatformState {
    let bx = robot.collision_box();
    let dof = robot.dof();
    let nf = if robot.motion().is_planar() { 2 } else { 3 };
    let mut pose = robot.home_pose().to_vec();
    let mut twist = vec![0.0; dof];
    for k in 0..nf {
        pose[k] = rng.random_range(bx.min_in_world[k]..bx.max_in_world[k]);
        twist[k] = rng.random_range(-1.0..1.0);
    }
    for k in nf..dof {
        pose[k] = rng.random_range(-0.1..0.1);
        twist[k] = rng.random_range(-0.2..0.2);
    }
    PlatformState::from_slices(&pose, &twist).unwrap()
}

#[test]
fn line_wec_and_static_lps_match_clarabel_on_real_robots() {
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    println!("\nrobot | line LPs optimal | infeasible | static feasible | infeasible");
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
        let nf = if robot.motion().is_planar() { 2 } else { 3 };
        let (mut line_opt, mut line_inf, mut st_opt, mut st_inf) = (0, 0, 0, 0);
        for _ in 0..300 {
            let st = random_state(&mut rng, &robot);
            let mut d = [0.0; 3];
            for v in d.iter_mut().take(nf) {
                *v = rng.random_range(-1.0..1.0);
            }
            let n = d.iter().map(|v| v * v).sum::<f64>().sqrt();
            d.iter_mut().for_each(|v| *v /= n);
            // the line LP, maximised and minimised
            let (lp_max, dw) = planner.line_wec_lp(&st, &d).unwrap();
            let mut lp_min = lp_max.clone();
            lp_min.c.iter_mut().for_each(|c| *c = -*c);
            let mut extremes = [f64::NAN; 2];
            for (e, lp) in extremes.iter_mut().zip([&lp_max, &lp_min]) {
                let exact = lp.solve().unwrap();
                let reference = clarabel_solve(lp).expect("clarabel answers");
                assert_eq!(exact.status, reference.status, "{name}: line LP status");
                if exact.status == LpStatus::Optimal {
                    let diff = (exact.objective - reference.objective).abs();
                    assert!(
                        diff < 1e-5 * (1.0 + reference.objective.abs()),
                        "{name}: line LP {} vs clarabel {}",
                        exact.objective,
                        reference.objective
                    );
                    *e = exact.objective;
                }
            }
            match planner.wec_along(&st, &d) {
                Some((lmin, lmax)) => {
                    line_opt += 1;
                    // the planner's lambda range is the LP optimum plus d^T w_ext
                    assert!((lmax - (extremes[0] + dw)).abs() < 1e-6 * (1.0 + lmax.abs()));
                    assert!((lmin - (-extremes[1] + dw)).abs() < 1e-6 * (1.0 + lmin.abs()));
                    assert!(lmin <= lmax + 1e-9);
                }
                None => {
                    line_inf += 1;
                    assert!(
                        extremes.iter().all(|e| e.is_nan()),
                        "{name}: infeasible line"
                    );
                }
            }
            // the static distribution (feasibility) LP
            let lp = planner.static_equilibrium_lp(&st).unwrap();
            let exact = lp.solve().unwrap();
            let reference = clarabel_solve(&lp).expect("clarabel answers");
            assert_eq!(exact.status, reference.status, "{name}: static LP status");
            if exact.status == LpStatus::Optimal {
                st_opt += 1;
                for r in 0..lp.k_eq {
                    let ax: f64 = (0..lp.n).map(|j| lp.a_eq[r][j] * exact.x[j]).sum();
                    assert!((ax - lp.b_eq[r]).abs() < 1e-7 * (1.0 + lp.b_eq[r].abs()));
                }
                for j in 0..lp.n {
                    assert!(exact.x[j] >= lp.lo[j] && exact.x[j] <= lp.hi[j]);
                }
            } else {
                st_inf += 1;
            }
        }
        println!("{name} | {line_opt} | {line_inf} | {st_opt} | {st_inf}");
        assert!(
            line_opt > 0 && st_opt > 0,
            "{name}: feasible cases exercised"
        );
    }
}

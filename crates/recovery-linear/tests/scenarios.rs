//! Failure scenarios and residual-workspace membership: the zonotope capacity
//! margin (wec-zonotope) and the planner's exact-LP static-equilibrium test
//! agree on the residual workspace; two-cable failures are listed only when a
//! workspace remains.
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
use recovery_linear::{
    LinearRecovery, PlatformState, RecoverySettings, ScenarioAnalyzer, failure_scenarios,
};

#[test]
fn membership_agrees_between_zonotope_margin_and_exact_lp() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for (name, broken) in [
        ("planar_square_4_ch4", 1usize),
        ("spatial_cube_4", 3),
        ("prototype_2dof", 2),
    ] {
        let robot = config(name);
        let mut an = ScenarioAnalyzer::new(&robot, &[broken], None).unwrap();
        let sp = robot.safe_points()[0].position_in_world;
        let mut planner =
            LinearRecovery::new(&robot, &[broken], RecoverySettings::new([sp.x, sp.y, sp.z]))
                .unwrap();
        let bx = robot.collision_box();
        let nf = if robot.motion().is_planar() { 2 } else { 3 };
        let (mut agree, mut inside, mut total) = (0, 0, 0);
        for _ in 0..400 {
            let mut p = [0.0; 3];
            for k in 0..nf {
                p[k] = rng.random_range(bx.min_in_world[k]..bx.max_in_world[k]);
            }
            let margin = an.margin(&p).unwrap();
            if margin.abs() < 1e-6 {
                continue; // on the boundary
            }
            let st = PlatformState::from_slices(&p[..nf], &[0.0; 3][..nf]).unwrap();
            let mut tau = vec![0.0; robot.n_cables()];
            planner.reset();
            planner.step(&st, &mut tau).unwrap();
            let lp_inside = planner.report().in_residual_workspace;
            total += 1;
            inside += usize::from(margin > 0.0);
            agree += usize::from(lp_inside == (margin > 0.0));
        }
        println!("{name}: {agree}/{total} agree, {inside} inside");
        assert_eq!(agree, total, "{name}");
        assert!(inside > 0 && inside < total);
    }
}

#[test]
fn scenarios_list_single_failures_and_surviving_pairs() {
    let square = config("planar_square_4_ch4");
    let sc = failure_scenarios(&square, Some(7.5), 15).unwrap();
    println!("planar_square_4_ch4 scenarios: {sc:?}");
    // zero gravity: each single failure leaves a triangle; of the pairs only the opposite ones
    // ([0, 2], [1, 3]) keep a workspace, the diagonal where the two remaining cables are collinear
    let singles: Vec<_> = sc.iter().filter(|s| s.broken.len() == 1).collect();
    assert_eq!(singles.len(), 4);
    for (i, s) in singles.iter().enumerate() {
        assert_eq!(s.broken, vec![i]);
        assert!(
            s.feasible_fraction > 0.1 && s.feasible_fraction < 0.5,
            "a triangle of the square: {s:?}"
        );
    }
    let pairs: Vec<Vec<usize>> = sc
        .iter()
        .filter(|s| s.broken.len() == 2)
        .map(|s| s.broken.clone())
        .collect();
    assert_eq!(pairs, vec![vec![0, 2], vec![1, 3]]);
    for s in sc.iter().filter(|s| s.broken.len() == 2) {
        // the diagonal of a 15 x 15 grid: 15 of 225 points
        assert!((s.feasible_fraction - 15.0 / 225.0).abs() < 1e-12, "{s:?}");
    }
    let ipa = config("ipanema_8");
    let sc = failure_scenarios(&ipa, None, 5).unwrap();
    println!("ipanema_8 scenarios (grid 5^3, home orientation): {sc:?}");
    assert!(sc.iter().filter(|s| s.broken.len() == 1).count() == 8);
    for s in sc.iter().filter(|s| s.broken.len() == 2) {
        assert!(s.feasible_fraction > 0.0);
    }
}

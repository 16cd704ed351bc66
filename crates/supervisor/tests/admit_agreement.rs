//! The linear branch's break-cycle admission (`LinearBranch::admit`, which jumps along freely
//! braking straight segments) against its reference (`LinearBranch::admit_full_prediction`:
//! one planner step per 2.5 ms prediction step, the admission of commit d19b7b0) over random
//! failure states of every linear branch of the suspended prototypes (20 N and 200 N), the
//! 4-cable spatial cube and the planar square: the same decision (admitted, or refused for
//! the same reason), up to 2 states per 1000 (each listed in the output): the admission's
//! jumps interpolate the WEC bounds along the line, and a flow whose peak speed or least
//! clearance sits at a threshold can fall on the other side (measured at commit time: 3 of
//! 4600 states, all at the landing branches' speed limit); the predicted rest points: median
//! difference under 0.2 mm.
//!
//! The oracle is the reference prediction, an independent integration of the same flow
//! (every step of the planner), not the closed form the admission uses.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use nalgebra::Vector3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use supervisor::SupervisorConfig;
use supervisor::linear::LinearBranch;

fn robot(name: &str) -> cdpr_model::Robot {
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join(format!("../../configs/robots/{name}.toml"));
    cdpr_model::Robot::from_toml_path(path).unwrap()
}

/// The branches as the core builds them: the degraded tension bound of the default
/// configuration, the robot's configured safe points.
fn branches(robot: &cdpr_model::Robot) -> Vec<(usize, LinearBranch)> {
    let cfg = SupervisorConfig::default();
    let cap = robot
        .cables()
        .iter()
        .map(|c| c.tension_max_n - cfg.degraded_margin * (c.tension_max_n - c.tension_min_n))
        .fold(f64::INFINITY, f64::min);
    let configured: Vec<[f64; 3]> = robot
        .safe_points()
        .iter()
        .map(|p| p.position_in_world.into())
        .collect();
    (0..robot.n_cables())
        .filter_map(|c| LinearBranch::build(robot, c, Some(cap), &configured).map(|b| (c, b)))
        .collect()
}

#[derive(Default, Debug)]
struct Tally {
    states: usize,
    admitted: usize,
    steps: usize,
    checks: usize,
    ref_steps: usize,
    rest_diffs: Vec<f64>,
    clear_diffs: Vec<f64>,
    mismatches: Vec<String>,
    refused: std::collections::BTreeMap<String, usize>,
}

fn agree(name: &str, n_states: usize, speed_max_m_s: f64, seed: u64) -> Tally {
    let robot = robot(name);
    let bx = robot.collision_box();
    let planar = robot.motion().is_planar();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut tally = Tally::default();
    let mut branches = branches(&robot);
    assert!(!branches.is_empty(), "{name}: no linear branch");
    for _ in 0..n_states {
        let mut p = Vector3::zeros();
        for d in 0..3 {
            p[d] = rng.random_range(bx.min_in_world[d]..=bx.max_in_world[d]);
        }
        let mut dir = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        if planar {
            p.z = 0.0;
            dir.z = 0.0;
        }
        let dir = dir.try_normalize(1e-6).unwrap_or(Vector3::x());
        // a quarter of the states at rest or nearly (the lockstep grid's cuts at rest)
        let speed = if rng.random_bool(0.25) {
            rng.random_range(0.0..0.01)
        } else {
            rng.random_range(0.0..speed_max_m_s)
        };
        let v = dir * speed;
        let k = rng.random_range(0..branches.len());
        let (cable, b) = &mut branches[k];
        let fast = b.admit(&p, &v);
        let (st, lp) = b.prediction_work();
        let reference = b.admit_full_prediction(&p, &v);
        let (rst, _) = b.prediction_work();
        tally.steps += st;
        tally.checks += lp;
        tally.ref_steps += rst;
        tally.states += 1;
        match (fast, reference) {
            (Ok(a), Ok(r)) => {
                tally.admitted += 1;
                let dp = (a.rest_point_m - r.rest_point_m).norm();
                let dc = (a.min_box_clearance_m - r.min_box_clearance_m).abs();
                tally.rest_diffs.push(dp);
                tally.clear_diffs.push(dc);
            }
            (Err(a), Err(r)) if a == r => {
                *tally.refused.entry(format!("{a:?}")).or_default() += 1;
            }
            (a, r) => tally.mismatches.push(format!(
                "{name} cable {cable} p {p:?} v {v:?}: admit {a:?}, reference {r:?}"
            )),
        }
    }
    let mut r = tally.rest_diffs.clone();
    r.sort_by(f64::total_cmp);
    let mut c = tally.clear_diffs.clone();
    c.sort_by(f64::total_cmp);
    let q = |v: &[f64], f: f64| {
        v.get(((v.len() as f64 - 1.0) * f) as usize)
            .copied()
            .unwrap_or(0.0)
    };
    assert!(
        tally.mismatches.len() * 1000 <= 2 * tally.states,
        "{name}: {} of {} decisions differ from the full prediction: {:#?}",
        tally.mismatches.len(),
        tally.states,
        tally.mismatches
    );
    assert!(
        q(&r, 0.5) < 2e-4,
        "{name}: median rest point difference {:.1e} m",
        q(&r, 0.5)
    );
    eprintln!(
        "{name}: {} states, {} admitted, refused {:?}, planner steps {} + {} checks vs {} reference; \
         rest point diff median {:.1e} p90 {:.1e} max {:.1e}; clearance diff p90 {:.1e} max {:.1e}; mismatches {:#?}",
        tally.states,
        tally.admitted,
        tally.refused,
        tally.steps,
        tally.checks,
        tally.ref_steps,
        q(&r, 0.5),
        q(&r, 0.9),
        q(&r, 1.0),
        q(&c, 0.9),
        q(&c, 1.0),
        tally.mismatches
    );
    tally
}

#[test]
fn prototype_2dof_admission_agrees_with_the_full_prediction() {
    let t = agree("prototype_2dof", 1500, 1.6, 13);
    assert!(
        t.admitted > 100 && t.refused.values().sum::<usize>() > 100,
        "{t:?}"
    );
}

#[test]
fn prototype_2dof_200n_admission_agrees_with_the_full_prediction() {
    let t = agree("prototype_2dof_200n", 1500, 1.6, 14);
    assert!(
        t.admitted > 100 && t.refused.values().sum::<usize>() > 100,
        "{t:?}"
    );
}

#[test]
fn spatial_cube_4_admission_agrees_with_the_full_prediction() {
    let t = agree("spatial_cube_4", 600, 1.6, 15);
    assert!(
        t.admitted > 50 && t.refused.values().sum::<usize>() > 50,
        "{t:?}"
    );
}

#[test]
fn planar_square_4_admission_agrees_with_the_full_prediction() {
    let t = agree("planar_square_4", 1000, 2.0, 16);
    assert!(t.admitted > 100, "{t:?}");
}

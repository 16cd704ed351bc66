//! Property test: the hyperplane-shifting WEC against the Clarabel LP (3.2) on 10,125 random
//! robots covering every (n, m) with n = 2..=6, m = n..=12 (225 per size), random per-cable
//! limits, random external wrench and random direction.
//!
//! Three geometric paths are checked: the fused WEC (`solve_wec`, no H-rep stored), the
//! H-representation followed by `wec_with_tensions`, and the direct method (facet walk with the
//! exact bounded simplex as fallback, no H-rep; the test also counts which path decided).
//!
//! Asserts: same feasibility verdict; `lambda_max`, `lambda_min` agree to 1e-6 relative to
//! `|lambda_lp| + |lambda_geo| + lambda_scale` (lambda_scale = sum (tau_max_i - tau_min_i)|s_i| / |d|);
//! the geometric tensions satisfy `S tau + w_ext = lambda d` to 1e-9 relative and lie in bounds.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

mod common;

use rayon::prelude::*;
use wec_zonotope::{
    ClarabelWec, DirectPath, DirectWec, TensionStatus, WecSolver, WecStatus, WrenchZonotope,
};

const PER_SIZE: usize = 225;

#[derive(Default, Debug)]
struct Tally {
    cases: usize,
    feasible: usize,
    origin_outside: usize,
    infeasible: usize,
    max_rel_err: f64,
    max_residual: f64,
    walk_decided: usize,
    walk_steps: usize,
    walk_max_steps: usize,
}

fn run_size(n: usize, m: usize) -> Tally {
    let mut r = common::rng(1000 * n as u64 + m as u64);
    let mut geo = WrenchZonotope::new(n, m).unwrap();
    let mut lp = ClarabelWec::new(n, m).unwrap();
    let mut direct = DirectWec::new(n, m).unwrap();
    let mut hrep = WrenchZonotope::new(n, m).unwrap();
    let (mut dmax, mut dmin) = (vec![0.0; m], vec![0.0; m]);
    let (mut hmax, mut hmin) = (vec![0.0; m], vec![0.0; m]);
    let mut t = Tally::default();
    let (mut gmax, mut gmin, mut lmax, mut lmin) =
        (vec![0.0; m], vec![0.0; m], vec![0.0; m], vec![0.0; m]);
    for k in 0..PER_SIZE {
        let c = common::case(&mut r, n, m, k);
        let g = geo
            .solve_wec(
                c.s.as_view(),
                &c.lo,
                &c.hi,
                Some(&c.w_ext),
                &c.d,
                &mut gmax,
                &mut gmin,
            )
            .unwrap();
        let l = lp
            .solve_wec(
                c.s.as_view(),
                &c.lo,
                &c.hi,
                Some(&c.w_ext),
                &c.d,
                &mut lmax,
                &mut lmin,
            )
            .unwrap();
        let dr = direct
            .solve_wec(
                c.s.as_view(),
                &c.lo,
                &c.hi,
                Some(&c.w_ext),
                &c.d,
                &mut dmax,
                &mut dmin,
            )
            .unwrap();
        hrep.compute(c.s.as_view(), &c.lo, &c.hi, Some(&c.w_ext))
            .unwrap();
        let h = hrep.wec_with_tensions(&c.d, &mut hmax, &mut hmin).unwrap();
        assert_eq!(
            h.status, g.status,
            "H-rep vs fused status (n={n}, m={m}, case {k})"
        );
        assert_eq!(
            h.zonotope, g.zonotope,
            "zonotope shape (n={n}, m={m}, case {k})"
        );
        t.cases += 1;
        if let DirectPath::FacetWalk { steps } = direct.last_path() {
            t.walk_decided += 1;
            t.walk_steps += steps;
            t.walk_max_steps = t.walk_max_steps.max(steps);
        }
        assert_eq!(
            dr.status, l.status,
            "direct vs LP status (n={n}, m={m}, case {k})"
        );
        let geo_inf = g.status == WecStatus::Infeasible;
        let lp_inf = l.status == WecStatus::Infeasible;
        assert_eq!(
            geo_inf, lp_inf,
            "feasibility verdict differs (n={n}, m={m}, case {k}): geo {g:?} lp {l:?}"
        );
        match g.status {
            WecStatus::Feasible => t.feasible += 1,
            WecStatus::OriginOutside => t.origin_outside += 1,
            _ => t.infeasible += 1,
        }
        if geo_inf {
            continue;
        }
        assert_eq!(
            g.status, l.status,
            "status differs (n={n}, m={m}, case {k})"
        );
        let sc = common::lambda_scale(&c);
        for (a, b) in [
            (g.lambda_max, l.lambda_max),
            (g.lambda_min, l.lambda_min),
            (dr.lambda_max, l.lambda_max),
            (dr.lambda_min, l.lambda_min),
            (h.lambda_max, l.lambda_max),
            (h.lambda_min, l.lambda_min),
        ] {
            let rel = (a - b).abs() / (a.abs() + b.abs() + sc);
            t.max_rel_err = t.max_rel_err.max(rel);
            assert!(
                rel <= 1e-6,
                "lambda differs (n={n}, m={m}, case {k}): geo {a} lp {b} rel {rel}"
            );
        }
        assert_eq!(g.tensions, TensionStatus::Found, "n={n} m={m} case {k}");
        assert_eq!(
            dr.tensions,
            TensionStatus::Found,
            "direct n={n} m={m} case {k}"
        );
        assert_eq!(
            h.tensions,
            TensionStatus::Found,
            "H-rep n={n} m={m} case {k}"
        );
        for (tau, lam) in [
            (&gmax, g.lambda_max),
            (&gmin, g.lambda_min),
            (&dmax, dr.lambda_max),
            (&dmin, dr.lambda_min),
            (&hmax, h.lambda_max),
            (&hmin, h.lambda_min),
        ] {
            assert!(
                common::in_bounds(&c, tau),
                "tension out of bounds (n={n}, m={m}, case {k})"
            );
            let res = common::residual(&c, tau, lam);
            t.max_residual = t.max_residual.max(res);
            assert!(
                res <= 1e-9,
                "equality residual {res} (n={n}, m={m}, case {k})"
            );
        }
    }
    t
}

#[test]
fn hyperplane_wec_matches_clarabel_lp_on_10125_random_robots() {
    let sizes: Vec<(usize, usize)> = (2..=6)
        .flat_map(|n| (n..=12).map(move |m| (n, m)))
        .collect();
    assert_eq!(sizes.len(), 45);
    let tallies: Vec<((usize, usize), Tally)> = sizes
        .par_iter()
        .map(|&(n, m)| ((n, m), run_size(n, m)))
        .collect();
    let total: usize = tallies.iter().map(|(_, t)| t.cases).sum();
    assert!(total >= 10_000);
    let feasible: usize = tallies.iter().map(|(_, t)| t.feasible).sum();
    let outside: usize = tallies.iter().map(|(_, t)| t.origin_outside).sum();
    let infeasible: usize = tallies.iter().map(|(_, t)| t.infeasible).sum();
    let worst = tallies
        .iter()
        .map(|(_, t)| t.max_rel_err)
        .fold(0.0, f64::max);
    let worst_res = tallies
        .iter()
        .map(|(_, t)| t.max_residual)
        .fold(0.0, f64::max);
    let walked: usize = tallies.iter().map(|(_, t)| t.walk_decided).sum();
    let steps: usize = tallies.iter().map(|(_, t)| t.walk_steps).sum();
    let max_steps = tallies
        .iter()
        .map(|(_, t)| t.walk_max_steps)
        .max()
        .unwrap_or(0);
    println!(
        "direct: facet walk decided {walked}/{total} (mean {:.2} facet steps for both extremes, max {max_steps})",
        steps as f64 / walked.max(1) as f64
    );
    for ((n, m), t) in &tallies {
        if t.walk_decided < t.cases {
            println!(
                "  ({n},{m}): simplex fallback in {}/{}",
                t.cases - t.walk_decided,
                t.cases
            );
        }
    }
    // The generator includes degenerate robots (flat zonotopes) where the walk hands over;
    // the walk must still decide the large majority, or the fast path is not the tested one.
    assert!(
        walked * 10 >= total * 9,
        "facet walk decided only {walked}/{total}"
    );
    println!(
        "cases {total}: feasible {feasible}, origin outside {outside}, infeasible {infeasible}; max rel lambda err {worst:e}, max residual {worst_res:e}"
    );
    // The generator must exercise all three outcomes.
    assert!(
        feasible > 500 && outside > 500 && infeasible > 100,
        "{feasible} {outside} {infeasible}"
    );
}

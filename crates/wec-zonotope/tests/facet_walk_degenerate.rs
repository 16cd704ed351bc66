//! The facet walk (`DirectWec`) on deliberately degenerate random robots: duplicated and
//! anti-parallel cable columns (zonotope facets with more than n - 1 generators, dual
//! degeneracy in the walk), zero-width tension ranges, zero columns, rank-deficient S (flat
//! zonotopes: the walk must hand over to the exact simplex), and directions lying in a facet's
//! plane. Oracles: the fused hyperplane-shifting WEC (status, exact) and the Clarabel LP (lambda
//! to 1e-6 relative). Tensions must satisfy the equality to 1e-9 and lie in their bounds.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

mod common;

use rand::RngExt;
use wec_zonotope::{
    ClarabelWec, DirectPath, DirectWec, TensionStatus, WecSolver, WecStatus, WrenchZonotope,
};

const PER_SIZE: usize = 60;

/// Applies one degeneracy (chosen by `kind`) to a random case.
fn degrade(r: &mut impl RngExt, c: &mut common::Case, kind: usize) {
    let (n, m) = c.s.shape();
    match kind % 5 {
        // duplicate (or anti-parallel, scaled) copies of one column
        0 => {
            let src = r.random_range(0..m);
            for dst in 0..m {
                if dst != src && r.random_bool(0.4) {
                    let f = if r.random_bool(0.5) { 1.0 } else { -0.7 };
                    for k in 0..n {
                        c.s[(k, dst)] = f * c.s[(k, src)];
                    }
                }
            }
        }
        // zero-width ranges
        1 => {
            for i in 0..m {
                if r.random_bool(0.3) {
                    c.hi[i] = c.lo[i];
                }
            }
        }
        // zero columns
        2 => {
            let i = r.random_range(0..m);
            for k in 0..n {
                c.s[(k, i)] = 0.0;
            }
        }
        // rank-deficient S: the last row is a combination of the first two
        3 => {
            for i in 0..m {
                c.s[(n - 1, i)] = 0.5 * c.s[(0, i)] - 0.25 * c.s[(1, i)];
            }
        }
        // direction in the plane of the facet spanned by the first n - 1 columns' first
        // generator pair: d = a combination of two cable columns
        _ => {
            for k in 0..n {
                c.d[k] = c.s[(k, 0)] - 0.5 * c.s[(k, 1)];
            }
            if c.d.iter().all(|v| *v == 0.0) {
                c.d[0] = 1.0;
            }
        }
    }
}

#[test]
fn facet_walk_matches_the_oracles_on_degenerate_robots() {
    let mut r = common::rng(77);
    let (mut cases, mut walked, mut fallback) = (0usize, 0usize, 0usize);
    for n in 2..=6 {
        for m in n..=12 {
            let mut direct = DirectWec::new(n, m).unwrap();
            let mut fused = WrenchZonotope::new(n, m).unwrap();
            let mut lp = ClarabelWec::new(n, m).unwrap();
            let (mut a, mut b) = (vec![0.0; m], vec![0.0; m]);
            let (mut fa, mut fb) = (vec![0.0; m], vec![0.0; m]);
            let (mut la, mut lb) = (vec![0.0; m], vec![0.0; m]);
            for k in 0..PER_SIZE {
                let mut c = common::case(&mut r, n, m, k);
                degrade(&mut r, &mut c, k);
                let w = Some(c.w_ext.as_slice());
                let dr = direct
                    .solve_wec(c.s.as_view(), &c.lo, &c.hi, w, &c.d, &mut a, &mut b)
                    .unwrap();
                let f = fused
                    .solve_wec(c.s.as_view(), &c.lo, &c.hi, w, &c.d, &mut fa, &mut fb)
                    .unwrap();
                let l = lp
                    .solve_wec(c.s.as_view(), &c.lo, &c.hi, w, &c.d, &mut la, &mut lb)
                    .unwrap();
                cases += 1;
                match direct.last_path() {
                    DirectPath::FacetWalk { .. } => walked += 1,
                    DirectPath::Simplex => fallback += 1,
                    DirectPath::None => panic!("no path recorded"),
                }
                let ctx = format!("n={n} m={m} case {k} kind {}", k % 5);
                assert_eq!(
                    dr.status, f.status,
                    "direct vs fused status, {ctx}: {dr:?} {f:?}"
                );
                assert_eq!(
                    dr.status == WecStatus::Infeasible,
                    l.status == WecStatus::Infeasible,
                    "verdict vs clarabel, {ctx}: {dr:?} {l:?}"
                );
                if dr.status == WecStatus::Infeasible {
                    continue;
                }
                let sc = common::lambda_scale(&c);
                for (x, y) in [
                    (dr.lambda_max, l.lambda_max),
                    (dr.lambda_min, l.lambda_min),
                    (dr.lambda_max, f.lambda_max),
                    (dr.lambda_min, f.lambda_min),
                ] {
                    let rel = (x - y).abs() / (x.abs() + y.abs() + sc + 1e-300);
                    assert!(rel <= 1e-6, "lambda {x} vs {y} (rel {rel}), {ctx}");
                }
                assert_eq!(dr.tensions, TensionStatus::Found, "{ctx}");
                for (tau, lam) in [(&a, dr.lambda_max), (&b, dr.lambda_min)] {
                    assert!(common::in_bounds(&c, tau), "tension out of bounds, {ctx}");
                    let res = common::residual(&c, tau, lam);
                    assert!(res <= 1e-9, "equality residual {res}, {ctx}");
                }
            }
        }
    }
    println!("degenerate cases {cases}: facet walk decided {walked}, simplex fallback {fallback}");
    // The rank-deficient kind (n >= 3) must reach the fallback; the others are the walk's.
    assert!(
        fallback > 0 && walked > cases / 2,
        "{walked} {fallback} of {cases}"
    );
}

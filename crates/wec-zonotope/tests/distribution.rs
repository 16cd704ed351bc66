//! Tension distribution against oracles: whenever the LP (Clarabel, and the membership test of
//! the zonotope) says the required wrench is exertable, the distributor returns `Feasible` with
//! `S tau = w_req - w_ext` and tau in bounds; whenever it says not, `Infeasible`.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

mod common;

use rand::RngExt;
use wec_zonotope::{
    ClarabelWec, DistributionMethod, DistributionStatus, TensionDistributor, WecSolver, WecStatus,
    WrenchZonotope,
};

#[test]
fn distribution_is_feasible_exactly_when_the_wrench_is_exertable() {
    let mut r = common::rng(42);
    let mut counts = [0usize; 4]; // closed form, improved, fallback, infeasible
    for (n, m) in [
        (2, 3),
        (2, 4),
        (3, 4),
        (3, 6),
        (4, 6),
        (5, 8),
        (6, 7),
        (6, 8),
        (6, 10),
        (6, 12),
    ] {
        let mut dist = TensionDistributor::new(n, m).unwrap();
        let mut z = WrenchZonotope::new(n, m).unwrap();
        let mut lp = ClarabelWec::new(n, m).unwrap();
        for k in 0..150 {
            let c = common::case(&mut r, n, m, k);
            // required wrench S tau1 + w_ext with tau1 in a box 10 % wider than the bounds:
            // mostly exertable, often near the boundary (where the closed form fails)
            let tau1: Vec<f64> = (0..m)
                .map(|i| {
                    let w = c.hi[i] - c.lo[i];
                    r.random_range((c.lo[i] - 0.1 * w)..(c.hi[i] + 0.1 * w))
                })
                .collect();
            let w_req: Vec<f64> = (0..n)
                .map(|q| c.w_ext[q] + (0..m).map(|i| c.s[(q, i)] * tau1[i]).sum::<f64>())
                .collect();
            let mut tau = vec![0.0; m];
            let res = dist
                .distribute(
                    c.s.as_view(),
                    &c.lo,
                    &c.hi,
                    &w_req,
                    Some(&c.w_ext),
                    &mut tau,
                )
                .unwrap();
            z.compute(c.s.as_view(), &c.lo, &c.hi, Some(&c.w_ext))
                .unwrap();
            let inside = z.contains(Some(&w_req)).unwrap();
            // LP oracle: w_req exertable iff lambda = 1 along d = w_req lies in [lambda_min, lambda_max]
            let (mut a, mut b) = (vec![0.0; m], vec![0.0; m]);
            let l = lp
                .solve_wec(
                    c.s.as_view(),
                    &c.lo,
                    &c.hi,
                    Some(&c.w_ext),
                    &w_req,
                    &mut a,
                    &mut b,
                )
                .unwrap();
            let lp_inside = l.status != WecStatus::Infeasible
                && l.lambda_min <= 1.0 + 1e-7
                && l.lambda_max >= 1.0 - 1e-7;
            let ambiguous = l.status != WecStatus::Infeasible
                && ((l.lambda_min - 1.0).abs() < 1e-6 || (l.lambda_max - 1.0).abs() < 1e-6);
            if !ambiguous {
                assert_eq!(
                    inside, lp_inside,
                    "membership vs LP (n={n}, m={m}, case {k})"
                );
                assert_eq!(
                    res.status == DistributionStatus::Feasible,
                    lp_inside,
                    "distribution vs LP (n={n}, m={m}, case {k}): {res:?}"
                );
            }
            match (res.status, res.method) {
                (DistributionStatus::Infeasible, _) => counts[3] += 1,
                (_, DistributionMethod::ClosedForm) => counts[0] += 1,
                (_, DistributionMethod::ImprovedClosedForm) => counts[1] += 1,
                _ => counts[2] += 1,
            }
            if res.status == DistributionStatus::Feasible {
                assert!(
                    common::in_bounds(&c, &tau),
                    "bounds (n={n}, m={m}, case {k})"
                );
                // S tau + w_ext = w_req, i.e. lambda = 1 along d = w_req
                let case = common::Case {
                    d: w_req.clone(),
                    ..c
                };
                assert!(
                    common::residual(&case, &tau, 1.0) < 1e-9,
                    "equality (n={n}, m={m}, case {k})"
                );
            }
        }
    }
    println!(
        "closed form {}, improved {}, exact fallback {}, infeasible {}",
        counts[0], counts[1], counts[2], counts[3]
    );
    assert!(
        counts.iter().all(|c| *c >= 5),
        "every branch exercised: {counts:?}"
    );
}

#[test]
fn closed_form_is_the_pseudo_inverse_solution() {
    // Symmetric 4-cable planar robot at the centre: tau = tau_m when w_req - w_ext = S tau_m.
    let s = nalgebra::DMatrix::from_column_slice(2, 4, &[1.0, 0.0, 0.0, 1.0, -1.0, 0.0, 0.0, -1.0]);
    let mut d = TensionDistributor::new(2, 4).unwrap();
    let mut tau = [0.0; 4];
    let r = d
        .distribute(
            s.as_view(),
            &[10.0; 4],
            &[50.0; 4],
            &[4.0, -2.0],
            None,
            &mut tau,
        )
        .unwrap();
    assert_eq!(r.method, DistributionMethod::ClosedForm);
    // minimum-norm deviation from 30 N: +-2 on x cables, -+1 on y cables
    let expect = [32.0, 29.0, 28.0, 31.0];
    for i in 0..4 {
        assert!((tau[i] - expect[i]).abs() < 1e-12, "{tau:?}");
    }
}

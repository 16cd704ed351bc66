//! The exact box-LP solver (cdpr-model's bounded simplex via `BoxLp`) against clarabel (interior point) on seeded random
//! problems of the shapes used by the recovery: 0..=6 equalities, an optional
//! inequality, 2..=12 variables, feasible and infeasible, with degeneracies.
#![allow(
    clippy::needless_range_loop,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic
)]

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use recovery_linear::reference::clarabel_solve;
use recovery_linear::{BoxLp, LpStatus};

fn random_lp(rng: &mut ChaCha8Rng, n: usize, k: usize, ineq: bool, feasible: bool) -> BoxLp {
    let mut lp = BoxLp::with_vars(n);
    let mut x0 = [0.0; 12];
    for j in 0..n {
        lp.lo[j] = rng.random_range(0.0..1.0);
        lp.hi[j] = lp.lo[j] + rng.random_range(0.5..10.0);
        x0[j] = rng.random_range(lp.lo[j]..lp.hi[j]);
        lp.c[j] = rng.random_range(-1.0..1.0);
    }
    for _ in 0..k {
        let mut row = [0.0; 12];
        for v in row.iter_mut().take(n) {
            *v = rng.random_range(-1.0..1.0);
        }
        let mut rhs: f64 = (0..n).map(|j| row[j] * x0[j]).sum();
        if !feasible {
            rhs += 100.0;
        }
        lp.push_eq(&row, rhs);
    }
    if ineq {
        lp.has_ineq = true;
        for j in 0..n {
            lp.g_ineq[j] = rng.random_range(-1.0..1.0);
        }
        let gx: f64 = (0..n).map(|j| lp.g_ineq[j] * x0[j]).sum();
        lp.h_ineq = gx - rng.random_range(0.0..1.0);
        if rng.random_bool(0.5) {
            lp.h_ineq_hi = gx + rng.random_range(0.0..0.5); // range row
        }
    }
    lp
}

fn check_feasible(lp: &BoxLp, x: &[f64; 12]) {
    for j in 0..lp.n {
        assert!(
            x[j] >= lp.lo[j] && x[j] <= lp.hi[j],
            "bound {j}: {} not in [{}, {}]",
            x[j],
            lp.lo[j],
            lp.hi[j]
        );
    }
    for r in 0..lp.k_eq {
        let ax: f64 = (0..lp.n).map(|j| lp.a_eq[r][j] * x[j]).sum();
        assert!(
            (ax - lp.b_eq[r]).abs() < 1e-7,
            "equality {r}: {ax} vs {}",
            lp.b_eq[r]
        );
    }
    if lp.has_ineq {
        let gx: f64 = (0..lp.n).map(|j| lp.g_ineq[j] * x[j]).sum();
        assert!(gx >= lp.h_ineq - 1e-7, "inequality: {gx} < {}", lp.h_ineq);
        assert!(
            gx <= lp.h_ineq_hi + 1e-7,
            "inequality: {gx} > {}",
            lp.h_ineq_hi
        );
    }
}

#[test]
fn exact_matches_clarabel_on_random_feasible_problems() {
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let mut compared = 0;
    for trial in 0..600 {
        let n = rng.random_range(2..=12);
        let k = rng.random_range(0..=n.min(6));
        let ineq = rng.random_bool(0.7) && k < 6;
        let lp = random_lp(&mut rng, n, k, ineq, true);
        let exact = lp.solve().unwrap();
        assert_eq!(
            exact.status,
            LpStatus::Optimal,
            "trial {trial}: feasible by construction"
        );
        check_feasible(&lp, &exact.x);
        let Some(refsol) = clarabel_solve(&lp) else {
            continue;
        };
        assert_eq!(refsol.status, LpStatus::Optimal, "trial {trial}");
        let tol = 1e-6 * (1.0 + exact.objective.abs());
        assert!(
            (exact.objective - refsol.objective).abs() < tol,
            "trial {trial} n={n} k={k} ineq={ineq}: exact {} clarabel {}",
            exact.objective,
            refsol.objective
        );
        compared += 1;
    }
    assert!(compared > 550, "clarabel answered only {compared} problems");
}

#[test]
fn infeasible_problems_are_reported_as_status() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for trial in 0..200 {
        let n = rng.random_range(2..=12);
        let k = rng.random_range(1..=n.min(6));
        let lp = random_lp(&mut rng, n, k, false, false);
        let exact = lp.solve().unwrap();
        let refsol = clarabel_solve(&lp).expect("clarabel answers");
        assert_eq!(exact.status, refsol.status, "trial {trial} n={n} k={k}");
        assert_eq!(exact.status, LpStatus::Infeasible);
    }
}

#[test]
fn degenerate_problems_identical_columns_zero_objective_dependent_rows() {
    // identical columns and a zero objective: any feasible point is optimal
    let mut lp = BoxLp::with_vars(4);
    for j in 0..4 {
        lp.lo[j] = 0.5;
        lp.hi[j] = 10.0;
    }
    lp.push_eq(&[1.0, 1.0, 1.0, 1.0], 12.0);
    lp.push_eq(&[1.0, 1.0, -1.0, -1.0], 0.0);
    lp.push_eq(&[2.0, 2.0, 0.0, 0.0], 12.0); // dependent (sum of the two)
    let s = lp.solve().unwrap();
    assert_eq!(s.status, LpStatus::Optimal);
    check_feasible(&lp, &s.x);
    // inconsistent dependent row
    lp.b_eq[2] = 11.0;
    assert_eq!(lp.solve().unwrap().status, LpStatus::Infeasible);
    assert_eq!(
        clarabel_solve(&lp).expect("answers").status,
        LpStatus::Infeasible
    );
}

#[test]
fn redundant_row_gives_the_same_optimum() {
    // a scaled duplicate of the only equality row makes the rows dependent (a redundant
    // artificial stays basic at zero in the simplex): the optimum must not change.
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    for _ in 0..200 {
        let n = rng.random_range(2..=12);
        let lp1 = random_lp(&mut rng, n, 1, false, true);
        let mut lp2 = lp1.clone();
        let row = lp1.a_eq[0];
        let scaled: Vec<f64> = row.iter().map(|v| 2.0 * v).collect();
        lp2.push_eq(&scaled, 2.0 * lp1.b_eq[0]);
        let mut extra = [0.0; 12];
        for v in extra.iter_mut().take(n) {
            *v = rng.random_range(-1.0..1.0);
        }
        let s1 = lp1.solve().unwrap();
        let s2 = lp2.solve().unwrap();
        assert_eq!(s1.status, LpStatus::Optimal);
        assert_eq!(s2.status, LpStatus::Optimal);
        assert!((s1.objective - s2.objective).abs() < 1e-8 * (1.0 + s1.objective.abs()));
    }
}

#[test]
fn brute_force_vertices_small_problems() {
    // For n <= 6 and k = 2: the optimum equals the best vertex, enumerated by brute force
    // over all choices of 2 basic variables and all 2^(n-2) bound patterns of the others.
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..200 {
        let n = rng.random_range(3..=6);
        let lp = random_lp(&mut rng, n, 2, false, true);
        let s = lp.solve().unwrap();
        let mut best = f64::NEG_INFINITY;
        for i in 0..n {
            for j in (i + 1)..n {
                for mask in 0..(1u32 << n) {
                    let mut x = [0.0; 12];
                    let mut r = [lp.b_eq[0], lp.b_eq[1]];
                    for l in 0..n {
                        if l == i || l == j {
                            continue;
                        }
                        x[l] = if mask & (1 << l) != 0 {
                            lp.hi[l]
                        } else {
                            lp.lo[l]
                        };
                        r[0] -= lp.a_eq[0][l] * x[l];
                        r[1] -= lp.a_eq[1][l] * x[l];
                    }
                    let (a, b, c, d) = (lp.a_eq[0][i], lp.a_eq[0][j], lp.a_eq[1][i], lp.a_eq[1][j]);
                    let det = a * d - b * c;
                    if det.abs() < 1e-12 {
                        continue;
                    }
                    x[i] = (r[0] * d - b * r[1]) / det;
                    x[j] = (a * r[1] - c * r[0]) / det;
                    if x[i] < lp.lo[i] - 1e-12
                        || x[i] > lp.hi[i] + 1e-12
                        || x[j] < lp.lo[j] - 1e-12
                        || x[j] > lp.hi[j] + 1e-12
                    {
                        continue;
                    }
                    let obj: f64 = (0..n).map(|l| lp.c[l] * x[l]).sum();
                    best = best.max(obj);
                }
            }
        }
        assert!(
            (s.objective - best).abs() < 1e-8 * (1.0 + best.abs()),
            "{} vs brute {}",
            s.objective,
            best
        );
    }
}

//! `cdpr_model::lp::BoundedSimplex` against the Clarabel interior-point solver on seeded random
//! box LPs of every size up to the capacities (1..=6 equality rows, up to 13 variables), with
//! and without a range row (two-sided and one-sided), minimised, maximised and feasibility
//! only, both matrix layouts: the status must agree (Clarabel solved <=> optimal, Clarabel
//! primal infeasible <=> infeasible), the objective must match, and the returned point must
//! satisfy the constraints (checked here).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use cdpr_model::lp::{
    BoundedSimplex, LpMatrix, LpProblem, LpStatus, MAX_ROWS, MAX_VARS, Objective, RangeRow,
};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// One random problem, owned.
struct Case {
    p: usize,
    q: usize,
    /// Row-major p x q.
    a: Vec<f64>,
    b: Vec<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    c: Vec<f64>,
    /// 1 = minimise, -1 = maximise, 0 = feasibility.
    sense: f64,
    range: Option<(Vec<f64>, f64, f64)>,
}

enum Oracle {
    Optimal(f64),
    Infeasible,
    Unclear,
}

/// Clarabel on `min sense * c^T x` with the same constraints (`Ax + s = b`, `s` in the cone).
fn clarabel(case: &Case) -> Oracle {
    let (p, q) = (case.p, case.q);
    // rows: p equalities, then x <= hi, -x <= -lo, then the range sides
    let mut rows: Vec<(Vec<f64>, f64)> = Vec::new();
    for i in 0..p {
        rows.push((case.a[i * q..(i + 1) * q].to_vec(), case.b[i]));
    }
    for j in 0..q {
        let mut e = vec![0.0; q];
        e[j] = 1.0;
        rows.push((e.clone(), case.hi[j]));
        e[j] = -1.0;
        rows.push((e, -case.lo[j]));
    }
    if let Some((g, hlo, hhi)) = &case.range {
        if hhi.is_finite() {
            rows.push((g.clone(), *hhi));
        }
        if hlo.is_finite() {
            rows.push((g.iter().map(|v| -v).collect(), -hlo));
        }
    }
    let nr = rows.len();
    let (mut colptr, mut rowval, mut nzval) = (vec![0], Vec::new(), Vec::new());
    for j in 0..q {
        for (r, (row, _)) in rows.iter().enumerate() {
            if row[j] != 0.0 {
                rowval.push(r);
                nzval.push(row[j]);
            }
        }
        colptr.push(rowval.len());
    }
    let a = CscMatrix::new(nr, q, colptr, rowval, nzval);
    let pm = CscMatrix::zeros((q, q));
    let cost: Vec<f64> = case.c.iter().map(|v| v * case.sense).collect();
    let b: Vec<f64> = rows.iter().map(|r| r.1).collect();
    let cones = [
        SupportedConeT::ZeroConeT(p),
        SupportedConeT::NonnegativeConeT(nr - p),
    ];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-10)
        .tol_gap_rel(1e-10)
        .tol_feas(1e-10)
        .build()
        .unwrap();
    let mut solver = DefaultSolver::new(&pm, &cost, &a, &b, &cones, settings).unwrap();
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved => {
            let x = &solver.solution.x;
            Oracle::Optimal((0..q).map(|j| case.c[j] * x[j]).sum())
        }
        SolverStatus::PrimalInfeasible => Oracle::Infeasible,
        _ => Oracle::Unclear,
    }
}

fn random_case(r: &mut ChaCha8Rng, k: usize) -> Case {
    let p = r.random_range(1..=MAX_ROWS);
    let q = r.random_range(p..=MAX_VARS);
    let a: Vec<f64> = (0..p * q).map(|_| r.random_range(-1.0..1.0)).collect();
    let lo: Vec<f64> = (0..q).map(|_| r.random_range(-5.0..20.0)).collect();
    let hi: Vec<f64> = lo.iter().map(|l| l + r.random_range(0.5..50.0)).collect();
    // b from a point in a box 30 % wider than the bounds: mostly feasible, sometimes not
    let x0: Vec<f64> = (0..q)
        .map(|j| {
            let w = hi[j] - lo[j];
            r.random_range((lo[j] - 0.3 * w)..(hi[j] + 0.3 * w))
        })
        .collect();
    let b: Vec<f64> = (0..p)
        .map(|i| (0..q).map(|j| a[i * q + j] * x0[j]).sum())
        .collect();
    let c: Vec<f64> = (0..q).map(|_| r.random_range(-1.0..1.0)).collect();
    let sense = [1.0, -1.0, 0.0][k % 3];
    let range = match k % 4 {
        0 => None,
        kind => {
            let g: Vec<f64> = (0..q).map(|_| r.random_range(-1.0..1.0)).collect();
            let gx0: f64 = (0..q).map(|j| g[j] * x0[j]).sum();
            let spread: f64 = (0..q).map(|j| g[j].abs() * (hi[j] - lo[j])).sum();
            let centre = gx0 + r.random_range(-0.3..0.3) * spread;
            let half = r.random_range(0.0..0.2) * spread;
            let (hlo, hhi) = match kind {
                1 => (centre - half, centre + half),
                2 => (centre, f64::INFINITY),
                _ => (f64::NEG_INFINITY, centre),
            };
            Some((g, hlo, hhi))
        }
    };
    Case {
        p,
        q,
        a,
        b,
        lo,
        hi,
        c,
        sense,
        range,
    }
}

#[test]
fn simplex_matches_clarabel_on_random_box_lps() {
    let mut r = ChaCha8Rng::seed_from_u64(7);
    let mut lp = BoundedSimplex::new();
    let (mut optimal, mut infeasible, mut unclear) = (0, 0, 0);
    for k in 0..3000 {
        let case = random_case(&mut r, k);
        let (p, q) = (case.p, case.q);
        // alternate the two layouts (column-major copy vs. row-major with a padded stride)
        let col: Vec<f64> = (0..q)
            .flat_map(|j| (0..p).map(move |i| (i, j)))
            .map(|(i, j)| case.a[i * q + j])
            .collect();
        let stride = MAX_VARS;
        let mut padded = vec![f64::NAN; p * stride];
        for i in 0..p {
            padded[i * stride..i * stride + q].copy_from_slice(&case.a[i * q..(i + 1) * q]);
        }
        let a = if k % 2 == 0 {
            LpMatrix::column_major(&col, p, q).unwrap()
        } else {
            LpMatrix::row_major(&padded, p, q, stride).unwrap()
        };
        let objective = match case.sense {
            s if s > 0.0 => Objective::Minimize(&case.c),
            s if s < 0.0 => Objective::Maximize(&case.c),
            _ => Objective::Feasibility,
        };
        let problem = LpProblem {
            a,
            b: &case.b,
            lo: &case.lo,
            hi: &case.hi,
            objective,
            range: case.range.as_ref().map(|(g, lo, hi)| RangeRow {
                g,
                lo: *lo,
                hi: *hi,
            }),
        };
        let mut x = vec![0.0; q];
        let sol = lp.solve(&problem, &mut x).unwrap();
        assert_ne!(sol.status, LpStatus::IterationLimit, "case {k}");
        if sol.status == LpStatus::Optimal {
            let scale = 1.0 + case.b.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            for i in 0..p {
                let ax: f64 = (0..q).map(|j| case.a[i * q + j] * x[j]).sum();
                assert!(
                    (ax - case.b[i]).abs() < 1e-8 * scale,
                    "case {k} row {i}: {ax} vs {}",
                    case.b[i]
                );
            }
            for j in 0..q {
                assert!(
                    x[j] >= case.lo[j] && x[j] <= case.hi[j],
                    "case {k} bound {j}"
                );
            }
            if let Some((g, hlo, hhi)) = &case.range {
                let gx: f64 = (0..q).map(|j| g[j] * x[j]).sum();
                assert!(
                    gx >= hlo - 1e-8 * scale && gx <= hhi + 1e-8 * scale,
                    "case {k}"
                );
                assert!((gx - sol.range_value).abs() < 1e-9 * scale);
            }
            let cx: f64 = (0..q).map(|j| case.c[j] * x[j]).sum();
            if case.sense != 0.0 {
                assert!((cx - sol.objective).abs() < 1e-12 * (1.0 + cx.abs()));
            }
        }
        match clarabel(&case) {
            Oracle::Optimal(obj) => {
                optimal += 1;
                assert_eq!(sol.status, LpStatus::Optimal, "case {k} (p={p}, q={q})");
                if case.sense != 0.0 {
                    let scale = 1.0 + obj.abs();
                    assert!(
                        (sol.objective - obj).abs() < 1e-6 * scale,
                        "case {k}: objective {} vs clarabel {obj}",
                        sol.objective
                    );
                }
            }
            Oracle::Infeasible => {
                infeasible += 1;
                assert_eq!(sol.status, LpStatus::Infeasible, "case {k} (p={p}, q={q})");
            }
            Oracle::Unclear => unclear += 1,
        }
    }
    println!("optimal {optimal}, infeasible {infeasible}, unclear {unclear}");
    assert!(optimal > 1000 && infeasible > 300, "{optimal} {infeasible}");
    assert!(unclear < 30, "clarabel unclear on {unclear} cases");
}

/// Degenerate problems: identical columns, a zero objective with a non-zero phase 2, a fixed
/// variable, a fully determined square system, and a range row fixed to one value.
#[test]
fn degenerate_problems_are_solved() {
    let mut lp = BoundedSimplex::new();
    // three identical columns: x0 + x1 + x2 = 4 in [0, 2]^3, maximise x0 + x1 + x2 (tie)
    let a = [1.0; 3];
    let mut x = [0.0; 3];
    let problem = LpProblem {
        a: LpMatrix::column_major(&a, 1, 3).unwrap(),
        b: &[4.0],
        lo: &[0.0; 3],
        hi: &[2.0; 3],
        objective: Objective::Maximize(&[1.0; 3]),
        range: None,
    };
    let sol = lp.solve(&problem, &mut x).unwrap();
    assert_eq!(sol.status, LpStatus::Optimal);
    assert!((sol.objective - 4.0).abs() < 1e-12);
    // square 2 x 2 system with a fixed third variable: x = (1, 2, 5)
    // rows: x0 + x1 + 0 x2 = 3, x0 - x1 + x2 = 4 (column-major)
    let a = [1.0, 1.0, 1.0, -1.0, 0.0, 1.0];
    let problem = LpProblem {
        a: LpMatrix::column_major(&a, 2, 3).unwrap(),
        b: &[3.0, 4.0],
        lo: &[-10.0, -10.0, 5.0],
        hi: &[10.0, 10.0, 5.0],
        objective: Objective::Minimize(&[0.0; 3]),
        range: None,
    };
    let sol = lp.solve(&problem, &mut x).unwrap();
    assert_eq!(sol.status, LpStatus::Optimal);
    for (v, e) in x.iter().zip([1.0, 2.0, 5.0]) {
        assert!((v - e).abs() < 1e-12, "{x:?}");
    }
    // range fixed to one value: x0 + x1 + x2 = 4, 2 <= x0 - x2 <= 2, minimise x1
    let a = [1.0; 3];
    let g = [1.0, 0.0, -1.0];
    let problem = LpProblem {
        a: LpMatrix::column_major(&a, 1, 3).unwrap(),
        b: &[4.0],
        lo: &[0.0; 3],
        hi: &[3.0; 3],
        objective: Objective::Minimize(&[0.0, 1.0, 0.0]),
        range: Some(RangeRow {
            g: &g,
            lo: 2.0,
            hi: 2.0,
        }),
    };
    let sol = lp.solve(&problem, &mut x).unwrap();
    assert_eq!(sol.status, LpStatus::Optimal);
    assert!(sol.objective.abs() < 1e-12, "{x:?}");
    assert!(
        (x[0] - 3.0).abs() < 1e-12 && (x[2] - 1.0).abs() < 1e-12,
        "{x:?}"
    );
}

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
    let mut cones = Vec::new();
    if p > 0 {
        cones.push(SupportedConeT::ZeroConeT(p));
    }
    cones.push(SupportedConeT::NonnegativeConeT(nr - p));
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

/// Solves `case` with `lp`; the point is written to `x`.
fn solve_case(lp: &mut BoundedSimplex, case: &Case, x: &mut [f64]) -> cdpr_model::lp::LpSolution {
    let objective = match case.sense {
        s if s > 0.0 => Objective::Minimize(&case.c),
        s if s < 0.0 => Objective::Maximize(&case.c),
        _ => Objective::Feasibility,
    };
    let problem = LpProblem {
        a: LpMatrix::row_major(&case.a, case.p, case.q, case.q).unwrap(),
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
    lp.solve(&problem, x).unwrap()
}

/// `case` with a zero equality row `0 = 0` appended: the same problem, but two rows, so the
/// engine's simplex solves it (the reference for the one-row closed form).
fn with_zero_row(case: &Case) -> Case {
    let mut a = case.a.clone();
    a.extend(std::iter::repeat_n(0.0, case.q));
    let mut b = case.b.clone();
    b.push(0.0);
    Case {
        p: case.p + 1,
        q: case.q,
        a,
        b,
        lo: case.lo.clone(),
        hi: case.hi.clone(),
        c: case.c.clone(),
        sense: case.sense,
        range: case.range.clone(),
    }
}

/// Checks that `x` satisfies the constraints of `case` (relative 1e-8).
fn assert_feasible(case: &Case, x: &[f64], what: &str) {
    let (p, q) = (case.p, case.q);
    let scale = 1.0
        + case.b.iter().fold(0.0_f64, |m, v| m.max(v.abs()))
        + (0..q).fold(0.0_f64, |m, j| {
            m.max(case.lo[j].abs().max(case.hi[j].abs()))
        });
    for i in 0..p {
        let ax: f64 = (0..q).map(|j| case.a[i * q + j] * x[j]).sum();
        assert!(
            (ax - case.b[i]).abs() < 1e-8 * scale,
            "{what} row {i}: {ax} vs {}",
            case.b[i]
        );
    }
    for j in 0..q {
        assert!(x[j] >= case.lo[j] && x[j] <= case.hi[j], "{what} bound {j}");
    }
    if let Some((g, hlo, hhi)) = &case.range {
        let gx: f64 = (0..q).map(|j| g[j] * x[j]).sum();
        assert!(
            gx >= hlo - 1e-8 * scale && gx <= hhi + 1e-8 * scale,
            "{what} range"
        );
    }
}

/// One equality row (the closed-form path), with degenerate data: zero coefficients, tied
/// ratios (repeated columns and costs), fixed variables, zero costs, right-hand sides at, inside
/// and beyond the reachable interval; with and without a range row. Status and objective must
/// equal the simplex's on the same problem (forced by an extra zero row) and Clarabel's.
#[test]
fn one_row_closed_form_matches_simplex_and_clarabel() {
    use cdpr_model::lp::LpMethod;
    let mut r = ChaCha8Rng::seed_from_u64(11);
    let mut fast = BoundedSimplex::new();
    let mut simplex = BoundedSimplex::new();
    let (mut n_inf, mut n_opt, mut n_fast_range, mut n_clarabel) = (0, 0, 0, 0);
    for k in 0..3000 {
        let q = r.random_range(1..=MAX_VARS);
        // small integer data make ties and zeros frequent
        let mut a: Vec<f64> = (0..q)
            .map(|_| f64::from(r.random_range(-2_i32..=2)))
            .collect();
        let mut c: Vec<f64> = (0..q)
            .map(|_| f64::from(r.random_range(-2_i32..=2)))
            .collect();
        if k % 7 == 0 && q > 1 {
            a[q - 1] = a[0];
            c[q - 1] = c[0];
        }
        let lo: Vec<f64> = (0..q)
            .map(|_| f64::from(r.random_range(-3_i32..=3)))
            .collect();
        let hi: Vec<f64> = lo
            .iter()
            .map(|l| l + f64::from(r.random_range(0_i32..=4)))
            .collect();
        let (mut umin, mut umax) = (0.0, 0.0);
        for j in 0..q {
            umin += (a[j] * lo[j]).min(a[j] * hi[j]);
            umax += (a[j] * lo[j]).max(a[j] * hi[j]);
        }
        let b = match k % 5 {
            0 => umin,
            1 => umax,
            2 => umax + 1.0,
            3 => umin - 0.5,
            _ => umin + r.random_range(0.0..=1.0) * (umax - umin),
        };
        let range = (k % 3 == 0).then(|| {
            let g: Vec<f64> = (0..q)
                .map(|_| f64::from(r.random_range(-2_i32..=2)))
                .collect();
            let (mut gmin, mut gmax) = (0.0, 0.0);
            for j in 0..q {
                gmin += (g[j] * lo[j]).min(g[j] * hi[j]);
                gmax += (g[j] * lo[j]).max(g[j] * hi[j]);
            }
            let mid = gmin + r.random_range(0.0..=1.0) * (gmax - gmin);
            match k % 4 {
                0 => (g, mid, mid),
                1 => (g, mid, f64::INFINITY),
                2 => (g, f64::NEG_INFINITY, mid),
                _ => (g, mid - 1.0, mid + 1.0),
            }
        });
        let case = Case {
            p: 1,
            q,
            a,
            b: vec![b],
            lo,
            hi,
            c,
            sense: [1.0, -1.0, 0.0][k % 3],
            range,
        };
        let mut x = vec![0.0; q];
        let sol = solve_case(&mut fast, &case, &mut x);
        let reference = with_zero_row(&case);
        let mut y = vec![0.0; q];
        let sref = solve_case(&mut simplex, &reference, &mut y);
        assert_ne!(sref.method, LpMethod::OneRow);
        if case.range.is_none() {
            assert_eq!(sol.method, LpMethod::OneRow, "case {k}");
        } else if sol.method == LpMethod::OneRow {
            n_fast_range += 1;
        }
        assert_eq!(sol.status, sref.status, "case {k}: {x:?} vs {y:?}");
        if sol.status == LpStatus::Optimal {
            n_opt += 1;
            assert_feasible(&case, &x, &format!("case {k}"));
            let scale = 1.0 + sref.objective.abs();
            assert!(
                (sol.objective - sref.objective).abs() < 1e-9 * scale,
                "case {k}: {} vs simplex {}",
                sol.objective,
                sref.objective
            );
        } else {
            n_inf += 1;
        }
        match clarabel(&case) {
            Oracle::Optimal(obj) => {
                n_clarabel += 1;
                assert_eq!(sol.status, LpStatus::Optimal, "case {k}");
                if case.sense != 0.0 {
                    assert!(
                        (sol.objective - obj).abs() < 1e-6 * (1.0 + obj.abs()),
                        "case {k}"
                    );
                }
            }
            Oracle::Infeasible => {
                n_clarabel += 1;
                assert_eq!(sol.status, LpStatus::Infeasible, "case {k}");
            }
            Oracle::Unclear => {}
        }
    }
    println!(
        "optimal {n_opt}, infeasible {n_inf}, range by closed form {n_fast_range}, clarabel decided {n_clarabel}"
    );
    assert!(
        n_opt > 1000 && n_inf > 500 && n_fast_range > 100,
        "{n_opt} {n_inf} {n_fast_range}"
    );
    assert!(n_clarabel > 2500, "{n_clarabel}");
}

/// No equality row and one range row (the closed form over the variables and the range
/// slack): random data (continuous, and small integers for ties, zero coefficients, fixed
/// variables and zero costs), two-sided, one-sided and fixed ranges, reachable or not. Status
/// and objective must equal the simplex's on the same problem (forced by two extra zero rows)
/// and Clarabel's, and the point must satisfy the range row and the box.
#[test]
fn range_row_alone_closed_form_matches_simplex_and_clarabel() {
    use cdpr_model::lp::LpMethod;
    let mut r = ChaCha8Rng::seed_from_u64(29);
    let mut fast = BoundedSimplex::new();
    let mut simplex = BoundedSimplex::new();
    let (mut n_opt, mut n_inf, mut n_clarabel) = (0, 0, 0);
    for k in 0..3000 {
        let q = r.random_range(1..=MAX_VARS);
        let integer = k % 2 == 0;
        let mut draw = |lo: f64, hi: f64| {
            if integer {
                f64::from(r.random_range(lo as i32..=hi as i32))
            } else {
                r.random_range(lo..hi)
            }
        };
        let c: Vec<f64> = (0..q).map(|_| draw(-2.0, 2.0)).collect();
        let g: Vec<f64> = (0..q).map(|_| draw(-2.0, 2.0)).collect();
        let lo: Vec<f64> = (0..q).map(|_| draw(-3.0, 3.0)).collect();
        let hi: Vec<f64> = lo.iter().map(|l| l + draw(0.0, 4.0)).collect();
        let (mut gmin, mut gmax) = (0.0, 0.0);
        for j in 0..q {
            gmin += (g[j] * lo[j]).min(g[j] * hi[j]);
            gmax += (g[j] * lo[j]).max(g[j] * hi[j]);
        }
        let t = r.random_range(-0.2..1.2);
        let mid = gmin + t * (gmax - gmin);
        let range = match k % 5 {
            0 => (g, mid, mid),
            1 => (g, mid, f64::INFINITY),
            2 => (g, f64::NEG_INFINITY, mid),
            3 => (g, gmax + 0.5, f64::INFINITY),
            _ => (g, mid - 0.5, mid + 0.5),
        };
        let case = Case {
            p: 0,
            q,
            a: Vec::new(),
            b: Vec::new(),
            lo,
            hi,
            c,
            sense: [1.0, -1.0, 0.0][k % 3],
            range: Some(range),
        };
        let mut x = vec![0.0; q];
        let sol = solve_case(&mut fast, &case, &mut x);
        assert_eq!(sol.method, LpMethod::OneRow, "case {k}");
        let reference = with_zero_row(&with_zero_row(&case));
        let mut y = vec![0.0; q];
        let sref = solve_case(&mut simplex, &reference, &mut y);
        // (a range out of reach of the box is ruled out before any solve, on both paths)
        if sref.status == LpStatus::Optimal {
            assert_ne!(sref.method, LpMethod::OneRow, "case {k}");
        }
        assert_eq!(sol.status, sref.status, "case {k}: {x:?} vs {y:?}");
        if sol.status == LpStatus::Optimal {
            n_opt += 1;
            assert_feasible(&case, &x, &format!("case {k}"));
            let scale = 1.0 + sref.objective.abs();
            assert!(
                (sol.objective - sref.objective).abs() < 1e-9 * scale,
                "case {k}: {} vs simplex {}",
                sol.objective,
                sref.objective
            );
            let gx: f64 = (0..q)
                .map(|j| case.range.as_ref().unwrap().0[j] * x[j])
                .sum();
            assert!(
                (gx - sol.range_value).abs() < 1e-9 * (1.0 + gx.abs()),
                "case {k}"
            );
        } else {
            n_inf += 1;
        }
        match clarabel(&case) {
            Oracle::Optimal(obj) => {
                n_clarabel += 1;
                assert_eq!(sol.status, LpStatus::Optimal, "case {k}");
                if case.sense != 0.0 {
                    assert!(
                        (sol.objective - obj).abs() < 1e-6 * (1.0 + obj.abs()),
                        "case {k}: {} vs clarabel {obj}",
                        sol.objective
                    );
                }
            }
            Oracle::Infeasible => {
                n_clarabel += 1;
                assert_eq!(sol.status, LpStatus::Infeasible, "case {k}");
            }
            Oracle::Unclear => {}
        }
    }
    println!("optimal {n_opt}, infeasible {n_inf}, clarabel decided {n_clarabel}");
    assert!(n_opt > 1500 && n_inf > 500, "{n_opt} {n_inf}");
    assert!(n_clarabel > 2500, "{n_clarabel}");
}

/// Warm start: sequences of slowly varying LPs (2..=6 rows, feasible at the start, with and without a range row, the
/// data varying by up to 2 % around a random LP, by 30 % on every 17th step) solved by a warm-started
/// workspace and a cold one: the same status and objective at every step, a feasible point,
/// and most steps actually warm.
#[test]
fn warm_start_matches_cold_on_slowly_varying_lps() {
    use cdpr_model::lp::LpMethod;
    let mut r = ChaCha8Rng::seed_from_u64(23);
    let mut warm = BoundedSimplex::new();
    warm.set_warm_start(true);
    assert!(warm.warm_start());
    let mut cold = BoundedSimplex::new();
    let (mut steps, mut n_warm, mut n_opt, mut n_inf) = (0, 0, 0, 0);
    for seq in 0..150 {
        let mut case = loop {
            // a feasible start (the sequence may leave the feasible set on the way)
            let c = random_case(&mut r, seq);
            let mut x = vec![0.0; c.q];
            if c.p >= 2 && solve_case(&mut cold, &c, &mut x).status == LpStatus::Optimal {
                break c;
            }
        };
        warm.clear_basis();
        let base = (
            case.a.clone(),
            case.b.clone(),
            case.c.clone(),
            case.lo.clone(),
            case.hi.clone(),
        );
        // one slowly varying offset per datum, in [-1, 1], scaled by 2 % (30 % on a jump step)
        let n_data = base.0.len() + base.1.len() + base.2.len() + 2 * case.q;
        let mut offset = vec![0.0_f64; n_data];
        for step in 0..40 {
            let amplitude = if step % 17 == 16 { 0.3 } else { 0.02 };
            for o in offset.iter_mut() {
                *o = (*o + r.random_range(-0.1..0.1)).clamp(-1.0, 1.0);
            }
            let mut k = 0;
            let mut vary = |dst: &mut [f64], src: &[f64]| {
                for (d, s) in dst.iter_mut().zip(src) {
                    *d = s * (1.0 + amplitude * offset[k]);
                    k += 1;
                }
            };
            vary(&mut case.a, &base.0);
            vary(&mut case.b, &base.1);
            vary(&mut case.c, &base.2);
            vary(&mut case.lo, &base.3);
            vary(&mut case.hi, &base.4);
            for j in 0..case.q {
                if case.lo[j] > case.hi[j] {
                    case.hi[j] = case.lo[j];
                }
            }
            let q = case.q;
            let (mut x, mut y) = (vec![0.0; q], vec![0.0; q]);
            let sw = solve_case(&mut warm, &case, &mut x);
            let sc = solve_case(&mut cold, &case, &mut y);
            steps += 1;
            assert_eq!(sw.status, sc.status, "seq {seq} step {step}");
            assert_ne!(sc.method, LpMethod::Warm);
            if sw.method == LpMethod::Warm {
                n_warm += 1;
            }
            if sw.status == LpStatus::Optimal {
                n_opt += 1;
                assert_feasible(&case, &x, &format!("seq {seq} step {step}"));
                let scale = 1.0 + sc.objective.abs();
                assert!(
                    (sw.objective - sc.objective).abs() < 1e-9 * scale,
                    "seq {seq} step {step}: warm {} vs cold {}",
                    sw.objective,
                    sc.objective
                );
            } else {
                n_inf += 1;
            }
        }
    }
    println!("{steps} steps: {n_warm} warm, {n_opt} optimal, {n_inf} infeasible");
    assert!(n_opt > 4000 && n_inf > 100, "{n_opt} {n_inf}");
    assert!(
        n_warm * 2 > n_opt,
        "warm on {n_warm} of {n_opt} optimal steps"
    );
}

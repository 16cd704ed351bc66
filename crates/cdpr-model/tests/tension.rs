//! The robot-level tension distribution (`distribute_tensions`, `distribute_tensions_over`) is
//! exact: on every shipped robot at seeded random poses and wrenches (reachable and not, many
//! near the boundary of the wrench set), it reports `Feasible` whenever the Clarabel oracle
//! finds tensions strictly inside the limits and `Infeasible` whenever the oracle proves none
//! exist even with slightly relaxed limits; feasible tensions reproduce the wrench within the
//! limits (checked here from S); a cut cable carries nothing and the oracle then works on the
//! other cables. The matrix-level `TensionDistributor::distribute_slice` gives the same
//! tensions, and its exact fallback decides some of the cases (wrenches near a vertex of the
//! wrench set, feasible by construction, where fixing cables greedily fails).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]
// cut cables carry exactly 0 N
#![allow(clippy::float_cmp)]

mod common;

use cdpr_model::dynamics::all_cables;
use cdpr_model::kinematics::Kinematics;
use cdpr_model::tension::{
    DistributionMethod, DistributionStatus, TensionDistributor, distribute_tensions_over,
};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Largest margin t with `S tau = w`, `lo + t <= tau <= hi - t` over the cables in `active`
/// (others absent), t in [-1e4, 1e4] N; `None` when Clarabel does not solve it.
fn margin(
    s: &[f64],
    n: usize,
    m: usize,
    lo: &[f64],
    hi: &[f64],
    w: &[f64],
    active: u16,
) -> Option<f64> {
    let cab: Vec<usize> = (0..m).filter(|i| active & (1 << i) != 0).collect();
    let k = cab.len();
    let nv = k + 1; // tau_active, t
    let nr = n + 2 * k + 2;
    let (mut colptr, mut rowval, mut nzval) = (vec![0], Vec::new(), Vec::new());
    for (c, &i) in cab.iter().enumerate() {
        for r in 0..n {
            if s[i * n + r] != 0.0 {
                rowval.push(r);
                nzval.push(s[i * n + r]);
            }
        }
        // tau + t <= hi
        rowval.push(n + c);
        nzval.push(1.0);
        // -tau + t <= -lo
        rowval.push(n + k + c);
        nzval.push(-1.0);
        colptr.push(rowval.len());
    }
    for c in 0..k {
        rowval.push(n + c);
        nzval.push(1.0);
    }
    for c in 0..k {
        rowval.push(n + k + c);
        nzval.push(1.0);
    }
    rowval.push(n + 2 * k);
    nzval.push(1.0);
    rowval.push(n + 2 * k + 1);
    nzval.push(-1.0);
    colptr.push(rowval.len());
    let a = CscMatrix::new(nr, nv, colptr, rowval, nzval);
    let mut b: Vec<f64> = w.to_vec();
    b.extend(cab.iter().map(|&i| hi[i]));
    b.extend(cab.iter().map(|&i| -lo[i]));
    b.extend([1e4, 1e4]);
    let mut q = vec![0.0; nv];
    q[k] = -1.0;
    let cones = [
        SupportedConeT::ZeroConeT(n),
        SupportedConeT::NonnegativeConeT(2 * k + 2),
    ];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-10)
        .tol_gap_rel(1e-10)
        .tol_feas(1e-10)
        .build()
        .unwrap();
    let p = CscMatrix::zeros((nv, nv));
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).unwrap();
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved => Some(solver.solution.x[k]),
        // S tau = w has no solution at all (rank-deficient S): infeasible by any margin
        SolverStatus::PrimalInfeasible => Some(-1e4),
        _ => None,
    }
}

#[test]
fn robot_level_distribution_is_exact() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let (mut feasible, mut infeasible, mut by_fallback, mut masked) = (0, 0, 0, 0);
    for name in common::ALL {
        let r = common::robot(name);
        let (n, m) = (r.dof(), r.n_cables());
        let lo: Vec<f64> = r.cables().iter().map(|c| c.tension_min_n).collect();
        let hi: Vec<f64> = r.cables().iter().map(|c| c.tension_max_n).collect();
        let hmax = hi.iter().fold(0.0_f64, |a, v| a.max(*v));
        let mut ik = Kinematics::new(&r);
        let mut dist = TensionDistributor::new(n, m).unwrap();
        for k in 0..300 {
            let u: Vec<f64> = (0..6).map(|_| rng.random_range(0.0..1.0)).collect();
            let pose = common::pose_from_unit(&r, &u, 0.15, 0.2);
            if ik.update(&pose).is_err() {
                continue;
            }
            // cut cable 0 on every third case when the others can still span the wrench space
            let active = if k % 3 == 2 && m > n {
                masked += 1;
                all_cables(m) & !1
            } else {
                all_cables(m)
            };
            // w = S tau1 over the active cables, tau1 in a box 20 % wider than the limits
            let s = ik.structure_slice().to_vec();
            let mut w = vec![0.0; n];
            for i in 0..m {
                if active & (1 << i) == 0 {
                    continue;
                }
                let span = hi[i] - lo[i];
                let t = if k % 4 == 1 {
                    // near a vertex of the wrench set: feasible, hard for the closed form
                    if rng.random_bool(0.5) {
                        lo[i] + 1e-3 * span
                    } else {
                        hi[i] - 1e-3 * span
                    }
                } else {
                    rng.random_range((lo[i] - 0.2 * span)..(hi[i] + 0.2 * span))
                };
                for q in 0..n {
                    w[q] += s[i * n + q] * t;
                }
            }
            let mut tau = vec![f64::NAN; m];
            let status = distribute_tensions_over(&r, &ik, &w, active, &mut tau).unwrap();
            if k % 4 == 1 {
                assert_eq!(
                    status,
                    DistributionStatus::Feasible,
                    "{name} case {k}: vertex"
                );
            }
            let mut tau2 = vec![0.0; m];
            let res = dist
                .distribute_slice(&s, &lo, &hi, &w, active, &mut tau2)
                .unwrap();
            assert_eq!(res.status, status, "{name} case {k}");
            assert_eq!(tau, tau2, "{name} case {k}: one implementation");
            // tensions within the limits in every case, cut cables at 0
            for i in 0..m {
                if active & (1 << i) == 0 {
                    assert_eq!(tau[i], 0.0, "{name} case {k}: cut cable {i}");
                } else {
                    assert!(
                        tau[i] >= lo[i] && tau[i] <= hi[i],
                        "{name} case {k}: cable {i}"
                    );
                }
            }
            if status == DistributionStatus::Feasible {
                feasible += 1;
                if res.method == DistributionMethod::ExactFallback {
                    by_fallback += 1;
                }
                let wn = w.iter().fold(1.0_f64, |a, v| a.max(v.abs()));
                for q in 0..n {
                    let sq: f64 = (0..m).map(|i| s[i * n + q] * tau[i]).sum();
                    assert!((sq - w[q]).abs() < 1e-8 * wn, "{name} case {k}: row {q}");
                }
            } else {
                infeasible += 1;
            }
            let Some(t) = margin(&s, n, m, &lo, &hi, &w, active) else {
                continue;
            };
            let tol = 1e-6 * hmax;
            if t > tol {
                assert_eq!(
                    status,
                    DistributionStatus::Feasible,
                    "{name} case {k}: margin {t}"
                );
            } else if t < -tol {
                assert_eq!(
                    status,
                    DistributionStatus::Infeasible,
                    "{name} case {k}: margin {t}"
                );
            }
        }
    }
    println!(
        "feasible {feasible} (exact fallback {by_fallback}), infeasible {infeasible}, masked {masked}"
    );
    assert!(feasible > 300 && infeasible > 100 && by_fallback >= 3 && masked > 100);
}

/// The closed form for every size the distributor takes (n = 1..=6 wrench components, each
/// with its own fixed-size kernel, m from n to 12 cables) against an SVD pseudo-inverse of
/// nalgebra: with bounds wide enough, `tau = tau_m + S^+ (w - S tau_m)` (the minimum-norm
/// deviation from the mid tensions) is the answer, reported as `ClosedForm`; with bounds that
/// cut into that solution the improved closed form or the fallback still meets `S tau = w`
/// within the bounds whenever Clarabel finds a strictly feasible margin.
#[test]
fn closed_form_matches_the_pseudo_inverse_for_every_size() {
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    let (mut closed, mut improved) = (0, 0);
    for n in 1..=6 {
        for m in [n, n + 1, n + 2, (n + 5).min(12), 12] {
            let mut dist = TensionDistributor::new(n, m).unwrap();
            for case in 0..20 {
                let s: Vec<f64> = (0..n * m).map(|_| rng.random_range(-1.0..1.0)).collect();
                let sm = nalgebra::DMatrix::from_column_slice(n, m, &s);
                let sv = sm.singular_values();
                let (smax, smin) = (sv.max(), sv.min());
                if smin < 0.05 * smax {
                    continue; // ill-conditioned draw: the tolerance below would not hold
                }
                let lo: Vec<f64> = (0..m).map(|_| rng.random_range(10.0..50.0)).collect();
                let hi: Vec<f64> = lo
                    .iter()
                    .map(|l| l + rng.random_range(50.0..500.0))
                    .collect();
                let mid = nalgebra::DVector::from_iterator(
                    m,
                    lo.iter().zip(&hi).map(|(l, h)| 0.5 * (l + h)),
                );
                // wrench of a tension vector near the middle of the box
                let t0 = nalgebra::DVector::from_iterator(
                    m,
                    (0..m).map(|i| mid[i] + rng.random_range(-0.1..0.1) * (hi[i] - lo[i])),
                );
                let w = &sm * &t0;
                let pinv = sm.clone().pseudo_inverse(1e-12).unwrap();
                let oracle = &mid + &pinv * (&w - &sm * &mid);
                let mut tau = vec![f64::NAN; m];
                let r = dist
                    .distribute_slice(&s, &lo, &hi, w.as_slice(), all_cables(m), &mut tau)
                    .unwrap();
                assert_eq!(
                    r.status,
                    DistributionStatus::Feasible,
                    "n {n} m {m} case {case}"
                );
                let inside = (0..m).all(|i| oracle[i] >= lo[i] && oracle[i] <= hi[i]);
                if inside {
                    closed += 1;
                    assert_eq!(r.method, DistributionMethod::ClosedForm, "n {n} m {m}");
                    for i in 0..m {
                        assert!(
                            (tau[i] - oracle[i]).abs() < 1e-9 * hi[i],
                            "n {n} m {m} case {case} cable {i}: {} vs {}",
                            tau[i],
                            oracle[i]
                        );
                    }
                }
                // narrower bounds around t0 (still feasible), one side of each cable 0.1 to 1 N
                // from t0, the other 5 to 50 N: the mid tensions move away from t0 and the
                // closed form is cut
                let (mut lo2, mut hi2) = (vec![0.0; m], vec![0.0; m]);
                for i in 0..m {
                    let (near, far) = (rng.random_range(0.1..1.0), rng.random_range(5.0..50.0));
                    if rng.random_bool(0.5) {
                        (lo2[i], hi2[i]) = (t0[i] - near, t0[i] + far);
                    } else {
                        (lo2[i], hi2[i]) = (t0[i] - far, t0[i] + near);
                    }
                }
                let r2 = dist
                    .distribute_slice(&s, &lo2, &hi2, w.as_slice(), all_cables(m), &mut tau)
                    .unwrap();
                if r2.method == DistributionMethod::ImprovedClosedForm {
                    improved += 1;
                }
                let t = margin(&s, n, m, &lo2, &hi2, w.as_slice(), all_cables(m)).unwrap();
                if t > 1e-6 {
                    assert_eq!(r2.status, DistributionStatus::Feasible, "n {n} m {m}");
                }
                if r2.status == DistributionStatus::Feasible {
                    let wn = w.iter().fold(1.0_f64, |a, v| a.max(v.abs()));
                    for q in 0..n {
                        let sq: f64 = (0..m).map(|i| s[i * n + q] * tau[i]).sum();
                        assert!((sq - w[q]).abs() < 1e-8 * wn, "n {n} m {m} row {q}");
                    }
                    for i in 0..m {
                        assert!(
                            tau[i] >= lo2[i] && tau[i] <= hi2[i],
                            "n {n} m {m} cable {i}"
                        );
                    }
                }
            }
        }
    }
    println!("closed form vs pseudo-inverse {closed}, improved closed form {improved}");
    assert!(closed > 200 && improved > 20);
}

/// As many active cables as wrench components (a square `S_A`, e.g. the readiness check of a
/// redundant robot that has lost a cable): `S_A tau = w` has one solution `x*`, so the problem
/// is feasible exactly when `x*` is within the bounds. Oracle: `x*` by nalgebra's LU of `S_A`.
/// Clear cases (x* inside or outside by at least 0.1 N): the status follows `x*`, feasible
/// tensions are `x*`, infeasible ones are `x*` clamped to the bounds (the closed-form
/// iterate). Every case, also near-singular draws and solutions a rounding error outside a
/// bound, gives the status of the bounded simplex on the same feasibility LP (the exact
/// fallback this decision may skip).
#[test]
fn square_systems_follow_the_unique_solution() {
    use cdpr_model::lp::{BoundedSimplex, LpMatrix, LpProblem, LpStatus, Objective};
    let mut rng = ChaCha8Rng::seed_from_u64(41);
    let (mut clear_in, mut clear_out, mut edge) = (0, 0, 0);
    for n in 1..=6 {
        for m in [n, n + 2] {
            let mut dist = TensionDistributor::new(n, m).unwrap();
            for case in 0..60 {
                // active cables: n of the m (the others cut)
                let mut idx: Vec<usize> = (0..m).collect();
                for k in (1..m).rev() {
                    idx.swap(k, rng.random_range(0..=k));
                }
                let act = &idx[..n];
                let mask = act.iter().fold(0u16, |a, &i| a | (1 << i));
                let mut s: Vec<f64> = (0..n * m).map(|_| rng.random_range(-1.0..1.0)).collect();
                if case % 6 == 5 && n > 1 {
                    // near-singular: one active column almost a multiple of another
                    let (a, b) = (act[0], act[1]);
                    for r in 0..n {
                        s[b * n + r] = 0.7 * s[a * n + r] + 1e-7 * rng.random_range(-1.0..1.0);
                    }
                }
                let sa = nalgebra::DMatrix::from_fn(n, n, |r, c| s[act[c] * n + r]);
                let lo: Vec<f64> = (0..m).map(|_| rng.random_range(1.0..20.0)).collect();
                let hi: Vec<f64> = lo
                    .iter()
                    .map(|l| l + rng.random_range(5.0..100.0))
                    .collect();
                // target tensions: inside, clearly outside, or a rounding error outside
                let kind = case % 3;
                let mut t0 = vec![0.0; m];
                for &i in act {
                    t0[i] = lo[i] + rng.random_range(0.2..0.8) * (hi[i] - lo[i]);
                }
                let j = act[rng.random_range(0..n)];
                match kind {
                    1 => t0[j] = hi[j] + rng.random_range(0.5..20.0),
                    2 => t0[j] = lo[j] * (1.0 - 1e-14),
                    _ => {}
                }
                let t0v = nalgebra::DVector::from_iterator(n, act.iter().map(|&i| t0[i]));
                let w = &sa * &t0v;
                let mut tau = vec![f64::NAN; m];
                let r = dist
                    .distribute_slice(&s, &lo, &hi, w.as_slice(), mask, &mut tau)
                    .unwrap();
                // the exact fallback's verdict on the same problem (cut cables boxed at 0)
                let (lo_b, hi_b): (Vec<f64>, Vec<f64>) = (0..m)
                    .map(|i| {
                        if mask & (1 << i) != 0 {
                            (lo[i], hi[i])
                        } else {
                            (0.0, 0.0)
                        }
                    })
                    .unzip();
                let mut x = vec![0.0; m];
                let lp = BoundedSimplex::new()
                    .solve(
                        &LpProblem {
                            a: LpMatrix::column_major(&s, n, m).unwrap(),
                            b: w.as_slice(),
                            lo: &lo_b,
                            hi: &hi_b,
                            objective: Objective::Feasibility,
                            range: None,
                        },
                        &mut x,
                    )
                    .unwrap();
                let lp_feasible = lp.status == LpStatus::Optimal;
                assert_eq!(
                    r.status == DistributionStatus::Feasible,
                    lp_feasible,
                    "n {n} m {m} case {case}: {r:?} vs the simplex {lp:?}"
                );
                for i in 0..m {
                    if mask & (1 << i) == 0 {
                        assert_eq!(tau[i], 0.0, "n {n} m {m} case {case}: cut cable {i}");
                    }
                }
                let sv = sa.singular_values();
                if sv.min() < 1e-3 * sv.max() || kind == 2 {
                    edge += 1;
                    continue;
                }
                let xs = sa.clone().lu().solve(&w).unwrap();
                let out = act
                    .iter()
                    .enumerate()
                    .map(|(k, &i)| (lo[i] - xs[k]).max(xs[k] - hi[i]))
                    .fold(f64::NEG_INFINITY, f64::max);
                for (k, &i) in act.iter().enumerate() {
                    let expect = xs[k].clamp(lo[i], hi[i]);
                    assert!(
                        (tau[i] - expect).abs() < 1e-7 * (1.0 + hi[i]),
                        "n {n} m {m} case {case} cable {i}: {} vs {expect}",
                        tau[i]
                    );
                }
                if out > 0.1 {
                    clear_out += 1;
                    assert_eq!(r.status, DistributionStatus::Infeasible, "n {n} m {m}");
                    assert_eq!(
                        (r.method, r.iterations),
                        (DistributionMethod::ExactFallback, 1),
                        "n {n} m {m} case {case}"
                    );
                } else if out < -0.1 {
                    clear_in += 1;
                    assert_eq!(r.status, DistributionStatus::Feasible, "n {n} m {m}");
                }
            }
        }
    }
    println!("square systems: {clear_in} inside, {clear_out} outside, {edge} edge cases");
    assert!(clear_in > 100 && clear_out > 100 && edge > 150);
}

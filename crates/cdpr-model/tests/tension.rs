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

//! Clarabel (interior point) reference solve of a [`BoxLp`]: the oracle for
//! tests and the baseline for the benches. Allocates; not for the control cycle.

use crate::MAX_CABLES;
use crate::lp::{BoxLp, LpSolution, LpStatus};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
    SupportedConeT, ZeroConeT,
};

/// Solves `lp` with clarabel. Returns `None` when the solver fails to build or
/// ends with a status other than solved / primal infeasible.
#[must_use]
pub fn clarabel_solve(lp: &BoxLp) -> Option<LpSolution> {
    let n = lp.n;
    let k = lp.k_eq;
    let ni = usize::from(lp.has_ineq) * if lp.h_ineq_hi.is_finite() { 2 } else { 1 };
    let m = k + ni + 2 * n;
    // dense rows, then CSC
    let mut dense = vec![vec![0.0; n]; m];
    let mut b = vec![0.0; m];
    for r in 0..k {
        dense[r][..n].copy_from_slice(&lp.a_eq[r][..n]);
        b[r] = lp.b_eq[r];
    }
    if lp.has_ineq {
        for j in 0..n {
            dense[k][j] = -lp.g_ineq[j];
        }
        b[k] = -lp.h_ineq;
        if ni == 2 {
            dense[k + 1][..n].copy_from_slice(&lp.g_ineq[..n]);
            b[k + 1] = lp.h_ineq_hi;
        }
    }
    let o = k + ni;
    for j in 0..n {
        dense[o + j][j] = 1.0;
        b[o + j] = lp.hi[j];
        dense[o + n + j][j] = -1.0;
        b[o + n + j] = -lp.lo[j];
    }
    let mut colptr = vec![0usize];
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    for j in 0..n {
        for (r, row) in dense.iter().enumerate() {
            if row[j] != 0.0 {
                rowval.push(r);
                nzval.push(row[j]);
            }
        }
        colptr.push(rowval.len());
    }
    let a = CscMatrix::new(m, n, colptr, rowval, nzval);
    let p = CscMatrix::<f64>::zeros((n, n));
    let q: Vec<f64> = lp.c[..n].iter().map(|v| -v).collect();
    let mut cones: Vec<SupportedConeT<f64>> = Vec::new();
    if k > 0 {
        cones.push(ZeroConeT(k));
    }
    cones.push(NonnegativeConeT(ni + 2 * n));
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-10)
        .tol_gap_rel(1e-10)
        .tol_feas(1e-10)
        .build()
        .ok()?;
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).ok()?;
    solver.solve();
    let mut x = [0.0; MAX_CABLES];
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {
            x[..n].copy_from_slice(&solver.solution.x[..n]);
            let objective = (0..n).map(|i| lp.c[i] * x[i]).sum();
            let ineq_active = lp.has_ineq && {
                let gx: f64 = (0..n).map(|i| lp.g_ineq[i] * x[i]).sum();
                gx - lp.h_ineq < 1e-6 || lp.h_ineq_hi - gx < 1e-6
            };
            Some(LpSolution {
                status: LpStatus::Optimal,
                x,
                objective,
                ineq_active,
            })
        }
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => Some(LpSolution {
            status: LpStatus::Infeasible,
            x,
            objective: f64::NAN,
            ineq_active: false,
        }),
        _ => None,
    }
}

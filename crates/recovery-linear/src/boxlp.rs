//! Exact, non-iterative solver for the small box LPs of chapter 4.
//!
//! Problem (all tensions in N):
//!
//! ```text
//! maximise    c^T tau
//! subject to  A tau = b          (k_eq <= MAX_DOF rows)
//!             h <= g^T tau <= h_hi   (at most one range row; h_hi may be +inf)
//!             lo <= tau <= hi    (per-variable box)
//! ```
//!
//! This is the connecting-path LP (4.2) / (4.7), the WEC along a direction
//! (force constrained to a line: `dof - 1` equalities) and the static tension
//! distribution (`dof` equalities).
//!
//! # Method and optimality argument
//!
//! 1. **Inequality dropped.** Solve the equality-constrained box LP. If its
//!    optimum satisfies `h <= g^T tau <= h_hi` it is optimal for the full problem
//!    (it is optimal for a relaxation and feasible).
//! 2. **Violated side active.** Otherwise, say `g^T tau < h` (the upper side is
//!    symmetric), some optimum of the full problem has `g^T tau = h`: if an
//!    optimum `tau*` had `g^T tau* > h`, it would be a local, hence global,
//!    optimum of the (convex) relaxation; the segment from `tau*` to the relaxed
//!    optimum (which violates the inequality) consists of relaxation optima and
//!    crosses `g^T tau = h`, so an optimum with that side active exists. Solve
//!    again with the violated side as an extra equality row.
//!
//! Each equality-constrained box LP is solved without pivoting iterations:
//!
//! * `k = 0`: every variable sits at the bound selected by the sign of `c_i`.
//! * `k = 1` (fractional knapsack): the Lagrangian dual `min_l l b + sum_i
//!   max_{tau_i}(c_i - l a_i) tau_i` is piecewise linear with breakpoints at the
//!   ratios `c_i / a_i`. Sorting the ratios and sweeping `a^T tau(l)` (monotone
//!   non-increasing in `l`) finds the breakpoint where it crosses `b`; the
//!   variable at that breakpoint takes the fractional value. Primal feasible,
//!   and every reduced cost has the sign of its bound: optimal.
//! * `k >= 2`: enumeration of the `C(n, k)` candidate bases `B`. For each, the
//!   duals `y` solve `A_B^T y = c_B`, the non-basic variables go to the bound
//!   given by the sign of their reduced cost `c_i - a_i^T y` (dual feasible by
//!   construction) and the basic ones solve `A_B tau_B = b - A_N tau_N`. A basis
//!   that is also primal feasible (`lo_B <= tau_B <= hi_B`) is optimal by
//!   complementary slackness. Bounded-variable simplex theory guarantees that a
//!   feasible LP with full row rank has such a basis, so the first one found is
//!   returned and an exhausted enumeration means infeasible.
//!
//! Dual degeneracy (reduced costs exactly zero, e.g. identical cables or a zero
//! objective) is removed by a deterministic perturbation of `c` of relative size
//! `1e-10`; the returned tensions are optimal for the perturbed objective, so
//! their objective is within `1e-10 * |c| * sum(hi - lo)` of the true optimum.
//!
//! Everything lives in fixed-size arrays: no allocation, no panics.

use crate::basis_enum::Basis;
use crate::{MAX_CABLES, MAX_DOF};

/// Maximum number of equality rows (`MAX_DOF`: one per degree of freedom).
pub const MAX_ROWS: usize = MAX_DOF;

/// Relative size of the objective perturbation that removes dual degeneracy.
const PERTURBATION: f64 = 1e-10;

/// Outcome of a box LP solve (a status, not an error).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LpStatus {
    /// Optimal solution found; the tensions are inside their bounds.
    Optimal,
    /// No tension vector satisfies the constraints.
    Infeasible,
}

/// A box LP with up to [`MAX_ROWS`] equalities and one inequality, stored in
/// fixed-size arrays (see the module docs for the problem statement).
#[derive(Debug, Clone)]
pub struct BoxLp {
    /// Number of variables `n <= MAX_CABLES`.
    pub n: usize,
    /// Objective coefficients `c` (maximised).
    pub c: [f64; MAX_CABLES],
    /// Lower bounds `lo` (N).
    pub lo: [f64; MAX_CABLES],
    /// Upper bounds `hi` (N).
    pub hi: [f64; MAX_CABLES],
    /// Number of equality rows `k_eq <= MAX_ROWS`.
    pub k_eq: usize,
    /// Equality rows `A` (row-major, first `n` entries of each row used).
    pub a_eq: [[f64; MAX_CABLES]; MAX_ROWS],
    /// Equality right-hand sides `b`.
    pub b_eq: [f64; MAX_ROWS],
    /// Whether the inequality `g^T tau >= h` is present.
    pub has_ineq: bool,
    /// Inequality row `g`.
    pub g_ineq: [f64; MAX_CABLES],
    /// Inequality lower side `h`.
    pub h_ineq: f64,
    /// Inequality upper side `h_hi` (`f64::INFINITY`: one-sided).
    pub h_ineq_hi: f64,
    /// Warm start for `k >= 2`: a basis to test first (e.g. the previous
    /// cycle's [`LpSolution::basis`]). Does not change the result's optimality.
    pub basis_hint: Basis,
}

impl Default for BoxLp {
    fn default() -> Self {
        Self {
            n: 0,
            c: [0.0; MAX_CABLES],
            lo: [0.0; MAX_CABLES],
            hi: [0.0; MAX_CABLES],
            k_eq: 0,
            a_eq: [[0.0; MAX_CABLES]; MAX_ROWS],
            b_eq: [0.0; MAX_ROWS],
            has_ineq: false,
            g_ineq: [0.0; MAX_CABLES],
            h_ineq: 0.0,
            h_ineq_hi: f64::INFINITY,
            basis_hint: Basis::default(),
        }
    }
}

/// Result of [`BoxLp::solve`].
#[derive(Debug, Clone, Copy)]
pub struct LpSolution {
    /// Status of the solve.
    pub status: LpStatus,
    /// Optimal variables (first `n` entries; lower bounds when infeasible).
    pub x: [f64; MAX_CABLES],
    /// Objective `c^T x` with the unperturbed `c`.
    pub objective: f64,
    /// Whether the inequality is active at the returned optimum.
    pub ineq_active: bool,
    /// Optimal basis found by the enumeration (`len = 0` for `k <= 1`).
    pub basis: Basis,
}

impl BoxLp {
    /// Empty problem with `n` variables (clamped to `MAX_CABLES`), no rows.
    #[must_use]
    pub fn with_vars(n: usize) -> Self {
        Self {
            n: n.min(MAX_CABLES),
            ..Self::default()
        }
    }

    /// Appends an equality row `row^T tau = rhs`; ignored (returns `false`) when full.
    pub fn push_eq(&mut self, row: &[f64], rhs: f64) -> bool {
        if self.k_eq >= MAX_ROWS {
            return false;
        }
        let k = self.k_eq;
        for (j, dst) in self.a_eq[k].iter_mut().enumerate().take(self.n) {
            *dst = row.get(j).copied().unwrap_or(0.0);
        }
        self.b_eq[k] = rhs;
        self.k_eq += 1;
        true
    }

    /// Exact solve (no iterations, no allocation). See the module docs.
    #[must_use]
    pub fn solve(&self) -> LpSolution {
        let n = self.n;
        let mut cp = [0.0; MAX_CABLES];
        let cscale = self.c[..n].iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let cscale = if cscale > 0.0 { cscale } else { 1.0 };
        for i in 0..n {
            // Distinct, deterministic perturbation: breaks exact ties.
            let e = PERTURBATION * cscale * (1.0 + (i as f64 + 1.0) / (n as f64 + 1.0));
            cp[i] = self.c[i] + e;
        }
        let mut rows = [[0.0; MAX_CABLES]; MAX_ROWS + 1];
        let mut rhs = [0.0; MAX_ROWS + 1];
        let k = self.k_eq.min(MAX_ROWS);
        rows[..k].copy_from_slice(&self.a_eq[..k]);
        rhs[..k].copy_from_slice(&self.b_eq[..k]);
        let mut x = [0.0; MAX_CABLES];
        let mut ineq_active = false;
        let mut basis = Basis::default();
        let hint = &self.basis_hint.idx[..self.basis_hint.len.min(MAX_ROWS + 1)];
        let mut ok = solve_eq(
            n, &cp, &self.lo, &self.hi, &rows, &rhs, k, hint, &mut basis, &mut x,
        );
        if ok && self.has_ineq {
            let gx: f64 = (0..n).map(|i| self.g_ineq[i] * x[i]).sum();
            let tol = feas_tol(n, &self.g_ineq, &self.lo, &self.hi);
            let side = if gx < self.h_ineq - tol {
                Some(self.h_ineq)
            } else if gx > self.h_ineq_hi + tol {
                Some(self.h_ineq_hi)
            } else {
                None
            };
            if let Some(h) = side {
                rows[k] = self.g_ineq;
                rhs[k] = h;
                ok = solve_eq(
                    n,
                    &cp,
                    &self.lo,
                    &self.hi,
                    &rows,
                    &rhs,
                    k + 1,
                    hint,
                    &mut basis,
                    &mut x,
                );
                ineq_active = true;
            }
        }
        if !ok {
            let mut lo = [0.0; MAX_CABLES];
            lo[..n].copy_from_slice(&self.lo[..n]);
            return LpSolution {
                status: LpStatus::Infeasible,
                x: lo,
                objective: f64::NAN,
                ineq_active: false,
                basis,
            };
        }
        let objective = (0..n).map(|i| self.c[i] * x[i]).sum();
        LpSolution {
            status: LpStatus::Optimal,
            x,
            objective,
            ineq_active,
            basis,
        }
    }
}

/// Absolute feasibility tolerance for a row: relative 1e-9 of its magnitude.
fn feas_tol(
    n: usize,
    row: &[f64; MAX_CABLES],
    lo: &[f64; MAX_CABLES],
    hi: &[f64; MAX_CABLES],
) -> f64 {
    let mut s = 0.0;
    for i in 0..n {
        s += row[i].abs() * lo[i].abs().max(hi[i].abs());
    }
    1e-9 * s.max(1e-9)
}

/// Equality-constrained box LP with `k` rows; writes the optimum into `x`.
#[allow(clippy::too_many_arguments)]
fn solve_eq(
    n: usize,
    c: &[f64; MAX_CABLES],
    lo: &[f64; MAX_CABLES],
    hi: &[f64; MAX_CABLES],
    rows: &[[f64; MAX_CABLES]; MAX_ROWS + 1],
    rhs: &[f64; MAX_ROWS + 1],
    k: usize,
    hint: &[usize],
    basis: &mut Basis,
    x: &mut [f64; MAX_CABLES],
) -> bool {
    basis.len = 0;
    for i in 0..n {
        if lo[i] > hi[i] {
            return false;
        }
    }
    match k {
        0 => {
            for i in 0..n {
                x[i] = if c[i] > 0.0 { hi[i] } else { lo[i] };
            }
            true
        }
        1 => crate::knapsack::knapsack(n, c, lo, hi, &rows[0], rhs[0], x),
        _ => crate::basis_enum::enumerate(n, c, lo, hi, rows, rhs, k, hint, basis, x),
    }
}

//! The small box LPs of chapter 4, solved by the workspace's one exact LP engine
//! ([`cdpr_model::lp::BoundedSimplex`], a bounded-variable primal simplex).
//!
//! Problem (all tensions in N):
//!
//! ```text
//! maximise    c^T tau
//! subject to  A tau = b              (k_eq <= MAX_ROWS = MAX_DOF rows)
//!             h <= g^T tau <= h_hi   (at most one range row; h_hi may be +inf)
//!             lo <= tau <= hi        (per-variable box)
//! ```
//!
//! This is the connecting-path LP (4.2) / (4.7), the WEC along a direction
//! (force constrained to a line: `dof - 1` equalities) and the static tension
//! distribution (`dof` equalities). [`BoxLp`] only holds the problem in
//! fixed-size arrays; [`BoxLp::solve_with`] hands it to the engine (no
//! allocation) and [`crate::reference::clarabel_solve`] to the interior-point
//! oracle.
//!
//! The engine itself takes the closed form of one equality row (the planar line-WEC LP; the
//! spatial point-mass connecting-path LP when its relaxed optimum meets the range row) and,
//! when the workspace passed to [`BoxLp::solve_with`] has its warm start enabled (the
//! planner's workspaces do, one per recurring LP of a cycle), starts phase 2 from the
//! previous cycle's basis.
//!
//! One case is settled before the engine is called: without equality rows, the
//! box optimum (every variable at the bound the sign of its cost selects) solves
//! the problem whenever it satisfies the range row, as it is optimal for a
//! relaxation and feasible. (The planar point-mass connecting path and the
//! fallback braking LP are of this kind; otherwise the engine solves.)

use crate::MAX_CABLES;
use crate::error::RecoveryError;
use cdpr_model::lp::{BoundedSimplex, LpMatrix, LpProblem, Objective, RangeRow};

pub use cdpr_model::lp::{LpStatus, MAX_ROWS};

/// A box LP with up to [`MAX_ROWS`] equalities and one range row, stored in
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
    /// Whether the range row `h <= g^T tau <= h_hi` is present.
    pub has_ineq: bool,
    /// Range row `g`.
    pub g_ineq: [f64; MAX_CABLES],
    /// Range row lower side `h`.
    pub h_ineq: f64,
    /// Range row upper side `h_hi` (`f64::INFINITY`: one-sided).
    pub h_ineq_hi: f64,
}

impl Default for BoxLp {
    fn default() -> Self {
        Self::with_vars(0)
    }
}

impl BoxLp {
    /// Empty problem with `n` variables (clamped to `MAX_CABLES`), no rows.
    #[must_use]
    pub fn with_vars(n: usize) -> Self {
        // one literal, written in place (a struct update from `Self::default()` copied the
        // whole ~1 kB problem on the per-cycle path)
        Self {
            n: n.min(MAX_CABLES),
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
        }
    }
}

/// Result of [`BoxLp::solve`].
#[derive(Debug, Clone, Copy)]
pub struct LpSolution {
    /// Status of the solve (an outcome, not an error).
    pub status: LpStatus,
    /// Optimal variables (first `n` entries; the lower bounds when not optimal).
    pub x: [f64; MAX_CABLES],
    /// Objective `c^T x` (NaN when not optimal).
    pub objective: f64,
    /// Whether a side of the range row is active (within `1e-9` relative) at `x`.
    pub ineq_active: bool,
}

impl BoxLp {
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

    /// Solves with a fresh engine workspace (about 2.5 kB on the stack). See
    /// [`Self::solve_with`].
    ///
    /// # Errors
    /// As [`Self::solve_with`].
    pub fn solve(&self) -> Result<LpSolution, RecoveryError> {
        self.solve_with(&mut BoundedSimplex::new())
    }

    /// Solves with the engine workspace `engine` (reused across calls). An
    /// empty box (`lo > hi` for a variable) is [`LpStatus::Infeasible`]. Does not
    /// allocate.
    ///
    /// # Errors
    /// [`RecoveryError::Model`] for malformed data: `n > MAX_CABLES`, `k_eq > MAX_ROWS`,
    /// non-finite coefficients, bounds or right-hand sides, a NaN or inverted range row.
    pub fn solve_with(&self, engine: &mut BoundedSimplex) -> Result<LpSolution, RecoveryError> {
        let (n, k) = (self.n, self.k_eq);
        if n > MAX_CABLES || k > MAX_ROWS {
            return Err(RecoveryError::Model(cdpr_model::ModelError::OutOfRange {
                input: "BoxLp",
                rule: "n <= MAX_CABLES variables and k_eq <= MAX_ROWS rows",
            }));
        }
        let mut sol = LpSolution {
            status: LpStatus::Infeasible,
            x: [0.0; MAX_CABLES],
            objective: f64::NAN,
            ineq_active: false,
        };
        sol.x[..n].copy_from_slice(&self.lo[..n]);
        if self.lo[..n].iter().zip(&self.hi[..n]).any(|(l, h)| l > h) {
            return Ok(sol); // empty box
        }
        let problem = LpProblem {
            a: LpMatrix::row_major(self.a_eq.as_flattened(), k, n, MAX_CABLES)?,
            b: &self.b_eq[..k],
            lo: &self.lo[..n],
            hi: &self.hi[..n],
            objective: if self.c[..n].iter().all(|c| *c == 0.0) {
                Objective::Feasibility // every feasible point is optimal
            } else {
                Objective::Maximize(&self.c[..n])
            },
            range: self.has_ineq.then_some(RangeRow {
                g: &self.g_ineq[..n],
                lo: self.h_ineq,
                hi: self.h_ineq_hi,
            }),
        };
        let mut x = [0.0; MAX_CABLES];
        // (read only with a range row)
        let tol = if self.has_ineq {
            self.range_tolerance()
        } else {
            0.0
        };
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if k == 0
            && finite(&self.c[..n])
            && finite(&self.lo[..n])
            && finite(&self.hi[..n])
            && (!self.has_ineq || (finite(&self.g_ineq[..n]) && !self.h_ineq.is_nan()))
        {
            for i in 0..n {
                x[i] = if self.c[i] > 0.0 {
                    self.hi[i]
                } else {
                    self.lo[i]
                };
            }
            let gx: f64 = (0..n).map(|i| self.g_ineq[i] * x[i]).sum();
            if !self.has_ineq || (gx >= self.h_ineq - tol && gx <= self.h_ineq_hi + tol) {
                return Ok(LpSolution {
                    status: LpStatus::Optimal,
                    x,
                    objective: (0..n).map(|i| self.c[i] * x[i]).sum(),
                    ineq_active: self.has_ineq
                        && (gx - self.h_ineq < tol || self.h_ineq_hi - gx < tol),
                });
            }
        }
        let r = engine.solve(&problem, &mut x[..n])?;
        if r.status != LpStatus::Optimal {
            sol.status = r.status;
            return Ok(sol);
        }
        Ok(LpSolution {
            status: LpStatus::Optimal,
            x,
            objective: (0..n).map(|i| self.c[i] * x[i]).sum(),
            ineq_active: self.has_ineq
                && (r.range_value - self.h_ineq < tol || self.h_ineq_hi - r.range_value < tol),
        })
    }

    /// Absolute tolerance of the range row: `1e-9 sum_i |g_i| max(|lo_i|, |hi_i|)`.
    fn range_tolerance(&self) -> f64 {
        let s: f64 = (0..self.n)
            .map(|i| self.g_ineq[i].abs() * self.lo[i].abs().max(self.hi[i].abs()))
            .sum();
        1e-9 * s.max(1e-9)
    }
}

//! The workspace's one small exact LP engine: a dense bounded-variable primal simplex (two
//! phases, Bland's rule) for the box LPs of a cable robot.
//!
//! # Problem
//!
//! ```text
//! minimise or maximise   c^T x                 (or only find a feasible x)
//! subject to             A x = b               (p <= MAX_ROWS = MAX_DOF equality rows)
//!                        h_lo <= g^T x <= h_hi (optional: at most one range row)
//!                        lo <= x <= hi         (q <= MAX_VARS = MAX_CABLES + 1 variables,
//!                                               finite bounds)
//! ```
//!
//! The variables are typically the cable tensions (N), plus at most one extra variable such
//! as the line parameter lambda of the wrench exertion capability LP (3.2). The range row may
//! be one-sided (`h_lo = -inf` or `h_hi = +inf`); it is added internally as a slack variable
//! `s = g^T x` boxed by `[h_lo, h_hi]` intersected with the range `g^T x` takes on the box.
//!
//! Uses: the tension distribution fallback ([`crate::tension`]), the WEC LP of a flat
//! zonotope and the face feasibility problems of the `wec-zonotope` crate, the box LPs of the
//! linear recovery planner.
//!
//! # Method
//!
//! Phase 1 minimises the sum of one artificial variable per row (started with every
//! structural variable at its lower bound), phase 2 the objective. Bounded variables are
//! handled by the bound-flipping ratio test, so the basis has one column per row. Bland's rule
//! (smallest improving index enters, smallest basic index leaves among ties) rules out
//! cycling; an iteration limit (`MAX_ITER`, never reached in the tests) still guards the loop.
//! The basic values are recomputed from `B^-1` after each phase to remove drift. Tolerances are
//! relative: feasibility `1e-10` times the largest of `|b|` and `|A_ij| max(|lo_j|, |hi_j|)`,
//! reduced costs `1e-11 |c|_inf`, pivots `1e-11` times the column's largest entry.
//!
//! Two faster paths give the same status and objective (the returned point may be another
//! optimal one when the optimum is not unique; [`LpSolution::method`] tells which path ran):
//!
//! - **One equality row** (`p = 1`): the closed form of the fractional knapsack, no tableau.
//!   With `u_j = a_j x_j` the problem is `min sum (c_j / a_j) u_j` s.t. `sum u_j = b`: every
//!   `u_j` starts at the low end of its interval and they are raised in increasing order of
//!   `c_j / a_j` (insertion sort, `O(q^2)` worst case for `q <= 13`, no allocation) until the
//!   row holds; infeasible when `b` is outside `[sum u_lo, sum u_hi]` by more than the
//!   simplex's feasibility tolerance. With a range row, the closed form solves the relaxation
//!   without it: an infeasible relaxation means an infeasible problem, a relaxed optimum that
//!   satisfies the range row is optimal; otherwise the simplex solves.
//! - **No equality row, one range row** (`p = 0`): the range row with its slack,
//!   `g^T x - s = 0` with `s` boxed as in the simplex, is one equality row over `q + 1`
//!   variables: the same closed form solves it exactly.
//! - **Warm start** (opt-in, [`BoundedSimplex::set_warm_start`]): the optimal basis of the
//!   previous simplex solve of the same size is factored into the tableau; when it is
//!   non-singular and its basic values are within their bounds for the new data, phase 2
//!   starts from it (phase 1 skipped), else the solve starts cold.
//!
//! Outcomes (optimal, infeasible, iteration limit) are [`LpStatus`] values; only malformed
//! input (sizes beyond the capacities, mismatched lengths, non-finite data, `lo > hi`) is a
//! [`ModelError`]. Everything lives in fixed-size arrays inside [`BoundedSimplex`]: a solve
//! never allocates, locks or panics.
//!
//! ```
//! use cdpr_model::lp::{BoundedSimplex, LpMatrix, LpProblem, LpStatus, Objective};
//! // maximise x0 + 2 x1 s.t. x0 + x1 + x2 = 3, x in [0, 2]^3  ->  x = (1, 2, 0), objective 5
//! let a = [1.0, 1.0, 1.0]; // one row, column-major = row-major
//! let problem = LpProblem {
//!     a: LpMatrix::column_major(&a, 1, 3)?,
//!     b: &[3.0],
//!     lo: &[0.0; 3],
//!     hi: &[2.0; 3],
//!     objective: Objective::Maximize(&[1.0, 2.0, 0.0]),
//!     range: None,
//! };
//! let mut lp = BoundedSimplex::new();
//! let mut x = [0.0; 3];
//! let sol = lp.solve(&problem, &mut x)?;
//! assert_eq!(sol.status, LpStatus::Optimal);
//! assert!((sol.objective - 5.0).abs() < 1e-12);
//! assert!((x[0] - 1.0).abs() < 1e-12 && (x[1] - 2.0).abs() < 1e-12 && x[2].abs() < 1e-12);
//! # Ok::<(), cdpr_model::ModelError>(())
//! ```

use crate::error::ModelError;
use crate::{MAX_CABLES, MAX_DOF};

/// Maximum number of equality rows `A x = b` (one per degree of freedom).
pub const MAX_ROWS: usize = MAX_DOF;
/// Maximum number of variables (every cable plus one extra variable, e.g. a line parameter).
pub const MAX_VARS: usize = MAX_CABLES + 1;
/// Tableau rows: the equality rows and the range row.
const T_ROWS: usize = MAX_ROWS + 1;
/// Tableau columns: the variables, the range slack and one artificial per tableau row.
const T_COLS: usize = MAX_VARS + 1 + T_ROWS;
/// Simplex iterations allowed per phase.
const MAX_ITER: usize = 500;

/// Outcome of [`BoundedSimplex::solve`] (a status, not an error).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum LpStatus {
    /// An optimal point (for [`Objective::Feasibility`]: a feasible point) was found.
    Optimal,
    /// No point satisfies the constraints (the phase-1 optimum is above the feasibility
    /// tolerance, or the range row cannot be met on the box).
    Infeasible,
    /// The iteration limit was hit (not observed with Bland's rule; treat as unsolved).
    IterationLimit,
}

/// The objective of an [`LpProblem`] (coefficients: one per variable).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Objective<'a> {
    /// Find any feasible point (phase 1 only).
    Feasibility,
    /// Minimise `c^T x`.
    Minimize(&'a [f64]),
    /// Maximise `c^T x`.
    Maximize(&'a [f64]),
}

/// A read-only dense matrix view with arbitrary strides: entry `(r, j)` is
/// `data[r * row_stride + j * col_stride]`. Build it with [`LpMatrix::column_major`] (e.g. a
/// structure matrix from [`crate::kinematics::Kinematics::structure_slice`]) or
/// [`LpMatrix::row_major`] (e.g. `rows.as_flattened()` of a `[[f64; MAX_CABLES]; MAX_DOF]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LpMatrix<'a> {
    data: &'a [f64],
    rows: usize,
    cols: usize,
    row_stride: usize,
    col_stride: usize,
}

impl<'a> LpMatrix<'a> {
    /// A `rows x cols` column-major matrix: entry `(r, j)` at `data[j * rows + r]`.
    ///
    /// # Errors
    /// [`ModelError::SizeMismatch`] when `data` is shorter than `rows * cols`.
    pub fn column_major(data: &'a [f64], rows: usize, cols: usize) -> Result<Self, ModelError> {
        Self::strided(data, rows, cols, 1, rows)
    }

    /// A `rows x cols` row-major matrix whose rows start `row_stride >= cols` entries apart:
    /// entry `(r, j)` at `data[r * row_stride + j]`.
    ///
    /// # Errors
    /// [`ModelError::OutOfRange`] when `row_stride < cols`, [`ModelError::SizeMismatch`] when
    /// `data` does not reach the last entry.
    pub fn row_major(
        data: &'a [f64],
        rows: usize,
        cols: usize,
        row_stride: usize,
    ) -> Result<Self, ModelError> {
        if row_stride < cols {
            return Err(ModelError::OutOfRange {
                input: "row_stride",
                rule: "a row-major LP matrix needs row_stride >= cols",
            });
        }
        Self::strided(data, rows, cols, row_stride, 1)
    }

    fn strided(
        data: &'a [f64],
        rows: usize,
        cols: usize,
        row_stride: usize,
        col_stride: usize,
    ) -> Result<Self, ModelError> {
        let needed = if rows == 0 || cols == 0 {
            0
        } else {
            (rows - 1) * row_stride + (cols - 1) * col_stride + 1
        };
        if data.len() < needed {
            return Err(ModelError::SizeMismatch {
                input: "a",
                found: data.len(),
                required: needed,
            });
        }
        Ok(Self {
            data,
            rows,
            cols,
            row_stride,
            col_stride,
        })
    }

    /// Number of rows.
    #[must_use]
    pub fn nrows(&self) -> usize {
        self.rows
    }

    /// Number of columns.
    #[must_use]
    pub fn ncols(&self) -> usize {
        self.cols
    }

    /// Entry `(r, j)` (0 outside the matrix).
    #[inline]
    #[must_use]
    pub fn get(&self, r: usize, j: usize) -> f64 {
        if r >= self.rows || j >= self.cols {
            return 0.0;
        }
        self.data
            .get(r * self.row_stride + j * self.col_stride)
            .copied()
            .unwrap_or(0.0)
    }
}

/// The optional range row `h_lo <= g^T x <= h_hi` of an [`LpProblem`]. One side may be
/// infinite (`h_lo = -inf` or `h_hi = +inf`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RangeRow<'a> {
    /// Row coefficients `g` (one per variable).
    pub g: &'a [f64],
    /// Lower side `h_lo` (may be `-inf`).
    pub lo: f64,
    /// Upper side `h_hi` (may be `+inf`).
    pub hi: f64,
}

/// A box LP (see the module docs): `a` is `p x q` with `p = b.len() <= MAX_ROWS` and
/// `q = lo.len() <= MAX_VARS`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LpProblem<'a> {
    /// Equality matrix `A` (p x q).
    pub a: LpMatrix<'a>,
    /// Equality right-hand side `b` (p).
    pub b: &'a [f64],
    /// Lower variable bounds (q, finite).
    pub lo: &'a [f64],
    /// Upper variable bounds (q, finite, `lo <= hi`).
    pub hi: &'a [f64],
    /// Objective.
    pub objective: Objective<'a>,
    /// Optional range row.
    pub range: Option<RangeRow<'a>>,
}

/// Which path of [`BoundedSimplex::solve`] produced an [`LpSolution`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum LpMethod {
    /// The closed form of one equality row (fractional knapsack), possibly with the range row
    /// satisfied by the relaxed optimum or ruled out by its infeasibility, or of the range row
    /// alone (no equality row); no simplex pivot.
    OneRow,
    /// The two-phase simplex from the artificial basis.
    Cold,
    /// Phase 2 of the simplex from the previous solve's basis (see
    /// [`BoundedSimplex::set_warm_start`]).
    Warm,
}

/// Result of [`BoundedSimplex::solve`]; the variables are written to the caller's buffer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LpSolution {
    /// Outcome.
    pub status: LpStatus,
    /// `c^T x` of the returned x with the caller's `c` (0 for [`Objective::Feasibility`]).
    pub objective: f64,
    /// `g^T x` of the returned x when a range row is present (0 otherwise).
    pub range_value: f64,
    /// Simplex iterations of both phases.
    pub iterations: usize,
    /// The path that solved the problem.
    pub method: LpMethod,
}

/// Preallocated simplex workspace (fixed-size arrays, about 2.5 kB). Create once, solve many
/// problems; [`BoundedSimplex::solve`] does not allocate.
#[derive(Debug, Clone)]
pub struct BoundedSimplex {
    /// Original constraint rows (equality rows, then the range row with `-1` on its slack).
    a: [[f64; MAX_VARS + 1]; T_ROWS],
    rhs: [f64; T_ROWS],
    t: [[f64; T_COLS]; T_ROWS],
    lo: [f64; T_COLS],
    hi: [f64; T_COLS],
    c: [f64; T_COLS],
    x: [f64; T_COLS],
    dred: [f64; T_COLS],
    sgn: [f64; T_ROWS],
    basis: [usize; T_ROWS],
    basic: [bool; T_COLS],
    iterations: usize,
    /// Path of the current solve.
    method: LpMethod,
    /// Whether a solve may start phase 2 from the stored basis.
    warm: bool,
    /// Tableau size `(rows, columns without artificials)` of the stored basis, if any.
    warm_shape: Option<(usize, usize)>,
    /// Stored basis: one structural (or range slack) column per tableau row.
    warm_basis: [usize; T_ROWS],
    /// Stored non-basic positions: `true` at the upper bound.
    warm_at_hi: [bool; MAX_VARS + 1],
}

impl Default for BoundedSimplex {
    fn default() -> Self {
        Self::new()
    }
}

impl BoundedSimplex {
    /// An empty workspace.
    #[must_use]
    pub const fn new() -> Self {
        Self {
            a: [[0.0; MAX_VARS + 1]; T_ROWS],
            rhs: [0.0; T_ROWS],
            t: [[0.0; T_COLS]; T_ROWS],
            lo: [0.0; T_COLS],
            hi: [0.0; T_COLS],
            c: [0.0; T_COLS],
            x: [0.0; T_COLS],
            dred: [0.0; T_COLS],
            sgn: [1.0; T_ROWS],
            basis: [0; T_ROWS],
            basic: [false; T_COLS],
            iterations: 0,
            method: LpMethod::Cold,
            warm: false,
            warm_shape: None,
            warm_basis: [0; T_ROWS],
            warm_at_hi: [false; MAX_VARS + 1],
        }
    }

    /// Enables (or disables) the warm start: each simplex solve first tries the optimal basis
    /// of the previous simplex solve of the same size (rows, variables, range row present or
    /// not), and starts phase 2 from it when it is non-singular and primal feasible for the
    /// new data; otherwise it starts cold. Results (status, objective) are those of a cold
    /// solve; among several optimal points another one may be returned. Off by default. Use
    /// one workspace per recurring problem (e.g. per LP of a control cycle) for the hint to
    /// fit.
    pub fn set_warm_start(&mut self, on: bool) {
        self.warm = on;
        self.warm_shape = None;
    }

    /// Whether the warm start is enabled.
    #[must_use]
    pub fn warm_start(&self) -> bool {
        self.warm
    }

    /// Forgets the stored basis (the next solve starts cold).
    pub fn clear_basis(&mut self) {
        self.warm_shape = None;
    }

    /// Solves `problem`, writing the q variables into `x_out`. When the status is not
    /// [`LpStatus::Optimal`], `x_out` holds the last iterate clamped to the bounds (not a
    /// solution). Does not allocate.
    ///
    /// # Errors
    /// [`ModelError`] for malformed input: more than [`MAX_ROWS`] rows or [`MAX_VARS`]
    /// variables, lengths of `b`, `lo`, `hi`, the objective, `g` or `x_out` that do not match
    /// the matrix, non-finite `A`, `b`, bounds or coefficients, `lo > hi`, a NaN or inverted
    /// range.
    pub fn solve(
        &mut self,
        problem: &LpProblem<'_>,
        x_out: &mut [f64],
    ) -> Result<LpSolution, ModelError> {
        let (p, q) = (problem.a.nrows(), problem.a.ncols());
        validate(problem, x_out.len())?;
        let cost = match problem.objective {
            Objective::Feasibility => None,
            Objective::Minimize(c) => Some((c, 1.0)),
            Objective::Maximize(c) => Some((c, -1.0)),
        };
        // augmented rows: A, then g^T x - s = 0
        let mut qa = q;
        let mut pa = p;
        for i in 0..p {
            for j in 0..q {
                self.a[i][j] = problem.a.get(i, j);
            }
            self.rhs[i] = problem.b[i];
        }
        let (mut lo, mut hi) = ([0.0; MAX_VARS + 1], [0.0; MAX_VARS + 1]);
        lo[..q].copy_from_slice(problem.lo);
        hi[..q].copy_from_slice(problem.hi);
        let mut c = [0.0; MAX_VARS + 1];
        if let Some((cv, sign)) = cost {
            for j in 0..q {
                c[j] = sign * cv[j];
            }
        }
        if p == 1 {
            // One equality row: the closed form, exact without a range row. With one, the
            // relaxed optimum solves the problem when it satisfies the range row, and the
            // relaxation's infeasibility is the problem's; otherwise the simplex solves.
            self.iterations = 0;
            let status = self.one_row(q, &lo[..q], &hi[..q], cost.map(|_| &c[..q]));
            match &problem.range {
                None => {
                    self.method = LpMethod::OneRow;
                    return Ok(self.finish(problem, status, x_out));
                }
                Some(r) => {
                    if status != LpStatus::Optimal {
                        self.method = LpMethod::OneRow;
                        return Ok(self.finish(problem, status, x_out));
                    }
                    let (mut gx, mut gs) = (0.0, 0.0_f64);
                    for j in 0..q {
                        gx += r.g[j] * self.x[j];
                        gs = gs.max((r.g[j] * self.x[j]).abs());
                    }
                    let tol = 1e-12 * gs.max(1.0);
                    if gx >= r.lo - tol && gx <= r.hi + tol {
                        self.method = LpMethod::OneRow;
                        return Ok(self.finish(problem, status, x_out));
                    }
                }
            }
        }
        if let Some(r) = &problem.range {
            let Some((slo, shi)) = range_slack_bounds(r, &lo[..q], &hi[..q]) else {
                self.iterations = 0;
                self.method = LpMethod::OneRow;
                self.x[..q].copy_from_slice(problem.lo);
                return Ok(self.finish(problem, LpStatus::Infeasible, x_out));
            };
            // augmented row g^T x - s = 0, the slack s boxed by [slo, shi]
            for j in 0..q {
                self.a[p][j] = r.g[j];
            }
            for i in 0..p {
                self.a[i][q] = 0.0;
            }
            self.a[p][q] = -1.0;
            self.rhs[p] = 0.0;
            lo[q] = slo;
            hi[q] = shi;
            qa = q + 1;
            pa = p + 1;
            if p == 0 {
                // No equality row: the augmented row is the only one, and the closed form of
                // one row solves the problem exactly (the slack has cost 0).
                self.iterations = 0;
                self.method = LpMethod::OneRow;
                let status = self.one_row(qa, &lo[..qa], &hi[..qa], cost.map(|_| &c[..qa]));
                return Ok(self.finish(problem, status, x_out));
            }
        }
        let status = self.run(pa, qa, &lo[..qa], &hi[..qa], cost.map(|_| &c[..qa]));
        Ok(self.finish(problem, status, x_out))
    }

    /// Writes the clamped variables and the solution summary.
    fn finish(
        &mut self,
        problem: &LpProblem<'_>,
        status: LpStatus,
        x_out: &mut [f64],
    ) -> LpSolution {
        let q = problem.a.ncols();
        for j in 0..q {
            x_out[j] = self.x[j].clamp(problem.lo[j], problem.hi[j]);
        }
        let objective = match problem.objective {
            Objective::Feasibility => 0.0,
            Objective::Minimize(c) | Objective::Maximize(c) => {
                (0..q).map(|j| c[j] * x_out[j]).sum()
            }
        };
        let range_value = problem
            .range
            .map_or(0.0, |r| (0..q).map(|j| r.g[j] * x_out[j]).sum());
        LpSolution {
            status,
            objective,
            range_value,
            iterations: self.iterations,
            method: self.method,
        }
    }

    /// Two-phase simplex on the augmented rows `self.a` (p x q) with `self.rhs`, bounds
    /// `lo`, `hi` (finite) and a minimised cost (phase 1 only when `None`).
    fn run(
        &mut self,
        p: usize,
        q: usize,
        lo: &[f64],
        hi: &[f64],
        cost: Option<&[f64]>,
    ) -> LpStatus {
        self.iterations = 0;
        let mut scale = 1.0_f64;
        for i in 0..p {
            scale = scale.max(self.rhs[i].abs());
        }
        for j in 0..q {
            let bound = lo[j].abs().max(hi[j].abs());
            for i in 0..p {
                scale = scale.max(self.a[i][j].abs() * bound);
            }
        }
        let feas_tol = 1e-10 * scale;
        if self.warm && self.warm_shape == Some((p, q)) {
            if let Some(status) = self.run_warm(p, q, lo, hi, cost) {
                self.method = LpMethod::Warm;
                self.save_basis(p, q, status);
                return status;
            }
            self.iterations = 0;
        }
        self.method = LpMethod::Cold;
        let status = self.run_cold(p, q, lo, hi, cost, feas_tol);
        self.save_basis(p, q, status);
        status
    }

    /// Stores the optimal basis for the next warm start. A solve that did not end optimal
    /// keeps the stored one (for the next, perhaps feasible, data); an optimal basis with an
    /// artificial column (a redundant row) is not stored.
    fn save_basis(&mut self, p: usize, q: usize, status: LpStatus) {
        if !self.warm || status != LpStatus::Optimal {
            return;
        }
        self.warm_shape = None;
        if self.basis[..p].iter().any(|&b| b >= q) {
            return;
        }
        self.warm_basis[..p].copy_from_slice(&self.basis[..p]);
        for j in 0..q {
            self.warm_at_hi[j] =
                !self.basic[j] && self.x[j] >= self.hi[j] && self.hi[j] > self.lo[j];
        }
        self.warm_shape = Some((p, q));
    }

    /// Phase 2 from the stored basis: the basis matrix is factored into the tableau
    /// (Gauss-Jordan, largest pivot), the non-basic variables are put at their stored bounds
    /// and the basic values computed; `None` (start cold) when the basis is singular for the
    /// new data or its basic values leave their bounds.
    fn run_warm(
        &mut self,
        p: usize,
        q: usize,
        lo: &[f64],
        hi: &[f64],
        cost: Option<&[f64]>,
    ) -> Option<LpStatus> {
        let ncol = q + p;
        for j in 0..q {
            self.lo[j] = lo[j];
            self.hi[j] = hi[j];
            self.x[j] = if self.warm_at_hi[j] { hi[j] } else { lo[j] };
            self.basic[j] = false;
        }
        for i in 0..p {
            self.sgn[i] = 1.0;
            for j in 0..q {
                self.t[i][j] = self.a[i][j];
            }
            for k in 0..p {
                self.t[i][q + k] = if i == k { 1.0 } else { 0.0 };
            }
            let art = q + i;
            self.lo[art] = 0.0;
            self.hi[art] = 0.0;
            self.x[art] = 0.0;
            self.basic[art] = false;
        }
        // factor: row i of the tableau gets the basic column warm_basis[k] of the largest pivot
        let mut assigned = [false; T_ROWS];
        for k in 0..p {
            let j = self.warm_basis[k];
            let mut colmax = 0.0_f64;
            for i in 0..p {
                colmax = colmax.max(self.a[i][j].abs());
            }
            let mut best: Option<(usize, f64)> = None;
            for (i, done) in assigned.iter().enumerate().take(p) {
                let v = self.t[i][j].abs();
                if !*done && best.is_none_or(|(_, m)| v > m) {
                    best = Some((i, v));
                }
            }
            let (r, v) = best?;
            if v <= 1e-9 * colmax.max(1e-300) {
                return None;
            }
            assigned[r] = true;
            self.basis[r] = j;
            self.basic[j] = true;
            self.pivot(p, ncol, r, j);
        }
        self.refresh(p, q);
        for i in 0..p {
            let b = self.basis[i];
            let tol = 1e-9 * (1.0 + self.lo[b].abs().max(self.hi[b].abs()));
            if !(self.x[b] >= self.lo[b] - tol && self.x[b] <= self.hi[b] + tol) {
                return None;
            }
        }
        if let Some(cost) = cost {
            for j in 0..ncol {
                self.c[j] = if j < q { cost[j] } else { 0.0 };
            }
            if self.iterate(p, ncol, q) == LpStatus::IterationLimit {
                return Some(LpStatus::IterationLimit);
            }
            self.refresh(p, q);
        }
        Some(LpStatus::Optimal)
    }

    /// The two-phase simplex from the artificial basis (every structural variable at its
    /// lower bound).
    fn run_cold(
        &mut self,
        p: usize,
        q: usize,
        lo: &[f64],
        hi: &[f64],
        cost: Option<&[f64]>,
        feas_tol: f64,
    ) -> LpStatus {
        let ncol = q + p;
        for j in 0..q {
            self.lo[j] = lo[j];
            self.hi[j] = hi[j];
            self.x[j] = lo[j];
            self.basic[j] = false;
        }
        for i in 0..p {
            let mut r = self.rhs[i];
            for j in 0..q {
                r -= self.a[i][j] * lo[j];
            }
            self.sgn[i] = if r < 0.0 { -1.0 } else { 1.0 };
            for j in 0..q {
                self.t[i][j] = self.sgn[i] * self.a[i][j];
            }
            for k in 0..p {
                self.t[i][q + k] = if i == k { 1.0 } else { 0.0 };
            }
            let art = q + i;
            self.lo[art] = 0.0;
            self.hi[art] = f64::INFINITY;
            self.x[art] = r.abs();
            self.basic[art] = true;
            self.basis[i] = art;
        }
        // Phase 1: minimise the sum of artificials.
        for j in 0..ncol {
            self.c[j] = if j >= q { 1.0 } else { 0.0 };
        }
        if self.iterate(p, ncol, q) == LpStatus::IterationLimit {
            return LpStatus::IterationLimit;
        }
        self.refresh(p, q);
        let infeas: f64 = (0..p).map(|i| self.x[q + i]).sum();
        if infeas > feas_tol {
            return LpStatus::Infeasible;
        }
        for k in 0..p {
            self.hi[q + k] = 0.0;
        }
        if let Some(cost) = cost {
            for j in 0..ncol {
                self.c[j] = if j < q { cost[j] } else { 0.0 };
            }
            if self.iterate(p, ncol, q) == LpStatus::IterationLimit {
                return LpStatus::IterationLimit;
            }
            self.refresh(p, q);
        }
        LpStatus::Optimal
    }

    /// The closed form of one equality row `a^T x = b` (`self.a[0]`, `self.rhs[0]`) on the
    /// box, minimising `cost` (any feasible point when `None`): with `u_j = a_j x_j` the
    /// problem is `min sum (c_j / a_j) u_j` s.t. `sum u_j = b`, `u_j` in its interval, solved
    /// by starting every `u_j` at its lower end and raising them in increasing order of the
    /// ratio `c_j / a_j` (fractional knapsack; insertion sort, ties by index). Variables with
    /// `a_j = 0` sit at the bound their cost selects (the lower one for a zero cost). The
    /// feasibility tolerance is the simplex's. Writes `self.x[..q]`.
    fn one_row(&mut self, q: usize, lo: &[f64], hi: &[f64], cost: Option<&[f64]>) -> LpStatus {
        let mut scale = self.rhs[0].abs().max(1.0);
        for j in 0..q {
            scale = scale.max(self.a[0][j].abs() * lo[j].abs().max(hi[j].abs()));
        }
        let feas_tol = 1e-10 * scale;
        let mut order = [0_usize; MAX_VARS + 1];
        let mut ratio = [0.0_f64; MAX_VARS + 1];
        let mut n = 0;
        let (mut u_lo, mut u_hi) = (0.0, 0.0);
        for j in 0..q {
            let a = self.a[0][j];
            let cj = cost.map_or(0.0, |c| c[j]);
            if a == 0.0 {
                self.x[j] = if cj < 0.0 { hi[j] } else { lo[j] };
                continue;
            }
            // start at the end of the interval of u_j = a x_j that is lowest
            self.x[j] = if a > 0.0 { lo[j] } else { hi[j] };
            u_lo += a * self.x[j];
            u_hi += a * if a > 0.0 { hi[j] } else { lo[j] };
            let k = cj / a;
            // insertion sort by ratio, ties by index (stable)
            let mut pos = n;
            while pos > 0 && ratio[pos - 1] > k {
                ratio[pos] = ratio[pos - 1];
                order[pos] = order[pos - 1];
                pos -= 1;
            }
            ratio[pos] = k;
            order[pos] = j;
            n += 1;
        }
        let mut need = self.rhs[0] - u_lo;
        if need < -feas_tol || self.rhs[0] - u_hi > feas_tol {
            return LpStatus::Infeasible;
        }
        for &j in &order[..n] {
            if need <= 0.0 {
                break;
            }
            let a = self.a[0][j];
            let width = a.abs() * (hi[j] - lo[j]);
            if width <= need {
                self.x[j] = if a > 0.0 { hi[j] } else { lo[j] };
                need -= width;
            } else {
                self.x[j] = (self.x[j] + need / a).clamp(lo[j], hi[j]);
                need = 0.0;
            }
        }
        LpStatus::Optimal
    }

    /// Recomputes basic values from `B^-1` (stored in the artificial columns) to remove drift.
    fn refresh(&mut self, p: usize, q: usize) {
        let mut rhs = [0.0; T_ROWS];
        for (k, r) in rhs.iter_mut().enumerate().take(p) {
            let mut v = self.rhs[k];
            for j in 0..q {
                if !self.basic[j] {
                    v -= self.a[k][j] * self.x[j];
                }
            }
            *r = self.sgn[k] * v;
            // non-basic artificials sit at 0 and contribute nothing
        }
        for i in 0..p {
            let mut v = 0.0;
            for (k, r) in rhs.iter().enumerate().take(p) {
                v += self.t[i][q + k] * r;
            }
            self.x[self.basis[i]] = v;
        }
    }

    fn iterate(&mut self, p: usize, ncol: usize, q: usize) -> LpStatus {
        let mut cscale = 0.0_f64;
        for j in 0..ncol {
            cscale = cscale.max(self.c[j].abs());
        }
        let d_tol = 1e-11 * cscale.max(1e-300);
        for j in 0..ncol {
            let mut d = self.c[j];
            for i in 0..p {
                d -= self.c[self.basis[i]] * self.t[i][j];
            }
            self.dred[j] = d;
        }
        for _ in 0..MAX_ITER {
            // Bland: smallest improving non-basic index.
            let mut enter = None;
            for j in 0..ncol {
                if self.basic[j] || self.hi[j] <= self.lo[j] {
                    continue;
                }
                let at_lo = self.x[j] <= self.lo[j];
                if (at_lo && self.dred[j] < -d_tol) || (!at_lo && self.dred[j] > d_tol) {
                    enter = Some((j, if at_lo { 1.0 } else { -1.0 }));
                    break;
                }
            }
            let Some((j, s)) = enter else {
                return LpStatus::Optimal;
            };
            self.iterations += 1;
            let mut colmax = 0.0_f64;
            for i in 0..p {
                colmax = colmax.max(self.t[i][j].abs());
            }
            let piv_tol = 1e-11 * colmax.max(1e-300);
            let mut theta = self.hi[j] - self.lo[j];
            let mut leave: Option<usize> = None;
            for i in 0..p {
                let alpha = self.t[i][j] * s;
                let bv = self.basis[i];
                let ti = if alpha > piv_tol {
                    (self.x[bv] - self.lo[bv]) / alpha
                } else if alpha < -piv_tol {
                    (self.hi[bv] - self.x[bv]) / (-alpha)
                } else {
                    continue;
                };
                let ti = ti.max(0.0);
                let better = match leave {
                    _ if ti < theta * (1.0 - 1e-12) - 1e-300 => true,
                    Some(l) => ti <= theta * (1.0 + 1e-12) && bv < self.basis[l],
                    None => false,
                };
                if better {
                    theta = ti;
                    leave = Some(i);
                }
            }
            if !theta.is_finite() {
                // Cannot happen with finite structural bounds; treat as a stall.
                return LpStatus::IterationLimit;
            }
            for i in 0..p {
                let bv = self.basis[i];
                self.x[bv] -= self.t[i][j] * s * theta;
            }
            match leave {
                None => {
                    self.x[j] = if s > 0.0 { self.hi[j] } else { self.lo[j] };
                }
                Some(r) => {
                    let out = self.basis[r];
                    let alpha = self.t[r][j] * s;
                    self.x[out] = if alpha > 0.0 {
                        self.lo[out]
                    } else {
                        self.hi[out]
                    };
                    if out >= q {
                        self.hi[out] = 0.0;
                        self.x[out] = 0.0;
                    }
                    self.x[j] += s * theta;
                    self.basic[out] = false;
                    self.basic[j] = true;
                    self.basis[r] = j;
                    self.pivot(p, ncol, r, j);
                }
            }
        }
        LpStatus::IterationLimit
    }

    fn pivot(&mut self, p: usize, ncol: usize, r: usize, j: usize) {
        let inv = 1.0 / self.t[r][j];
        for k in 0..ncol {
            self.t[r][k] *= inv;
        }
        self.t[r][j] = 1.0;
        let row = self.t[r];
        for i in 0..p {
            if i == r {
                continue;
            }
            let f = self.t[i][j];
            if f != 0.0 {
                for k in 0..ncol {
                    self.t[i][k] -= f * row[k];
                }
                self.t[i][j] = 0.0;
            }
        }
        let f = self.dred[j];
        for k in 0..ncol {
            self.dred[k] -= f * row[k];
        }
        self.dred[j] = 0.0;
    }
}

/// Bounds of the range row's slack `s = g^T x`: `[h_lo, h_hi]` intersected with the interval
/// `g^T x` spans on the box `[lo, hi]`; `None` when they do not meet (beyond the feasibility
/// tolerance `1e-10` of the larger end, at least 1): the problem is infeasible. Bounds that
/// cross within the tolerance collapse to their midpoint.
fn range_slack_bounds(r: &RangeRow<'_>, lo: &[f64], hi: &[f64]) -> Option<(f64, f64)> {
    let (mut gmin, mut gmax) = (0.0, 0.0);
    for ((g, l), h) in r.g.iter().zip(lo).zip(hi) {
        let (u, v) = (g * l, g * h);
        gmin += u.min(v);
        gmax += u.max(v);
    }
    let tol = 1e-10 * f64::abs(gmin).max(f64::abs(gmax)).max(1.0);
    let (slo, shi) = (r.lo.max(gmin), r.hi.min(gmax));
    if slo > shi + tol {
        return None;
    }
    if slo > shi {
        let mid = 0.5 * (slo + shi);
        return Some((mid, mid));
    }
    Some((slo, shi))
}

/// Checks sizes, finiteness and bound order of `problem` and the output length.
fn validate(problem: &LpProblem<'_>, out_len: usize) -> Result<(), ModelError> {
    let (p, q) = (problem.a.nrows(), problem.a.ncols());
    if p > MAX_ROWS {
        return Err(ModelError::OutOfRange {
            input: "a",
            rule: "at most MAX_DOF (6) equality rows",
        });
    }
    if q > MAX_VARS {
        return Err(ModelError::OutOfRange {
            input: "a",
            rule: "at most MAX_CABLES + 1 (13) variables",
        });
    }
    let len = |input: &'static str, found: usize, required: usize| {
        if found == required {
            Ok(())
        } else {
            Err(ModelError::SizeMismatch {
                input,
                found,
                required,
            })
        }
    };
    len("b", problem.b.len(), p)?;
    len("lo", problem.lo.len(), q)?;
    len("hi", problem.hi.len(), q)?;
    len("x_out", out_len, q)?;
    let finite = |input: &'static str, v: &[f64]| {
        if v.iter().all(|x| x.is_finite()) {
            Ok(())
        } else {
            Err(ModelError::NonFinite { input })
        }
    };
    for i in 0..p {
        for j in 0..q {
            if !problem.a.get(i, j).is_finite() {
                return Err(ModelError::NonFinite { input: "a" });
            }
        }
    }
    finite("b", problem.b)?;
    finite("lo", problem.lo)?;
    finite("hi", problem.hi)?;
    if problem.lo.iter().zip(problem.hi).any(|(l, h)| l > h) {
        return Err(ModelError::OutOfRange {
            input: "lo",
            rule: "lo <= hi for every variable",
        });
    }
    if let Objective::Minimize(c) | Objective::Maximize(c) = problem.objective {
        len("c", c.len(), q)?;
        finite("c", c)?;
    }
    if let Some(r) = &problem.range {
        len("g", r.g.len(), q)?;
        finite("g", r.g)?;
        if r.lo.is_nan() || r.hi.is_nan() || r.lo > r.hi || r.lo == f64::INFINITY {
            return Err(ModelError::OutOfRange {
                input: "range",
                rule: "h_lo <= h_hi, not NaN, h_lo < +inf",
            });
        }
        if r.hi == f64::NEG_INFINITY {
            return Err(ModelError::OutOfRange {
                input: "range",
                rule: "h_hi > -inf",
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn feasibility<'a>(
        a: LpMatrix<'a>,
        b: &'a [f64],
        lo: &'a [f64],
        hi: &'a [f64],
    ) -> LpProblem<'a> {
        LpProblem {
            a,
            b,
            lo,
            hi,
            objective: Objective::Feasibility,
            range: None,
        }
    }

    #[test]
    fn infeasible_detected_and_redundant_rows_tolerated() {
        let mut s = BoundedSimplex::new();
        let mut x = [0.0; 2];
        let ones = [1.0; 4];
        // x0 + x1 = 5 with x in [0, 2]^2 is infeasible.
        let a = LpMatrix::column_major(&ones, 1, 2).unwrap();
        let r = s
            .solve(&feasibility(a, &[5.0], &[0.0; 2], &[2.0; 2]), &mut x)
            .unwrap();
        assert_eq!(r.status, LpStatus::Infeasible);
        assert!(x.iter().all(|v| (0.0..=2.0).contains(v)));
        // Two identical rows x0 + x1 = 3: feasible, redundant.
        let a = LpMatrix::column_major(&ones, 2, 2).unwrap();
        let r = s
            .solve(&feasibility(a, &[3.0, 3.0], &[0.0; 2], &[2.0; 2]), &mut x)
            .unwrap();
        assert_eq!(r.status, LpStatus::Optimal);
        assert!((x[0] + x[1] - 3.0).abs() < 1e-12);
        assert!(x.iter().all(|v| (0.0..=2.0).contains(v)));
    }

    #[test]
    fn range_row_binds_and_one_sided_ranges_work() {
        // max x0 + x1, x0 - x1 = 0, x in [0, 4]^2, x0 + x1 <= 3 (one-sided) -> x = (1.5, 1.5)
        let mut s = BoundedSimplex::new();
        let mut x = [0.0; 2];
        let a = [1.0, -1.0];
        let g = [1.0, 1.0];
        let mut problem = LpProblem {
            a: LpMatrix::row_major(&a, 1, 2, 2).unwrap(),
            b: &[0.0],
            lo: &[0.0; 2],
            hi: &[4.0; 2],
            objective: Objective::Maximize(&[1.0, 1.0]),
            range: Some(RangeRow {
                g: &g,
                lo: f64::NEG_INFINITY,
                hi: 3.0,
            }),
        };
        let r = s.solve(&problem, &mut x).unwrap();
        assert_eq!(r.status, LpStatus::Optimal);
        assert!(
            (x[0] - 1.5).abs() < 1e-12 && (x[1] - 1.5).abs() < 1e-12,
            "{x:?}"
        );
        assert!((r.objective - 3.0).abs() < 1e-12 && (r.range_value - 3.0).abs() < 1e-12);
        // minimise with 5 <= x0 + x1 (upper side open): x = (2.5, 2.5)
        problem.objective = Objective::Minimize(&[1.0, 1.0]);
        problem.range = Some(RangeRow {
            g: &g,
            lo: 5.0,
            hi: f64::INFINITY,
        });
        let r = s.solve(&problem, &mut x).unwrap();
        assert_eq!(r.status, LpStatus::Optimal);
        assert!((r.objective - 5.0).abs() < 1e-12, "{r:?}");
        // 9 <= x0 + x1 cannot be met on the box
        problem.range = Some(RangeRow {
            g: &g,
            lo: 9.0,
            hi: f64::INFINITY,
        });
        assert_eq!(
            s.solve(&problem, &mut x).unwrap().status,
            LpStatus::Infeasible
        );
    }

    #[test]
    fn malformed_input_is_a_typed_error() {
        let mut s = BoundedSimplex::new();
        let a = [1.0, 1.0];
        let m = LpMatrix::column_major(&a, 1, 2).unwrap();
        let mut x = [0.0; 2];
        let p = feasibility(m, &[1.0], &[0.0, 3.0], &[1.0, 2.0]);
        assert!(matches!(
            s.solve(&p, &mut x),
            Err(ModelError::OutOfRange { input: "lo", .. })
        ));
        let p = feasibility(m, &[f64::NAN], &[0.0; 2], &[1.0; 2]);
        assert!(matches!(
            s.solve(&p, &mut x),
            Err(ModelError::NonFinite { input: "b" })
        ));
        let p = feasibility(m, &[1.0], &[0.0; 2], &[1.0; 2]);
        assert!(matches!(
            s.solve(&p, &mut x[..1]),
            Err(ModelError::SizeMismatch { input: "x_out", .. })
        ));
        assert!(LpMatrix::column_major(&a, 2, 2).is_err());
        assert!(LpMatrix::row_major(&a, 1, 2, 1).is_err());
        let big = [0.0; 7 * 13];
        let m = LpMatrix::column_major(&big, 7, 13).unwrap();
        let mut x = [0.0; 13];
        let p = feasibility(m, &[0.0; 7], &[0.0; 13], &[1.0; 13]);
        assert!(matches!(
            s.solve(&p, &mut x),
            Err(ModelError::OutOfRange { input: "a", .. })
        ));
    }
}

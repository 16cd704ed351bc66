//! A small dense bounded-variable primal simplex (two phases, Bland's rule).
//!
//! Solves `min c^T x  s.t.  A x = b,  lo <= x <= hi` for at most [`MAX_ROWS`] equality rows and
//! [`MAX_VARS`] variables with finite bounds. It is the exact fallback of the crate: the
//! feasibility problem of the free cables of a face (3.17) when the face has more free cables than
//! `n - 1` (several hypercube vertices map to one zonotope vertex), the tension distribution
//! fallback, and the WEC LP (3.2) of a flat (rank-deficient) zonotope. Fixed-size arrays only:
//! it never allocates.

/// Maximum number of equality rows.
pub(crate) const MAX_ROWS: usize = 6;
/// Maximum number of structural variables (12 cables and one line parameter lambda).
pub(crate) const MAX_VARS: usize = 13;
const MAX_COLS: usize = MAX_VARS + MAX_ROWS;
const MAX_ITER: usize = 400;

/// Outcome of a simplex solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum LpOutcome {
    /// An optimal (or, without a cost, a feasible) point was found.
    Optimal,
    /// No point satisfies the constraints (phase-1 optimum above the feasibility tolerance).
    Infeasible,
    /// The iteration limit was hit (should not happen with Bland's rule).
    IterationLimit,
}

/// Preallocated simplex workspace.
#[derive(Debug, Clone)]
pub(crate) struct BoundedSimplex {
    t: [[f64; MAX_COLS]; MAX_ROWS],
    lo: [f64; MAX_COLS],
    hi: [f64; MAX_COLS],
    c: [f64; MAX_COLS],
    x: [f64; MAX_COLS],
    dred: [f64; MAX_COLS],
    sgn: [f64; MAX_ROWS],
    basis: [usize; MAX_ROWS],
    basic: [bool; MAX_COLS],
}

impl Default for BoundedSimplex {
    fn default() -> Self {
        Self {
            t: [[0.0; MAX_COLS]; MAX_ROWS],
            lo: [0.0; MAX_COLS],
            hi: [0.0; MAX_COLS],
            c: [0.0; MAX_COLS],
            x: [0.0; MAX_COLS],
            dred: [0.0; MAX_COLS],
            sgn: [1.0; MAX_ROWS],
            basis: [0; MAX_ROWS],
            basic: [false; MAX_COLS],
        }
    }
}

impl BoundedSimplex {
    /// Solves the problem. `a(i, j)` gives the matrix entries (p x q), `cost` the objective
    /// (phase 1 only when `None`). Writes the q structural values into `x_out`.
    /// Preconditions (checked by the callers): p <= MAX_ROWS, q <= MAX_VARS, finite lo <= hi.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn solve(
        &mut self,
        p: usize,
        q: usize,
        a: impl Fn(usize, usize) -> f64,
        b: &[f64],
        lo: &[f64],
        hi: &[f64],
        cost: Option<&[f64]>,
        x_out: &mut [f64],
    ) -> LpOutcome {
        let ncol = q + p;
        let mut scale = 1.0_f64;
        for i in 0..p {
            scale = scale.max(b[i].abs());
        }
        for j in 0..q {
            let bound = lo[j].abs().max(hi[j].abs());
            for i in 0..p {
                scale = scale.max(a(i, j).abs() * bound);
            }
        }
        let feas_tol = 1e-10 * scale;
        for j in 0..q {
            self.lo[j] = lo[j];
            self.hi[j] = hi[j];
            self.x[j] = lo[j];
            self.basic[j] = false;
        }
        for i in 0..p {
            let mut r = b[i];
            for j in 0..q {
                r -= a(i, j) * lo[j];
            }
            self.sgn[i] = if r < 0.0 { -1.0 } else { 1.0 };
            for j in 0..q {
                self.t[i][j] = self.sgn[i] * a(i, j);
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
        if self.iterate(p, ncol, q) == LpOutcome::IterationLimit {
            return LpOutcome::IterationLimit;
        }
        self.refresh(p, q, &a, b);
        let infeas: f64 = (0..p).map(|i| self.x[q + i]).sum();
        if infeas > feas_tol {
            return LpOutcome::Infeasible;
        }
        for k in 0..p {
            self.hi[q + k] = 0.0;
        }
        if let Some(cost) = cost {
            for j in 0..ncol {
                self.c[j] = if j < q { cost[j] } else { 0.0 };
            }
            if self.iterate(p, ncol, q) == LpOutcome::IterationLimit {
                return LpOutcome::IterationLimit;
            }
            self.refresh(p, q, &a, b);
        }
        for j in 0..q {
            x_out[j] = self.x[j].clamp(lo[j], hi[j]);
        }
        LpOutcome::Optimal
    }

    /// Recomputes basic values from `B^-1` (stored in the artificial columns) to remove drift.
    fn refresh(&mut self, p: usize, q: usize, a: &impl Fn(usize, usize) -> f64, b: &[f64]) {
        let mut rhs = [0.0; MAX_ROWS];
        for (k, r) in rhs.iter_mut().enumerate().take(p) {
            let mut v = b[k];
            for j in 0..q {
                if !self.basic[j] {
                    v -= a(k, j) * self.x[j];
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

    fn iterate(&mut self, p: usize, ncol: usize, q: usize) -> LpOutcome {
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
                return LpOutcome::Optimal;
            };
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
                return LpOutcome::IterationLimit;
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
        LpOutcome::IterationLimit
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_lp_maximum_is_a_corner() {
        // max x0 + 2 x1 s.t. x0 + x1 + x2 = 3, x in [0, 2]^3 -> x1 = 2, x0 = 1, x2 = 0.
        let mut s = BoundedSimplex::default();
        let a = |_i: usize, _j: usize| 1.0;
        let mut x = [0.0; 3];
        let out = s.solve(
            1,
            3,
            a,
            &[3.0],
            &[0.0; 3],
            &[2.0; 3],
            Some(&[-1.0, -2.0, 0.0]),
            &mut x,
        );
        assert_eq!(out, LpOutcome::Optimal);
        assert!((x[0] - 1.0).abs() < 1e-12 && (x[1] - 2.0).abs() < 1e-12 && x[2].abs() < 1e-12);
    }

    #[test]
    fn infeasible_detected_and_redundant_rows_tolerated() {
        let mut s = BoundedSimplex::default();
        let mut x = [0.0; 2];
        // x0 + x1 = 5 with x in [0, 2]^2 is infeasible.
        let out = s.solve(1, 2, |_, _| 1.0, &[5.0], &[0.0; 2], &[2.0; 2], None, &mut x);
        assert_eq!(out, LpOutcome::Infeasible);
        // Two identical rows x0 + x1 = 3: feasible, redundant.
        let out = s.solve(
            2,
            2,
            |_, _| 1.0,
            &[3.0, 3.0],
            &[0.0; 2],
            &[2.0; 2],
            None,
            &mut x,
        );
        assert_eq!(out, LpOutcome::Optimal);
        assert!((x[0] + x[1] - 3.0).abs() < 1e-12);
        assert!(x.iter().all(|v| (0.0..=2.0).contains(v)));
    }
}

//! Facet walk: the WEC along one direction without enumerating the facets.
//!
//! Geometry. A basis of the LP (3.2) `max lambda  s.t.  S tau - lambda d = -w_ext`,
//! `tau_min <= tau <= tau_max` holds `lambda` and `n - 1` cables. Those `n - 1` generators span
//! a hyperplane of wrench space; its normal `c` (row `lambda` of `B^-1`, the LP dual) and the
//! hyperplane-shifting offsets (3.10) give one facet pair of the zonotope, and the non-basic
//! cables sit at the bound that the sign of `c . s_j` selects (the facet's vertex signature).
//! Such a basis is dual feasible by construction, so the ray `lambda d - w_ext` meets the
//! facet's supporting hyperplane at an upper bound of `lambda_max`. If the `n - 1` free
//! tensions that realise that point lie inside their bounds the point is on the facet and the
//! bound is attained (optimal). Otherwise the most violated free cable leaves at its violated
//! bound and the dual ratio test picks the adjacent facet: this is the dual simplex, each step
//! a hyperplane shift to the neighbouring facet with a smaller bound. `lambda_min` starts from
//! the opposite facet of the final pair (all non-basic cables flipped), which is again dual
//! feasible.
//!
//! The tableau carries `B^-1` so that the final point gets one step of iterative refinement
//! against the original data (equality residual at rounding level). Anything unusual (a
//! rank-deficient `[S d]`, an iteration cap, an infeasibility certificate too weak to trust)
//! returns [`Walk::Fallback`]: the caller then solves the LP with the exact two-phase simplex.
//! Fixed-size arrays only: it never allocates.

use crate::zonotope::WrenchZonotope;
use crate::{MAX_CABLES, MAX_DOF};

/// Tableau width: m cables, lambda, the right-hand side, then `B^-1` (n columns).
const W: usize = MAX_CABLES + 2 + MAX_DOF;
/// Dual-simplex steps allowed per extreme before giving up to the exact fallback.
const MAX_STEPS: usize = 64;
/// Relative pivot threshold of the crash basis (rank test of `[S d]`).
const CRASH_TOL: f64 = 1e-9;
/// Relative pivot threshold of the dual ratio test.
const RATIO_PIVOT_TOL: f64 = 1e-10;
/// Primal feasibility tolerance of the free tensions, relative to the largest tension bound.
const FEAS_TOL: f64 = 1e-11;
/// An infeasibility certificate is trusted only when the violation exceeds this (relative).
const INFEASIBLE_MARGIN: f64 = 1e-7;

/// Outcome of one extreme.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Walk {
    /// The extreme of `lambda`; the tensions are in [`FacetWalk::tensions`].
    Optimal(f64),
    /// The line `lambda d - w_ext` misses the zonotope (certified by a tableau row).
    Infeasible,
    /// Not decided here: solve with the exact fallback.
    Fallback,
}

/// Preallocated facet-walk workspace.
#[derive(Debug, Clone)]
pub(crate) struct FacetWalk {
    t: [[f64; W]; MAX_DOF],
    basis: [usize; MAX_DOF],
    basic: [bool; MAX_CABLES + 1],
    at_hi: [bool; MAX_CABLES],
    x: [f64; MAX_CABLES + 1],
    lam_row: usize,
    n: usize,
    m: usize,
    /// Dual-simplex steps of the last [`extreme`](Self::extreme) call.
    pub(crate) steps: usize,
}

impl Default for FacetWalk {
    fn default() -> Self {
        Self {
            t: [[0.0; W]; MAX_DOF],
            basis: [0; MAX_DOF],
            basic: [false; MAX_CABLES + 1],
            at_hi: [false; MAX_CABLES],
            x: [0.0; MAX_CABLES + 1],
            lam_row: 0,
            n: 0,
            m: 0,
            steps: 0,
        }
    }
}

impl FacetWalk {
    /// Builds the starting facet for the loaded zonotope `z` and direction `d`: `lambda` first,
    /// then complete pivoting over the effective cables (which picks the generators most
    /// orthogonal to `d`, i.e. a facet whose normal is close to `d`). `false` when `[S d]` is
    /// numerically rank-deficient.
    pub(crate) fn start(&mut self, z: &WrenchZonotope, d: &[f64]) -> bool {
        let (n, m) = (z.n, z.m);
        self.n = n;
        self.m = m;
        let mut amax = 0.0_f64;
        for r in 0..n {
            let row = &mut self.t[r];
            *row = [0.0; W];
            for j in 0..m {
                row[j] = z.s[j * n + r];
                amax = amax.max(row[j].abs());
            }
            row[m] = -d[r];
            amax = amax.max(d[r].abs());
            row[m + 1] = -z.w_ext[r];
            row[m + 2 + r] = 1.0;
        }
        self.basic = [false; MAX_CABLES + 1];
        let mut used = [false; MAX_DOF];
        let mut best = (0, 0.0_f64);
        for r in 0..n {
            if self.t[r][m].abs() > best.1 {
                best = (r, self.t[r][m].abs());
            }
        }
        if !(best.1 > CRASH_TOL * amax) {
            return false;
        }
        self.lam_row = best.0;
        self.enter(best.0, m);
        used[best.0] = true;
        for _ in 1..n {
            let mut pick = None;
            let mut size = CRASH_TOL * amax;
            for r in 0..n {
                if used[r] {
                    continue;
                }
                for j in 0..m {
                    if self.basic[j] || !z.effective[j] {
                        continue;
                    }
                    let v = self.t[r][j].abs();
                    if v > size {
                        size = v;
                        pick = Some((r, j));
                    }
                }
            }
            let Some((r, j)) = pick else {
                return false;
            };
            used[r] = true;
            self.enter(r, j);
        }
        true
    }

    /// Puts variable `j` into the basis at row `r` (Gauss-Jordan step on the whole tableau); the
    /// caller marks the leaving variable non-basic.
    fn enter(&mut self, r: usize, j: usize) {
        let inv = 1.0 / self.t[r][j];
        let mut row = self.t[r];
        for v in row.iter_mut() {
            *v *= inv;
        }
        row[j] = 1.0;
        for i in 0..self.n {
            if i == r {
                continue;
            }
            let f = self.t[i][j];
            if f != 0.0 {
                let ti = &mut self.t[i];
                for k in 0..W {
                    ti[k] -= f * row[k];
                }
                ti[j] = 0.0;
            }
        }
        self.t[r] = row;
        self.basis[r] = j;
        self.basic[j] = true;
    }

    /// Walks to the extreme `sign * lambda -> max` (`sign = 1` for `lambda_max`, `-1` for
    /// `lambda_min`) from the current basis, whose non-basic cables are first placed on the
    /// facet of the current hyperplane that faces `sign * d`.
    pub(crate) fn extreme(&mut self, z: &WrenchZonotope, d: &[f64], sign: f64) -> Walk {
        let (n, m, lr) = (self.n, self.m, self.lam_row);
        let mut tau_scale = 0.0_f64;
        for j in 0..m {
            tau_scale = tau_scale.max(z.lo[j].abs()).max(z.hi[j].abs());
        }
        let ftol = FEAS_TOL * tau_scale.max(f64::MIN_POSITIVE);
        for j in 0..m {
            if self.basic[j] {
                continue;
            }
            self.at_hi[j] = sign * self.t[lr][j] < 0.0;
            self.x[j] = if self.at_hi[j] { z.hi[j] } else { z.lo[j] };
        }
        self.steps = 0;
        loop {
            // Basic values x_B = B^-1 (b - N x_N) and the most violated free cable.
            let mut leave = None;
            let mut worst = ftol;
            for i in 0..n {
                let mut v = self.t[i][m + 1];
                for j in 0..m {
                    if !self.basic[j] {
                        v -= self.t[i][j] * self.x[j];
                    }
                }
                let b = self.basis[i];
                self.x[b] = v;
                if b == m {
                    continue;
                }
                let viol = (z.lo[b] - v).max(v - z.hi[b]);
                if viol > worst {
                    worst = viol;
                    leave = Some(i);
                }
            }
            let Some(r) = leave else {
                self.refine(z, d);
                return Walk::Optimal(self.x[m]);
            };
            if self.steps == MAX_STEPS {
                return Walk::Fallback;
            }
            self.steps += 1;
            let b = self.basis[r];
            // +1: the leaving cable is below its minimum and must increase.
            let dir = if self.x[b] < z.lo[b] { 1.0 } else { -1.0 };
            let mut rowmax = 0.0_f64;
            for j in 0..m {
                if !self.basic[j] && z.effective[j] {
                    rowmax = rowmax.max(self.t[r][j].abs());
                }
            }
            let ptol = RATIO_PIVOT_TOL * rowmax;
            let mut pick: Option<(usize, f64, f64)> = None;
            for j in 0..m {
                if self.basic[j] || !z.effective[j] {
                    continue;
                }
                let a = self.t[r][j] * dir;
                // At the lower bound tau_j can only grow (changes x_b by -a), at the upper bound
                // only shrink (changes x_b by +a).
                let eligible = if self.at_hi[j] { a > ptol } else { a < -ptol };
                if !eligible {
                    continue;
                }
                let ratio = (sign * self.t[lr][j]).abs() / a.abs();
                let better = match pick {
                    None => true,
                    Some((_, rb, ab)) => {
                        ratio < rb * (1.0 - 1e-12) || (ratio <= rb * (1.0 + 1e-12) && a.abs() > ab)
                    }
                };
                if better {
                    pick = Some((j, ratio, a.abs()));
                }
            }
            let Some((j, _, _)) = pick else {
                return if worst > INFEASIBLE_MARGIN * tau_scale {
                    Walk::Infeasible
                } else {
                    Walk::Fallback
                };
            };
            self.basic[b] = false;
            self.at_hi[b] = dir < 0.0;
            self.x[b] = if dir < 0.0 { z.hi[b] } else { z.lo[b] };
            self.enter(r, j);
        }
    }

    /// One step of iterative refinement of the basic values against the original data, then
    /// the free tensions are clamped into their bounds (they are inside to `FEAS_TOL`).
    fn refine(&mut self, z: &WrenchZonotope, d: &[f64]) {
        let (n, m) = (self.n, self.m);
        let mut res = [0.0; MAX_DOF];
        for r in 0..n {
            let mut v = -z.w_ext[r] + d[r] * self.x[m];
            for j in 0..m {
                v -= z.s[j * n + r] * self.x[j];
            }
            res[r] = v;
        }
        for i in 0..n {
            let mut dx = 0.0;
            for k in 0..n {
                dx += self.t[i][m + 2 + k] * res[k];
            }
            self.x[self.basis[i]] += dx;
        }
        for j in 0..m {
            self.x[j] = self.x[j].clamp(z.lo[j], z.hi[j]);
        }
    }

    /// The tensions (N) of the last optimal extreme.
    pub(crate) fn tensions(&self) -> &[f64] {
        &self.x[..self.m]
    }
}

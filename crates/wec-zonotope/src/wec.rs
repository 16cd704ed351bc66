//! Wrench Exertion Capability along a direction (thesis 3.12-3.14, generalised to any direction
//! d in wrench space) and the tension configurations at both extremes (3.15-3.17, including
//! extreme points on edges/faces and several hypercube vertices mapping to one zonotope vertex).

use crate::error::WecError;
use crate::linalg::face_solve;
use crate::zonotope::{PLANE_TOL, WrenchZonotope, ZonotopeStatus};
use crate::{MAX_CABLES, MAX_DOF, validate};
use cdpr_model::lp::{LpMatrix, LpProblem, LpStatus, Objective};

/// Outcome of a WEC query.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum WecStatus {
    /// The line `lambda d` meets the available wrench set and `lambda = 0` is inside
    /// (static equilibrium with the external wrench is possible).
    Feasible,
    /// The line meets the set but not at `lambda = 0`: `[lambda_min, lambda_max]` is valid and
    /// does not contain 0 (the pose is not wrench-feasible for a zero net wrench).
    OriginOutside,
    /// The line misses the available wrench set: no wrench along d is exertable
    /// (`lambda_*` are 0 and meaningless).
    Infeasible,
}

/// Outcome of the tension configuration search at the extremes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum TensionStatus {
    /// Tensions were not requested ([`WrenchZonotope::wec`]).
    NotRequested,
    /// Both tension vectors satisfy `S tau + w_ext = lambda d` and the bounds.
    Found,
    /// No tensions: the WEC is infeasible, or (numerically) no bounded solution was found.
    NotFound,
}

/// Result of a WEC query: the exertable wrenches along d are `lambda d` for
/// `lambda in [lambda_min, lambda_max]` (with `|d| = 1`, lambda is in N or N m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WecResult {
    /// Feasibility of the line.
    pub status: WecStatus,
    /// Shape of the zonotope (a `Degenerate` one was answered by the exact LP fallback).
    pub zonotope: ZonotopeStatus,
    /// Smallest lambda (w_min = lambda_min d), eq. (3.14) max over Q.
    pub lambda_min: f64,
    /// Largest lambda (w_max = lambda_max d), eq. (3.14) min over P.
    pub lambda_max: f64,
    /// Active half-space index (0..2F, see [`WrenchZonotope::half_space`]) at lambda_min.
    pub face_min: Option<usize>,
    /// Active half-space index at lambda_max.
    pub face_max: Option<usize>,
    /// Tension configuration status.
    pub tensions: TensionStatus,
}

impl WrenchZonotope {
    /// WEC along `d` (length n, any nonzero scale) from the H-representation, eqs. (3.12)-(3.14):
    /// `lambda_max = min_{N_k.d > 0} delta_k / N_k.d`, `lambda_min = max_{N_k.d < 0} ...`.
    /// Faces parallel to d only test that the line lies inside their slab. A `Degenerate`
    /// zonotope is answered by the exact bounded simplex on (3.2). Does not allocate.
    pub fn wec(&mut self, d: &[f64]) -> Result<WecResult, WecError> {
        self.require_computed()?;
        validate::direction(d, self.n)?;
        if let ZonotopeStatus::Degenerate { .. } = self.status {
            let mut tau = [0.0; MAX_CABLES];
            let hi = self.lp_extreme(d, 1.0, &mut tau);
            let lo = self.lp_extreme(d, -1.0, &mut tau);
            return Ok(self.finish(lo.zip(hi), None, None));
        }
        let n = self.n;
        let dn = d.iter().map(|v| v * v).sum::<f64>().sqrt();
        let atol = 1e-12 * self.scale;
        let (mut lo, mut up) = (f64::NEG_INFINITY, f64::INFINITY);
        let (mut fmin, mut fmax) = (None, None);
        let mut miss = false;
        let nf = self.n_faces;
        for f in 0..nf {
            let c = &self.normals[f];
            let mut t = 0.0;
            for r in 0..n {
                t += c[r] * d[r];
            }
            let (dp, dm) = (self.delta_plus[f], self.delta_minus[f]);
            if t.abs() <= 1e-12 * dn {
                miss |= dp < -atol || dm < -atol;
                continue;
            }
            let (a, b) = (dp / t, -dm / t);
            if t > 0.0 {
                if a < up {
                    up = a;
                    fmax = Some(f);
                }
                if b > lo {
                    lo = b;
                    fmin = Some(nf + f);
                }
            } else {
                if a > lo {
                    lo = a;
                    fmin = Some(f);
                }
                if b < up {
                    up = b;
                    fmax = Some(nf + f);
                }
            }
        }
        let wtol = 1e-10 * self.scale / dn;
        if miss || !(lo <= up + wtol) {
            return Ok(self.finish(None, None, None));
        }
        if lo > up {
            let mid = 0.5 * (lo + up);
            lo = mid;
            up = mid;
        }
        Ok(self.finish(Some((lo, up)), fmin, fmax))
    }

    pub(crate) fn finish_range(&self, range: Option<(f64, f64)>) -> WecResult {
        self.finish(range, None, None)
    }

    pub(crate) fn finish(
        &self,
        range: Option<(f64, f64)>,
        fmin: Option<usize>,
        fmax: Option<usize>,
    ) -> WecResult {
        let (status, lambda_min, lambda_max) = match range {
            None => (WecStatus::Infeasible, 0.0, 0.0),
            Some((lo, up)) if lo <= 0.0 && up >= 0.0 => (WecStatus::Feasible, lo, up),
            Some((lo, up)) => (WecStatus::OriginOutside, lo, up),
        };
        WecResult {
            status,
            zonotope: self.status,
            lambda_min,
            lambda_max,
            face_min: fmin,
            face_max: fmax,
            tensions: TensionStatus::NotRequested,
        }
    }

    /// [`wec`](Self::wec) plus the tension configurations (3.15)-(3.17): `tau_at_max` exerts
    /// `lambda_max d`, `tau_at_min` exerts `lambda_min d` (both length m, N). On the active face
    /// the cables off the face hyperplane sit at the bound given by the sign of `n_k . s_i`; the
    /// free cables (the (n-1)-subset and any column lying in the hyperplane) solve
    /// `S_u tau_u = lambda d - w_ext - S_k tau_k` inside their bounds (least squares for the
    /// generic case, the exact bounded simplex otherwise). Does not allocate.
    pub fn wec_with_tensions(
        &mut self,
        d: &[f64],
        tau_at_max: &mut [f64],
        tau_at_min: &mut [f64],
    ) -> Result<WecResult, WecError> {
        let m = self.m;
        let out = crate::error::Input::OutputBuffer;
        if tau_at_max.len() != m {
            return Err(WecError::SizeMismatch {
                input: out,
                expected: m,
                got: tau_at_max.len(),
            });
        }
        if tau_at_min.len() != m {
            return Err(WecError::SizeMismatch {
                input: out,
                expected: m,
                got: tau_at_min.len(),
            });
        }
        let mut res = self.wec(d)?;
        if res.status == WecStatus::Infeasible {
            res.tensions = TensionStatus::NotFound;
            return Ok(res);
        }
        let mut ok = true;
        let mut tau = [0.0; MAX_CABLES];
        for (lambda, face, out) in [
            (res.lambda_max, res.face_max, &mut *tau_at_max),
            (res.lambda_min, res.face_min, &mut *tau_at_min),
        ] {
            let found = match face {
                Some(k) => self.face_tensions(k, lambda, d, &mut tau),
                None => false,
            } || self.fixed_lambda_tensions(lambda, d, &mut tau);
            ok &= found;
            out.copy_from_slice(&tau[..m]);
        }
        res.tensions = if ok {
            TensionStatus::Found
        } else {
            TensionStatus::NotFound
        };
        Ok(res)
    }

    /// Tensions on half-space `k` at `w = lambda d` (3.15)-(3.17).
    fn face_tensions(
        &mut self,
        k: usize,
        lambda: f64,
        d: &[f64],
        tau: &mut [f64; MAX_CABLES],
    ) -> bool {
        let Some((f, sign)) = self.split_index(k) else {
            return false;
        };
        let n = self.n;
        let mut p = [0.0; MAX_CABLES];
        for (i, pi) in p.iter_mut().enumerate().take(self.m) {
            let col = self.column(i);
            *pi = sign * (0..n).map(|r| self.normals[f][r] * col[r]).sum::<f64>();
        }
        self.tensions_on_face(&p, self.generators[f], lambda, d, tau)
    }

    /// Tensions at `w = lambda d` on the face with outward unit normal `n_k`, given
    /// `p[i] = n_k . s_i` and the spanning generators `mask` (3.15)-(3.17).
    pub(crate) fn tensions_on_face(
        &mut self,
        p: &[f64; MAX_CABLES],
        mask: u16,
        lambda: f64,
        d: &[f64],
        tau: &mut [f64; MAX_CABLES],
    ) -> bool {
        let (n, m) = (self.n, self.m);
        let mut target = [0.0; MAX_DOF];
        for r in 0..n {
            target[r] = lambda * d[r] - self.w_ext[r];
        }
        let mut free = [0usize; MAX_CABLES];
        let mut nfree = 0;
        for i in 0..m {
            let col = self.column(i);
            let p = p[i];
            let is_free =
                mask & (1 << i) != 0 || (self.effective[i] && p.abs() <= PLANE_TOL * self.norms[i]);
            if is_free {
                free[nfree] = i;
                nfree += 1;
                continue;
            }
            tau[i] = if self.effective[i] && p > 0.0 {
                self.hi[i]
            } else {
                self.lo[i]
            };
            for r in 0..n {
                target[r] -= col[r] * tau[i];
            }
        }
        if nfree == n - 1 {
            let mut cols = [[0.0; MAX_DOF]; MAX_DOF];
            for (t, &i) in free.iter().enumerate().take(nfree) {
                cols[t][..n].copy_from_slice(self.column(i));
            }
            if let Some(x) = face_solve(&cols, nfree, n, &target) {
                let inside = free.iter().take(nfree).zip(x.iter()).all(|(&i, &v)| {
                    let tol = 1e-9 * self.lo[i].abs().max(self.hi[i].abs()).max(1.0);
                    v >= self.lo[i] - tol && v <= self.hi[i] + tol
                });
                if inside {
                    for (&i, &v) in free.iter().take(nfree).zip(x.iter()) {
                        tau[i] = v.clamp(self.lo[i], self.hi[i]);
                    }
                    return true;
                }
            }
        }
        let mut x = [0.0; MAX_CABLES];
        let (mut lo, mut hi) = ([0.0; MAX_CABLES], [0.0; MAX_CABLES]);
        for (t, &i) in free.iter().enumerate().take(nfree) {
            lo[t] = self.lo[i];
            hi[t] = self.hi[i];
        }
        let mut a = [0.0; MAX_DOF * MAX_CABLES];
        for (t, &i) in free.iter().enumerate().take(nfree) {
            a[t * n..(t + 1) * n].copy_from_slice(&self.s[i * n..(i + 1) * n]);
        }
        if !self.lp_feasible(
            &a[..nfree * n],
            &target[..n],
            &lo[..nfree],
            &hi[..nfree],
            &mut x[..nfree],
        ) {
            return false;
        }
        for (t, &i) in free.iter().enumerate().take(nfree) {
            tau[i] = x[t];
        }
        true
    }

    /// Fallback: any bounded tau with `S tau = lambda d - w_ext` (exact bounded simplex).
    pub(crate) fn fixed_lambda_tensions(
        &mut self,
        lambda: f64,
        d: &[f64],
        tau: &mut [f64; MAX_CABLES],
    ) -> bool {
        let (n, m) = (self.n, self.m);
        let mut target = [0.0; MAX_DOF];
        for r in 0..n {
            target[r] = lambda * d[r] - self.w_ext[r];
        }
        let (s, lo, hi) = (self.s, self.lo, self.hi);
        self.lp_feasible(&s[..n * m], &target[..n], &lo[..m], &hi[..m], &mut tau[..m])
    }

    /// Feasibility of `A x = b`, `lo <= x <= hi` (A column-major with `b.len()` rows) on the
    /// exact bounded simplex of `cdpr_model::lp`; writes a feasible x. The inputs were
    /// validated by the caller, so an input error cannot occur (it would read as infeasible).
    pub(crate) fn lp_feasible(
        &mut self,
        a_col_major: &[f64],
        b: &[f64],
        lo: &[f64],
        hi: &[f64],
        x: &mut [f64],
    ) -> bool {
        let Ok(a) = LpMatrix::column_major(a_col_major, b.len(), lo.len()) else {
            return false;
        };
        let problem = LpProblem {
            a,
            b,
            lo,
            hi,
            objective: Objective::Feasibility,
            range: None,
        };
        matches!(self.simplex.solve(&problem, x), Ok(r) if r.status == LpStatus::Optimal)
    }

    /// Exact LP (3.2) by the bounded simplex: `sign = 1` maximises lambda, `-1` minimises.
    /// Variables `[tau; lambda]`, lambda boxed by the wrench scale (no feasible point lies beyond).
    pub(crate) fn lp_extreme(
        &mut self,
        d: &[f64],
        sign: f64,
        tau: &mut [f64; MAX_CABLES],
    ) -> Option<f64> {
        let (n, m) = (self.n, self.m);
        let dn = d.iter().map(|v| v * v).sum::<f64>().sqrt();
        let bound = 2.0 * self.scale / dn + 1.0;
        let (mut lo, mut hi, mut cost) = (
            [0.0; MAX_CABLES + 1],
            [0.0; MAX_CABLES + 1],
            [0.0; MAX_CABLES + 1],
        );
        lo[..m].copy_from_slice(&self.lo[..m]);
        hi[..m].copy_from_slice(&self.hi[..m]);
        lo[m] = -bound;
        hi[m] = bound;
        cost[m] = -sign;
        let mut b = [0.0; MAX_DOF];
        for r in 0..n {
            b[r] = -self.w_ext[r];
        }
        // columns [S, -d], column-major
        let mut a = [0.0; MAX_DOF * (MAX_CABLES + 1)];
        a[..n * m].copy_from_slice(&self.s[..n * m]);
        for r in 0..n {
            a[n * m + r] = -d[r];
        }
        let mut x = [0.0; MAX_CABLES + 1];
        let problem = LpProblem {
            a: LpMatrix::column_major(&a[..n * (m + 1)], n, m + 1).ok()?,
            b: &b[..n],
            lo: &lo[..=m],
            hi: &hi[..=m],
            objective: Objective::Minimize(&cost[..=m]),
            range: None,
        };
        let out = self.simplex.solve(&problem, &mut x[..=m]).ok()?;
        if out.status != LpStatus::Optimal {
            return None;
        }
        tau[..m].copy_from_slice(&x[..m]);
        Some(x[m])
    }
}

//! Capacity margin (signed distance from a required wrench to the zonotope boundary, the active
//! face) and the membership test (is static equilibrium / the required wrench feasible with
//! bounded tensions at this pose?). Used to select safe points (thesis 4.1, 4.3.3).

use crate::error::{Input, WecError};
use crate::zonotope::{WrenchZonotope, ZonotopeStatus};
use crate::{MAX_CABLES, MAX_DOF, validate};

/// Where the required wrench lies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum MarginStatus {
    /// Inside the available wrench set: `margin >= 0` is the radius of the largest ball around
    /// `w_req` (in the measured subspace) contained in the set.
    Inside,
    /// Outside: `margin < 0` is minus the largest half-space violation (a lower bound on the
    /// Euclidean distance to the set).
    Outside,
    /// The zonotope is flat (rank-deficient generators): no ball fits, `margin = 0`; `feasible`
    /// tells whether `w_req` is exertable (exact bounded simplex).
    Degenerate {
        /// Whether `w_req` is exertable.
        feasible: bool,
    },
}

/// Capacity margin result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MarginResult {
    /// Position of the required wrench.
    pub status: MarginStatus,
    /// Signed distance (N or N m, mixed units for wrenches) to the boundary.
    pub margin: f64,
    /// Half-space index (0..2F) attaining the minimum.
    pub face: Option<usize>,
}

impl WrenchZonotope {
    /// Capacity margin in the full wrench space: `min_k (delta_k - N_k . w_req)` over the unit
    /// normals of (3.6); `w_req = None` means the origin (static equilibrium with `w_ext`).
    /// Does not allocate.
    pub fn capacity_margin(&mut self, w_req: Option<&[f64]>) -> Result<MarginResult, WecError> {
        let all = [true; MAX_DOF];
        self.capacity_margin_subspace(w_req, &all[..self.n])
    }

    /// Capacity margin measured only in the selected components (`mask[r] = true`), the others
    /// held at `w_req`: e.g. the force-only margin of a rigid body with the moment fixed
    /// (mask `[true, true, true, false, false, false]`), the largest force magnitude guaranteed
    /// in every force direction. For the slice `{w : w_r = w_req_r, r not selected}`, each
    /// half-space gives the distance `(delta_k - N_k . w_req) / |N_k restricted to mask|`.
    /// Does not allocate.
    pub fn capacity_margin_subspace(
        &mut self,
        w_req: Option<&[f64]>,
        mask: &[bool],
    ) -> Result<MarginResult, WecError> {
        self.require_computed()?;
        let n = self.n;
        if mask.len() != n {
            return Err(WecError::SizeMismatch {
                input: Input::SubspaceMask,
                expected: n,
                got: mask.len(),
            });
        }
        let mut w = [0.0; MAX_DOF];
        if let Some(v) = w_req {
            validate::vector(v, n, Input::RequiredWrench)?;
            w[..n].copy_from_slice(v);
        }
        if let ZonotopeStatus::Degenerate { .. } = self.status {
            let feasible = self.exertable(&w);
            return Ok(MarginResult {
                status: MarginStatus::Degenerate { feasible },
                margin: 0.0,
                face: None,
            });
        }
        let mut best = f64::INFINITY;
        let mut face = None;
        for k in 0..2 * self.n_faces {
            let (f, sign) = (
                k % self.n_faces.max(1),
                if k < self.n_faces { 1.0 } else { -1.0 },
            );
            let c = &self.normals[f];
            let delta = if sign > 0.0 {
                self.delta_plus[f]
            } else {
                self.delta_minus[f]
            };
            let mut cw = 0.0;
            let mut sub = 0.0;
            for r in 0..n {
                cw += c[r] * w[r];
                if mask[r] {
                    sub += c[r] * c[r];
                }
            }
            let slack = delta - sign * cw;
            let dist = if sub > 1e-24 {
                slack / sub.sqrt()
            } else if slack < 0.0 {
                slack
            } else {
                continue;
            };
            if dist < best {
                best = dist;
                face = Some(k);
            }
        }
        let status = if best >= 0.0 {
            MarginStatus::Inside
        } else {
            MarginStatus::Outside
        };
        Ok(MarginResult {
            status,
            margin: if best.is_finite() { best } else { 0.0 },
            face,
        })
    }

    /// Membership: is `w_req` (None = origin, static equilibrium) in `{S tau + w_ext}`? Uses the
    /// H-representation with a relative tolerance of 1e-12, the exact simplex when degenerate.
    /// Does not allocate.
    pub fn contains(&mut self, w_req: Option<&[f64]>) -> Result<bool, WecError> {
        let r = self.capacity_margin(w_req)?;
        Ok(match r.status {
            MarginStatus::Inside => true,
            MarginStatus::Outside => r.margin >= -1e-12 * self.scale,
            MarginStatus::Degenerate { feasible } => feasible,
        })
    }

    fn exertable(&mut self, w: &[f64; MAX_DOF]) -> bool {
        let (n, m) = (self.n, self.m);
        let mut b = [0.0; MAX_DOF];
        for r in 0..n {
            b[r] = w[r] - self.w_ext[r];
        }
        let (s, lo, hi) = (self.s, self.lo, self.hi);
        let mut x = [0.0; MAX_CABLES];
        self.lp_feasible(&s[..n * m], &b[..n], &lo[..m], &hi[..m], &mut x[..m])
    }
}

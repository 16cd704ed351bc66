//! Direct WEC along one direction without the H-representation: a facet walk (the dual simplex
//! of (3.2), each step a hyperplane shift to the adjacent zonotope facet, see `facet_walk`),
//! with the workspace's exact two-phase bounded simplex (`cdpr_model::lp`) as the fallback for
//! the cases the walk does not decide (rank-deficient `[S d]`, an iteration cap, a weak
//! infeasibility certificate).
//! Same answers as the hyperplane method and Clarabel (tested on 10,125 robots),
//! allocation-free, and the fastest option when only one direction is needed per pose.

use nalgebra::DMatrixView;

use crate::error::{Input, WecError};
use crate::facet_walk::{FacetWalk, Walk};
use crate::wec::{TensionStatus, WecResult, WecStatus};
use crate::zonotope::WrenchZonotope;
use crate::{MAX_CABLES, WecSolver, validate};

/// Preallocated direct WEC solver for n wrench components and m cables.
#[derive(Debug, Clone)]
pub struct DirectWec {
    z: WrenchZonotope,
    walk: FacetWalk,
    last: DirectPath,
}

/// Which algorithm decided the last [`DirectWec`] solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DirectPath {
    /// No solve yet.
    None,
    /// The facet walk decided both extremes, in this many facet steps (both walks together).
    FacetWalk {
        /// Dual-simplex steps (facet changes) for `lambda_max` plus `lambda_min`.
        steps: usize,
    },
    /// The exact two-phase bounded simplex (the walk handed over).
    Simplex,
}

impl DirectWec {
    /// Creates the workspace (n = 2..=6, m = n..=12).
    pub fn new(n: usize, m: usize) -> Result<Self, WecError> {
        Ok(Self {
            z: WrenchZonotope::new(n, m)?,
            walk: FacetWalk::default(),
            last: DirectPath::None,
        })
    }

    /// The algorithm that decided the last solve (for tests and diagnostics).
    pub fn last_path(&self) -> DirectPath {
        self.last
    }

    /// Facet walk for both extremes: `Some(None)` certified infeasible, `None` undecided.
    fn walk_both(&mut self, d: &[f64], a: &mut [f64], b: &mut [f64]) -> Option<Option<(f64, f64)>> {
        let m = self.z.m;
        if !self.walk.start(&self.z, d) {
            return None;
        }
        let up = match self.walk.extreme(&self.z, d, 1.0) {
            Walk::Optimal(v) => v,
            Walk::Infeasible => {
                self.last = DirectPath::FacetWalk {
                    steps: self.walk.steps,
                };
                return Some(None);
            }
            Walk::Fallback => return None,
        };
        let steps_up = self.walk.steps;
        a[..m].copy_from_slice(self.walk.tensions());
        let Walk::Optimal(lo) = self.walk.extreme(&self.z, d, -1.0) else {
            return None;
        };
        b[..m].copy_from_slice(self.walk.tensions());
        self.last = DirectPath::FacetWalk {
            steps: steps_up + self.walk.steps,
        };
        Some(Some((lo, up)))
    }
}

impl WecSolver for DirectWec {
    /// Exact LP (3.2) for `lambda_max` and `lambda_min` with the tensions at both extremes
    /// (facet walk, exact simplex fallback; [`DirectWec::last_path`] says which).
    /// `zonotope` in the result is `NotComputed` and the face indices are `None`.
    /// Does not allocate.
    fn solve_wec(
        &mut self,
        s: DMatrixView<'_, f64>,
        tau_min: &[f64],
        tau_max: &[f64],
        w_ext: Option<&[f64]>,
        d: &[f64],
        tau_at_max: &mut [f64],
        tau_at_min: &mut [f64],
    ) -> Result<WecResult, WecError> {
        let m = self.z.m;
        self.z.load(s, tau_min, tau_max, w_ext)?;
        validate::direction(d, self.z.n)?;
        for buf in [&*tau_at_max, &*tau_at_min] {
            if buf.len() != m {
                return Err(WecError::SizeMismatch {
                    input: Input::OutputBuffer,
                    expected: m,
                    got: buf.len(),
                });
            }
        }
        let (mut a, mut b) = ([0.0; MAX_CABLES], [0.0; MAX_CABLES]);
        let range = match self.walk_both(d, &mut a, &mut b) {
            Some(range) => range,
            None => {
                self.last = DirectPath::Simplex;
                let up = self.z.lp_extreme(d, 1.0, &mut a);
                let lo = if up.is_some() {
                    self.z.lp_extreme(d, -1.0, &mut b)
                } else {
                    None
                };
                lo.zip(up)
            }
        };
        let mut res = self.z.finish_range(range);
        if res.status == WecStatus::Infeasible {
            res.tensions = TensionStatus::NotFound;
        } else {
            tau_at_max.copy_from_slice(&a[..m]);
            tau_at_min.copy_from_slice(&b[..m]);
            res.tensions = TensionStatus::Found;
        }
        Ok(res)
    }
}

//! Direct WEC along one direction without the H-representation: the LP (3.2) solved exactly by
//! the crate's dense bounded-variable simplex (a walk over vertices of the tension box, fixed
//! arrays). Same answers as the hyperplane method and Clarabel (tested), allocation-free, and
//! the fastest option when only one direction is needed per pose.

use nalgebra::DMatrixView;

use crate::error::{Input, WecError};
use crate::wec::{TensionStatus, WecResult, WecStatus};
use crate::zonotope::WrenchZonotope;
use crate::{MAX_CABLES, WecSolver, validate};

/// Preallocated direct WEC solver for n wrench components and m cables.
#[derive(Debug, Clone)]
pub struct DirectWec {
    z: WrenchZonotope,
}

impl DirectWec {
    /// Creates the workspace (n = 2..=6, m = n..=12).
    pub fn new(n: usize, m: usize) -> Result<Self, WecError> {
        Ok(Self {
            z: WrenchZonotope::new(n, m)?,
        })
    }
}

impl WecSolver for DirectWec {
    /// Exact LP (3.2) for `lambda_max` and `lambda_min` with the tensions at both extremes.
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
        let up = self.z.lp_extreme(d, 1.0, &mut a);
        let lo = if up.is_some() {
            self.z.lp_extreme(d, -1.0, &mut b)
        } else {
            None
        };
        let mut res = self.z.finish_range(lo.zip(up));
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

//! The linear-programming baseline of the WEC (thesis 3.2) on the Clarabel interior-point
//! solver, behind the same [`WecSolver`] API as the geometric method. It is the oracle of the
//! property tests and the baseline of the benches. Allocates on every call (off-line use only).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::DMatrixView;

use crate::error::{Input, WecError};
use crate::wec::{TensionStatus, WecResult, WecStatus};
use crate::zonotope::ZonotopeStatus;
use crate::{WecSolver, validate};

/// WEC by two LPs: maximise / minimise lambda s.t. `S tau - lambda d = -w_ext`,
/// `tau_min <= tau <= tau_max` (3.2 with the direction d instead of the rotated x axis).
#[derive(Debug, Clone)]
pub struct ClarabelWec {
    n: usize,
    m: usize,
    /// Gap and feasibility tolerance passed to Clarabel (default 1e-10).
    pub tolerance: f64,
}

impl ClarabelWec {
    /// Creates the baseline for n wrench components and m cables.
    pub fn new(n: usize, m: usize) -> Result<Self, WecError> {
        validate::size(n, m)?;
        Ok(Self {
            n,
            m,
            tolerance: 1e-10,
        })
    }

    /// Solves one LP; `sign = 1` maximises lambda. Returns lambda and the tensions, or `None`
    /// when Clarabel reports (almost) primal infeasibility or fails.
    #[allow(clippy::too_many_arguments)]
    fn extreme(
        &self,
        s: &DMatrixView<'_, f64>,
        lo: &[f64],
        hi: &[f64],
        w_ext: &[f64],
        d: &[f64],
        sign: f64,
        tau: &mut [f64],
    ) -> Option<f64> {
        let (n, m) = (self.n, self.m);
        let nv = m + 1;
        let rows = n + 2 * m;
        let mut colptr = Vec::with_capacity(nv + 1);
        let mut rowval = Vec::new();
        let mut nzval = Vec::new();
        colptr.push(0);
        for i in 0..m {
            for r in 0..n {
                if s[(r, i)] != 0.0 {
                    rowval.push(r);
                    nzval.push(s[(r, i)]);
                }
            }
            rowval.push(n + i);
            nzval.push(1.0);
            rowval.push(n + m + i);
            nzval.push(-1.0);
            colptr.push(rowval.len());
        }
        for (r, &dr) in d.iter().enumerate() {
            if dr != 0.0 {
                rowval.push(r);
                nzval.push(-dr);
            }
        }
        colptr.push(rowval.len());
        let a = CscMatrix::new(rows, nv, colptr, rowval, nzval);
        let p = CscMatrix::zeros((nv, nv));
        let mut q = vec![0.0; nv];
        q[m] = -sign;
        let mut b = Vec::with_capacity(rows);
        b.extend(w_ext.iter().map(|v| -v));
        b.extend_from_slice(hi);
        b.extend(lo.iter().map(|v| -v));
        let cones = [
            SupportedConeT::ZeroConeT(n),
            SupportedConeT::NonnegativeConeT(2 * m),
        ];
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .tol_gap_abs(self.tolerance)
            .tol_gap_rel(self.tolerance)
            .tol_feas(self.tolerance)
            .build()
            .ok()?;
        let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).ok()?;
        solver.solve();
        match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                tau.copy_from_slice(&solver.solution.x[..m]);
                Some(solver.solution.x[m])
            }
            _ => None,
        }
    }
}

impl WecSolver for ClarabelWec {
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
        let (n, m) = (self.n, self.m);
        validate::structure(&s, n, m)?;
        validate::bounds(tau_min, tau_max, m)?;
        validate::direction(d, n)?;
        let zero = [0.0; crate::MAX_DOF];
        let w = w_ext.unwrap_or(&zero[..n]);
        validate::vector(w, n, Input::ExternalWrench)?;
        for buf in [&*tau_at_max, &*tau_at_min] {
            if buf.len() != m {
                return Err(WecError::SizeMismatch {
                    input: Input::OutputBuffer,
                    expected: m,
                    got: buf.len(),
                });
            }
        }
        let up = self.extreme(&s, tau_min, tau_max, w, d, 1.0, tau_at_max);
        let lo = self.extreme(&s, tau_min, tau_max, w, d, -1.0, tau_at_min);
        let (status, lambda_min, lambda_max, tensions) = match (lo, up) {
            (Some(l), Some(u)) if l <= 0.0 && u >= 0.0 => {
                (WecStatus::Feasible, l, u, TensionStatus::Found)
            }
            (Some(l), Some(u)) => (WecStatus::OriginOutside, l, u, TensionStatus::Found),
            _ => (WecStatus::Infeasible, 0.0, 0.0, TensionStatus::NotFound),
        };
        Ok(WecResult {
            status,
            zonotope: ZonotopeStatus::NotComputed,
            lambda_min,
            lambda_max,
            face_min: None,
            face_max: None,
            tensions,
        })
    }
}

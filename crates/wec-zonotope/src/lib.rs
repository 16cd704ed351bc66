//! Wrench Exertion Capability (WEC) of cable-driven parallel robots by hyperplane shifting on the
//! available wrench zonotope (Passarini, ch. 3), made real-time and general: any wrench
//! dimension n = 2..=6, m = n..=12 cables with per-cable tension limits, an external wrench,
//! any direction of interest, the tension configurations at the extremes, the capacity margin,
//! a membership test, an off-line workspace map, the tension distribution (re-exported from
//! `cdpr_model::tension`), and a Clarabel LP baseline behind the same API. The exact fallbacks
//! run on the workspace's LP engine, `cdpr_model::lp`.
//!
//! Real-time contract: [`WrenchZonotope::new`] allocates; after that `compute`, `wec`, `wec_with_tensions`, `capacity_margin*`, `contains` and
//! `TensionDistributor::distribute` do not allocate, lock or panic (proven by the
//! allocation-counting test in `tests/alloc_free.rs`). [`ClarabelWec`] and [`workspace_map`]
//! allocate (off-line tools).
//!
//! ```
//! use nalgebra::DMatrix;
//! use wec_zonotope::{WrenchZonotope, WecStatus};
//! // Planar point mass at (0.5, 0.3) m, anchors on the corners of a 2 m square (thesis ex. 2).
//! let p = [0.5, 0.3];
//! let anchors: [[f64; 2]; 4] = [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]];
//! let s = DMatrix::from_fn(2, 4, |r, c| {
//!     let (dx, dy) = (anchors[c][0] - p[0], anchors[c][1] - p[1]);
//!     [dx, dy][r] / dx.hypot(dy)
//! });
//! let mut z = WrenchZonotope::new(2, 4)?;
//! z.compute(s.as_view(), &[20.0; 4], &[70.0; 4], None)?;
//! let d = [(0.75 * std::f64::consts::PI).cos(), (0.75 * std::f64::consts::PI).sin()];
//! let wec = z.wec(&d)?;
//! assert_eq!(wec.status, WecStatus::Feasible);
//! assert!(wec.lambda_max > 0.0 && wec.lambda_min < 0.0);
//! # Ok::<(), wec_zonotope::WecError>(())
//! ```
#![forbid(unsafe_code)]
// Dense small-matrix kernels index several fixed arrays in lockstep; iterator chains obscure them.
#![allow(clippy::needless_range_loop)]
// `!(a >= b)` is deliberate: it is also true for NaN, which must take the rejecting branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod direct;
mod error;
mod facet_walk;
mod facets;
mod fused;
mod linalg;
mod lp;
mod map;
mod margin;
pub mod residual_table;
mod validate;
mod wec;
mod zonotope;

use nalgebra::DMatrixView;

/// The tension distribution (closed form, improved closed form, exact simplex fallback) is
/// the workspace's one implementation, in `cdpr_model::tension`; re-exported here because it
/// works on the same structure matrix, bounds and wrenches as the WEC (its errors are
/// [`cdpr_model::ModelError`]).
pub use cdpr_model::tension::{
    DistributionMethod, DistributionResult, DistributionStatus, TensionDistributor,
};
pub use direct::{DirectPath, DirectWec};
pub use error::{Input, WecError};
pub use lp::ClarabelWec;
pub use map::{GridAxis, WorkspaceMap, WorkspacePoint, workspace_map};
pub use margin::{MarginResult, MarginStatus};
pub use wec::{TensionStatus, WecResult, WecStatus};
pub use zonotope::{MAX_FACE_PAIRS, WrenchZonotope, ZonotopeStatus, binomial};

/// Maximum wrench-space dimension (`MAX_DOF`, spatial rigid body) and number of cables
/// (`MAX_CABLES`): the capacities of the whole workspace, declared once in `cdpr-model`.
pub use cdpr_model::{MAX_CABLES, MAX_DOF};

/// Which WEC algorithm to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Method {
    /// Hyperplane shifting on the zonotope H-representation (real-time, allocation-free).
    Hyperplane,
    /// The LP (3.2) on Clarabel (off-line baseline, allocates).
    Lp,
    /// The LP (3.2) by a facet walk (dual simplex over zonotope facets) with the exact bounded
    /// simplex as fallback, no H-representation (real-time, allocation-free; fastest for one
    /// direction per pose).
    Direct,
}

/// A WEC algorithm: the extremes of `lambda` with `S tau + w_ext = lambda d`,
/// `tau_min <= tau <= tau_max`, and tensions at both extremes (written to the caller's buffers).
pub trait WecSolver {
    /// Computes the WEC along `d` for structure matrix `s` (n x m), bounds (N) and `w_ext`.
    #[allow(clippy::too_many_arguments)]
    fn solve_wec(
        &mut self,
        s: DMatrixView<'_, f64>,
        tau_min: &[f64],
        tau_max: &[f64],
        w_ext: Option<&[f64]>,
        d: &[f64],
        tau_at_max: &mut [f64],
        tau_at_min: &mut [f64],
    ) -> Result<WecResult, WecError>;
}

/// The fused hyperplane-shifting WEC ([`WrenchZonotope::wec_fused`]): no H-representation is
/// stored.
impl WecSolver for WrenchZonotope {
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
        self.wec_fused(s, tau_min, tau_max, w_ext, d, tau_at_max, tau_at_min)
    }
}

/// Builds a boxed solver of the given method for n wrench components and m cables.
pub fn solver(method: Method, n: usize, m: usize) -> Result<Box<dyn WecSolver + Send>, WecError> {
    Ok(match method {
        Method::Hyperplane => Box::new(WrenchZonotope::new(n, m)?),
        Method::Lp => Box::new(ClarabelWec::new(n, m)?),
        Method::Direct => Box::new(DirectWec::new(n, m)?),
    })
}

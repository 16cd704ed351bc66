//! Off-line grid workspace map: the static equilibrium workspace (SEW, `required_margin = 0`,
//! required wrench 0) or a wrench-feasible workspace (WFW: a ball of radius `required_margin`
//! around the required wrench must be exertable), over a grid of poses, in parallel (rayon)
//! with a progress bar (indicatif). Allocates; not for the real-time path.

use indicatif::{ProgressBar, ProgressStyle};
use nalgebra::DMatrix;
use rayon::prelude::*;

use crate::error::WecError;
use crate::margin::MarginStatus;
use crate::zonotope::WrenchZonotope;
use crate::{MAX_DOF, validate};

/// One grid axis: `steps` evenly spaced values from `min` to `max` (inclusive; one value `min`
/// when `steps == 1`), in the unit of that coordinate (m or rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridAxis {
    /// First value.
    pub min: f64,
    /// Last value.
    pub max: f64,
    /// Number of values (>= 1).
    pub steps: usize,
}

impl GridAxis {
    fn value(&self, i: usize) -> f64 {
        if self.steps <= 1 {
            self.min
        } else {
            self.min + (self.max - self.min) * i as f64 / (self.steps - 1) as f64
        }
    }
}

/// One evaluated pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorkspacePoint {
    /// Generalised coordinates (first `axes.len()` entries used).
    pub pose: [f64; MAX_DOF],
    /// Whether the pose belongs to the workspace (model valid and margin >= required).
    pub feasible: bool,
    /// Capacity margin at the required wrench (0 for invalid or degenerate poses).
    pub margin: f64,
}

/// Result of [`workspace_map`], in row-major grid order (last axis fastest).
#[derive(Debug, Clone, PartialEq)]
pub struct WorkspaceMap {
    /// The axes of the grid.
    pub axes: Vec<GridAxis>,
    /// All grid points.
    pub points: Vec<WorkspacePoint>,
}

impl WorkspaceMap {
    /// Fraction of grid points inside the workspace.
    pub fn feasible_fraction(&self) -> f64 {
        if self.points.is_empty() {
            return 0.0;
        }
        self.points.iter().filter(|p| p.feasible).count() as f64 / self.points.len() as f64
    }
}

/// Evaluates every grid pose: `model(pose)` returns the structure matrix (n x m) and the
/// external wrench (length n) at that pose, or `None` when the pose is invalid (then the point
/// is infeasible). A point is feasible when the capacity margin at `w_req` (None = origin) is
/// `>= required_margin` (degenerate zonotopes: exertable and `required_margin <= 0`).
#[allow(clippy::too_many_arguments)]
pub fn workspace_map<F>(
    axes: &[GridAxis],
    n: usize,
    m: usize,
    tau_min: &[f64],
    tau_max: &[f64],
    w_req: Option<&[f64]>,
    required_margin: f64,
    show_progress: bool,
    model: F,
) -> Result<WorkspaceMap, WecError>
where
    F: Fn(&[f64]) -> Option<(DMatrix<f64>, Vec<f64>)> + Sync,
{
    validate::size(n, m)?;
    validate::bounds(tau_min, tau_max, m)?;
    if axes.len() > MAX_DOF || axes.is_empty() {
        return Err(WecError::SizeMismatch {
            input: crate::Input::SubspaceMask,
            expected: n,
            got: axes.len(),
        });
    }
    let total: usize = axes.iter().map(|a| a.steps.max(1)).product();
    let bar = if show_progress {
        ProgressBar::new(total as u64)
    } else {
        ProgressBar::hidden()
    };
    if let Ok(style) = ProgressStyle::with_template("{bar:40} {pos}/{len} poses ({eta})") {
        bar.set_style(style);
    }
    let proto = WrenchZonotope::new(n, m)?;
    let points: Vec<WorkspacePoint> = (0..total)
        .into_par_iter()
        .map_init(
            || proto.clone(),
            |z, idx| {
                let mut pose = [0.0; MAX_DOF];
                let mut rem = idx;
                for (k, axis) in axes.iter().enumerate().rev() {
                    let steps = axis.steps.max(1);
                    pose[k] = axis.value(rem % steps);
                    rem /= steps;
                }
                let point = evaluate(
                    z,
                    &pose[..axes.len()],
                    tau_min,
                    tau_max,
                    w_req,
                    required_margin,
                    &model,
                );
                bar.inc(1);
                WorkspacePoint {
                    pose,
                    feasible: point.0,
                    margin: point.1,
                }
            },
        )
        .collect();
    bar.finish_and_clear();
    Ok(WorkspaceMap {
        axes: axes.to_vec(),
        points,
    })
}

#[allow(clippy::too_many_arguments)]
fn evaluate<F>(
    z: &mut WrenchZonotope,
    pose: &[f64],
    lo: &[f64],
    hi: &[f64],
    w_req: Option<&[f64]>,
    required: f64,
    model: &F,
) -> (bool, f64)
where
    F: Fn(&[f64]) -> Option<(DMatrix<f64>, Vec<f64>)>,
{
    let Some((s, w_ext)) = model(pose) else {
        return (false, 0.0);
    };
    if z.compute(s.as_view(), lo, hi, Some(&w_ext)).is_err() {
        return (false, 0.0);
    }
    match z.capacity_margin(w_req) {
        Ok(r) => match r.status {
            MarginStatus::Degenerate { feasible } => (feasible && required <= 0.0, 0.0),
            _ => (r.margin >= required, r.margin),
        },
        Err(_) => (false, 0.0),
    }
}

//! Stage 6: execution. Tension distribution over the healthy cables (`S tau = w`, the
//! cable wrench, by `cdpr_model::tension::TensionDistributor`) within the (degraded) bounds,
//! and motor torques from the winch model `T = I beta_dd + C beta_d + r tau` (thesis 2.10,
//! `cdpr_model::winch::Winch`). Allocation-free; the result is always finite.

use crate::kin::{CableMask, Kernel};
use crate::params::{MAX_CABLES, MAX_DOF, RobotParams};

/// Tension bounds in use for each cable (already tightened in the degraded state).
#[derive(Debug, Clone, Copy)]
pub struct Bounds {
    /// Lower bound, N.
    pub lo_n: [f64; MAX_CABLES],
    /// Upper bound, N.
    pub hi_n: [f64; MAX_CABLES],
}

impl Bounds {
    /// Bounds from the robot with the upper bound lowered by `margin` (fraction of the range):
    /// the degraded state after a break is stricter on the peak tension.
    pub fn from_robot(robot: &RobotParams, margin: f64) -> Self {
        let mut b = Bounds {
            lo_n: [0.0; MAX_CABLES],
            hi_n: [0.0; MAX_CABLES],
        };
        for i in 0..robot.n_cables {
            let c = &robot.cables[i];
            let span = c.tension_max_n - c.tension_min_n;
            b.lo_n[i] = c.tension_min_n;
            b.hi_n[i] = c.tension_max_n - margin * span;
        }
        b
    }
}

/// Distributes the cable wrench `w` (first dof entries: force N, and moments N m for rigid
/// bodies) over the cables in `healthy` at the pose of the estimate's kinematics, within
/// `bounds` (cdpr-model's exact distribution). Writes all `n_cables` entries of `out` (0 for
/// cables outside `healthy`). Returns `true` when `S tau = w` is met within the bounds; else
/// `out` holds cdpr-model's best effort within the bounds (finite).
pub(crate) fn distribute(
    kernel: &mut Kernel,
    healthy: CableMask,
    bounds: &Bounds,
    w: &[f64; MAX_DOF],
    out: &mut [f64; MAX_CABLES],
) -> bool {
    let n = kernel.dof();
    let m = kernel.kin.n_cables();
    let Kernel { kin, dist, .. } = kernel;
    distribute_at(dist, kin, healthy, bounds, &w[..n], &mut out[..m])
}

/// [`distribute`] at the pose of `kin` with the workspace `dist`.
pub(crate) fn distribute_at(
    dist: &mut cdpr_model::tension::TensionDistributor,
    kin: &cdpr_model::kinematics::Kinematics,
    healthy: CableMask,
    bounds: &Bounds,
    w: &[f64],
    out: &mut [f64],
) -> bool {
    let m = out.len();
    let r = dist.distribute_slice(
        kin.structure_slice(),
        &bounds.lo_n[..m],
        &bounds.hi_n[..m],
        w,
        healthy,
        out,
    );
    let feasible =
        matches!(r, Ok(r) if r.status == cdpr_model::tension::DistributionStatus::Feasible);
    for (i, t) in out.iter_mut().enumerate() {
        if healthy & (1u16 << i) == 0 {
            *t = 0.0;
        } else if !t.is_finite() || r.is_err() {
            *t = bounds.lo_n[i];
        }
    }
    feasible
}

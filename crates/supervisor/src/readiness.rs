//! Stage 7: readiness monitor. In nominal flight, for each cable: if it broke now, would a
//! recovery be feasible? Computed from the ellipse `v_f,max` when an ellipse planner exists,
//! the linear planner's residual capacity (WEC along the velocity with the remaining cables:
//! a braking force exists, thesis 4.3.2) when that failure has a residual workspace, and the
//! static-hold margin of the remaining cables at the current point and the braking stop point.
//! Allocation-free.

use nalgebra::Vector3;

use crate::exec::Bounds;
use crate::kin::{Kernel, full_mask};
use crate::output::{PlanKind, Readiness};
use crate::params::{MAX_CABLES, RobotParams, SupervisorConfig};
use crate::plan::{box_scale, clamp_to_box, hold_margin};

/// Fills `out` for the platform at `p` moving with `v`.
///
/// `vf_max` gives, per failed cable, the ellipse planner's maximum failure speed at `p`
/// (m/s, NaN when the ellipse branch is not available for that cable); `linear_brake_n` the
/// linear planner's braking capacity along the velocity (N, NaN when that failure has no
/// residual workspace, see `LinearBranch::brake_capacity_n`).
///
/// Branch per cable: `Ellipse` when `|v| <= v_f,max`; else `Linear` when a linear planner
/// exists and either a braking force exists now or the platform (or its braking stop point) is
/// statically holdable; else `Fallback` (warning raised).
#[allow(clippy::too_many_arguments)]
pub(crate) fn assess(
    kernel: &mut Kernel,
    robot: &RobotParams,
    cfg: &SupervisorConfig,
    bounds: &Bounds,
    p: &Vector3<f64>,
    v: &Vector3<f64>,
    vf_max: &[f64; MAX_CABLES],
    linear_brake_n: &[f64; MAX_CABLES],
    out: &mut Readiness,
) {
    let n = robot.n_cables;
    out.n_cables = n;
    out.warn_unrecoverable = false;
    let stop = clamp_to_box(
        robot,
        &(p + v * cfg.brake_time_constant_s),
        0.05 * box_scale(robot),
    );
    for j in 0..n {
        let healthy = full_mask(n) & !(1u16 << j);
        let here = hold_margin(kernel, robot, healthy, bounds, p);
        let there = hold_margin(kernel, robot, healthy, bounds, &stop);
        let margin = here.max(there);
        out.hold_margin[j] = margin;
        let vmax = vf_max[j];
        out.vf_max_m_s[j] = vmax;
        let lin = linear_brake_n[j];
        out.branch[j] = if vmax.is_finite() && v.norm() <= vmax {
            PlanKind::Ellipse
        } else if lin.is_finite() && (lin > 0.0 || margin >= 0.0) {
            PlanKind::Linear
        } else {
            PlanKind::Fallback
        };
        if out.branch[j] == PlanKind::Fallback {
            out.warn_unrecoverable = true;
        }
    }
}

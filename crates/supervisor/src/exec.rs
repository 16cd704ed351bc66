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

/// Bisection steps on the scale of the dynamic part of an infeasible wrench
/// ([`distribute_scaled`]): the scale is found to 2^-6 of its range.
pub(crate) const SCALE_BISECTION_STEPS: usize = 6;

/// Distributes `w` like [`distribute`]; when it is not feasible within `bounds`, scales back
/// its dynamic part: the largest `s` in [0, 1] (bisection, [`SCALE_BISECTION_STEPS`] steps)
/// with `w_static + s (w - w_static)` feasible, whose tensions go into `out`. When even
/// `w_static` is not feasible, `out` holds cdpr-model's best effort for `w_static`.
/// Returns `(clamped, s)`: `clamped` when `w` itself was not feasible. Allocation-free.
pub(crate) fn distribute_scaled(
    kernel: &mut Kernel,
    healthy: CableMask,
    bounds: &Bounds,
    w: &[f64; MAX_DOF],
    w_static: &[f64; MAX_DOF],
    weight: &[f64; MAX_DOF],
    out: &mut [f64; MAX_CABLES],
) -> (bool, f64) {
    if distribute(kernel, healthy, bounds, w, out) {
        return (false, 1.0);
    }
    if !distribute(kernel, healthy, bounds, w_static, out) {
        // not even the weight can be held here: the tensions within the bounds whose wrench
        // is nearest to `w` (weighted least squares, from the best effort for the weight)
        closest_wrench(kernel, healthy, bounds, w, weight, out);
        return (true, 0.0);
    }
    let n = kernel.dof();
    let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
    let mut trial = [0.0; MAX_CABLES];
    let mut ws = [0.0; MAX_DOF];
    for _ in 0..SCALE_BISECTION_STEPS {
        let mid = 0.5 * (lo + hi);
        for k in 0..n {
            ws[k] = w_static[k] + mid * (w[k] - w_static[k]);
        }
        if distribute(kernel, healthy, bounds, &ws, &mut trial) {
            lo = mid;
            *out = trial;
        } else {
            hi = mid;
        }
    }
    (true, lo)
}

/// Sweeps of the projected coordinate descent of [`closest_wrench`].
pub(crate) const CLOSEST_WRENCH_SWEEPS: usize = 40;

/// Tensions within `bounds` (cables in `healthy`; 0 for the others) whose wrench is nearest to
/// `w` in the weighted norm `sum_k weight_k (S tau - w)_k^2`: projected (cyclic) coordinate
/// descent on the convex box-constrained least squares from the tensions in `out` (clamped
/// into the bounds first), [`CLOSEST_WRENCH_SWEEPS`] sweeps; never worse than the start.
/// Uses the structure matrix of the estimate's kinematics. Allocation-free.
pub(crate) fn closest_wrench(
    kernel: &Kernel,
    healthy: CableMask,
    bounds: &Bounds,
    w: &[f64; MAX_DOF],
    weight: &[f64; MAX_DOF],
    out: &mut [f64; MAX_CABLES],
) {
    let n = kernel.dof();
    let m = kernel.kin.n_cables();
    let s = kernel.kin.structure_slice();
    let mut r = [0.0; MAX_DOF];
    for k in 0..n {
        r[k] = -w[k];
    }
    for i in 0..m {
        let t = if healthy & (1u16 << i) != 0 && out[i].is_finite() {
            out[i].clamp(bounds.lo_n[i], bounds.hi_n[i])
        } else if healthy & (1u16 << i) != 0 {
            bounds.lo_n[i]
        } else {
            0.0
        };
        out[i] = t;
        for k in 0..n {
            r[k] += s[i * n + k] * t;
        }
    }
    for _ in 0..CLOSEST_WRENCH_SWEEPS {
        for i in 0..m {
            if healthy & (1u16 << i) == 0 {
                continue;
            }
            let col = &s[i * n..(i + 1) * n];
            let mut a = 0.0;
            let mut g = 0.0;
            for k in 0..n {
                a += weight[k] * col[k] * col[k];
                g += weight[k] * col[k] * r[k];
            }
            if a <= 1e-300 {
                continue;
            }
            let t = (out[i] - g / a).clamp(bounds.lo_n[i], bounds.hi_n[i]);
            let d = t - out[i];
            if d != 0.0 {
                out[i] = t;
                for k in 0..n {
                    r[k] += col[k] * d;
                }
            }
        }
    }
}

//! Static tension distribution within per-cable limits: a clamped
//! minimum-norm method. Starting from the mid tensions, solve
//! `S tau = w` by the minimum-norm correction; cables that leave
//! `[tau_min, tau_max]` are clamped to the violated bound and removed from the
//! free set; repeat. It is a fast heuristic (no LP), exact when it reports
//! `Feasible` (the result satisfies `S tau = w` and the limits), but it can
//! report `Infeasible` for wrenches an LP would still find feasible near the
//! wrench-set boundary. Real-time safe (fixed capacity, no allocation).

use crate::MAX_CABLES;
use crate::error::{ModelError, check_slice};
use crate::kinematics::{Kinematics, check_out};
use crate::linalg::min_norm_tensions;
use crate::robot::Robot;

/// Outcome of [`distribute_tensions`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum DistributionStatus {
    /// `S tau = w` with every tension within its limits.
    Feasible,
    /// No distribution found (the returned tensions are clamped and do not
    /// reproduce the wrench).
    Infeasible,
}

/// Tensions `tau` (length m) with `S tau = w` and `tau_min <= tau <= tau_max`,
/// for the cable wrench `w` (length dof) at the pose of `ik`.
pub fn distribute_tensions(
    robot: &Robot,
    ik: &Kinematics,
    w: &[f64],
    tau_out: &mut [f64],
) -> Result<DistributionStatus, ModelError> {
    let n = robot.dof();
    let m = robot.n_cables();
    check_slice("w", w, n)?;
    check_out("tau_out", tau_out, m)?;
    let cab = robot.cables();
    let mut fixed = [0.0; MAX_CABLES];
    let mut free: u16 = crate::dynamics::all_cables(m);
    let s = ik.structure_slice();
    for _ in 0..=m {
        // solve for the deviation from the mid tensions: S (mid + d) = w
        let mut w_dev = [0.0; crate::MAX_DOF];
        w_dev[..n].copy_from_slice(w);
        let mut base = [0.0; MAX_CABLES];
        for i in 0..m {
            base[i] = if free & (1 << i) != 0 {
                0.5 * (cab[i].tension_min_n + cab[i].tension_max_n)
            } else {
                fixed[i]
            };
            if free & (1 << i) != 0 {
                for k in 0..n {
                    w_dev[k] -= s[i * n + k] * base[i];
                }
            }
        }
        let mut d = [0.0; MAX_CABLES];
        if free.count_ones() as usize >= n
            && min_norm_tensions(s, n, m, &w_dev[..n], free, &fixed[..m], &mut d[..m])
        {
            let mut worst: Option<(usize, f64, f64)> = None;
            for i in 0..m {
                tau_out[i] = if free & (1 << i) != 0 {
                    base[i] + d[i]
                } else {
                    fixed[i]
                };
                let (lo, hi) = (cab[i].tension_min_n, cab[i].tension_max_n);
                let viol = (lo - tau_out[i]).max(tau_out[i] - hi);
                if free & (1 << i) != 0
                    && viol > 1e-9 * hi
                    && worst.is_none_or(|(_, v, _)| viol > v)
                {
                    worst = Some((i, viol, if tau_out[i] < lo { lo } else { hi }));
                }
            }
            match worst {
                None => return Ok(DistributionStatus::Feasible),
                Some((i, _, bound)) => {
                    free &= !(1 << i);
                    fixed[i] = bound;
                }
            }
        } else {
            break;
        }
    }
    for i in 0..m {
        tau_out[i] = tau_out[i].clamp(cab[i].tension_min_n, cab[i].tension_max_n);
    }
    Ok(DistributionStatus::Infeasible)
}

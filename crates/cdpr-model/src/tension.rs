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
    let all = crate::dynamics::all_cables(robot.n_cables());
    distribute_tensions_over(robot, ik, w, all, tau_out)
}

/// [`distribute_tensions`] over the cables in `active` (bit mask) only: the others carry
/// nothing (`tau_out[i] = 0`, e.g. a cable known to be cut). Allocation free.
pub fn distribute_tensions_over(
    robot: &Robot,
    ik: &Kinematics,
    w: &[f64],
    active: u16,
    tau_out: &mut [f64],
) -> Result<DistributionStatus, ModelError> {
    let n = robot.dof();
    let m = robot.n_cables();
    check_slice("w", w, n)?;
    check_out("tau_out", tau_out, m)?;
    let cab = robot.cables();
    let mut fixed = [0.0; MAX_CABLES];
    let mut free: u16 = active & crate::dynamics::all_cables(m);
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
        tau_out[i] = if active & (1 << i) != 0 {
            tau_out[i].clamp(cab[i].tension_min_n, cab[i].tension_max_n)
        } else {
            0.0
        };
    }
    Ok(DistributionStatus::Infeasible)
}

/// Result of [`static_equilibrium`]: the platform at rest at a pose under gravity alone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaticEquilibrium {
    /// [`DistributionStatus::Feasible`]: `tension_n` holds the platform at rest with every
    /// cable within its limits.
    pub status: DistributionStatus,
    /// Tensions found by [`distribute_tensions`] (clamped to the limits when infeasible), N.
    pub tension_n: [f64; MAX_CABLES],
    /// When infeasible: the cable whose active limit blocks the equilibrium most (the largest
    /// reduction of the residual wrench `|S tau - w|^2` per newton if that limit were moved),
    /// and whether it is its lower limit (`true`: the cable would have to go slacker than
    /// `tension_min_n`, i.e. the pose needs it slack) or its upper one.
    pub blocking: Option<(usize, bool)>,
    /// Norm of the residual wrench `|S tau - w|` of `tension_n` (N, N m mixed for rigid
    /// bodies); 0 up to rounding when feasible.
    pub residual: f64,
}

/// Static equilibrium at `pose` (length dof): the cable wrench `w = -m g` (the gravity
/// wrench acts at the centre of mass, so it has no moment) distributed over the cables by the
/// one tension distribution of this crate, [`distribute_tensions`]. `ik` is updated to
/// `pose`. Allocation free.
///
/// # Errors
/// [`ModelError`] when `pose` has the wrong length or is not finite.
pub fn static_equilibrium(
    robot: &Robot,
    ik: &mut Kinematics,
    pose: &[f64],
) -> Result<StaticEquilibrium, ModelError> {
    let n = robot.dof();
    let m = robot.n_cables();
    check_slice("pose", pose, n)?;
    ik.update(pose)?;
    let g = robot.gravity_in_world_m_s2() * robot.mass_kg();
    let mut w = [0.0; crate::MAX_DOF];
    // cable wrench balancing gravity: S tau = -m g (translation rows first)
    for k in 0..robot.motion().point_dim().min(n) {
        w[k] = -g[k];
    }
    let mut tau = [0.0; MAX_CABLES];
    let status = distribute_tensions(robot, ik, &w[..n], &mut tau[..m])?;
    let s = ik.structure_slice();
    let mut e = [0.0; crate::MAX_DOF];
    for (k, ek) in e.iter_mut().enumerate().take(n) {
        *ek = -w[k];
        for (i, t) in tau.iter().enumerate().take(m) {
            *ek += s[i * n + k] * t;
        }
    }
    let residual = e[..n].iter().map(|x| x * x).sum::<f64>().sqrt();
    let mut blocking = None;
    if status == DistributionStatus::Infeasible {
        let cab = robot.cables();
        let mut best = 0.0;
        for i in 0..m {
            // d|e|^2 / d tau_i = 2 (S^T e)_i: moving tau_i against this gradient reduces the
            // residual; it is blocked when the tension sits at the limit in that direction
            let grad: f64 = (0..n).map(|k| s[i * n + k] * e[k]).sum();
            let at_lo = tau[i] <= cab[i].tension_min_n && grad > 0.0;
            let at_hi = tau[i] >= cab[i].tension_max_n && grad < 0.0;
            if (at_lo || at_hi) && grad.abs() > best {
                best = grad.abs();
                blocking = Some((i, at_lo));
            }
        }
    }
    Ok(StaticEquilibrium {
        status,
        tension_n: tau,
        blocking,
        residual,
    })
}

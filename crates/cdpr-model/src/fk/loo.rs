//! Leave-one-out forward kinematics: the break-consistency check of thesis
//! ch. 1.1. For each cable k, the pose is solved from all the other cables
//! and the length of cable k predicted at that pose is compared with its
//! measured length. A healthy, taut cable gives a residual near zero; a
//! broken or slack cable (whose winch no longer measures the geometric
//! length) stands out, while the other leave-one-out solutions are
//! corrupted by it.

use super::closed::{FkStatus, closed_form_fk};
use super::lm::{LmOptions, LmSolver};
use crate::error::{ModelError, check_slice};
use crate::kinematics::Kinematics;
use crate::robot::Robot;
use crate::{MAX_CABLES, MAX_DOF};
use nalgebra::Vector3;

/// Result of a leave-one-out evaluation (fixed capacity, cables numbered from 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LeaveOneOut {
    /// Number of cables m.
    pub n_cables: usize,
    /// `residual_m[k] = L_k(x_hat_k) - L_k,meas`, x_hat_k solved without cable k, m.
    pub residual_m: [f64; MAX_CABLES],
    /// FK status of each leave-one-out solve.
    pub status: [FkStatus; MAX_CABLES],
    /// RMS length misfit of the other cables at the pose solved without cable k, m
    /// (always ~0 when m = dof + 1: the remaining system is square).
    pub fit_rms_m: [f64; MAX_CABLES],
    /// Pose solved without cable k (first dof entries).
    pub pose: [[f64; MAX_DOF]; MAX_CABLES],
}

impl LeaveOneOut {
    /// Largest |residual| over the solved leave-one-out cases, m: the detection
    /// statistic (any inconsistent cable makes it non-zero).
    pub fn max_abs_residual_m(&self) -> f64 {
        (0..self.n_cables)
            .filter(|&k| matches!(self.status[k], FkStatus::Solved | FkStatus::Ambiguous))
            .map(|k| self.residual_m[k].abs())
            .fold(0.0, f64::max)
    }

    /// Isolation: the cable whose removal leaves the most consistent set (smallest
    /// `fit_rms_m`), with its residual. Needs m >= dof + 2 (with m = dof + 1 every
    /// remaining set is square and fits exactly, so a single bad cable can be
    /// detected but not isolated): returns `None` then.
    pub fn isolate(&self, dof: usize) -> Option<(usize, f64)> {
        if self.n_cables < dof + 2 {
            return None;
        }
        (0..self.n_cables)
            .filter(|&k| matches!(self.status[k], FkStatus::Solved | FkStatus::Ambiguous))
            .min_by(|&a, &b| self.fit_rms_m[a].total_cmp(&self.fit_rms_m[b]))
            .map(|k| (k, self.residual_m[k]))
    }
}

/// Preallocated leave-one-out solver. Uses the closed form when the
/// remaining cables are exactly DOF point-mass cables, LM (warm-started from
/// the hint) otherwise. Real-time safe after construction; the LM path costs
/// m least-squares solves.
#[derive(Debug, Clone)]
pub struct LeaveOneOutSolver {
    robot: Robot,
    lm: LmSolver,
    ik: Kinematics,
}

impl LeaveOneOutSolver {
    /// Allocate for `robot` (clones the description once).
    pub fn new(robot: &Robot) -> Self {
        Self::with_options(robot, LmOptions::default())
    }

    /// Allocate with explicit options of the least-squares solves (e.g. a few iterations
    /// warm-started from the previous estimate in a real-time loop).
    pub fn with_options(robot: &Robot, options: LmOptions) -> Self {
        Self {
            robot: robot.clone(),
            lm: LmSolver::with_options(robot, options),
            ik: Kinematics::new(robot),
        }
    }

    /// Evaluate with measured lengths (length m) and a pose hint (length
    /// dof, e.g. the previous estimate). Robots with m - 1 < dof cables give
    /// `Degenerate` statuses.
    pub fn evaluate(&mut self, lengths_m: &[f64], hint: &[f64]) -> Result<LeaveOneOut, ModelError> {
        let all = ((1u32 << self.robot.n_cables()) - 1) as u16;
        self.evaluate_over(lengths_m, all, hint)
    }

    /// [`evaluate`](Self::evaluate) over the cables in `active` only (bit i = cable i, e.g.
    /// all but a cable known to be cut): case k solves without cable k from the other active
    /// cables. Cables outside `active` get `Degenerate` and NaN residuals; the closed form is
    /// used when exactly dof + 1 point-mass cables are active.
    pub fn evaluate_over(
        &mut self,
        lengths_m: &[f64],
        active: u16,
        hint: &[f64],
    ) -> Result<LeaveOneOut, ModelError> {
        let m = self.robot.n_cables();
        let n = self.robot.dof();
        check_slice("lengths_m", lengths_m, m)?;
        check_slice("hint", hint, n)?;
        let all: u16 = ((1u32 << m) - 1) as u16;
        let active = active & all;
        let n_active = active.count_ones() as usize;
        let mut out = LeaveOneOut {
            n_cables: m,
            residual_m: [f64::NAN; MAX_CABLES],
            status: [FkStatus::Degenerate; MAX_CABLES],
            fit_rms_m: [f64::NAN; MAX_CABLES],
            pose: [[0.0; MAX_DOF]; MAX_CABLES],
        };
        if n_active < n + 1 {
            return Ok(out);
        }
        let point_mass = self.lm.is_point_mass();
        let closed = point_mass && n_active == n + 1;
        for k in 0..m {
            if active & (1 << k) == 0 {
                continue;
            }
            let mut x = [0.0; MAX_DOF];
            let mut fit = 0.0;
            let status = if closed {
                let mut idx = [0usize; MAX_DOF];
                for (c, i) in (0..m)
                    .filter(|&i| i != k && active & (1 << i) != 0)
                    .enumerate()
                {
                    idx[c] = i;
                }
                let h = Vector3::new(hint[0], hint[1], if n == 3 { hint[2] } else { 0.0 });
                let r = closed_form_fk(&self.robot, &idx[..n], lengths_m, Some(&h));
                x[..n].copy_from_slice(&r.position_in_world.as_slice()[..n]);
                r.status
            } else {
                // inputs checked above; the solver's kinematics are not read
                let (rep, _) = self
                    .lm
                    .solve_pose(lengths_m, active & !(1 << k), hint, &mut x[..n]);
                fit = rep.residual_rms_m;
                rep.status
            };
            if point_mass {
                // the length of cable k alone, as `Kinematics::update` computes it (2.1)
                let p = if n == 3 {
                    Vector3::new(x[0], x[1], x[2])
                } else {
                    Vector3::new(x[0], x[1], 0.0)
                };
                let s = self.ik.anchors_in_world()[k] - p - self.ik.lever_arms_in_world()[k];
                out.residual_m[k] = s.norm() - lengths_m[k];
            } else if self.ik.update(&x[..n]).is_ok() {
                out.residual_m[k] = self.ik.lengths_m()[k] - lengths_m[k];
            }
            out.status[k] = status;
            out.fit_rms_m[k] = fit;
            out.pose[k] = x;
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn robot(name: &str) -> Robot {
        let path = format!(
            "{}/../../configs/robots/{name}.toml",
            env!("CARGO_MANIFEST_DIR")
        );
        Robot::from_toml_path(path).unwrap()
    }

    /// Over a cable subset: the masked-out cable is not evaluated, and the case without a
    /// corrupted cable recovers the true pose, so its residual is minus the corruption (the
    /// oracle is the corruption itself). Closed form (dof + 1 active point-mass cables) and
    /// LM (rigid body) paths.
    #[test]
    fn evaluate_over_excludes_masked_cables_and_names_the_corrupted_one() {
        for (name, delta) in [("planar_square_4", 0.03), ("ipanema_8", 0.02)] {
            let r = robot(name);
            let (n, m) = (r.dof(), r.n_cables());
            let mut x = [0.0; MAX_DOF];
            x[..n].copy_from_slice(r.home_pose());
            x[0] += 0.05;
            let mut ik = Kinematics::new(&r);
            ik.update(&x[..n]).unwrap();
            let mut l = [0.0; MAX_CABLES];
            l[..m].copy_from_slice(ik.lengths_m());
            let all = ((1u32 << m) - 1) as u16;
            let mut solver = LeaveOneOutSolver::new(&r);
            // all cables: the same answer as `evaluate`
            let a = solver.evaluate_over(&l[..m], all, &x[..n]).unwrap();
            let b = solver.evaluate(&l[..m], &x[..n]).unwrap();
            // (NaN entries: compare the printed values)
            assert_eq!(format!("{a:?}"), format!("{b:?}"), "{name}");
            let bad = 1;
            l[bad] += delta;
            let active = all & !(1 << (m - 1));
            let r_over = solver.evaluate_over(&l[..m], active, &x[..n]).unwrap();
            assert_eq!(r_over.status[m - 1], FkStatus::Degenerate, "{name}");
            assert!(r_over.residual_m[m - 1].is_nan(), "{name}");
            assert!(
                (r_over.residual_m[bad] + delta).abs() < 1e-6,
                "{name}: {}",
                r_over.residual_m[bad]
            );
            for k in 0..n {
                assert!((r_over.pose[bad][k] - x[k]).abs() < 1e-6, "{name} pose {k}");
            }
        }
    }
}

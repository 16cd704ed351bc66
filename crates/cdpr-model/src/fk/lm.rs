//! Least-squares forward kinematics (Levenberg-Marquardt) for redundant
//! robots and rigid bodies: minimise sum_i (L_i(x) - L_i,meas)^2 over the
//! active cables. The residual Jacobian w.r.t. a twist increment is
//! `dL/dx = -S^T` (see [`crate::kinematics`]); steps update the pose with
//! [`crate::rotation::apply_twist`]. Allocation-free after construction.

use super::closed::FkStatus;
use crate::error::{ModelError, check_slice};
use crate::kinematics::Kinematics;
use crate::robot::Robot;
use crate::rotation::apply_twist;
use crate::{MAX_CABLES, MAX_DOF};

/// Tuning of the LM iteration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LmOptions {
    /// Maximum iterations.
    pub max_iterations: usize,
    /// Stop when the step norm (m / rad) falls below this.
    pub step_tolerance: f64,
    /// Stop when the RMS length residual (m) falls below this.
    pub residual_tolerance_m: f64,
    /// Initial damping factor lambda.
    pub initial_lambda: f64,
}

impl Default for LmOptions {
    fn default() -> Self {
        Self {
            max_iterations: 50,
            step_tolerance: 1e-12,
            residual_tolerance_m: 1e-12,
            initial_lambda: 1e-3,
        }
    }
}

/// Result of a least-squares solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LmReport {
    /// `Solved` (converged), `NotConverged`, `Degenerate` (singular normal
    /// equations / fewer active cables than DOF).
    pub status: FkStatus,
    /// Iterations used.
    pub iterations: usize,
    /// RMS of the length residuals over the active cables at the solution, m.
    pub residual_rms_m: f64,
}

/// Preallocated Levenberg-Marquardt forward-kinematics solver.
#[derive(Debug, Clone)]
pub struct LmSolver {
    /// The current iterate's and the trial's kinematics; `cur` indexes the current one (an
    /// accepted trial flips the index instead of moving the buffers).
    ik: [Kinematics; 2],
    cur: usize,
    options: LmOptions,
}

impl LmSolver {
    /// Allocate for `robot` with default options.
    pub fn new(robot: &Robot) -> Self {
        Self::with_options(robot, LmOptions::default())
    }
    /// Allocate with explicit options.
    pub fn with_options(robot: &Robot, options: LmOptions) -> Self {
        let k = Kinematics::new(robot);
        Self {
            ik: [k.clone(), k],
            cur: 0,
            options,
        }
    }

    /// Kinematics at the last solution (lengths, S).
    pub fn kinematics(&self) -> &Kinematics {
        &self.ik[self.cur]
    }

    /// Options in use.
    pub fn options(&self) -> LmOptions {
        self.options
    }

    /// Replaces the options (e.g. fewer iterations for a warm-started per-cycle solve than for
    /// a cold start). Does not allocate.
    pub fn set_options(&mut self, options: LmOptions) {
        self.options = options;
    }

    /// Solve for the pose from `lengths_m` (length m) using the cables whose
    /// bit is set in `active` (bit i = cable i), starting from `x0` (warm
    /// start, length dof). Writes the pose into `x_out`. Real-time safe.
    pub fn solve(
        &mut self,
        lengths_m: &[f64],
        active: u16,
        x0: &[f64],
        x_out: &mut [f64],
    ) -> Result<LmReport, ModelError> {
        let n = self.ik[self.cur].dof();
        let m = self.ik[self.cur].n_cables();
        check_slice("lengths_m", lengths_m, m)?;
        check_slice("x0", x0, n)?;
        if x_out.len() != n {
            return Err(ModelError::SizeMismatch {
                input: "x_out",
                found: x_out.len(),
                required: n,
            });
        }
        let active = active & ((1u16 << m) - 1);
        let n_active = active.count_ones() as usize;
        x_out.copy_from_slice(x0);
        self.ik[self.cur].update(x0)?;
        let mut cost = cost_of(&self.ik[self.cur], lengths_m, active);
        let rms = |c: f64| (c / n_active.max(1) as f64).sqrt();
        if n_active < n {
            return Ok(LmReport {
                status: FkStatus::Degenerate,
                iterations: 0,
                residual_rms_m: rms(cost),
            });
        }
        let mut lambda = self.options.initial_lambda;
        let mut cand = [0.0; MAX_DOF];
        for it in 0..self.options.max_iterations {
            if rms(cost) < self.options.residual_tolerance_m {
                return Ok(report(FkStatus::Solved, it, rms(cost)));
            }
            // normal equations: (A + lambda diag A) d = g with A = S_a S_a^T, g = S_a r
            // (residual r_i = L_i - L_meas; dr/dd = -s_i^T, so J_r^T J_r = S S^T, -J_r^T r = S r)
            let mut a = [[0.0; MAX_DOF]; MAX_DOF];
            let mut g = [0.0; MAX_DOF];
            for i in 0..m {
                if active & (1 << i) == 0 {
                    continue;
                }
                let ik = &self.ik[self.cur];
                let s = ik.structure_column(i);
                let r = ik.lengths_m()[i] - lengths_m[i];
                for p in 0..n {
                    g[p] += s[p] * r;
                    for q in 0..n {
                        a[p][q] += s[p] * s[q];
                    }
                }
            }
            let mut improved = false;
            for _ in 0..12 {
                let mut d = g;
                if !damped_solve(&a, lambda, &mut d, n) {
                    lambda *= 10.0;
                    continue;
                }
                let step: f64 = d[..n].iter().map(|v| v * v).sum::<f64>().sqrt();
                if step < self.options.step_tolerance {
                    // converged: the step would not move the pose (skips the trial
                    // evaluations a rounding-level cost change would reject)
                    return Ok(report(FkStatus::Solved, it, rms(cost)));
                }
                let trial = 1 - self.cur;
                apply_twist(self.ik[trial].motion(), x_out, &d[..n], &mut cand[..n]);
                if self.ik[trial].update(&cand[..n]).is_err() {
                    lambda *= 10.0;
                    continue;
                }
                let c_new = cost_of(&self.ik[trial], lengths_m, active);
                if c_new < cost {
                    x_out.copy_from_slice(&cand[..n]);
                    self.cur = trial;
                    cost = c_new;
                    lambda = (lambda * 0.3).max(1e-12);
                    improved = true;
                    if step < self.options.step_tolerance {
                        return Ok(report(FkStatus::Solved, it + 1, rms(cost)));
                    }
                    break;
                }
                lambda *= 10.0;
            }
            if !improved {
                // no descent possible: at a (local) minimum of the cost
                let status = if lambda > 1e10 && rms(cost) > 1e-6 {
                    FkStatus::NotConverged
                } else {
                    FkStatus::Solved
                };
                return Ok(report(status, it + 1, rms(cost)));
            }
        }
        Ok(report(
            FkStatus::NotConverged,
            self.options.max_iterations,
            rms(cost),
        ))
    }
}

/// Solves the damped normal equations `(A + lambda (diag A + 1e-12)) d = g` in place (`g`
/// becomes `d`) by Cholesky: the matrix is symmetric positive definite whenever the active
/// structure columns span the twist space. Returns `false` when it is not (numerically) or
/// the result is not finite. Only the lower triangle of `a` is read.
fn damped_solve(
    a: &[[f64; MAX_DOF]; MAX_DOF],
    lambda: f64,
    g: &mut [f64; MAX_DOF],
    n: usize,
) -> bool {
    let mut l = [[0.0; MAX_DOF]; MAX_DOF];
    let mut scale = 0.0f64;
    for p in 0..n {
        scale = scale.max(a[p][p].abs());
    }
    if !(scale > 0.0 && scale.is_finite()) {
        return false;
    }
    let tol = scale * 1e-13;
    for p in 0..n {
        for q in 0..=p {
            let mut v = a[p][q];
            if p == q {
                v += lambda * (a[p][p] + 1e-12);
            }
            for k in 0..q {
                v -= l[p][k] * l[q][k];
            }
            if p == q {
                if v.is_nan() || v <= tol {
                    return false;
                }
                l[p][p] = v.sqrt();
            } else {
                l[p][q] = v / l[q][q];
            }
        }
    }
    // forward (L y = g) and back (L^T d = y) substitution
    for p in 0..n {
        let mut v = g[p];
        for k in 0..p {
            v -= l[p][k] * g[k];
        }
        g[p] = v / l[p][p];
    }
    for p in (0..n).rev() {
        let mut v = g[p];
        for k in p + 1..n {
            v -= l[k][p] * g[k];
        }
        g[p] = v / l[p][p];
    }
    g[..n].iter().all(|v| v.is_finite())
}

fn report(status: FkStatus, iterations: usize, residual_rms_m: f64) -> LmReport {
    LmReport {
        status,
        iterations,
        residual_rms_m,
    }
}

fn cost_of(ik: &Kinematics, lengths_m: &[f64], active: u16) -> f64 {
    let mut c = 0.0;
    for i in 0..ik.n_cables().min(MAX_CABLES) {
        if active & (1 << i) != 0 {
            let r = ik.lengths_m()[i] - lengths_m[i];
            c += r * r;
        }
    }
    c
}

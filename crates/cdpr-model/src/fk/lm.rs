//! Least-squares forward kinematics (Levenberg-Marquardt) for redundant
//! robots and rigid bodies: minimise sum_i (L_i(x) - L_i,meas)^2 over the
//! active cables. The residual Jacobian w.r.t. a twist increment is
//! `dL/dx = -S^T` (see [`crate::kinematics`]); steps update the pose with
//! [`crate::rotation::apply_twist`]. Allocation-free after construction.
//!
//! Point masses (2 or 3 unknowns, the per-cycle estimate of the supervisor) take a
//! fixed-size path: the same iteration (same damping schedule, acceptance and stopping
//! rules) on `[f64; D]` arrays (`D` = dof known at compile time), the trial steps evaluating
//! the cable vectors and lengths of the active cables only, the normal equations built once
//! per accepted iterate and solved by the 2x2 / 3x3 adjugate, and the kinematics buffer
//! updated once, at the solution. It agrees with the general path to rounding (tested).

use super::closed::FkStatus;
use crate::error::{ModelError, check_slice};
use crate::kinematics::{Kinematics, MIN_LENGTH_M};
use crate::robot::{MotionType, Robot};
use crate::rotation::apply_twist;
use crate::{MAX_CABLES, MAX_DOF};
use nalgebra::Vector3;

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
    /// The point-mass path's current and trial iterates (indexed like `ik`).
    point: [PointEval; 2],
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
            point: [PointEval::default(); 2],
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

    /// The lengths, warm start and output of [`Self::solve`] / [`Self::solve_pose_only`]
    /// have the robot's sizes.
    fn check_io(&self, lengths_m: &[f64], x0: &[f64], x_out: &[f64]) -> Result<(), ModelError> {
        let n = self.ik[self.cur].dof();
        check_slice("lengths_m", lengths_m, self.ik[self.cur].n_cables())?;
        check_slice("x0", x0, n)?;
        if x_out.len() != n {
            return Err(ModelError::SizeMismatch {
                input: "x_out",
                found: x_out.len(),
                required: n,
            });
        }
        Ok(())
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
        self.check_io(lengths_m, x0, x_out)?;
        let (report, synced) = self.solve_pose(lengths_m, active, x0, x_out);
        if !synced {
            // the kinematics at the solution (the fixed-size path evaluates only what it needs)
            self.ik[self.cur].update(x_out)?;
        }
        Ok(report)
    }

    /// [`Self::solve`] for callers that need the pose alone (a per-cycle estimate): the same
    /// iteration, checks, status and pose, but for point masses (the fixed-size path)
    /// [`Self::kinematics`] is not updated at the solution (it stays at an earlier iterate;
    /// rigid bodies: at the solution, as with `solve`). Real-time safe.
    pub fn solve_pose_only(
        &mut self,
        lengths_m: &[f64],
        active: u16,
        x0: &[f64],
        x_out: &mut [f64],
    ) -> Result<LmReport, ModelError> {
        self.check_io(lengths_m, x0, x_out)?;
        Ok(self.solve_pose(lengths_m, active, x0, x_out).0)
    }

    /// [`Self::solve`] with the inputs already checked, leaving [`Self::kinematics`] at the solution
    /// only when the second value is `true` (the general path); the fixed-size point-mass
    /// path leaves it at an earlier pose (for callers that need the pose alone).
    pub(crate) fn solve_pose(
        &mut self,
        lengths_m: &[f64],
        active: u16,
        x0: &[f64],
        x_out: &mut [f64],
    ) -> (LmReport, bool) {
        let m = self.ik[self.cur].n_cables();
        let active = active & ((1u16 << m) - 1);
        match self.ik[self.cur].motion() {
            MotionType::PlanarPointMass => {
                (self.solve_point::<2>(lengths_m, active, x0, x_out), false)
            }
            MotionType::SpatialPointMass => {
                (self.solve_point::<3>(lengths_m, active, x0, x_out), false)
            }
            MotionType::PlanarRigidBody | MotionType::SpatialRigidBody => {
                (self.solve_general(lengths_m, active, x0, x_out), true)
            }
        }
    }

    /// Whether the robot is a point mass (the fixed-size path).
    pub(crate) fn is_point_mass(&self) -> bool {
        !self.ik[self.cur].motion().is_rigid()
    }

    /// The general iteration (any motion type), inputs checked by [`Self::solve`].
    fn solve_general(
        &mut self,
        lengths_m: &[f64],
        active: u16,
        x0: &[f64],
        x_out: &mut [f64],
    ) -> LmReport {
        let n = self.ik[self.cur].dof();
        let m = self.ik[self.cur].n_cables();
        let n_active = active.count_ones() as usize;
        x_out.copy_from_slice(x0);
        // sizes checked by `solve`: the update cannot fail
        let _ = self.ik[self.cur].update(x0);
        let mut cost = cost_of(&self.ik[self.cur], lengths_m, active);
        let rms = |c: f64| (c / n_active.max(1) as f64).sqrt();
        if n_active < n {
            return report(FkStatus::Degenerate, 0, rms(cost));
        }
        let mut lambda = self.options.initial_lambda;
        let mut cand = [0.0; MAX_DOF];
        for it in 0..self.options.max_iterations {
            if rms(cost) < self.options.residual_tolerance_m {
                return report(FkStatus::Solved, it, rms(cost));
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
                if !damped_solve::<MAX_DOF>(&a, lambda, &mut d, n) {
                    lambda *= 10.0;
                    continue;
                }
                let step: f64 = d[..n].iter().map(|v| v * v).sum::<f64>().sqrt();
                if step < self.options.step_tolerance {
                    // converged: the step would not move the pose (skips the trial
                    // evaluations a rounding-level cost change would reject)
                    return report(FkStatus::Solved, it, rms(cost));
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
                        return report(FkStatus::Solved, it + 1, rms(cost));
                    }
                    break;
                }
                lambda *= 10.0;
            }
            if !improved {
                // no descent possible: at a (local) minimum of the cost
                return report(stalled_status(lambda, rms(cost)), it + 1, rms(cost));
            }
        }
        report(
            FkStatus::NotConverged,
            self.options.max_iterations,
            rms(cost),
        )
    }

    /// The fixed-size iteration of a point mass with `D` unknowns (2 planar, 3 spatial),
    /// inputs checked by [`Self::solve`]; the same operations as [`Self::solve_general`]:
    /// `s_i = a_i - p - r_i`, `L_i = |s_i|`, `u_i = s_i / L_i` (0 below [`MIN_LENGTH_M`]).
    /// Leaves the kinematics buffers to the caller.
    fn solve_point<const D: usize>(
        &mut self,
        lengths_m: &[f64],
        active: u16,
        x0: &[f64],
        x_out: &mut [f64],
    ) -> LmReport {
        let options = self.options;
        let ik = &self.ik[self.cur];
        let (anchors, attach) = (ik.anchors_in_world(), ik.lever_arms_in_world());
        // the active cables, in cable order (the sums run in the general path's order)
        let mut anchor = [Vector3::zeros(); MAX_CABLES];
        let mut rho = [Vector3::zeros(); MAX_CABLES];
        let mut meas = [0.0; MAX_CABLES];
        let mut na = 0usize;
        for i in 0..ik.n_cables().min(MAX_CABLES) {
            if active & (1 << i) != 0 {
                anchor[na] = anchors[i];
                rho[na] = attach[i];
                meas[na] = lengths_m[i];
                na += 1;
            }
        }
        // cable vectors and lengths at a point; returns the cost sum (L_i - L_meas,i)^2
        let eval = |x: &[f64; D], ev: &mut PointEval| {
            let mut p = Vector3::zeros();
            for k in 0..D {
                p[k] = x[k];
            }
            let mut c = 0.0;
            for k in 0..na {
                let s = anchor[k] - p - rho[k];
                let l = s.norm();
                ev.s[k] = s;
                ev.l[k] = l;
                let r = l - meas[k];
                c += r * r;
            }
            c
        };
        let mut x = [0.0; D];
        x.copy_from_slice(x0);
        let ev = &mut self.point;
        let mut cur = 0usize;
        let mut cost = eval(&x, &mut ev[cur]);
        let rms = |c: f64| (c / na.max(1) as f64).sqrt();
        let done = |x_out: &mut [f64], x: &[f64; D], status, it, c: f64| {
            x_out.copy_from_slice(x);
            report(status, it, rms(c))
        };
        if na < D {
            return done(x_out, &x, FkStatus::Degenerate, 0, cost);
        }
        let mut lambda = options.initial_lambda;
        let step_tol2 = options.step_tolerance * options.step_tolerance;
        for it in 0..options.max_iterations {
            if rms(cost) < options.residual_tolerance_m {
                return done(x_out, &x, FkStatus::Solved, it, cost);
            }
            // normal equations (A + lambda diag A) d = g, A = S_a S_a^T, g = S_a r
            let mut a = [[0.0; D]; D];
            let mut g = [0.0; D];
            let e = &ev[cur];
            for k in 0..na {
                let l = e.l[k];
                let u = if l > MIN_LENGTH_M {
                    e.s[k] * (1.0 / l)
                } else {
                    Vector3::zeros()
                };
                let r = l - meas[k];
                for p in 0..D {
                    g[p] += u[p] * r;
                    for q in p..D {
                        a[p][q] += u[p] * u[q];
                    }
                }
            }
            let mut improved = false;
            for _ in 0..12 {
                let mut d = g;
                if !damped_solve_small::<D>(&a, lambda, &mut d) {
                    lambda *= 10.0;
                    continue;
                }
                let step2: f64 = d.iter().map(|v| v * v).sum::<f64>();
                if step2 < step_tol2 {
                    return done(x_out, &x, FkStatus::Solved, it, cost);
                }
                let mut cand = [0.0; D];
                for k in 0..D {
                    cand[k] = x[k] + d[k];
                }
                let trial = 1 - cur;
                let c_new = eval(&cand, &mut ev[trial]);
                if c_new < cost {
                    x = cand;
                    cur = trial;
                    cost = c_new;
                    lambda = (lambda * 0.3).max(1e-12);
                    improved = true;
                    break;
                }
                lambda *= 10.0;
            }
            if !improved {
                return done(x_out, &x, stalled_status(lambda, rms(cost)), it + 1, cost);
            }
        }
        done(
            x_out,
            &x,
            FkStatus::NotConverged,
            options.max_iterations,
            cost,
        )
    }
}

/// The damped normal equations of the fixed-size path, `(A + lambda (diag A + 1e-12)) d = g`
/// for `D` = 2 or 3, solved in place (`g` becomes `d`) by the adjugate: one reciprocal of the
/// determinant instead of the Cholesky's chain of square roots and divisions. Only the upper
/// triangle of `a` is read. Returns `false` where [`damped_solve`] does: a Cholesky pivot
/// (the ratio of successive leading minors) at or below `1e-13 max_p |A_pp|`, or a result
/// that is not finite. Other `D` go to [`damped_solve`].
fn damped_solve_small<const D: usize>(a: &[[f64; D]; D], lambda: f64, g: &mut [f64; D]) -> bool {
    let mut scale = 0.0f64;
    for p in 0..D {
        scale = scale.max(a[p][p].abs());
    }
    if !(scale > 0.0 && scale.is_finite()) {
        return false;
    }
    let tol = scale * 1e-13;
    let dg = |p: usize| a[p][p] + lambda * (a[p][p] + 1e-12);
    let ok = |v: f64, minor: f64| !v.is_nan() && v > tol * minor;
    match D {
        2 => {
            let (m00, m01, m11) = (dg(0), a[0][1], dg(1));
            let det = m00 * m11 - m01 * m01;
            if !(ok(m00, 1.0) && ok(det, m00)) {
                return false;
            }
            let inv = 1.0 / det;
            let (g0, g1) = (g[0], g[1]);
            g[0] = (m11 * g0 - m01 * g1) * inv;
            g[1] = (m00 * g1 - m01 * g0) * inv;
        }
        3 => {
            let (m00, m01, m02) = (dg(0), a[0][1], a[0][2]);
            let (m11, m12, m22) = (dg(1), a[1][2], dg(2));
            let c00 = m11 * m22 - m12 * m12;
            let c01 = m02 * m12 - m01 * m22;
            let c02 = m01 * m12 - m02 * m11;
            let c11 = m00 * m22 - m02 * m02;
            let c12 = m01 * m02 - m00 * m12;
            let c22 = m00 * m11 - m01 * m01;
            let det = m00 * c00 + m01 * c01 + m02 * c02;
            if !(ok(m00, 1.0) && ok(c22, m00) && ok(det, c22)) {
                return false;
            }
            let inv = 1.0 / det;
            let (g0, g1, g2) = (g[0], g[1], g[2]);
            g[0] = (c00 * g0 + c01 * g1 + c02 * g2) * inv;
            g[1] = (c01 * g0 + c11 * g1 + c12 * g2) * inv;
            g[2] = (c02 * g0 + c12 * g1 + c22 * g2) * inv;
        }
        _ => return damped_solve::<D>(a, lambda, g, D),
    }
    g.iter().all(|v| v.is_finite())
}

/// Cable vectors (m) and lengths (m) of the active cables of a point mass at one iterate.
#[derive(Debug, Clone, Copy)]
struct PointEval {
    s: [Vector3<f64>; MAX_CABLES],
    l: [f64; MAX_CABLES],
}

impl Default for PointEval {
    fn default() -> Self {
        Self {
            s: [Vector3::zeros(); MAX_CABLES],
            l: [0.0; MAX_CABLES],
        }
    }
}

/// Solves the damped normal equations `(A + lambda (diag A + 1e-12)) d = g` in place (`g`
/// becomes `d`) by Cholesky: the matrix is symmetric positive definite whenever the active
/// structure columns span the twist space. Returns `false` when it is not (numerically) or
/// the result is not finite. Only the lower triangle of `a` is read.
/// `N` is the storage size (`MAX_DOF`, or the dof of the fixed-size path), `n <= N` the size
/// solved.
fn damped_solve<const N: usize>(
    a: &[[f64; N]; N],
    lambda: f64,
    g: &mut [f64; N],
    n: usize,
) -> bool {
    let mut l = [[0.0; N]; N];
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

/// Status of an iteration that found no descent step (both the general and the point-mass
/// paths): a residual left with the damping at its ceiling is not a solution (inconsistent
/// lengths, a wrong basin), a zero residual is.
fn stalled_status(lambda: f64, rms_m: f64) -> FkStatus {
    if lambda > 1e10 && rms_m > 1e-6 {
        FkStatus::NotConverged
    } else {
        FkStatus::Solved
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rotation::apply_twist;

    fn robot(name: &str) -> Robot {
        let path = format!(
            "{}/../../configs/robots/{name}.toml",
            env!("CARGO_MANIFEST_DIR")
        );
        Robot::from_toml_path(path).unwrap()
    }

    /// The fixed-size point-mass path against the general iteration (the oracle: the path
    /// every motion type took before; the same steps with the Cholesky solve): the same
    /// status, iteration count within one for consistent lengths (a step at the tolerance
    /// may round either way),
    /// the same pose within 1e-9 of the box size where both solved, and the kinematics at the
    /// solution; over seeded poses, warm starts from 0.1 mm to 0.3 m away, cable subsets (incl.
    /// too few cables), iteration caps and a corrupted length (a cost the iteration cannot
    /// zero). [`LmSolver::solve_pose_only`] returns the same pose and report as `solve`.
    #[test]
    fn point_mass_fast_path_matches_the_general_iteration() {
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut cases, mut solved) = (0, 0);
        for name in [
            "prototype_2dof",
            "planar_square_4",
            "stadium_camera",
            "spatial_cube_4",
        ] {
            let r = robot(name);
            let (n, m) = (r.dof(), r.n_cables());
            assert!(!r.motion().is_rigid(), "{name}");
            let bx = r.collision_box();
            let mut ik = Kinematics::new(&r);
            for trial in 0..300 {
                let mut x = [0.0; MAX_DOF];
                for k in 0..n {
                    let (lo, hi) = (bx.min_in_world[k], bx.max_in_world[k]);
                    x[k] = lo + (hi - lo) * (0.1 + 0.8 * next());
                }
                ik.update(&x[..n]).unwrap();
                let mut l = [0.0; MAX_CABLES];
                l[..m].copy_from_slice(ik.lengths_m());
                if trial % 7 == 3 {
                    l[trial % m] += 0.05 * next();
                }
                let scale = [1e-4, 5e-3, 0.05, 0.3][trial % 4];
                let mut d = [0.0; MAX_DOF];
                for dk in d.iter_mut().take(n) {
                    *dk = scale * (2.0 * next() - 1.0);
                }
                let mut x0 = [0.0; MAX_DOF];
                apply_twist(r.motion(), &x[..n], &d[..n], &mut x0[..n]);
                let all = ((1u32 << m) - 1) as u16;
                let active = if trial % 5 == 4 {
                    all & !(1 << (trial % m))
                } else {
                    all
                };
                let iterations = [4, 3, 50][trial % 3];
                let opts = LmOptions {
                    max_iterations: iterations,
                    step_tolerance: if trial % 2 == 0 { 1e-10 } else { 1e-12 },
                    ..LmOptions::default()
                };
                let mut fast = LmSolver::with_options(&r, opts);
                let mut general = LmSolver::with_options(&r, opts);
                let (mut xf, mut xg) = ([0.0; MAX_DOF], [0.0; MAX_DOF]);
                let rf = fast.solve(&l[..m], active, &x0[..n], &mut xf[..n]).unwrap();
                let rg = general.solve_general(&l[..m], active, &x0[..n], &mut xg[..n]);
                // the pose-only solve: the same pose, bit for bit, and the same report
                let mut pose_only = LmSolver::with_options(&r, opts);
                let mut xp = [0.0; MAX_DOF];
                let rp = pose_only
                    .solve_pose_only(&l[..m], active, &x0[..n], &mut xp[..n])
                    .unwrap();
                assert_eq!(
                    xp.map(f64::to_bits),
                    xf.map(f64::to_bits),
                    "{name} trial {trial}: pose-only"
                );
                assert_eq!(
                    (rp.status, rp.iterations, rp.residual_rms_m.to_bits()),
                    (rf.status, rf.iterations, rf.residual_rms_m.to_bits()),
                    "{name} trial {trial}: pose-only report"
                );
                assert_eq!(rf.status, rg.status, "{name} trial {trial}");
                // consistent lengths: the same steps (with a corrupted one the end, where no
                // step lowers the cost at rounding level, may come a few iterations apart)
                if trial % 7 != 3 {
                    assert!(
                        rf.iterations.abs_diff(rg.iterations) <= 1,
                        "{name} trial {trial}: {rf:?} vs {rg:?}"
                    );
                }
                let size = (bx.max_in_world - bx.min_in_world).norm();
                let tol = 1e-9 * size;
                if rf.status == FkStatus::Solved {
                    for k in 0..n {
                        assert!(
                            (xf[k] - xg[k]).abs() < tol,
                            "{name} trial {trial}: {xf:?} vs {xg:?}"
                        );
                    }
                    assert!(
                        (rf.residual_rms_m - rg.residual_rms_m).abs() < tol,
                        "{name} trial {trial}"
                    );
                    solved += 1;
                }
                // the kinematics the solver hands out are those of its pose
                ik.update(&xf[..n]).unwrap();
                let kf = fast.kinematics();
                assert_eq!(kf.pose(), &xf[..n], "{name} trial {trial}");
                assert_eq!(kf.lengths_m(), ik.lengths_m(), "{name} trial {trial}");
                assert_eq!(kf.structure_slice(), ik.structure_slice(), "{name}");
                cases += 1;
            }
        }
        assert_eq!(cases, 1200);
        assert!(solved > 600, "{solved} of {cases} solved");
    }
}

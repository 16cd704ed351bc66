//! The one tension distribution of the workspace: a tension vector `tau` inside per-cable
//! bounds with `S tau = w` (the cable wrench; static hold: `w = -w_ext`, feed-forward:
//! `w = w_req - w_ext`), exact whenever one exists.
//!
//! Three stages, cheapest first:
//! 1. **Closed form** (minimum-norm deviation from the mid tensions `tau_m = (tau_min +
//!    tau_max) / 2`): `tau = tau_m + S^T (S S^T)^-1 (w - S tau_m)`.
//! 2. **Improved closed form** (Pott): while a cable violates a bound, fix the most violating
//!    one at that bound and re-solve the closed form for the others.
//! 3. **Exact fallback**: when the closed form runs out of cables (fewer free cables than
//!    wrench components) or `S_A S_A^T` is singular, the bounded simplex of [`crate::lp`]
//!    decides feasibility exactly; a feasible point is blended towards the last closed-form
//!    solution as far as the bounds allow.
//!
//! `Feasible` means `S tau = w` (to the LP's relative tolerance `1e-10`) with every tension
//! within its bounds; `Infeasible` that no such tension vector exists, and then `tau_out`
//! holds a best effort within the bounds that does not reproduce the wrench: the last
//! closed-form iterate clamped to the bounds (the mid tensions when there is none).
//!
//! Entry points: the matrix-level [`TensionDistributor`] (any structure matrix, bounds and
//! wrench; also behind `wec_zonotope::TensionDistributor`), and the robot-level
//! [`distribute_tensions`] / [`distribute_tensions_over`] (the structure matrix of a
//! [`Kinematics`] and the robot's cable limits) and [`static_equilibrium`]. Real-time safe:
//! fixed capacity ([`MAX_DOF`] x [`MAX_CABLES`]), no allocation, no panic.

use nalgebra::DMatrixView;

use crate::error::{ModelError, check_slice};
use crate::kinematics::{Kinematics, check_out};
use crate::lp::{BoundedSimplex, LpMatrix, LpProblem, LpStatus, Objective};
use crate::robot::Robot;
use crate::{MAX_CABLES, MAX_DOF};

/// Feasibility of a tension distribution.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum DistributionStatus {
    /// `S tau = w` with every tension within its limits.
    Feasible,
    /// No tension vector within the limits exerts the wrench (the returned tensions are a
    /// best effort within the limits that does not reproduce the wrench; see the module docs).
    Infeasible,
}

/// Which stage produced the tensions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum DistributionMethod {
    /// The plain closed form was inside the bounds.
    ClosedForm,
    /// The improved closed form after fixing [`DistributionResult::iterations`] cables at a
    /// bound.
    ImprovedClosedForm,
    /// The exact bounded simplex (blended towards the closed form); also reported when the
    /// simplex proved infeasibility.
    ExactFallback,
}

/// Result of [`TensionDistributor::distribute`] and [`TensionDistributor::distribute_slice`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DistributionResult {
    /// Feasibility.
    pub status: DistributionStatus,
    /// Stage that produced the answer.
    pub method: DistributionMethod,
    /// Cables fixed at a bound by the improved closed form.
    pub iterations: usize,
}

/// Tension distribution workspace for `n` wrench components and `m` cables (fixed-size
/// arrays: creating it does not allocate either).
#[derive(Debug, Clone)]
pub struct TensionDistributor {
    n: usize,
    m: usize,
    lp: BoundedSimplex,
}

impl TensionDistributor {
    /// Creates the workspace (`n = 1..=MAX_DOF`, `m = n..=MAX_CABLES`).
    ///
    /// # Errors
    /// [`ModelError::OutOfRange`] for other sizes.
    pub fn new(n: usize, m: usize) -> Result<Self, ModelError> {
        if !(1..=MAX_DOF).contains(&n) {
            return Err(ModelError::OutOfRange {
                input: "n",
                rule: "1 <= n <= MAX_DOF (6) wrench components",
            });
        }
        if !(n..=MAX_CABLES).contains(&m) {
            return Err(ModelError::OutOfRange {
                input: "m",
                rule: "n <= m <= MAX_CABLES (12) cables",
            });
        }
        Ok(Self {
            n,
            m,
            lp: BoundedSimplex::new(),
        })
    }

    /// Wrench components n.
    #[must_use]
    pub fn dof(&self) -> usize {
        self.n
    }

    /// Cables m.
    #[must_use]
    pub fn cables(&self) -> usize {
        self.m
    }

    /// Writes into `tau_out` (length m, N) a tension vector with `S tau = w_req - w_ext` inside
    /// `[tau_min, tau_max]` (N) for the structure matrix `s` (n x m, any strides) and the
    /// wrenches `w_req`, `w_ext` (length n; `None` = 0), or reports `Infeasible`. Does not
    /// allocate.
    ///
    /// # Errors
    /// [`ModelError`] for wrong shapes or lengths, non-finite input, `tau_min > tau_max`.
    pub fn distribute(
        &mut self,
        s: DMatrixView<'_, f64>,
        tau_min: &[f64],
        tau_max: &[f64],
        w_req: &[f64],
        w_ext: Option<&[f64]>,
        tau_out: &mut [f64],
    ) -> Result<DistributionResult, ModelError> {
        let (n, m) = (self.n, self.m);
        if s.nrows() != n || s.ncols() != m {
            return Err(ModelError::SizeMismatch {
                input: "s",
                found: s.nrows() * s.ncols(),
                required: n * m,
            });
        }
        check_slice("w_req", w_req, n)?;
        let mut w = [0.0; MAX_DOF];
        w[..n].copy_from_slice(w_req);
        if let Some(e) = w_ext {
            check_slice("w_ext", e, n)?;
            for r in 0..n {
                w[r] -= e[r];
            }
        }
        let mut sc = [0.0; MAX_DOF * MAX_CABLES];
        for (c, dst) in sc[..n * m].chunks_exact_mut(n).enumerate() {
            for (r, d) in dst.iter_mut().enumerate() {
                *d = s[(r, c)];
            }
        }
        let all = crate::dynamics::all_cables(m);
        self.distribute_slice(&sc[..n * m], tau_min, tau_max, &w[..n], all, tau_out)
    }

    /// [`distribute`](Self::distribute) for a column-major structure matrix `s` (length
    /// n * m, entry (k, i) at `s[i * n + k]`, as [`Kinematics::structure_slice`]) and the
    /// cable wrench `w` (`S tau = w`, length n), over the cables in `active` (bit i set =
    /// cable i used): the others carry nothing (`tau_out[i] = 0`, e.g. a cable known to be
    /// cut) and their bounds are ignored. Does not allocate.
    ///
    /// # Errors
    /// [`ModelError`] for wrong lengths, non-finite input, `tau_min > tau_max`.
    pub fn distribute_slice(
        &mut self,
        s: &[f64],
        tau_min: &[f64],
        tau_max: &[f64],
        w: &[f64],
        active: u16,
        tau_out: &mut [f64],
    ) -> Result<DistributionResult, ModelError> {
        let (n, m) = (self.n, self.m);
        check_slice("s", s, n * m)?;
        check_slice("tau_min", tau_min, m)?;
        check_slice("tau_max", tau_max, m)?;
        check_slice("w", w, n)?;
        check_out("tau_out", tau_out, m)?;
        if tau_min.iter().zip(tau_max).any(|(lo, hi)| lo > hi) {
            return Err(ModelError::OutOfRange {
                input: "tau_min",
                rule: "tau_min <= tau_max for every cable",
            });
        }
        let active = active & crate::dynamics::all_cables(m);
        let (mut lo, mut hi) = ([0.0; MAX_CABLES], [0.0; MAX_CABLES]);
        let mut free = [false; MAX_CABLES];
        let mut n_free = 0;
        for i in 0..m {
            if active & (1 << i) != 0 {
                free[i] = true;
                lo[i] = tau_min[i];
                hi[i] = tau_max[i];
                n_free += 1;
            }
        }
        let mut b = [0.0; MAX_DOF];
        b[..n].copy_from_slice(w);
        let mut tau = [0.0; MAX_CABLES];
        let mut iterations = 0;
        let mut have_eq = false;
        // The cable fixed last and its closed-form value before clamping: with it `tau` is
        // the last closed-form solution again (a failed closed form leaves `tau` untouched).
        let mut last_fixed: Option<(usize, f64)> = None;
        loop {
            if n_free < n {
                break;
            }
            let Some(lambda_min_lb) = closed_form(s, n, m, &free, &lo, &hi, &b, &mut tau) else {
                break;
            };
            have_eq = true;
            // most violating free cable
            let mut worst = None;
            let mut worst_v = 0.0;
            for i in 0..m {
                if !free[i] {
                    continue;
                }
                let v = (lo[i] - tau[i]).max(tau[i] - hi[i]);
                if v > worst_v {
                    worst_v = v;
                    worst = Some(i);
                }
            }
            let Some(i) = worst else {
                tau_out.copy_from_slice(&tau[..m]);
                let method = if iterations == 0 {
                    DistributionMethod::ClosedForm
                } else {
                    DistributionMethod::ImprovedClosedForm
                };
                return Ok(DistributionResult {
                    status: DistributionStatus::Feasible,
                    method,
                    iterations,
                });
            };
            if iterations == 0
                && n_free == n
                && square_infeasible(s, n, m, &lo, &hi, &b, &tau, worst_v, lambda_min_lb)
            {
                // As many active cables as wrench components: the closed form is the one
                // solution of the equality, outside the bounds by more than the exact
                // fallback's tolerance can absorb, so the fallback would prove infeasibility:
                // the same answer (tensions, status, method, count) without the simplex.
                for k in 0..m {
                    tau_out[k] = tau[k].clamp(lo[k], hi[k]);
                }
                return Ok(DistributionResult {
                    status: DistributionStatus::Infeasible,
                    method: DistributionMethod::ExactFallback,
                    iterations: 1,
                });
            }
            last_fixed = Some((i, tau[i]));
            tau[i] = tau[i].clamp(lo[i], hi[i]);
            free[i] = false;
            n_free -= 1;
            iterations += 1;
        }
        // the last closed-form solution (meaningful when `have_eq`)
        let mut tau_eq = tau;
        if let Some((i, v)) = last_fixed {
            tau_eq[i] = v;
        }
        // Exact fallback: phase-1 bounded simplex (inactive cables boxed at 0).
        let mut x = [0.0; MAX_CABLES];
        let feasible = LpMatrix::column_major(s, n, m).is_ok_and(|a| {
            let problem = LpProblem {
                a,
                b: &b[..n],
                lo: &lo[..m],
                hi: &hi[..m],
                objective: Objective::Feasibility,
                range: None,
            };
            matches!(self.lp.solve(&problem, &mut x[..m]), Ok(r) if r.status == LpStatus::Optimal)
        });
        if !feasible {
            for i in 0..m {
                tau_out[i] = if have_eq {
                    tau_eq[i].clamp(lo[i], hi[i])
                } else {
                    0.5 * (lo[i] + hi[i])
                };
            }
            return Ok(DistributionResult {
                status: DistributionStatus::Infeasible,
                method: DistributionMethod::ExactFallback,
                iterations,
            });
        }
        if have_eq {
            // Blend towards the last closed-form solution (also an exact solution of the
            // equality) as far as the bounds allow.
            let mut alpha = 1.0_f64;
            for i in 0..m {
                let dlt = tau_eq[i] - x[i];
                if dlt > 0.0 {
                    alpha = alpha.min((hi[i] - x[i]) / dlt);
                } else if dlt < 0.0 {
                    alpha = alpha.min((lo[i] - x[i]) / dlt);
                }
            }
            let alpha = alpha.clamp(0.0, 1.0);
            for i in 0..m {
                x[i] = (x[i] + alpha * (tau_eq[i] - x[i])).clamp(lo[i], hi[i]);
            }
        }
        tau_out.copy_from_slice(&x[..m]);
        Ok(DistributionResult {
            status: DistributionStatus::Feasible,
            method: DistributionMethod::ExactFallback,
            iterations,
        })
    }
}

/// Closed form on the free cables: `tau_A = tau_m + S_A^T (S_A S_A^T)^-1 (w' - S_A tau_m)`,
/// with the other cables at their current (bound, or 0 for inactive) values in `tau`; `s`
/// column-major n x m. `None` if `S_A S_A^T` is numerically singular (an LDL^T pivot, i.e. a
/// squared Cholesky pivot, at most `1e-13` times its trace), else a lower bound on its
/// smallest eigenvalue: `det / trace^(n-1)` (the determinant is the product of the pivots,
/// every other eigenvalue is at most the trace). Dispatches to a fixed-size kernel per n
/// (1..=MAX_DOF).
#[allow(clippy::too_many_arguments)]
fn closed_form(
    s: &[f64],
    n: usize,
    m: usize,
    free: &[bool; MAX_CABLES],
    lo: &[f64; MAX_CABLES],
    hi: &[f64; MAX_CABLES],
    b: &[f64; MAX_DOF],
    tau: &mut [f64; MAX_CABLES],
) -> Option<f64> {
    match n {
        1 => closed_form_n::<1>(s, m, free, lo, hi, b, tau),
        2 => closed_form_n::<2>(s, m, free, lo, hi, b, tau),
        3 => closed_form_n::<3>(s, m, free, lo, hi, b, tau),
        4 => closed_form_n::<4>(s, m, free, lo, hi, b, tau),
        5 => closed_form_n::<5>(s, m, free, lo, hi, b, tau),
        6 => closed_form_n::<6>(s, m, free, lo, hi, b, tau),
        _ => None,
    }
}

/// [`closed_form`] for `N` wrench components: the Gram matrix `S_A S_A^T` (N x N, lower
/// triangle), its LDL^T factors and the triangular solves on fixed-size arrays (unrolled by
/// the compiler). `None` also when `s` is shorter than `N * m`.
fn closed_form_n<const N: usize>(
    s: &[f64],
    m: usize,
    free: &[bool; MAX_CABLES],
    lo: &[f64; MAX_CABLES],
    hi: &[f64; MAX_CABLES],
    b: &[f64; MAX_DOF],
    tau: &mut [f64; MAX_CABLES],
) -> Option<f64> {
    let (cols, _) = s.as_chunks::<N>();
    let m = m.min(MAX_CABLES);
    if cols.len() < m {
        return None;
    }
    let cols = &cols[..m];
    let mut r = [0.0; N];
    r.copy_from_slice(&b[..N]);
    let mut g = [[0.0; N]; N];
    for (i, col) in cols.iter().enumerate() {
        let t = if free[i] {
            0.5 * (lo[i] + hi[i])
        } else {
            tau[i]
        };
        for k in 0..N {
            r[k] -= col[k] * t;
        }
        if free[i] {
            for a in 0..N {
                for c in 0..=a {
                    g[a][c] += col[a] * col[c];
                }
            }
        }
    }
    // LDL^T: G = L D L^T with L unit lower triangular (below the diagonal of `g`, in place),
    // `e[a][c] = L[a][c] D[c]`; one reciprocal per pivot, no square root. The pivot `d[a]` is
    // the Schur complement a Cholesky factor would take the root of.
    let mut trace = 0.0;
    for a in 0..N {
        trace += g[a][a];
    }
    let mut e = [[0.0; N]; N];
    let mut inv_d = [0.0; N];
    let mut det = 1.0;
    for a in 0..N {
        for c in 0..a {
            let mut v = g[a][c];
            for k in 0..c {
                v -= e[a][k] * g[c][k];
            }
            e[a][c] = v;
            g[a][c] = v * inv_d[c];
        }
        let mut d = g[a][a];
        for k in 0..a {
            d -= e[a][k] * g[a][k];
        }
        if d.is_nan() || d <= 1e-13 * trace {
            return None;
        }
        inv_d[a] = 1.0 / d;
        det *= d;
    }
    // y = G^-1 r: L z = r, then L^T y = D^-1 z
    let mut y = [0.0; N];
    for a in 0..N {
        let mut v = r[a];
        for k in 0..a {
            v -= g[a][k] * y[k];
        }
        y[a] = v;
    }
    for a in (0..N).rev() {
        let mut v = y[a] * inv_d[a];
        for k in a + 1..N {
            v -= g[k][a] * y[k];
        }
        y[a] = v;
    }
    for (i, col) in cols.iter().enumerate() {
        if free[i] {
            let mut v = 0.5 * (lo[i] + hi[i]);
            for k in 0..N {
                v += col[k] * y[k];
            }
            tau[i] = v;
        }
    }
    Some(det / trace.powi(N as i32 - 1))
}

/// Whether the phase-1 simplex of the exact fallback would find the square problem (as many
/// free cables as wrench components, the others at 0) infeasible, proved from its closed
/// form `tau` (the one solution of the equality in exact arithmetic), which leaves a bound by
/// `violation` N: every `x` in the box is at least `violation` from the true solution `x*`
/// and `|tau - x*| <= rho / sigma` (`rho = |b - S tau|`, `sigma^2 >= lambda_min_lb`, the
/// smallest eigenvalue of `S_A S_A^T`), so `|b - S x|_1 >= |b - S x|_2 >= sigma violation -
/// rho`. True when that exceeds ten times the simplex's feasibility tolerance (`1e-10` times
/// the largest of 1, `|b|` and `|S_ij| max(|lo_j|, |hi_j|)`); false leaves the decision to the
/// simplex.
#[allow(clippy::too_many_arguments)]
fn square_infeasible(
    s: &[f64],
    n: usize,
    m: usize,
    lo: &[f64; MAX_CABLES],
    hi: &[f64; MAX_CABLES],
    b: &[f64; MAX_DOF],
    tau: &[f64; MAX_CABLES],
    violation: f64,
    lambda_min_lb: f64,
) -> bool {
    let mut scale = 1.0_f64;
    let mut r = [0.0; MAX_DOF];
    for k in 0..n {
        scale = scale.max(b[k].abs());
        r[k] = b[k];
    }
    for (i, col) in s.chunks_exact(n).take(m).enumerate() {
        let bound = lo[i].abs().max(hi[i].abs());
        for k in 0..n {
            scale = scale.max(col[k].abs() * bound);
            r[k] -= col[k] * tau[i];
        }
    }
    let rho = r[..n].iter().map(|v| v * v).sum::<f64>().sqrt();
    let sigma_lb = lambda_min_lb.max(0.0).sqrt();
    sigma_lb * violation - rho > 1e-9 * scale
}

/// Tensions `tau` (length m, N) with `S tau = w` and `tau_min <= tau <= tau_max` (the
/// robot's cable limits) for the cable wrench `w` (length dof) at the pose of `ik`: the exact
/// distribution of [`TensionDistributor`]. Allocation free.
///
/// # Errors
/// [`ModelError`] when `w` or `tau_out` has the wrong length or `w` is not finite.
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
///
/// A counterweight cable ([`crate::CableKind::Counterweight`]) in `active` is not a decision
/// variable: its constant tension (`tension_max_n = m3 |g|`) is written to `tau_out` and its
/// wrench `S_i m3 |g|` moved to the known side (`S_w tau_w = w - S_i m3 |g|` over the
/// winches). Robots without counterweights take exactly the path they took before.
///
/// # Errors
/// [`ModelError`] when `w` or `tau_out` has the wrong length or `w` is not finite.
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
    let (mut lo, mut hi) = ([0.0; MAX_CABLES], [0.0; MAX_CABLES]);
    for (i, c) in robot.cables().iter().enumerate().take(m) {
        lo[i] = c.tension_min_n;
        hi[i] = c.tension_max_n;
    }
    let mut dist = TensionDistributor::new(n, m)?;
    let cw = robot.counterweight_mask() & active;
    if cw == 0 {
        let r =
            dist.distribute_slice(ik.structure_slice(), &lo[..m], &hi[..m], w, active, tau_out)?;
        return Ok(r.status);
    }
    // counterweights: a known constant wrench, the winches take the rest
    let s = ik.structure_slice();
    let mut wk = [0.0; MAX_DOF];
    wk[..n].copy_from_slice(w);
    for i in (0..m).filter(|i| cw & (1 << i) != 0) {
        for (k, v) in wk.iter_mut().enumerate().take(n) {
            *v -= s[i * n + k] * hi[i];
        }
    }
    let r = dist.distribute_slice(s, &lo[..m], &hi[..m], &wk[..n], active & !cw, tau_out)?;
    for i in (0..m).filter(|i| cw & (1 << i) != 0) {
        tau_out[i] = hi[i];
    }
    Ok(r.status)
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
            // a counterweight's tension is a constant, never a blocking limit
            if (at_lo || at_hi) && !cab[i].is_counterweight() && grad.abs() > best {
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

//! Tension distribution: a tension vector inside per-cable bounds with `S tau = w_req - w_ext`
//! (static hold: `w_req = 0`; feed-forward: `w_req = M a`). Pott's improved closed form
//! (`tau = tau_m + S^+ (w_req - w_ext - S tau_m)`, `tau_m = (tau_min + tau_max) / 2`, cables
//! that violate a bound are fixed at it and the rest re-solved) with an exact fallback, the
//! bounded simplex, that finds a feasible tau whenever one exists (then blended towards the
//! closed-form solution as far as the bounds allow). Allocation-free after construction.

use nalgebra::DMatrixView;

use crate::error::{Input, WecError};
use crate::{MAX_CABLES, MAX_DOF, validate};
use cdpr_model::lp::{BoundedSimplex, LpMatrix, LpProblem, LpStatus, Objective};

/// Which stage produced the tensions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum DistributionMethod {
    /// The plain closed form was inside the bounds.
    ClosedForm,
    /// The improved closed form after fixing `iterations` cables at a bound.
    ImprovedClosedForm,
    /// The exact bounded simplex (blended towards the closed form).
    ExactFallback,
}

/// Feasibility of the tension distribution.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum DistributionStatus {
    /// `tau_out` satisfies the equality and the bounds.
    Feasible,
    /// No bounded tension vector exerts the wrench (`tau_out` is left at the mid tensions).
    Infeasible,
}

/// Result of [`TensionDistributor::distribute`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DistributionResult {
    /// Feasibility.
    pub status: DistributionStatus,
    /// Stage that produced the answer.
    pub method: DistributionMethod,
    /// Cables fixed at a bound by the improved closed form.
    pub iterations: usize,
}

/// Preallocated tension distribution workspace for n wrench components and m cables.
#[derive(Debug, Clone)]
pub struct TensionDistributor {
    n: usize,
    m: usize,
    simplex: BoundedSimplex,
}

impl TensionDistributor {
    /// Creates the workspace (n = 2..=6, m = n..=12).
    pub fn new(n: usize, m: usize) -> Result<Self, WecError> {
        validate::size(n, m)?;
        Ok(Self {
            n,
            m,
            simplex: BoundedSimplex::new(),
        })
    }

    /// Writes into `tau_out` (length m, N) a tension vector with `S tau = w_req - w_ext` inside
    /// `[tau_min, tau_max]`, or reports `Infeasible`. Does not allocate.
    #[allow(clippy::too_many_arguments)]
    pub fn distribute(
        &mut self,
        s: DMatrixView<'_, f64>,
        tau_min: &[f64],
        tau_max: &[f64],
        w_req: &[f64],
        w_ext: Option<&[f64]>,
        tau_out: &mut [f64],
    ) -> Result<DistributionResult, WecError> {
        let (n, m) = (self.n, self.m);
        validate::structure(&s, n, m)?;
        validate::bounds(tau_min, tau_max, m)?;
        validate::vector(w_req, n, Input::RequiredWrench)?;
        if tau_out.len() != m {
            return Err(WecError::SizeMismatch {
                input: Input::OutputBuffer,
                expected: m,
                got: tau_out.len(),
            });
        }
        let mut b = [0.0; MAX_DOF];
        b[..n].copy_from_slice(w_req);
        if let Some(w) = w_ext {
            validate::vector(w, n, Input::ExternalWrench)?;
            for r in 0..n {
                b[r] -= w[r];
            }
        }
        let mut sc = [0.0; MAX_DOF * MAX_CABLES];
        for c in 0..m {
            for r in 0..n {
                sc[c * n + r] = s[(r, c)];
            }
        }
        let mut tau = [0.0; MAX_CABLES];
        let mut active = [true; MAX_CABLES];
        let mut iterations = 0;
        let mut have_eq = false;
        let mut tau_eq = [0.0; MAX_CABLES];
        loop {
            let n_active = active[..m].iter().filter(|a| **a).count();
            if n_active < n || !closed_form(&sc, n, m, &active, tau_min, tau_max, &b, &mut tau) {
                break;
            }
            have_eq = true;
            tau_eq = tau;
            // most violating active cable
            let mut worst = None;
            let mut worst_v = 0.0;
            for i in 0..m {
                if !active[i] {
                    continue;
                }
                let v = (tau_min[i] - tau[i]).max(tau[i] - tau_max[i]);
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
            tau[i] = tau[i].clamp(tau_min[i], tau_max[i]);
            active[i] = false;
            iterations += 1;
        }
        // Exact fallback: phase-1 bounded simplex.
        let mut x = [0.0; MAX_CABLES];
        let feasible = LpMatrix::column_major(&sc[..n * m], n, m).is_ok_and(|a| {
            let problem = LpProblem {
                a,
                b: &b[..n],
                lo: tau_min,
                hi: tau_max,
                objective: Objective::Feasibility,
                range: None,
            };
            matches!(self.simplex.solve(&problem, &mut x[..m]), Ok(r) if r.status == LpStatus::Optimal)
        });
        if !feasible {
            for (o, (lo, hi)) in tau_out.iter_mut().zip(tau_min.iter().zip(tau_max)) {
                *o = 0.5 * (lo + hi);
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
            let tau = tau_eq;
            for i in 0..m {
                let dlt = tau[i] - x[i];
                if dlt > 0.0 {
                    alpha = alpha.min((tau_max[i] - x[i]) / dlt);
                } else if dlt < 0.0 {
                    alpha = alpha.min((tau_min[i] - x[i]) / dlt);
                }
            }
            let alpha = alpha.clamp(0.0, 1.0);
            for i in 0..m {
                x[i] = (x[i] + alpha * (tau[i] - x[i])).clamp(tau_min[i], tau_max[i]);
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

/// Closed form on the active cables: `tau_A = tau_m + S_A^T (S_A S_A^T)^-1 (b' - S_A tau_m)`,
/// with the inactive cables at their current (bound) values in `tau`. False if `S_A S_A^T` is
/// numerically singular.
#[allow(clippy::too_many_arguments)]
fn closed_form(
    sc: &[f64; MAX_DOF * MAX_CABLES],
    n: usize,
    m: usize,
    active: &[bool; MAX_CABLES],
    lo: &[f64],
    hi: &[f64],
    b: &[f64; MAX_DOF],
    tau: &mut [f64; MAX_CABLES],
) -> bool {
    let mut r = *b;
    let mut g = [[0.0; MAX_DOF]; MAX_DOF];
    for i in 0..m {
        let col = &sc[i * n..(i + 1) * n];
        let t = if active[i] {
            0.5 * (lo[i] + hi[i])
        } else {
            tau[i]
        };
        for k in 0..n {
            r[k] -= col[k] * t;
        }
        if active[i] {
            for a in 0..n {
                for c in 0..=a {
                    g[a][c] += col[a] * col[c];
                }
            }
        }
    }
    // Cholesky G = L L^T (lower triangle in place).
    let mut trace = 0.0;
    for a in 0..n {
        trace += g[a][a];
    }
    for a in 0..n {
        for c in 0..=a {
            let mut v = g[a][c];
            for k in 0..c {
                v -= g[a][k] * g[c][k];
            }
            if a == c {
                if !(v > 1e-13 * trace) {
                    return false;
                }
                g[a][a] = v.sqrt();
            } else {
                g[a][c] = v / g[c][c];
            }
        }
    }
    // y = G^-1 r
    let mut y = [0.0; MAX_DOF];
    for a in 0..n {
        let mut v = r[a];
        for k in 0..a {
            v -= g[a][k] * y[k];
        }
        y[a] = v / g[a][a];
    }
    for a in (0..n).rev() {
        let mut v = y[a];
        for k in a + 1..n {
            v -= g[k][a] * y[k];
        }
        y[a] = v / g[a][a];
    }
    for i in 0..m {
        if active[i] {
            let col = &sc[i * n..(i + 1) * n];
            let mut v = 0.5 * (lo[i] + hi[i]);
            for k in 0..n {
                v += col[k] * y[k];
            }
            tau[i] = v;
        }
    }
    true
}

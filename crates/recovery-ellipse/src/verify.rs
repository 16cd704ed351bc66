//! Exact verification of a plan (beyond the thesis): true tensions by inverse dynamics on a
//! fine time grid must stay in `[tension_min, tension_max]` and the path inside the collision
//! box; and the "exact" minimum time by bisection on verified plans.
//!
//! Grid: the braking segment (if any) at `k dt`, `k dt < t_brake`; then the ellipse at
//! ellipse time `k dt`, `k = 0 .. ceil(T / dt) - 1`, plus the final instant `T`.
//! Tensions on the ellipse come from the closed form (D.1)-(D.2) of the inverse dynamics
//! `S tau = m (pdd - g)` (`tau_j = -m rho_j k_j / (D z)`, equal to the direct 3x3 / 2x2 solve,
//! see `tests/bounds.rs::pseudo_tensions_equal_inverse_dynamics`), evaluated squared over
//! blocks of 64 samples laid out for vectorisation (`verify_kernel`); blocks with a possible
//! violation are rescanned sample by sample, so the report names the first violating sample.
//! `tests/verify.rs` checks the result against a straightforward per-sample evaluation
//! (`EllipsePlan::sample_canonical` + the Cramer solve of `tensions_canonical`).

use crate::plan::{EllipsePlan, tensions_canonical};
use crate::status::Violation;
use crate::verify_kernel::{Block, CHUNK, Kernel, min_max_finite};

/// Bounds checked by the verifier.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VerifyBounds {
    /// Lowest admissible tension (the margin kept above slack), N.
    pub tension_min_n: f64,
    /// Highest admissible tension, N.
    pub tension_max_n: f64,
}

/// Result of an exact verification.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VerifyReport {
    /// Every sample inside the bounds.
    pub pass: bool,
    /// Violation of the first violating sample (`Violation::None` if it passed). Per sample
    /// the order is: `Collision`, `NonFinite` (a tension), `TensionLow`, `TensionHigh`.
    pub violation: Violation,
    /// Time of the first violating sample, s after detection (NaN if none).
    pub t_violation_s: f64,
    /// Smallest finite tension over the samples checked (up to and including the first
    /// violating one), N.
    pub min_tension_n: f64,
    /// Largest finite tension over the samples checked, N.
    pub max_tension_n: f64,
    /// Samples checked (up to and including the first violating one).
    pub samples: usize,
}

fn signed_sqrt(x: f64) -> f64 {
    if x >= 0.0 { x.sqrt() } else { -(-x).sqrt() }
}

/// Box test with the verifier's 1e-9 m tolerance (canonical `y` ignored when planar).
#[inline]
fn in_box(c: &crate::geometry::Canonical, p: [f64; 3]) -> bool {
    let (lo, hi) = (c.lo, c.hi);
    p[0] >= lo[0] - 1e-9
        && p[0] <= hi[0] + 1e-9
        && (c.planar || (p[1] >= lo[1] - 1e-9 && p[1] <= hi[1] + 1e-9))
        && p[2] >= lo[2] - 1e-9
        && p[2] <= hi[2] + 1e-9
}

/// Running state of one verification.
struct Run {
    rep: VerifyReport,
    /// Signed squared tension extremes, N^2.
    smin: f64,
    smax: f64,
    /// Signed squared bounds `tau_min |tau_min|`, `tau_max |tau_max|` (monotone in tau).
    lo2: f64,
    hi2: f64,
}

impl Run {
    fn fail(&mut self, v: Violation, t: f64) -> VerifyReport {
        self.rep.violation = v;
        self.rep.t_violation_s = t;
        self.finish(false)
    }

    fn finish(&mut self, pass: bool) -> VerifyReport {
        self.rep.pass = pass;
        if self.smin <= self.smax {
            self.rep.min_tension_n = signed_sqrt(self.smin);
            self.rep.max_tension_n = signed_sqrt(self.smax);
        }
        self.rep
    }

    /// Classify one sample from its box test and signed squared tensions, accumulating the
    /// finite ones.
    fn sample(&mut self, inside: bool, t2: &[f64]) -> Violation {
        self.rep.samples += 1;
        let (mut nonfinite, mut low, mut high) = (false, false, false);
        for &x in t2 {
            if x.is_finite() {
                self.smin = self.smin.min(x);
                self.smax = self.smax.max(x);
                low |= x < self.lo2;
                high |= x > self.hi2;
            } else {
                nonfinite = true;
            }
        }
        if !inside {
            Violation::Collision
        } else if nonfinite {
            Violation::NonFinite
        } else if low {
            Violation::TensionLow
        } else if high {
            Violation::TensionHigh
        } else {
            Violation::None
        }
    }

    /// Check samples `0 .. m` of a kernel block; `time(i)` is sample `i`'s time after
    /// detection. Returns the report if a sample violates.
    fn block(
        &mut self,
        c: &crate::geometry::Canonical,
        blk: &Block,
        m: usize,
        check_box: bool,
        time: impl Fn(usize) -> f64,
    ) -> Option<VerifyReport> {
        let na = c.n_active;
        let (mut lo, mut hi, mut ok) = (f64::INFINITY, f64::NEG_INFINITY, true);
        for j in 0..na {
            let (l, h, f) = min_max_finite(&blk.t2[j][..m]);
            lo = lo.min(l);
            hi = hi.max(h);
            ok &= f;
        }
        ok &= !(lo < self.lo2) && !(hi > self.hi2);
        if check_box && ok {
            for ax in 0..3 {
                if ax == 1 && c.planar {
                    continue;
                }
                let (l, h, f) = min_max_finite(&blk.p[ax][..m]);
                ok &= f && l >= c.lo[ax] - 1e-9 && h <= c.hi[ax] + 1e-9;
            }
        }
        if ok {
            self.rep.samples += m;
            self.smin = self.smin.min(lo);
            self.smax = self.smax.max(hi);
            return None;
        }
        // rescan: the first violating sample of the block
        let mut t2 = [0.0; 3];
        for i in 0..m {
            let p = [blk.p[0][i], blk.p[1][i], blk.p[2][i]];
            for j in 0..na {
                t2[j] = blk.t2[j][i];
            }
            let v = self.sample(!check_box || in_box(c, p), &t2[..na]);
            if v != Violation::None {
                return Some(self.fail(v, time(i)));
            }
        }
        None
    }
}

/// Verify `plan` on a grid of step `dt_s` (see the module doc). Allocation-free.
pub fn verify_plan(plan: &EllipsePlan, bounds: &VerifyBounds, dt_s: f64) -> VerifyReport {
    let mut run = Run {
        rep: VerifyReport {
            pass: false,
            violation: Violation::None,
            t_violation_s: f64::NAN,
            min_tension_n: f64::INFINITY,
            max_tension_n: f64::NEG_INFINITY,
            samples: 0,
        },
        smin: f64::INFINITY,
        smax: f64::NEG_INFINITY,
        lo2: bounds.tension_min_n * bounds.tension_min_n.abs(),
        hi2: bounds.tension_max_n * bounds.tension_max_n.abs(),
    };
    if !(dt_s > 0.0) || !plan.duration_s().is_finite() {
        return run.fail(Violation::NonFinite, f64::NAN);
    }
    let c = plan.canonical();
    // braking segment: direct solve (short)
    if let Some(bs) = plan.brake() {
        let n = (bs.duration_s / dt_s).ceil() as usize;
        for k in 0..n {
            let t = k as f64 * dt_s;
            let (p, _, a) = bs.state(t);
            let tau = tensions_canonical(c, p, a).unwrap_or([f64::NAN; 3]);
            let t2: [f64; 3] = core::array::from_fn(|j| tau[j] * tau[j].abs());
            let v = run.sample(in_box(c, p), &t2[..c.n_active]);
            if v != Violation::None {
                return run.fail(v, t);
            }
        }
    }
    let t0 = plan.ellipse_start_s();
    let e = plan.ellipse();
    let tt = e.duration_s;
    let n_grid = (tt / dt_s).ceil() as usize; // k = 0 .. n_grid - 1, then t = T
    let kern = Kernel::new(c, e, dt_s);
    // |p_i - c_i| <= U r_i <= r_i: if the amplitude box is inside the collision box, so is
    // every sample, and the per-sample box test is skipped (same outcome, fewer operations).
    let check_box = !(0..3).all(|ax| {
        (ax == 1 && c.planar) || {
            let r = e.r[ax] * (1.0 + 1e-12);
            e.center[ax] - r >= c.lo[ax] - 1e-9 && e.center[ax] + r <= c.hi[ax] + 1e-9
        }
    });
    let mut blk = Block::new();
    let mut k0 = 0;
    while k0 < n_grid {
        let m = (n_grid - k0).min(CHUNK);
        kern.block(k0, m, &mut blk);
        if let Some(r) = run.block(c, &blk, m, check_box, |i| t0 + (k0 + i) as f64 * dt_s) {
            return r;
        }
        k0 += m;
    }
    kern.single(tt, &mut blk);
    if let Some(r) = run.block(c, &blk, 1, check_box, |_| t0 + tt) {
        return r;
    }
    run.finish(true)
}

/// The same plan with the ellipse duration replaced by `t_s`.
pub fn with_duration(plan: &EllipsePlan, t_s: f64) -> EllipsePlan {
    plan.with_duration(t_s)
}

/// "Exact" minimum ellipse duration for the plan's landing point: a downward scan in steps of
/// 5 % of the conservative duration, then bisection (to 1e-4 relative) between the last
/// passing and the first failing duration, every candidate verified on `dt_s`.
/// Returns the smallest verified duration (the conservative one if nothing shorter passes).
pub fn exact_min_duration(plan: &EllipsePlan, bounds: &VerifyBounds, dt_s: f64) -> f64 {
    let t_cons = plan.ellipse().duration_s;
    let mut pass_t = t_cons;
    let mut fail_t = 0.0;
    for k in (1..20).rev() {
        let t = t_cons * f64::from(k) / 20.0;
        if verify_plan(&plan.with_duration(t), bounds, dt_s).pass {
            pass_t = t;
        } else {
            fail_t = t;
            break;
        }
    }
    if fail_t == 0.0 {
        return pass_t;
    }
    while pass_t - fail_t > 1e-4 * t_cons {
        let mid = 0.5 * (pass_t + fail_t);
        if verify_plan(&plan.with_duration(mid), bounds, dt_s).pass {
            pass_t = mid;
        } else {
            fail_t = mid;
        }
    }
    pass_t
}

//! Exact verification of a plan (beyond the thesis): true tensions by inverse dynamics on a
//! fine time grid must stay in `[tension_min, tension_max]` and the path inside the collision
//! box; and the "exact" minimum time by bisection on verified plans.

use crate::plan::{EllipsePlan, tensions_canonical};
use crate::quintic::quintic;
use crate::status::Violation;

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
    /// First violation (or `Violation::None`).
    pub violation: Violation,
    /// Time of the first violation, s (NaN if none).
    pub t_violation_s: f64,
    /// Smallest tension seen, N.
    pub min_tension_n: f64,
    /// Largest tension seen, N.
    pub max_tension_n: f64,
    /// Samples checked.
    pub samples: usize,
}

#[inline]
fn check_sample(
    plan: &EllipsePlan,
    b: &VerifyBounds,
    p: [f64; 3],
    a: [f64; 3],
    lo2: f64,
    hi2: f64,
    mins: &mut [f64; 2],
) -> Violation {
    let c = &plan.canon;
    let inside_h = p[0] >= c.lo[0] - 1e-9
        && p[0] <= c.hi[0] + 1e-9
        && (c.planar || (p[1] >= c.lo[1] - 1e-9 && p[1] <= c.hi[1] + 1e-9));
    if !(inside_h && p[2] >= c.lo[2] - 1e-9 && p[2] <= c.hi[2] + 1e-9) {
        return if p.iter().all(|v| v.is_finite()) { Violation::Collision } else { Violation::NonFinite };
    }
    let Some(tau) = tensions_canonical(c, p, a) else {
        return Violation::NonFinite;
    };
    let _ = (lo2, hi2);
    for &t in tau.iter().take(c.n_active) {
        if !t.is_finite() {
            return Violation::NonFinite;
        }
        mins[0] = mins[0].min(t);
        mins[1] = mins[1].max(t);
        if t < b.tension_min_n {
            return Violation::TensionLow;
        }
        if t > b.tension_max_n {
            return Violation::TensionHigh;
        }
    }
    Violation::None
}

/// Verify `plan` on a grid of step `dt_s` (plus the final instant). Allocation-free.
/// The ellipse is sampled with an exact-rotation recurrence for `sin/cos(omega t)`,
/// resynchronised every 64 steps.
pub fn verify_plan(plan: &EllipsePlan, bounds: &VerifyBounds, dt_s: f64) -> VerifyReport {
    let mut rep = VerifyReport {
        pass: false,
        violation: Violation::None,
        t_violation_s: f64::NAN,
        min_tension_n: f64::INFINITY,
        max_tension_n: f64::NEG_INFINITY,
        samples: 0,
    };
    if !(dt_s > 0.0) || !plan.duration_s().is_finite() {
        rep.violation = Violation::NonFinite;
        return rep;
    }
    let mut mm = [f64::INFINITY, f64::NEG_INFINITY];
    let (lo2, hi2) = (bounds.tension_min_n.powi(2), bounds.tension_max_n.powi(2));
    let fail = |rep: &mut VerifyReport, v: Violation, t: f64| {
        rep.violation = v;
        rep.t_violation_s = t;
    };
    // braking segment
    let t0 = plan.ellipse_start_s();
    if let Some(bs) = &plan.brake {
        let n = (bs.duration_s / dt_s).ceil() as usize;
        for k in 0..n {
            let t = k as f64 * dt_s;
            let (p, _, a) = bs.state(t);
            rep.samples += 1;
            let v = check_sample(plan, bounds, p, a, lo2, hi2, &mut mm);
            if v != Violation::None {
                fail(&mut rep, v, t);
                rep.min_tension_n = mm[0];
                rep.max_tension_n = mm[1];
                return rep;
            }
        }
    }
    // ellipse segment
    let e = &plan.ellipse;
    let tt = e.duration_s;
    let n = (tt / dt_s).ceil() as usize;
    let (sd, cd) = (e.omega * dt_s).sin_cos();
    let (mut sth, mut cth) = (0.0_f64, 1.0_f64);
    let w = e.omega;
    let inv_t = 1.0 / tt;
    for k in 0..=n {
        let t = if k == n { tt } else { k as f64 * dt_s };
        if k % 64 == 0 || k == n {
            (sth, cth) = (w * t).sin_cos();
        }
        let (u, u1, u2) = quintic(1.0 - t * inv_t);
        let du = -u1 * inv_t;
        let ddu = u2 * inv_t * inv_t;
        let mut p = [0.0; 3];
        let mut a = [0.0; 3];
        for i in 0..3 {
            let s = sth * e.cos_alpha[i] + cth * e.sin_alpha[i];
            let c = cth * e.cos_alpha[i] - sth * e.sin_alpha[i];
            let r = e.r[i];
            p[i] = e.center[i] + u * r * s;
            a[i] = r * (ddu * s + 2.0 * du * w * c - u * w * w * s);
        }
        rep.samples += 1;
        let v = check_sample(plan, bounds, p, a, lo2, hi2, &mut mm);
        if v != Violation::None {
            fail(&mut rep, v, t0 + t);
            rep.min_tension_n = mm[0];
            rep.max_tension_n = mm[1];
            return rep;
        }
        // advance the rotation by omega dt
        let ns = sth * cd + cth * sd;
        cth = cth * cd - sth * sd;
        sth = ns;
    }
    rep.pass = true;
    rep.min_tension_n = mm[0];
    rep.max_tension_n = mm[1];
    rep
}

/// The same plan with the ellipse duration replaced by `t_s`.
pub fn with_duration(plan: &EllipsePlan, t_s: f64) -> EllipsePlan {
    let mut p = *plan;
    p.ellipse.duration_s = t_s;
    p
}

/// "Exact" minimum ellipse duration for the plan's landing point: a downward scan in steps of
/// 5 % of the conservative duration, then bisection (to 1e-4 relative) between the last
/// passing and the first failing duration, every candidate verified on `dt_s`.
/// Returns the smallest verified duration (the conservative one if nothing shorter passes).
pub fn exact_min_duration(plan: &EllipsePlan, bounds: &VerifyBounds, dt_s: f64) -> f64 {
    let t_cons = plan.ellipse.duration_s;
    let mut pass_t = t_cons;
    let mut fail_t = 0.0;
    for k in (1..20).rev() {
        let t = t_cons * f64::from(k) / 20.0;
        if verify_plan(&with_duration(plan, t), bounds, dt_s).pass {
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
        if verify_plan(&with_duration(plan, mid), bounds, dt_s).pass {
            pass_t = mid;
        } else {
            fail_t = mid;
        }
    }
    pass_t
}

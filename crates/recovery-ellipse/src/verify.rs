//! Exact verification of a plan (beyond the thesis): true tensions by inverse dynamics on a
//! fine time grid must stay in `[tension_min, tension_max]` and the path inside the collision
//! box; and the "exact" minimum time by bisection on verified plans.
//!
//! Tensions are evaluated with the closed form (D.1)-(D.2) of the inverse dynamics
//! `S tau = m (pdd - g)` (`tau_j = -m rho_j k_j / (D z)`; equal to the direct 3x3 / 2x2 solve,
//! see `tests/bounds.rs::pseudo_tensions_equal_inverse_dynamics`), compared squared (no square
//! root), over chunks of 64 samples laid out for vectorisation.

use crate::plan::{EllipsePlan, tensions_canonical};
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
    /// First violation found (`Violation::None` if it passed).
    pub violation: Violation,
    /// Time of the chunk with the first violation, s (NaN if none).
    pub t_violation_s: f64,
    /// Smallest tension seen (up to the violation), N.
    pub min_tension_n: f64,
    /// Largest tension seen (up to the violation), N.
    pub max_tension_n: f64,
    /// Samples checked.
    pub samples: usize,
}

const CHUNK: usize = 64;

fn signed_sqrt(x: f64) -> f64 {
    if x >= 0.0 { x.sqrt() } else { -(-x).sqrt() }
}

/// Verify `plan` on a grid of step `dt_s` (plus the final instant). Allocation-free.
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
    let c = plan.canonical();
    let lo = c.lo;
    let hi = c.hi;
    let box_ok = |p: [f64; 3]| {
        p[0] >= lo[0] - 1e-9
            && p[0] <= hi[0] + 1e-9
            && (c.planar || (p[1] >= lo[1] - 1e-9 && p[1] <= hi[1] + 1e-9))
            && p[2] >= lo[2] - 1e-9
            && p[2] <= hi[2] + 1e-9
    };
    // braking segment: direct solve (short)
    if let Some(bs) = plan.brake() {
        let n = (bs.duration_s / dt_s).ceil() as usize;
        for k in 0..n {
            let t = k as f64 * dt_s;
            let (p, _, a) = bs.state(t);
            rep.samples += 1;
            let v = if !box_ok(p) {
                Violation::Collision
            } else if let Some(tau) = tensions_canonical(c, p, a) {
                let mut v = Violation::None;
                for &tj in tau.iter().take(c.n_active) {
                    rep.min_tension_n = rep.min_tension_n.min(tj);
                    rep.max_tension_n = rep.max_tension_n.max(tj);
                    if !tj.is_finite() {
                        v = Violation::NonFinite;
                    } else if tj < bounds.tension_min_n {
                        v = Violation::TensionLow;
                    } else if tj > bounds.tension_max_n {
                        v = Violation::TensionHigh;
                    }
                }
                v
            } else {
                Violation::NonFinite
            };
            if v != Violation::None {
                rep.violation = v;
                rep.t_violation_s = t;
                return rep;
            }
        }
    }
    let t0 = plan.ellipse_start_s();
    let e = plan.ellipse();
    let tt = e.duration_s;
    let n_total = (tt / dt_s).ceil() as usize + 1; // samples k = 0..=n, last one at t = T
    let (sd, cd) = (e.omega * dt_s).sin_cos();
    let w = e.omega;
    let w2 = w * w;
    let inv_t = 1.0 / tt;
    let ea: [f64; 3] = core::array::from_fn(|i| e.r[i] * e.cos_alpha[i]);
    let eb: [f64; 3] = core::array::from_fn(|i| e.r[i] * e.sin_alpha[i]);
    let g = c.g;
    let na = c.n_active;
    let coef2 = (c.mass / c.d).powi(2); // tau^2 = coef2 rho^2 k^2 / z^2
    let (mut smin, mut smax) = (f64::INFINITY, f64::NEG_INFINITY); // signed squared tensions
    let (mut pmin, mut pmax) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    let mut ts = [0.0; CHUNK];
    let mut sn = [0.0; CHUNK];
    let mut cs = [0.0; CHUNK];
    let mut k0 = 0usize;
    while k0 < n_total {
        let m = (n_total - k0).min(CHUNK);
        // sequential part: times and exact-rotation recurrence, resynchronised per chunk
        let t_start = k0 as f64 * dt_s;
        let (mut s, mut co) = (w * t_start).sin_cos();
        for i in 0..m {
            let k = k0 + i;
            ts[i] = if k + 1 == n_total {
                tt
            } else {
                (k as f64 * dt_s).min(tt)
            };
            if k + 1 == n_total {
                (s, co) = (w * tt).sin_cos();
            }
            sn[i] = s;
            cs[i] = co;
            let ns = s * cd + co * sd;
            co = co * cd - s * sd;
            s = ns;
        }
        // data-parallel part
        let (mut cmin, mut cmax) = (f64::INFINITY, f64::NEG_INFINITY);
        let (mut qmin, mut qmax) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for i in 0..m {
            let phi = 1.0 - ts[i] * inv_t;
            let p2 = phi * phi;
            let u = p2 * phi * (10.0 + phi * (-15.0 + 6.0 * phi));
            let om = 1.0 - phi;
            let u1 = 30.0 * p2 * om * om;
            let u2 = 60.0 * phi * (2.0 * phi - 1.0) * (phi - 1.0);
            let du = -u1 * inv_t;
            let ka = u2 * inv_t * inv_t - u * w2;
            let kb = 2.0 * du * w;
            let mut p = [0.0; 3];
            let mut a = [0.0; 3];
            for ax in 0..3 {
                let ss = sn[i] * ea[ax] + cs[i] * eb[ax];
                let cc = cs[i] * ea[ax] - sn[i] * eb[ax];
                p[ax] = e.center[ax] + u * ss;
                a[ax] = ka * ss + kb * cc;
                qmin[ax] = qmin[ax].min(p[ax]);
                qmax[ax] = qmax[ax].max(p[ax]);
            }
            let wz = a[2] + g;
            let qx = p[0] * wz - p[2] * a[0];
            let qy = p[1] * wz - p[2] * a[1];
            let inv_z2 = 1.0 / (p[2] * p[2]);
            for j in 0..na {
                let nj = c.n[j];
                let k = nj[0] * qx + nj[1] * qy + nj[2] * wz;
                let an = c.anchors[j];
                let rho2 =
                    (an[0] - p[0]) * (an[0] - p[0]) + (an[1] - p[1]) * (an[1] - p[1]) + p[2] * p[2];
                // tau = -m rho k / (D z) with z < 0: sign(tau) = sign(k)
                let t2 = coef2 * rho2 * k * k.abs() * inv_z2;
                cmin = cmin.min(t2);
                cmax = cmax.max(t2);
            }
        }
        rep.samples += m;
        smin = smin.min(cmin);
        smax = smax.max(cmax);
        for ax in 0..3 {
            pmin[ax] = pmin[ax].min(qmin[ax]);
            pmax[ax] = pmax[ax].max(qmax[ax]);
        }
        let tmin = bounds.tension_min_n;
        let low = if tmin > 0.0 {
            cmin < tmin * tmin
        } else {
            cmin < 0.0
        };
        let high = cmax > bounds.tension_max_n * bounds.tension_max_n;
        let coll = !(box_ok(qmin) && box_ok(qmax));
        let nonfinite = !(cmin.is_finite() && cmax.is_finite());
        if low || high || coll || nonfinite {
            rep.violation = if nonfinite {
                Violation::NonFinite
            } else if coll {
                Violation::Collision
            } else if low {
                Violation::TensionLow
            } else {
                Violation::TensionHigh
            };
            rep.t_violation_s = t0 + ts[0];
            rep.min_tension_n = signed_sqrt(smin).min(rep.min_tension_n);
            rep.max_tension_n = signed_sqrt(smax).max(rep.max_tension_n);
            return rep;
        }
        k0 += m;
    }
    rep.pass = true;
    rep.min_tension_n = signed_sqrt(smin).min(rep.min_tension_n);
    rep.max_tension_n = signed_sqrt(smax).max(rep.max_tension_n);
    rep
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

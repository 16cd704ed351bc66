//! Height limit `z_max` (5.39, 6.62), the natural-frequency window (5.31-5.33) and the
//! maximum accommodable failure speed `v_f,max` (5.34), re-derived for a general box.

use crate::ellipse::KWindow;
use crate::geometry::Canonical;
use crate::status::PlanStatus;

/// Derived limits for one robot and one broken cable (canonical frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// `cos(beta_max) = kappa m g / tau_max` (thesis: kappa = 1 spatial 5.38, 2 planar 6.62).
    pub cos_beta_max: f64,
    /// Height limit from `cos(beta_max)` (5.39 generalised: `-d c / sqrt(1 - c^2)` with `d` the
    /// largest horizontal anchor-to-footprint distance for level anchors;
    /// [`Canonical::z_top_for_ratio`] for any layout, D.13), canonical, m.
    pub z_max: f64,
    /// Effective top of the box: `min(box top, z_max)`, canonical, m.
    pub z_hi: f64,
    /// Barycentric bound `lambda_j <= lambda_max = tau_max cos(beta_max) / (2 m g)` (5.24,
    /// 5.40: 1/2 in the thesis's spatial case, 1 in the planar one).
    pub lambda_max: f64,
    /// Pseudo-tension window (5.13).
    pub kw: KWindow,
    /// Range `[P_min, P_max]` of the anchor-plane height over the static landing hull (box
    /// footprint with `0 <= L_j <= lambda_max D`), canonical, m (`[0, 0]` level; D.13).
    pub plane_range: [f64; 2],
}

impl Limits {
    /// Limits from the canonical geometry, the tension window and `kappa`.
    /// `None` if `cos(beta_max) >= 1` (tau_max too small for the chosen kappa).
    pub fn new(
        canon: &Canonical,
        tension_min_n: f64,
        tension_max_n: f64,
        kappa: f64,
    ) -> Option<Self> {
        let mg = canon.mass * canon.g;
        let c = kappa * mg / tension_max_n;
        if !(c > 0.0 && c < 1.0) {
            return None;
        }
        let z_max = canon.z_top_for_ratio(c);
        let z_hi = canon.hi[2].min(z_max);
        if !(z_hi > canon.lo[2]) {
            return None;
        }
        let lambda_max = tension_max_n * c / (2.0 * mg);
        Some(Self {
            cos_beta_max: c,
            z_max,
            z_hi,
            lambda_max,
            kw: KWindow {
                k_min: canon.d * tension_min_n * canon.gamma_hi / canon.mass,
                k_max: canon.d * tension_max_n * c / canon.mass,
            },
            plane_range: plane_range(canon, lambda_max),
        })
    }
}

/// `[P_min, P_max]` of the anchor plane over the box footprint clipped by
/// `0 <= L_j <= lambda_max D` (every landing region `Gamma(omega)` lies in it); the whole
/// footprint's range if the clip is empty.
fn plane_range(canon: &Canonical, lambda_max: f64) -> [f64; 2] {
    if canon.plane[0] == 0.0 && canon.plane[1] == 0.0 {
        return [canon.plane[2], canon.plane[2]];
    }
    if canon.planar {
        // the box's x range clipped by 0 <= L_j <= lambda_max D (D.14); P is linear in x
        let (mut x0, mut x1) = (canon.lo[0], canon.hi[0]);
        for j in 0..canon.n_active {
            let n = canon.n[j];
            let (ea, eb) = (-n[2] / n[0], (lambda_max * canon.d - n[2]) / n[0]);
            x0 = x0.max(ea.min(eb));
            x1 = x1.min(ea.max(eb));
        }
        if !(x1 >= x0) {
            (x0, x1) = (canon.lo[0], canon.hi[0]);
        }
        let (h0, h1) = (canon.plane_height(x0, 0.0), canon.plane_height(x1, 0.0));
        return [h0.min(h1), h0.max(h1)];
    }
    let f = &canon.footprint;
    let mut poly = crate::gamma::Polygon::rect(f[0][0], f[2][0], f[0][1], f[2][1]);
    for j in 0..canon.n_active {
        let n = canon.n[j];
        poly.clip(n[0], n[1], n[2]);
        poly.clip(-n[0], -n[1], lambda_max * canon.d - n[2]);
    }
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let pts: &[[f64; 2]] = if poly.n > 0 { &poly.v[..poly.n] } else { f };
    for v in pts {
        let h = canon.plane_height(v[0], v[1]);
        lo = lo.min(h);
        hi = hi.max(h);
    }
    [lo, hi]
}

/// Admissible window of `omega_n^2` (5.33), rad^2/s^2.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OmegaRange {
    /// Lower end (5.33a without its superfluous third term, see the derivation).
    pub w2_min: f64,
    /// Upper end (5.33b).
    pub w2_max: f64,
}

/// Horizontal-axis term of (5.31): `v^2 / ((p - lo)(hi - p))`.
#[inline]
fn axis_term(p: f64, v: f64, lo: f64, hi: f64) -> f64 {
    if v == 0.0 {
        0.0
    } else {
        v * v / ((p - lo) * (hi - p))
    }
}

/// Is the canonical point strictly inside the collision box below `z_hi`?
#[inline]
pub fn inside_box(canon: &Canonical, lim: &Limits, p: [f64; 3]) -> bool {
    let hor = |i: usize| p[i] > canon.lo[i] && p[i] < canon.hi[i];
    hor(0) && (canon.planar || hor(1)) && p[2] > canon.lo[2] && p[2] < lim.z_hi
}

/// The window of `omega_n^2` for which a collision-free ellipse exists (5.31-5.33, D.7, D.13):
/// `omega^2 > v_i^2 / ((p_i - lo_i)(hi_i - p_i))` for the horizontal axes and
/// `(2 g (z_f - z_lo) + vz^2) / Q < omega^2 < (2 g (z_hi - z_f) - vz^2) / P` with
/// `Q = (P_max - z_lo)^2 - (P_max - z_f)^2`, `P = (P_min - z_f)^2 - (P_min - z_hi)^2`
/// (`z_lo^2 - z_f^2`, `z_f^2 - z_hi^2` for level anchors, where the window is exact; a
/// superset of the `omega` with a landing region otherwise).
#[inline]
pub fn omega_range(
    canon: &Canonical,
    lim: &Limits,
    pf: [f64; 3],
    vf: [f64; 3],
) -> Result<OmegaRange, PlanStatus> {
    if !inside_box(canon, lim, pf) {
        return Err(PlanStatus::OutsideCollisionBox);
    }
    let g = canon.g;
    let (zl, zh, z) = (canon.lo[2], lim.z_hi, pf[2]);
    let mut w2_min = axis_term(pf[0], vf[0], canon.lo[0], canon.hi[0]);
    if !canon.planar {
        w2_min = w2_min.max(axis_term(pf[1], vf[1], canon.lo[1], canon.hi[1]));
    }
    let vz2 = vf[2] * vf[2];
    let (pq, qq) = vertical_denominators(lim, zl, zh, z);
    w2_min = w2_min.max((2.0 * g * (z - zl) + vz2) / qq);
    let w2_max = (2.0 * g * (zh - z) - vz2) / pq;
    if w2_max > w2_min && w2_max > 0.0 && pq > 0.0 && qq > 0.0 {
        Ok(OmegaRange { w2_min, w2_max })
    } else {
        Err(PlanStatus::SpeedTooHigh)
    }
}

/// `(P, Q)` of [`omega_range`]: `P = (P_min - z)^2 - (P_min - z_hi)^2`,
/// `Q = (P_max - z_lo)^2 - (P_max - z)^2`.
#[inline]
fn vertical_denominators(lim: &Limits, zl: f64, zh: f64, z: f64) -> (f64, f64) {
    let [pmin, pmax] = lim.plane_range;
    let sq = |x: f64| x * x;
    (sq(pmin - z) - sq(pmin - zh), sq(pmax - zl) - sq(pmax - z))
}

/// The three limit speeds of (5.34) at the canonical point `p` (squared, m^2/s^2):
/// `[v_x^2, v_y^2, v_z^2]` with `v_i^2 = Z min(D_i, P) / P`, `Z = 2 g (z_hi - z)`,
/// `D_i = (p_i - lo_i)(hi_i - p_i)` and `v_z^2 = (Z Q - Y P) / (P + Q)`, `Y = 2 g (z - z_lo)`,
/// with `P`, `Q` of [`omega_range`] (level anchors: `P = z^2 - z_hi^2` and
/// `v_z^2 = 2 g (z_hi - z)(z - z_lo) / (-(z_lo + z_hi))`). The planar case has no `v_y`.
pub fn limit_speeds_sq(canon: &Canonical, lim: &Limits, p: [f64; 3]) -> [f64; 3] {
    let g = canon.g;
    let (zl, zh, z) = (canon.lo[2], lim.z_hi, p[2]);
    let zz = 2.0 * g * (zh - z);
    let yy = 2.0 * g * (z - zl);
    let (pp, qq) = vertical_denominators(lim, zl, zh, z);
    let di = |i: usize| (p[i] - canon.lo[i]) * (canon.hi[i] - p[i]);
    let vx = zz * di(0).min(pp) / pp;
    let vy = if canon.planar {
        f64::INFINITY
    } else {
        zz * di(1).min(pp) / pp
    };
    let vz = (zz * qq - yy * pp) / (pp + qq);
    [vx, vy, vz]
}

/// Maximum failure speed accommodable in any direction at canonical `p` (5.34), m/s;
/// 0 outside the box. For a non-level layout it is the speed up to which the (superset)
/// window of [`omega_range`] is non-empty in every direction (D.13).
pub fn v_f_max(canon: &Canonical, lim: &Limits, p: [f64; 3]) -> f64 {
    if !inside_box(canon, lim, p) {
        return 0.0;
    }
    let v = limit_speeds_sq(canon, lim, p);
    v[0].min(v[1]).min(v[2]).max(0.0).sqrt()
}

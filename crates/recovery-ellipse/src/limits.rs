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
    /// largest horizontal anchor-to-footprint distance), canonical, m.
    pub z_max: f64,
    /// Effective top of the box: `min(box top, z_max)`, canonical, m.
    pub z_hi: f64,
    /// Barycentric bound `lambda_j <= lambda_max = tau_max cos(beta_max) / (2 m g)` (5.24,
    /// 5.40: 1/2 in the thesis's spatial case, 1 in the planar one).
    pub lambda_max: f64,
    /// Pseudo-tension window (5.13).
    pub kw: KWindow,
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
        let z_max = -canon.d_horizontal_max * c / (1.0 - c * c).sqrt();
        let z_hi = canon.hi[2].min(z_max);
        if !(z_hi > canon.lo[2]) {
            return None;
        }
        Some(Self {
            cos_beta_max: c,
            z_max,
            z_hi,
            lambda_max: tension_max_n * c / (2.0 * mg),
            kw: KWindow {
                k_min: canon.d * tension_min_n / canon.mass,
                k_max: canon.d * tension_max_n * c / canon.mass,
            },
        })
    }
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

/// The window of `omega_n^2` for which a collision-free ellipse exists (5.31-5.33):
/// `omega^2 > v_i^2 / ((p_i - lo_i)(hi_i - p_i))` for the horizontal axes and
/// `(2 g (z_f - z_lo) + vz^2) / (z_lo^2 - z_f^2) < omega^2 < (2 g (z_hi - z_f) - vz^2) / (z_f^2 - z_hi^2)`.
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
    w2_min = w2_min.max((2.0 * g * (z - zl) + vz2) / (zl * zl - z * z));
    let w2_max = (2.0 * g * (zh - z) - vz2) / (z * z - zh * zh);
    if w2_max > w2_min && w2_max > 0.0 {
        Ok(OmegaRange { w2_min, w2_max })
    } else {
        Err(PlanStatus::SpeedTooHigh)
    }
}

/// The three limit speeds of (5.34) at the canonical point `p` (squared, m^2/s^2):
/// `[v_x^2, v_y^2, v_z^2]` with `v_i^2 = Z min(D_i, P) / P`, `Z = 2 g (z_hi - z)`,
/// `P = z^2 - z_hi^2`, `D_i = (p_i - lo_i)(hi_i - p_i)` and
/// `v_z^2 = 2 g (z_hi - z)(z - z_lo) / (-(z_lo + z_hi))`. The planar case has no `v_y`.
pub fn limit_speeds_sq(canon: &Canonical, lim: &Limits, p: [f64; 3]) -> [f64; 3] {
    let g = canon.g;
    let (zl, zh, z) = (canon.lo[2], lim.z_hi, p[2]);
    let zz = 2.0 * g * (zh - z);
    let pp = z * z - zh * zh;
    let di = |i: usize| (p[i] - canon.lo[i]) * (canon.hi[i] - p[i]);
    let vx = zz * di(0).min(pp) / pp;
    let vy = if canon.planar {
        f64::INFINITY
    } else {
        zz * di(1).min(pp) / pp
    };
    let vz = 2.0 * g * (zh - z) * (z - zl) / (-(zl + zh));
    [vx, vy, vz]
}

/// Maximum failure speed accommodable in any direction at canonical `p` (5.34), m/s;
/// 0 outside the box.
pub fn v_f_max(canon: &Canonical, lim: &Limits, p: [f64; 3]) -> f64 {
    if !inside_box(canon, lim, p) {
        return 0.0;
    }
    let v = limit_speeds_sq(canon, lim, p);
    v[0].min(v[1]).min(v[2]).max(0.0).sqrt()
}

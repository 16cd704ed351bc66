//! The decaying natural-frequency ellipse (thesis 5.2-5.6) in canonical coordinates and its
//! conservative pseudo-tension bounds (5.14-5.18, 5.26-5.27, re-derived).

use crate::geometry::Canonical;
use crate::quintic::{U1_ABS_MAX, U2_ABS_MAX, quintic};

/// One elliptical recovery: `p(t) = p_c + U(1 - t/T) r .* sin(omega t + alpha)` (canonical).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ellipse {
    /// Landing point `p_c`, canonical, m.
    pub center: [f64; 3],
    /// Amplitudes `r` (5.3), m.
    pub r: [f64; 3],
    /// `sin(alpha_i)` (5.5).
    pub sin_alpha: [f64; 3],
    /// `cos(alpha_i)` (5.5).
    pub cos_alpha: [f64; 3],
    /// Natural frequency `omega_n = sqrt(-g / z_c)`, rad/s.
    pub omega: f64,
    /// Duration `T`, s.
    pub duration_s: f64,
}

impl Ellipse {
    /// The ellipse through the failure state `(pf, vf)` (canonical) landing at `pc` in `T`
    /// (position and velocity continuity, 5.3-5.5) for level anchors at canonical `z = 0`
    /// (`omega = sqrt(-g / z_c)`). `None` if `z_c >= 0` or `T <= 0`. For any layout use
    /// [`Ellipse::through_omega`] with [`Canonical::omega_sq_at`].
    #[inline]
    pub fn through(pf: [f64; 3], vf: [f64; 3], pc: [f64; 3], g: f64, t: f64) -> Option<Self> {
        if !(pc[2] < 0.0) {
            return None;
        }
        Self::through_omega(pf, vf, pc, (-g / pc[2]).sqrt(), t)
    }

    /// The ellipse through `(pf, vf)` landing at `pc` in `T` at the frequency `omega` (rad/s;
    /// the natural frequency of `pc` is `sqrt(g / h(pc))`, D.13). `None` unless `omega > 0` and
    /// `T > 0`.
    #[inline]
    pub fn through_omega(
        pf: [f64; 3],
        vf: [f64; 3],
        pc: [f64; 3],
        omega: f64,
        t: f64,
    ) -> Option<Self> {
        if !(omega > 0.0) || !omega.is_finite() || !(t > 0.0) {
            return None;
        }
        let mut r = [0.0; 3];
        let mut sa = [0.0; 3];
        let mut ca = [1.0, 1.0, 1.0];
        for i in 0..3 {
            let vb = vf[i] / omega;
            let dp = pf[i] - pc[i];
            let ri = vb.hypot(dp);
            r[i] = ri;
            if ri > 0.0 {
                // alpha = atan2(p_f - p_c, v_f / omega): r sin(alpha) = p_f - p_c,
                // r omega cos(alpha) = v_f.
                sa[i] = dp / ri;
                ca[i] = vb / ri;
            }
        }
        Some(Self {
            center: pc,
            r,
            sin_alpha: sa,
            cos_alpha: ca,
            omega,
            duration_s: t,
        })
    }

    /// Position, velocity, acceleration (canonical) at time `t` in `[0, T]` (clamped).
    #[inline]
    pub fn state(&self, t: f64) -> ([f64; 3], [f64; 3], [f64; 3]) {
        let tt = self.duration_s;
        let t = t.clamp(0.0, tt);
        let (u, u1, u2) = quintic(1.0 - t / tt);
        let (sth, cth) = (self.omega * t).sin_cos();
        let w = self.omega;
        let du = -u1 / tt; // dU/dt
        let ddu = u2 / (tt * tt); // d2U/dt2
        let mut p = [0.0; 3];
        let mut v = [0.0; 3];
        let mut a = [0.0; 3];
        for i in 0..3 {
            let s = sth * self.cos_alpha[i] + cth * self.sin_alpha[i];
            let c = cth * self.cos_alpha[i] - sth * self.sin_alpha[i];
            let r = self.r[i];
            p[i] = self.center[i] + u * r * s;
            v[i] = r * (du * s + u * w * c);
            a[i] = r * (ddu * s + 2.0 * du * w * c - u * w * w * s);
        }
        (p, v, a)
    }
}

/// Coefficients of the bounds (5.17): `e_j(T) = a + b/T + c/T^2 <= k_j(t) <= e*_j(T) =
/// a* + b*/T + c*/T^2` with `b* = -b`, `c* = -c`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BoundCoeffs {
    /// `a_j` (T -> infinity limit of the lower bound).
    pub a: f64,
    /// `b_j` (<= 0).
    pub b: f64,
    /// `c_j` (<= 0).
    pub c: f64,
    /// `a*_j` (T -> infinity limit of the upper bound).
    pub a_star: f64,
}

/// Coefficients of (5.17) for cable `j`, re-derived (docs/ellipse-derivation.md, eq. D.4;
/// `pc`, `r` in sheared coordinates for a non-level layout, D.13):
/// with `L = L_j(p_c)`, `S = |N_jx| r_x + |N_jy| r_y`, `A = r_z |L| + |z_c| S`:
/// `a = g L - omega^2 r_z |L|`, `a* = g L + omega^2 r_z |L|`,
/// `b = -2 omega (15/8) (A + r_z S)`, `c = -(10 sqrt 3 / 3) A`.
#[inline]
pub fn bound_coeffs(
    canon: &Canonical,
    j: usize,
    pc: [f64; 3],
    r: [f64; 3],
    omega: f64,
) -> BoundCoeffs {
    let n = canon.n[j];
    let l = canon.l_j(j, pc[0], pc[1]);
    let la = l.abs();
    let s = n[0].abs() * r[0] + n[1].abs() * r[1];
    let aa = r[2] * la + pc[2].abs() * s;
    let w2 = omega * omega;
    BoundCoeffs {
        a: canon.g * l - w2 * r[2] * la,
        b: -2.0 * omega * U1_ABS_MAX * (aa + r[2] * s),
        c: -U2_ABS_MAX * aa,
        a_star: canon.g * l + w2 * r[2] * la,
    }
}

/// Conservative pseudo-tension window `[k_min, k_max]` (5.13 with a lower margin, D.13):
/// `k_min = D tau_min gamma_hi / m` (since `h / rho_j <= gamma_hi`, 1 for level anchors where
/// `h / rho_j = cos beta_j`), `k_max = D tau_max cos(beta_max) / m`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KWindow {
    /// Lower pseudo-tension bound.
    pub k_min: f64,
    /// Upper pseudo-tension bound.
    pub k_max: f64,
}

/// Smallest `T` with `e(T) >= k_min` (positive root of `(a - k_min) T^2 + b T + c = 0`,
/// 5.26a), `INFINITY` when `a <= k_min`.
#[inline]
pub fn t_lower(bc: &BoundCoeffs, k_min: f64) -> f64 {
    let a = bc.a - k_min;
    if !(a > 0.0) {
        return f64::INFINITY;
    }
    let disc = bc.b * bc.b - 4.0 * a * bc.c;
    (-bc.b + disc.sqrt()) / (2.0 * a)
}

/// Smallest `T` with `e*(T) <= k_max` (positive root of `(a* - k_max) T^2 - b T - c = 0`,
/// 5.26b), `INFINITY` when `a* >= k_max`.
#[inline]
pub fn t_upper(bc: &BoundCoeffs, k_max: f64) -> f64 {
    let q = k_max - bc.a_star;
    if !(q > 0.0) {
        return f64::INFINITY;
    }
    let disc = bc.b * bc.b - 4.0 * q * bc.c;
    (-bc.b + disc.sqrt()) / (2.0 * q)
}

/// Conservative minimum time (5.27) for landing at `pc` from `(pf, vf)` (canonical);
/// `INFINITY` when no finite time satisfies the bounds or `pc` is not below the anchor plane.
/// Any layout (D.13): the bounds (D.4) are evaluated in sheared coordinates
/// (`z' = z - P(x, y)`, `z'_c = -h(p_c)`, sheared amplitude `r'_z`), where the anchors are
/// level; for level anchors this is (D.4) itself.
#[inline]
pub fn t_min(canon: &Canonical, kw: KWindow, pf: [f64; 3], vf: [f64; 3], pc: [f64; 3]) -> f64 {
    let h = canon.depth_below_plane(pc);
    if !(h > 0.0) {
        return f64::INFINITY;
    }
    let w2 = canon.g / h;
    let omega = w2.sqrt();
    let inv_w2 = 1.0 / w2;
    let (pfs, vfs) = (canon.shear_point(pf), canon.shear_vec(vf));
    let pcs = [pc[0], pc[1], -h];
    let mut r = [0.0; 3];
    for i in 0..3 {
        let dp = pcs[i] - pfs[i];
        r[i] = (vfs[i] * vfs[i] * inv_w2 + dp * dp).sqrt();
    }
    let mut t: f64 = 0.0;
    for j in 0..canon.n_active {
        let bc = bound_coeffs(canon, j, pcs, r, omega);
        t = t.max(t_lower(&bc, kw.k_min)).max(t_upper(&bc, kw.k_max));
    }
    t
}

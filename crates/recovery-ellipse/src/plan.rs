//! A recovery plan sampled per control cycle: optional constant-deceleration braking segment,
//! then the decaying ellipse, then rest at the landing point. `sample` and the feed-forward
//! tensions do not allocate, lock or panic.

use crate::ellipse::Ellipse;
use crate::geometry::Canonical;

/// Straight braking segment `p(t) = p0 + v0 t + a t^2 / 2` (canonical), `t in [0, duration]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BrakeSegment {
    /// Start position (detected failure state), canonical, m.
    pub p0: [f64; 3],
    /// Start velocity, canonical, m/s.
    pub v0: [f64; 3],
    /// Constant acceleration, canonical, m/s^2.
    pub a: [f64; 3],
    /// Duration, s.
    pub duration_s: f64,
}

impl BrakeSegment {
    /// Canonical position, velocity and acceleration at `t` (clamped to the segment).
    #[inline]
    pub fn state(&self, t: f64) -> ([f64; 3], [f64; 3], [f64; 3]) {
        let t = t.clamp(0.0, self.duration_s);
        let mut p = [0.0; 3];
        let mut v = [0.0; 3];
        for i in 0..3 {
            p[i] = self.p0[i] + self.v0[i] * t + 0.5 * self.a[i] * t * t;
            v[i] = self.v0[i] + self.a[i] * t;
        }
        (p, v, self.a)
    }
}

/// A complete, self-contained recovery plan (`Copy`, no heap). The world-frame coefficients
/// of the ellipse are precomputed so that [`EllipsePlan::sample`] is a `sin_cos`, the quintic
/// and a few multiply-adds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EllipsePlan {
    canon: Canonical,
    brake: Option<BrakeSegment>,
    ellipse: Ellipse,
    n_cables: usize,
    w_center: [f64; 3],
    w_a: [f64; 3],
    w_b: [f64; 3],
}

impl EllipsePlan {
    /// Assemble a plan (precomputes the world-frame coefficients).
    pub fn new(
        canon: Canonical,
        brake: Option<BrakeSegment>,
        ellipse: Ellipse,
        n_cables: usize,
    ) -> Self {
        let a: [f64; 3] = core::array::from_fn(|i| ellipse.r[i] * ellipse.cos_alpha[i]);
        let b: [f64; 3] = core::array::from_fn(|i| ellipse.r[i] * ellipse.sin_alpha[i]);
        Self {
            canon,
            brake,
            ellipse,
            n_cables,
            w_center: canon.to_world(ellipse.center),
            w_a: canon.vec_to_world(a),
            w_b: canon.vec_to_world(b),
        }
    }

    /// The same plan with the ellipse duration replaced by `t_s` (same landing point).
    pub fn with_duration(&self, t_s: f64) -> Self {
        let mut p = *self;
        p.ellipse.duration_s = t_s;
        p
    }

    /// Canonical frame of the robot after the break.
    pub fn canonical(&self) -> &Canonical {
        &self.canon
    }
    /// The ellipse (canonical frame).
    pub fn ellipse(&self) -> &Ellipse {
        &self.ellipse
    }
    /// The braking transition, if any.
    pub fn brake(&self) -> Option<&BrakeSegment> {
        self.brake.as_ref()
    }
    /// Number of cables of the robot (length of the feed-forward buffer).
    pub fn n_cables(&self) -> usize {
        self.n_cables
    }

    /// Start time of the ellipse, s after detection.
    #[inline]
    pub fn ellipse_start_s(&self) -> f64 {
        self.brake.map_or(0.0, |b| b.duration_s)
    }

    /// Total duration (braking + ellipse), s.
    #[inline]
    pub fn duration_s(&self) -> f64 {
        self.ellipse_start_s() + self.ellipse.duration_s
    }

    /// Landing point in world, m.
    pub fn landing_point_in_world(&self) -> [f64; 3] {
        self.w_center
    }

    /// Canonical state at `t` s after detection (rest at the landing point after the end).
    #[inline]
    pub fn sample_canonical(&self, t: f64) -> ([f64; 3], [f64; 3], [f64; 3]) {
        if let Some(b) = self.brake.as_ref().filter(|b| t < b.duration_s) {
            return b.state(t);
        }
        let te = t - self.ellipse_start_s();
        if te >= self.ellipse.duration_s {
            return (self.ellipse.center, [0.0; 3], [0.0; 3]);
        }
        self.ellipse.state(te)
    }

    /// Position (m), velocity (m/s), acceleration (m/s^2) in world at `t` s after detection
    /// (clamped to the start; rest at the landing point after the end).
    /// Real-time safe: no allocation, no panic.
    #[inline]
    pub fn sample(&self, t: f64) -> ([f64; 3], [f64; 3], [f64; 3]) {
        let t0 = self.ellipse_start_s();
        if t < t0 {
            let (p, v, a) = self.sample_canonical(t);
            return (
                self.canon.to_world(p),
                self.canon.vec_to_world(v),
                self.canon.vec_to_world(a),
            );
        }
        let e = &self.ellipse;
        let tt = e.duration_s;
        let te = t - t0;
        if !(te < tt) {
            return (self.w_center, [0.0; 3], [0.0; 3]);
        }
        let (u, u1, u2) = crate::quintic::quintic(1.0 - te / tt);
        let (sth, cth) = (e.omega * te).sin_cos();
        let w = e.omega;
        let du = -u1 / tt;
        let ka = u2 / (tt * tt) - u * w * w;
        let kb = 2.0 * du * w;
        let kv = u * w;
        let mut p = [0.0; 3];
        let mut v = [0.0; 3];
        let mut a = [0.0; 3];
        for i in 0..3 {
            let s = sth * self.w_a[i] + cth * self.w_b[i];
            let c = cth * self.w_a[i] - sth * self.w_b[i];
            p[i] = self.w_center[i] + u * s;
            v[i] = du * s + kv * c;
            a[i] = ka * s + kb * c;
        }
        (p, v, a)
    }

    /// Feed-forward tensions (N) at `t` by inverse dynamics `S tau = m (pdd - g)`, written into
    /// `out[cable]` in config order (the broken cable gets 0). Returns `false` (and writes
    /// nothing) if `out` is shorter than the cable count or the structure matrix is singular.
    /// Real-time safe: no allocation, no panic.
    #[inline]
    pub fn feedforward_tensions(&self, t: f64, out: &mut [f64]) -> bool {
        if out.len() < self.n_cables {
            return false;
        }
        let (p, _, a) = self.sample_canonical(t);
        let Some(tau) = tensions_canonical(&self.canon, p, a) else {
            return false;
        };
        for o in out.iter_mut().take(self.n_cables) {
            *o = 0.0;
        }
        for j in 0..self.canon.n_active {
            out[self.canon.cable_index[j]] = tau[j];
        }
        true
    }
}

/// Tensions of the intact cables (canonical order) from `S tau = m (pdd - g)` at canonical
/// position `p` and acceleration `a`, solved directly (Cramer's rule on the 3x3 / 2x2 system
/// in the anchor vectors), independently of the pseudo-tension formulas.
#[inline]
pub fn tensions_canonical(canon: &Canonical, p: [f64; 3], a: [f64; 3]) -> Option<[f64; 3]> {
    let m = canon.mass;
    let f = [m * a[0], m * a[1], m * (a[2] + canon.g)];
    let b: [[f64; 3]; 3] = core::array::from_fn(|j| {
        let aj = canon.anchors[j];
        [aj[0] - p[0], aj[1] - p[1], aj[2] - p[2]]
    });
    let rho = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if canon.planar {
        // unknowns mu_j = tau_j / rho_j in the (x, z) plane
        let det = b[0][0] * b[1][2] - b[1][0] * b[0][2];
        if !(det.abs() > 1e-300) {
            return None;
        }
        let mu0 = (f[0] * b[1][2] - b[1][0] * f[2]) / det;
        let mu1 = (b[0][0] * f[2] - f[0] * b[0][2]) / det;
        return Some([mu0 * rho(b[0]), mu1 * rho(b[1]), 0.0]);
    }
    let cross = |u: [f64; 3], v: [f64; 3]| {
        [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ]
    };
    let dot = |u: [f64; 3], v: [f64; 3]| u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
    let c12 = cross(b[1], b[2]);
    let det = dot(b[0], c12);
    if !(det.abs() > 1e-300) {
        return None;
    }
    let mu0 = dot(f, c12) / det;
    let mu1 = dot(b[0], cross(f, b[2])) / det;
    let mu2 = dot(b[0], cross(b[1], f)) / det;
    Some([mu0 * rho(b[0]), mu1 * rho(b[1]), mu2 * rho(b[2])])
}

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

/// A complete, self-contained recovery plan (`Copy`, no heap).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EllipsePlan {
    /// Canonical frame of the robot after the break (world transform and anchors).
    pub canon: Canonical,
    /// Optional braking transition before the ellipse (beyond the thesis, used when
    /// `v_f > v_f,max`).
    pub brake: Option<BrakeSegment>,
    /// The decaying ellipse (starts when the braking segment ends).
    pub ellipse: Ellipse,
    /// Number of cables of the robot (the feed-forward buffer length).
    pub n_cables: usize,
}

impl EllipsePlan {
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
        self.canon.to_world(self.ellipse.center)
    }

    /// Canonical state at `t` s after detection (rest at the landing point after the end).
    #[inline]
    pub fn sample_canonical(&self, t: f64) -> ([f64; 3], [f64; 3], [f64; 3]) {
        if let Some(b) = &self.brake {
            if t < b.duration_s {
                return b.state(t);
            }
        }
        let te = t - self.ellipse_start_s();
        if te >= self.ellipse.duration_s {
            return (self.ellipse.center, [0.0; 3], [0.0; 3]);
        }
        self.ellipse.state(te)
    }

    /// Position (m), velocity (m/s), acceleration (m/s^2) in world at `t` s after detection.
    /// Real-time safe: no allocation, no panic.
    #[inline]
    pub fn sample(&self, t: f64) -> ([f64; 3], [f64; 3], [f64; 3]) {
        let (p, v, a) = self.sample_canonical(t);
        (self.canon.to_world(p), self.canon.vec_to_world(v), self.canon.vec_to_world(a))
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
        [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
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

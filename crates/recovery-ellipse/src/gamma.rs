//! The feasible landing region `Gamma(omega)` (5.28-5.29, 5.40): the collision rectangle of
//! landing centres intersected with the tension half-planes `0 < L_j(p_c) <= lambda_max D`
//! and, for non-level anchors, the vertical collision slab of the centre (D.13).
//! Fixed-capacity polygon, no allocation.

use crate::geometry::Canonical;
use crate::limits::Limits;

/// Polygon capacity (4 rectangle vertices + at most one per clipping half-plane).
pub const POLY_CAP: usize = 16;

/// Convex polygon (counter-clockwise), fixed capacity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Polygon {
    /// Vertex count.
    pub n: usize,
    /// Vertices `[x, y]`, canonical, m.
    pub v: [[f64; 2]; POLY_CAP],
}

impl Polygon {
    /// Axis-aligned rectangle (empty if degenerate).
    pub fn rect(x0: f64, x1: f64, y0: f64, y1: f64) -> Self {
        let mut p = Self {
            n: 0,
            v: [[0.0; 2]; POLY_CAP],
        };
        if x1 > x0 && y1 > y0 {
            p.v[0] = [x0, y0];
            p.v[1] = [x1, y0];
            p.v[2] = [x1, y1];
            p.v[3] = [x0, y1];
            p.n = 4;
        }
        p
    }

    /// Keep the part where `a x + b y + c >= 0` (Sutherland-Hodgman, one plane).
    pub fn clip(&mut self, a: f64, b: f64, c: f64) {
        if self.n == 0 {
            return;
        }
        let f = |p: [f64; 2]| a * p[0] + b * p[1] + c;
        // fast path: nothing to cut
        let mut all_in = true;
        for i in 0..self.n {
            if f(self.v[i]) < 0.0 {
                all_in = false;
                break;
            }
        }
        if all_in {
            return;
        }
        // copy only the live vertices (not the whole fixed-capacity array)
        let src_n = self.n;
        let mut src_v = [[0.0; 2]; POLY_CAP];
        src_v[..src_n].copy_from_slice(&self.v[..src_n]);
        self.n = 0;
        for i in 0..src_n {
            let p = src_v[i];
            let q = src_v[if i + 1 == src_n { 0 } else { i + 1 }];
            let (fp, fq) = (f(p), f(q));
            if fp >= 0.0 {
                self.push(p);
            }
            if (fp >= 0.0) != (fq >= 0.0) {
                let t = fp / (fp - fq);
                self.push([p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]);
            }
        }
        if self.n < 3 {
            self.n = 0;
        }
    }

    fn push(&mut self, p: [f64; 2]) {
        if self.n < POLY_CAP {
            self.v[self.n] = p;
            self.n += 1;
        }
    }

    /// Signed area, m^2.
    pub fn area(&self) -> f64 {
        let mut s = 0.0;
        for i in 0..self.n {
            let (p, q) = (self.v[i], self.v[(i + 1) % self.n]);
            s += p[0] * q[1] - q[0] * p[1];
        }
        0.5 * s
    }

    /// Area centroid (vertex mean for degenerate polygons); `None` if empty. Computed relative
    /// to the first vertex (no cancellation on thin slivers) and projected back onto the
    /// polygon, so the result always lies in it.
    pub fn centroid(&self) -> Option<[f64; 2]> {
        if self.n == 0 {
            return None;
        }
        let o = self.v[0];
        let rel = |i: usize| {
            let q = self.v[i % self.n];
            [q[0] - o[0], q[1] - o[1]]
        };
        let (mut a2, mut cx, mut cy) = (0.0, 0.0, 0.0);
        for i in 1..self.n.saturating_sub(1) {
            let (p, q) = (rel(i), rel(i + 1));
            let cr = p[0] * q[1] - q[0] * p[1];
            a2 += cr;
            cx += (p[0] + q[0]) * cr;
            cy += (p[1] + q[1]) * cr;
        }
        let c = if a2.abs() > 1e-12 {
            [o[0] + cx / (3.0 * a2), o[1] + cy / (3.0 * a2)]
        } else {
            let (mut mx, mut my) = (0.0, 0.0);
            for i in 0..self.n {
                mx += self.v[i][0];
                my += self.v[i][1];
            }
            let n = self.n as f64;
            [mx / n, my / n]
        };
        self.project(c)
    }

    /// Closest point of the (convex, counter-clockwise) polygon to `p`.
    pub fn project(&self, p: [f64; 2]) -> Option<[f64; 2]> {
        if self.n == 0 {
            return None;
        }
        let edge = |i: usize| {
            let a = self.v[i];
            let b = self.v[if i + 1 == self.n { 0 } else { i + 1 }];
            (a, [b[0] - a[0], b[1] - a[1]])
        };
        // inside (the common case for centroids): no distance computations
        let inside = (0..self.n).all(|i| {
            let (a, e) = edge(i);
            e[0] * (p[1] - a[1]) - e[1] * (p[0] - a[0]) >= 0.0
        });
        if inside {
            return Some(p);
        }
        let mut best = (f64::INFINITY, p);
        for i in 0..self.n {
            let (a, e) = edge(i);
            let w = [p[0] - a[0], p[1] - a[1]];
            let ee = e[0] * e[0] + e[1] * e[1];
            let t = if ee > 0.0 {
                ((e[0] * w[0] + e[1] * w[1]) / ee).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let q = [a[0] + t * e[0], a[1] + t * e[1]];
            let d = (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2);
            if d < best.0 {
                best = (d, q);
            }
        }
        Some(best.1)
    }
}

/// Collision interval of landing-centre coordinates on one axis (5.29 for a box `[lo, hi]`):
/// `c > (vb^2 + p^2 - lo^2) / (2 (p - lo))` and `c < (hi^2 - p^2 - vb^2) / (2 (hi - p))`,
/// `vb = v / omega`.
#[inline]
pub fn axis_interval(p: f64, v: f64, omega: f64, lo: f64, hi: f64) -> (f64, f64) {
    let vb2 = (v / omega).powi(2);
    (
        (vb2 + p * p - lo * lo) / (2.0 * (p - lo)),
        (hi * hi - p * p - vb2) / (2.0 * (hi - p)),
    )
}

/// `Gamma(omega)` for the spatial case (canonical `x_c, y_c`). Inputs must be inside the box.
pub fn gamma_polygon(
    canon: &Canonical,
    lim: &Limits,
    pf: [f64; 3],
    vf: [f64; 3],
    omega: f64,
) -> Polygon {
    let (x0, x1) = axis_interval(pf[0], vf[0], omega, canon.lo[0], canon.hi[0]);
    let (y0, y1) = axis_interval(pf[1], vf[1], omega, canon.lo[1], canon.hi[1]);
    let mut poly = Polygon::rect(x0, x1, y0, y1);
    let dl = lim.lambda_max * canon.d;
    let eps = 1e-9 * canon.d;
    for j in 0..3 {
        let n = canon.n[j];
        // L_j > 0 (landing point inside the residual workspace) ...
        poly.clip(n[0], n[1], n[2] - eps);
        // ... and L_j <= lambda_max D (conservative a*_j <= k_max, 5.24/5.40).
        poly.clip(-n[0], -n[1], dl - n[2]);
    }
    let pl = canon.plane;
    if pl[0] != 0.0 || pl[1] != 0.0 {
        // Non-level anchors (D.13): the centre height is z_c = P(x_c, y_c) - g / omega^2, and
        // its collision interval (D.7 on the vertical axis) is a slab of (x_c, y_c). For level
        // anchors the slab is all or nothing and the omega window (D.5) already decides it.
        let (z0, z1) = axis_interval(pf[2], vf[2], omega, canon.lo[2], lim.z_hi);
        let hc = canon.g / (omega * omega);
        poly.clip(pl[0], pl[1], pl[2] - hc - z0);
        poly.clip(-pl[0], -pl[1], z1 + hc - pl[2]);
    }
    poly
}

/// `Gamma(omega)` for the planar case: an interval of `x_c` (6.51-6.54), `None` if empty.
/// For an anchor line that is not level (D.14) the vertical collision interval of
/// `z_c = P(x_c) - g / omega^2` further restricts `x_c` (the planar slab of D.13).
pub fn gamma_interval(
    canon: &Canonical,
    lim: &Limits,
    pf: [f64; 3],
    vf: [f64; 3],
    omega: f64,
) -> Option<(f64, f64)> {
    let (mut x0, mut x1) = axis_interval(pf[0], vf[0], omega, canon.lo[0], canon.hi[0]);
    let dl = lim.lambda_max * canon.d;
    for j in 0..2 {
        let n = canon.n[j];
        // n0 x + n2 in (0, dl]
        let (lo_v, hi_v) = (1e-9 * canon.d - n[2], dl - n[2]);
        if n[0] > 0.0 {
            x0 = x0.max(lo_v / n[0]);
            x1 = x1.min(hi_v / n[0]);
        } else {
            x0 = x0.max(hi_v / n[0]);
            x1 = x1.min(lo_v / n[0]);
        }
    }
    let pl = canon.plane;
    if pl[0] != 0.0 {
        // z0 < pl0 x + pl2 - hc < z1
        let (z0, z1) = axis_interval(pf[2], vf[2], omega, canon.lo[2], lim.z_hi);
        let hc = canon.g / (omega * omega);
        // (an empty z interval, z0 >= z1, must stay empty: no swapping of the ends)
        let (e0, e1) = ((z0 + hc - pl[2]) / pl[0], (z1 + hc - pl[2]) / pl[0]);
        if pl[0] > 0.0 {
            x0 = x0.max(e0);
            x1 = x1.min(e1);
        } else {
            x0 = x0.max(e1);
            x1 = x1.min(e0);
        }
    }
    (x1 > x0).then_some((x0, x1))
}

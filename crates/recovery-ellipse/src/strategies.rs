//! Landing-point selection (thesis 5.4): barycenter of `Gamma`, the heuristic along `A2-A2S`,
//! and the full constrained minimisation (5.44) with a projected multi-seed Nelder-Mead.
//! All allocation-free; every candidate is evaluated with the conservative `T_min` (5.27).

use crate::ellipse::t_min;
use crate::gamma::{Polygon, gamma_interval, gamma_polygon};
use crate::geometry::Canonical;
use crate::limits::{Limits, OmegaRange};
use crate::status::PlanStatus;

/// Landing-point selection strategy (thesis 5.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Strategy {
    /// Centroid of `Gamma(omega)`, scalar search over `omega` (5.4, item 1).
    Barycenter,
    /// Along the line `A2-A2S` inside `Gamma`, nested scalar searches (5.4, item 2).
    Heuristic,
    /// Full minimisation over `(x_c, y_c, z_c)` (5.44), seeded by the other two.
    ThreeVar,
}

/// A selected landing point and its conservative time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Landing {
    /// Landing point `p_c`, canonical, m.
    pub pc: [f64; 3],
    /// Conservative minimum time (5.27), s.
    pub t_min_s: f64,
}

/// Tuning of the scalar and 3-variable searches.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchSettings {
    /// Grid points of the outer scalar search over `omega^2`.
    pub omega_grid: usize,
    /// Golden-section iterations after the grid.
    pub golden_iters: usize,
    /// Golden-section iterations of the inner search along `A2-A2S`.
    pub inner_iters: usize,
    /// Nelder-Mead iterations per seed (3-variable).
    pub nm_iters: usize,
    /// Nelder-Mead runs, started from the best seeds first (3-variable).
    pub nm_seeds: usize,
    /// Relative margin kept from both ends of the `omega^2` window (strict inequalities).
    pub omega_margin: f64,
}

impl Default for SearchSettings {
    fn default() -> Self {
        Self {
            omega_grid: 10,
            golden_iters: 12,
            inner_iters: 10,
            nm_iters: 40,
            nm_seeds: 1,
            omega_margin: 1e-6,
        }
    }
}

const INVPHI: f64 = 0.618_033_988_749_894_9;

/// Grid + golden-section minimisation of `f` on `[0, 1]`; returns `(s, f(s))`.
fn minimize_unit<F: FnMut(f64) -> f64>(mut f: F, grid: usize, iters: usize) -> (f64, f64) {
    let grid = grid.max(2);
    let mut best = (0.0, f64::INFINITY);
    let mut best_i = 0usize;
    for i in 0..grid {
        let s = i as f64 / (grid - 1) as f64;
        let v = f(s);
        if v < best.1 {
            best = (s, v);
            best_i = i;
        }
    }
    if !best.1.is_finite() {
        return best;
    }
    let h = 1.0 / (grid - 1) as f64;
    let (mut a, mut b) = ((best_i as f64 - 1.0) * h, (best_i as f64 + 1.0) * h);
    a = a.max(0.0);
    b = b.min(1.0);
    golden(&mut f, a, b, iters, best)
}

fn golden<F: FnMut(f64) -> f64>(
    f: &mut F,
    mut a: f64,
    mut b: f64,
    iters: usize,
    mut best: (f64, f64),
) -> (f64, f64) {
    let mut c = b - INVPHI * (b - a);
    let mut d = a + INVPHI * (b - a);
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..iters {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - INVPHI * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + INVPHI * (b - a);
            fd = f(d);
        }
    }
    for (s, v) in [(c, fc), (d, fd)] {
        if v < best.1 {
            best = (s, v);
        }
    }
    best
}

/// The search context: one failure state, its omega window and the limits.
pub(crate) struct Ctx<'a> {
    pub(crate) canon: &'a Canonical,
    pub(crate) lim: &'a Limits,
    pub(crate) pf: [f64; 3],
    pub(crate) vf: [f64; 3],
    pub(crate) range: OmegaRange,
    pub(crate) set: SearchSettings,
}

impl Ctx<'_> {
    /// `omega^2` at the unit parameter `s` (margins kept from both ends).
    fn w2(&self, s: f64) -> f64 {
        let m = self.set.omega_margin;
        let s = m + (1.0 - 2.0 * m) * s.clamp(0.0, 1.0);
        self.range.w2_min + (self.range.w2_max - self.range.w2_min) * s
    }
    /// Conservative `T` at the centre `(x, y)` whose depth below the anchor plane is `hc`
    /// (`z_c = P(x, y) - hc`, D.13; `-hc` for level anchors).
    fn t_at(&self, x: f64, y: f64, hc: f64) -> f64 {
        let zc = self.canon.plane_height(x, y) - hc;
        t_min(self.canon, self.lim.kw, self.pf, self.vf, [x, y, zc])
    }
    fn gamma(&self, w2: f64) -> Polygon {
        gamma_polygon(self.canon, self.lim, self.pf, self.vf, w2.sqrt())
    }
    fn interval(&self, w2: f64) -> Option<(f64, f64)> {
        gamma_interval(self.canon, self.lim, self.pf, self.vf, w2.sqrt())
    }

    /// Barycenter value at `s`: `(T, x, y)`.
    fn bary_at(&self, s: f64) -> (f64, f64, f64) {
        let w2 = self.w2(s);
        let hc = self.canon.g / w2;
        if self.canon.planar {
            return match self.interval(w2) {
                Some((a, b)) => {
                    let x = 0.5 * (a + b);
                    (self.t_at(x, 0.0, hc), x, 0.0)
                }
                None => (f64::INFINITY, 0.0, 0.0),
            };
        }
        match self.gamma(w2).centroid() {
            Some([x, y]) => (self.t_at(x, y, hc), x, y),
            None => (f64::INFINITY, 0.0, 0.0),
        }
    }

    /// Heuristic value at `s`: best point on the `A2-A2S` segment inside `Gamma`.
    fn heur_at(&self, s: f64) -> (f64, f64, f64) {
        let w2 = self.w2(s);
        let omega = w2.sqrt();
        let hc = self.canon.g / w2;
        let (u0, u1, dir) = if self.canon.planar {
            // Planar analogue: the whole interval Gamma (a segment of the x axis).
            match self.interval(w2) {
                Some((a, b)) => (a, b, [1.0, 0.0]),
                None => return (f64::INFINITY, 0.0, 0.0),
            }
        } else {
            let poly = self.gamma(w2);
            if poly.n == 0 {
                return (f64::INFINITY, 0.0, 0.0);
            }
            let (x0, _) = crate::gamma::axis_interval(
                self.pf[0],
                self.vf[0],
                omega,
                self.canon.lo[0],
                self.canon.hi[0],
            );
            let (_, y1) = crate::gamma::axis_interval(
                self.pf[1],
                self.vf[1],
                omega,
                self.canon.lo[1],
                self.canon.hi[1],
            );
            // A2S is the corner of the collision rectangle nearest A2 (thesis: [x_cl, y_cu] with
            // A2 at the origin); the search runs along the ray A2 -> A2S.
            let (x1, y0) = (
                crate::gamma::axis_interval(
                    self.pf[0],
                    self.vf[0],
                    omega,
                    self.canon.lo[0],
                    self.canon.hi[0],
                )
                .1,
                crate::gamma::axis_interval(
                    self.pf[1],
                    self.vf[1],
                    omega,
                    self.canon.lo[1],
                    self.canon.hi[1],
                )
                .0,
            );
            let o = self.canon.corner_xy;
            let near = |a: f64, b: f64, c: f64| if (a - c).abs() <= (b - c).abs() { a } else { b };
            let a2s = [near(x0, x1, o[0]), near(y1, y0, o[1])];
            let dir = [a2s[0] - o[0], a2s[1] - o[1]];
            let (mut ua, mut ub) = (f64::NEG_INFINITY, f64::INFINITY);
            for i in 0..poly.n {
                let (a, b) = (poly.v[i], poly.v[(i + 1) % poly.n]);
                let e = [b[0] - a[0], b[1] - a[1]];
                // inside: cross(e, o + u d - a) >= 0  <=>  u cross(e, d) >= cross(e, a - o)
                let k = e[0] * dir[1] - e[1] * dir[0];
                let r = e[0] * (a[1] - o[1]) - e[1] * (a[0] - o[0]);
                if k.abs() < 1e-300 {
                    if r > 0.0 {
                        return (f64::INFINITY, 0.0, 0.0);
                    }
                } else if k > 0.0 {
                    ua = ua.max(r / k);
                } else {
                    ub = ub.min(r / k);
                }
            }
            if !(ub >= ua) {
                return (f64::INFINITY, 0.0, 0.0);
            }
            if ua <= 1.0 && 1.0 <= ub {
                // A2S belongs to Gamma: it is the heuristic optimum for this omega.
                return (self.t_at(a2s[0], a2s[1], hc), a2s[0], a2s[1]);
            }
            (ua, ub, dir)
        };
        let o = if self.canon.planar {
            [0.0; 2]
        } else {
            self.canon.corner_xy
        };
        let f = |u: f64| {
            let u = u0 + (u1 - u0) * u;
            self.t_at(o[0] + u * dir[0], o[1] + u * dir[1], hc)
        };
        let ends = [(0.0, f(0.0)), (1.0, f(1.0))];
        let mut best = if ends[0].1 <= ends[1].1 {
            ends[0]
        } else {
            ends[1]
        };
        let mut ff = f;
        best = golden(&mut ff, 0.0, 1.0, self.set.inner_iters, best);
        let u = u0 + (u1 - u0) * best.0;
        (best.1, o[0] + u * dir[0], o[1] + u * dir[1])
    }

    fn finish(&self, s: f64, x: f64, y: f64, t: f64) -> Result<Landing, PlanStatus> {
        if t.is_finite() {
            Ok(Landing {
                pc: [
                    x,
                    y,
                    self.canon.plane_height(x, y) - self.canon.g / self.w2(s),
                ],
                t_min_s: t,
            })
        } else {
            Err(self.why_infinite())
        }
    }

    fn why_infinite(&self) -> PlanStatus {
        let any_region = (0..8).any(|i| {
            let w2 = self.w2(f64::from(i) / 7.0);
            if self.canon.planar {
                self.interval(w2).is_some()
            } else {
                self.gamma(w2).n > 0
            }
        });
        if any_region {
            PlanStatus::NoFiniteTime
        } else {
            PlanStatus::NoLandingRegion
        }
    }

    pub(crate) fn barycenter(&self) -> Result<Landing, PlanStatus> {
        let (s, _) = minimize_unit(
            |s| self.bary_at(s).0,
            self.set.omega_grid,
            self.set.golden_iters,
        );
        let (t, x, y) = self.bary_at(s);
        self.finish(s, x, y, t)
    }

    pub(crate) fn heuristic(&self) -> Result<Landing, PlanStatus> {
        let (s, _) = minimize_unit(
            |s| self.heur_at(s).0,
            self.set.omega_grid,
            self.set.golden_iters,
        );
        let (t, x, y) = self.heur_at(s);
        self.finish(s, x, y, t)
    }

    /// Objective of (5.44) at `(s, x, y)`, with `(x, y)` projected onto `Gamma(omega(s))`.
    fn three_var_at(&self, q: [f64; 3]) -> (f64, [f64; 3]) {
        let s = q[0].clamp(0.0, 1.0);
        let w2 = self.w2(s);
        let hc = self.canon.g / w2;
        let (x, y) = if self.canon.planar {
            match self.interval(w2) {
                Some((a, b)) => (q[1].clamp(a, b), 0.0),
                None => return (f64::INFINITY, [s, q[1], q[2]]),
            }
        } else {
            match self.gamma(w2).project([q[1], q[2]]) {
                Some([x, y]) => (x, y),
                None => return (f64::INFINITY, [s, q[1], q[2]]),
            }
        };
        // Small penalty on the projection distance keeps the simplex near Gamma.
        let pen = 1e-6 * ((x - q[1]).abs() + (y - q[2]).abs()) + (q[0] - s).abs() * 1e-3;
        (self.t_at(x, y, hc) + pen, [s, x, y])
    }

    /// Full minimisation seeded by `seeds` (canonical landings from the other strategies).
    pub(crate) fn three_var(&self, seeds: &[Landing]) -> Result<Landing, PlanStatus> {
        let dim = if self.canon.planar { 2 } else { 3 };
        let scale = [
            0.15,
            0.05 * self.canon.l,
            0.05 * self.canon.h.max(self.canon.l * 0.5),
        ];
        let mut best: (f64, [f64; 3]) = (f64::INFINITY, [0.5, 0.0, 0.0]);
        let mut starts = [[0.5, 0.0, 0.0]; 4];
        let mut ns = 0;
        // best seeds first
        let mut order = [0usize, 1, 2];
        let k = seeds.len().min(3);
        order[..k].sort_unstable_by(|&a, &b| seeds[a].t_min_s.total_cmp(&seeds[b].t_min_s));
        for sd in order[..k]
            .iter()
            .map(|&i| &seeds[i])
            .filter(|l| l.t_min_s.is_finite())
            .take(self.set.nm_seeds.max(1))
        {
            let w2 = self.canon.omega_sq_at(sd.pc).unwrap_or(self.range.w2_min);
            let m = self.set.omega_margin;
            let s = ((w2 - self.range.w2_min) / (self.range.w2_max - self.range.w2_min) - m)
                / (1.0 - 2.0 * m);
            starts[ns] = [s.clamp(0.0, 1.0), sd.pc[0], sd.pc[1]];
            ns += 1;
        }
        if ns == 0 {
            // No seed: barycenter of Gamma at mid window.
            let (_, x, y) = self.bary_at(0.5);
            starts[0] = [0.5, x, y];
            ns = 1;
        }
        for st in starts.iter().take(ns) {
            let r = nelder_mead(
                |q| self.three_var_at(q).0,
                *st,
                scale,
                dim,
                self.set.nm_iters,
            );
            if r.0 < best.0 {
                best = r;
            }
        }
        let (t, q) = self.three_var_at(best.1);
        let t_clean = self.t_at(q[1], q[2], self.canon.g / self.w2(q[0]));
        let _ = t;
        // Never worse than a seed.
        let mut out = (t_clean, q);
        for sd in seeds {
            if sd.t_min_s < out.0 {
                return Ok(*sd);
            }
        }
        if !out.0.is_finite() {
            return Err(self.why_infinite());
        }
        out.1[0] = out.1[0].clamp(0.0, 1.0);
        self.finish(out.1[0], out.1[1], out.1[2], out.0)
    }
}

/// Bounded-by-projection Nelder-Mead in up to 3 dimensions (allocation-free).
fn nelder_mead<F: Fn([f64; 3]) -> f64>(
    f: F,
    x0: [f64; 3],
    scale: [f64; 3],
    dim: usize,
    iters: usize,
) -> (f64, [f64; 3]) {
    let n = dim;
    let mut pts = [[0.0; 3]; 4];
    let mut val = [0.0; 4];
    for i in 0..=n {
        pts[i] = x0;
        if i > 0 {
            pts[i][i - 1] += scale[i - 1];
        }
        val[i] = f(pts[i]);
    }
    for _ in 0..iters {
        // order
        let mut idx = [0usize, 1, 2, 3];
        idx[..=n].sort_unstable_by(|&a, &b| val[a].total_cmp(&val[b]));
        let (bi, wi, si) = (idx[0], idx[n], idx[n - 1]);
        let mut cen = [0.0; 3];
        for &k in idx.iter().take(n) {
            for d in 0..n {
                cen[d] += pts[k][d] / n as f64;
            }
        }
        let lerp = |t: f64| {
            let mut p = [0.0; 3];
            for d in 0..n {
                p[d] = cen[d] + t * (pts[wi][d] - cen[d]);
            }
            p
        };
        let xr = lerp(-1.0);
        let fr = f(xr);
        if fr < val[bi] {
            let xe = lerp(-2.0);
            let fe = f(xe);
            if fe < fr {
                pts[wi] = xe;
                val[wi] = fe;
            } else {
                pts[wi] = xr;
                val[wi] = fr;
            }
        } else if fr < val[si] {
            pts[wi] = xr;
            val[wi] = fr;
        } else {
            let xc = if fr < val[wi] { lerp(-0.5) } else { lerp(0.5) };
            let fc = f(xc);
            if fc < val[wi].min(fr) {
                pts[wi] = xc;
                val[wi] = fc;
            } else {
                for &k in idx.iter().skip(1).take(n) {
                    for d in 0..n {
                        pts[k][d] = pts[bi][d] + 0.5 * (pts[k][d] - pts[bi][d]);
                    }
                    val[k] = f(pts[k]);
                }
            }
        }
    }
    let mut b = 0;
    for i in 1..=n {
        if val[i] < val[b] {
            b = i;
        }
    }
    (val[b], pts[b])
}

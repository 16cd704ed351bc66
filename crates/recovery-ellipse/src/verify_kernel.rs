//! The data-parallel kernel of the exact verification: squared tensions and positions of the
//! decaying ellipse on a block of `CHUNK` consecutive grid samples, laid out as
//! structure-of-arrays so that the compiler vectorises it.
//!
//! Tensions come from the closed form (D.1)-(D.2) of `S tau = m (pdd - g)` in sheared
//! coordinates (D.13, `z' = z - P(x, y)`; `z' = z` for level anchors):
//! `tau_j = -m rho_j k_j / (D z')`, evaluated squared and signed (`z' < 0`, so
//! `sign(tau_j) = sign(k_j)`): `tau_j |tau_j| = (m / D)^2 rho_j^2 k_j |k_j| / z'^2` (no square
//! root). `sin / cos(omega t)` on the block come from one `sin_cos` at the block start and a
//! per-plan table of `sin / cos(omega i dt)`, `i < CHUNK` (angle addition: no drift, no
//! recurrence chain). Nothing allocates.

use crate::ellipse::Ellipse;
use crate::geometry::Canonical;

/// Samples per block.
pub(crate) const CHUNK: usize = 64;

/// One block of kernel output: signed squared tensions per intact cable and positions,
/// canonical frame.
pub(crate) struct Block {
    /// `tau_j |tau_j|`, N^2, per intact cable `j` (canonical order).
    pub(crate) t2: [[f64; CHUNK]; 3],
    /// Canonical position per axis, m.
    pub(crate) p: [[f64; CHUNK]; 3],
}

impl Block {
    pub(crate) fn new() -> Self {
        Self {
            t2: [[0.0; CHUNK]; 3],
            p: [[0.0; CHUNK]; 3],
        }
    }
}

/// Everything constant over one verification, hoisted out of the sample loop.
pub(crate) struct Kernel {
    dt: f64,
    w: f64,
    w2: f64,
    inv_t: f64,
    /// `r_i cos(alpha_i)`, `r_i sin(alpha_i)` (the `sin` / `cos` coefficients of the ellipse).
    ea: [f64; 3],
    eb: [f64; 3],
    center: [f64; 3],
    g: f64,
    coef2: f64,
    n: [[f64; 3]; 3],
    /// Intact anchors, canonical, m.
    anchors: [[f64; 3]; 3],
    /// Anchor plane `P(x, y) = plane . [x, y, 1]` (D.13; zero for level anchors).
    plane: [f64; 3],
    /// Level anchors at canonical `z = 0` (the thesis frame): the shear is the identity.
    level: bool,
    n_active: usize,
    sin_i: [f64; CHUNK],
    cos_i: [f64; CHUNK],
}

impl Kernel {
    pub(crate) fn new(c: &Canonical, e: &Ellipse, dt: f64) -> Self {
        let w = e.omega;
        let mut sin_i = [0.0; CHUNK];
        let mut cos_i = [0.0; CHUNK];
        for i in 0..CHUNK {
            (sin_i[i], cos_i[i]) = (w * (i as f64 * dt)).sin_cos();
        }
        Self {
            dt,
            w,
            w2: w * w,
            inv_t: 1.0 / e.duration_s,
            ea: core::array::from_fn(|i| e.r[i] * e.cos_alpha[i]),
            eb: core::array::from_fn(|i| e.r[i] * e.sin_alpha[i]),
            center: e.center,
            g: c.g,
            coef2: (c.mass / c.d).powi(2),
            n: c.n,
            anchors: c.anchors,
            plane: c.plane,
            level: c.plane.iter().all(|&x| x == 0.0) && c.anchors.iter().all(|a| a[2] == 0.0),
            n_active: c.n_active,
            sin_i,
            cos_i,
        }
    }

    /// Fill `out` with samples `k0 .. k0 + m` (`m <= CHUNK`) at ellipse times `k dt`.
    pub(crate) fn block(&self, k0: usize, m: usize, out: &mut Block) {
        let m = m.min(CHUNK);
        let (s0, c0) = (self.w * (k0 as f64 * self.dt)).sin_cos();
        match (self.n_active == 3, self.level) {
            (true, true) => self.block_n::<3, true>(k0, m, s0, c0, out),
            (true, false) => self.block_n::<3, false>(k0, m, s0, c0, out),
            (false, true) => self.block_n::<2, true>(k0, m, s0, c0, out),
            (false, false) => self.block_n::<2, false>(k0, m, s0, c0, out),
        }
    }

    /// One sample at ellipse time `t` into slot 0 of `out` (the final instant `t = T`).
    pub(crate) fn single(&self, t: f64, out: &mut Block) {
        let (s, c) = (self.w * t).sin_cos();
        match (self.n_active == 3, self.level) {
            (true, true) => self.eval::<3, true>(0, t, s, c, out),
            (true, false) => self.eval::<3, false>(0, t, s, c, out),
            (false, true) => self.eval::<2, true>(0, t, s, c, out),
            (false, false) => self.eval::<2, false>(0, t, s, c, out),
        }
    }

    /// The block with the cable count as a constant (fully unrolled inner loops).
    #[inline(always)]
    fn block_n<const NA: usize, const LEVEL: bool>(
        &self,
        k0: usize,
        m: usize,
        s0: f64,
        c0: f64,
        out: &mut Block,
    ) {
        for i in 0..m {
            let t = (k0 + i) as f64 * self.dt;
            let sn = s0 * self.cos_i[i] + c0 * self.sin_i[i];
            let cs = c0 * self.cos_i[i] - s0 * self.sin_i[i];
            self.eval::<NA, LEVEL>(i, t, sn, cs, out);
        }
    }

    /// Sample `i` of the block at ellipse time `t`, `(sn, cs) = (sin, cos)(omega t)`.
    #[inline(always)]
    fn eval<const NA: usize, const LEVEL: bool>(
        &self,
        i: usize,
        t: f64,
        sn: f64,
        cs: f64,
        out: &mut Block,
    ) {
        let inv_t = self.inv_t;
        let phi = 1.0 - t * inv_t;
        let p2 = phi * phi;
        let u = p2 * phi * (10.0 + phi * (-15.0 + 6.0 * phi));
        let om = 1.0 - phi;
        let u1 = 30.0 * p2 * om * om;
        let u2 = 60.0 * phi * (2.0 * phi - 1.0) * (phi - 1.0);
        let du = -u1 * inv_t;
        let ka = u2 * inv_t * inv_t - u * self.w2;
        let kb = 2.0 * du * self.w;
        let mut p = [0.0; 3];
        let mut a = [0.0; 3];
        for ax in 0..3 {
            let ss = sn * self.ea[ax] + cs * self.eb[ax];
            let cc = cs * self.ea[ax] - sn * self.eb[ax];
            p[ax] = self.center[ax] + u * ss;
            a[ax] = ka * ss + kb * cc;
            out.p[ax][i] = p[ax];
        }
        // sheared coordinates (D.13): z' = z - P(x, y), zdd' = zdd - gx xdd - gy ydd
        // (for level anchors the same values without the zero terms)
        let pl = self.plane;
        let (zs, wz) = if LEVEL {
            (p[2], a[2] + self.g)
        } else {
            (
                p[2] - (pl[0] * p[0] + pl[1] * p[1] + pl[2]),
                a[2] - pl[0] * a[0] - pl[1] * a[1] + self.g,
            )
        };
        let qx = p[0] * wz - zs * a[0];
        let qy = p[1] * wz - zs * a[1];
        let scale = self.coef2 / (zs * zs);
        for j in 0..NA {
            let nj = self.n[j];
            let k = nj[0] * qx + nj[1] * qy + nj[2] * wz;
            let dx = self.anchors[j][0] - p[0];
            let dy = self.anchors[j][1] - p[1];
            let dz = if LEVEL {
                p[2]
            } else {
                self.anchors[j][2] - p[2]
            };
            let rho2 = dx * dx + dy * dy + dz * dz;
            out.t2[j][i] = scale * rho2 * k * k.abs();
        }
    }
}

/// Lane-wise minimum, maximum and a non-finite flag of `x` (4 independent lanes so that the
/// compiler can keep them in vector registers; `NaN` never wins a comparison and is caught by
/// the flag instead).
// `x - x` is deliberate: 0 for finite x, NaN for infinities and NaN (a vectorisable test).
#[allow(clippy::eq_op)]
#[inline(always)]
pub(crate) fn min_max_finite(x: &[f64]) -> (f64, f64, bool) {
    let mut lo = [f64::INFINITY; 4];
    let mut hi = [f64::NEG_INFINITY; 4];
    let mut bad = [0.0; 4];
    let mut it = x.chunks_exact(4);
    for c in &mut it {
        for l in 0..4 {
            lo[l] = if c[l] < lo[l] { c[l] } else { lo[l] };
            hi[l] = if c[l] > hi[l] { c[l] } else { hi[l] };
            // x - x is 0 for finite x and NaN for infinities and NaN
            bad[l] += c[l] - c[l];
        }
    }
    for &v in it.remainder() {
        lo[0] = if v < lo[0] { v } else { lo[0] };
        hi[0] = if v > hi[0] { v } else { hi[0] };
        bad[0] += v - v;
    }
    let lo = lo[0].min(lo[1]).min(lo[2].min(lo[3]));
    let hi = hi[0].max(hi[1]).max(hi[2].max(hi[3]));
    let finite = (bad[0] + bad[1] + bad[2] + bad[3]) == 0.0;
    (lo, hi, finite)
}

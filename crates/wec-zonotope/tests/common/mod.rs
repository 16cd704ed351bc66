//! Shared random-robot generation for the integration tests (seeded, reproducible).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]
#![allow(dead_code, missing_docs)]

use nalgebra::DMatrix;
use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A random robot instance: structure matrix, per-cable bounds, external wrench, direction.
pub struct Case {
    pub s: DMatrix<f64>,
    pub lo: Vec<f64>,
    pub hi: Vec<f64>,
    pub w_ext: Vec<f64>,
    pub d: Vec<f64>,
}

pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

fn unit3(r: &mut impl Rng) -> [f64; 3] {
    loop {
        let v: [f64; 3] = [
            r.random_range(-1.0..1.0),
            r.random_range(-1.0..1.0),
            r.random_range(-1.0..1.0),
        ];
        let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        if n > 0.1 && n <= 1.0 {
            return [v[0] / n, v[1] / n, v[2] / n];
        }
    }
}

/// Structure matrix with physically shaped columns: unit 2-vectors (n = 2), planar rigid
/// `[u; r x u]` (n = 3, odd case index) or unit 3-vectors (n = 3), spatial rigid `[u; r x u]`
/// (n = 6), random entries for n = 4, 5.
pub fn structure(r: &mut impl Rng, n: usize, m: usize, variant: usize) -> DMatrix<f64> {
    let mut s = DMatrix::zeros(n, m);
    for c in 0..m {
        match n {
            2 => {
                let a: f64 = r.random_range(0.0..std::f64::consts::TAU);
                s[(0, c)] = a.cos();
                s[(1, c)] = a.sin();
            }
            3 if variant % 2 == 1 => {
                let a: f64 = r.random_range(0.0..std::f64::consts::TAU);
                let (ux, uy) = (a.cos(), a.sin());
                let (rx, ry): (f64, f64) = (r.random_range(-0.3..0.3), r.random_range(-0.3..0.3));
                s[(0, c)] = ux;
                s[(1, c)] = uy;
                s[(2, c)] = rx * uy - ry * ux;
            }
            3 => {
                let u = unit3(r);
                for k in 0..3 {
                    s[(k, c)] = u[k];
                }
            }
            6 => {
                let u = unit3(r);
                let p: [f64; 3] = [
                    r.random_range(-0.3..0.3),
                    r.random_range(-0.3..0.3),
                    r.random_range(-0.3..0.3),
                ];
                let mom = [
                    p[1] * u[2] - p[2] * u[1],
                    p[2] * u[0] - p[0] * u[2],
                    p[0] * u[1] - p[1] * u[0],
                ];
                for k in 0..3 {
                    s[(k, c)] = u[k];
                    s[(k + 3, c)] = mom[k];
                }
            }
            _ => {
                for k in 0..n {
                    s[(k, c)] = r.random_range(-1.0..1.0);
                }
            }
        }
    }
    s
}

/// A full random case: bounds lo in [0, 30] N, width in [1, 80] N; `w_ext = -S tau0 + noise`
/// with tau0 in a box 20 % wider than the bounds (so the origin is sometimes outside), a
/// random direction of random scale.
pub fn case(r: &mut impl Rng, n: usize, m: usize, variant: usize) -> Case {
    let s = structure(r, n, m, variant);
    let lo: Vec<f64> = (0..m).map(|_| r.random_range(0.0..30.0)).collect();
    let hi: Vec<f64> = lo.iter().map(|l| l + r.random_range(1.0..80.0)).collect();
    let tau0: Vec<f64> = lo
        .iter()
        .zip(&hi)
        .map(|(l, h)| r.random_range((l - 0.2 * (h - l))..(h + 0.2 * (h - l))))
        .collect();
    let mut w_ext = vec![0.0; n];
    for (k, w) in w_ext.iter_mut().enumerate() {
        *w = -(0..m).map(|c| s[(k, c)] * tau0[c]).sum::<f64>() + r.random_range(-5.0..5.0);
    }
    let scale: f64 = r.random_range(0.5..3.0);
    let d: Vec<f64> = (0..n).map(|_| r.random_range(-1.0..1.0) * scale).collect();
    Case {
        s,
        lo,
        hi,
        w_ext,
        d,
    }
}

/// Relative equality residual `|S tau + w_ext - lambda d| / (sum |s_i| |tau_i| + |w_ext| + |lambda| |d|)`.
pub fn residual(c: &Case, tau: &[f64], lambda: f64) -> f64 {
    let (n, m) = c.s.shape();
    let mut err = 0.0;
    let mut scale = 0.0;
    for k in 0..n {
        let mut v = c.w_ext[k] - lambda * c.d[k];
        for i in 0..m {
            v += c.s[(k, i)] * tau[i];
        }
        err += v * v;
        scale += c.w_ext[k] * c.w_ext[k];
    }
    let dn = c.d.iter().map(|v| v * v).sum::<f64>().sqrt();
    let mut tot = scale.sqrt() + lambda.abs() * dn;
    for i in 0..m {
        tot += c.s.column(i).norm() * tau[i].abs();
    }
    err.sqrt() / tot.max(1e-300)
}

pub fn in_bounds(c: &Case, tau: &[f64]) -> bool {
    tau.iter()
        .zip(c.lo.iter().zip(&c.hi))
        .all(|(t, (l, h))| t >= l && t <= h)
}

/// Scale of lambda: `sum_i (hi_i - lo_i) |s_i| / |d|`.
pub fn lambda_scale(c: &Case) -> f64 {
    let dn = c.d.iter().map(|v| v * v).sum::<f64>().sqrt();
    (0..c.lo.len())
        .map(|i| (c.hi[i] - c.lo[i]) * c.s.column(i).norm())
        .sum::<f64>()
        / dn
}

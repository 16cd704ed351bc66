//! Enumeration of the facet normals of the wrench zonotope (thesis 3.5-3.11) by nested
//! orthonormal complements.
//!
//! The normal of the face pair spanned by the (n-1)-subset `{s_a, s_b, ...}` of the generators
//! is their generalised cross product. The subsets are visited depth-first in lexicographic
//! order; each prefix of `k` columns carries the columns `X` (the m columns of S plus a few
//! extra ones: the zonotope centre, the direction `d`, or the identity) projected on an
//! orthonormal basis `Q_k` of the complement of the prefix span, `R_k = Q_k^T X`
//! ((n-k) x cols). One Householder reflection per prefix takes `R_k` to `R_{k+1}`. When the
//! complement is 3-D (the last two columns `a < e` of the subset are left), the normal in the
//! complement is the 3-D cross product `g = R a x R e` and every `n . x_j = g . R x_j / |g|`
//! (5 flops per column, no reflection at that level; the sinks see `g . R x_j` and `|g|^2`, so
//! the hot path takes no square root per face); for n = 2 the complement is the plane and
//! `n . x_j = (s_a x x_j) / |s_a|`. Carrying the centre and `d` as columns gives `n . centre`
//! and `n . d` the same way; carrying the identity gives the normal itself in world coordinates.
//!
//! The relative volume of the subset (the product of the sines between each column and the
//! span of the previous ones, `sigma_k / |s_k|`) only decreases along a branch, so a prefix
//! below `RANK_TOL` prunes its whole subtree: dependent (parallel, duplicate, rank-deficient)
//! subsets produce no face. The column count W is a compile-time multiple of 4 (zero padded)
//! so the column loops unroll and vectorise. Stack arrays only, no allocation.

use crate::MAX_CABLES;
use crate::linalg::RANK_TOL;

/// Block width of the column loops: the carried columns are zero padded to a multiple of it.
pub(crate) const LANES: usize = 4;

/// Evaluates `$body` with `const $N: usize` = the wrench dimension `$n` (2..=6) and
/// `const $W: usize` = the padded column count `$w` (a multiple of [`LANES`], 4..=20).
macro_rules! with_size {
    ($n:expr, $w:expr, $N:ident, $W:ident, $body:expr) => {
        with_size!(@arms ($n, $w), $N $W $body;
            (2, 4) (2, 8) (2, 12) (2, 16) (2, 20)
            (3, 4) (3, 8) (3, 12) (3, 16) (3, 20)
            (4, 4) (4, 8) (4, 12) (4, 16) (4, 20)
            (5, 4) (5, 8) (5, 12) (5, 16) (5, 20)
            (6, 4) (6, 8) (6, 12) (6, 16))
    };
    (@arms $sel:expr, $N:ident $W:ident $body:expr; $(($nv:literal, $wv:literal))*) => {
        match $sel {
            $(($nv, $wv) => {
                const $N: usize = $nv;
                const $W: usize = $wv;
                $body
            })*
            _ => {
                const $N: usize = 6;
                const $W: usize = 20;
                $body
            }
        }
    };
}
pub(crate) use with_size;

/// Padded column count for `carried` columns.
pub(crate) const fn padded(carried: usize) -> usize {
    carried.div_ceil(LANES) * LANES
}

/// The carried columns (row-major: `rows[r][j]` is row r of column j, W a multiple of
/// [`LANES`], zero padded) and the selectable generators.
#[derive(Debug, Clone)]
pub(crate) struct Columns<const N: usize, const W: usize> {
    /// Row-major copy of the carried columns.
    pub(crate) rows: [[f64; W]; N],
    /// Column indices of the generators the subsets are drawn from (increasing).
    pub(crate) eff: [usize; MAX_CABLES],
    /// Number of generators.
    pub(crate) n_eff: usize,
    /// Euclidean norms of the columns (only the generators' are used).
    pub(crate) norms: [f64; MAX_CABLES],
    /// Weights of the spread `sum_j |c_j| half_j` (the cables' half tension ranges, 0 for the
    /// other columns).
    pub(crate) half: [f64; W],
}

/// Receives every face pair found.
pub(crate) trait FaceSink<const W: usize> {
    /// `c[j] = g . x_j` for the (not normalised) normal `g` of the hyperplane spanned by the
    /// generators in `mask` (bit i = column i) and every carried column `x_j` (`c[j] = 0`
    /// exactly for the generators in `mask`, and for the padding), the spread
    /// `sum_j |c_j| half_j`, and `gg = |g|^2 > 0` (the unit normal is `g / sqrt(gg)`).
    fn face(&mut self, c: &[f64; W], spread: f64, gg: f64, mask: u16);
}

/// Fills `c` block by block from `c_j = sum_r g_r rows[r][j]` (`R` rows of `g`), zeroing the
/// spanning columns `a` and `e`, and returns the spread `sum_j |c_j| half_j`.
#[inline(always)]
fn project<const R: usize, const W: usize>(
    g: &[f64; R],
    rows: [&[f64; W]; R],
    half: &[f64; W],
    a: usize,
    e: usize,
    c: &mut [f64; W],
) -> f64 {
    let mut acc = [0.0; LANES];
    for q in 0..W / LANES {
        for l in 0..LANES {
            let j = q * LANES + l;
            let mut v = 0.0;
            for r in 0..R {
                v += g[r] * rows[r][j];
            }
            c[j] = v;
        }
        if a / LANES == q {
            c[a] = 0.0;
        }
        if e / LANES == q {
            c[e] = 0.0;
        }
        for l in 0..LANES {
            let j = q * LANES + l;
            acc[l] += c[j].abs() * half[j];
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3])
}

/// Visits every linearly independent (N-1)-subset of the generators once, in lexicographic
/// order. Does not allocate.
pub(crate) fn enumerate<const N: usize, const W: usize, S: FaceSink<W>>(
    cols: &Columns<N, W>,
    sink: &mut S,
) {
    if cols.n_eff + 1 < N {
        return;
    }
    if N == 2 {
        line_leaves(cols, sink);
    } else {
        descend::<N, W, S>(cols, &cols.rows, N, 0, 0, 1.0, sink);
    }
}

/// n = 2: every generator is a face, `n = rot90(s_a) / |s_a|`.
fn line_leaves<const N: usize, const W: usize, S: FaceSink<W>>(cols: &Columns<N, W>, sink: &mut S) {
    let (r0, r1) = (&cols.rows[0], &cols.rows[1]);
    let mut c = [0.0; W];
    for &a in &cols.eff[..cols.n_eff] {
        let (v0, v1) = (r0[a], r1[a]);
        let gg = v0 * v0 + v1 * v1;
        let tol = RANK_TOL * cols.norms[a];
        if !(gg >= tol * tol) || gg == 0.0 {
            continue;
        }
        // n = (-v1, v0) / |v|
        let g = [-v1, v0];
        let spread = project(&g, [r0, r1], &cols.half, a, a, &mut c);
        sink.face(&c, spread, gg, 1 << a);
    }
}

/// One level: `r` holds `rows >= 3` valid rows (`R_k`, k = N - rows), `start` is the first
/// selectable generator, `vol` the relative volume of the prefix.
fn descend<const N: usize, const W: usize, S: FaceSink<W>>(
    cols: &Columns<N, W>,
    r: &[[f64; W]; N],
    rows: usize,
    start: usize,
    mask: u16,
    vol: f64,
    sink: &mut S,
) {
    if rows == 3 {
        pair_leaves(cols, r, start, mask, vol, sink);
        return;
    }
    // this level picks one column, rows - 2 more follow it
    let end = (cols.n_eff + 2).saturating_sub(rows);
    let mut next = [[0.0; W]; N];
    for t in start..end {
        let a = cols.eff[t];
        let mut h = [0.0; N];
        let mut sig2 = 0.0;
        for i in 0..rows {
            h[i] = r[i][a];
            sig2 += h[i] * h[i];
        }
        let sigma = sig2.sqrt();
        let vol_next = vol * sigma / cols.norms[a];
        if !(vol_next >= RANK_TOL) || sigma == 0.0 {
            continue;
        }
        // Householder reflection I - beta h h^T taking v to -sign(v0) sigma e_0:
        // h = v + sign(v0) sigma e_0, beta = 2 / (h.h) = 1 / (sigma (sigma + |v0|)).
        let v0 = h[0];
        h[0] += if v0 >= 0.0 { sigma } else { -sigma };
        let beta = 1.0 / (sigma * (sigma + v0.abs()));
        let mut f = [0.0; W];
        for i in 0..rows {
            let hi = h[i] * beta;
            let ri = &r[i];
            for j in 0..W {
                f[j] += hi * ri[j];
            }
        }
        // rows 1.. of the reflected R_k are R_{k+1}
        for i in 1..rows {
            let hi = h[i];
            let (ri, y) = (&r[i], &mut next[i - 1]);
            for j in 0..W {
                y[j] = ri[j] - f[j] * hi;
            }
            y[a] = 0.0;
        }
        descend::<N, W, S>(cols, &next, rows - 1, t + 1, mask | 1 << a, vol_next, sink);
    }
}

/// The last two columns `a < e` in a 3-D complement: `g = R a x R e`, `c_j = g . R x_j / |g|`.
fn pair_leaves<const N: usize, const W: usize, S: FaceSink<W>>(
    cols: &Columns<N, W>,
    r: &[[f64; W]; N],
    start: usize,
    mask: u16,
    vol: f64,
    sink: &mut S,
) {
    let (r0, r1, r2) = (&r[0], &r[1], &r[2]);
    let mut c = [0.0; W];
    let n_eff = cols.n_eff;
    for (t, &a) in cols.eff[..n_eff].iter().enumerate().skip(start) {
        let va = [r0[a], r1[a], r2[a]];
        let sa = (va[0] * va[0] + va[1] * va[1] + va[2] * va[2]).sqrt();
        let vol_a = vol * sa / cols.norms[a];
        if !(vol_a >= RANK_TOL) || sa == 0.0 {
            continue;
        }
        for &e in &cols.eff[t + 1..n_eff] {
            let ve = [r0[e], r1[e], r2[e]];
            let g = [
                va[1] * ve[2] - va[2] * ve[1],
                va[2] * ve[0] - va[0] * ve[2],
                va[0] * ve[1] - va[1] * ve[0],
            ];
            let gg = g[0] * g[0] + g[1] * g[1] + g[2] * g[2];
            // |g| / |v_a| is the sine part of e: relative volume vol |g| / (|s_a| |s_e|),
            // compared squared
            let tol = RANK_TOL * cols.norms[a] * cols.norms[e];
            if !(vol * vol * gg >= tol * tol) || gg == 0.0 {
                continue;
            }
            let spread = project(&g, [r0, r1, r2], &cols.half, a, e, &mut c);
            sink.face(&c, spread, gg, mask | 1 << a | 1 << e);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const WT: usize = 20;

    struct Collect {
        faces: Vec<([f64; WT], u16)>,
    }

    impl FaceSink<WT> for Collect {
        fn face(&mut self, c: &[f64; WT], _spread: f64, gg: f64, mask: u16) {
            let inv = 1.0 / gg.sqrt();
            self.faces.push((c.map(|v| v * inv), mask));
        }
    }

    /// m generators in R^N plus the N identity columns: the identity part of `c` is the
    /// normal itself; it must be unit, orthogonal to its subset, and `c_j` must equal `n . s_j`.
    fn check<const N: usize>(m: usize, dup: bool) {
        assert!(m + N <= WT);
        let mut cols = Columns::<N, WT> {
            rows: [[0.0; WT]; N],
            eff: [0; MAX_CABLES],
            n_eff: m,
            norms: [0.0; MAX_CABLES],
            half: [0.0; WT],
        };
        let mut s = vec![[0.0; N]; m];
        for (j, sj) in s.iter_mut().enumerate() {
            for (r, v) in sj.iter_mut().enumerate() {
                *v = ((j * 7 + r * 3) as f64 * 0.37).sin() + if r == j % N { 2.0 } else { 0.0 };
            }
        }
        if dup {
            s[1] = s[0].map(|v| -2.0 * v);
        }
        for j in 0..m {
            for r in 0..N {
                cols.rows[r][j] = s[j][r];
            }
            cols.norms[j] = s[j].iter().map(|v| v * v).sum::<f64>().sqrt();
            cols.eff[j] = j;
        }
        for r in 0..N {
            cols.rows[r][m + r] = 1.0;
        }
        let mut sink = Collect { faces: Vec::new() };
        enumerate(&cols, &mut sink);
        // every independent subset once; with columns 0 and 1 parallel, no subset holds both
        let all = crate::binomial(m, N - 1);
        let with_both = if N >= 3 {
            crate::binomial(m - 2, N - 3)
        } else {
            0
        };
        let expect = if dup { all - with_both } else { all };
        assert_eq!(sink.faces.len(), expect, "N={N} m={m} dup={dup}");
        let mut last = u32::MAX;
        for (c, mask) in &sink.faces {
            assert_eq!(mask.count_ones() as usize, N - 1);
            assert!(!dup || mask & 3 != 3);
            let nrm = &c[m..m + N];
            let len: f64 = nrm.iter().map(|v| v * v).sum::<f64>().sqrt();
            assert!((len - 1.0).abs() < 1e-13);
            for j in 0..m {
                let dot: f64 = (0..N).map(|r| nrm[r] * s[j][r]).sum();
                assert!((dot - c[j]).abs() < 1e-12, "c_j vs n.s_j");
                if mask & (1 << j) != 0 {
                    assert!(dot.abs() < 1e-12 && c[j] == 0.0);
                }
            }
            // lexicographic order of the subsets: the bit-reversed masks decrease
            let key = u32::from(mask.reverse_bits());
            assert!(key < last);
            last = key;
        }
    }

    #[test]
    fn normals_are_unit_orthogonal_and_dependent_subsets_are_pruned() {
        check::<2>(5, false);
        check::<2>(5, true);
        check::<3>(6, false);
        check::<3>(6, true);
        check::<4>(7, false);
        check::<4>(7, true);
        check::<5>(8, false);
        check::<5>(8, true);
        check::<6>(10, false);
        check::<6>(9, true);
        check::<6>(6, false);
    }
}

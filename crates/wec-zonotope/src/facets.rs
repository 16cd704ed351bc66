//! Enumeration of the facet normals of the wrench zonotope (thesis 3.5-3.11) by nested
//! orthonormal complements.
//!
//! The normal of the face pair spanned by the (n-1)-subset `{s_a, s_b, ...}` of the generators
//! is their generalised cross product. The subsets are visited depth-first in lexicographic
//! order; each prefix of `k` columns carries the carried columns `X` (the m columns of S plus a
//! few extra ones: `w_ext`, the direction `d`, or the identity) projected on an orthonormal
//! basis `Q_k` of the complement of the prefix span, `R_k = Q_k^T X` ((n-k) x cols). One
//! Householder reflection per prefix takes `R_k` to `R_{k+1}`. At the last level the complement
//! is 2-D: for the last column `e` with `v = R_{n-2} e`, the unit normal is `Q_{n-2} rot90(v)/|v|`
//! and every `n . x_j` is the 2-D cross product `(v x R_{n-2} x_j) / |v|` (3 flops per column).
//! Carrying `w_ext` and `d` as columns gives `n . w_ext` and `n . d` the same way; carrying the
//! identity gives the normal itself in world coordinates.
//!
//! The relative volume of the subset (the product of the sines between each column and the
//! span of the previous ones, `sigma_k / |s_k|`) only decreases along a branch, so a prefix
//! below `RANK_TOL` prunes its whole subtree: dependent (parallel, duplicate, rank-deficient)
//! subsets produce no face. Stack arrays only, no allocation.

use crate::linalg::RANK_TOL;
use crate::{MAX_CABLES, MAX_DOF};

/// Maximum number of carried columns: m cables, w_ext, and d or the n identity columns.
pub(crate) const MAXC: usize = MAX_CABLES + 1 + MAX_DOF;

/// The carried columns (row-major: `rows[r][j]` is row r of column j) and the selectable
/// generators.
#[derive(Debug, Clone)]
pub(crate) struct Columns<const N: usize> {
    /// Row-major copy of the carried columns.
    pub(crate) rows: [[f64; MAXC]; N],
    /// Number of carried columns.
    pub(crate) cols: usize,
    /// Column indices of the generators the subsets are drawn from (increasing).
    pub(crate) eff: [usize; MAX_CABLES],
    /// Number of generators.
    pub(crate) n_eff: usize,
    /// Euclidean norms of the carried columns (only the generators' are used).
    pub(crate) norms: [f64; MAX_CABLES],
}

/// Receives every face pair found.
pub(crate) trait FaceSink {
    /// `c[j] = n . x_j` for the unit normal `n` of the hyperplane spanned by the generators in
    /// `mask` (bit i = column i) and every carried column `x_j` (`c[j] = 0` exactly for the
    /// generators in `mask`).
    fn face(&mut self, c: &[f64; MAXC], mask: u16);
}

/// Visits every linearly independent (N-1)-subset of the generators once, in lexicographic
/// order. Does not allocate.
pub(crate) fn enumerate<const N: usize, S: FaceSink>(cols: &Columns<N>, sink: &mut S) {
    if cols.n_eff + 1 < N {
        return;
    }
    descend::<N, S>(cols, &cols.rows, N, 0, 0, 1.0, sink);
}

/// One level: `r` holds `rows` valid rows (`R_k`, k = N - rows), `start` is the first
/// selectable generator, `vol` the relative volume of the prefix.
fn descend<const N: usize, S: FaceSink>(
    cols: &Columns<N>,
    r: &[[f64; MAXC]; N],
    rows: usize,
    start: usize,
    mask: u16,
    vol: f64,
    sink: &mut S,
) {
    let nc = cols.cols;
    if rows == 2 {
        let mut c = [0.0; MAXC];
        let (r0, r1) = (&r[0][..nc], &r[1][..nc]);
        for &a in &cols.eff[start..cols.n_eff] {
            let (v0, v1) = (r0[a], r1[a]);
            let sigma = (v0 * v0 + v1 * v1).sqrt();
            if !(vol * sigma >= RANK_TOL * cols.norms[a]) {
                continue;
            }
            let (u0, u1) = (v0 / sigma, v1 / sigma);
            for ((cj, &x0), &x1) in c[..nc].iter_mut().zip(r0).zip(r1) {
                *cj = u0 * x1 - u1 * x0;
            }
            c[a] = 0.0;
            sink.face(&c, mask | 1 << a);
        }
        return;
    }
    // this level picks one column, rows - 2 more follow it
    let end = (cols.n_eff + 2).saturating_sub(rows);
    let mut next = [[0.0; MAXC]; N];
    for t in start..end {
        let a = cols.eff[t];
        let mut w = [0.0; N];
        let mut sig2 = 0.0;
        for i in 0..rows {
            w[i] = r[i][a];
            sig2 += w[i] * w[i];
        }
        let sigma = sig2.sqrt();
        let vol_next = vol * sigma / cols.norms[a];
        if !(vol_next >= RANK_TOL) {
            continue;
        }
        // Householder reflection H = I - beta w w^T taking v to -sign(v0) sigma e_0:
        // w = v + sign(v0) sigma e_0, beta = 2 / (w.w) = 1 / (sigma (sigma + |v0|)).
        let v0 = w[0];
        w[0] += if v0 >= 0.0 { sigma } else { -sigma };
        let beta = 1.0 / (sigma * (sigma + v0.abs()));
        let mut f = [0.0; MAXC];
        for i in 0..rows {
            let wi = w[i];
            for (fj, &x) in f[..nc].iter_mut().zip(&r[i][..nc]) {
                *fj += wi * x;
            }
        }
        for fj in &mut f[..nc] {
            *fj *= beta;
        }
        // rows 1.. of H R_k are R_{k+1}
        for i in 1..rows {
            let wi = w[i];
            for ((y, &x), &fj) in next[i - 1][..nc].iter_mut().zip(&r[i][..nc]).zip(&f[..nc]) {
                *y = x - fj * wi;
            }
            next[i - 1][a] = 0.0;
        }
        descend::<N, S>(cols, &next, rows - 1, t + 1, mask | 1 << a, vol_next, sink);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Collect<const N: usize> {
        faces: Vec<([f64; MAXC], u16)>,
    }

    impl<const N: usize> FaceSink for Collect<N> {
        fn face(&mut self, c: &[f64; MAXC], mask: u16) {
            self.faces.push((*c, mask));
        }
    }

    /// m generators in R^N plus the N identity columns: the identity part of `c` is the
    /// normal itself; it must be unit, orthogonal to its subset, and `c_j` must equal `n . s_j`.
    fn check<const N: usize>(m: usize, dup: bool) {
        let mut cols = Columns::<N> {
            rows: [[0.0; MAXC]; N],
            cols: m + N,
            eff: [0; MAX_CABLES],
            n_eff: m,
            norms: [0.0; MAX_CABLES],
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
        let mut sink = Collect::<N> { faces: Vec::new() };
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

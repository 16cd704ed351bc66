//! Small fixed-size dense kernels: the generalised cross product of `n - 1` columns (the face
//! normal of the hyperplane-shifting method, thesis 3.2) and a Householder least-squares solve
//! (the free tensions of a face, 3.17). Stack arrays only, no allocation.

use crate::MAX_DOF;

/// Relative volume below which `n - 1` columns are treated as linearly dependent: the product of
/// the sines of the successive angles between the columns and the span of the previous ones.
pub(crate) const RANK_TOL: f64 = 1e-9;

/// Unit normal of the hyperplane spanned by the `N - 1` columns `cols[0..N-1]` in R^N
/// (the normalised generalised cross product), or `None` when they are dependent
/// (relative volume `< RANK_TOL`). Gaussian elimination with pivoting on `A^T`.
#[inline]
pub(crate) fn unit_normal<const N: usize>(cols: &[[f64; N]], norms: &[f64]) -> Option<[f64; N]> {
    let k = N - 1;
    if N == 2 {
        let v = cols[0];
        let nrm = (v[0] * v[0] + v[1] * v[1]).sqrt();
        if nrm == 0.0 || !(nrm >= norms[0] * RANK_TOL) {
            return None;
        }
        let mut out = [0.0; N];
        out[0] = -v[1] / nrm;
        out[1] = v[0] / nrm;
        return Some(out);
    }
    if N == 3 {
        let (a, b) = (cols[0], cols[1]);
        let g = [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ];
        let nrm = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
        if nrm == 0.0 || !(nrm >= RANK_TOL * norms[0] * norms[1]) {
            return None;
        }
        let mut out = [0.0; N];
        for r in 0..3 {
            out[r] = g[r] / nrm;
        }
        return Some(out);
    }
    let mut w = [[0.0; N]; MAX_DOF];
    w[..k].copy_from_slice(&cols[..k]);
    let mut piv_col = [0usize; MAX_DOF];
    let mut used = [false; N];
    let mut vol = 1.0;
    for t in 0..k {
        let mut p = usize::MAX;
        let mut best = 0.0;
        for c in 0..N {
            if !used[c] && w[t][c].abs() > best {
                best = w[t][c].abs();
                p = c;
            }
        }
        if p == usize::MAX {
            return None;
        }
        used[p] = true;
        piv_col[t] = p;
        let pv = w[t][p];
        vol *= pv / norms[t];
        let row = w[t];
        for wr in w.iter_mut().take(k).skip(t + 1) {
            let f = wr[p] / pv;
            for c in 0..N {
                wr[c] -= f * row[c];
            }
            wr[p] = 0.0;
        }
    }
    let mut y = [0.0; N];
    let free = used.iter().position(|u| !u).unwrap_or(0);
    y[free] = 1.0;
    for t in (0..k).rev() {
        let p = piv_col[t];
        let mut acc = 0.0;
        for c in 0..N {
            if c != p {
                acc += w[t][c] * y[c];
            }
        }
        y[p] = -acc / w[t][p];
    }
    let nrm = y.iter().map(|v| v * v).sum::<f64>().sqrt();
    if !(vol.abs() * nrm >= RANK_TOL) {
        return None;
    }
    for v in &mut y {
        *v /= nrm;
    }
    Some(y)
}

/// Least-squares solution of `A x = b` for `A` given as `q` columns of length `n`
/// (`q <= n <= MAX_DOF`), by Householder QR. Returns `None` when `A` is numerically rank
/// deficient (a diagonal of R below `1e-12` times the column scale).
pub(crate) fn least_squares(
    cols: &[[f64; MAX_DOF]],
    q: usize,
    n: usize,
    b: &[f64],
) -> Option<[f64; MAX_DOF]> {
    let mut a = [[0.0; MAX_DOF]; MAX_DOF];
    let mut scale = 0.0_f64;
    for j in 0..q {
        a[j][..n].copy_from_slice(&cols[j][..n]);
        for r in 0..n {
            scale = scale.max(cols[j][r].abs());
        }
    }
    let mut rhs = [0.0; MAX_DOF];
    rhs[..n].copy_from_slice(&b[..n]);
    let mut diag = [0.0; MAX_DOF];
    for j in 0..q {
        let mut nrm = 0.0;
        for r in j..n {
            nrm += a[j][r] * a[j][r];
        }
        let nrm = nrm.sqrt();
        if !(nrm > 1e-12 * scale) {
            return None;
        }
        let alpha = if a[j][j] > 0.0 { -nrm } else { nrm };
        let mut v = [0.0; MAX_DOF];
        v[j] = a[j][j] - alpha;
        v[(j + 1)..n].copy_from_slice(&a[j][(j + 1)..n]);
        let vtv: f64 = (j..n).map(|r| v[r] * v[r]).sum();
        diag[j] = alpha;
        if vtv > 0.0 {
            for col in a.iter_mut().take(q).skip(j + 1) {
                let dot: f64 = (j..n).map(|r| v[r] * col[r]).sum();
                let f = 2.0 * dot / vtv;
                for r in j..n {
                    col[r] -= f * v[r];
                }
            }
            let dot: f64 = (j..n).map(|r| v[r] * rhs[r]).sum();
            let f = 2.0 * dot / vtv;
            for r in j..n {
                rhs[r] -= f * v[r];
            }
        }
    }
    let mut x = [0.0; MAX_DOF];
    for j in (0..q).rev() {
        let mut acc = rhs[j];
        for (l, col) in a.iter().enumerate().take(q).skip(j + 1) {
            acc -= col[j] * x[l];
        }
        x[j] = acc / diag[j];
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_is_orthogonal_and_unit_for_all_sizes() {
        fn check<const N: usize>() {
            let mut cols = [[0.0; N]; MAX_DOF];
            let mut norms = [0.0; MAX_DOF];
            for (j, c) in cols.iter_mut().enumerate().take(N - 1) {
                for (r, v) in c.iter_mut().enumerate() {
                    *v = ((j * 7 + r * 3) as f64 * 0.37).sin() + if r == j { 2.0 } else { 0.0 };
                }
                norms[j] = c.iter().map(|v| v * v).sum::<f64>().sqrt();
            }
            let nrm = unit_normal::<N>(&cols, &norms).unwrap();
            let len: f64 = nrm.iter().map(|v| v * v).sum::<f64>().sqrt();
            assert!((len - 1.0).abs() < 1e-14);
            for c in cols.iter().take(N - 1) {
                let dot: f64 = c.iter().zip(nrm.iter()).map(|(a, b)| a * b).sum();
                assert!(dot.abs() < 1e-13, "dot {dot}");
            }
            // duplicate a column: dependent
            if N > 2 {
                cols[1] = cols[0];
                norms[1] = norms[0];
                assert!(unit_normal::<N>(&cols, &norms).is_none());
            }
        }
        check::<2>();
        check::<3>();
        check::<4>();
        check::<5>();
        check::<6>();
    }

    #[test]
    fn least_squares_recovers_consistent_solution() {
        let mut cols = [[0.0; MAX_DOF]; MAX_DOF];
        cols[0][..4].copy_from_slice(&[1.0, 2.0, 0.5, -1.0]);
        cols[1][..4].copy_from_slice(&[0.0, 1.0, 3.0, 1.0]);
        cols[2][..4].copy_from_slice(&[2.0, -1.0, 1.0, 0.0]);
        let x_true = [1.5, -2.0, 0.25];
        let mut b = [0.0; 4];
        for (j, xj) in x_true.iter().enumerate() {
            for r in 0..4 {
                b[r] += cols[j][r] * xj;
            }
        }
        let x = least_squares(&cols, 3, 4, &b).unwrap();
        for j in 0..3 {
            assert!((x[j] - x_true[j]).abs() < 1e-13);
        }
    }
}

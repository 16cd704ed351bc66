//! Tiny fixed-capacity dense linear algebra (no allocation), for the
//! real-time paths: Gaussian elimination with partial pivoting and
//! minimum-norm / least-squares solves with S (n x m, n <= 6, m <= 12).

use crate::{MAX_CABLES, MAX_DOF};

/// Solve `A x = b` for an n x n row-major `a` (n <= 6) in place: `b` becomes x.
/// Returns false if A is (numerically) singular. `a` is destroyed.
pub(crate) fn solve_in_place(
    a: &mut [[f64; MAX_DOF]; MAX_DOF],
    b: &mut [f64; MAX_DOF],
    n: usize,
) -> bool {
    let mut scale = 0.0f64;
    for row in a.iter().take(n) {
        for v in row.iter().take(n) {
            scale = scale.max(v.abs());
        }
    }
    if !(scale > 0.0 && scale.is_finite()) {
        return false;
    }
    let tol = scale * 1e-13;
    for k in 0..n {
        let mut p = k;
        for i in k + 1..n {
            if a[i][k].abs() > a[p][k].abs() {
                p = i;
            }
        }
        if a[p][k].abs() <= tol {
            return false;
        }
        a.swap(k, p);
        b.swap(k, p);
        for i in k + 1..n {
            let f = a[i][k] / a[k][k];
            if f != 0.0 {
                for j in k..n {
                    a[i][j] -= f * a[k][j];
                }
                b[i] -= f * b[k];
            }
        }
    }
    for k in (0..n).rev() {
        let mut s = b[k];
        for j in k + 1..n {
            s -= a[k][j] * b[j];
        }
        b[k] = s / a[k][k];
    }
    b.iter().take(n).all(|v| v.is_finite())
}

/// Minimum-norm solution of `S t = w` restricted to the cables in `active`
/// (bit i set = cable i free), with the other cables' tensions `fixed[i]`
/// moved to the right-hand side. `s` is column-major n x m. Square active
/// sets give the exact solution. Writes all m entries of `out`
/// (fixed ones copied). Returns false when `S_a S_a^T` is singular.
pub(crate) fn min_norm_tensions(
    s: &[f64],
    n: usize,
    m: usize,
    w: &[f64],
    active: u16,
    fixed: &[f64],
    out: &mut [f64],
) -> bool {
    let mut rhs = [0.0; MAX_DOF];
    rhs[..n].copy_from_slice(&w[..n]);
    for i in 0..m {
        if active & (1 << i) == 0 {
            out[i] = fixed[i];
            for k in 0..n {
                rhs[k] -= s[i * n + k] * fixed[i];
            }
        }
    }
    // G = S_a S_a^T (n x n)
    let mut g = [[0.0; MAX_DOF]; MAX_DOF];
    for i in 0..m {
        if active & (1 << i) != 0 {
            let c = &s[i * n..(i + 1) * n];
            for r in 0..n {
                for q in 0..n {
                    g[r][q] += c[r] * c[q];
                }
            }
        }
    }
    let mut y = rhs;
    if !solve_in_place(&mut g, &mut y, n) {
        return false;
    }
    for i in 0..m.min(MAX_CABLES) {
        if active & (1 << i) != 0 {
            let c = &s[i * n..(i + 1) * n];
            out[i] = (0..n).map(|k| c[k] * y[k]).sum();
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_known_system() {
        let mut a = [[0.0; MAX_DOF]; MAX_DOF];
        a[0][..3].copy_from_slice(&[2.0, 1.0, -1.0]);
        a[1][..3].copy_from_slice(&[-3.0, -1.0, 2.0]);
        a[2][..3].copy_from_slice(&[-2.0, 1.0, 2.0]);
        let mut b = [8.0, -11.0, -3.0, 0.0, 0.0, 0.0];
        assert!(solve_in_place(&mut a, &mut b, 3));
        for (x, e) in b.iter().zip([2.0, 3.0, -1.0]) {
            assert!((x - e).abs() < 1e-12);
        }
    }

    #[test]
    fn detects_singular() {
        let mut a = [[0.0; MAX_DOF]; MAX_DOF];
        a[0][..2].copy_from_slice(&[1.0, 2.0]);
        a[1][..2].copy_from_slice(&[2.0, 4.0]);
        let mut b = [1.0; MAX_DOF];
        assert!(!solve_in_place(&mut a, &mut b, 2));
    }
}

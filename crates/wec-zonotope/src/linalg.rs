//! Small fixed-size dense kernels: the rank tolerance of the face normals (the generalised
//! cross products are in `facets`) and a Householder least-squares solve (the free tensions of
//! a face, 3.17). Stack arrays only, no allocation.

use crate::MAX_DOF;

/// Relative volume below which `n - 1` columns are treated as linearly dependent: the product of
/// the sines of the successive angles between the columns and the span of the previous ones.
pub(crate) const RANK_TOL: f64 = 1e-9;

/// Least-squares solution of `A x = b` for the free columns of a face (`q` columns of length
/// `n`): closed forms for one column (`x = a.b / a.a`) and for two columns in 3-D (Cramer's
/// rule in the plane with `g = a1 x a2`: `x1 = (b x a2).g / g.g`, `x2 = (a1 x b).g / g.g`),
/// otherwise [`least_squares`]. `None` when the columns are numerically dependent.
#[inline]
pub(crate) fn face_solve(
    cols: &[[f64; MAX_DOF]],
    q: usize,
    n: usize,
    b: &[f64],
) -> Option<[f64; MAX_DOF]> {
    let mut x = [0.0; MAX_DOF];
    if q == 1 {
        let a = &cols[0][..n];
        let (aa, ab) = a
            .iter()
            .zip(&b[..n])
            .fold((0.0, 0.0), |(aa, ab), (&u, &v)| (aa + u * u, ab + u * v));
        let scale = a.iter().fold(0.0_f64, |s, v| s.max(v.abs()));
        if !(aa.sqrt() > 1e-12 * scale) {
            return None;
        }
        x[0] = ab / aa;
        return Some(x);
    }
    if q == 2 && n == 3 {
        let cross = |u: &[f64], v: &[f64]| {
            [
                u[1] * v[2] - u[2] * v[1],
                u[2] * v[0] - u[0] * v[2],
                u[0] * v[1] - u[1] * v[0],
            ]
        };
        let dot = |u: &[f64; 3], v: &[f64; 3]| u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
        let (a1, a2) = (&cols[0][..3], &cols[1][..3]);
        let g = cross(a1, a2);
        let gg = dot(&g, &g);
        let n1 = dot(&[a1[0], a1[1], a1[2]], &[a1[0], a1[1], a1[2]]).sqrt();
        let n2 = dot(&[a2[0], a2[1], a2[2]], &[a2[0], a2[1], a2[2]]).sqrt();
        if !(gg.sqrt() > 1e-12 * n1 * n2) {
            return None;
        }
        x[0] = dot(&cross(&b[..3], a2), &g) / gg;
        x[1] = dot(&cross(a1, &b[..3]), &g) / gg;
        return Some(x);
    }
    least_squares(cols, q, n, b)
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
    fn face_solve_closed_forms_match_least_squares() {
        let mut cols = [[0.0; MAX_DOF]; MAX_DOF];
        cols[0][..3].copy_from_slice(&[0.3, -1.2, 0.7]);
        cols[1][..3].copy_from_slice(&[1.1, 0.4, -0.2]);
        // b off the plane: the closed form is the least-squares solution too
        let b = [0.9, -0.5, 2.0];
        for (q, n) in [(1, 2), (1, 3), (2, 3)] {
            let x = face_solve(&cols, q, n, &b).unwrap();
            let y = least_squares(&cols, q, n, &b).unwrap();
            for j in 0..q {
                assert!((x[j] - y[j]).abs() < 1e-13, "q={q} n={n}: {x:?} {y:?}");
            }
        }
        cols[1][..3].copy_from_slice(&[0.6, -2.4, 1.4]);
        assert!(face_solve(&cols, 2, 3, &b).is_none());
        assert!(face_solve(&[[0.0; MAX_DOF]], 1, 2, &b).is_none());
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

//! Basis enumeration for the box LP with `k >= 2` equality rows.
//!
//! See [`crate::boxlp`] for the optimality argument: a basis that is both dual
//! feasible (non-basic variables at the bound given by the sign of the reduced
//! cost) and primal feasible (basic variables inside their box) is optimal, and
//! one exists whenever the LP is feasible and the rows are independent.
//! Dependent rows are removed first (consistent) or reported infeasible.

use crate::MAX_CABLES;
use crate::boxlp::MAX_ROWS;

const R: usize = MAX_ROWS + 1;

/// An optimal basis (column indices of the basic variables), for warm starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Basis {
    /// Basic variable indices (first `len` used).
    pub idx: [usize; R],
    /// Number of basic variables (0: none recorded).
    pub len: usize,
}

/// Gaussian elimination with full pivoting on `[A | b]` (k x n), in place.
/// Returns the rank, or `None` when a dependent row is inconsistent.
fn reduce_rows(
    n: usize,
    k: usize,
    a: &mut [[f64; MAX_CABLES]; R],
    b: &mut [f64; R],
    bound: &[f64; MAX_CABLES],
) -> Option<usize> {
    let mut rank = 0;
    let mut used = [false; MAX_CABLES];
    for _ in 0..k {
        // pick the largest remaining entry in rows rank..k, columns not yet used
        let mut best = 0.0;
        let mut br = rank;
        let mut bc = usize::MAX;
        for (r, row) in a.iter().enumerate().take(k).skip(rank) {
            for (cidx, v) in row.iter().enumerate().take(n) {
                if !used[cidx] && v.abs() > best {
                    best = v.abs();
                    br = r;
                    bc = cidx;
                }
            }
        }
        if bc == usize::MAX || best <= 1e-12 {
            break;
        }
        a.swap(rank, br);
        b.swap(rank, br);
        used[bc] = true;
        let piv = a[rank][bc];
        for r in (rank + 1)..k {
            let f = a[r][bc] / piv;
            if f != 0.0 {
                for j in 0..n {
                    a[r][j] -= f * a[rank][j];
                }
                b[r] -= f * b[rank];
            }
        }
        rank += 1;
    }
    // rows rank..k are ~zero: consistent only if their rhs is ~zero
    let mut bmax = 0.0_f64;
    for row in a.iter().take(rank) {
        for (j, v) in row.iter().enumerate().take(n) {
            bmax = bmax.max(v.abs() * bound[j]);
        }
    }
    for bv in b.iter().take(k).skip(rank) {
        if bv.abs() > 1e-9 * bmax.max(1.0) {
            return None;
        }
    }
    Some(rank)
}

/// LU solve of the `k x k` system `M z = v` (M row-major in `m`), partial pivoting.
/// Returns `false` when (numerically) singular. `m` and `v` are overwritten.
fn lu_solve(k: usize, m: &mut [[f64; R]; R], v: &mut [f64; R], scale: f64) -> bool {
    for col in 0..k {
        let mut p = col;
        let mut best = m[col][col].abs();
        for (r, row) in m.iter().enumerate().take(k).skip(col + 1) {
            if row[col].abs() > best {
                best = row[col].abs();
                p = r;
            }
        }
        if best <= 1e-11 * scale {
            return false;
        }
        m.swap(col, p);
        v.swap(col, p);
        for r in (col + 1)..k {
            let f = m[r][col] / m[col][col];
            for j in col..k {
                m[r][j] -= f * m[col][j];
            }
            v[r] -= f * v[col];
        }
    }
    for col in (0..k).rev() {
        let mut s = v[col];
        for j in (col + 1)..k {
            s -= m[col][j] * v[j];
        }
        v[col] = s / m[col][col];
    }
    true
}

/// Enumerates the bases of the `k`-row box LP; writes the optimum into `x`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn enumerate(
    n: usize,
    c: &[f64; MAX_CABLES],
    lo: &[f64; MAX_CABLES],
    hi: &[f64; MAX_CABLES],
    rows_in: &[[f64; MAX_CABLES]; R],
    rhs_in: &[f64; R],
    k_in: usize,
    hint: &[usize],
    basis_out: &mut Basis,
    x: &mut [f64; MAX_CABLES],
) -> bool {
    basis_out.len = 0;
    let mut a = *rows_in;
    let mut b = *rhs_in;
    let mut bound = [0.0; MAX_CABLES];
    for j in 0..n {
        bound[j] = lo[j].abs().max(hi[j].abs());
    }
    let Some(k) = reduce_rows(n, k_in.min(R), &mut a, &mut b, &bound) else {
        return false;
    };
    if k == 0 {
        for i in 0..n {
            x[i] = if c[i] > 0.0 { hi[i] } else { lo[i] };
        }
        return true;
    }
    if k == 1 {
        return crate::knapsack::knapsack(n, c, lo, hi, &a[0], b[0], x);
    }
    if k > n {
        return false;
    }
    let mut amax = 0.0_f64;
    for row in a.iter().take(k) {
        for v in row.iter().take(n) {
            amax = amax.max(v.abs());
        }
    }
    let mut tolsum = 0.0;
    for j in 0..n {
        tolsum += bound[j];
    }
    let tol = 1e-9 * (amax * tolsum).max(1e-9) / amax.max(1e-300);
    // warm start: the caller's previous optimal basis is tried first (still exact:
    // the optimality test is the same, the enumeration follows if it fails)
    if hint.len() == k && hint.iter().all(|&j| j < n) {
        let mut idx = [0usize; R];
        idx[..k].copy_from_slice(hint);
        let distinct = (0..k).all(|p| (0..p).all(|q| idx[p] != idx[q]));
        if distinct && try_basis(n, k, &idx, c, lo, hi, &a, &b, amax, tol, x) {
            basis_out.idx[..k].copy_from_slice(&idx[..k]);
            basis_out.len = k;
            return true;
        }
    }
    // combination indices, lexicographic
    let mut idx = [0usize; R];
    for (i, v) in idx.iter_mut().enumerate().take(k) {
        *v = i;
    }
    loop {
        if try_basis(n, k, &idx, c, lo, hi, &a, &b, amax, tol, x) {
            basis_out.idx[..k].copy_from_slice(&idx[..k]);
            basis_out.len = k;
            return true;
        }
        // next combination
        let mut p = k;
        let mut advanced = false;
        while p > 0 {
            p -= 1;
            if idx[p] < n - k + p {
                idx[p] += 1;
                for q in (p + 1)..k {
                    idx[q] = idx[q - 1] + 1;
                }
                advanced = true;
                break;
            }
        }
        if !advanced {
            return false;
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn try_basis(
    n: usize,
    k: usize,
    idx: &[usize; R],
    c: &[f64; MAX_CABLES],
    lo: &[f64; MAX_CABLES],
    hi: &[f64; MAX_CABLES],
    a: &[[f64; MAX_CABLES]; R],
    b: &[f64; R],
    amax: f64,
    tol: f64,
    x: &mut [f64; MAX_CABLES],
) -> bool {
    // duals: A_B^T y = c_B
    let mut mt = [[0.0; R]; R];
    let mut y = [0.0; R];
    for p in 0..k {
        for r in 0..k {
            mt[p][r] = a[r][idx[p]];
        }
        y[p] = c[idx[p]];
    }
    if !lu_solve(k, &mut mt, &mut y, amax) {
        return false;
    }
    let mut in_b = [false; MAX_CABLES];
    for &j in idx.iter().take(k) {
        in_b[j] = true;
    }
    let mut v = [0.0; R];
    v[..k].copy_from_slice(&b[..k]);
    for i in 0..n {
        if in_b[i] {
            continue;
        }
        let mut rc = c[i];
        for r in 0..k {
            rc -= a[r][i] * y[r];
        }
        x[i] = if rc > 0.0 { hi[i] } else { lo[i] };
        for r in 0..k {
            v[r] -= a[r][i] * x[i];
        }
    }
    let mut m = [[0.0; R]; R];
    for r in 0..k {
        for p in 0..k {
            m[r][p] = a[r][idx[p]];
        }
    }
    if !lu_solve(k, &mut m, &mut v, amax) {
        return false;
    }
    for p in 0..k {
        let j = idx[p];
        if v[p] < lo[j] - tol || v[p] > hi[j] + tol {
            return false;
        }
    }
    for p in 0..k {
        let j = idx[p];
        x[j] = v[p].clamp(lo[j], hi[j]);
    }
    true
}

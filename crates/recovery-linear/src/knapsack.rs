//! Fractional-knapsack solve of the box LP with one equality (sorted ratios).
//!
//! `max c^T x  s.t.  a^T x = b,  lo <= x <= hi`. With the multiplier `l`, the
//! Lagrangian maximiser is `x_i(l) = hi_i` if `c_i - l a_i > 0`, else `lo_i`, and
//! `s(l) = a^T x(l)` is non-increasing in `l` with jumps at the ratios
//! `c_i / a_i`. Sweeping the sorted ratios from `s(-inf) = max a^T x` down to
//! `s(+inf) = min a^T x` finds the breakpoint `l*` where `s` crosses `b`; the
//! variable(s) at `l*` take the fractional remainder. The result is primal
//! feasible and every reduced cost `c_i - l* a_i` has the sign of the bound its
//! variable sits at, which is the optimality certificate of an LP.

use crate::MAX_CABLES;

/// Solves the one-equality box LP into `x`; `false` when infeasible.
/// Allocation-free, `O(n log n)` (insertion sort of `n <= 12` ratios).
pub(crate) fn knapsack(
    n: usize,
    c: &[f64; MAX_CABLES],
    lo: &[f64; MAX_CABLES],
    hi: &[f64; MAX_CABLES],
    a: &[f64; MAX_CABLES],
    b: f64,
    x: &mut [f64; MAX_CABLES],
) -> bool {
    let mut amax = 0.0_f64;
    for ai in a.iter().take(n) {
        amax = amax.max(ai.abs());
    }
    let mut scale = 0.0;
    for i in 0..n {
        scale += a[i].abs() * lo[i].abs().max(hi[i].abs());
    }
    let tol = 1e-9 * (scale + b.abs()).max(1e-12);
    let zero = 1e-14 * amax.max(1e-300);
    // Start at l = -inf: variables with a_i > 0 at hi, a_i < 0 at lo; a_i = 0 by sign of c_i.
    let mut order = [0usize; MAX_CABLES];
    let mut ratio = [0.0; MAX_CABLES];
    let mut m = 0;
    let mut s = 0.0;
    for i in 0..n {
        if a[i].abs() <= zero {
            x[i] = if c[i] > 0.0 { hi[i] } else { lo[i] };
            s += a[i] * x[i];
        } else {
            x[i] = if a[i] > 0.0 { hi[i] } else { lo[i] };
            s += a[i] * x[i];
            ratio[i] = c[i] / a[i];
            // insertion sort by ratio, ascending
            let mut p = m;
            while p > 0 && ratio[order[p - 1]] > ratio[i] {
                order[p] = order[p - 1];
                p -= 1;
            }
            order[p] = i;
            m += 1;
        }
    }
    if s < b - tol {
        return false;
    }
    // Sweep l upwards: variable `j` switches at l = ratio[j], reducing s by |a_j| (hi_j - lo_j).
    for &j in order.iter().take(m) {
        if s <= b + tol {
            break;
        }
        let span = a[j].abs() * (hi[j] - lo[j]);
        let target_hi_side = a[j] > 0.0; // currently at hi, switching to lo
        if s - span <= b {
            // fractional variable: a_j x_j = b - (s - a_j x_j)
            let rest = s - a[j] * x[j];
            let xj = (b - rest) / a[j];
            x[j] = xj.clamp(lo[j], hi[j]);
            s = b;
            break;
        }
        x[j] = if target_hi_side { lo[j] } else { hi[j] };
        s -= span;
    }
    (s - b).abs() <= tol
}

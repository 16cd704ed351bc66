//! Confidence intervals and percentiles of the campaign endpoints.

/// Two-sided 95 % normal quantile `z_{0.975}`.
pub const Z_95: f64 = 1.959_963_984_540_054;

/// Wilson score interval (95 %) of `k` successes in `n` trials: `(lo, hi)` as fractions.
/// `n = 0` gives `(0, 1)` (no information).
pub fn wilson_95(k: u64, n: u64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let n_f = n as f64;
    let p = k.min(n) as f64 / n_f;
    let z2 = Z_95 * Z_95;
    let denom = 1.0 + z2 / n_f;
    let centre = p + z2 / (2.0 * n_f);
    let half = Z_95 * (p * (1.0 - p) / n_f + z2 / (4.0 * n_f * n_f)).sqrt();
    (
        ((centre - half) / denom).max(0.0),
        ((centre + half) / denom).min(1.0),
    )
}

/// `P(X <= k)` for `X ~ Poisson(lambda)` (summed in log space, exact for the small counts of a
/// campaign).
fn poisson_cdf(k: u64, lambda: f64) -> f64 {
    if lambda <= 0.0 {
        return 1.0;
    }
    let mut log_term = -lambda; // j = 0
    let mut sum = log_term.exp();
    for j in 1..=k {
        log_term += lambda.ln() - (j as f64).ln();
        sum += log_term.exp();
    }
    sum.min(1.0)
}

/// Root of a decreasing function `f` on `[lo, hi]` by bisection (to 1e-12 relative).
fn bisect(mut lo: f64, mut hi: f64, f: impl Fn(f64) -> f64) -> f64 {
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-12 * hi.max(1.0) {
            break;
        }
    }
    0.5 * (lo + hi)
}

/// Exact (Garwood) 95 % interval of a Poisson mean from `k` observed events: `(lo, hi)`
/// events, with `P(X >= k; lo) = 0.025` (`lo = 0` for `k = 0`) and `P(X <= k; hi) = 0.025`.
/// Divide by the exposure for a rate.
pub fn poisson_exact_95(k: u64) -> (f64, f64) {
    let top = 10.0 * (k as f64 + 10.0);
    let hi = bisect(0.0, top, |l| poisson_cdf(k, l) - 0.025);
    let lo = if k == 0 {
        0.0
    } else {
        // P(X >= k) = 1 - P(X <= k - 1), increasing in lambda
        bisect(0.0, top, |l| 0.025 - (1.0 - poisson_cdf(k - 1, l)))
    };
    (lo, hi)
}

/// Percentile `q` in [0, 1] of `xs` (nearest rank on the sorted values; `None` when empty).
pub fn percentile(xs: &[f64], q: f64) -> Option<f64> {
    if xs.is_empty() {
        return None;
    }
    let mut v: Vec<f64> = xs.iter().copied().filter(|x| !x.is_nan()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let rank = (q.clamp(0.0, 1.0) * v.len() as f64).ceil() as usize;
    Some(v[rank.clamp(1, v.len()) - 1])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    /// Newcombe (1998), Statistics in Medicine 17, 857-872, Table I, method 3 (Wilson score
    /// without continuity correction), to the 4 decimals printed there.
    #[test]
    fn wilson_matches_newcombe_table() {
        for (k, n, lo, hi) in [
            (81, 263, 0.2553, 0.3662),
            (15, 148, 0.0624, 0.1605),
            (0, 20, 0.0, 0.1611),
            (1, 29, 0.0061, 0.1718),
        ] {
            let (l, h) = wilson_95(k, n);
            assert!(
                close(l, lo, 6e-5) && close(h, hi, 6e-5),
                "{k}/{n}: ({l}, {h})"
            );
        }
        assert_eq!(wilson_95(0, 0), (0.0, 1.0));
        let (l, h) = wilson_95(10, 10);
        assert!(
            close(h, 1.0, 1e-12) && close(l, 0.7225, 6e-5),
            "10/10: ({l}, {h})"
        );
    }

    /// Garwood (1936) exact limits as tabled e.g. by Ulm (1990), Am. J. Epidemiol. 131, 373:
    /// k = 0: (0, 3.689); 1: (0.0253, 5.572); 2: (0.2422, 7.225); 10: (4.795, 18.39).
    #[test]
    fn poisson_matches_garwood_table() {
        for (k, lo, hi) in [
            (0, 0.0, 3.6889),
            (1, 0.0253, 5.5716),
            (2, 0.2422, 7.2247),
            (10, 4.7954, 18.3904),
        ] {
            let (l, h) = poisson_exact_95(k);
            assert!(
                close(l, lo, 6e-4) && close(h, hi, 6e-4),
                "k = {k}: ({l}, {h})"
            );
        }
        // k = 0: the upper limit is -ln(0.025) exactly
        assert!(close(poisson_exact_95(0).1, -(0.025f64.ln()), 1e-9));
    }

    #[test]
    fn percentiles_by_nearest_rank() {
        let xs: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(percentile(&xs, 0.5), Some(50.0));
        assert_eq!(percentile(&xs, 0.99), Some(99.0));
        assert_eq!(percentile(&xs, 1.0), Some(100.0));
        assert_eq!(percentile(&[], 0.5), None);
    }
}

//! Fixed-bucket latency histogram for the daemon loop (soak reports).
//!
//! Log-linear buckets over nanoseconds (HDR style): exact below 64 ns, then 32 buckets per
//! power of two, so a reported percentile is within 1/32 (3.1 %) of the true value, from 1 ns to
//! `u64::MAX`. The buckets are allocated once in [`CycleHistogram::new`]; [`CycleHistogram::record`]
//! does not allocate, lock or block (it is called in the cycle).

use serde::Serialize;

const SUB_BITS: u32 = 5;
const SUB: u64 = 1 << SUB_BITS; // 32 sub-buckets per octave
const LINEAR: u64 = 2 * SUB; // values below this have their own bucket
/// Number of buckets.
pub const BUCKETS: usize = (LINEAR + (64 - 6) * SUB) as usize;

fn index(v: u64) -> usize {
    if v < LINEAR {
        return v as usize;
    }
    let e = 63 - u64::from(v.leading_zeros()); // floor(log2 v) >= 6
    let m = v >> (e - u64::from(SUB_BITS)); // in [SUB, 2 SUB)
    (LINEAR + (e - 6) * SUB + (m - SUB)) as usize
}

/// Largest value that falls in bucket `i`.
fn upper(i: usize) -> u64 {
    let i = i as u64;
    if i < LINEAR {
        return i;
    }
    let e = 6 + (i - LINEAR) / SUB;
    let m = SUB + (i - LINEAR) % SUB;
    let shift = e - u64::from(SUB_BITS);
    let edge = u128::from(m + 1) << shift; // <= 2^64
    u64::try_from(edge - 1).unwrap_or(u64::MAX)
}

/// A histogram of durations in ns.
#[derive(Debug, Clone)]
pub struct CycleHistogram {
    counts: Vec<u64>,
    n: u64,
    min: u64,
    max: u64,
    sum: u128,
}

impl Default for CycleHistogram {
    fn default() -> Self {
        Self::new()
    }
}

/// Percentile summary of a histogram, microseconds.
#[derive(Debug, Clone, Copy, Default, Serialize, PartialEq)]
pub struct Percentiles {
    /// Samples.
    pub count: u64,
    /// Minimum, us.
    pub min_us: f64,
    /// Mean, us.
    pub mean_us: f64,
    /// Median, us.
    pub p50_us: f64,
    /// 90th percentile, us.
    pub p90_us: f64,
    /// 99th percentile, us.
    pub p99_us: f64,
    /// 99.9th percentile, us.
    pub p999_us: f64,
    /// 99.99th percentile, us.
    pub p9999_us: f64,
    /// Maximum, us (exact).
    pub max_us: f64,
}

impl CycleHistogram {
    /// Allocates the buckets (start-up only).
    pub fn new() -> Self {
        Self {
            counts: vec![0; BUCKETS],
            n: 0,
            min: u64::MAX,
            max: 0,
            sum: 0,
        }
    }

    /// Counts one duration, ns. No allocation, no lock.
    pub fn record(&mut self, ns: u64) {
        if let Some(c) = self.counts.get_mut(index(ns)) {
            *c += 1;
        }
        self.n += 1;
        self.min = self.min.min(ns);
        self.max = self.max.max(ns);
        self.sum += u128::from(ns);
    }

    /// Samples recorded.
    pub fn count(&self) -> u64 {
        self.n
    }

    /// Samples strictly above `ns` (bucket resolution: counts whole buckets above the one
    /// holding `ns`).
    pub fn count_above(&self, ns: u64) -> u64 {
        self.counts.iter().skip(index(ns) + 1).sum()
    }

    /// Maximum recorded, ns (0 when empty).
    pub fn max_ns(&self) -> u64 {
        self.max
    }

    /// The value at quantile `q` in [0, 1], ns: the upper edge of its bucket, clamped to the
    /// exact maximum (0 when empty).
    pub fn quantile_ns(&self, q: f64) -> u64 {
        if self.n == 0 {
            return 0;
        }
        let rank = ((q.clamp(0.0, 1.0) * self.n as f64).ceil() as u64).max(1);
        let mut seen = 0;
        for (i, c) in self.counts.iter().enumerate() {
            seen += c;
            if seen >= rank {
                return upper(i).clamp(self.min, self.max);
            }
        }
        self.max
    }

    /// Percentile summary in microseconds.
    pub fn percentiles(&self) -> Percentiles {
        let us = |ns: u64| ns as f64 * 1e-3;
        if self.n == 0 {
            return Percentiles::default();
        }
        Percentiles {
            count: self.n,
            min_us: us(self.min),
            mean_us: self.sum as f64 / self.n as f64 * 1e-3,
            p50_us: us(self.quantile_ns(0.5)),
            p90_us: us(self.quantile_ns(0.9)),
            p99_us: us(self.quantile_ns(0.99)),
            p999_us: us(self.quantile_ns(0.999)),
            p9999_us: us(self.quantile_ns(0.9999)),
            max_us: us(self.max),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buckets_cover_every_value_with_bounded_relative_error() {
        let mut prev = 0;
        for v in (0..5000u64).chain([1 << 20, (1 << 40) + 12345, u64::MAX / 3, u64::MAX]) {
            let i = index(v);
            assert!(i < BUCKETS, "{v}");
            assert!(i >= prev, "monotone");
            prev = i;
            let hi = upper(i);
            assert!(hi >= v, "{v} above its bucket edge {hi}");
            assert!((hi - v) as f64 <= v as f64 / 32.0 + 1.0, "{v}: edge {hi}");
        }
    }

    #[test]
    fn quantiles_match_a_sorted_reference_within_bucket_resolution() {
        let mut h = CycleHistogram::new();
        let mut xs: Vec<u64> = (0..10_000u64)
            .map(|k| 900_000 + (k * 7919) % 200_000)
            .collect();
        for &x in &xs {
            h.record(x);
        }
        xs.sort_unstable();
        for q in [0.5, 0.9, 0.99, 0.999] {
            let exact = xs[((q * xs.len() as f64).ceil() as usize).max(1) - 1];
            let got = h.quantile_ns(q);
            assert!(
                got >= exact && (got - exact) as f64 <= exact as f64 / 32.0,
                "{q}"
            );
        }
        assert_eq!(h.max_ns(), *xs.last().unwrap());
        assert_eq!(h.count_above(1_500_000), 0);
        assert_eq!(h.count(), 10_000);
    }
}

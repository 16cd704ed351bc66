//! The daemon's tick grid: tick k is due at `start + k * period` (absolute deadlines, so the
//! loop's period does not drift with its wake-up latency), with true deadline-miss counting.
//!
//! A tick is serviced by the first loop iteration at or after its due time. It is *missed*
//! when it is serviced at or after the due time of the tick after it (the loop was more than
//! one period late: at least one whole period passed without the tick being serviced). When
//! the loop wakes `n` periods late, the `n` ticks that were due before the latest one are
//! all counted as missed, and the grid jumps to the first tick after the wake-up (no burst of
//! catch-up steps: the core ages its stale watchdog by the time that passed instead).
//! Allocation-free.

use std::time::{Duration, Instant};

/// Absolute tick deadlines at a fixed period.
#[derive(Debug, Clone, Copy)]
pub struct TickGrid {
    next: Instant,
    period_ns: u64,
}

/// One serviced tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Serviced {
    /// How late the tick was serviced (wake-up minus due time), ns.
    pub late_ns: u64,
    /// Ticks missed: due at least one period before the wake-up and not serviced in time.
    pub missed: u64,
}

fn ns(d: Duration) -> u64 {
    u64::try_from(d.as_nanos()).unwrap_or(u64::MAX)
}

impl TickGrid {
    /// A grid whose first tick is due one `period` after `start` (`period` of at least 1 ns).
    pub fn new(start: Instant, period: Duration) -> Self {
        let period_ns = ns(period).max(1);
        Self {
            next: start + Duration::from_nanos(period_ns),
            period_ns,
        }
    }

    /// Due time of the next tick to service.
    pub fn next_due(&self) -> Instant {
        self.next
    }

    /// Services the due tick if `now` reached it (else `None`): counts the ticks missed since
    /// and moves the grid to the first tick due after `now`.
    pub fn service(&mut self, now: Instant) -> Option<Serviced> {
        let late_ns = ns(now.checked_duration_since(self.next)?);
        let missed = late_ns / self.period_ns;
        let advance = missed.saturating_add(1).saturating_mul(self.period_ns);
        self.next += Duration::from_nanos(advance);
        Some(Serviced { late_ns, missed })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference: walks the grid tick by tick. A tick due at `d` is serviced by the first
    /// wake-up `w >= d`; it is missed when `w >= d + period`. Every tick due at or before a
    /// wake-up is consumed by it.
    fn reference(period_ns: u64, wakes_ns: &[u64]) -> Vec<Option<(u64, u64)>> {
        let mut due = period_ns;
        wakes_ns
            .iter()
            .map(|&w| {
                if w < due {
                    return None;
                }
                let first = due;
                let mut missed = 0;
                while due <= w {
                    if w >= due + period_ns {
                        missed += 1;
                    }
                    due += period_ns;
                }
                Some((w - first, missed))
            })
            .collect()
    }

    #[test]
    fn misses_and_lateness_match_a_tick_by_tick_walk() {
        let t0 = Instant::now();
        let period_ns = 1_000_000;
        // on time, slightly late, exactly one period late, 7.7 periods late (the coarse
        // listener wake-up of the old loop), early wake-ups (a sample), back on the grid,
        // just under one period late
        let wakes: Vec<u64> = vec![
            1_000_000, 2_000_050, 2_500_000, 4_000_000, 5_000_000, 13_700_000, 13_900_000,
            14_000_001, 14_999_999, 15_000_000, 16_999_999, 17_000_000,
        ];
        let want = reference(period_ns, &wakes);
        let mut g = TickGrid::new(t0, Duration::from_nanos(period_ns));
        let got: Vec<Option<(u64, u64)>> = wakes
            .iter()
            .map(|&w| {
                g.service(t0 + Duration::from_nanos(w))
                    .map(|s| (s.late_ns, s.missed))
            })
            .collect();
        assert_eq!(got, want);
        // spot checks of the reference itself on the cases named above
        assert_eq!(want[0], Some((0, 0)));
        assert_eq!(want[2], None, "an early wake-up services nothing");
        assert_eq!(want[3], Some((1_000_000, 1)), "one period late: one miss");
        assert_eq!(want[5], Some((7_700_000, 7)), "7.7 periods late: 7 misses");
        assert_eq!(
            want[10],
            Some((999_999, 0)),
            "under one period late: no miss"
        );
        let total: u64 = want.iter().flatten().map(|x| x.1).sum();
        assert_eq!(total, 1 + 7);
    }

    #[test]
    fn the_grid_does_not_drift_with_wake_up_latency() {
        // every wake-up 0.3 periods late: the due times stay on start + k * period
        let t0 = Instant::now();
        let p = Duration::from_millis(1);
        let mut g = TickGrid::new(t0, p);
        for k in 1..=1000u32 {
            assert_eq!(g.next_due(), t0 + p * k);
            let s = g.service(g.next_due() + p * 3 / 10).unwrap();
            assert_eq!((s.late_ns, s.missed), (300_000, 0));
        }
    }
}

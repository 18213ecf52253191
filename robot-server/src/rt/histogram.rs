//! A lock-free histogram of durations (the loop's wake-up lateness and compute time), written
//! by the loop and read by anyone.
//!
//! Buckets are 1 µs wide up to 2 ms and 100 µs wide up to 100 ms; later wake-ups fall in one
//! overflow bucket, and the exact maximum is kept apart. The loop is the only writer, so a
//! record is two relaxed loads and stores: no lock, no allocation.

use std::sync::atomic::{AtomicU64, Ordering};

const FINE_BUCKETS: usize = 2000; // 0..2 ms at 1 µs
const COARSE_BUCKETS: usize = 980; // 2..100 ms at 100 µs
const BUCKETS: usize = FINE_BUCKETS + COARSE_BUCKETS + 1;

/// Duration counts. Create it before the loop starts; recording never allocates.
pub struct LatencyHistogram {
    buckets: Box<[AtomicU64]>,
    count: AtomicU64,
    max_ns: AtomicU64,
}

fn bucket_of(ns: u64) -> usize {
    let us = ns / 1000;
    if us < FINE_BUCKETS as u64 {
        us as usize
    } else if us < 100_000 {
        FINE_BUCKETS + ((us - FINE_BUCKETS as u64) / 100) as usize
    } else {
        BUCKETS - 1
    }
}

/// Upper edge of a bucket in µs.
fn bucket_upper_us(i: usize) -> f64 {
    if i < FINE_BUCKETS {
        (i + 1) as f64
    } else if i < BUCKETS - 1 {
        (FINE_BUCKETS + (i - FINE_BUCKETS + 1) * 100) as f64
    } else {
        f64::INFINITY
    }
}

impl Default for LatencyHistogram {
    fn default() -> Self {
        Self::new()
    }
}

impl LatencyHistogram {
    /// An empty histogram.
    pub fn new() -> Self {
        LatencyHistogram {
            buckets: (0..BUCKETS).map(|_| AtomicU64::new(0)).collect(),
            count: AtomicU64::new(0),
            max_ns: AtomicU64::new(0),
        }
    }

    /// Records one duration. Only one thread may record.
    pub fn record(&self, lateness_ns: u64) {
        let b = &self.buckets[bucket_of(lateness_ns)];
        b.store(b.load(Ordering::Relaxed) + 1, Ordering::Relaxed);
        self.count.store(self.count.load(Ordering::Relaxed) + 1, Ordering::Relaxed);
        if lateness_ns > self.max_ns.load(Ordering::Relaxed) {
            self.max_ns.store(lateness_ns, Ordering::Relaxed);
        }
    }

    /// Worst lateness so far (ns).
    pub fn max_ns(&self) -> u64 {
        self.max_ns.load(Ordering::Relaxed)
    }

    /// A copy of the counts, for percentiles.
    pub fn snapshot(&self) -> HistogramSnapshot {
        HistogramSnapshot {
            counts: self.buckets.iter().map(|b| b.load(Ordering::Relaxed)).collect(),
            max_ns: self.max_ns(),
        }
    }
}

/// Counts copied out of a [`LatencyHistogram`].
#[derive(Clone, Debug)]
pub struct HistogramSnapshot {
    counts: Vec<u64>,
    max_ns: u64,
}

impl HistogramSnapshot {
    /// Number of samples.
    pub fn count(&self) -> u64 {
        self.counts.iter().sum()
    }

    /// The `q`-quantile (0..=1) in µs: the upper edge of the bucket that holds it, capped at the
    /// exact maximum. Zero for an empty histogram.
    pub fn quantile_us(&self, q: f64) -> f64 {
        let total = self.count();
        if total == 0 {
            return 0.0;
        }
        let rank = ((q.clamp(0.0, 1.0) * total as f64).ceil() as u64).max(1);
        let mut seen = 0;
        for (i, c) in self.counts.iter().enumerate() {
            seen += c;
            if seen >= rank {
                return bucket_upper_us(i).min(self.max_us());
            }
        }
        self.max_us()
    }

    /// The exact maximum in µs.
    pub fn max_us(&self) -> f64 {
        self.max_ns as f64 / 1000.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_of_a_known_distribution() {
        let h = LatencyHistogram::new();
        // 1000 samples: 0.5 µs … 999.5 µs, one per µs bucket.
        for i in 0..1000u64 {
            h.record(i * 1000 + 500);
        }
        h.record(50_000_000); // one 50 ms outlier
        let s = h.snapshot();
        assert_eq!(s.count(), 1001);
        assert_eq!(s.quantile_us(0.5), 501.0);
        assert_eq!(s.quantile_us(0.99), 991.0);
        assert_eq!(s.max_us(), 50_000.0);
        assert_eq!(s.quantile_us(1.0), 50_000.0);
    }

    #[test]
    fn buckets_cover_every_lateness() {
        assert_eq!(bucket_of(0), 0);
        assert_eq!(bucket_of(1_999_999), FINE_BUCKETS - 1);
        assert_eq!(bucket_of(2_000_000), FINE_BUCKETS);
        assert_eq!(bucket_of(99_999_999), BUCKETS - 2);
        assert_eq!(bucket_of(u64::MAX), BUCKETS - 1);
        assert_eq!(LatencyHistogram::new().snapshot().quantile_us(0.99), 0.0);
    }
}

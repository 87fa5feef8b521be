//! Allocation-free latency statistics (an HDR histogram allocated once at construction).

use hdrhistogram::Histogram;

/// Highest latency recorded exactly (ns); larger values are clamped to it and counted.
const MAX_TRACKABLE_NS: u64 = 10_000_000_000;

/// Percentiles of a latency distribution (ns).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LatencySummary {
    /// Samples recorded.
    pub count: u64,
    /// Minimum (ns).
    pub min_ns: u64,
    /// Median (ns).
    pub p50_ns: u64,
    /// 99th percentile (ns).
    pub p99_ns: u64,
    /// 99.9th percentile (ns).
    pub p999_ns: u64,
    /// Maximum (ns).
    pub max_ns: u64,
}

/// A latency histogram with 3 significant digits from 1 ns to 10 s. `record` neither
/// allocates nor fails: values above 10 s are clamped and counted in `clamped`.
#[derive(Debug, Clone)]
pub struct LatencyStats {
    histogram: Histogram<u64>,
    clamped: u64,
}

impl Default for LatencyStats {
    fn default() -> Self {
        Self::new()
    }
}

impl LatencyStats {
    /// Allocates the histogram (set-up only).
    pub fn new() -> Self {
        let mut histogram = Histogram::new_with_bounds(1, MAX_TRACKABLE_NS, 3)
            .expect("constant histogram bounds are valid");
        // Never grow (and so never allocate) while recording.
        histogram.auto(false);
        Self {
            histogram,
            clamped: 0,
        }
    }

    /// Records one latency (ns).
    pub fn record(&mut self, latency_ns: u64) {
        let v = if latency_ns > MAX_TRACKABLE_NS {
            self.clamped += 1;
            MAX_TRACKABLE_NS
        } else {
            latency_ns.max(1)
        };
        // Cannot fail: `v` is within the histogram's bounds.
        let _ = self.histogram.record(v);
    }

    /// Samples recorded.
    pub fn count(&self) -> u64 {
        self.histogram.len()
    }

    /// Samples above 10 s, recorded as 10 s.
    pub const fn clamped(&self) -> u64 {
        self.clamped
    }

    /// Percentile summary (allocation-free).
    pub fn summary(&self) -> LatencySummary {
        if self.histogram.is_empty() {
            return LatencySummary::default();
        }
        LatencySummary {
            count: self.histogram.len(),
            min_ns: self.histogram.min(),
            p50_ns: self.histogram.value_at_quantile(0.50),
            p99_ns: self.histogram.value_at_quantile(0.99),
            p999_ns: self.histogram.value_at_quantile(0.999),
            max_ns: self.histogram.max(),
        }
    }

    /// Forgets everything recorded.
    pub fn reset(&mut self) {
        self.histogram.reset();
        self.clamped = 0;
    }
}

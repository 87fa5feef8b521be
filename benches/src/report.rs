//! Percentile tables shared by the bench binaries.

use serde::Serialize;
use stance_rt::LatencyStats;

/// The name of `stance-controller-bench`'s row of one whole cycle's compute (fusion +
/// residual + controller, every cycle), which `stance-bench-limit` reads back.
pub const CHAIN_ROW: &str = "chain: fusion+residual+ctrl";

/// Percentiles of one measured series (µs).
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// What was measured.
    pub name: String,
    /// Samples.
    pub count: u64,
    /// Minimum (µs).
    pub min_us: f64,
    /// Median (µs).
    pub p50_us: f64,
    /// 99th percentile (µs).
    pub p99_us: f64,
    /// 99.9th percentile (µs).
    pub p999_us: f64,
    /// Maximum (µs).
    pub max_us: f64,
}

impl Row {
    /// A row from recorded statistics.
    pub fn from_stats(name: &str, stats: &LatencyStats) -> Self {
        let s = stats.summary();
        let us = |ns: u64| ns as f64 / 1000.0;
        Self {
            name: name.into(),
            count: s.count,
            min_us: us(s.min_ns),
            p50_us: us(s.p50_ns),
            p99_us: us(s.p99_ns),
            p999_us: us(s.p999_ns),
            max_us: us(s.max_ns),
        }
    }
}

/// Prints rows as an aligned table.
pub fn print_table(title: &str, rows: &[Row]) {
    println!("{title}");
    println!(
        "  {:<28} {:>9} {:>9} {:>9} {:>9} {:>9} {:>10}",
        "series", "count", "min µs", "p50 µs", "p99 µs", "p99.9 µs", "max µs"
    );
    for r in rows {
        println!(
            "  {:<28} {:>9} {:>9.2} {:>9.2} {:>9.2} {:>9.2} {:>10.2}",
            r.name, r.count, r.min_us, r.p50_us, r.p99_us, r.p999_us, r.max_us
        );
    }
}

/// `uname -nrm` and the CPU count, for the record.
pub fn machine() -> String {
    let cpus = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(0);
    let model = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_default();
    format!("{cpus} CPUs, {model}")
}

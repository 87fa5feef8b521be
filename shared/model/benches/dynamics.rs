//! Criterion benches of the per-cycle model calls (placeholder until written).
fn main() {}

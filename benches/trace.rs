//! Benchmarks: trace (placeholder until the stage lands).
fn main() {}

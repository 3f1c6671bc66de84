//! Benchmarks: local (placeholder until the stage lands).
fn main() {}

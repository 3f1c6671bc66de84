//! Benchmarks: global (placeholder until the stage lands).
fn main() {}

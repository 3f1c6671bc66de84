//! Benchmarks: render (placeholder until the stage lands).
fn main() {}

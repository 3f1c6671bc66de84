//! Benchmarks: disc (placeholder until the stage lands).
fn main() {}

//! collide benchmarks (placeholder)
fn main() {}

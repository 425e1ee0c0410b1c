//! Benchmarks of hooke; see `benches/`.

//! Benchmarks live in `benches/`; run `cargo bench -p maglev-benchmarks`.

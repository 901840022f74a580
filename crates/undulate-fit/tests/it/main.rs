//! The fit crate's integration tests: one binary (the crate graph is linked once), one module per
//! subject.

mod circuit;
mod circuit_metrics;
mod conditions;
mod fit;
mod fuzz_spec;

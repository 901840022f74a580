//! The sweep crate's integration tests: one binary (the crate graph is linked once), one module per
//! subject.

mod closed_loop_rows;
mod fuzz_spec;
mod gait;
mod metrics_follow_the_model;
mod online_rows;
mod same_bits_everywhere;

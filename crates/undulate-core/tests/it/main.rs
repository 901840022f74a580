//! The core crate's integration tests: one binary (the crate graph is linked once), one module per
//! subject.
//! Helpers they share are in the workspace's `tests/support/`.

#[path = "../../../../tests/support/external.rs"]
mod external;

mod cascade;
mod docs;
mod fuzz_model;
mod record;
mod reference;
mod scipy_morris_lecar;

//! The circuit crate's integration tests: one binary (the crate graph is linked once), one module per
//! subject.
//! Helpers they share are in the workspace's `tests/support/`.

#[path = "../../../../tests/support/external.rs"]
mod external;

mod equivalence;
mod fuzz_scope;
mod ngspice;
mod pair;
mod scope;

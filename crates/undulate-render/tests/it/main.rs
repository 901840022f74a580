//! The render crate's integration tests: one binary (the crate graph is linked once), one module per
//! subject.

mod images;

//! The server's integration tests: one binary (the crate graph is linked once), one module per
//! subject.
//! Helpers they share are in `support`.

mod support;

mod api;
mod elastic;
mod guard;
mod load;

//! The `undulate` command line as a library: [`main_from`] is what the binary runs, for front ends
//! that start the command line in their own process (the Python package's `undulate` command).
//!
//! The binary's source (`src/main.rs`, which owns the subcommands) is this library's module, so
//! that the command line has one source whichever target runs it.

#[allow(dead_code)]
#[path = "main.rs"]
mod app;

pub use app::cmd::progress::Bar as ProgressBar;
pub use app::main_from;

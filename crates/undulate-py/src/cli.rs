//! The wheel's `undulate` command: the command line's own `main_from`, run in this process
//! (`python/undulate/_cli.py` passes `sys.argv`), so that `undulate --version` and every
//! subcommand are the binary's.

use pyo3::prelude::*;
use std::process::ExitCode;

/// Runs the command line with `argv` (the program name first); returns its exit status (clap
/// itself ends the process for `--help`, `--version` and usage errors, as the binary does).
#[pyfunction]
pub(crate) fn _main(py: Python<'_>, argv: Vec<String>) -> i32 {
    let code = py.detach(|| undulate::main_from(argv));
    if code == ExitCode::SUCCESS { 0 } else { 1 }
}

//! Helpers shared by the command line's integration tests: the binary, the folders and spec files
//! they write, and the one-line error every refusal must be.

#![allow(dead_code, reason = "each test module uses a part of it")]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The `undulate` binary of this crate.
pub fn undulate() -> Command {
    Command::new(env!("CARGO_BIN_EXE_undulate"))
}

/// `undulate ARGS` run to its end.
pub fn run(args: &[&str]) -> Output {
    undulate().args(args).output().expect("undulate runs")
}

/// Writes `text` to `dir/name`; returns the path.
pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// The names in `dir`, sorted.
pub fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    v.sort();
    v
}

/// `err` (a trimmed stderr) is one `error: ` line without a panic and contains each of `wants`.
#[track_caller]
pub fn one_line(err: &str, wants: &[&str]) {
    assert_eq!(err.lines().count(), 1, "not one line: {err}");
    assert!(err.starts_with("error: "), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    for w in wants {
        assert!(err.contains(w), "{err:?} lacks {w:?}");
    }
}

/// `undulate fit SPEC -o OUT --quiet EXTRA`: whether it succeeded, and its stderr trimmed.
pub fn fit(spec: &Path, out: &Path, extra: &[&str]) -> (bool, String) {
    let o = undulate()
        .arg("fit")
        .arg(spec)
        .arg("-o")
        .arg(out)
        .arg("--quiet")
        .args(extra)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr).trim_end().to_string();
    (o.status.success(), err)
}

/// `Ok` when python3 imports numpy and nolds, else why not. (nolds 0.6.3 fails to import on
/// Python < 3.12; 0.6.2 works.)
pub fn python_with_nolds() -> Result<(), String> {
    crate::external::python_imports("numpy, nolds")
}

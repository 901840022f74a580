//! The external tools and data some tests compare against (SciPy, nolds, jsonschema, ngspice,
//! xppaut, ffmpeg, the NeuroML engines, the oscilloscope recordings). Where one is absent the test
//! skips with a note, unless `UNDULATE_REQUIRE_EXTERNAL=1` (as `.ci/run` sets it), where it fails.
//! Written once and included into each crate's test binary with
//! `#[path = "../../../../tests/support/external.rs"] mod external;` in `tests/it/main.rs`.

#![allow(dead_code, reason = "each crate's tests use a part of it")]

use std::path::PathBuf;
use std::process::Command;

/// Whether an absent external tool fails the test (`UNDULATE_REQUIRE_EXTERNAL=1`) instead of
/// skipping it.
pub fn required() -> bool {
    std::env::var("UNDULATE_REQUIRE_EXTERNAL").as_deref() == Ok("1")
}

/// For a test (or a part of one) that cannot run because `what` is absent (`why`: the error seen,
/// or how to install it): a failure when external tools are required, else a note that it skips.
/// The caller returns (or skips the part) after it.
#[track_caller]
pub fn missing(what: &str, why: &str) {
    assert!(
        !required(),
        "{what} is required (UNDULATE_REQUIRE_EXTERNAL=1) but absent: {why}"
    );
    eprintln!("SKIPPED: {what} is absent ({why}); set UNDULATE_REQUIRE_EXTERNAL=1 to require it");
}

/// `Ok` when python3 imports every module of `modules` (as `import` lists them: "numpy, nolds"),
/// else why not (the last line of its error).
pub fn python_imports(modules: &str) -> Result<(), String> {
    match Command::new("python3")
        .args(["-c", &format!("import {modules}")])
        .output()
    {
        Ok(o) if o.status.success() => Ok(()),
        Ok(o) => Err(String::from_utf8_lossy(&o.stderr)
            .lines()
            .last()
            .unwrap_or("")
            .to_string()),
        Err(e) => Err(format!("python3: {e}")),
    }
}

/// Whether `program` is on `PATH`.
pub fn on_path(program: &str) -> bool {
    Command::new("sh")
        .args(["-c", &format!("command -v {program}")])
        .output()
        .is_ok_and(|o| o.status.success())
}

/// The authors' oscilloscope recordings (channels 1 and 2 of the one-way coupling experiment),
/// which carry no licence and so are not in the repository: `$UNDULATE_SHARED/data/oscilloscope/`,
/// else `../shared/data/oscilloscope/` beside the checkout. `None` (after [`missing`]) where they
/// are absent.
pub fn oscilloscope() -> Option<(PathBuf, PathBuf)> {
    let shared = std::env::var_os("UNDULATE_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared"));
    let d = shared.join("data/oscilloscope");
    let files = (
        d.join("one_way_coupling_CH1.CSV"),
        d.join("one_way_coupling_CH2.CSV"),
    );
    if files.0.is_file() && files.1.is_file() {
        return Some(files);
    }
    missing(
        "the oscilloscope recordings",
        &format!(
            "not in {}; they are not redistributed, see data/README.md",
            d.display()
        ),
    );
    None
}

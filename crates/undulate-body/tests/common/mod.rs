//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// The repository's test data (data/README.md: each file's licence and origin).
pub fn data() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data")
}

/// True when tests needing external tools must fail rather than skip.
pub fn require_external() -> bool {
    std::env::var("UNDULATE_REQUIRE_EXTERNAL")
        .map(|v| v == "1")
        .unwrap_or(false)
}

/// Reads a CSV of numbers with a header.
pub fn read_csv(path: &std::path::Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .expect("header")
        .split(',')
        .map(|s| s.trim().to_string())
        .collect();
    let rows = lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            l.split(',')
                .map(|s| s.trim().parse::<f64>().expect("number"))
                .collect()
        })
        .collect();
    (header, rows)
}

//! Elastic models in `undulate sweep` (docs/sweep.md, docs/gait.md): a sweep row of an elastic
//! model agrees with `undulate analyze --json --set ...` of the same model, and `sweep gait`
//! draws the gait figure and prints its table.

use crate::support::run;
use std::path::Path;
use std::process::Output;
use undulate_sweep::table::{Cell, Table};

/// `undulate ARGS`, which must succeed.
fn ok(args: &[&str]) -> Output {
    let o = run(args);
    assert!(
        o.status.success(),
        "undulate {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

const SETS: [&str; 4] = [
    "body.mechanics=\"elastic\"",
    "coupling.gap=0.07",
    "simulation.t_end=300",
    "simulation.samples=601",
];

fn sweep_of(dir: &Path, name: &str, media: &str) -> std::path::PathBuf {
    let sets: Vec<String> = SETS.iter().map(|s| format!("{s:?}")).collect();
    let spec = dir.join(format!("{name}.toml"));
    std::fs::write(
        &spec,
        format!(
            "set = [{}]\n[parameters]\n\"environment.medium\" = [{media}]\n",
            sets.join(", ")
        ),
    )
    .unwrap();
    let out = dir.join(format!("{name}.csv"));
    ok(&[
        "sweep",
        spec.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    out
}

#[test]
fn a_sweep_row_of_an_elastic_model_agrees_with_analyze() {
    let dir = tempfile::tempdir().unwrap();
    let (t, _) = Table::read(&sweep_of(dir.path(), "agar", "1.0")).unwrap();
    let mut args = vec!["analyze", "--json", "--lyapunov-time", "0"];
    for s in SETS {
        args.extend(["--set", s]);
    }
    args.extend(["--set", "environment.medium=1.0"]);
    let j: serde_json::Value = serde_json::from_slice(&ok(&args).stdout).unwrap();
    let row = &t.rows[0];
    let get = |k: &str| row[t.column(k).unwrap_or_else(|| panic!("no column {k}"))].as_f64();
    for (col, json) in [
        ("period", &j["period"]),
        ("wavelength_body_lengths", &j["wavelength_body_lengths"]),
        (
            "locomotion.speed_mm_per_s",
            &j["locomotion"]["speed_mm_per_s"],
        ),
        (
            "locomotion.speed_body_lengths_per_cycle",
            &j["locomotion"]["speed_body_lengths_per_cycle"],
        ),
        ("locomotion.slip", &j["locomotion"]["slip"]),
        ("body_wave.frequency_hz", &j["body_wave"]["frequency_hz"]),
        (
            "body_wave.wavelength_body_lengths",
            &j["body_wave"]["wavelength_body_lengths"],
        ),
        (
            "body_wave.curvature_amplitude.6",
            &j["body_wave"]["curvature_amplitude"][6],
        ),
    ] {
        let want = json.as_f64();
        // The neural wavelength (and the slip, which divides by it) needs every pair locked,
        // which this short run need not reach: those may be null in both.
        assert!(
            want.is_some() || ["wavelength_body_lengths", "locomotion.slip"].contains(&col),
            "{col}: analyze has {json}"
        );
        // CSV round-trips floats exactly.
        assert_eq!(get(col), want, "{col}");
    }
    assert_eq!(row[t.column("error").unwrap()], Cell::Null);
}

#[test]
fn sweep_gait_draws_the_figure_and_prints_the_table() {
    let dir = tempfile::tempdir().unwrap();
    let a = sweep_of(dir.path(), "cpg", "0.0, 1.0");
    let png = dir.path().join("gait.png");
    let o = ok(&[
        "sweep",
        "gait",
        a.to_str().unwrap(),
        "--out",
        png.to_str().unwrap(),
    ]);
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(
        table.starts_with("| medium | variant | frequency (Hz)"),
        "{table}"
    );
    assert_eq!(table.lines().filter(|l| l.contains("| cpg |")).count(), 2);
    assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
}

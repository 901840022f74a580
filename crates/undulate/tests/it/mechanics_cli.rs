//! The elastic body on the command line (docs/mechanics.md): `simulate` writes `body.csv`,
//! `analyze --json` reports the mechanical track's `locomotion`, `render` runs the closed loop,
//! and a bad mechanics key is a one-line error naming it.

use crate::support::run;
use std::process::Output;

fn ok(o: &Output) {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

const ELASTIC: &str = "body.mechanics=\"elastic\"";

#[test]
fn simulate_writes_the_body_beside_the_trajectory() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s");
    ok(&run(&[
        "simulate",
        "-o",
        out.to_str().unwrap(),
        "--set",
        ELASTIC,
        "--set",
        "simulation.t_end=50",
        "--set",
        "simulation.samples=501",
    ]));
    let body = std::fs::read_to_string(out.join("body.csv")).unwrap();
    let mut lines = body.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(head.len(), 1 + 12 + 2 + 12, "{head:?}");
    assert_eq!(
        (head[0], head[1], head[13], head[15]),
        ("t", "a0", "X", "theta0")
    );
    assert_eq!(lines.count(), 501);
    let record = std::fs::read_to_string(out.join("run.json")).unwrap();
    assert!(
        record.contains("body.csv") && record.contains("elastic body"),
        "{record}"
    );
}

#[test]
fn analyze_json_reports_the_mechanical_track() {
    let o = run(&[
        "analyze",
        "--json",
        "--lyapunov-time",
        "100",
        "--set",
        ELASTIC,
        "--set",
        "coupling.gap=0.07",
        "--set",
        "simulation.t_end=800",
        "--set",
        "simulation.samples=8001",
    ]);
    ok(&o);
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let speed = j["locomotion"]["speed_mm_per_s"].as_f64().unwrap();
    assert!((0.1..=0.3).contains(&speed), "{}", j["locomotion"]);
    // The exponent is the whole closed loop's (tests/it/closed_loop_everywhere.rs checks it further).
    assert_eq!(
        j["lyapunov"]["method"],
        "benettin (closed loop, finite-difference tangents)"
    );
}

#[test]
fn render_runs_the_closed_loop() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let o = run(&[
        "render",
        "-o",
        out.to_str().unwrap(),
        "--no-video",
        "--set",
        ELASTIC,
        "--set",
        "simulation.t_end=100",
        "--set",
        "simulation.samples=1001",
        "--frame-step",
        "10",
    ]);
    ok(&o);
    assert!(out.join("dashboard.png").is_file() && out.join("render.json").is_file());
}

#[test]
fn bad_mechanics_keys_are_one_line_errors() {
    for (set, key) in [
        ("body.young_modulus=0", "body.young_modulus"),
        ("body.mechanics=\"rubber\"", "body.mechanics"),
        ("proprioception.gain=0.1", "proprioception.gain"),
    ] {
        let o = run(&["simulate", "-o", "/nonexistent/never", "--set", set]);
        assert!(!o.status.success());
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(err.contains(key), "{set}: {err}");
    }
}

/// `export wcon`, which once refused an elastic body, writes the crawling worm
/// (tests/it/closed_loop_everywhere.rs reads it back).
#[test]
fn export_wcon_writes_the_elastic_body() {
    let dir = tempfile::tempdir().unwrap();
    let wcon = dir.path().join("w.wcon");
    let o = run(&[
        "export",
        "wcon",
        "--set",
        ELASTIC,
        "--set",
        "simulation.t_end=100",
        "--set",
        "simulation.samples=1001",
        "--out",
        wcon.to_str().unwrap(),
    ]);
    ok(&o);
    let text = std::fs::read_to_string(&wcon).unwrap();
    assert!(text.contains("elastic"), "{}", &text[..text.len().min(400)]);
}

//! The crawling worm everywhere: every command that runs a model runs an elastic one through the
//! one owner (`undulate_body::simulate`), and what it writes is the body that crawled. The WCON
//! export of a crawling run read back by `analyze --recording` gives the run's own speed,
//! frequency and wavelength.

use crate::support::run;
use std::path::Path;
use std::process::Output;

fn ok(o: &Output, what: &str) {
    assert!(
        o.status.success(),
        "{what}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

const SHORT: [&str; 6] = [
    "--set",
    "body.mechanics=\"elastic\"",
    "--set",
    "simulation.t_end=120",
    "--set",
    "simulation.samples=1201",
];

fn with<'a>(head: &[&'a str], tail: &[&'a str]) -> Vec<&'a str> {
    head.iter()
        .chain(SHORT.iter())
        .chain(tail)
        .copied()
        .collect()
}

fn json(o: &Output) -> serde_json::Value {
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn analyze_reports_the_closed_loops_exponent_and_locomotion() {
    let o = run(&with(&["analyze", "--json", "--lyapunov-time", "40"], &[]));
    ok(&o, "analyze");
    let r = json(&o);
    let l = &r["lyapunov"];
    assert_eq!(
        l["method"], "benettin (closed loop, finite-difference tangents)",
        "{l}"
    );
    let per_unit = l["exponents"][0].as_f64().unwrap();
    let per_second = l["per_second"][0].as_f64().unwrap();
    let s = r["seconds_per_time_unit"].as_f64().unwrap();
    assert!(per_unit.is_finite());
    assert!((per_second - per_unit / s).abs() <= 1e-12 * per_unit.abs().max(1.0));
    assert!(r["locomotion"]["speed_mm_per_s"].as_f64().is_some(), "{r}");
    assert!(r["body_wave"].is_object(), "{r}");
}

#[test]
fn render_draws_the_body_that_crawled() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let o = run(&with(
        &["render", "-o", out.to_str().unwrap()],
        &["--no-mp4", "--frame-step", "4", "--track-figure"],
    ));
    ok(&o, "render");
    for f in ["dashboard.png", "worm.gif", "track.png", "render.json"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    // No note that the posture drawn is the kinematic one: it is the crawling body's.
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("kinematic"), "{err}");
}

#[test]
fn diffraction_of_the_body_that_crawled_differs_from_the_kinematic_one() {
    let dir = tempfile::tempdir().unwrap();
    let run = |elastic: bool, name: &str| -> String {
        let out = dir.path().join(name);
        let mut args = vec![
            "diffraction",
            "-o",
            out.to_str().unwrap(),
            "--grid",
            "64",
            "--no-video",
            "--frame-step",
            "5",
        ];
        let set = if elastic {
            "body.mechanics=\"elastic\""
        } else {
            "body.mechanics=\"kinematic\""
        };
        args.extend(["--set", set]);
        args.extend(&SHORT[2..]);
        ok(&run(&args), name);
        std::fs::read_to_string(out.join("detectors.csv")).unwrap()
    };
    let (elastic, kinematic) = (run(true, "e"), run(false, "k"));
    assert_eq!(elastic.lines().count(), kinematic.lines().count());
    assert_ne!(elastic, kinematic);
}

/// `analyze --json`'s number at `path` (dotted) of a report.
fn num(v: &serde_json::Value, path: &str) -> f64 {
    path.split('.')
        .fold(v, |v, k| &v[k])
        .as_f64()
        .unwrap_or_else(|| panic!("{path}: {v}"))
}

fn within(what: &str, got: f64, want: f64, rel: f64) {
    let e = (got - want).abs() / want.abs();
    println!(
        "{what}: recording {got:.6}, run {want:.6} ({:.2}%)",
        100.0 * e
    );
    assert!(
        e <= rel,
        "{what}: recording {got}, run {want} ({e:.4} > {rel})"
    );
}

#[test]
fn the_wcon_of_a_crawling_run_gives_back_its_speed_frequency_and_wavelength() {
    let dir = tempfile::tempdir().unwrap();
    let model: Vec<&str> = vec![
        "--set",
        "body.mechanics=\"elastic\"",
        "--set",
        "environment.medium=1",
        "--set",
        "coupling.gap=0.07",
        "--set",
        "simulation.t_end=800",
        "--set",
        "simulation.samples=8001",
    ];
    let mut args = vec!["analyze", "--json", "--lyapunov-time", "0"];
    args.extend(&model);
    let o = run(&args);
    ok(&o, "analyze");
    let r = json(&o);
    let window = &r["locomotion"]["window"];
    let (from, to) = (window[0].as_f64().unwrap(), window[1].as_f64().unwrap());
    let secs = r["seconds_per_time_unit"].as_f64().unwrap();
    let mm = num(&r, "locomotion.body_length_mm");
    let wcon = dir.path().join("crawl.wcon");
    let (from_s, to_s, secs_s, mm_s) = (
        from.to_string(),
        to.to_string(),
        secs.to_string(),
        mm.to_string(),
    );
    let mut args = vec![
        "export",
        "wcon",
        "-o",
        wcon.to_str().unwrap(),
        "--from",
        &from_s,
        "--to",
        &to_s,
        "--seconds-per-unit",
        &secs_s,
        "--mm-per-length",
        &mm_s,
        "--frame-step",
        "0.5",
    ];
    args.extend(&model);
    ok(&run(&args), "export wcon");
    let back = run(&["analyze", "--recording", wcon.to_str().unwrap(), "--json"]);
    ok(&back, "analyze --recording");
    let b = json(&back);
    within(
        "speed (mm/s)",
        num(&b, "speed_mm_per_s"),
        num(&r, "locomotion.speed_mm_per_s"),
        0.02,
    );
    within(
        "frequency (Hz)",
        num(&b, "frequency"),
        num(&r, "body_wave.frequency_hz"),
        0.02,
    );
    within(
        "wavelength (body lengths)",
        num(&b, "wavelength_body_lengths"),
        num(&r, "body_wave.wavelength_body_lengths"),
        0.02,
    );
    // The file says which body it holds.
    let text = std::fs::read_to_string(Path::new(&wcon)).unwrap();
    assert!(
        text.contains("\"body_mechanics\":\"elastic\"")
            || text.contains("\"body_mechanics\": \"elastic\"")
    );
}

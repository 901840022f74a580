//! `undulate analyze`, `undulate dynamics`, `undulate lyapunov` end to end.

use crate::support::run;
use serde_json::Value;

fn json(args: &[&str]) -> Value {
    let o = run(args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn analyze_default_model_against_reference() {
    // data/reference/README.md: head period 37.68544, antiphase 0.5000 (crossings for t >= 500,
    // which is the default window of the default 0..2000 run).
    let d = json(&[
        "analyze",
        "--json",
        "--set",
        "solver.rtol=1e-10",
        "--set",
        "solver.atol=1e-12",
        "--lyapunov-time",
        "500",
    ]);
    for key in [
        "program",
        "version",
        "model_source",
        "model_fingerprint",
        "period",
        "head_antiphase",
        "pairs",
        "all_locked",
        "wavelength_body_lengths",
        "amplitude_profile",
        "lyapunov_max",
        "eigenworm_variance_4",
    ] {
        assert!(d.get(key).is_some(), "missing {key}");
    }
    assert_eq!(d["program"], "undulate");
    assert_eq!(d["window"][0].as_f64().unwrap(), 500.0);
    let period = d["period"].as_f64().unwrap();
    assert!((period - 37.68544).abs() < 5e-5, "{period}");
    assert!((d["head_antiphase"].as_f64().unwrap() - 0.5).abs() < 5e-5);
    let pairs = d["pairs"].as_array().unwrap();
    assert_eq!(pairs.len(), 12);
    for p in pairs {
        for key in ["firing_ratio", "locked", "lag", "lag_fraction"] {
            assert!(p.get(key).is_some(), "pair missing {key}");
        }
    }
    // The paper's chain skips beats from pair 2 on: reported, not averaged away.
    assert_eq!(d["all_locked"], false);
    assert!(d["wavelength_body_lengths"].is_null());
    assert_eq!(pairs[1]["locked"], true);
    assert_eq!(pairs[2]["locked"], false);
    // "Too regular": the largest exponent is zero within its error.
    let l = d["lyapunov_max"].as_f64().unwrap();
    let se = d["lyapunov"]["std_error"][0].as_f64().unwrap();
    assert!(l.abs() < 0.02 && l.abs() < 4.0 * se + 0.005, "{l} +- {se}");
    let ev = d["eigenworm_variance_4"].as_f64().unwrap();
    assert!(ev > 0.5 && ev <= 1.0, "{ev}");
    assert_eq!(d["amplitude_profile"].as_array().unwrap().len(), 12);
    assert!(
        d["comparison"]
            .as_array()
            .unwrap()
            .iter()
            .all(|r| r["sources"].as_str().is_some_and(|s| !s.is_empty()))
    );
}

#[test]
fn analyze_locked_chain_and_table() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("a.json");
    let o = run(&[
        "analyze",
        "--set",
        "coupling.gap=0.07",
        "--set",
        "simulation.t_end=1000",
        "--set",
        "simulation.samples=10001",
        "--lyapunov-time",
        "0",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(
        text.contains("head period") && text.contains("real worms") && text.contains("Fang-Yen"),
        "{text}"
    );
    let d: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(d["all_locked"], true);
    assert_eq!(d["wave_direction"], "head_to_tail");
    let wl = d["wavelength_body_lengths"].as_f64().unwrap();
    assert!(wl > 0.3 && wl < 2.0, "{wl}");
    assert!(d["lyapunov_max"].is_null());
}

#[test]
fn dynamics_both_models() {
    let fhn = json(&["dynamics", "--json", "--tol", "1e-5"]);
    let h = fhn["hopf_alpha"].as_f64().unwrap();
    assert!((h - 0.434975).abs() < 1e-6, "{h}");
    assert_eq!(fhn["hopf_type"], "subcritical");
    let b = fhn["oscillation_boundary_alpha"].as_f64().unwrap();
    assert!(b > h && b < 0.4667, "{b}");
    let keener = json(&["dynamics", "--model", "keener", "--json", "--tol", "1e-6"]);
    let b = keener["oscillation_boundary_alpha"].as_f64().unwrap();
    assert!((b - (1.0 - 2.0 * 0.8 / 3.0)).abs() < 2e-6, "{b}");
    assert_eq!(keener["hopf_type"], "nonsmooth");
    assert_eq!(keener["program"], "undulate");
    let o = run(&["dynamics", "--class", "nope"]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--class nope") && err.lines().count() == 1,
        "{err}"
    );
}

#[test]
fn lyapunov_of_a_csv_series_and_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.csv");
    // The logistic map at r = 4: lambda = ln 2 per step.
    let mut x = 0.1234f64;
    let mut text = String::from("t,intensity\n");
    for i in 0..3000 {
        text.push_str(&format!("{},{x}\n", i as f64 * 0.5));
        x = 4.0 * x * (1.0 - x);
    }
    std::fs::write(&path, text).unwrap();
    let p = path.to_str().unwrap();
    let d = json(&[
        "lyapunov",
        "--series",
        p,
        "--column",
        "intensity",
        "--dt",
        "1",
        "--emb-dim",
        "2",
        "--lag",
        "1",
        "--min-tsep",
        "10",
        "--trajectory-len",
        "6",
        "--json",
    ]);
    let l = d["lyapunov_max"].as_f64().unwrap();
    assert!((l - 2f64.ln()).abs() < 0.1, "{l}");
    assert_eq!(d["program"], "undulate");
    // dt from the t column: per time unit = per sample / 0.5.
    let d2 = json(&[
        "lyapunov",
        "--series",
        p,
        "--column",
        "intensity",
        "--emb-dim",
        "2",
        "--lag",
        "1",
        "--min-tsep",
        "10",
        "--trajectory-len",
        "6",
        "--json",
    ]);
    assert!((d2["lyapunov_max"].as_f64().unwrap() - 2.0 * l).abs() < 1e-12);
    let o = run(&["lyapunov", "--series", p, "--column", "nope", "--dt", "1"]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("no column \"nope\"") && err.lines().count() == 1,
        "{err}"
    );
    std::fs::write(&path, "t,x\n0,1\n1,zz\n").unwrap();
    let o = run(&["lyapunov", "--series", p, "--column", "x"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains(":3:") && err.contains("zz"),
        "{err}"
    );
}

#[test]
fn lyapunov_reads_wcon() {
    let dir = tempfile::tempdir().unwrap();
    let wcon = dir.path().join("worm.wcon");
    let o = run(&[
        "export",
        "wcon",
        "-o",
        wcon.to_str().unwrap(),
        "--set",
        "simulation.t_end=600",
        "--set",
        "simulation.samples=6001",
        "--frame-step",
        "0.5",
        "--from",
        "100",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let p = wcon.to_str().unwrap();
    for column in ["a2", "angle[10]", "y[48]"] {
        let d = json(&[
            "lyapunov",
            "--series",
            p,
            "--column",
            column,
            "--emb-dim",
            "4",
            "--lag",
            "4",
            "--json",
        ]);
        let l = d["lyapunov_max"].as_f64().unwrap();
        // dt comes from the WCON times (seconds: 0.5 units x 0.05 s).
        assert!(
            (d["dt"].as_f64().unwrap() - 0.025).abs() < 1e-9,
            "{}",
            d["dt"]
        );
        assert!(l.is_finite(), "{column}: {l}");
    }
    let o = run(&["lyapunov", "--series", p, "--column", "z[3]"]);
    assert!(
        !o.status.success()
            && String::from_utf8_lossy(&o.stderr).contains("use x[i], y[i], angle[i] or a1..a6")
    );
}

/// The Morris-Lecar demo (examples/morris_lecar.toml, docs/model.md) carries a travelling wave:
/// its head pair oscillates in antiphase near the isolated neuron's 85.29 ms (inhibition slows it
/// a little) and every body pair follows 1:1, later down the body.
#[test]
fn the_morris_lecar_example_carries_a_locked_travelling_wave() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/morris_lecar.toml"
    );
    let d = json(&["analyze", "--json", path, "--lyapunov-time", "0"]);
    let period = d["period"].as_f64().unwrap();
    assert!(period > 80.0 && period < 90.0, "period {period} ms");
    assert!((d["head_antiphase"].as_f64().unwrap() - 0.5).abs() < 0.01);
    assert_eq!(d["all_locked"], true, "{}", d["pairs"]);
    let pairs = d["pairs"].as_array().unwrap();
    assert_eq!(pairs.len(), 12);
    let lags: Vec<f64> = pairs.iter().map(|p| p["lag"].as_f64().unwrap()).collect();
    assert!(
        lags.windows(2).all(|w| w[1] > w[0]),
        "each pair fires after the one before: {lags:?}"
    );
    assert_eq!(d["wave_direction"], "head_to_tail");
    let wl = d["wavelength_body_lengths"].as_f64().unwrap();
    assert!(wl > 0.3 && wl < 2.0, "wavelength {wl}");
}

/// `undulate dynamics` is about the FitzHugh-Nagumo form's alpha and f: a Morris-Lecar class is
/// refused with one line, not analysed as if it had them.
#[test]
fn dynamics_refuses_a_morris_lecar_class() {
    let o = run(&["dynamics", "--set", "neurons.body.model=morris_lecar"]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("morris_lecar") && err.trim().lines().count() == 1,
        "{err}"
    );
}

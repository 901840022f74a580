//! `undulate simulate` and `undulate model` end to end.

use crate::external;
use crate::support::run;
use std::path::Path;
use std::process::Command;

fn short() -> Vec<&'static str> {
    vec![
        "--set",
        "simulation.t_end=200",
        "--set",
        "simulation.samples=2001",
    ]
}

#[test]
fn simulate_writes_csv_and_run_json() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let mut args = vec!["simulate", "--out", out.to_str().unwrap()];
    args.extend(short());
    let o = run(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    assert!(header.starts_with("t,V0_v,V0_w,D0_v,D0_w,V1_v,"));
    assert_eq!(header.split(',').count(), 1 + 48);
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 2001);
    assert!(rows[0].starts_with("0,1,-0.49,1,-0.51,"));
    assert!(rows[2000].starts_with("200,"));
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(run["program"], "undulate");
    assert_eq!(run["version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(run["model"]["network"]["pairs"], 12);
    assert_eq!(run["model"]["simulation"]["t_end"], 200.0);
    assert!(run["wall_s"].as_f64().unwrap() > 0.0);
    for k in ["steps", "rejected_steps", "rhs_evaluations"] {
        assert!(run["solver"][k].as_u64().is_some(), "solver.{k}");
    }
    assert!(run["solver"]["rhs_evaluations"].as_u64().unwrap() > 100);
    // The default method is explicit: it evaluates no Jacobian, and says so.
    assert_eq!(run["solver"]["jacobian_evaluations"].as_u64(), Some(0));
    // The recorded TOML reproduces the model exactly.
    let again: toml::Table = toml::from_str(run["model_toml"].as_str().unwrap()).unwrap();
    assert_eq!(again["simulation"]["t_end"].as_float(), Some(200.0));
    // No temporary files are left behind.
    let names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert_eq!(names.len(), 2, "{names:?}");
}

#[test]
fn same_model_gives_bit_identical_output() {
    let dir = tempfile::tempdir().unwrap();
    let mut texts = Vec::new();
    for name in ["a", "b"] {
        let out = dir.path().join(name);
        let mut args = vec!["simulate", "--out", out.to_str().unwrap()];
        args.extend(short());
        assert!(run(&args).status.success());
        texts.push(std::fs::read(out.join("trajectory.csv")).unwrap());
    }
    assert_eq!(texts[0], texts[1]);
}

#[test]
fn npz_output_is_readable() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("npz");
    let mut args = vec![
        "simulate",
        "--format",
        "npz",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend(short());
    assert!(run(&args).status.success());
    let path = out.join("trajectory.npz");
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(&bytes[..2], b"PK", "a zip archive");
    let script = format!(
        "import numpy as np\nd = np.load({:?})\nassert d['t'].shape == (2001,)\nassert d['states'].shape == (2001, 48)\nassert list(d['columns'][:3]) == ['V0_v', 'V0_w', 'D0_v']\nassert d['states'][0, 0] == 1.0 and d['t'][-1] == 200.0\nprint('ok')",
        path.display().to_string()
    );
    match Command::new("python3").args(["-c", &script]).output() {
        Ok(o) if o.status.success() => assert_eq!(String::from_utf8_lossy(&o.stdout).trim(), "ok"),
        Ok(o)
            if String::from_utf8_lossy(&o.stderr).contains("No module named 'numpy'")
                && !external::required() =>
        {
            eprintln!("skipped: numpy is not installed")
        }
        Ok(o) => panic!(
            "numpy could not read the npz: {}",
            String::from_utf8_lossy(&o.stderr)
        ),
        Err(e) if !external::required() => {
            eprintln!("skipped: no python3 ({e})")
        }
        Err(e) => panic!("python3 is required: {e}"),
    }
}

fn assert_fails_cleanly(args: &[&str], out: &Path, want: &str) {
    let o = run(args);
    assert!(!o.status.success(), "should fail: {args:?}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.lines().count(), 1, "one line: {err}");
    assert!(err.contains(want), "{err} should contain {want}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        !out.join("trajectory.csv").exists(),
        "no output after a failure"
    );
}

#[test]
fn bad_input_fails_with_one_line_and_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("never");
    let o = out.to_str().unwrap();
    assert_fails_cleanly(
        &["simulate", "--out", o, "--set", "coupling.gpa=0.1"],
        &out,
        "unknown key `coupling.gpa` (did you mean `coupling.gap`?)",
    );
    assert_fails_cleanly(
        &["simulate", "--out", o, "--set", "simulation.samples=1"],
        &out,
        "simulation.samples = 1: must be at least 2",
    );
    assert_fails_cleanly(
        &["simulate", "/nonexistent.toml", "--out", o],
        &out,
        "cannot read model file /nonexistent.toml",
    );
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "[coupling]\ngap = \"strong\"\n").unwrap();
    assert_fails_cleanly(
        &["simulate", bad.to_str().unwrap(), "--out", o],
        &out,
        "bad.toml:2: coupling.gap = \"strong\": invalid type",
    );
    assert_fails_cleanly(
        &["model", "check", bad.to_str().unwrap()],
        &out,
        "bad.toml:2",
    );
}

#[test]
fn a_diverging_state_is_reported_with_time_and_neuron() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("blowup.toml");
    // A linear-outside (Keener) neuron with plain anti-diffusive self-excitation grows without bound.
    std::fs::write(
        &model,
        "[simulation]\nt_end = 400.0\nsamples = 401\n[network]\ntopology = \"custom\"\n[[network.neurons]]\nname = \"A\"\nclass = \"lin\"\n[[network.neurons]]\nname = \"B\"\nclass = \"lin\"\n[[network.edges]]\nfrom = \"B\"\nto = \"A\"\nD = -5.0\nrectified = false\n[neurons.lin]\nmodel = \"keener\"\n[initial]\nA = [3.0, 0.0]\n",
    )
    .unwrap();
    let out = dir.path().join("o");
    let o = run(&[
        "simulate",
        model.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("became non-finite at t = 1") && err.contains("A (v)"),
        "{err}"
    );
    assert!(!out.join("trajectory.csv").exists());
}

#[test]
fn model_show_is_a_valid_commented_model() {
    let o = run(&["model", "show", "--set", "network.pairs=4"]);
    assert!(o.status.success());
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(text.contains("# Dorsal/ventral pairs in the chain"));
    assert!(text.contains("pairs = 4"));
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("shown.toml");
    std::fs::write(&file, &text).unwrap();
    let c = run(&["model", "check", file.to_str().unwrap()]);
    assert!(c.status.success(), "{}", String::from_utf8_lossy(&c.stderr));
    assert!(String::from_utf8_lossy(&c.stdout).contains("ok (8 neurons"));
}

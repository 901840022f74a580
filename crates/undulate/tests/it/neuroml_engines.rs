//! `undulate export neuroml` in the NeuroML tool chain: the written network validates against
//! libNeuroML's NeuroML 2 schema; jNeuroML (jLEMS, RK4) and NEURON (CVODE, through `pynml
//! -neuron -run`) run the default model with undulate's period and per-pair lags within 1%
//! (compared on the times of threshold crossings, not on samples); `jnml -xpp` converts a
//! single neuron that Debian's xppaut runs; `model import` reads the export back bit for bit.
//! The tool-driven tests skip (with a note) when the tools are absent, unless
//! UNDULATE_REQUIRE_EXTERNAL=1 (`.ci/run` installs them: default-jre-headless, xppaut, and
//! pyneuroml and neuron from PyPI).

use crate::external;
use crate::support::undulate;
use std::path::{Path, PathBuf};
use std::process::Command;
use undulate_core::model::Model;

/// Whether `cmd args` runs; else skips with a note (or fails when the tools are required).
fn have(what: &str, cmd: &str, args: &[&str]) -> bool {
    let ok = Command::new(cmd)
        .args(args)
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        external::missing(what, &format!("`{cmd} {}` failed", args.join(" ")));
    }
    ok
}

fn export(dir: &Path, args: &[&str]) {
    let out = undulate()
        .args(["export", "neuroml"])
        .args(args)
        .arg("--out")
        .arg(dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn run_in(dir: &Path, cmd: &str, args: &[&str], env: &[(&str, &str)]) -> String {
    let mut c = Command::new(cmd);
    c.args(args).current_dir(dir);
    for (k, v) in env {
        c.env(k, v);
    }
    let out = c.output().unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "{cmd} {}: {text}", args.join(" "));
    text
}

/// Rows of a whitespace-separated table of numbers.
fn read_table(path: &Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split_whitespace().map(|x| x.parse().unwrap()).collect())
        .collect()
}

/// Upward crossings of v = 0 (with undulate's detector) after `t_min`.
fn firings(t: &[f64], v: &[f64], t_min: f64) -> Vec<f64> {
    undulate_analysis::wave::crossings(t, v, None, 0.0, 0.5, t_min)
}

/// The period of `V0` and, for each body pair k, the mean delay from a crossing of `V(k-1)` to
/// the next crossing of `Vk`: all from event times.
fn period_and_lags(t: &[f64], columns: &[Vec<f64>], pairs: usize, t_min: f64) -> (f64, Vec<f64>) {
    let fire: Vec<Vec<f64>> = columns.iter().map(|v| firings(t, v, t_min)).collect();
    let v0 = &fire[0];
    assert!(v0.len() >= 4, "too few cycles: {v0:?}");
    let period = (v0[v0.len() - 1] - v0[0]) / (v0.len() - 1) as f64;
    let mut lags = Vec::new();
    for k in 1..pairs {
        let (up, down) = (&fire[2 * (k - 1)], &fire[2 * k]);
        let mut sum = 0.0;
        let mut n = 0;
        for &c in up {
            if let Some(&d) = down.iter().find(|&&d| d >= c)
                && d - c < period
            {
                sum += d - c;
                n += 1;
            }
        }
        assert!(n >= 3, "pair {k}: too few matched crossings");
        lags.push(sum / n as f64);
    }
    (period, lags)
}

/// undulate's own period and lags for the default model.
fn reference(t_min: f64) -> (f64, Vec<f64>) {
    let model = Model::paper();
    let run = undulate_core::simulate(&model).unwrap();
    let tr = &run.trajectory;
    let cols: Vec<Vec<f64>> = (0..tr.names.len()).map(|k| tr.v(k).to_vec()).collect();
    period_and_lags(&tr.t, &cols, model.network.pairs, t_min)
}

/// An engine's `.dat` (time in s, potentials in V) as model units.
fn engine_columns(path: &Path) -> (Vec<f64>, Vec<Vec<f64>>) {
    let rows = read_table(path);
    let n = rows[0].len() - 1;
    let t = rows.iter().map(|r| r[0] * 1e3).collect();
    let cols = (0..n)
        .map(|k| rows.iter().map(|r| r[k + 1] * 1e3).collect())
        .collect();
    (t, cols)
}

fn compare(engine: &str, got: (f64, Vec<f64>), want: &(f64, Vec<f64>)) {
    let rel = |a: f64, b: f64| ((a - b) / b).abs();
    println!("{engine}: period {} (undulate {})", got.0, want.0);
    assert!(
        rel(got.0, want.0) < 0.01,
        "{engine}: period {} vs {}",
        got.0,
        want.0
    );
    for (k, (g, w)) in got.1.iter().zip(&want.1).enumerate() {
        println!("{engine}: lag {} -> {}: {g} (undulate {w})", k, k + 1);
        assert!(
            rel(*g, *w) < 0.01,
            "{engine}: lag of pair {}: {g} vs {w}",
            k + 1
        );
    }
}

/// NEURON's installation folder (for jNeuroML's NEURON_HOME): the Python prefix of the PyPI
/// wheel, whose bin/ has nrnivmodl.
fn neuron_home() -> Option<String> {
    let out = Command::new("python3")
        .args(["-c", "import neuron, sys; print(sys.prefix)"])
        .output()
        .ok()?;
    let prefix = String::from_utf8_lossy(&out.stdout).trim().to_string();
    (out.status.success() && Path::new(&prefix).join("bin/nrnivmodl").exists()).then_some(prefix)
}

/// Transient left out of the comparisons (the wave settles within a few head periods).
const T_MIN: f64 = 500.0;

fn custom_model(dir: &Path) -> PathBuf {
    let path = dir.join("custom.toml");
    std::fs::write(
        &path,
        "[network]\ntopology = \"custom\"\n\n[[network.neurons]]\nname = \"A\"\nclass = \"osc\"\n\n\
         [[network.neurons]]\nname = \"B\"\ndrive = 0.02\n\n[[network.edges]]\nfrom = \"A\"\nto = \"B\"\nD = 0.08\n\n\
         [[network.edges]]\nfrom = \"B\"\nto = \"A\"\nD = -0.1\nrectified = false\n\n\
         [neurons.osc]\nalpha = 0.40\n\n[initial]\nA = [1.0, 0.0]\n",
    )
    .unwrap();
    path
}

#[test]
fn every_exported_example_validates_against_the_neuroml_schema() {
    let check = "from neuroml.utils import validate_neuroml2";
    if !have(
        "libNeuroML (pip install pyneuroml)",
        "python3",
        &["-c", check],
    ) {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let custom = custom_model(dir.path());
    let cases: [(&str, Vec<&str>); 3] = [
        ("paper", vec![]),
        ("custom", vec![custom.to_str().unwrap()]),
        (
            "keener",
            vec![
                "--name",
                "keener",
                "--set",
                "neurons.head.model=keener",
                "--set",
                "neurons.body.model=keener",
                "--set",
                "coupling.body_inhibition=-0.05",
            ],
        ),
    ];
    for (name, args) in cases {
        let out = dir.path().join(name);
        export(&out, &args);
        let nml = out.join(format!("{name}.net.nml"));
        let text = run_in(
            &out,
            "python3",
            &[
                "-c",
                "import sys\nfrom neuroml.utils import validate_neuroml2\nvalidate_neuroml2(sys.argv[1])\nprint('valid')",
                nml.to_str().unwrap(),
            ],
            &[],
        );
        assert!(text.contains("valid"), "{name}: {text}");
    }
}

#[test]
fn jneuroml_runs_the_default_model_with_undulates_period_and_lags() {
    if !have(
        "jNeuroML (pip install pyneuroml; apt-get install default-jre-headless)",
        "jnml",
        &["-v"],
    ) {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // jLEMS's RK4 converges at first order in the step on this network (halving the step
    // halves the error of the lags, as if each cell saw the others' potentials from the start
    // of the step): the lag of pair 2 is 4% short at step 0.01, 1.5% at 0.005 and 0.7% at
    // 0.0025, the step used here (800 000 steps, about a minute, a 270 MB .dat).
    export(dir.path(), &["--step", "0.0025"]);
    run_in(dir.path(), "jnml", &["LEMS_paper.xml", "-nogui"], &[]);
    let (t, cols) = engine_columns(&dir.path().join("paper.v.dat"));
    let got = period_and_lags(&t, &cols, 12, T_MIN);
    compare("jLEMS (RK4, step 0.0025)", got, &reference(T_MIN));
}

#[test]
fn neuron_runs_the_default_model_with_undulates_period_and_lags() {
    if !have("jNeuroML (pip install pyneuroml)", "jnml", &["-v"]) {
        return;
    }
    let Some(home) = neuron_home() else {
        external::missing("NEURON", "pip install neuron");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    export(dir.path(), &[]);
    run_in(
        dir.path(),
        "pynml",
        &["LEMS_paper.xml", "-neuron", "-run", "-nogui"],
        &[("NEURON_HOME", &home)],
    );
    let (t, cols) = engine_columns(&dir.path().join("paper.v.dat"));
    let got = period_and_lags(&t, &cols, 12, T_MIN);
    compare("NEURON (CVODE, rtol 1e-6)", got, &reference(T_MIN));
}

#[test]
fn xppaut_runs_the_ode_file_jneuroml_converts() {
    if !have("jNeuroML (pip install pyneuroml)", "jnml", &["-v"])
        || !have("xppaut (apt-get install xppaut)", "which", &["xppaut"])
    {
        return;
    }
    // jNeuroML's XPP writer takes one population and no analog connections: a single neuron
    // with alpha below its Hopf point (0.435 for epsilon 0.08, gamma 0.8), which oscillates on
    // its own.
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("head.toml");
    std::fs::write(
        &model,
        "[network]\ntopology = \"custom\"\n\n[[network.neurons]]\nname = \"A\"\nclass = \"osc\"\n\n\
         [neurons.osc]\nalpha = 0.3\n\n[initial]\nA = [1.0, -0.49]\n\n\
         [simulation]\nt_end = 1000.0\nsamples = 20001\n",
    )
    .unwrap();
    export(dir.path(), &[model.to_str().unwrap()]);
    run_in(dir.path(), "jnml", &["LEMS_head.xml", "-xpp"], &[]);
    run_in(dir.path(), "xppaut", &["LEMS_head.ode", "-silent"], &[]);
    let rows = read_table(&dir.path().join("output.dat"));
    let t: Vec<f64> = rows.iter().map(|r| r[0] * 1e3).collect();
    let v: Vec<f64> = rows.iter().map(|r| r[1] * 1e3).collect();
    let xpp = firings(&t, &v, 200.0);
    assert!(xpp.len() >= 5, "xppaut: too few cycles: {xpp:?}");
    let none: &[&str] = &[];
    let m = Model::load(Some(&model), none).unwrap();
    let run = undulate_core::simulate(&m).unwrap();
    let ours = firings(&run.trajectory.t, run.trajectory.v(0), 200.0);
    let period = |f: &[f64]| (f[f.len() - 1] - f[0]) / (f.len() - 1) as f64;
    let (p, q) = (period(&xpp), period(&ours));
    println!("xppaut: period {p} (undulate {q})");
    assert!(((p - q) / q).abs() < 0.01, "xppaut period {p} vs {q}");
}

#[test]
fn model_import_reads_the_export_back_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    export(
        dir.path(),
        &[
            "--set",
            "simulation.t_end=300",
            "--set",
            "simulation.samples=3001",
        ],
    );
    let toml = dir.path().join("back.toml");
    let out = undulate()
        .args(["model", "import"])
        .arg(dir.path().join("paper.net.nml"))
        .arg("--out")
        .arg(&toml)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Without --out: the same text on stdout.
    let shown = undulate()
        .args(["model", "import"])
        .arg(dir.path().join("paper.net.nml"))
        .output()
        .unwrap();
    assert_eq!(shown.stdout, std::fs::read(&toml).unwrap());
    let none: &[&str] = &[];
    let original = Model::from_toml_str(
        "",
        "x",
        &["simulation.t_end=300", "simulation.samples=3001"],
    )
    .unwrap();
    let back = Model::load(Some(&toml), none).unwrap();
    let a = undulate_core::simulate(&original).unwrap();
    let b = undulate_core::simulate(&back).unwrap();
    for k in 0..24 {
        let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(
            bits(a.trajectory.v(k)),
            bits(b.trajectory.v(k)),
            "neuron {k}"
        );
        assert_eq!(
            bits(a.trajectory.w(k)),
            bits(b.trajectory.w(k)),
            "neuron {k}"
        );
    }
}

#[test]
fn refusals_name_the_key_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = undulate()
        .args([
            "export",
            "neuroml",
            "--set",
            "body.mechanics=elastic",
            "--out",
        ])
        .arg(dir.path().join("x"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.starts_with("error: body.mechanics = \"elastic\": cannot be exported to NeuroML"),
        "{err}"
    );
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(!dir.path().join("x").exists());
    // A step out of range is clap's error (exit status 2), before anything is read.
    let out = undulate()
        .args(["export", "neuroml", "--step", "0", "--out"])
        .arg(dir.path().join("y"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--step"));
    assert!(!dir.path().join("y").exists());
    let out = undulate()
        .args(["model", "import"])
        .arg(dir.path().join("missing.net.nml"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing.net.nml"));
}

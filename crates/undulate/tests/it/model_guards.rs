//! The model's and the command line's guards, one class of input each: short runs on the
//! default grid, `--set` values TOML would read otherwise, quoted keys, special files,
//! tolerances below double precision, keys named in every range error.

use crate::support::undulate;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Runs to completion within `limit` (generous: the machine may be loaded), else kills it and
/// fails; returns (success, stdout, stderr).
fn run_within(args: &[&str], limit: Duration) -> (bool, String, String) {
    let mut child = undulate()
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > limit {
            child.kill().unwrap();
            child.wait().unwrap();
            panic!("still running after {limit:?}: undulate {}", args.join(" "));
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let out = child.wait_with_output().unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

const LIMIT: Duration = Duration::from_secs(60);

/// An empty model file (the embedded default), written once.
static EMPTY: std::sync::LazyLock<String> = std::sync::LazyLock::new(|| {
    let p = std::env::temp_dir().join(format!("undulate-empty-{}.toml", std::process::id()));
    std::fs::write(&p, "").unwrap();
    p.display().to_string()
});

#[test]
fn short_runs_on_the_default_grid_cost_what_their_length_costs() {
    // 20001 samples over 1 (and 0.1) time units: the muscle filter's kernel is 16x (160x) the
    // series; it is folded onto the series, not convolved at its own width.
    let dir = tempfile::tempdir().unwrap();
    let (ok, _, err) = run_within(
        &[
            "analyze",
            "--set",
            "simulation.t_end=1",
            "--lyapunov-time",
            "0",
            "--json",
        ],
        LIMIT,
    );
    assert!(ok, "{err}");
    let wcon = dir.path().join("w.wcon");
    let (ok, _, err) = run_within(
        &[
            "export",
            "wcon",
            "--set",
            "simulation.t_end=0.1",
            "--frame-step",
            "0.01",
            "-o",
            wcon.to_str().unwrap(),
        ],
        LIMIT,
    );
    assert!(ok, "{err}");
}

#[test]
fn filters_past_their_reach_are_refused_at_load_time() {
    for (set, what) in [
        ("muscles.sigma=1e9", "muscles.sigma = 1e9"),
        ("muscles.sigma=1e20", "muscles.sigma = 1e20"),
        ("muscles.truncate=1e20", "muscles.truncate = 1e20"),
    ] {
        for cmd in [&["model", "check", EMPTY.as_str()][..], &["analyze"][..]] {
            let mut args = cmd.to_vec();
            args.extend(["--set", set]);
            let (ok, _, err) = run_within(&args, LIMIT);
            assert!(
                !ok && err.contains(what) && !err.contains("panicked"),
                "{args:?}: {err}"
            );
            assert_eq!(err.trim().lines().count(), 1, "{err}");
        }
    }
}

#[test]
fn set_values_toml_would_read_otherwise_are_refused_and_quoted_keys_accepted() {
    for set in [
        "coupling.gap=0x10",
        "network.pairs=1_000",
        "coupling.gap=0.06\nsimulation.t_end=7",
    ] {
        let (ok, _, err) = run_within(&["model", "check", EMPTY.as_str(), "--set", set], LIMIT);
        assert!(!ok, "{set:?} accepted");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(
            err.contains("--set coupling.gap") || err.contains("--set network.pairs"),
            "{err}"
        );
    }
    for set in ["\"coupling.gap\"=0.06", "coupling.\"gap\"=0.06"] {
        let (ok, out, err) = run_within(&["model", "check", EMPTY.as_str(), "--set", set], LIMIT);
        assert!(ok, "{set}: {err}");
        assert!(out.contains(": ok"), "{out}");
    }
}

#[test]
fn special_files_are_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("model.fifo");
    let mut paths = vec!["/dev/zero".to_string()];
    if Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .is_ok_and(|s| s.success())
    {
        paths.push(fifo.display().to_string());
    } else {
        eprintln!("SKIPPED the FIFO: mkfifo is not available");
    }
    for p in &paths {
        let (ok, _, err) = run_within(&["model", "check", p], Duration::from_secs(20));
        assert!(!ok && err.contains("not a regular file"), "{p}: {err}");
    }
    // Every other input a command reads goes through the same check: a recording, a series, a
    // sweep or fit spec, an oscilloscope capture, a NeuroML document.
    let fifo_as = |ext: &str| {
        let p = dir.path().join(format!("input.{ext}"));
        let made = Command::new("mkfifo").arg(&p).status();
        made.is_ok_and(|s| s.success())
            .then(|| p.display().to_string())
    };
    let (wcon, zip, csv, toml, nml) = (
        fifo_as("wcon"),
        fifo_as("zip"),
        fifo_as("csv"),
        fifo_as("toml"),
        fifo_as("net.nml"),
    );
    let (Some(wcon), Some(zip), Some(csv), Some(toml), Some(nml)) = (wcon, zip, csv, toml, nml)
    else {
        eprintln!("SKIPPED the other inputs: mkfifo is not available");
        return;
    };
    let cases: Vec<Vec<&str>> = vec![
        vec!["analyze", "--recording", &wcon],
        vec!["analyze", "--recording", &zip],
        vec!["lyapunov", "--series", &csv, "--column", "x"],
        vec!["chaos", "--series", &csv, "--column", "x"],
        vec!["lyapunov", "--series", "/dev/zero", "--column", "x"],
        vec!["sweep", &toml],
        vec!["fit", &toml],
        vec!["model", "import", &nml],
    ];
    for case in &cases {
        let (ok, _, err) = run_within(case, Duration::from_secs(20));
        assert!(!ok && err.contains("not a regular file"), "{case:?}: {err}");
    }
}

#[test]
fn a_tolerance_below_double_precision_ends() {
    let (ok, _, err) = run_within(
        &["dynamics", "--tol", "1e-17", "--json"],
        Duration::from_secs(120),
    );
    assert!(ok, "{err}");
}

#[test]
fn range_errors_name_the_key() {
    for set in [
        "environment.c_normal=1e308",
        "environment.c_tangential=1e308",
        "neurons.body.alpha=1e308",
        "neurons.head.morris_lecar.g_k=1e20",
        "body.kappa=1e20",
        "body.young_modulus=1e20",
        "circuit.c1=5e-324",
    ] {
        let key = set.split('=').next().unwrap();
        // The head a Morris-Lecar class, so that its keys are read (the others do not mind).
        let (ok, _, err) = run_within(
            &[
                "model",
                "check",
                EMPTY.as_str(),
                "--set",
                "neurons.head.model=morris_lecar",
                "--set",
                set,
            ],
            LIMIT,
        );
        assert!(
            !ok && err.contains(&format!("{key} = ")) && err.contains("must be"),
            "{set}: {err}"
        );
    }
}

#[test]
fn stiff_elastic_bodies_are_refused_with_the_rate() {
    let (ok, _, err) = run_within(
        &[
            "model",
            "check",
            EMPTY.as_str(),
            "--set",
            "body.mechanics=elastic",
            "--set",
            "body.young_modulus=1e10",
        ],
        LIMIT,
    );
    assert!(!ok && err.contains("relaxes at"), "{err}");
}

#[test]
fn every_run_ends_within_its_wall_time_budget_and_says_where_it_got_to() {
    // A long network run, a long closed loop and a stiff Lyapunov estimate (a
    // Morris-Lecar head with the largest leak its range allows), each with a budget of 1 s: each
    // ends within seconds with the budget's key and the time it reached, and writes nothing.
    let dir = tempfile::tempdir().unwrap();
    let morris_lecar = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/morris_lecar.toml"
    );
    let cases: Vec<Vec<&str>> = vec![
        vec!["simulate", EMPTY.as_str(), "--set", "simulation.t_end=1e8"],
        vec![
            "simulate",
            EMPTY.as_str(),
            "--set",
            "body.mechanics=elastic",
            "--set",
            "simulation.t_end=1e7",
        ],
        vec![
            "analyze",
            morris_lecar,
            "--set",
            "neurons.head.morris_lecar.g_l=1000",
            "--json",
        ],
    ];
    for (i, case) in cases.iter().enumerate() {
        let out = dir.path().join(format!("out{i}"));
        let mut args = case.clone();
        args.extend(["--set", "solver.max_wall_seconds=1"]);
        let out_s = out.display().to_string();
        if case[0] == "simulate" {
            args.extend(["--set", "simulation.samples=1001", "-o", out_s.as_str()]);
        }
        let (ok, _, err) = run_within(&args, LIMIT);
        assert!(
            !ok && err.contains("wall-time budget of 1 s at t = ")
                && err.contains("solver.max_wall_seconds"),
            "{case:?}: {err}"
        );
        assert!(!out.join("run.json").exists(), "{case:?} wrote run.json");
    }
}

#[test]
fn a_wall_time_budget_out_of_range_is_refused_at_load_time() {
    for v in ["0", "-1", "1e10", "nan"] {
        let set = format!("solver.max_wall_seconds={v}");
        let (ok, _, err) = run_within(&["model", "check", EMPTY.as_str(), "--set", &set], LIMIT);
        assert!(!ok && err.contains("solver.max_wall_seconds"), "{v}: {err}");
    }
}

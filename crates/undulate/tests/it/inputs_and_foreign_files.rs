//! Inputs that must be refused with one line naming the file (series CSVs with a duplicated
//! column or a stray field, exactly repeating series, plots of word columns, merges into one of
//! their inputs, shards out of run order) and strings that must never become commands of the
//! programs that read undulate's files (ngspice netlists, XPPAUT `.ode` files, CSV comments).

use crate::support::{undulate, write};

/// Runs undulate; returns (success, stdout, stderr).
fn run(args: &[&str]) -> (bool, String, String) {
    let o = undulate().args(args).output().unwrap();
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// Fails with one line starting `error: ` that holds every `wants`.
fn one_line_error(args: &[&str], wants: &[&str]) -> String {
    let (ok, out, err) = run(args);
    assert!(!ok, "accepted: {args:?}\n{out}");
    let err = err.trim_end().to_string();
    assert_eq!(err.lines().count(), 1, "not one line: {err}");
    assert!(err.starts_with("error: "), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    for w in wants {
        assert!(err.contains(w), "{err:?} lacks {w:?}");
    }
    err
}

/// A noisy series that `lyapunov` accepts (the logistic map at r = 4).
fn logistic_csv(header: &str, extra: &str) -> String {
    let mut s = format!("{header}\n");
    let mut x = 0.3f64;
    for i in 0..2000 {
        x = 4.0 * x * (1.0 - x);
        s.push_str(&format!("{i},{x}{extra}\n"));
    }
    s
}

/// `text` with its line `i` (0-based) replaced.
fn with_line(text: &str, i: usize, line: &str) -> String {
    let mut lines: Vec<&str> = text.lines().collect();
    lines[i] = line;
    lines.join("\n") + "\n"
}

#[test]
fn series_csvs_with_a_duplicated_column_or_a_stray_field_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let good = write(dir.path(), "good.csv", &logistic_csv("t,x", ""));
    let (ok, _, err) = run(&[
        "lyapunov",
        "--series",
        good.to_str().unwrap(),
        "--column",
        "x",
    ]);
    assert!(ok, "{err}");
    for (name, text, wants) in [
        (
            "dup.csv",
            logistic_csv("t,x,x", ",1"),
            vec!["dup.csv:1", "\"x\"", "named twice"],
        ),
        (
            "dupt.csv",
            logistic_csv("t,x,t", ",1"),
            vec!["dupt.csv:1", "\"t\"", "named twice"],
        ),
        (
            "extra.csv",
            logistic_csv("t,x", ",7"),
            vec!["extra.csv:2", "3 fields", "header has 2"],
        ),
        (
            "nan.csv",
            with_line(&logistic_csv("t,x", ""), 6, "5,nan"),
            vec!["nan.csv:7", "not a finite number"],
        ),
    ] {
        let p = write(dir.path(), name, &text);
        one_line_error(
            &["lyapunov", "--series", p.to_str().unwrap(), "--column", "x"],
            &wants,
        );
    }
    // A short row is refused the same way.
    let mut short = logistic_csv("t,x,y", ",0");
    short = short.replacen(",0\n", "\n", 1);
    let p = write(dir.path(), "short.csv", &short);
    one_line_error(
        &["lyapunov", "--series", p.to_str().unwrap(), "--column", "x"],
        &["short.csv:2", "2 fields", "header has 3"],
    );
}

#[test]
fn an_exactly_repeating_series_gets_a_clear_error_not_nan() {
    let dir = tempfile::tempdir().unwrap();
    let mut s = String::from("t,x\n");
    for i in 0..3000 {
        let x = (std::f64::consts::TAU * (i % 25) as f64 / 25.0).sin();
        s.push_str(&format!("{i},{x}\n"));
    }
    let p = write(dir.path(), "periodic.csv", &s);
    let (ok, out, err) = run(&["lyapunov", "--series", p.to_str().unwrap(), "--column", "x"]);
    assert!(!out.contains("NaN"), "{out}");
    assert!(!ok, "accepted: {out}");
    let err = err.trim_end();
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("repeats exactly") || err.contains("repeated values"),
        "{err}"
    );
}

#[test]
fn netlist_strings_cannot_add_ngspice_commands() {
    let dir = tempfile::tempdir().unwrap();
    for bad in [
        "x.data\nshell touch pwned",
        "x.data\rshell touch pwned",
        "a b.data",
        "x;shell",
        "$HOME/x",
        "`id`.data",
        "",
    ] {
        let (ok, out, err) = run(&["circuit", "netlist", "--data", bad]);
        assert!(!ok, "{bad:?} accepted:\n{out}");
        assert!(!out.contains("shell"), "{out}");
        assert!(err.contains("--data"), "{err}");
    }
    // The default, and an ordinary path, go in as one word on the wrdata line.
    let (ok, out, err) = run(&["circuit", "netlist", "--data", "runs/out_1.data"]);
    assert!(ok, "{err}");
    assert!(
        out.lines()
            .any(|l| l.starts_with("wrdata runs/out_1.data v(")),
        "{out}"
    );
    // A model path with a line break stays inside the title comment.
    let sub = dir.path().join("evil\nshell touch pwned\n*");
    std::fs::create_dir_all(&sub).unwrap();
    let model = write(&sub, "m.toml", "");
    let (ok, out, err) = run(&["circuit", "netlist", model.to_str().unwrap()]);
    assert!(ok, "{err}");
    assert!(
        !out.lines().any(|l| l.trim_start().starts_with("shell")),
        "{out}"
    );
    assert!(out.lines().next().unwrap().starts_with("* "), "{out}");
    // And in the XPPAUT file.
    let ode = dir.path().join("m.ode");
    let (ok, _, err) = run(&[
        "export",
        "ode",
        model.to_str().unwrap(),
        "--out",
        ode.to_str().unwrap(),
    ]);
    if ok {
        let text = std::fs::read_to_string(&ode).unwrap();
        for l in text.lines() {
            assert!(!l.starts_with("shell"), "{l}");
        }
        assert!(text.lines().next().unwrap().starts_with('#'));
    } else {
        panic!("xpp failed: {err}");
    }
}

const SMALL_SWEEP: &str = "seed = 5\nbatch = 2\nset = [\"simulation.t_end=200\", \"simulation.samples=401\", \"network.pairs=4\"]\n[parameters]\n\"coupling.gap\" = [0.03, 0.05, 0.07, 0.09]\n";

fn sweep_ok(args: &[&str]) {
    let (ok, _, err) = run(&[&["sweep"], args].concat());
    assert!(ok, "sweep {args:?}: {err}");
}

#[test]
fn merges_refuse_their_own_input_and_write_run_order() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", SMALL_SWEEP);
    let shard = |k: usize, ext: &str| dir.path().join(format!("p{k}.{ext}"));
    for ext in ["parquet", "csv"] {
        for k in 1..=2 {
            sweep_ok(&[
                spec.to_str().unwrap(),
                "--quiet",
                "--shard",
                &format!("{k}/2"),
                "--out",
                shard(k, ext).to_str().unwrap(),
            ]);
        }
    }
    let p1 = shard(1, "parquet");
    let before = std::fs::read(&p1).unwrap();
    one_line_error(
        &[
            "sweep",
            "merge",
            p1.to_str().unwrap(),
            shard(2, "parquet").to_str().unwrap(),
            "--out",
            p1.to_str().unwrap(),
        ],
        &["p1.parquet", "is the input"],
    );
    assert_eq!(std::fs::read(&p1).unwrap(), before);
    // A CSV shard whose rows are out of run order (reversed by hand).
    let c1 = shard(1, "csv");
    let text = std::fs::read_to_string(&c1).unwrap();
    let mut lines: Vec<&str> = text.lines().collect();
    let head = lines.remove(0);
    lines.reverse();
    std::fs::write(&c1, format!("{head}\n{}\n", lines.join("\n"))).unwrap();
    let out = dir.path().join("m.csv");
    sweep_ok(&[
        "merge",
        c1.to_str().unwrap(),
        shard(2, "csv").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let merged = std::fs::read_to_string(&out).unwrap();
    let mut rows = merged.lines();
    let cols: Vec<&str> = rows.next().unwrap().split(',').collect();
    let run_col = cols.iter().position(|c| *c == "run").unwrap();
    let runs: Vec<u64> = rows
        .map(|l| l.split(',').nth(run_col).unwrap().parse().unwrap())
        .collect();
    assert_eq!(runs, (0..runs.len() as u64).collect::<Vec<_>>(), "{merged}");
    assert_eq!(runs.len(), 4);
    // A word column cannot be plotted.
    let png = dir.path().join("f.png");
    let e = one_line_error(
        &[
            "sweep",
            "plot",
            out.to_str().unwrap(),
            "--metric",
            "wave_direction",
            "--x",
            "coupling.gap",
            "--out",
            png.to_str().unwrap(),
        ],
        &["wave_direction", "not numbers"],
    );
    assert!(!png.exists(), "{e}");
}

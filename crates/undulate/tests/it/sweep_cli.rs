//! `undulate sweep` end to end: spec errors, determinism, shards and merge, resume after kill -9,
//! CSV, plots, and pandas/polars reading the Parquet.

use crate::external;
use crate::support::{undulate, write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use undulate_sweep::table::{Cell, Table};

fn sweep(args: &[&str]) -> std::process::Output {
    let out = undulate().arg("sweep").args(args).output().unwrap();
    assert!(
        out.status.success(),
        "undulate sweep {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

const SPEC: &str = "seed = 5\nbatch = 4\nset = [\"simulation.t_end=300\", \"simulation.samples=601\"]\n[parameters]\n\"coupling.gap\" = { from = 0.03, to = 0.07, step = 0.02 }\n\"coupling.head_inhibition\" = [-0.15, -0.25]\n[[lesions]]\nname = \"cut_below_6\"\nremove_gap_below = 6\n";

#[test]
fn spec_errors_are_one_line_and_exit_nonzero() {
    let dir = tempfile::tempdir().unwrap();
    for (text, want) in [
        (
            "[parameters]\n\"coupling.gpa\" = [0.1]\n",
            "unknown key `coupling.gpa` (did you mean `coupling.gap`?)",
        ),
        (
            "[parameters]\n\"coupling.gap\" = { from = 0.0, to = 0.2, step = -0.01 }\n",
            "step -0.01 has the wrong sign",
        ),
        ("[parameters]\n\"coupling.gap\" = []\n", "empty list"),
    ] {
        let spec = write(dir.path(), "bad.toml", text);
        let out = undulate()
            .args(["sweep", spec.to_str().unwrap(), "--out"])
            .arg(dir.path().join("r.parquet"))
            .output()
            .unwrap();
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(want) && err.contains("bad.toml"), "{err}");
    }
    let out = undulate()
        .args(["sweep", "merge", "--out", "x.parquet"])
        .output()
        .unwrap();
    assert!(!out.status.success()); // merge needs inputs
}

#[test]
fn same_spec_same_rows_also_across_shards_and_in_csv() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", SPEC);
    let s = spec.to_str().unwrap();
    let a = dir.path().join("a.parquet");
    let b = dir.path().join("b.parquet");
    sweep(&[s, "--quiet", "--out", a.to_str().unwrap()]);
    sweep(&[s, "--quiet", "--out", b.to_str().unwrap()]);
    let (ta, meta) = Table::read(&a).unwrap();
    assert_eq!(ta.rows.len(), 12);
    assert_eq!(Table::read(&b).unwrap().0, ta);
    assert!(meta["undulate.sweep"].contains("\"total_runs\":12"));
    let lesion = ta.column("lesion").unwrap();
    assert_eq!(ta.rows[0][lesion], Cell::Str("intact".into()));
    assert_eq!(ta.rows[11][lesion], Cell::Str("cut_below_6".into()));
    for name in [
        "run",
        "seed",
        "coupling.gap",
        "coupling.head_inhibition",
        "period",
        "head_antiphase",
        "all_locked",
        "pairs.3.lag",
        "pairs.3.firing_ratio",
        "pairs.3.locked",
        "wavelength_body_lengths",
        "amplitude_profile.5",
    ] {
        assert!(ta.column(name).is_some(), "no column {name}");
    }
    // Cutting the gap junctions below pair 6 silences the tail: pair 9 never fires.
    let fr = ta.column("pairs.9.firing_ratio").unwrap();
    let locked = ta.column("all_locked").unwrap();
    for r in &ta.rows[6..] {
        assert_eq!(r[locked], Cell::Bool(false));
        assert!(r[fr].as_f64().unwrap_or(0.0) < 0.5, "{:?}", r[fr]);
    }

    let shards: Vec<PathBuf> = (1..=3)
        .map(|k| dir.path().join(format!("part-{k}.parquet")))
        .collect();
    for (k, p) in shards.iter().enumerate() {
        sweep(&[
            s,
            "--quiet",
            "--shard",
            &format!("{}/3", k + 1),
            "--out",
            p.to_str().unwrap(),
        ]);
    }
    let merged = dir.path().join("merged.parquet");
    let mut args = vec!["merge".to_string()];
    args.extend(shards.iter().map(|p| p.display().to_string()));
    args.extend(["--out".to_string(), merged.display().to_string()]);
    sweep(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(Table::read(&merged).unwrap().0, ta);

    let csv = dir.path().join("c.csv");
    sweep(&[s, "--quiet", "--out", csv.to_str().unwrap()]);
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.starts_with(
        "run,seed,coupling.gap,coupling.head_inhibition,lesion,error,steps,rejected_steps,"
    ));
    assert_eq!(text.lines().count(), 13);
    let (tc, _) = Table::read(&csv).unwrap();
    let p = tc.column("period").unwrap();
    for (r, q) in tc.rows.iter().zip(&ta.rows) {
        assert_eq!(r[p], q[ta.column("period").unwrap()]); // round-trip floats
    }

    let png = dir.path().join("map.png");
    sweep(&[
        "plot",
        a.to_str().unwrap(),
        "--metric",
        "all_locked",
        "--out",
        png.to_str().unwrap(),
    ]);
    let svg = dir.path().join("line.svg");
    sweep(&[
        "plot",
        a.to_str().unwrap(),
        "--metric",
        "period",
        "--x",
        "coupling.gap",
        "--line",
        "--by",
        "lesion",
        "--out",
        svg.to_str().unwrap(),
    ]);
    assert_eq!(&std::fs::read(&png).unwrap()[1..4], b"PNG");
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
    let out = undulate()
        .args([
            "sweep",
            "plot",
            a.to_str().unwrap(),
            "--metric",
            "perod",
            "--out",
        ])
        .arg(&png)
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("did you mean `period`"));
}

/// Kill -9 in the middle of a sweep, rerun the same command: the result equals an uninterrupted
/// run (no lost, no duplicated rows).
#[test]
fn resumes_after_kill_9() {
    let dir = tempfile::tempdir().unwrap();
    let text = "batch = 2\nset = [\"simulation.t_end=400\", \"simulation.samples=801\"]\n[parameters]\n\"coupling.gap\" = { from = 0.02, to = 0.1, step = 0.0004 }\n";
    let spec = write(dir.path(), "s.toml", text);
    let out = dir.path().join("r.parquet");
    let parts = dir.path().join("r.parquet.parts");
    let mut child = undulate()
        .args(["sweep", spec.to_str().unwrap(), "--quiet", "--out"])
        .arg(&out)
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    let batches = |p: &Path| {
        std::fs::read_dir(p)
            .map(|d| {
                d.flatten()
                    .filter(|e| e.file_name().to_string_lossy().starts_with("batch-"))
                    .count()
            })
            .unwrap_or(0)
    };
    while batches(&parts) < 2 && start.elapsed() < Duration::from_secs(60) {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let killed = child.try_wait().unwrap().is_none();
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    if killed {
        assert!(!out.exists(), "the output appears only when complete");
        assert!(batches(&parts) >= 2 && batches(&parts) < 101);
    } else {
        eprintln!(
            "note: the sweep finished before it could be killed; resume checked on a finished run only"
        );
    }
    let rerun = sweep(&[
        spec.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    let msg = String::from_utf8_lossy(&rerun.stderr);
    if killed {
        assert!(!msg.contains(" 0 resumed"), "{msg}");
    }
    assert!(!parts.exists());
    let (resumed, _) = Table::read(&out).unwrap();
    let fresh = dir.path().join("fresh.parquet");
    sweep(&[
        spec.to_str().unwrap(),
        "--quiet",
        "--out",
        fresh.to_str().unwrap(),
    ]);
    let (whole, _) = Table::read(&fresh).unwrap();
    assert_eq!(whole.rows.len(), 201);
    assert_eq!(resumed, whole);
}

/// Runs a Python check; skips with a note when python3 or the modules are missing (a failure
/// when `required` and UNDULATE_REQUIRE_EXTERNAL=1: CI installs pandas and pyarrow).
fn python_check(script: &str, args: &[&Path], modules: &str, required: bool) {
    if let Err(why) = external::python_imports(modules) {
        if required {
            external::missing(&format!("python3 with {modules}"), &why);
        } else {
            eprintln!("note: skipped: python3 with {modules} not available ({why})");
        }
        return;
    }
    let out = Command::new("python3")
        .arg("-c")
        .arg(script)
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn pandas_and_polars_read_the_parquet() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", SPEC);
    let out = dir.path().join("r.parquet");
    sweep(&[
        spec.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    let check = r#"
import sys, json, pandas as pd, pyarrow.parquet as pq
d = pd.read_parquet(sys.argv[1])
assert d.shape[0] == 12, d.shape
assert list(d["run"]) == list(range(12))
assert d["all_locked"].dtype == bool or str(d["all_locked"].dtype) in ("boolean", "object")
assert abs(d["coupling.gap"].iloc[2] - 0.05) < 1e-15
assert d["period"].notna().all()
meta = json.loads(pq.read_metadata(sys.argv[1]).metadata[b"undulate.sweep"])
assert meta["total_runs"] == 12
"#;
    python_check(check, &[&out], "pandas, pyarrow", true);
    // polars is not in CI's requirements: checked where it is installed.
    python_check(
        "import sys, polars as pl\nd = pl.read_parquet(sys.argv[1])\nassert d.height == 12\nassert d['pairs.3.lag'].len() == 12\n",
        &[&out],
        "polars",
        false,
    );
}

fn sweep_fails(args: &[&str]) -> String {
    let out = undulate().arg("sweep").args(args).output().unwrap();
    assert!(!out.status.success(), "undulate sweep {args:?} succeeded");
    // The error is one line, the last (after, at most, the line saying what the sweep is).
    let text = String::from_utf8_lossy(&out.stderr).to_string();
    let lines: Vec<&str> = text.trim_end().lines().collect();
    let err = lines.last().copied().unwrap_or("").to_string();
    assert!(err.starts_with("error: ") && lines.len() <= 2, "{text}");
    assert!(
        lines[..lines.len() - 1]
            .iter()
            .all(|l| l.starts_with("sweep ")),
        "{text}"
    );
    err
}

const SMALL: &str = "batch = 2\nset = [\"simulation.t_end=100\", \"simulation.samples=201\"]\n[parameters]\n\"coupling.gap\" = [0.03, 0.05, 0.07]\n";

/// Issue 21, item 2: a finished results file of another spec is not replaced (unless --force),
/// and a rerun of a finished sweep says it is complete.
#[test]
fn a_finished_output_is_never_silently_replaced() {
    let dir = tempfile::tempdir().unwrap();
    let a = write(dir.path(), "a.toml", SMALL);
    let b = write(dir.path(), "b.toml", &SMALL.replace("0.07", "0.09"));
    let out = dir.path().join("r.parquet");
    let o = out.to_str().unwrap();
    sweep(&[a.to_str().unwrap(), "--quiet", "--out", o]);
    let before = std::fs::read(&out).unwrap();
    let again = sweep(&[a.to_str().unwrap(), "--quiet", "--out", o]);
    let msg = String::from_utf8_lossy(&again.stderr);
    assert!(msg.contains("already holds the finished results"), "{msg}");
    let e = sweep_fails(&[b.to_str().unwrap(), "--quiet", "--out", o]);
    assert!(
        e.contains("another sweep") && e.contains("--force") && e.contains("r.parquet"),
        "{e}"
    );
    assert_eq!(std::fs::read(&out).unwrap(), before);
    sweep(&[b.to_str().unwrap(), "--quiet", "--force", "--out", o]);
    let (t, _) = Table::read(&out).unwrap();
    let j = t.column("coupling.gap").unwrap();
    assert_eq!(t.rows[2][j], Cell::F64(0.09));
    // CSV outputs carry their metadata in the sidecar: the same holds.
    let csv = dir.path().join("r.csv");
    let c = csv.to_str().unwrap();
    sweep(&[a.to_str().unwrap(), "--quiet", "--out", c]);
    let e = sweep_fails(&[b.to_str().unwrap(), "--quiet", "--out", c]);
    assert!(e.contains("another sweep"), "{e}");
}

/// Issue 21, items 6 and 12: sizes and outputs that cannot work are refused before any work,
/// with one line.
#[test]
fn impossible_sweeps_fail_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r.parquet");
    let o = out.to_str().unwrap();
    let tiny = write(
        dir.path(),
        "tiny.toml",
        "[parameters]\n\"coupling.gap\" = { from = 0.0, to = 0.2, step = 1e-20 }\n",
    );
    let e = sweep_fails(&[tiny.to_str().unwrap(), "--out", o]);
    assert!(
        e.contains("tiny.toml")
            && e.contains("step = ")
            && e.contains("2.000e19 values, more than the"),
        "{e}"
    );
    // 4e18 runs: every axis is small, their product is not.
    let mut text = String::from("[parameters]\n");
    for k in [
        "coupling.gap",
        "coupling.drive",
        "coupling.head_inhibition",
        "neurons.body.epsilon",
    ] {
        text.push_str(&format!(
            "\"{k}\" = {{ from = 0.001, to = 0.045, step = 0.000001 }}\n"
        ));
    }
    let big = write(dir.path(), "big.toml", &text);
    let e = sweep_fails(&[big.to_str().unwrap(), "--out", o]);
    assert!(
        e.contains("runs is more than the 10000000 runs") && e.contains("--max-runs"),
        "{e}"
    );
    assert!(!dir.path().join("r.parquet.parts").exists());
    // Raising --max-runs is the way to insist (here still refused: too large to be feasible
    // is not checked further, so only a tiny sweep is run to show the flag is read).
    let small = write(dir.path(), "small.toml", SMALL);
    let e = sweep_fails(&[small.to_str().unwrap(), "--max-runs", "2", "--out", o]);
    assert!(e.contains("3 runs is more than the 2"), "{e}");
    // --out a folder.
    let e = sweep_fails(&[
        small.to_str().unwrap(),
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert!(e.contains("is a folder"), "{e}");
    // Duplicate lesion names.
    let dup = write(
        dir.path(),
        "dup.toml",
        &format!(
            "{SMALL}[[lesions]]\nname = \"cut\"\nremove_gap_below = 6\n[[lesions]]\nname = \"cut\"\nremove_gap_below = 4\n"
        ),
    );
    let e = sweep_fails(&[dup.to_str().unwrap(), "--out", o]);
    assert!(
        e.contains("dup.toml") && e.contains("lesions[1].name = \"cut\""),
        "{e}"
    );
    assert!(!out.exists());
}

/// Issue 21, item 6: an axis of a million values is checked (a sample of its values) and the
/// sweep says what it does before it computes.
#[test]
fn a_long_axis_is_checked_quickly() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(
        dir.path(),
        "long.toml",
        "[parameters]\n\"coupling.gap\" = { from = 0.0, to = 0.999999, step = 0.000001 }\n",
    );
    let start = Instant::now();
    let mut child = undulate()
        .args(["sweep", spec.to_str().unwrap(), "--quiet", "--out"])
        .arg(dir.path().join("r.parquet"))
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = String::new();
    std::io::BufRead::read_line(
        &mut std::io::BufReader::new(child.stderr.as_mut().unwrap()),
        &mut first,
    )
    .unwrap();
    eprintln!("the first line after {:?}", start.elapsed());
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(first.contains("1000000 runs"), "{first}");
}

/// Issue 21, items 5 and 8: a second sweep on the same --out fails at once naming the first's
/// lock; SIGTERM removes the temporary files and the lock, and a rerun resumes.
#[test]
fn a_second_writer_fails_at_once_and_sigterm_cleans_up() {
    let dir = tempfile::tempdir().unwrap();
    let text = "batch = 2\nset = [\"simulation.t_end=400\", \"simulation.samples=801\"]\n[parameters]\n\"coupling.gap\" = { from = 0.02, to = 0.1, step = 0.0004 }\n";
    let spec = write(dir.path(), "s.toml", text);
    let out = dir.path().join("r.parquet");
    let lock = dir.path().join("r.parquet.lock");
    let mut child = undulate()
        .args(["sweep", spec.to_str().unwrap(), "--quiet", "--out"])
        .arg(&out)
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while !lock.exists() && start.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(5));
    }
    let running = child.try_wait().unwrap().is_none();
    if running {
        let second = undulate()
            .args(["sweep", spec.to_str().unwrap(), "--quiet", "--out"])
            .arg(&out)
            .output()
            .unwrap();
        let e = String::from_utf8_lossy(&second.stderr);
        if child.try_wait().unwrap().is_none() {
            assert!(!second.status.success());
            assert!(
                e.contains("being written by another sweep")
                    && e.contains(&format!("process {}", child.id()))
                    && e.contains("r.parquet.lock"),
                "{e}"
            );
        }
        // SIGTERM while it computes.
        let killed = unsafe { libc_kill(child.id() as i32, 15) } == 0;
        let status = child.wait().unwrap();
        if killed && status.code() == Some(143) {
            assert!(!lock.exists());
            let tmp: Vec<String> = std::fs::read_dir(dir.path())
                .unwrap()
                .chain(std::fs::read_dir(dir.path().join("r.parquet.parts")).unwrap())
                .flatten()
                .map(|e| e.file_name().to_string_lossy().to_string())
                .filter(|n| n.ends_with(".tmp"))
                .collect();
            assert!(tmp.is_empty(), "{tmp:?}");
        }
    } else {
        eprintln!("note: the sweep finished before a second one could start");
        child.wait().unwrap();
    }
    sweep(&[
        spec.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(Table::read(&out).unwrap().0.rows.len(), 201);
}

unsafe extern "C" {
    #[link_name = "kill"]
    fn libc_kill(pid: i32, sig: i32) -> i32;
}

/// Issue 21, item 12: `sweep plot` writes the format its --out names, or refuses it.
#[test]
fn plot_formats_follow_the_extension() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "s.toml", SMALL);
    let out = dir.path().join("r.parquet");
    sweep(&[
        spec.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    let jpg = dir.path().join("x.jpg");
    sweep(&[
        "plot",
        out.to_str().unwrap(),
        "--metric",
        "steps",
        "--out",
        jpg.to_str().unwrap(),
    ]);
    assert!(std::fs::read(&jpg).unwrap().starts_with(b"\xff\xd8\xff"));
    let gif = dir.path().join("x.gif");
    let e = sweep_fails(&[
        "plot",
        out.to_str().unwrap(),
        "--out",
        gif.to_str().unwrap(),
    ]);
    assert!(e.contains("unknown figure format .gif"), "{e}");
    assert!(!gif.exists());
}

/// Issue 21, item 10: a missing shard is an error (unless --allow-missing), naming it; CSV-only
/// merges keep floats as float64.
#[test]
fn merge_refuses_a_missing_shard_and_keeps_csv_types() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(
        dir.path(),
        "s.toml",
        &SMALL.replace(
            "[0.03, 0.05, 0.07]",
            "[0.05]\n\"coupling.drive\" = [0.0, 1.0]",
        ),
    );
    let shards: Vec<PathBuf> = (1..=2)
        .map(|k| dir.path().join(format!("p{k}.csv")))
        .collect();
    for (k, p) in shards.iter().enumerate() {
        sweep(&[
            spec.to_str().unwrap(),
            "--quiet",
            "--shard",
            &format!("{}/2", k + 1),
            "--out",
            p.to_str().unwrap(),
        ]);
    }
    let out = dir.path().join("m.parquet");
    let e = sweep_fails(&[
        "merge",
        shards[0].to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(e.contains("shard 2/2 of the sweep is missing"), "{e}");
    assert!(!out.exists());
    let ok = sweep(&[
        "merge",
        shards[0].to_str().unwrap(),
        "--allow-missing",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(String::from_utf8_lossy(&ok.stderr).contains("1 runs of the sweep are in none"));
    sweep(&[
        "merge",
        shards[0].to_str().unwrap(),
        shards[1].to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let (t, _) = Table::read(&out).unwrap();
    let j = t.column("coupling.drive").unwrap();
    assert_eq!(t.columns[j].1, undulate_sweep::table::Kind::F64);
    assert_eq!(t.rows[1][j], Cell::F64(1.0));
}

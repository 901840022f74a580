//! SIGINT and SIGTERM at every phase of `simulate`'s commit into a folder that holds an earlier
//! run: the old pair stays intact (a signal before the commit) or the commit finishes (a signal
//! during it); never a folder without a `run.json` or one whose `run.json` does not describe the
//! trajectory beside it.
#![cfg(unix)]

use crate::support::{entries, undulate};
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Instant;

const OLD_SAMPLES: usize = 40;
const NEW_SAMPLES: usize = 70;

fn simulate(out: &Path, samples: usize) -> Command {
    let mut c = undulate();
    c.args(["simulate", "--set", "network.pairs=2", "--set"])
        .arg(format!("simulation.samples={samples}"))
        .arg("--out")
        .arg(out);
    c
}

/// The folder holds one whole pair and nothing else; returns its sample count.
fn whole_pair(out: &Path, what: &str) -> usize {
    let left = entries(out);
    assert_eq!(
        left,
        vec!["run.json", "trajectory.csv"],
        "{what}: the folder holds {left:?}"
    );
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    let samples = run["model"]["simulation"]["samples"].as_u64().unwrap() as usize;
    assert_eq!(run["outputs"][0], "trajectory.csv", "{what}");
    let rows = std::fs::read_to_string(out.join("trajectory.csv"))
        .unwrap()
        .lines()
        .count()
        - 1;
    // A grid of `samples` intervals has one more point than intervals.
    assert!(
        rows == samples || rows == samples + 1,
        "{what}: run.json says {samples} samples, the trajectory beside it has {rows} rows"
    );
    samples
}

fn old_pair(dir: &Path) -> std::path::PathBuf {
    let out = dir.join("o");
    let st = simulate(&out, OLD_SAMPLES)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .unwrap();
    assert!(st.success());
    assert_eq!(whole_pair(&out, "the first run"), OLD_SAMPLES);
    out
}

fn kill(pid: u32, signal: &str) {
    let st = Command::new("kill")
        .args([signal, &pid.to_string()])
        .status()
        .unwrap();
    assert!(st.success());
}

/// Interrupts the second run with `signal` when its commit announces step `step` (paused there),
/// and returns the sample count of the pair left.
fn interrupt_at_step(signal: &str, step: usize) -> usize {
    let dir = tempfile::tempdir().unwrap();
    let out = old_pair(dir.path());
    let mut child = simulate(&out, NEW_SAMPLES)
        .env("UNDULATE_TEST_COMMIT_PAUSE_MS", "300")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = BufReader::new(child.stderr.take().unwrap());
    let wanted = format!("undulate: commit step {step}:");
    let mut seen = Vec::new();
    // Read on after the signal (a closed pipe would end the run with SIGPIPE instead).
    let mut lines = stderr.lines();
    for line in lines.by_ref() {
        let line = line.unwrap();
        let hit = line.starts_with(&wanted);
        seen.push(line);
        if hit {
            kill(child.id(), signal);
            break;
        }
    }
    seen.extend(lines.map_while(Result::ok));
    let status = child.wait().unwrap();
    let what = format!("{signal} at commit step {step} (exit {status:?}; stderr {seen:?})");
    whole_pair(&out, &what)
}

#[test]
fn a_signal_at_each_step_of_the_commit_leaves_one_whole_pair() {
    for signal in ["-TERM", "-INT"] {
        // Step 0 comes before the commit takes hold: the old pair stays.
        assert_eq!(interrupt_at_step(signal, 0), OLD_SAMPLES, "{signal}");
        // From step 1 (the old run.json removed) the commit runs to its end.
        for step in 1..=4 {
            assert_eq!(
                interrupt_at_step(signal, step),
                NEW_SAMPLES,
                "{signal} at step {step}"
            );
        }
    }
}

/// Real signals at spread times, without the pause: whatever the moment, one whole pair.
#[test]
fn signals_at_any_moment_of_a_rerun_leave_one_whole_pair() {
    let dir = tempfile::tempdir().unwrap();
    let out = old_pair(dir.path());
    // How long a rerun takes here, to spread the signals over all of it.
    let t0 = Instant::now();
    assert!(
        simulate(&out, NEW_SAMPLES)
            .stdout(Stdio::null())
            .status()
            .unwrap()
            .success()
    );
    let whole = t0.elapsed();
    let (mut old, mut new) = (0, 0);
    let trials = 40u32;
    for i in 0..trials {
        // Put the old pair back.
        let st = simulate(&out, OLD_SAMPLES)
            .stdout(Stdio::null())
            .status()
            .unwrap();
        assert!(st.success());
        let mut child = simulate(&out, NEW_SAMPLES)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(whole * (i + 1) / trials);
        let signal = if i % 2 == 0 { "-TERM" } else { "-INT" };
        let _ = Command::new("kill")
            .args([signal, &child.id().to_string()])
            .status();
        child.wait().unwrap();
        match whole_pair(&out, &format!("trial {i} ({signal})")) {
            OLD_SAMPLES => old += 1,
            NEW_SAMPLES => new += 1,
            n => panic!("trial {i}: a pair of {n} samples"),
        }
    }
    eprintln!("{old} trials kept the old pair, {new} committed the new one");
    assert_eq!(old + new, trials as usize);
}

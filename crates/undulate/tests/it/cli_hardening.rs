//! Hostile but realistic input to `simulate` and `model check`: runs too large for the machine,
//! outputs committed together, temporary files cleaned after signals and kills.

use crate::support::undulate;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Runs to completion within `limit`, else kills the process and fails.
fn run_within(cmd: &mut Command, limit: Duration) -> std::process::Output {
    let mut child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > limit {
            child.kill().unwrap();
            child.wait().unwrap();
            panic!("still running after {limit:?}: {cmd:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|r| {
            r.map(|e| e.unwrap().file_name().into_string().unwrap())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

fn have_meminfo() -> bool {
    let ok = Path::new("/proc/meminfo").is_file();
    if !ok {
        eprintln!("SKIPPED: no /proc/meminfo, the memory check is skipped on this system");
    }
    ok
}

#[test]
fn runs_too_large_for_the_machine_are_refused_with_the_estimate() {
    if !have_meminfo() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    for (set, needs) in [
        ("network.pairs=1000000", "20001 samples x 4000000 states"),
        (
            "simulation.samples=1000000000",
            "1000000000 samples x 48 states",
        ),
    ] {
        let o = run_within(
            undulate()
                .args(["simulate", "--set", set, "--out"])
                .arg(&out),
            Duration::from_secs(30),
        );
        assert!(!o.status.success(), "{set}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(
            err.starts_with("error: <default model>: the run needs about ")
                && err.contains(needs)
                && err.contains("this machine has available")
                && err.contains("--allow-large"),
            "{err}"
        );
        assert!(!out.exists(), "nothing is written");
    }
    // `model check` reports the estimate of a good model and refuses a too large one.
    let good = dir.path().join("good.toml");
    std::fs::write(&good, "[network]\npairs = 3\n").unwrap();
    let o = run_within(
        undulate().args(["model", "check"]).arg(&good),
        Duration::from_secs(30),
    );
    assert!(o.status.success());
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(
        s.contains("ok (6 neurons")
            && s.contains("a run needs about 4.0 MiB (20001 samples x 12 states"),
        "{s}"
    );
    let big = dir.path().join("big.toml");
    std::fs::write(&big, "[network]\npairs = 1000000\n").unwrap();
    let o = run_within(
        undulate().args(["model", "check"]).arg(&big),
        Duration::from_secs(30),
    );
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("big.toml: the run needs about"), "{err}");
    // --allow-large insists (checked on a small network with a huge grid, which check need not
    // allocate).
    let o = run_within(
        undulate()
            .args(["model", "check", "--allow-large", "--set"])
            .arg("simulation.samples=1000000000")
            .arg(&good),
        Duration::from_secs(30),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("a run needs about 193.7 GiB"));
}

#[test]
fn stale_temporary_files_are_removed_by_the_next_run() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    std::fs::create_dir_all(&out).unwrap();
    // What a kill -9 left: a temporary trajectory of an earlier version, and the staging folder
    // of a process that no longer exists (pid above any pid_max).
    std::fs::write(out.join(".trajectory.csv.AbC123.tmp"), "t,V0_v\n0,1\n").unwrap();
    let dead = out.join(".undulate-run.4294967295.Xy12Zq.tmp");
    std::fs::create_dir(&dead).unwrap();
    std::fs::write(dead.join("trajectory.csv"), "t\n").unwrap();
    // Not ours to remove: another file's temporary and a live process's staging folder.
    std::fs::write(out.join(".dashboard.png.AbC123.tmp"), "x").unwrap();
    let live = out.join(format!(".undulate-run.{}.Qw34Er.tmp", std::process::id()));
    std::fs::create_dir(&live).unwrap();
    let o = run_within(
        undulate()
            .args(["simulate", "--set", "simulation.t_end=20", "--set"])
            .arg("simulation.samples=201")
            .arg("--out")
            .arg(&out),
        Duration::from_secs(60),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let live_name = live.file_name().unwrap().to_str().unwrap().to_string();
    assert_eq!(
        entries(&out),
        vec![
            ".dashboard.png.AbC123.tmp".to_string(),
            live_name,
            "run.json".into(),
            "trajectory.csv".into()
        ]
    );
}

#[test]
fn run_json_always_describes_the_trajectory_beside_it() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let short = [
        "--set",
        "simulation.t_end=20",
        "--set",
        "simulation.samples=201",
    ];
    let o = run_within(
        undulate()
            .arg("simulate")
            .args(short)
            .arg("--out")
            .arg(&out),
        Duration::from_secs(60),
    );
    assert!(o.status.success());
    let first = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    // A second run into the same folder whose model fails: the first run's files stay as they
    // were, together.
    let o = run_within(
        undulate()
            .arg("simulate")
            .args(short)
            .args(["--set", "coupling.gap=nan", "--out"])
            .arg(&out),
        Duration::from_secs(60),
    );
    assert!(!o.status.success());
    assert_eq!(
        std::fs::read_to_string(out.join("trajectory.csv")).unwrap(),
        first
    );
    // A run with another model replaces both; run.json records the new model.
    let o = run_within(
        undulate()
            .arg("simulate")
            .args(short)
            .args(["--set", "coupling.gap=0.07", "--out"])
            .arg(&out),
        Duration::from_secs(60),
    );
    assert!(o.status.success());
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(run["model"]["coupling"]["gap"], 0.07);
    assert_eq!(run["outputs"][0], "trajectory.csv");
    assert_ne!(
        std::fs::read_to_string(out.join("trajectory.csv")).unwrap(),
        first
    );
    assert_eq!(entries(&out), vec!["run.json", "trajectory.csv"]);
}

/// Starts a run big enough to be caught while it writes, waits for its staging folder to appear,
/// sends `signal`, and checks that nothing temporary is left. Returns false if the run finished
/// before it could be interrupted.
#[cfg(unix)]
fn interrupted_run_leaves_nothing(signal: &str, samples: u64) -> bool {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let mut child = undulate()
        .args(["simulate", "--set", "network.pairs=1", "--set"])
        .arg(format!("simulation.samples={samples}"))
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    let staging = loop {
        if let Some(s) = entries(&out)
            .into_iter()
            .find(|n| n.starts_with(".undulate-run."))
        {
            break s;
        }
        if child.try_wait().unwrap().is_some() {
            return false;
        }
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "no staging folder"
        );
        std::thread::sleep(Duration::from_millis(1));
    };
    let pid = child.id().to_string();
    assert!(
        Command::new("kill")
            .args([signal, &pid])
            .status()
            .unwrap()
            .success()
    );
    let status = child.wait().unwrap();
    if status.success() {
        return false; // it committed before the signal arrived
    }
    use std::os::unix::process::ExitStatusExt;
    assert!(status.signal().is_some() || status.code().is_some_and(|c| c > 128));
    let left = entries(&out);
    assert!(
        left.iter().all(|n| !n.ends_with(".tmp")),
        "{signal} left {left:?} (staging was {staging})"
    );
    assert!(!left.contains(&"run.json".to_string()), "{left:?}");
    true
}

#[cfg(unix)]
#[test]
fn sigint_and_sigterm_remove_the_temporary_files() {
    for signal in ["-TERM", "-INT"] {
        // One pair, 4 states: 10^6 samples are about 95 MB of CSV.
        let caught = [1_000_000u64, 2_000_000, 4_000_000]
            .into_iter()
            .any(|n| interrupted_run_leaves_nothing(signal, n));
        assert!(
            caught,
            "no run could be interrupted while writing ({signal})"
        );
    }
}

#[test]
fn the_same_run_gives_the_same_npz_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str| {
        let out = dir.path().join(name);
        let o = run_within(
            undulate()
                .args([
                    "simulate",
                    "--format",
                    "npz",
                    "--set",
                    "simulation.t_end=20",
                ])
                .args(["--set", "simulation.samples=201", "--out"])
                .arg(&out),
            Duration::from_secs(60),
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        std::fs::read(out.join("trajectory.npz")).unwrap()
    };
    let a = run("a");
    // Every local header's modification time and date (offsets 10..14) is the zip epoch,
    // 1980-01-01 00:00, not the time of writing.
    let mut headers = 0;
    for k in 0..a.len().saturating_sub(14) {
        if a[k..k + 4] == [0x50, 0x4b, 0x03, 0x04] {
            assert_eq!(a[k + 10..k + 14], [0, 0, 0x21, 0], "entry at byte {k}");
            headers += 1;
        }
    }
    assert_eq!(headers, 3, "t, states, columns");
    std::thread::sleep(Duration::from_millis(2100)); // zip times have a 2 s resolution
    assert!(a == run("b"), "two runs of one model differ");
}

fn fails_with(args: &[&str], want: &str) {
    let o = run_within(undulate().args(args), Duration::from_secs(60));
    assert!(!o.status.success(), "{args:?} should fail");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains(want), "{args:?}: {err} should contain {want}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn unbounded_options_are_refused_with_their_bounds() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let o = out.to_str().unwrap();
    fails_with(
        &["circuit", "compare", "--r-c=1", "x.csv", "--out", o],
        "1 is out of range: must be in [1e3, 1e9]",
    );
    fails_with(
        &["circuit", "compare", "--r-c=1e12", "x.csv", "--out", o],
        "out of range: must be in [1e3, 1e9]",
    );
    for cmd in [
        &["render", "--no-video"][..],
        &["export", "wcon"],
        &["diffraction"],
    ] {
        let mut args = cmd.to_vec();
        args.extend(["--frame-step", "1e-9", "--out", o]);
        args.extend([
            "--set",
            "simulation.t_end=20",
            "--set",
            "simulation.samples=201",
        ]);
        fails_with(
            &args,
            "--frame-step 0.000000001: below the model's sampling interval 0.1",
        );
    }
    assert!(!out.exists());
}

#[test]
fn lyapunov_series_edge_cases_are_clear() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("s.csv");
    let mut text = String::from("\u{feff}t,x\n");
    for i in 0..2000 {
        let t = i as f64 * 0.05;
        text += &format!("{t},{}\n", (t * 1.3).sin() + 0.4 * (t * 0.31).sin());
    }
    std::fs::write(&csv, &text).unwrap();
    // A UTF-8 byte order mark before the header (as spreadsheets write it) is accepted.
    let o = run_within(
        undulate()
            .args(["lyapunov", "--json", "--column", "t", "--series"])
            .arg(&csv),
        Duration::from_secs(60),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("no column"), "{err}");
    let o = run_within(
        undulate()
            .args(["lyapunov", "--json", "--column", "x", "--series"])
            .arg(&csv),
        Duration::from_secs(60),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(j["lyapunov_max"].as_f64().unwrap().is_finite());
    assert_eq!(j["dt"], 0.05);
    // --trajectory-len below 2 is an error, not silently 2.
    fails_with(
        &[
            "lyapunov",
            "--column",
            "x",
            "--trajectory-len",
            "0",
            "--series",
            csv.to_str().unwrap(),
        ],
        "--trajectory-len",
    );
    // A constant series is an error, not -inf.
    let flat = dir.path().join("flat.csv");
    let mut text = String::from("t,x\n");
    for i in 0..500 {
        text += &format!("{i},3.5\n");
    }
    std::fs::write(&flat, text).unwrap();
    fails_with(
        &[
            "lyapunov",
            "--column",
            "x",
            "--series",
            flat.to_str().unwrap(),
        ],
        "the series is constant (every sample is 3.5)",
    );
    // A non-number names the file, line and column.
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "t,x\n0,1\n1,oops\n").unwrap();
    fails_with(
        &[
            "lyapunov",
            "--column",
            "x",
            "--series",
            bad.to_str().unwrap(),
        ],
        "bad.csv:3: column \"x\": \"oops\" is not a number",
    );
}

/// Output into a pipe that the reader closes early ends the program quietly: no panic, no
/// "failed printing" message.
#[cfg(unix)]
#[test]
fn a_closed_pipe_ends_the_output_quietly() {
    use std::io::Read;
    let mut child = undulate()
        // A netlist far longer than a pipe's buffer, so that the reader leaves while it is written.
        .args(["circuit", "netlist", "--set", "network.pairs=3000"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Read one byte, then close the pipe while the netlist is still being printed.
    let mut first = [0u8; 1];
    child.stdout.take().unwrap().read_exact(&mut first).unwrap();
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !stderr.contains("panicked") && !stderr.contains("failed printing"),
        "{stderr}"
    );
    // Not an error exit either: ended by SIGPIPE (13 on Linux and the BSDs), as a Unix tool is.
    use std::os::unix::process::ExitStatusExt;
    assert_eq!(out.status.signal(), Some(13), "{:?}", out.status);
}

#[test]
fn a_lyapunov_time_beyond_its_bound_is_refused_before_the_simulation() {
    let start = Instant::now();
    fails_with(
        &["analyze", "--lyapunov-time", "1e9"],
        "lyapunov_time 1000000000: at most 1e5 time units",
    );
    assert!(
        start.elapsed() < Duration::from_secs(10),
        "{:?}",
        start.elapsed()
    );
    // The bound itself is accepted (checked without running it: a bad model file fails after it).
    fails_with(
        &[
            "analyze",
            "--lyapunov-time",
            "1e5",
            "/nonexistent/model.toml",
        ],
        "/nonexistent/model.toml",
    );
}

#[test]
fn huge_values_are_clipped_in_sweep_spec_errors() {
    let dir = tempfile::tempdir().unwrap();
    let big = "x".repeat(10_000_000);
    for (name, spec) in [
        (
            "value.toml",
            format!("[parameters]\n\"coupling.gap\" = \"{big}\"\n"),
        ),
        (
            "set.toml",
            format!("set = [\"coupling.gap={big}\"]\n[parameters]\n\"coupling.drive\" = [0.1]\n"),
        ),
        (
            "list.toml",
            format!("[parameters]\n\"coupling.gap\" = [\"{big}\"]\n"),
        ),
    ] {
        let p = dir.path().join(name);
        std::fs::write(&p, spec).unwrap();
        let out = dir.path().join("r.parquet");
        let o = run_within(
            undulate().arg("sweep").arg(&p).arg("--out").arg(&out),
            Duration::from_secs(60),
        );
        assert!(!o.status.success(), "{name}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.len() < 2000, "{name}: an error of {} bytes", err.len());
        assert!(err.contains("characters)"), "{name}: {err}");
        assert!(err.contains(name), "{name}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
    }
}

#[test]
fn the_server_outlives_clients_that_hang_up_mid_answer() {
    use std::io::{BufRead, BufReader, Read, Write};
    use std::net::TcpStream;
    let mut child = undulate()
        .args(["serve", "--port", "0"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let addr = line
        .trim()
        .strip_prefix("serving http://")
        .and_then(|a| a.strip_suffix('/'))
        .unwrap_or_else(|| panic!("not the serving line: {line:?}"))
        .to_string();
    // Twenty pipelined requests, then the socket closed before the answers are read: the
    // server's later writes meet a connection the client has reset (EPIPE), as when a page
    // cancels its requests.
    let requests = "GET /assets/app.js HTTP/1.1\r\nHost: localhost\r\n\r\n".repeat(20);
    for _ in 0..30 {
        let Ok(mut s) = TcpStream::connect(&addr) else {
            break;
        };
        let _ = s.write_all(requests.as_bytes());
        drop(s);
        std::thread::sleep(Duration::from_millis(10));
    }
    std::thread::sleep(Duration::from_millis(300));
    let gone = child.try_wait().unwrap();
    let answer = TcpStream::connect(&addr).and_then(|mut s| {
        s.write_all(b"GET /api/model HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n")?;
        let mut text = String::new();
        s.read_to_string(&mut text)?;
        Ok(text)
    });
    let _ = child.kill();
    let out = child.wait_with_output().unwrap();
    assert!(
        gone.is_none(),
        "the server ended ({gone:?}): {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let answer = answer.unwrap();
    assert!(answer.starts_with("HTTP/1.1 200"), "{answer:.200}");
}

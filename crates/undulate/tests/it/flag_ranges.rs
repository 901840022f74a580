//! Numeric flags with a valid range are checked by clap: a value outside it is clap's own error
//! (`error: invalid value 'V' for '--FLAG <..>': why`, exit status 2) before any model is loaded
//! or run, and a value inside it gets past the parser.

use crate::support::run;

/// The flag is refused by the parser: exit 2, and the error line names the flag and the value.
fn refused(args: &[&str], flag: &str, value: &str, why: &str) {
    let o = run(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    let first = err.lines().next().unwrap_or("");
    assert!(
        first.starts_with(&format!("error: invalid value '{value}' for '{flag}"))
            && first.contains(why),
        "{args:?}: {err}"
    );
    assert!(o.stdout.is_empty(), "{args:?}");
}

#[test]
fn out_of_range_flags_are_clap_errors_with_exit_status_2() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let o = out.to_str().unwrap();
    let positive = "must be a positive number";
    for (args, flag, value, why) in [
        (
            &["render", "--fps", "0"][..],
            "--fps",
            "0",
            "0 is not in 1..=120",
        ),
        (
            &["render", "--fps", "121"],
            "--fps",
            "121",
            "not in 1..=120",
        ),
        (&["render", "--film", "0"], "--film", "0", "not in 1..=1000"),
        (&["render", "--window=-1"], "--window", "-1", positive),
        (
            &["render", "--frame-step", "0"],
            "--frame-step",
            "0",
            positive,
        ),
        (&["render", "--window", "inf"], "--window", "inf", positive),
        (
            &["diffraction", "--zoom", "9"],
            "--zoom",
            "9",
            "not in 1..=8",
        ),
        (
            &["diffraction", "--grid", "4"],
            "--grid",
            "4",
            "not in 8..=2048",
        ),
        (&["diffraction", "--field", "0"], "--field", "0", positive),
        (
            &["diffraction", "--decades", "nan"],
            "--decades",
            "nan",
            positive,
        ),
        (
            &["export", "wcon", "--seconds-per-unit", "0"],
            "--seconds-per-unit",
            "0",
            positive,
        ),
        (
            &["export", "wcon", "--mm-per-length=-2"],
            "--mm-per-length",
            "-2",
            positive,
        ),
        (&["export", "ode", "--tol", "0"], "--tol", "0", positive),
        (
            &["dynamics", "--tol", "0.5"],
            "--tol",
            "0.5",
            "must be in (0, 0.1)",
        ),
        (
            &["dynamics", "--tol", "abc"],
            "--tol",
            "abc",
            "is not a number",
        ),
        (
            &[
                "lyapunov", "--series", "x.csv", "--column", "v", "--dt", "0",
            ],
            "--dt",
            "0",
            positive,
        ),
        (
            &["sweep", "s.toml", "--max-runs", "0"],
            "--max-runs",
            "0",
            "0 is not in 1..",
        ),
    ] {
        let mut args = args.to_vec();
        if args[0] != "dynamics" && args[0] != "lyapunov" && args[0] != "sweep" {
            args.extend(["--out", o]);
        }
        refused(&args, flag, value, why);
    }
    assert!(!out.exists(), "nothing is written");
}

#[test]
fn values_inside_the_ranges_pass_the_parser() {
    // The parser accepts the bounds; what fails afterwards is the missing file, not the flag.
    for args in [
        &[
            "render",
            "--fps",
            "120",
            "--film",
            "1",
            "/nonexistent/m.toml",
        ][..],
        &[
            "diffraction",
            "--zoom",
            "8",
            "--grid",
            "8",
            "--detector",
            "1,1",
            "/nonexistent/m.toml",
        ],
        &[
            "export",
            "wcon",
            "--seconds-per-unit",
            "1e-3",
            "/nonexistent/m.toml",
        ],
    ] {
        let o = run(args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains("/nonexistent/m.toml"), "{args:?}: {err}");
    }
}

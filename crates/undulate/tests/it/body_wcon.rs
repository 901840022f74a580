//! `undulate export wcon`: schema-valid WCON that the project's reader reads back.

use crate::external;
use crate::support::{run, undulate};
use std::process::Command;
use undulate_body::wcon::Wcon;

/// The repository's test data (data/README.md).
fn data() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data")
}

#[test]
fn export_wcon_validates_and_reads_back() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("sub/worm.wcon");
    let o = undulate()
        .args([
            "export",
            "wcon",
            "--out",
            file.to_str().unwrap(),
            "--set",
            "simulation.t_end=200",
            "--set",
            "simulation.samples=2001",
        ])
        .args([
            "--seconds-per-unit",
            "0.1",
            "--mm-per-length",
            "1.1",
            "--from",
            "100",
            "--frame-step",
            "0.5",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&file).unwrap();
    assert!(text.starts_with("{\"units\":{"), "units come first");
    // the official schema, through Python's jsonschema
    let schema = data().join("wcon/wcon_schema.json");
    let script = "import json,sys\ntry:\n import jsonschema\nexcept ImportError:\n sys.exit(3)\nv=jsonschema.Draft4Validator(json.load(open(sys.argv[1])))\nerrs=list(v.iter_errors(json.load(open(sys.argv[2]))))\nfor e in errs[:5]: print(list(e.path), e.message[:200])\nsys.exit(1 if errs else 0)\n";
    match Command::new("python3")
        .arg("-c")
        .arg(script)
        .arg(&schema)
        .arg(&file)
        .output()
    {
        Ok(r) if r.status.code() == Some(0) => {}
        Ok(r) if r.status.code() == Some(3) && !external::required() => eprintln!(
            "SKIPPED schema check: Python jsonschema not installed (pip install jsonschema)"
        ),
        Ok(r) => panic!(
            "schema validation failed: {}{}",
            String::from_utf8_lossy(&r.stdout),
            String::from_utf8_lossy(&r.stderr)
        ),
        Err(e) if !external::required() => {
            eprintln!("SKIPPED schema check: python3 not runnable: {e}")
        }
        Err(e) => panic!("python3 is required: {e}"),
    }
    let w = Wcon::parse(&text).unwrap();
    assert_eq!(w.units["t"], "s");
    assert_eq!(w.units["x"], "mm");
    assert_eq!(w.data.len(), 1);
    let d = &w.data[0];
    assert_eq!(d.id, "1");
    assert_eq!(d.head.as_deref(), Some("L"));
    assert_eq!(d.t.len(), 201); // t = 100, 100.5, ..., 200
    assert!(
        (d.t[0] - 10.0).abs() < 1e-12 && (d.t[200] - 20.0).abs() < 1e-12,
        "model time x 0.1 s"
    );
    for (x, y) in d.x.iter().zip(&d.y) {
        assert_eq!((x.len(), y.len()), (49, 49));
        assert_eq!((x[0], y[0]), (0.0, 0.0), "head first, at the origin");
        // arc length of the 49 points is about one body length (1.1 mm)
        let l: f64 = (1..49)
            .map(|k| (x[k] - x[k - 1]).hypot(y[k] - y[k - 1]))
            .sum();
        assert!(l > 1.05 && l < 1.15, "{l}");
    }
    let meta = w.metadata.unwrap();
    assert_eq!(meta["software"]["name"], "undulate");
    assert_eq!(w.extra["@undulate"]["seconds_per_time_unit"], 0.1);
    assert!(
        w.extra["@undulate"]["model_toml"]
            .as_str()
            .unwrap()
            .contains("t_end = 200.0")
    );
}

#[test]
fn bad_scale_is_an_error() {
    let o = undulate()
        .args([
            "export",
            "wcon",
            "--seconds-per-unit",
            "0",
            "--out",
            "/nonexistent/x.wcon",
        ])
        .output()
        .unwrap();
    // Refused by the argument parser (clap's error, exit status 2): one error line naming the
    // flag, the value and the reason, then only clap's pointer to --help.
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert!(
        lines.len() == 2
            && lines[0].contains("'0' for '--seconds-per-unit")
            && lines[0].contains("must be a positive number")
            && lines[1].contains("--help"),
        "{err}"
    );
}

#[test]
fn wcon_read_prints_the_worms_in_seconds_and_millimetres() {
    let conf = data().join("wcon/conformance");
    let f = conf.join("offset_and_centroid.wcon");
    let o = run(&["wcon", "read", "--json", f.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(
        j,
        serde_json::json!({"worms": [
            {"id": "1", "t": [0.0], "x": [[6.5, 7.0, 7.5]], "y": [[8.3, 8.0, 7.6]]},
            {"id": "2", "t": [0.0, 0.1], "x": [[6.5, 7.5], [6.6, 7.5]], "y": [[6.4, 5.7], [6.2, 5.5]]}
        ]})
    );
    // Units: a foot in inches, metres and microns is 304.8 mm.
    for f in ["inch.wcon", "meter3.wcon", "micron4.wcon"] {
        let p = conf.join("units/length").join(f);
        let o = run(&["wcon", "read", "--json", p.to_str().unwrap()]);
        let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let x = j["worms"][0]["x"][0][0].as_f64().unwrap();
        assert!((x - 304.8).abs() < 1e-9, "{f}: {x}");
    }
    // Nulls stay null; zipped files read the same as plain ones.
    let zipped = run(&[
        "wcon",
        "read",
        "--json",
        conf.join("minimaxzipped.wcon.zip").to_str().unwrap(),
    ]);
    let plain = run(&[
        "wcon",
        "read",
        "--json",
        conf.join("minimax.wcon").to_str().unwrap(),
    ]);
    assert!(
        zipped.status.success(),
        "{}",
        String::from_utf8_lossy(&zipped.stderr)
    );
    assert_eq!(zipped.stdout, plain.stdout);
    let j: serde_json::Value = serde_json::from_slice(&plain.stdout).unwrap();
    let one = j["worms"]
        .as_array()
        .unwrap()
        .iter()
        .find(|w| w["id"] == "1")
        .unwrap();
    assert!(one["x"][2][0].is_null(), "{one}");
    // The summary.
    let o = run(&[
        "wcon",
        "read",
        conf.join("examples/all_times.wcon").to_str().unwrap(),
    ]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("6 worms, 28 records"), "{out}");
    assert!(
        out.contains("worm \"3\": 10 records, t = 0 .. 34 s, 2 points per skeleton"),
        "{out}"
    );
}

#[test]
fn wcon_read_refuses_what_the_spec_forbids_in_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.wcon");
    std::fs::write(
        &p,
        r#"{"units":{"t":"s","x":"mm","y":"mm"},"data":[{"id":"1","t":[0,1],"x":[[1],[2],[3]],"y":[1,2]}]}"#,
    )
    .unwrap();
    let o = run(&["wcon", "read", p.to_str().unwrap()]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("bad.wcon: data[0].x has 3 entries for 2 times")
            && err.trim().lines().count() == 1,
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn wcon_export_is_export_wcon() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.wcon"), dir.path().join("b.wcon"));
    let common = [
        "--set",
        "simulation.t_end=60",
        "--set",
        "simulation.samples=601",
        "--frame-step",
        "2",
    ];
    let mut args = vec!["export", "wcon", "--out", a.to_str().unwrap()];
    args.extend(common);
    assert!(run(&args).status.success());
    let mut args = vec!["wcon", "export", "--out", b.to_str().unwrap()];
    args.extend(common);
    assert!(run(&args).status.success());
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    // And what it writes reads back through `wcon read`: 31 frames of 49 points.
    let o = run(&["wcon", "read", a.to_str().unwrap()]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("1 worm, 31 records"), "{out}");
    assert!(out.contains("49 points per skeleton"), "{out}");
}

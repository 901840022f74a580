//! `undulate export wcon`: schema-valid WCON that the project's reader reads back.

use std::process::Command;
use undulate_body::wcon::Wcon;

/// The repository's test data (data/README.md).
fn data() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data")
}

fn require_external() -> bool {
    std::env::var("UNDULATE_REQUIRE_EXTERNAL")
        .map(|v| v == "1")
        .unwrap_or(false)
}

#[test]
fn export_wcon_validates_and_reads_back() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("sub/worm.wcon");
    let o = Command::new(env!("CARGO_BIN_EXE_undulate"))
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
        Ok(r) if r.status.code() == Some(3) && !require_external() => eprintln!(
            "SKIPPED schema check: Python jsonschema not installed (pip install jsonschema)"
        ),
        Ok(r) => panic!(
            "schema validation failed: {}{}",
            String::from_utf8_lossy(&r.stdout),
            String::from_utf8_lossy(&r.stderr)
        ),
        Err(e) if !require_external() => {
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
    let o = Command::new(env!("CARGO_BIN_EXE_undulate"))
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
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--seconds-per-unit 0") && err.trim().lines().count() == 1,
        "{err}"
    );
}

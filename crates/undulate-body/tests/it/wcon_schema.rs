//! WCON output: the official schema (Python `jsonschema`), the spec's extra rules, and read-back.

use crate::support;
use serde_json::json;
use std::process::Command;
use undulate_body::posture::frame_indices;
use undulate_body::skeletons_of_run;
use undulate_body::wcon::{Wcon, WconScale};
use undulate_core::{Model, simulate};

fn document() -> (Wcon, Vec<undulate_body::posture::Skeleton>, Vec<f64>) {
    let mut model = Model::paper();
    model.simulation.t_end = 120.0;
    model.simulation.samples = 1201;
    let run = simulate(&model).unwrap();
    let frames = frame_indices(&run.trajectory.t, 80.0, 120.0, 2.0);
    let (_, body, sk) = skeletons_of_run(&model, &run.network, &run.trajectory, &frames).unwrap();
    let t: Vec<f64> = frames.iter().map(|&i| run.trajectory.t[i]).collect();
    let meta = json!({"software": {"name": "undulate", "version": undulate_core::VERSION, "featureID": "@undulate"}});
    let w = Wcon::from_skeletons(
        &t,
        &sk,
        body.length,
        &WconScale {
            seconds_per_time_unit: 0.1,
            mm_per_body_length: 1.2,
        },
        meta,
        json!({"model_fingerprint": model.fingerprint()}),
    )
    .unwrap();
    (w, sk, t)
}

/// Validates `path` against the official schema with Python's jsonschema. Ok(false) = skipped.
fn validate_with_jsonschema(path: &std::path::Path) -> Result<bool, String> {
    let schema = support::data().join("wcon/wcon_schema.json");
    let script = r#"
import json, sys
try:
    import jsonschema
except ImportError:
    sys.exit(3)
schema = json.load(open(sys.argv[1]))
doc = json.load(open(sys.argv[2]))
# The upstream schema is draft 4 (its $schema URI is unversioned here).
jsonschema.Draft4Validator.check_schema(schema)
errors = sorted(jsonschema.Draft4Validator(schema).iter_errors(doc), key=lambda e: list(e.path))
for e in errors[:5]:
    print("/".join(map(str, e.path)), e.message[:200])
sys.exit(1 if errors else 0)
"#;
    let out = match Command::new("python3")
        .arg("-c")
        .arg(script)
        .arg(&schema)
        .arg(path)
        .output()
    {
        Ok(o) => o,
        Err(e) => {
            return if crate::external::required() {
                Err(format!("python3 not runnable: {e}"))
            } else {
                Ok(false)
            };
        }
    };
    match out.status.code() {
        Some(0) => Ok(true),
        Some(3) if !crate::external::required() => Ok(false),
        _ => Err(format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        )),
    }
}

#[test]
fn validates_against_the_official_schema() {
    let (w, _, _) = document();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("worm.wcon");
    std::fs::write(&path, w.to_json_string()).unwrap();
    match validate_with_jsonschema(&path) {
        Ok(true) => {}
        Ok(false) => eprintln!(
            "SKIPPED: python3 with jsonschema not found (pip install jsonschema); set UNDULATE_REQUIRE_EXTERNAL=1 to require it"
        ),
        Err(e) => panic!("WCON fails the schema: {e}"),
    }
    // The schema must be able to fail: a record without x is rejected.
    let mut bad = w.to_json();
    bad["data"][0].as_object_mut().unwrap().remove("x");
    let bad_path = dir.path().join("bad.wcon");
    std::fs::write(&bad_path, bad.to_string()).unwrap();
    if let Ok(true) | Err(_) = validate_with_jsonschema(&path) {
        assert!(
            validate_with_jsonschema(&bad_path).is_err(),
            "the schema check accepted a record without x"
        );
    }
}

#[test]
fn meets_the_spec_rules_and_reads_back() {
    let (w, sk, t) = document();
    let text = w.to_json_string();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    // rules the schema does not check
    let rec = &v["data"][0];
    assert!(v["data"].as_array().unwrap().len() == 1, "one data record");
    assert!(rec["id"].is_string(), "ids are strings");
    let ts = rec["t"].as_array().expect("t is an array");
    let (xs, ys) = (rec["x"].as_array().unwrap(), rec["y"].as_array().unwrap());
    assert_eq!(xs.len(), ts.len());
    assert_eq!(ys.len(), ts.len());
    for (x, y) in xs.iter().zip(ys) {
        assert_eq!(x.as_array().unwrap().len(), 49);
        assert_eq!(y.as_array().unwrap().len(), 49);
    }
    assert_eq!(rec["head"], "L");
    assert_eq!(v["units"], json!({"t": "s", "x": "mm", "y": "mm"}));
    assert_eq!(v["metadata"]["software"]["name"], "undulate");
    // read back with the project's reader
    let r = Wcon::parse(&text).unwrap();
    assert_eq!(r.data.len(), 1);
    let d = &r.data[0];
    assert_eq!(d.id, "1");
    assert_eq!(d.t.len(), t.len());
    for (i, s) in sk.iter().enumerate() {
        assert!((d.t[i] - t[i] * 0.1).abs() < 1e-12);
        for k in 0..49 {
            assert!(
                (d.x[i][k] - 1.2 * s.points[k][0]).abs() <= 0.6e-7,
                "x rounding"
            );
            assert!((d.y[i][k] - 1.2 * s.points[k][1]).abs() <= 0.6e-7);
        }
        // head first, at the origin
        assert_eq!((d.x[i][0], d.y[i][0]), (0.0, 0.0));
    }
    assert_eq!(
        r.extra["@undulate"]["model_fingerprint"]
            .as_str()
            .map(str::len),
        Some(16)
    );
}

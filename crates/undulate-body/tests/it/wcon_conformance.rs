//! The WCON conformance suite: every file of `data/wcon/conformance/` (the format's own test
//! files, see its README) read by [`undulate_body::wcon::read_path`], each checked against what
//! its `comment` says a correct reader makes of it; then files the spec forbids, which must give
//! an error naming the file and the field; then the exporter's output read back.

use crate::support;
use serde_json::{Value, json};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use undulate_body::wcon::{WconError, WconFile, Worm, read_path};

fn dir() -> PathBuf {
    support::data().join("wcon/conformance")
}

fn read(rel: &str) -> WconFile {
    read_path(&dir().join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

fn worm<'a>(w: &'a WconFile, id: &str) -> &'a Worm {
    w.worms
        .iter()
        .find(|x| x.id == id)
        .unwrap_or_else(|| panic!("no worm {id}"))
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * (1.0 + b.abs())
}

fn spine(v: &[Option<f64>]) -> Vec<f64> {
    v.iter()
        .map(|x| x.expect("no missing values here"))
        .collect()
}

fn assert_spine(got: &[Option<f64>], want: &[f64], what: &str) {
    let g = spine(got);
    assert_eq!(g.len(), want.len(), "{what}: {g:?} vs {want:?}");
    for (a, b) in g.iter().zip(want) {
        assert!(close(*a, *b), "{what}: {g:?} vs {want:?}");
    }
}

/// Every `.wcon` and `.zip` file of the suite, relative to its folder.
fn all_files() -> BTreeSet<String> {
    fn walk(base: &Path, d: &Path, out: &mut BTreeSet<String>) {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(base, &p, out);
            } else if p.extension().is_some_and(|x| x == "wcon" || x == "zip") {
                out.insert(
                    p.strip_prefix(base)
                        .unwrap()
                        .to_string_lossy()
                        .replace('\\', "/"),
                );
            }
        }
    }
    let mut out = BTreeSet::new();
    walk(&dir(), &dir(), &mut out);
    out
}

/// Checks one file against its stated expectation; returns false for a file with none here.
fn check(rel: &str) -> bool {
    let w = read(rel);
    match rel {
        "minimal.wcon" | "minimalzipped.wcon.zip" => {
            assert!(w.worms.is_empty());
            assert_eq!(w.units["t"], "s");
        }
        "intermediate.wcon" | "intermediatezipped.wcon.zip" => {
            assert_eq!(w.worms.len(), 2);
            let a = worm(&w, "1");
            assert_eq!(a.t, vec![0.0, 1.0], "worm 1's two entries merged");
            assert_spine(&a.x[1], &[0.3, 0.6, 0.9, 1.2, 1.5], "x at t=1");
            assert_eq!(worm(&w, "2").t, vec![1.0]);
            assert_eq!(w.metadata.as_ref().unwrap()["strain"], "N2");
        }
        "maximal_0.wcon" | "maximal_1.wcon" | "maximal_2.wcon" | "maximalzipped.wcon.zip" => {
            // Three linked chunks (`files`), whichever is opened; the same record in each.
            assert_eq!(w.files.len(), 3, "{:?}", w.files);
            assert_eq!(w.worms.len(), 1);
            let a = worm(&w, "3");
            assert_eq!(a.t, vec![1.3]);
            assert_spine(&a.x[0], &[3.0, 4.0], "x");
            assert_spine(&a.y[0], &[5.4, 3.0], "y");
        }
        "minimax.wcon" | "minimaxzipped.wcon.zip" => {
            let a = worm(&w, "1");
            assert_eq!(
                a.t,
                vec![1.3, 1.4, 1.5, 2.5],
                "five entries of worm 1 merged"
            );
            // t = 1.3: ox = 5000 mm, x = 1 mm; y in metres.
            assert_spine(&a.x[0], &[5001.0, 5001.0, 5001.0], "origin applied");
            assert_spine(&a.y[0], &[2000.0, 2000.0, 2000.0], "y in m -> mm");
            assert_eq!(a.x[2][0], None, "null stays null");
            assert!(close(a.x[2][1].unwrap(), 1216.14 + 5001.0));
            assert_eq!(a.x[3].len(), 6);
            assert_eq!(a.head[0].as_deref(), Some("R"));
            let b = worm(&w, "2");
            assert_eq!(b.ventral[1].as_deref(), Some("CW"));
            let m = w.metadata.as_ref().unwrap();
            assert!(
                close(m["humidity"].as_f64().unwrap(), 0.402),
                "% -> fraction"
            );
            assert!(close(m["age"].as_f64().unwrap(), 18.511 * 3600.0), "h -> s");
            assert_eq!(m["temperature"], 22.0);
            assert_eq!(w.custom["@OMG"], 5);
            assert!(
                !w.notes.is_empty(),
                "the two different records at t = 1.3 are noted"
            );
        }
        "multiworm.wcon" => {
            assert!(w.worms.len() > 20, "{}", w.worms.len());
            assert_eq!(
                worm(&w, "3111").t,
                vec![1.4],
                "an identical repeat collapses"
            );
            assert_spine(
                &worm(&w, "-11").y[0],
                &[234890.0, 265230.0, 235080.0],
                "y in m",
            );
        }
        "offset_and_centroid.wcon"
        | "offset_no_centroid_yes.wcon"
        | "offset_none.wcon"
        | "offset_only.wcon" => {
            // All four hold the same spine points; those with centroids, the same centroids.
            let a = worm(&w, "1");
            assert_spine(&a.x[0], &[6.5, 7.0, 7.5], "worm 1 x");
            assert_spine(&a.y[0], &[8.3, 8.0, 7.6], "worm 1 y");
            let b = worm(&w, "2");
            assert_eq!(b.t, vec![0.0, 0.1]);
            assert_spine(&b.x[1], &[6.6, 7.5], "worm 2 x");
            assert_spine(&b.y[1], &[6.2, 5.5], "worm 2 y");
            if rel.contains("centroid") {
                assert_spine(a.cx.as_ref().unwrap(), &[7.0], "worm 1 cx");
                assert_spine(a.cy.as_ref().unwrap(), &[8.0], "worm 1 cy");
                assert_spine(b.cx.as_ref().unwrap(), &[7.0, 7.1], "worm 2 cx");
                assert_spine(b.cy.as_ref().unwrap(), &[6.0, 5.9], "worm 2 cy");
            } else {
                assert!(a.cx.is_none());
            }
        }
        "perimeter_points.wcon" => {
            let a = worm(&w, "1");
            assert_spine(&a.x[0], &[6.5, 7.0, 7.5], "spine");
            assert_spine(
                &a.px.as_ref().unwrap()[0],
                &[6.5, 6.8, 7.2, 7.5, 7.3, 6.7],
                "px + ox",
            );
            assert_spine(
                &worm(&w, "2").py.as_ref().unwrap()[1],
                &[6.2, 5.9, 5.5, 5.7],
                "py + oy",
            );
        }
        "data/centroid.wcon" => {
            let a = worm(&w, "123");
            assert_spine(a.cx.as_ref().unwrap(), &[0.3], "cx");
            assert_spine(a.cy.as_ref().unwrap(), &[1.0], "cy");
        }
        "data/centroids.wcon" => {
            let a = worm(&w, "123");
            assert_spine(a.cx.as_ref().unwrap(), &[0.3, 0.4], "cx");
            assert_spine(a.cy.as_ref().unwrap(), &[1.0, 0.9], "cy");
        }
        "data/length-one-arrayed-single-array-xy.wcon"
        | "data/length-one-arrayed.wcon"
        | "data/singleton-xy.wcon"
        | "data/offset.wcon" => {
            let a = worm(&w, "123");
            assert_spine(&a.x[0], &[2.0], "x");
            assert_spine(&a.y[0], &[1.7], "y");
        }
        "data/offsets.wcon" => {
            let a = worm(&w, "123");
            for j in 0..2 {
                assert_spine(&a.x[j], &[2.0], "x");
                assert_spine(&a.y[j], &[1.7], "y");
            }
        }
        "data/perimeter.wcon" | "data/pixelwalk.wcon" | "data/spine.wcon" => {
            let a = worm(&w, "123");
            assert_eq!(a.x[0].len(), 5);
            assert!(
                close(a.x[0][2].unwrap(), 2.0) && close(a.y[0][2].unwrap(), 1.7),
                "centre"
            );
            if rel.contains("perimeter") {
                assert_eq!(a.px.as_ref().unwrap()[0].len(), 8);
            }
        }
        "data/spine-head-left.wcon" => assert_eq!(worm(&w, "123").head[0].as_deref(), Some("left")),
        "data/spine-head-right.wcon" => {
            assert_eq!(worm(&w, "123").head[0].as_deref(), Some("right"))
        }
        "data/spine-head-unknown.wcon" => assert_eq!(worm(&w, "123").head[0].as_deref(), Some("?")),
        "data/spine-ventral-ccw.wcon" => {
            assert_eq!(worm(&w, "123").ventral[0].as_deref(), Some("CCW"))
        }
        "data/spine-ventral-cw.wcon" => {
            assert_eq!(worm(&w, "123").ventral[0].as_deref(), Some("CW"))
        }
        "data/spine-ventral-unknown.wcon" => {
            assert_eq!(worm(&w, "123").ventral[0].as_deref(), Some("?"))
        }
        "data/string-id.wcon" => assert_eq!(w.worms[0].id, "wiggy"),
        "data/two-ids.wcon" => {
            assert_eq!(
                w.worms.iter().map(|x| x.id.as_str()).collect::<Vec<_>>(),
                ["123", "124"]
            );
            assert_spine(&worm(&w, "124").y[0], &[9.9], "y");
        }
        "data/two-times-arrayed-bare-xy.wcon"
        | "data/two-times-arrayed.wcon"
        | "data/two-times-separate.wcon" => {
            let a = worm(&w, "123");
            assert_eq!(a.t, vec![0.0, 1.0]);
            assert_spine(&a.x[1], &[2.1], "x + 0.1");
            assert_spine(&a.y[1], &[1.6], "y - 0.1");
        }
        "examples/all_movements.wcon" => {
            assert_eq!(w.worms.len(), 6);
            assert_eq!(
                worm(&w, "3").t,
                vec![0.0, 1.0, 2.0, 3.0],
                "four entries merged"
            );
        }
        "examples/all_times.wcon" => {
            assert_eq!(w.worms.len(), 6);
            assert_eq!(
                worm(&w, "3").t,
                vec![0.0, 1.0, 5.0, 11.0, 15.0, 16.0, 19.0, 26.0, 33.0, 34.0]
            );
        }
        "examples/count_animals.wcon" => {
            assert_eq!(w.worms.len(), 3);
            assert_eq!(worm(&w, "1").t, vec![0.0, 1.0, 2.0]);
        }
        _ if rel.starts_with("metadata/") => {
            let m = w.metadata.clone().unwrap_or(Value::Null);
            let expect: &[(&str, Value)] = match rel {
                "metadata/all-metadata.wcon" => &[
                    ("/temperature", json!(22.0)),
                    ("/humidity", json!(54000.0)),
                    ("/arena/size", json!(7400000.0)),
                    ("/age", json!(31557600.0 * 3600.0)),
                    ("/lab/PI", json!("Poseidon")),
                    (
                        "/software/settings",
                        json!([1, null, {"this is arbitrary": true}]),
                    ),
                ],
                "metadata/alt-arena-two-dimensions.wcon" => {
                    &[("/arena/size", json!([6000000.0, 9000000.0]))]
                }
                "metadata/alt-two-labs.wcon" => &[("/lab/1/name", json!("Skyholdings"))],
                "metadata/alt-two-softwares.wcon" => &[("/software/1/name", json!("Critias"))],
                "metadata/just-age.wcon" => &[("/age", json!(31557600.0 * 3600.0))],
                "metadata/no-metadata.wcon" => &[],
                _ => &[],
            };
            for (ptr, v) in expect {
                assert_eq!(m.pointer(ptr), Some(v), "{rel} {ptr}");
            }
            if rel == "metadata/no-metadata.wcon" {
                assert!(w.metadata.is_none());
            } else {
                assert!(w.metadata.is_some(), "{rel}: metadata kept");
            }
            assert_eq!(w.worms.len(), 1);
        }
        _ if rel.starts_with("units/length/") => {
            // x and y the same length (one foot), opposite signs, in every file.
            let a = &w.worms[0];
            assert_spine(&a.x[0], &[304.8], rel);
            assert_spine(&a.y[0], &[-304.8], rel);
        }
        _ if rel.starts_with("units/angle/") => {
            let theta = w.custom["@example"]["theta"].as_f64().unwrap();
            assert!(close(theta, std::f64::consts::FRAC_PI_4), "{rel}: {theta}");
            assert_eq!(w.units["theta"], "rad");
        }
        _ if rel.starts_with("units/temperature/") => {
            let c = w.metadata.as_ref().unwrap()["temperature"]
                .as_f64()
                .unwrap();
            assert!(close(c, 20.0), "{rel}: {c}");
        }
        _ if rel.starts_with("units/unitless/") => {
            let p = w.custom["@example"]["p"].as_f64().unwrap();
            assert!(close(p, 0.72), "{rel}: {p}");
        }
        "units/custom/q-is-one.wcon" => {
            // Every q converts (cm -> mm: 0.1 -> 1), except in settings, in units and under a
            // non-custom key of a custom block.
            let m = w.metadata.as_ref().unwrap();
            for ptr in [
                "/lab/@example/q",
                "/arena/@example/q",
                "/software/@example/q",
                "/@example/q",
                "/@example/@/q",
            ] {
                assert!(
                    close(m.pointer(ptr).unwrap().as_f64().unwrap(), 1.0),
                    "{ptr}"
                );
            }
            assert_eq!(
                m.pointer("/settings/q"),
                Some(&json!(1)),
                "settings untouched"
            );
            assert_eq!(
                m.pointer("/@example/inner/q"),
                Some(&json!(1)),
                "inner untouched"
            );
            assert!(close(
                m.pointer("/arena/size").unwrap().as_f64().unwrap(),
                60.0
            ));
            assert!(close(w.custom["@example"]["q"].as_f64().unwrap(), 1.0));
            let a = &w.worms[0];
            assert_eq!(a.t, vec![0.0, 1.0, 2.0]);
            let q: Vec<f64> = a.custom["@example"]["q"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            assert_eq!(q.len(), 3, "per-time custom data merged with the times");
            assert!(q.iter().all(|&v| close(v, 1.0)), "{q:?}");
            assert_eq!(w.units["x"], "mm");
        }
        _ => return false,
    }
    true
}

#[test]
fn every_conformance_file_reads_as_its_comment_says() {
    let files = all_files();
    assert!(
        files.len() > 90,
        "{} files: is data/wcon/conformance complete?",
        files.len()
    );
    let unchecked: Vec<&String> = files.iter().filter(|f| !check(f)).collect();
    assert!(
        unchecked.is_empty(),
        "files with no expectation here: {unchecked:?}"
    );
}

#[test]
fn the_four_offset_files_agree_point_for_point() {
    let all: Vec<WconFile> = [
        "offset_and_centroid",
        "offset_no_centroid_yes",
        "offset_none",
        "offset_only",
    ]
    .iter()
    .map(|f| read(&format!("{f}.wcon")))
    .collect();
    for w in &all[1..] {
        for (a, b) in w.worms.iter().zip(&all[0].worms) {
            assert_eq!(a.t, b.t);
            for (xa, xb) in a.x.iter().zip(&b.x) {
                for (p, q) in xa.iter().zip(xb) {
                    assert!(close(p.unwrap(), q.unwrap()));
                }
            }
        }
    }
}

/// A WCON text the spec forbids, and what the error must name.
const FORBIDDEN: &[(&str, &str, &str)] = &[
    ("[1, 2]", "", "the top level must be a JSON object"),
    (r#"{"data": []}"#, "units", "units is required"),
    (
        r#"{"units": {"t": "s", "x": "mm", "y": "mm"}}"#,
        "data",
        "data is required",
    ),
    (
        r#"{"units": {"t": "s"}, "data": [{"id": "1", "t": [0], "x": [1], "y": [1]}]}"#,
        "units.x",
        "units.x is required",
    ),
    (
        r#"{"units": {"t": "mm", "x": "mm", "y": "mm"}, "data": []}"#,
        "units.t",
        "is a length, but t must be a time",
    ),
    (
        r#"{"units": {"t": "s", "x": "msecond", "y": "mm"}, "data": []}"#,
        "units.x",
        "\"msecond\" is not a unit",
    ),
    (
        r#"{"units": {"t": "s", "x": 3, "y": "mm"}, "data": []}"#,
        "units.x",
        "must be a unit string",
    ),
    (
        r#"{"units": {"t": "s", "x": "mm", "y": "mm"}, "data": [{"t": [0], "x": [1], "y": [1]}]}"#,
        "data[0].id",
        "data[0].id is required",
    ),
    (
        r#"{"units": {"t": "s", "x": "mm", "y": "mm"}, "data": [{"id": "1", "t": [], "x": [], "y": []}]}"#,
        "data[0].t",
        "must not be empty",
    ),
    (
        r#"{"units": {"t": "s", "x": "mm", "y": "mm"}, "data": [{"id": "1", "t": [0, null], "x": [1, 2], "y": [1, 2]}]}"#,
        "data[0].t[1]",
        "not null",
    ),
    (
        r#"{"units": {"t": "s", "x": "mm", "y": "mm"}, "data": [{"id": "1", "t": [0, 1], "x": [[1], [2], [3]], "y": [1, 2]}]}"#,
        "data[0].x",
        "3 entries for 2 times",
    ),
    (
        r#"{"units": {"t": "s", "x": "mm", "y": "mm"}, "data": [{"id": "1", "t": [0], "x": [[1, 2]], "y": [[1]]}]}"#,
        "data[0]",
        "x[0] has 2 points but y[0] has 1",
    ),
    (
        r#"{"units": {"t": "s", "x": "mm", "y": "mm"}, "data": [{"id": "1", "t": [0], "x": ["a"], "y": [1]}]}"#,
        "data[0].x[0]",
        "expected a number",
    ),
    (
        r#"{"units": {"t": "s", "x": "mm", "y": "mm", "cx": "mm"}, "data": [{"id": "1", "t": [0], "x": [1], "y": [1], "cx": [1]}]}"#,
        "data[0]",
        "cx and cy must be given together",
    ),
    (
        r#"{"units": {"t": "s", "x": "mm", "y": "mm"}, "data": [{"id": "1", "t": [0], "x": [1], "y": [1], "ox": [1], "oy": [1]}]}"#,
        "units.ox",
        "units.ox is required",
    ),
    (
        r#"{"units": {"t": "s", "x": "mm", "y": "mm", "ox": "mm", "oy": "mm"}, "data": [{"id": "1", "t": [0, 1], "x": [1, 2], "y": [1, 2], "ox": [1], "oy": [1, 2]}]}"#,
        "data[0].ox",
        "1 entries for 2 times",
    ),
    (
        r#"{"units": {"t": "s", "x": "mm", "y": "mm"}, "data": [{"id": ["a"], "t": [0], "x": [1], "y": [1]}]}"#,
        "data[0].id",
        "single-valued",
    ),
    (
        r#"{"units": {"t": "s", "x": "m", "y": "mm"}, "data": [{"id": "1", "t": [0], "x": [1e306], "y": [1]}]}"#,
        "data[0].x[0][0]",
        "out of range once converted",
    ),
    (
        r#"{"units": {"t": "s", "x": "mm", "y": "mm"}, "files": {"next": ["../secret.wcon"]}, "data": []}"#,
        "files",
        "plain file name",
    ),
    (
        r#"{"units": {"t": "s", "x": "mm", "y": "mm"}, "files": {"next": ["missing-chunk.wcon"]}, "data": []}"#,
        "",
        "missing-chunk.wcon: cannot read",
    ),
    (
        r#"{"units": {"t": "s", "x": "mm", "y": "mm"}, "data": 3}"#,
        "data",
        "must be a record or an array of records",
    ),
    ("{\"units\": ", "", "not valid JSON"),
];

#[test]
fn files_the_spec_forbids_are_refused_naming_file_and_field() {
    let d = tempfile::tempdir().unwrap();
    for (i, (text, field, want)) in FORBIDDEN.iter().enumerate() {
        let p = d.path().join(format!("bad{i}.wcon"));
        std::fs::write(&p, text).unwrap();
        let e = read_path(&p).expect_err(text);
        let msg = e.to_string();
        assert!(
            msg.contains(&format!("bad{i}.wcon")) || msg.contains("missing-chunk"),
            "{msg}"
        );
        assert!(msg.contains(want), "{text}: {msg} should say {want}");
        assert!(!msg.contains('\n'), "{msg}");
        if let WconError::Field { field: f, .. } = &e {
            assert_eq!(f, field, "{text}: {msg}");
        }
    }
}

fn zip_of(path: &Path, files: &[(&str, &str)]) {
    use std::io::Write as _;
    let f = std::fs::File::create(path).unwrap();
    let mut z = zip::ZipWriter::new(f);
    for (name, text) in files {
        z.start_file(*name, zip::write::SimpleFileOptions::default())
            .unwrap();
        z.write_all(text.as_bytes()).unwrap();
    }
    z.finish().unwrap();
}

#[test]
fn archives_the_spec_forbids_are_refused() {
    let d = tempfile::tempdir().unwrap();
    let ok = r#"{"units": {"t": "s", "x": "mm", "y": "mm"}, "data": [{"id": "1", "t": [0], "x": [1], "y": [1]}]}"#;
    let cases: &[(&[(&str, &str)], &str)] = &[
        (&[], "the archive holds no files"),
        (
            &[("a.wcon", ok), ("b.wcon", ok)],
            "does not link through `files`: b.wcon",
        ),
        (
            &[("a.txt", ok)],
            "a.txt: files in a WCON archive must end in .wcon",
        ),
        (&[("a.wcon", "{")], "a.wcon: not valid JSON"),
    ];
    for (i, (files, want)) in cases.iter().enumerate() {
        let p = d.path().join(format!("z{i}.wcon.zip"));
        zip_of(&p, files);
        let e = read_path(&p).unwrap_err().to_string();
        assert!(
            e.contains(&format!("z{i}.wcon.zip")) && e.contains(want),
            "{e} should say {want}"
        );
    }
    let p = d.path().join("junk.wcon.zip");
    std::fs::write(&p, b"PK\x03\x04 not really").unwrap();
    let e = read_path(&p).unwrap_err().to_string();
    assert!(e.contains("not a readable zip archive"), "{e}");
    let e = read_path(&d.path().join("absent.wcon"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("absent.wcon: cannot read"), "{e}");
}

#[test]
fn the_reader_json_has_the_documented_shape() {
    let w = read("minimax.wcon");
    let j = w.to_json();
    let worms = j["worms"].as_array().unwrap();
    assert_eq!(j.as_object().unwrap().len(), 1);
    let first = worms[0].as_object().unwrap();
    assert_eq!(first.keys().collect::<Vec<_>>(), ["id", "t", "x", "y"]);
    assert_eq!(worms[0]["id"], "4");
    let one = worms.iter().find(|v| v["id"] == "1").unwrap();
    assert_eq!(one["x"][2][0], Value::Null, "null kept as null");
}

#[test]
fn what_the_exporter_writes_reads_back_to_the_same_skeletons() {
    use undulate_body::wcon::{WconExport, export_run};
    let mut model = undulate_core::Model::paper();
    model.simulation.t_end = 120.0;
    model.simulation.samples = 1201;
    let run = undulate_body::simulate(&model).unwrap();
    let p = undulate_core::output::Provenance::new(&model, "<test>", &[]);
    let opts = WconExport {
        frame_step: 2.0,
        from: Some(60.0),
        ..WconExport::default()
    };
    let doc = export_run(&model, &p, &run, &opts).unwrap();
    let d = tempfile::tempdir().unwrap();
    let path = d.path().join("worm.wcon");
    std::fs::write(&path, doc.to_json_string()).unwrap();
    let w = read_path(&path).unwrap();
    assert_eq!(w.worms.len(), 1);
    let (got, want) = (&w.worms[0], &doc.data[0]);
    assert_eq!(got.id, want.id);
    assert_eq!(got.t, want.t, "seconds, as written");
    assert_eq!(got.x.len(), want.x.len());
    for (gx, wx) in got.x.iter().zip(&want.x) {
        assert_eq!(gx.len(), undulate_body::posture::SKELETON_POINTS);
        assert_eq!(
            spine(gx),
            *wx,
            "bit for bit: millimetres in, millimetres out"
        );
    }
    for (gy, wy) in got.y.iter().zip(&want.y) {
        assert_eq!(spine(gy), *wy);
    }
    assert!(got.head.iter().all(|h| h.as_deref() == Some("L")));
    assert_eq!(w.metadata.as_ref().unwrap()["software"]["name"], "undulate");
    assert_eq!(w.custom["@undulate"]["model_source"], "<test>");
    // Zipped, the same.
    let z = d.path().join("worm.wcon.zip");
    zip_of(&z, &[("worm.wcon", &doc.to_json_string())]);
    assert_eq!(read_path(&z).unwrap().worms, w.worms);
}

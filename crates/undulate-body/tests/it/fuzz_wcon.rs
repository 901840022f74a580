//! Fuzzing the WCON reader (issue 21): generated documents (records of every shape the spec
//! describes, with hostile numbers, nulls, unit strings and ids), mutated copies of the
//! conformance files (bytes flipped, cut, duplicated, spliced), mutated zip archives, and
//! arbitrary unit strings go to [`read_str`], [`read_path`] and [`Unit::parse`]. The property: a
//! result or a one-line error naming the input, never a panic; what is read keeps the reader's
//! promises (times strictly increasing, one spine per time, x and y of equal length).
//!
//! Each property runs 2048 cases (256 for archives, which are written to files). A failing case
//! prints its seed and is kept, shrunk, in `tests/it/fuzz_wcon.proptest-regressions`, replayed
//! first on later runs.

use proptest::prelude::*;
use undulate_body::wcon::units::Unit;
use undulate_body::wcon::{WconFile, read_path, read_str};

#[path = "../../../../tests/support/mutate.rs"]
mod mutate;

/// `cases` cases; failures kept in `tests/it/fuzz_wcon.proptest-regressions` (replayed first). The
/// path is given outright: proptest's default looks for the crate's `lib.rs` beside the test.
fn config(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        failure_persistence: Some(Box::new(prop::test_runner::FileFailurePersistence::Direct(
            "tests/it/fuzz_wcon.proptest-regressions",
        ))),
        ..ProptestConfig::default()
    }
}

/// Valid documents, the seeds of the mutations.
const SEEDS: [&str; 6] = [
    include_str!("../../../../data/wcon/conformance/minimax.wcon"),
    include_str!("../../../../data/wcon/conformance/offset_and_centroid.wcon"),
    include_str!("../../../../data/wcon/conformance/perimeter_points.wcon"),
    include_str!("../../../../data/wcon/conformance/units/custom/q-is-one.wcon"),
    include_str!("../../../../data/wcon/conformance/data/two-times-arrayed-bare-xy.wcon"),
    include_str!("../../../../data/wcon/conformance/metadata/all-metadata.wcon"),
];

const NUMBERS: [&str; 16] = [
    "0",
    "1",
    "-1",
    "0.5",
    "1e-300",
    "1e300",
    "-1e308",
    "1.7976931348623157e308",
    "null",
    "12345678901234567890",
    "-0",
    "3.25",
    "1e-7",
    "2",
    "\"3\"",
    "true",
];

const UNITS: [&str; 18] = [
    "\"s\"",
    "\"mm\"",
    "\"m\"",
    "\"um\"",
    "\"0.04*s\"",
    "\"in/72\"",
    "\"1e300*m\"",
    "\"1e-300*mm\"",
    "\"ms\"",
    "\"msecond\"",
    "\"\"",
    "\"%\"",
    "\"mm^64\"",
    "\"(((m)))\"",
    "\"K\"",
    "\"s/0\"",
    "3",
    "\"µm\"",
];

fn number() -> impl Strategy<Value = String> {
    prop::sample::select(&NUMBERS[..]).prop_map(str::to_string)
}

fn numbers(max: usize) -> impl Strategy<Value = String> {
    prop::collection::vec(number(), 0..max).prop_map(|v| format!("[{}]", v.join(",")))
}

/// A per-time value: a number, or arrays and arrays of arrays of numbers.
fn per_time() -> impl Strategy<Value = String> {
    prop_oneof![
        number(),
        numbers(4),
        prop::collection::vec(numbers(4), 0..4).prop_map(|v| format!("[{}]", v.join(","))),
        Just("{}".to_string()),
    ]
}

fn record() -> impl Strategy<Value = String> {
    let id = prop::sample::select(&["\"1\"", "\"2\"", "1", "-0", "[\"a\"]", "null", "\"\""][..]);
    let extras = prop::collection::vec(
        (
            prop::sample::select(
                &[
                    "ox", "oy", "cx", "cy", "px", "py", "head", "ventral", "@c", "ptail",
                ][..],
            ),
            per_time(),
        ),
        0..4,
    );
    (
        id,
        per_time(),
        per_time(),
        per_time(),
        extras,
        any::<bool>(),
    )
        .prop_map(|(id, t, x, y, extras, drop_t)| {
            let mut s = format!("{{\"id\":{id},\"x\":{x},\"y\":{y}");
            if !drop_t {
                s += &format!(",\"t\":{t}");
            }
            for (k, v) in extras {
                s += &format!(",\"{k}\":{v}");
            }
            s + "}"
        })
}

/// A document from the spec's vocabulary with arbitrary values.
fn generated() -> impl Strategy<Value = String> {
    let units = prop::collection::vec(
        (
            prop::sample::select(&["t", "x", "y", "ox", "oy", "cx", "cy", "px", "py", "q"][..]),
            prop::sample::select(&UNITS[..]),
        ),
        0..8,
    );
    let files = prop::sample::select(
        &[
            "",
            ",\"files\":{\"current\":\"a.wcon\",\"next\":[\"b.wcon\"]}",
            ",\"files\":3",
            ",\"files\":{\"this\":\"_0\",\"next\":[\"_1\"]}",
        ][..],
    );
    (units, prop::collection::vec(record(), 0..5), files, any::<bool>()).prop_map(
        |(units, records, files, one)| {
            let u: Vec<String> = units.iter().map(|(k, v)| format!("\"{k}\":{v}")).collect();
            let data = if one && records.len() == 1 {
                records[0].clone()
            } else {
                format!("[{}]", records.join(","))
            };
            format!(
                "{{\"units\":{{{}}},\"metadata\":{{\"temperature\":20,\"settings\":{{}}}}{files},\"data\":{data}}}",
                u.join(",")
            )
        },
    )
}

fn mutated() -> impl Strategy<Value = String> {
    (prop::sample::select(&SEEDS[..]), mutate::edits())
        .prop_map(|(seed, e)| mutate::mutate_text(seed.as_bytes(), e))
}

/// The reader's promises about what it returns.
fn promises(w: &WconFile, text: &str) {
    for worm in &w.worms {
        assert!(!worm.t.is_empty(), "a worm without times from\n{text}");
        assert!(
            worm.t.windows(2).all(|p| p[0] < p[1]),
            "times not increasing from\n{text}"
        );
        assert!(worm.t.iter().all(|t| t.is_finite()), "{text}");
        assert_eq!(worm.x.len(), worm.t.len(), "{text}");
        assert_eq!(worm.y.len(), worm.t.len(), "{text}");
        assert_eq!(worm.head.len(), worm.t.len(), "{text}");
        for (x, y) in worm.x.iter().zip(&worm.y) {
            assert_eq!(x.len(), y.len(), "{text}");
            assert!(x.iter().chain(y).flatten().all(|v| v.is_finite()), "{text}");
        }
    }
    serde_json::to_string(&w.to_json()).expect("the reader's JSON serialises");
}

fn check(text: &str) {
    match read_str(text, "fuzz.wcon") {
        Ok(w) => promises(&w, text),
        Err(e) => {
            let m = e.to_string();
            assert!(
                !m.contains('\n'),
                "a multi-line error for\n{text}\n---\n{m}"
            );
            assert!(
                m.starts_with("fuzz.wcon"),
                "an error not naming the input: {m}"
            );
            assert!(m.len() < 2000, "an error of {} bytes", m.len());
        }
    }
}

proptest! {
    #![proptest_config(config(2048))]

    #[test]
    fn generated_documents_give_a_file_or_a_one_line_error(text in generated()) {
        check(&text);
    }

    #[test]
    fn mutated_documents_give_a_file_or_a_one_line_error(text in mutated()) {
        check(&text);
    }

    #[test]
    fn any_unit_string_parses_or_is_refused(s in "[a-zA-Z0-9µ%*/^().+ -]{0,12}") {
        if let Ok(u) = Unit::parse(&s) {
            prop_assert!(u.factor.is_finite() && u.factor > 0.0, "{s}: {u:?}");
            prop_assert!(u.zero.is_finite());
        }
    }
}

proptest! {
    // Each case writes a file: fewer of them.
    #![proptest_config(config(256))]

    #[test]
    fn mutated_archives_give_a_file_or_a_one_line_error(e in mutate::edits()) {
        let seed = include_bytes!("../../../../data/wcon/conformance/minimaxzipped.wcon.zip");
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("fuzz.wcon.zip");
        std::fs::write(&p, mutate::mutate(seed, e)).unwrap();
        match read_path(&p) {
            Ok(w) => promises(&w, "<archive>"),
            Err(e) => {
                let m = e.to_string();
                prop_assert!(!m.contains('\n'), "{m}");
                prop_assert!(m.contains("fuzz.wcon.zip"), "{m}");
            }
        }
    }
}

/// The seeds themselves are valid.
#[test]
fn the_seeds_are_valid_documents() {
    for s in SEEDS {
        read_str(s, "seed.wcon").unwrap_or_else(|e| panic!("{e}"));
    }
}

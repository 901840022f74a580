//! Fuzzing the oscilloscope CSV reader (issue 21): generated rows (header names, hostile
//! numbers, too few fields, CR/LF mixes) and mutated copies of a synthetic TBS1000-series export
//! (the real recordings are not redistributed) go to `parse_tektronix`. The property: a trace
//! whose times increase and whose samples are finite and on screen, or a one-line error naming
//! the file and line, never a panic.
//!
//! Each property runs the number of cases its `proptest_config` says. A failing case prints its seed
//! and is kept, shrunk, in `tests/it/fuzz_scope.proptest-regressions`, replayed first on later runs.

use proptest::prelude::*;
use undulate_circuit::scope::{CLIP_VOLTS, HEADER_ROWS, parse_tektronix};

#[path = "../../../../tests/support/mutate.rs"]
mod mutate;

/// `cases` cases; failures kept in `tests/it/fuzz_scope.proptest-regressions` (replayed first). The
/// path is given outright: proptest's default looks for the crate's `lib.rs` beside the test.
fn config(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        failure_persistence: Some(Box::new(prop::test_runner::FileFailurePersistence::Direct(
            "tests/it/fuzz_scope.proptest-regressions",
        ))),
        ..ProptestConfig::default()
    }
}

/// A TBS1052B-like export: 18 header rows, then samples of a square-ish wave, one clipped.
fn seed() -> String {
    let names = [
        "Record Length",
        "Sample Interval",
        "Trigger Point",
        "",
        "",
        "",
        "Source",
        "Vertical Units",
        "Vertical Scale",
        "Vertical Offset",
        "Horizontal Units",
        "Horizontal Scale",
        "Pt Fmt",
        "Yzero",
        "Probe Atten",
        "Model Number",
        "Serial Number",
        "Firmware Version",
    ];
    let values = [
        "4.000000e+01",
        "1.000000e-03",
        "0.000000e+00",
        "",
        "",
        "",
        "CH1",
        "V",
        "5.000000e+00",
        "0.000000e+00",
        "s",
        "5.000000e-03",
        "Y",
        "0.000000e+00",
        "1.000000e+01",
        "TBS1052B",
        "C010101",
        "FV:v4.00",
    ];
    let mut s = String::new();
    for i in 0..40 {
        let (n, v) = if i < HEADER_ROWS {
            (names[i], values[i])
        } else {
            ("", "")
        };
        let volts = if i == 3 {
            -25.6
        } else if (i / 7) % 2 == 0 {
            4.2
        } else {
            -3.1
        };
        s += &format!("{n},{v},,{:.6},{volts:.5},\r\n", i as f64 * 1e-3);
    }
    s
}

const FIELDS: [&str; 14] = [
    "",
    "0",
    "-25.6",
    "25.6",
    "1e-3",
    "nan",
    "inf",
    "1e308",
    "Record Length",
    "Sample Interval",
    "Source",
    "abc",
    "-0",
    "4.000000e+01",
];

fn generated() -> impl Strategy<Value = String> {
    prop::collection::vec(
        (
            prop::collection::vec(prop::sample::select(&FIELDS[..]), 0..7),
            prop::sample::select(&["\n", "\r\n", "\r", ""][..]),
        ),
        0..30,
    )
    .prop_map(|rows| {
        rows.into_iter()
            .map(|(f, end)| f.join(",") + end)
            .collect::<String>()
    })
}

fn mutated() -> impl Strategy<Value = String> {
    (Just(seed()), mutate::edits())
        .prop_map(|(seed, edits)| mutate::mutate_text(seed.as_bytes(), edits))
}

fn check(text: &str) {
    match parse_tektronix(text, "fuzz.csv") {
        Ok(tr) => {
            assert!(tr.rows > 0);
            assert_eq!(tr.t.len(), tr.v.len());
            assert_eq!(tr.t.len() + tr.clipped, tr.rows);
            assert!(tr.t.windows(2).all(|w| w[0] < w[1]), "{text}");
            assert!(tr.v.iter().all(|v| v.is_finite() && v.abs() < CLIP_VOLTS));
            let _ = tr.time_step();
        }
        Err(e) => {
            let m = e.to_string();
            assert!(
                !m.contains('\n'),
                "a multi-line error for\n{text}\n---\n{m}"
            );
            assert!(
                m.starts_with("fuzz.csv:"),
                "an error not naming file and line: {m}"
            );
        }
    }
}

proptest! {
    #![proptest_config(config(1024))]

    #[test]
    fn generated_exports_give_a_trace_or_a_one_line_error(text in generated()) {
        check(&text);
    }

    #[test]
    fn mutated_exports_give_a_trace_or_a_one_line_error(text in mutated()) {
        check(&text);
    }
}

/// The seed is a valid export.
#[test]
fn the_seed_is_a_valid_export() {
    let tr = parse_tektronix(&seed(), "seed.csv").unwrap();
    assert_eq!((tr.rows, tr.clipped), (40, 1));
    assert_eq!(tr.source, "CH1");
}

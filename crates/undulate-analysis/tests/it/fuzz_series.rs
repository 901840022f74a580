//! Fuzzing the series readers (issue 21): generated CSV text (header names, hostile numbers, BOMs,
//! comments, ragged rows, quotes) and mutated copies of a valid series go to `read_csv_series`;
//! mutated WCON series to `wcon_series`; and every accepted series of a few hundred samples to
//! the Rosenstein estimate behind `undulate lyapunov`. The property: a series (and an exponent
//! or an error) or a one-line error naming the input, never a panic.
//!
//! Each property runs the number of cases its `proptest_config` says. A failing case prints its seed
//! and is kept, shrunk, in `tests/it/fuzz_series.proptest-regressions`, replayed first on later runs.

use proptest::prelude::*;
use undulate_analysis::lyapunov::{RosensteinOptions, rosenstein};
use undulate_analysis::series::{read_csv_series, uniform_dt, wcon_series};

#[path = "../../../../tests/support/mutate.rs"]
mod mutate;

/// `cases` cases; failures kept in `tests/it/fuzz_series.proptest-regressions` (replayed first). The
/// path is given outright: proptest's default looks for the crate's `lib.rs` beside the test.
fn config(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        failure_persistence: Some(Box::new(prop::test_runner::FileFailurePersistence::Direct(
            "tests/it/fuzz_series.proptest-regressions",
        ))),
        ..ProptestConfig::default()
    }
}

fn seed() -> String {
    let mut s = String::from("\u{feff}t,x,y\n# sampled at 20 Hz\n");
    for i in 0..300 {
        let t = i as f64 * 0.05;
        s += &format!(
            "{t},{},{}\n",
            (1.3 * t).sin() + 0.4 * (0.31 * t).sin(),
            i % 7
        );
    }
    s
}

const CELLS: [&str; 16] = [
    "0",
    "1",
    "-1",
    "0.05",
    "1e308",
    "-1e308",
    "nan",
    "inf",
    "",
    "x",
    "t",
    "\"1\"",
    "\"a,b\"",
    "1e-320",
    "\u{feff}x",
    "#",
];

fn generated() -> impl Strategy<Value = String> {
    prop::collection::vec(
        (
            prop::collection::vec(prop::sample::select(&CELLS[..]), 0..4),
            prop::sample::select(&["\n", "\r\n", "\r"][..]),
        ),
        0..40,
    )
    .prop_map(|rows| {
        rows.into_iter()
            .map(|(c, end)| c.join(",") + end)
            .collect::<String>()
    })
}

fn one_line(m: &str, origin: &str, input: &str) {
    assert!(
        !m.contains('\n'),
        "a multi-line error for\n{input}\n---\n{m}"
    );
    assert!(m.starts_with(origin), "an error not naming the input: {m}");
}

fn check_csv(text: &str, column: &str) {
    match read_csv_series(text.as_bytes(), "fuzz.csv", column) {
        Ok(s) => {
            if let Some(t) = &s.t {
                assert_eq!(t.len(), s.x.len());
                let _ = uniform_dt(t, "fuzz.csv")
                    .map_err(|e| one_line(&e.to_string(), "fuzz.csv", text));
            }
            if (100..=400).contains(&s.x.len()) {
                let opts = RosensteinOptions {
                    emb_dim: Some(3),
                    lag: Some(2),
                    min_tsep: Some(10),
                    ..RosensteinOptions::default()
                };
                if let Ok(r) = rosenstein(&s.x, 0.05, &opts) {
                    assert!(!r.lyapunov_max.is_nan(), "a NaN exponent from\n{text}");
                }
            }
        }
        Err(e) => one_line(&e.to_string(), "fuzz.csv", text),
    }
}

proptest! {
    #![proptest_config(config(512))]

    #[test]
    fn generated_csv_gives_a_series_or_a_one_line_error(text in generated(), col in prop::sample::select(&["x", "t", "y", ""][..])) {
        check_csv(&text, col);
    }

    #[test]
    fn mutated_csv_gives_a_series_or_a_one_line_error(e in mutate::edits()) {
        check_csv(&mutate::mutate_text(seed().as_bytes(), e), "x");
    }

    #[test]
    fn mutated_wcon_gives_a_series_or_a_one_line_error(
        e in mutate::edits(),
        col in prop::sample::select(&["x[0]", "y[2]", "angle[3]", "a1", "x[99]", "b"][..]),
    ) {
        let seed = include_str!("../../../../data/wcon/conformance/minimax.wcon");
        let text = mutate::mutate_text(seed.as_bytes(), e);
        if let Ok(w) = undulate_body::wcon::read_str(&text, "fuzz.wcon") {
            match wcon_series(&w, "fuzz.wcon", col) {
                Ok(s) => prop_assert_eq!(s.t.map(|t| t.len()), Some(s.x.len())),
                Err(e) => one_line(&e.to_string(), "fuzz.wcon", &text),
            }
        }
    }
}

#[test]
fn the_seed_is_a_valid_series() {
    let s = read_csv_series(seed().as_bytes(), "seed.csv", "x").unwrap();
    assert_eq!(s.x.len(), 300);
    assert!((uniform_dt(s.t.as_ref().unwrap(), "seed.csv").unwrap() - 0.05).abs() < 1e-12);
}

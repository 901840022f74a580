//! Fuzzing the fit spec parser (issue 21): generated specs (sections and keys from the fit spec's
//! own vocabulary with hostile numbers and strings) and mutated copies of valid specs (bytes
//! flipped, cut, duplicated, spliced: the edits of `tests/support/mutate.rs`) go to
//! `FitSpec::parse`, and every accepted spec whose model is small has its starting point
//! evaluated as the optimiser's first candidate would be. The property: a spec or a one-line error
//! naming the file, never a panic; an evaluation gives predictions or a one-line reason.
//!
//! `PROPTEST_CASES` sets the number of cases (256 by default). A failing case prints its seed and
//! is kept, shrunk, in `tests/proptest-regressions/fuzz_spec.txt`, replayed first on every later run.

use proptest::prelude::*;
use undulate_fit::eval::evaluate;
use undulate_fit::spec::FitSpec;

#[path = "../../../../tests/support/mutate.rs"]
mod mutate;

/// A short model all generated specs start from, so that evaluating a candidate stays cheap.
const SET: &str =
    "set = [\"network.pairs=2\", \"simulation.t_end=60\", \"simulation.samples=121\"]\n";

/// Valid specs, the seeds of the mutations: a model fit to metrics, the same with the analysis
/// options and the time scale free, and a circuit fit to the scope setup's metrics.
const SEEDS: [&str; 3] = [
    "set = [\"network.pairs=2\", \"simulation.t_end=300\", \"simulation.samples=601\"]\nseed = 3\n[analysis]\nt_min = 20\n[[free]]\nkey = \"coupling.gap\"\nmin = 0.03\nmax = 0.1\n[[target]]\nmetric = \"period\"\nvalue = 30.0\nuncertainty = 1.0\n[optimizer]\ngenerations = 2\npopulation = 4\n",
    "set = [\"network.pairs=2\", \"simulation.t_end=300\", \"simulation.samples=601\"]\n[analysis]\nt_min = 20\n[[free]]\nkey = \"analysis.seconds_per_unit\"\nmin = 0.01\nmax = 0.1\nstart = 0.05\n[[free]]\nkey = \"neurons.head.alpha\"\nmin = 0.4\nmax = 0.6\n[[target]]\nmetric = \"comparison.0.model\"\nvalue = 0.45\nuncertainty = 0.15\n",
    "seed = 1\n[circuit]\nr_c = 10e6\nwindow = 0.5\n[[free]]\nkey = \"CH1.c2\"\ntolerance = 0.2\n[[free]]\nkey = \"CH2.r4\"\ntolerance = 0.05\n[[target]]\nmetric = \"period_s\"\nvalue = 0.54\nuncertainty = 0.001\n[optimizer]\ngenerations = 2\npopulation = 4\n",
];

const NUMBERS: [&str; 18] = [
    "0",
    "1",
    "-1",
    "0.05",
    "1e-20",
    "1e300",
    "-1e308",
    "inf",
    "-inf",
    "nan",
    "4000000000",
    "9223372036854775807",
    "-9223372036854775808",
    "0.2",
    "2",
    "1e6",
    "0.000001",
    "-0.25",
];

const STRINGS: [&str; 13] = [
    "\"\"",
    "\"data.csv\"",
    "\"x\"",
    "\"V0_v\"",
    "\"coupling.gap\"",
    "\"coupling.gpa\"",
    "\"CH1.c2\"",
    "\"CH3.c2\"",
    "\"period\"",
    "\"comparison.0.model\"",
    "\"x\\ny\"",
    "\"a,b\"",
    "\"é\"",
];

fn number() -> impl Strategy<Value = String> {
    prop::sample::select(&NUMBERS[..]).prop_map(str::to_string)
}

fn value() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => number(),
        3 => prop::sample::select(&STRINGS[..]).prop_map(str::to_string),
        1 => prop::collection::vec(number(), 0..3).prop_map(|v| format!("[{}]", v.join(", "))),
        1 => Just("true".to_string()),
        1 => Just("{ }".to_string()),
    ]
}

fn table(
    keys: &'static [&'static str],
    max: usize,
) -> impl Strategy<Value = Vec<(&'static str, String)>> {
    prop::collection::vec((prop::sample::select(keys), value()), 0..max)
}

/// A spec built from the fit spec's own sections and keys with arbitrary values.
fn generated() -> impl Strategy<Value = String> {
    (
        table(&["seed", "model", "description"][..], 3),
        prop::collection::vec(
            table(&["key", "min", "max", "start", "tolerance"][..], 5),
            0..3,
        ),
        prop::collection::vec(
            table(
                &[
                    "metric",
                    "value",
                    "uncertainty",
                    "trace",
                    "column",
                    "channel",
                ][..],
                5,
            ),
            0..3,
        ),
        table(
            &["generations", "population", "step", "hessian_step"][..],
            3,
        ),
        prop::option::of(table(&["r_c", "window", "ch1", "ch2"][..], 3)),
        table(&["t_min", "lyapunov_time", "seconds_per_unit"][..], 2),
    )
        .prop_map(|(top, free, targets, optimizer, circuit, analysis)| {
            let mut s = String::from(SET);
            let put = |s: &mut String, rows: &[(&str, String)]| {
                for (k, v) in rows {
                    s.push_str(&format!("{k} = {v}\n"));
                }
            };
            put(&mut s, &top);
            for f in &free {
                s.push_str("[[free]]\n");
                put(&mut s, f);
            }
            for t in &targets {
                s.push_str("[[target]]\n");
                put(&mut s, t);
            }
            s.push_str("[optimizer]\n");
            put(&mut s, &optimizer);
            if let Some(c) = &circuit {
                s.push_str("[circuit]\n");
                put(&mut s, c);
            }
            s.push_str("[analysis]\n");
            put(&mut s, &analysis);
            s
        })
}

/// A valid spec with a few byte-level edits.
fn mutated() -> impl Strategy<Value = String> {
    (prop::sample::select(&SEEDS[..]), mutate::edits())
        .prop_map(|(seed, edits)| mutate::mutate_text(seed.as_bytes(), edits))
}

fn one_line(what: &str, text: &str, m: &str) {
    assert!(
        !m.contains('\n'),
        "a multi-line {what} for\n{text}\n---\n{m}"
    );
}

fn check(text: &str) {
    // A measured trace that trace targets may name (relative paths resolve against the folder).
    let dir = tempfile::tempdir().unwrap();
    let mut csv = String::from("t,x\n");
    for i in 0..60 {
        csv.push_str(&format!("{},{}\n", i, (i as f64 * 0.2).sin()));
    }
    std::fs::write(dir.path().join("data.csv"), csv).unwrap();
    match FitSpec::parse(text, "fuzz.toml", Some(dir.path())) {
        Err(e) => {
            let m = e.to_string();
            one_line("error", text, &m);
            assert!(
                m.starts_with("fuzz.toml"),
                "an error not naming the file: {m}"
            );
        }
        Ok(spec) => {
            assert!(
                !spec.free.is_empty(),
                "an accepted spec with nothing free:\n{text}"
            );
            assert!(
                !spec.targets.is_empty(),
                "an accepted spec with no target:\n{text}"
            );
            for f in &spec.free {
                assert!(
                    f.min.is_finite() && f.max.is_finite() && f.min < f.max,
                    "accepted bounds {} .. {} for {}:\n{text}",
                    f.min,
                    f.max,
                    f.key
                );
                assert!(
                    (f.min..=f.max).contains(&f.start),
                    "a start outside the bounds for {}:\n{text}",
                    f.key
                );
            }
            // The first candidate the optimiser evaluates, when it is cheap: a small model, or a
            // short circuit window.
            let small = match &spec.circuit {
                Some(c) => c.window <= 1.0,
                None => spec.model_with(&[]).is_ok_and(|m| {
                    m.simulation.samples <= 2001
                        && m.simulation.t_end - m.simulation.t_start <= 300.0
                        && m.network.pairs <= 24
                        && spec.lyapunov_time <= 200.0
                }),
            };
            if small {
                let start: Vec<f64> = spec.free.iter().map(|f| f.start).collect();
                if let Err(m) = evaluate(&spec, &start) {
                    one_line("evaluation error", text, &m.to_string());
                }
            }
        }
    }
}

proptest! {
    #[test]
    fn generated_fit_specs_give_a_spec_or_a_one_line_error(text in generated()) {
        check(&text);
    }

    #[test]
    fn mutated_fit_specs_give_a_spec_or_a_one_line_error(text in mutated()) {
        check(&text);
    }
}

/// The seeds themselves are valid, and their starting points evaluate.
#[test]
fn the_seeds_are_valid_fit_specs() {
    for s in SEEDS {
        let spec = FitSpec::parse(s, "fuzz.toml", None).unwrap_or_else(|e| panic!("{e}\n{s}"));
        let start: Vec<f64> = spec.free.iter().map(|f| f.start).collect();
        evaluate(&spec, &start).unwrap_or_else(|e| panic!("{e}\n{s}"));
    }
}

//! Fuzzing the sweep spec parser (issue 21): generated specs (keys and values drawn from the
//! spec's own vocabulary and from hostile numbers and strings) and mutated copies of valid specs
//! (bytes flipped, cut, duplicated, spliced) go to `Spec::parse`, and every spec it accepts runs
//! its first run through the sweep's row computation when that run is small. The property: a
//! spec or a one-line error, never a panic; a run gives a row.
//!
//! `PROPTEST_CASES` sets the number of cases (256 by default; CI runs a few thousand). A failing
//! case prints its seed and is kept, shrunk, in `tests/proptest-regressions/fuzz_spec.txt`, which is
//! replayed first on every later run.

use proptest::prelude::*;
use undulate_sweep::runner::compute_rows;
use undulate_sweep::spec::Spec;

#[path = "../../../../tests/support/mutate.rs"]
mod mutate;

/// Valid specs, the seeds of the mutations.
const SEEDS: [&str; 4] = [
    "set = [\"simulation.t_end=40\", \"simulation.samples=81\"]\nbatch = 2\n[parameters]\n\"coupling.gap\" = { from = 0.03, to = 0.07, step = 0.02 }\n\"coupling.head_inhibition\" = [-0.15, -0.25]\n",
    "seed = 3\nset = [\"simulation.t_end=40\", \"simulation.samples=81\"]\n[noise]\nstrength = 0.05\nreplicates = 2\n[parameters]\n\"coupling.gap\" = [0.05]\n",
    "set = [\"simulation.t_end=40\", \"simulation.samples=81\"]\nintact = false\n[[lesions]]\nname = \"cut\"\nremove_gap_below = 6\n[[lesions]]\nname = \"quiet\"\nsilence = [\"D4\"]\n[parameters]\n\"network.pairs\" = { from = 4, to = 8, step = 4 }\n",
    "set = [\"simulation.t_end=40\", \"simulation.samples=81\"]\nengine = \"single\"\n[sample]\nruns = 3\nmethod = \"latin_hypercube\"\n[sample.ranges]\n\"coupling.gap\" = { from = 0.01, to = 0.1 }\n",
];

const KEYS: [&str; 14] = [
    "coupling.gap",
    "coupling.drive",
    "coupling.head_inhibition",
    "neurons.body.epsilon",
    "neurons.body.gamma",
    "neurons.body.alpha",
    "network.pairs",
    "simulation.t_end",
    "simulation.samples",
    "solver.rtol",
    "solver.max_steps",
    "noise.strength",
    "noise.dt",
    "coupling.gpa",
];

const NUMBERS: [&str; 22] = [
    "0",
    "1",
    "-1",
    "0.05",
    "1e-20",
    "-1e-20",
    "1e300",
    "-1e308",
    "1e308",
    "inf",
    "-inf",
    "nan",
    "4000000000",
    "9223372036854775807",
    "-9223372036854775808",
    "0.1",
    "2",
    "1e6",
    "3.5",
    "0.000001",
    "-0.25",
    "18446744073709551615",
];

const STRINGS: [&str; 6] = [
    "\"\"",
    "\"intact\"",
    "\"a,b\"",
    "\"x\\ny\"",
    "\"D4\"",
    "\"é\"",
];

fn number() -> impl Strategy<Value = String> {
    prop::sample::select(&NUMBERS[..]).prop_map(str::to_string)
}

fn value() -> impl Strategy<Value = String> {
    prop_oneof![
        number(),
        prop::sample::select(&STRINGS[..]).prop_map(str::to_string),
        prop::collection::vec(number(), 0..4).prop_map(|v| format!("[{}]", v.join(", "))),
        (number(), number(), number())
            .prop_map(|(a, b, c)| format!("{{ from = {a}, to = {b}, step = {c} }}")),
        Just("true".to_string()),
        Just("{ }".to_string()),
    ]
}

/// A spec built from the spec's own sections and keys with arbitrary values.
fn generated() -> impl Strategy<Value = String> {
    let top = prop::collection::vec(
        (
            prop::sample::select(
                &["seed", "batch", "engine", "intact", "model", "description"][..],
            ),
            value(),
        ),
        0..3,
    );
    let params = prop::collection::vec((prop::sample::select(&KEYS[..]), value()), 0..4);
    let noise = prop::collection::vec(
        (
            prop::sample::select(&["strength", "replicates", "dt", "neurons"][..]),
            value(),
        ),
        0..3,
    );
    let lesions = prop::collection::vec(
        (
            prop::sample::select(&STRINGS[..]),
            prop::sample::select(
                &[
                    "remove_gap_below = 6",
                    "remove_gap_below = -1",
                    "silence = [\"D4\"]",
                    "silence = [\"nope\"]",
                    "scale_gap_below = { pair = 8, factor = 0.5 }",
                    "scale_gap_below = { pair = 99, factor = nan }",
                    "alpha = [{ pair = 5, value = 0.49 }]",
                    "",
                ][..],
            ),
        ),
        0..3,
    );
    (top, params, noise, lesions).prop_map(|(top, params, noise, lesions)| {
        let mut s = String::from("set = [\"simulation.t_end=40\", \"simulation.samples=81\"]\n");
        for (k, v) in top {
            s.push_str(&format!("{k} = {v}\n"));
        }
        for (name, op) in lesions {
            s.push_str(&format!("[[lesions]]\nname = {name}\n{op}\n"));
        }
        if !noise.is_empty() {
            s.push_str("[noise]\n");
            for (k, v) in noise {
                s.push_str(&format!("{k} = {v}\n"));
            }
        }
        s.push_str("[parameters]\n");
        for (k, v) in params {
            s.push_str(&format!("\"{k}\" = {v}\n"));
        }
        s
    })
}

/// A valid spec with a few byte-level edits.
fn mutated() -> impl Strategy<Value = String> {
    (prop::sample::select(&SEEDS[..]), mutate::edits())
        .prop_map(|(seed, edits)| mutate::mutate_text(seed.as_bytes(), edits))
}

fn check(text: &str) {
    match Spec::parse(text, "fuzz.toml", None) {
        Err(e) => {
            let m = e.to_string();
            assert!(
                !m.contains('\n'),
                "a multi-line error for\n{text}\n---\n{m}"
            );
            assert!(
                m.starts_with("fuzz.toml"),
                "an error not naming the file: {m}"
            );
        }
        Ok(spec) => {
            // The runs of an accepted spec: the first one computed when it is small.
            let total = spec.total_runs();
            assert!(total > 0, "an accepted spec with no runs:\n{text}");
            let first = spec.run(0);
            let small = spec.run_model(&first).is_ok_and(|m| {
                m.simulation.samples <= 2001
                    && m.simulation.t_end - m.simulation.t_start <= 200.0
                    && m.network.pairs <= 24
            });
            if small {
                let rows = compute_rows(&spec, &[0]);
                assert!(
                    rows[0].iter().any(|(k, _)| k == "run"),
                    "a row without its run for\n{text}"
                );
            }
        }
    }
}

proptest! {
    #[test]
    fn generated_specs_give_a_spec_or_a_one_line_error(text in generated()) {
        check(&text);
    }

    #[test]
    fn mutated_specs_give_a_spec_or_a_one_line_error(text in mutated()) {
        check(&text);
    }
}

/// The seeds themselves are valid and run.
#[test]
fn the_seeds_are_valid_specs() {
    for s in SEEDS {
        let spec = Spec::parse(s, "fuzz.toml", None).unwrap_or_else(|e| panic!("{e}\n{s}"));
        assert_eq!(compute_rows(&spec, &[0]).len(), 1);
    }
}

/// Inputs the fuzzer found (each gave a multi-line error: a string value, a model path or a
/// swept value with a newline echoed into it).
#[test]
fn found_by_fuzzing() {
    for text in [
        "set = [\"simulation.t_end=40\", \"simulation.samples=81\"]\n[noise]\nstrength = \"x\\ny\"\n[parameters]\n",
        "set = [\"simulation.t_end=40\", \"simulation.samples=81\"]\nmodel = \"x\\ny\"\n[parameters]\n",
        "set = [\"simulation.t_end=40\", \"simulation.samples=81\"]\n[parameters]\n\"coupling.gap\" = \"x\\ny\"\n",
        "[[lesions]]\nname = \"x\\ny\"\nsilence = [\"a\\nb\"]\n[parameters]\n\"coupling.gap\" = [0.05]\n",
    ] {
        check(text);
    }
}

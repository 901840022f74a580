//! Fuzzing the model parser (issue 21): generated model files (the model's own sections and keys
//! with hostile numbers and strings), mutated copies of the paper's model (bytes flipped, cut,
//! duplicated, spliced) and generated `--set` strings go to `Model::from_toml_str`. The property:
//! a model that passes its own validation, or a one-line error naming the file, never a panic.
//!
//! Each property runs the number of cases its `proptest_config` says. A failing case prints its seed
//! and is kept, shrunk, in `tests/it/fuzz_model.proptest-regressions`, replayed first on later runs.

use proptest::prelude::*;
use undulate_core::Model;

#[path = "../../../../tests/support/mutate.rs"]
mod mutate;

/// `cases` cases; failures kept in `tests/it/fuzz_model.proptest-regressions` (replayed first). The
/// path is given outright: proptest's default looks for the crate's `lib.rs` beside the test.
fn config(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        failure_persistence: Some(Box::new(prop::test_runner::FileFailurePersistence::Direct(
            "tests/it/fuzz_model.proptest-regressions",
        ))),
        ..ProptestConfig::default()
    }
}

const KEYS: [&str; 16] = [
    "coupling.gap",
    "coupling.drive",
    "coupling.head_inhibition",
    "neurons.body.epsilon",
    "neurons.body.gamma",
    "neurons.head.alpha",
    "network.pairs",
    "simulation.t_end",
    "simulation.t_start",
    "simulation.samples",
    "solver.rtol",
    "solver.max_steps",
    "muscles.sigma",
    "body.length",
    "coupling.gpa",
    "nosuch",
];

const VALUES: [&str; 24] = [
    "0",
    "1",
    "-1",
    "0.05",
    "1e-20",
    "1e300",
    "1e999",
    "-1e308",
    "inf",
    "nan",
    "-nan",
    "4000000000",
    "9223372036854775807",
    "18446744073709551615",
    "2001",
    "0.1",
    "\"x\"",
    "\"x\\ny\"",
    "true",
    "[1, 2]",
    "{ a = 1 }",
    "",
    "1_000",
    "0x10",
];

fn set() -> impl Strategy<Value = String> {
    prop_oneof![
        (
            prop::sample::select(&KEYS[..]),
            prop::sample::select(&VALUES[..])
        )
            .prop_map(|(k, v)| format!("{k}={v}")),
        "[a-z._=0-9\" \\[\\]{}-]{0,24}",
    ]
}

/// A model file from the model's sections and keys with arbitrary values.
fn generated() -> impl Strategy<Value = String> {
    prop::collection::vec(
        (
            prop::sample::select(&KEYS[..]),
            prop::sample::select(&VALUES[..]),
        ),
        0..8,
    )
    .prop_map(|kv| {
        let mut s = String::new();
        for (k, v) in kv {
            match k.rsplit_once('.') {
                Some((section, key)) => s += &format!("[{section}]\n{key} = {v}\n"),
                None => s += &format!("{k} = {v}\n"),
            }
        }
        s
    })
}

/// The paper's model with a few byte-level edits.
fn mutated() -> impl Strategy<Value = String> {
    let seed = Model::paper().to_toml();
    (Just(seed), mutate::edits())
        .prop_map(|(seed, edits)| mutate::mutate_text(seed.as_bytes(), edits))
}

fn check(text: &str, sets: &[String]) {
    match Model::from_toml_str(text, "fuzz.toml", sets) {
        Ok(m) => {
            assert!(
                m.validate().is_ok(),
                "an accepted model fails validation:\n{text}\n{sets:?}"
            );
            // What it writes reads back as the same model.
            let again = Model::from_toml_str(&m.to_toml(), "again.toml", &[] as &[&str])
                .unwrap_or_else(|e| panic!("{e}\nfrom\n{text}\n{sets:?}"));
            assert_eq!(again.fingerprint(), m.fingerprint());
        }
        Err(e) => {
            let m = e.to_string();
            assert!(
                !m.contains('\n'),
                "a multi-line error for\n{text}\n{sets:?}\n---\n{m}"
            );
            assert!(m.len() < 2000, "an error of {} bytes: {m:.200}", m.len());
        }
    }
}

proptest! {
    #![proptest_config(config(1024))]

    #[test]
    fn generated_models_give_a_model_or_a_one_line_error(text in generated()) {
        check(&text, &[]);
    }

    #[test]
    fn mutated_models_give_a_model_or_a_one_line_error(text in mutated()) {
        check(&text, &[]);
    }

    #[test]
    fn set_strings_give_a_model_or_a_one_line_error(sets in prop::collection::vec(set(), 1..4)) {
        check("", &sets);
    }
}

/// A huge `--set` value gives a short error.
#[test]
fn a_huge_set_value_is_clipped_in_the_error() {
    let big = format!("coupling.gap={}", "9".repeat(5_000_000) + "x");
    let e = Model::from_toml_str("", "fuzz.toml", &[big])
        .unwrap_err()
        .to_string();
    assert!(e.len() < 1000, "{} bytes", e.len());
    assert!(e.contains("characters)"), "{e}");
}

/// Inputs the fuzzer found: a string value with a line break, echoed into the error as a
/// multi-line TOML string.
#[test]
fn found_by_fuzzing() {
    check("[coupling]\ngap = \"x\\ny\"\n", &[]);
    check("", &["coupling.gap=\"x\\ny\"".to_string()]);
    check("", &["coupling.gap=\"x\ny\"".to_string()]);
    let e = Model::from_toml_str("[coupling]\ngap = \"x\\ny\"\n", "m.toml", &[] as &[&str])
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("m.toml:2: coupling.gap = \"\"\"\\nx\\ny\"\"\""),
        "{e}"
    );
}

/// Found by fuzzing: `network.pairs = 4000000000` aborted in validation (it named 8e9 neurons)
/// before the memory check could refuse it.
#[test]
fn a_huge_pair_count_is_refused_not_an_abort() {
    let e = Model::from_toml_str("", "m.toml", &["network.pairs=4000000000"])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("network.pairs = 4000000000: at most 1000000"),
        "{e}"
    );
    assert!(Model::from_toml_str("", "m.toml", &["network.pairs=1000000"]).is_ok());
}

//! `undulate fit` from the command line: bad specs give one-line errors naming the file, key and
//! value; a fit writes a model that `undulate model check` accepts.

use crate::support::{fit, one_line, undulate, write};

/// Runs `fit` on spec text; returns whether it succeeded, and its stderr.
fn fit_text(text: &str) -> (bool, String) {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(dir.path(), "bad.toml", text);
    fit(&spec, &dir.path().join("out"), &[])
}

const GOOD_FREE: &str = "[[free]]\nkey = \"coupling.gap\"\nmin = 0.03\nmax = 0.08\n";
const GOOD_TARGET: &str = "[[target]]\nmetric = \"period\"\nvalue = 37.7\nuncertainty = 0.1\n";

fn assert_one_line_error(text: &str, wants: &[&str]) {
    let (ok, err) = fit_text(text);
    assert!(!ok, "accepted: {text}");
    one_line(&err, wants);
    assert!(err.contains("bad.toml"), "no file named: {err}");
}

#[test]
fn bad_specs_give_one_line_errors() {
    // Unknown key, with a suggestion: at the top and inside a table.
    assert_one_line_error(
        &format!("seeed = 1\n{GOOD_FREE}{GOOD_TARGET}"),
        &["unknown key `seeed`", "did you mean `seed`"],
    );
    assert_one_line_error(
        &format!("[[free]]\nkey = \"coupling.gap\"\nmin = 0.03\nmaxx = 0.08\n{GOOD_TARGET}"),
        &["free[0]", "unknown key `maxx`", "did you mean `max`"],
    );
    // Bounds reversed.
    assert_one_line_error(
        &format!("[[free]]\nkey = \"coupling.gap\"\nmin = 0.08\nmax = 0.03\n{GOOD_TARGET}"),
        &[
            "coupling.gap",
            "bounds reversed",
            "min = 0.08",
            "max = 0.03",
        ],
    );
    // Not a model key (with a suggestion), and a value the model refuses.
    assert_one_line_error(
        &format!("[[free]]\nkey = \"coupling.gapp\"\nmin = 0.03\nmax = 0.08\n{GOOD_TARGET}"),
        &[
            "coupling.gapp",
            "not a numeric model key",
            "did you mean `coupling.gap`",
        ],
    );
    assert_one_line_error(
        &format!("[[free]]\nkey = \"neurons.body.epsilon\"\nmin = -1\nmax = 0.1\n{GOOD_TARGET}"),
        &["neurons.body.epsilon", "bound -1"],
    );
    // Missing targets, a target without its value, an unknown unit component.
    assert_one_line_error(GOOD_FREE, &["no [[target]]"]);
    assert_one_line_error(
        &format!("{GOOD_FREE}[[target]]\nmetric = \"period\"\nuncertainty = 0.1\n"),
        &["target[0]", "missing `value`"],
    );
    assert_one_line_error(
        &format!("{GOOD_FREE}[[target]]\nvalue = 1\nuncertainty = 0.1\n"),
        &["target[0]", "missing `metric`"],
    );
    assert_one_line_error(
        &format!("{GOOD_FREE}[[target]]\nmetric = \"period\"\nvalue = 1\nuncertainty = 0\n"),
        &["target[0]", "uncertainty = 0"],
    );
    assert_one_line_error(
        "[circuit]\n[[free]]\nkey = \"CH2.c22\"\ntolerance = 0.2\n[[target]]\nmetric = \"lag_s\"\nvalue = -0.07\nuncertainty = 0.005\n",
        &["CH2.c22", "did you mean `c2`"],
    );
    // A metric that analyze does not report, found when the start is evaluated.
    assert_one_line_error(
        &format!(
            "set = [\"simulation.t_end=300\"]\n{GOOD_FREE}[[target]]\nmetric = \"perod\"\nvalue = 1\nuncertainty = 0.1\n"
        ),
        &["perod", "did you mean `period`"],
    );
}

#[test]
fn a_metric_fit_writes_a_model_that_passes_model_check() {
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("period.toml");
    std::fs::write(
        &spec,
        "set = [\"network.pairs=1\", \"simulation.t_end=400\", \"simulation.samples=4001\"]\n\
         [[free]]\nkey = \"neurons.head.epsilon\"\nmin = 0.06\nmax = 0.1\n\
         [[target]]\nmetric = \"period\"\nvalue = 35.0\nuncertainty = 0.05\n\
         [optimizer]\ngenerations = 15\npopulation = 6\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    let o = undulate()
        .arg("fit")
        .arg(&spec)
        .arg("-o")
        .arg(&out)
        .arg("--quiet")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("neurons.head.epsilon = "), "{stdout}");
    let rec: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("fit.json")).unwrap()).unwrap();
    let fitted = rec["targets"][0]["fitted"].as_f64().unwrap();
    assert!((fitted - 35.0).abs() < 0.05, "period {fitted}");
    assert_eq!(rec["program"], "undulate");
    let check = undulate()
        .args(["model", "check"])
        .arg(out.join("model.toml"))
        .output()
        .unwrap();
    assert!(
        check.status.success(),
        "{}",
        String::from_utf8_lossy(&check.stderr)
    );
}

#[test]
fn an_elastic_model_is_fitted_under_two_media_and_its_predictions_are_analyze_s() {
    // The closed loop (elastic body in water and on agar) is accepted by `undulate fit`, and
    // fit.json's per-condition predictions are what `undulate analyze` measures on the fitted
    // model under each condition.
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("media.toml");
    std::fs::write(
        &spec,
        "set = [\"body.mechanics=\\\"elastic\\\"\", \"simulation.t_end=150\"]\n\
         [[condition]]\nname = \"water\"\nset = [\"environment.medium=0\"]\n\
         [[condition]]\nname = \"agar\"\nset = [\"environment.medium=1\"]\n\
         [[free]]\nkey = \"body.kappa\"\ntolerance = 0.2\n\
         [[target]]\nmetric = \"locomotion.speed_mm_per_s\"\nvalue = 0.02\nuncertainty = 0.01\ncondition = \"water\"\n\
         [[target]]\nmetric = \"locomotion.speed_mm_per_s\"\nvalue = 0.1\nuncertainty = 0.01\ncondition = \"agar\"\n\
         [optimizer]\ngenerations = 2\npopulation = 4\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    let o = undulate()
        .arg("fit")
        .arg(&spec)
        .arg("-o")
        .arg(&out)
        .arg("--quiet")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rec: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("fit.json")).unwrap()).unwrap();
    assert!(
        rec["optimizer"]["integrator"]
            .as_str()
            .is_some_and(|s| !s.contains("ensemble")),
        "{}",
        rec["optimizer"]["integrator"]
    );
    let conds = rec["conditions"].as_array().unwrap();
    assert_eq!(conds.len(), 2);
    for (c, medium) in conds.iter().zip(["0", "1"]) {
        let predicted = c["predictions"]["locomotion.speed_mm_per_s"]
            .as_f64()
            .unwrap();
        let a = undulate()
            .arg("analyze")
            .arg(out.join("model.toml"))
            .args(["--set", &format!("environment.medium={medium}")])
            .args(["--lyapunov-time", "0", "--json"])
            .output()
            .unwrap();
        assert!(a.status.success(), "{}", String::from_utf8_lossy(&a.stderr));
        let report: serde_json::Value = serde_json::from_slice(&a.stdout).unwrap();
        let speed = report["locomotion"]["speed_mm_per_s"].as_f64().unwrap();
        // The same simulator and measurement: the same bits.
        assert_eq!(predicted, speed, "{}", c["name"]);
    }
    let (water, agar) = (
        conds[0]["predictions"]["locomotion.speed_mm_per_s"]
            .as_f64()
            .unwrap(),
        conds[1]["predictions"]["locomotion.speed_mm_per_s"]
            .as_f64()
            .unwrap(),
    );
    assert!(agar > 2.0 * water, "water {water}, agar {agar}");
}

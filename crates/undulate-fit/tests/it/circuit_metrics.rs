//! Circuit fits that target `circuit experiment` results (`head.period_s`, `head.lag_s`, ...):
//! an evaluation predicts exactly what the experiment reports for the candidate's model, and
//! bad metric names are one-line errors naming the target, before or at the start evaluation.

use undulate_circuit::experiments;
use undulate_fit::eval::{EvalError, Prediction, evaluate};
use undulate_fit::spec::FitSpec;

fn spec(targets: &str) -> Result<FitSpec, String> {
    let text = format!(
        "[circuit]\n[[free]]\nkey = \"circuit.vb_head\"\nmin = -0.5\nmax = 0.5\n{targets}\
         [optimizer]\ngenerations = 2\npopulation = 4\n"
    );
    FitSpec::parse(&text, "exp.toml", None).map_err(|e| e.to_string())
}

fn target(metric: &str) -> String {
    format!("[[target]]\nmetric = \"{metric}\"\nvalue = 0.5\nuncertainty = 0.01\n")
}

#[test]
fn an_experiment_metric_is_what_the_experiment_reports() {
    let spec = spec(&(target("head.period_s") + &target("head.lag_s"))).unwrap();
    let vb = 0.2;
    let out = evaluate(&spec, &[vb]).unwrap();
    // The reference: the experiment itself on the model with that bias.
    let mut model = undulate_core::Model::paper();
    model.circuit.vb_head = vb;
    let r = experiments::head(&model.circuit, model.coupling.head_inhibition, None).unwrap();
    let got: Vec<f64> = out
        .predictions
        .iter()
        .map(|p| match p {
            Prediction::Metric(v) => *v,
            Prediction::Trace(_) => panic!("a metric target"),
        })
        .collect();
    assert_eq!(got, vec![r.period_s, r.lag_s]);
    // The bias moves the period: the free key reaches the experiment.
    let at_zero = evaluate(&spec, &[0.0]).unwrap();
    assert!(matches!(at_zero.predictions[0], Prediction::Metric(v) if v != r.period_s));
    // No scope metric and no recordings: the scope setup is not simulated.
    assert!(out.scope.is_none());
}

#[test]
fn bad_experiment_metrics_are_one_line_errors() {
    let e = spec(&target("heda.lag_s")).unwrap_err();
    assert!(
        e.starts_with("exp.toml: target[0]")
            && e.contains("not a circuit metric")
            && e.contains("did you mean `head`")
            && !e.contains('\n'),
        "{e}"
    );
    let e = spec(&target("period")).unwrap_err();
    assert!(e.contains("did you mean `period_s`"), "{e}");
    let e = spec(&target("head.")).unwrap_err();
    assert!(e.contains("not a circuit metric"), "{e}");
    // A key the experiment does not report: found when a candidate is evaluated.
    let s = spec(&target("head.lagg_s")).unwrap();
    let e = evaluate(&s, &[0.0]).unwrap_err();
    assert!(
        matches!(&e, EvalError::UnknownMetric { name, nearest: Some(k), .. }
            if name == "head.lagg_s" && k == "head.lag_s"),
        "{e:?}"
    );
    let e = e.to_string();
    assert!(
        e.contains("head.lagg_s") && e.contains("did you mean `head.lag_s`") && !e.contains('\n'),
        "{e}"
    );
    // A key that is not a number (the circuit's scale, a word).
    let s = spec(&target("head.scale")).unwrap();
    let e = evaluate(&s, &[0.0]).unwrap_err();
    assert!(
        matches!(&e, EvalError::UndefinedMetric { name } if name == "head.scale"),
        "{e:?}"
    );
    let e = e.to_string();
    assert!(e.contains("head.scale") && e.contains("undefined"), "{e}");
}

//! The shipped circuit fit (fits/circuit_one_way.toml): each breadboard neuron's parts (C1, C2
//! within 20%, R1, R3, R4 within 5%) reproduce the authors' one-way-coupling recording: both
//! neurons' period and the 73 ms by which the driven neuron leads.

use std::path::PathBuf;
use undulate_fit::spec::FitSpec;
use undulate_fit::{Options, Summary, run};

#[test]
fn the_circuit_fit_reproduces_the_recorded_period_and_lag_within_the_tolerances() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let spec = FitSpec::load(&root.join("fits/circuit_one_way.toml")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let t0 = std::time::Instant::now();
    let rec = match run(&spec, &Options::new(dir.path().join("out"))).unwrap() {
        Summary::Done { record, .. } => record,
        s => panic!("{s:?}"),
    };
    eprintln!(
        "circuit fit: {:.1} s, chi2 {} (start {}), {} generations",
        t0.elapsed().as_secs_f64(),
        rec.objective,
        rec.start_objective,
        rec.optimizer.generations
    );
    assert_eq!(rec.fit, "circuit");
    for p in &rec.parameters {
        eprintln!(
            "  {} = {:.6e} +- {:?} ({:+.2}% from nominal)",
            p.key,
            p.value,
            p.uncertainty,
            100.0 * p.deviation_from_nominal
        );
        // Capacitors are 10-20% parts, resistors 5% parts: the fit stays inside both.
        let tolerance = if p.key.contains(".c") { 0.2 } else { 0.05 };
        assert!(
            p.deviation_from_nominal.abs() <= tolerance + 1e-12,
            "{} {:+.4} beyond +-{tolerance}",
            p.key,
            p.deviation_from_nominal
        );
    }
    for t in &rec.targets {
        eprintln!(
            "  {}: recording {:?}, nominal parts {:?}, fit {:?}",
            t.name, t.value, t.start, t.fitted
        );
    }
    let target = |name: &str| rec.targets.iter().find(|t| t.name == name).unwrap();
    let lag = target("lag_s");
    let (want, got) = (lag.value.unwrap(), lag.fitted.unwrap());
    assert!((want + 0.073).abs() < 0.001, "the recording's lag {want}");
    assert!(
        (got - want).abs() < 0.010,
        "fitted lag {got} against {want}"
    );
    // Both neurons at the recorded period: the pair is locked 1:1 as on the breadboard (a
    // fast driven neuron drifting past the driver can show any median lag).
    for name in ["period_s", "ch2_period_s"] {
        let period = target(name);
        let (want, got) = (period.value.unwrap(), period.fitted.unwrap());
        assert!(
            (got / want - 1.0).abs() < 0.005,
            "fitted {name} {got} against {want}"
        );
    }
    // The fitted model is a valid model file; the figure was drawn.
    let out = dir.path().join("out");
    let text = std::fs::read_to_string(out.join("model.toml")).unwrap();
    undulate_core::Model::from_toml_str(&text, "model.toml", &[] as &[&str]).unwrap();
    assert!(out.join("fit.png").is_file());
}

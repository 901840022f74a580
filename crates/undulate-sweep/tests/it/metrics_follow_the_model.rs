//! Every swept model key reaches every metric: a sweep row carries the metrics that `undulate
//! analyze` computes for the same model with the same `--set`.
//!
//! The two differ only in how the trajectory was made: the sweep integrates with the ensemble
//! DOPRI5 and computes its metrics from samples every 0.5 time units (`[metrics] dt`), `analyze`
//! with the model's own solver (DOP853) on its 0.1 grid. That separates them by at most 1e-4
//! relative in periods, lags and phase fractions, 1e-3 in sinusoidality and 2% in bending
//! amplitudes (the crossing search and the muscle filter on the coarser grid; see the runner's
//! `metrics_on_the_reduced_grid...` test), and by 5e-3 rad in `bending_phase`, the absolute phase
//! of the bending at the head's frequency, into which the two integrators' difference in spike
//! timing accumulates over the run (1.3e-3 rad at t = 1600). Those are the tolerances here.
//! Whether a key changes a metric is judged far outside them.

use undulate_analysis::wave::{WaveMetrics, WaveOptions};
use undulate_core::{Model, simulate};
use undulate_sweep::{metrics, runner, spec::Spec, table::Cell};

const BASE: [&str; 2] = ["simulation.t_end=1200", "coupling.gap=0.07"];

fn analyze(sets: &[String]) -> Vec<(String, Cell)> {
    let all: Vec<&str> = BASE
        .iter()
        .copied()
        .chain(sets.iter().map(String::as_str))
        .collect();
    let model = Model::load(None, &all).expect("valid model");
    let run = simulate(&model).expect("solves");
    let m = WaveMetrics::from_run(
        &run.trajectory,
        &run.network,
        &model.muscles,
        &WaveOptions::default(),
    );
    metrics::cells(&m)
}

fn sweep(key: &str, values: &str) -> Vec<Vec<(String, Cell)>> {
    let text = format!(
        "set = [{}]\n[parameters]\n\"{key}\" = {values}\n",
        BASE.map(|s| format!("\"{s}\"")).join(", ")
    );
    let spec = Spec::parse(&text, "keys.toml", None).expect("valid spec");
    let n = spec.total_runs();
    runner::compute_rows(&spec, &(0..n).collect::<Vec<_>>())
}

fn get(row: &[(String, Cell)], key: &str) -> Option<f64> {
    row.iter().find(|c| c.0 == key).and_then(|c| c.1.as_f64())
}

fn tolerance(key: &str) -> f64 {
    if key.contains("bending_amplitude") || key.starts_with("amplitude_profile") {
        2e-2
    } else if key.contains("bending_phase") {
        5e-3
    } else if key.contains("sinusoidality") {
        1e-3
    } else {
        1e-4
    }
}

/// The sweep's row agrees with `analyze` in every metric both report.
fn assert_agrees(row: &[(String, Cell)], reference: &[(String, Cell)], what: &str) -> usize {
    let mut compared = 0;
    for (k, cell) in reference {
        if k.starts_with("window") {
            continue;
        }
        let (Some(a), Some(s)) = (cell.as_f64(), get(row, k)) else {
            continue;
        };
        let tol = tolerance(k);
        assert!(
            (a - s).abs() <= tol * a.abs().max(1.0),
            "{what}: {k}: analyze {a}, sweep {s}"
        );
        compared += 1;
    }
    compared
}

#[test]
fn a_sweep_over_muscle_sigma_gives_the_bending_of_analyze() {
    let rows = sweep("muscles.sigma", "[2.0, 4.0, 8.0]");
    let mut amplitudes = Vec::new();
    for (row, sigma) in rows.iter().zip(["2.0", "4.0", "8.0"]) {
        let reference = analyze(&[format!("muscles.sigma={sigma}")]);
        assert_eq!(
            get(row, "pairs.3.locked"),
            Some(1.0),
            "sigma {sigma}: locked"
        );
        let compared = assert_agrees(row, &reference, &format!("muscles.sigma={sigma}"));
        assert!(compared > 50, "{compared} metrics compared");
        amplitudes.push(get(row, "pairs.3.bending_amplitude").expect("amplitude"));
    }
    // A wider filter smooths the drive more: the amplitude falls steadily with sigma.
    assert!(
        amplitudes[0] > 1.2 * amplitudes[1] && amplitudes[1] > 1.2 * amplitudes[2],
        "{amplitudes:?}"
    );
}

#[test]
fn every_key_that_feeds_a_metric_changes_the_sweep_row_as_it_changes_analyze() {
    // The keys that reach the metrics other than through the trajectory (the muscle filter), and
    // keys that reach them through the trajectory or the analysis window.
    let cases = [
        ("muscles.sigma", ["3.0", "6.0"]),
        ("muscles.truncate", ["4.0", "1.0"]),
        ("simulation.t_end", ["1200.0", "1600.0"]),
        ("coupling.gap", ["0.07", "0.08"]),
        ("neurons.body.alpha", ["0.47", "0.46"]),
    ];
    for (key, values) in cases {
        let rows = sweep(key, &format!("[{}, {}]", values[0], values[1]));
        let refs: Vec<_> = values
            .iter()
            .map(|v| analyze(&[format!("{key}={v}")]))
            .collect();
        for (row, (reference, v)) in rows.iter().zip(refs.iter().zip(values)) {
            assert_agrees(row, reference, &format!("{key}={v}"));
        }
        // Wherever analyze's metric moves well beyond the tolerance between the two values, the
        // sweep's moves the same way.
        let mut moved = 0;
        for (k, cell) in &refs[0] {
            let (Some(a0), Some(a1)) = (cell.as_f64(), get(&refs[1], k)) else {
                continue;
            };
            let tol = tolerance(k) * a0.abs().max(1.0);
            if (a1 - a0).abs() > 10.0 * tol {
                let (s0, s1) = (get(&rows[0], k).unwrap(), get(&rows[1], k).unwrap());
                assert!(
                    (s1 - s0).signum() == (a1 - a0).signum() && (s1 - s0).abs() > 5.0 * tol,
                    "{key}: {k} moves {a0} -> {a1} in analyze but {s0} -> {s1} in the sweep"
                );
                moved += 1;
            }
        }
        assert!(moved > 0, "{key} changes no metric");
    }
}

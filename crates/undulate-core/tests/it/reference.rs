//! The default model against the independent SciPy reference in `data/reference/`
//! (DOP853 at rtol = atol = 1e-12, its own error below 1e-6 over the grid).

use std::path::PathBuf;
use undulate_core::{Model, simulate};

/// The repository's test data (data/README.md).
fn data() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data")
}

/// Reads a numeric CSV with a header row.
fn read_csv(path: &std::path::Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text =
        std::fs::read_to_string(path).unwrap_or_else(|e| panic!("reading {}: {e}", path.display()));
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(|s| s.trim().to_string())
        .collect();
    let rows = lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            l.split(',')
                .map(|x| x.trim().parse::<f64>().unwrap())
                .collect()
        })
        .collect();
    (header, rows)
}

#[test]
fn default_model_matches_scipy_reference() {
    matches_reference(&["solver.rtol=1e-10", "solver.atol=1e-12"]);
}

/// The native DOPRI5 (5th order) needs a tenth of the tolerance for the same final-state
/// agreement: at rtol 1e-10 it is 7.6e-6 over the grid but 2.7e-6 at t = 2000.
#[test]
fn native_dopri5_matches_scipy_reference() {
    matches_reference(&[
        "solver.method=dopri5",
        "solver.rtol=1e-11",
        "solver.atol=1e-13",
    ]);
}

/// The cascade (the network block by block, `solver.path = "cascade"`) against the same
/// reference: at rtol 1e-11 its worst deviation is 3.2e-7 over the grid and 3.6e-8 at t = 2000.
#[test]
fn the_cascade_matches_scipy_reference() {
    matches_reference(&[
        "solver.method=dopri5",
        "solver.path=cascade",
        "solver.rtol=1e-11",
        "solver.atol=1e-14",
    ]);
}

/// At the tolerance the speed benchmark (`bench/compare_scipy.py`) picks for it, the native DOPRI5
/// is at least as close to the reference as the paper's odeint pipeline, whose worst deviation is
/// 6.35e-5 (measured by the benchmark). Its modes keep its accuracy falling steadily with the
/// tolerance, so this holds with a margin (4.5e-5; 6.3e-5 at rtol 4e-7).
#[test]
fn native_dopri5_at_the_benchmark_tolerance_is_as_close_as_odeint() {
    let (worst, _) = deviation(&[
        "solver.method=dopri5",
        "solver.rtol=3.162e-7",
        "solver.atol=3.162e-9",
    ]);
    assert!(worst.0 < 6.35e-5, "worst deviation {worst:?}");
}

/// The default model with `sets` (and any in `REF_SET`, split at whitespace) against the
/// reference: within 1e-4 over the grid and 1e-6 at t = 2000.
fn matches_reference(sets: &[&str]) {
    let (worst, worst_end) = deviation(sets);
    assert!(
        worst.0 < 1e-4,
        "worst deviation {:.3e} at t = {} in {}",
        worst.0,
        worst.1,
        worst.2
    );
    assert!(worst_end < 1e-6, "deviation at t = 2000: {worst_end:.3e}");
}

/// The worst deviation from the reference over the grid (with its time and column) and at
/// t = 2000, for the default model with `sets` and any in `REF_SET`.
fn deviation(sets: &[&str]) -> ((f64, f64, String), f64) {
    let (header, rows) = read_csv(&data().join("reference/trajectory_reference.csv"));
    assert_eq!(rows.len(), 2001);
    let extra: Vec<String> = std::env::var("REF_SET")
        .map(|s| s.split_whitespace().map(String::from).collect())
        .unwrap_or_default();
    let mut sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    sets.extend(extra);
    let model = Model::load(None, &sets).unwrap();
    eprintln!("{:?}", model.solver);
    let run = simulate(&model).unwrap();
    let traj = &run.trajectory;
    assert_eq!(traj.header(), header);
    // The reference is sampled at t = 0, 1, ..., 2000: every 10th of our 20001 samples.
    let mut worst = (0.0f64, 0.0, String::new());
    let mut worst_end = 0.0f64;
    for (r, row) in rows.iter().enumerate() {
        let i = r * 10;
        assert_eq!(traj.t[i], row[0]);
        let ours = traj.row(i);
        for c in 1..header.len() {
            let d = (ours[c] - row[c]).abs();
            if d > worst.0 {
                worst = (d, row[0], header[c].clone());
            }
            if r == rows.len() - 1 {
                worst_end = worst_end.max(d);
            }
        }
    }
    eprintln!(
        "worst deviation {:.3e} at t = {} in {}; at t = 2000: {:.3e}",
        worst.0, worst.1, worst.2, worst_end
    );
    (worst, worst_end)
}

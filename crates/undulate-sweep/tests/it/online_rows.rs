//! A sweep's rows from the online metrics (firings from the integrator's steps, the sweep's
//! path) against the rows of the sampled reference (the whole state on the metrics grid,
//! `WaveMetrics::from_run`), for locked, unlocked and lesioned runs and noisy replicates.
//!
//! Same trajectory (the observer only reads), so the steps, counts, booleans and nulls agree
//! exactly; periods, lags, phases and ratios to 1e-5 relative, the bending metrics (the sampled
//! computation fed the online period) to 1e-5 (see `undulate-analysis/tests/it/online_metrics.rs`
//! for the reasons). Noisy runs are measured from their samples on both paths: equal rows.

use undulate_sweep::runner::{MetricsPath, compute_rows_on};
use undulate_sweep::spec::Spec;
use undulate_sweep::table::Cell;

fn compare(text: &str, min_compared: usize, both_kinds: bool) {
    let spec = Spec::parse(text, "online.toml", None).expect("valid spec");
    let all: Vec<u64> = (0..spec.total_runs()).collect();
    let online = compute_rows_on(&spec, &all, MetricsPath::Online);
    let sampled = compute_rows_on(&spec, &all, MetricsPath::Sampled);
    let mut compared = 0;
    let mut locked = [0, 0];
    for (a, b) in online.iter().zip(&sampled) {
        assert_eq!(
            a.iter().map(|c| &c.0).collect::<Vec<_>>(),
            b.iter().map(|c| &c.0).collect::<Vec<_>>(),
            "the same columns in the same order"
        );
        for ((k, x), (_, y)) in a.iter().zip(b) {
            if k == "all_locked" {
                locked[usize::from(*x == Cell::Bool(true))] += 1;
            }
            match (x, y) {
                (Cell::F64(x), Cell::F64(y)) => {
                    assert!(
                        (x - y).abs() <= 1e-5 * x.abs().max(1.0),
                        "{k}: online {x}, sampled {y}"
                    );
                    compared += 1;
                }
                _ => assert_eq!(x, y, "{k}"),
            }
        }
    }
    assert!(compared >= min_compared, "{compared} numbers compared");
    if both_kinds {
        assert!(
            locked[0] > 0 && locked[1] > 0,
            "locked and unlocked rows: {locked:?}"
        );
    }
}

#[test]
fn online_rows_agree_with_the_sampled_rows_locked_unlocked_and_lesioned() {
    compare(
        "[parameters]\n\"coupling.gap\" = [0.03, 0.05, 0.07]\n\
         [[lesions]]\nname = \"cut\"\nremove_gap_below = 4\n",
        600,
        true,
    );
}

#[test]
fn noisy_replicates_give_the_same_rows_on_both_paths() {
    compare(
        "[parameters]\n\"coupling.gap\" = [0.03, 0.07]\n\
         [noise]\nstrength = 0.01\nreplicates = 2\n",
        200,
        false,
    );
}

//! Times `WaveMetrics::from_run` on the default model and on a locked chain (gap 0.07), on the
//! model's 0.1 grid and on the 0.5 grid sweeps use:
//! `cargo run --release -p undulate-analysis --features examples --example metrics_cost [REPEAT]`.

use std::time::Instant;
use undulate_analysis::wave::{WaveMetrics, WaveOptions};
use undulate_core::{Model, simulate};

fn main() {
    let repeat: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(5);
    for sets in [
        vec![],
        vec!["coupling.gap=0.07"],
        vec!["simulation.samples=4001"],
        vec!["coupling.gap=0.07", "simulation.samples=4001"],
    ] {
        let model = Model::load(None, &sets).expect("valid");
        let run = simulate(&model).expect("solves");
        let opts = WaveOptions::default();
        let mut best = f64::INFINITY;
        let mut locked = false;
        for _ in 0..repeat {
            let start = Instant::now();
            let m = WaveMetrics::from_run(&run.trajectory, &run.network, &model.muscles, &opts);
            best = best.min(start.elapsed().as_secs_f64());
            locked = m.all_locked;
        }
        println!(
            "{sets:?}: from_run {:.2} ms (all_locked {locked}), solve {:.2} ms",
            best * 1e3,
            run.trajectory.stats.wall_s * 1e3
        );
    }
}

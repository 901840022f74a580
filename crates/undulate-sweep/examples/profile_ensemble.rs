//! Solves `RUNS` default-network runs (gap 0.04..0.06) with the ensemble integrator on one thread
//! and prints runs/s, for profilers:
//! `cargo run --release -p undulate-sweep --example profile_ensemble -- 64 20001 [KEY=VALUE...]`.

use std::time::Instant;
use undulate_core::{Model, Network, grid_of};
use undulate_sweep::ensemble::{EnsembleSolver, Member};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let runs: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(64);
    let samples: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(20001);
    let models: Vec<Model> = (0..runs)
        .map(|i| {
            let gap = 0.04 + 0.02 * i as f64 / runs as f64;
            Model::from_toml_str(
                "",
                "profile",
                &[
                    vec![
                        format!("coupling.gap={gap}"),
                        format!("simulation.samples={samples}"),
                    ],
                    args.iter().skip(3).cloned().collect(),
                ]
                .concat(),
            )
            .expect("valid overrides")
        })
        .collect();
    let members: Vec<Member> = models
        .iter()
        .map(|m| {
            let net = Network::from_model(m).expect("default network");
            Member::new(&net, &net.initial_states(m))
        })
        .collect();
    let m0 = &models[0];
    let solver = EnsembleSolver::new(
        members[0].structure.clone(),
        grid_of(m0),
        m0.solver.rtol,
        m0.solver.atol,
    );
    // Best of three: the machine is shared.
    let mut wall = f64::INFINITY;
    let mut out = Vec::new();
    for _ in 0..3 {
        let start = Instant::now();
        out = solver.solve_all(&members);
        wall = wall.min(start.elapsed().as_secs_f64());
    }
    let steps: usize = out
        .iter()
        .map(|r| r.as_ref().expect("solves").stats.steps)
        .sum();
    let rejected: usize = out
        .iter()
        .map(|r| r.as_ref().expect("solves").stats.rejected_steps)
        .sum();
    println!(
        "{runs} runs, {samples} samples: {:.1} runs/s ({:.2} ms/run), {:.0} steps/run, {:.0} rejected/run",
        runs as f64 / wall,
        wall * 1e3 / runs as f64,
        steps as f64 / runs as f64,
        rejected as f64 / runs as f64
    );
}

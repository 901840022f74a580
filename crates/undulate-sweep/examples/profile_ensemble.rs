//! Solves `RUNS` default-network runs (gap 0.04..0.06) with the ensemble integrator on one thread
//! and prints runs/s and a checksum of every output bit, for profilers:
//! `cargo run --release -p undulate-sweep --features examples --example profile_ensemble -- 64 20001 [KEY=VALUE...]`
//! (`PROFILE_COLUMNS=1`: the samples in columns, as a sweep takes them).

use std::time::Instant;
use undulate_core::{Model, Network, grid_of};
use undulate_sweep::ensemble::{EnsembleSolver, Layout, Member};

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
    // Best of three: the machine is shared. Each run's buffer is handed back for a later run, as a
    // sweep does, so page faults of fresh buffers stay out of the timing.
    let mut wall = f64::INFINITY;
    let columns = std::env::var_os("PROFILE_COLUMNS").is_some();
    // Per member: steps, rejected steps, FNV-1a over every output bit (a change meant to keep the
    // results shows the same checksum).
    let mut seen = vec![(0usize, 0usize, 0u64); runs];
    for pass in 0..4 {
        // Three timed passes, then one that checksums (hashing is not the solver's cost).
        let check = pass == 3;
        let start = Instant::now();
        // One checksum for both layouts: rows, or columns as a sweep takes them (with
        // `PROFILE_COLUMNS` set), hashed in row order.
        let mut record = |i: usize, y: &[f64], stats: undulate_core::solver::SolveStats| {
            let mut h = 0xcbf2_9ce4_8422_2325u64;
            if check {
                let dim = y.len() / samples;
                for j in 0..samples {
                    for c in 0..dim {
                        let x = if columns {
                            y[c * samples + j]
                        } else {
                            y[j * dim + c]
                        };
                        h = (h ^ x.to_bits()).wrapping_mul(0x100_0000_01b3);
                    }
                }
            }
            seen[i] = (stats.steps, stats.rejected_steps, h);
        };
        let layout = if columns {
            Layout::Columns {
                width: 2 * members[0].structure.neurons,
            }
        } else {
            Layout::Rows
        };
        let mut source = members.iter().cloned().enumerate();
        solver.solve_stream(&mut || source.next(), layout, None, |i, r| {
            let r = r.expect("solves");
            record(i, &r.y, r.stats);
            Some(r.y)
        });
        if !check {
            wall = wall.min(start.elapsed().as_secs_f64());
        }
    }
    let steps: usize = seen.iter().map(|s| s.0).sum();
    let rejected: usize = seen.iter().map(|s| s.1).sum();
    let checksum = seen
        .iter()
        .fold(0u64, |acc, s| (acc ^ s.2).wrapping_mul(0x100_0000_01b3));
    println!(
        "{runs} runs, {samples} samples: {:.1} runs/s ({:.2} ms/run), {:.0} steps/run, {:.0} rejected/run, checksum {checksum:016x}",
        runs as f64 / wall,
        wall * 1e3 / runs as f64,
        steps as f64 / runs as f64,
        rejected as f64 / runs as f64
    );
}

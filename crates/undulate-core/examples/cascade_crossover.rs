//! Where the cascade pays: chains of `K` blocks of `m` neurons each (a ring of oscillators
//! coupled both ways, so each ring is one block; each ring drives the next through one
//! rectified coupling, and each ring's own time scale differs, so that the blocks spike on
//! their own schedules), whole against cascade at one tolerance, side by side, best of five.
//! Prints steps, evaluations times states, and the time ratio.
//!
//! `cargo run --release -p undulate-core --features examples --example cascade_crossover -- [RTOL [SAMPLES]]`

use std::time::Instant;
use undulate_core::coupling::{EdgeRole, Rectification};
use undulate_core::model::{Method, head_class};
use undulate_core::network::{Edge, Network, Neuron};
use undulate_core::solver::cascade::Cascade;
use undulate_core::solver::{Integrator, NativeIntegrator, Samples, SolverSettings, TimeGrid};
use undulate_core::system::NetworkSystem;

/// `blocks` rings of `m` oscillators; ring `b`'s epsilon is scaled by `1 + 0.37 b`.
fn chain_of_rings(blocks: usize, m: usize) -> (Network, Vec<(f64, f64)>) {
    let mut net = Network {
        neurons: Vec::new(),
        edges: Vec::new(),
    };
    let mut states = Vec::new();
    for b in 0..blocks {
        for i in 0..m {
            let mut params = head_class();
            params.epsilon *= 1.0 + 0.37 * b as f64;
            net.neurons.push(Neuron {
                name: format!("R{b}_{i}"),
                class: "head".into(),
                params,
                drive: 0.0,
                pair: None,
                side: None,
            });
            states.push((-1.5 + 3.0 * i as f64 / m as f64, 0.1 * b as f64));
        }
        let edge = |from, to, strength, rectification| Edge {
            from,
            to,
            strength,
            rectification,
            role: EdgeRole::Custom,
        };
        let base = b * m;
        if m > 1 {
            for i in 0..m {
                let j = (i + 1) % m;
                if m == 2 && i == 1 {
                    break;
                }
                net.edges
                    .push(edge(base + i, base + j, 0.05, Rectification::Plain));
                net.edges
                    .push(edge(base + j, base + i, 0.05, Rectification::Plain));
            }
        }
        if b > 0 {
            net.edges
                .push(edge(base - m, base, 0.02, Rectification::Rectified));
        }
    }
    (net, states)
}

fn best(f: &dyn Fn() -> Samples) -> (f64, Samples) {
    let mut t = f64::INFINITY;
    let mut last = None;
    for _ in 0..5 {
        let s0 = Instant::now();
        let s = f();
        t = t.min(s0.elapsed().as_secs_f64());
        last = Some(s);
    }
    (t, last.unwrap())
}

fn main() {
    let rtol: f64 = std::env::args()
        .nth(1)
        .map_or(1e-7, |r| r.parse().expect("a number"));
    let settings = SolverSettings {
        method: Method::Dopri5,
        rtol,
        atol: rtol * 1e-2,
        ..SolverSettings::tight()
    };
    let samples: usize = std::env::args()
        .nth(2)
        .map_or(5001, |r| r.parse().expect("a count"));
    let grid = TimeGrid::new(0.0, 2000.0, samples);
    println!("rtol {rtol:e}, t 0..2000, {samples} samples");
    for blocks in [2, 4, 8] {
        for m in [1, 4, 16, 64] {
            let (net, states) = chain_of_rings(blocks, m);
            let sys = NetworkSystem::new(&net);
            let y0 = sys.pack(&states);
            let cascade = Cascade::new(&net);
            assert_eq!(cascade.blocks(), blocks);
            let (tw, w) = best(&|| NativeIntegrator.solve(&sys, &y0, &grid, &settings).unwrap());
            let (tc, c) = best(&|| cascade.solve(&y0, &grid, &settings).unwrap());
            let dev =
                w.y.iter()
                    .zip(&c.y)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
            println!(
                "{blocks} blocks of {m:2}: whole {:8.2} ms {:6} steps | cascade {:8.2} ms {:6} steps ({:.2} of whole per block) | whole/cascade time {:.2} | difference {dev:.1e}",
                tw * 1e3,
                w.stats.steps,
                tc * 1e3,
                c.stats.steps,
                c.stats.steps as f64 / (blocks * w.stats.steps) as f64,
                tw / tc
            );
        }
    }
}

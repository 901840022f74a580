//! The cascade against the whole-system DOPRI5 on one model: steps, evaluations, best-of-five
//! wall time and the worst deviation from a DOP853 rtol 1e-12 solve, at several tolerances
//! (atol = rtol / 100; `PAIRS="3.2e-7:1e-11"` gives the whole system and the cascade each its
//! own rtol).
//!
//! `cargo run --release -p undulate-core --features examples --example cascade_compare -- [--set KEY=VALUE ...]`

use std::time::Instant;
use undulate_core::solver::cascade::Cascade;
use undulate_core::solver::{Integrator, NativeIntegrator, Samples, SolverSettings};
use undulate_core::{Model, Network, grid_of, model::Method, system::NetworkSystem};

fn main() {
    let sets: Vec<String> = std::env::args().skip(1).filter(|a| a != "--set").collect();
    let model = Model::load(None, &sets).expect("valid overrides");
    let net = Network::from_model(&model).expect("valid network");
    let sys = NetworkSystem::new(&net);
    let y0 = sys.pack(&net.initial_states(&model));
    let grid = grid_of(&model);
    let cascade = Cascade::new(&net);
    let sizes: Vec<usize> = cascade.block_neurons().map(|b| b.len()).collect();
    println!(
        "{} neurons, {} blocks {:?}",
        net.neurons.len(),
        cascade.blocks(),
        sizes
    );
    // `ONCE=whole` or `ONCE=cascade` with `RTOL`: one solve and nothing else, for instruction
    // counts (`valgrind --tool=callgrind --toggle-collect='*solve_with*'`).
    if let Ok(path) = std::env::var("ONCE") {
        let rtol: f64 = std::env::var("RTOL").map_or(1e-8, |r| r.parse().unwrap());
        let settings = SolverSettings {
            method: Method::Dopri5,
            rtol,
            atol: rtol * 1e-2,
            ..SolverSettings::from(&model.solver)
        };
        let s = match path.as_str() {
            "whole" => NativeIntegrator.solve(&sys, &y0, &grid, &settings).unwrap(),
            _ => cascade.solve(&y0, &grid, &settings).unwrap(),
        };
        println!("{path} rtol {rtol:e}: {:?}", s.stats);
        return;
    }
    let reference = NativeIntegrator
        .solve(
            &sys,
            &y0,
            &grid,
            &SolverSettings {
                rtol: 1e-12,
                atol: 1e-14,
                ..SolverSettings::tight()
            },
        )
        .expect("reference solves");
    let worst = |s: &Samples| {
        s.y.iter()
            .zip(&reference.y)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    };
    if std::env::var("PER_NEURON").is_ok() {
        let settings = SolverSettings {
            method: Method::Dopri5,
            rtol: std::env::var("RTOL").map_or(1e-9, |r| r.parse().unwrap()),
            atol: 1e-12,
            ..SolverSettings::from(&model.solver)
        };
        let c = match std::env::var("PER_NEURON").as_deref() {
            Ok("whole") => NativeIntegrator.solve(&sys, &y0, &grid, &settings).unwrap(),
            _ => cascade.solve(&y0, &grid, &settings).unwrap(),
        };
        let d = 2 * net.neurons.len();
        for k in 0..d {
            let mut worst = (0.0f64, 0usize);
            for i in 0..grid.samples {
                let e = (c.y[i * d + k] - reference.y[i * d + k]).abs();
                if e > worst.0 {
                    worst = (e, i);
                }
            }
            println!("{k}: {:.2e} at t {}", worst.0, grid.time(worst.1));
        }
    }
    // Pairs `RTOL_WHOLE:RTOL_CASCADE` (atol = rtol / 100) in `PAIRS`, else equal tolerances.
    let pairs: Vec<(f64, f64)> = std::env::var("PAIRS").map_or_else(
        |_| [1e-5, 1e-6, 1e-7, 1e-8, 1e-9].map(|r| (r, r)).to_vec(),
        |p| {
            p.split_whitespace()
                .map(|x| {
                    let (a, b) = x.split_once(':').expect("RTOL_WHOLE:RTOL_CASCADE");
                    (a.parse().unwrap(), b.parse().unwrap())
                })
                .collect()
        },
    );
    for (rtol, rtol_cascade) in pairs {
        let cascade_settings = SolverSettings {
            method: Method::Dopri5,
            rtol: rtol_cascade,
            atol: rtol_cascade * 1e-2,
            ..SolverSettings::from(&model.solver)
        };
        let settings = SolverSettings {
            method: Method::Dopri5,
            rtol,
            atol: rtol * 1e-2,
            ..SolverSettings::from(&model.solver)
        };
        let best = |f: &dyn Fn() -> Samples| {
            let mut t = f64::INFINITY;
            let mut last = None;
            for _ in 0..5 {
                let s0 = Instant::now();
                let s = f();
                t = t.min(s0.elapsed().as_secs_f64());
                last = Some(s);
            }
            (t, last.unwrap())
        };
        let (tw, w) = best(&|| NativeIntegrator.solve(&sys, &y0, &grid, &settings).unwrap());
        let (tc, c) = best(&|| cascade.solve(&y0, &grid, &cascade_settings).unwrap());
        println!(
            "rtol {rtol:e} / {rtol_cascade:e}: whole {:8.2} ms {:6} steps {:7} evals dev {:.2e} | cascade {:8.2} ms {:6} steps {:7} evals dev {:.2e} | whole/cascade time {:.2}",
            tw * 1e3,
            w.stats.steps,
            w.stats.rhs_evaluations,
            worst(&w),
            tc * 1e3,
            c.stats.steps,
            c.stats.rhs_evaluations,
            worst(&c),
            tw / tc
        );
    }
}

//! Prints the cost of solving the default model with each backend at a few tolerances.
//!
//! `cargo run --release -p undulate-core --features examples --example solve_stats`

use undulate_core::{Model, integrator_of, simulate_with};

fn main() {
    for backend in ["native", "crate"] {
        for (rtol, atol) in [(1e-6, 1e-9), (1e-9, 1e-11), (1e-10, 1e-12)] {
            let mut sets = vec![
                format!("solver.backend={backend}"),
                format!("solver.rtol={rtol:e}"),
                format!("solver.atol={atol:e}"),
            ];
            // Extra overrides from the command line, e.g. coupling.rectified=false.
            sets.extend(std::env::args().skip(1));
            let model = Model::load(None, &sets).expect("valid overrides");
            let run = simulate_with(&model, integrator_of(&model)).expect("solves");
            let s = run.trajectory.stats;
            println!(
                "{backend:6} rtol {rtol:e} atol {atol:e}: {:7.2} ms, {} steps, {} rejected, {} rhs evaluations, {:.1} ns/evaluation",
                s.wall_s * 1e3,
                s.steps,
                s.rejected_steps,
                s.rhs_evaluations,
                s.wall_s * 1e9 / s.rhs_evaluations as f64
            );
        }
    }
}

//! Solves the default model N times with the native integrator and nothing else, for profilers
//! (`valgrind --tool=callgrind target/release/examples/profile_solve 3 3e-9 3e-11`). A fourth
//! argument picks the integrator's instruction-set path: `baseline`, `avx2`, `avx512` or `detect`
//! (the default: what the integrator itself picks), a fifth the method: `dop853` (default) or
//! `dopri5`. `bench/compare_scipy.py` uses it for its in-process timings.

use undulate_core::isa::Isa;
use undulate_core::solver::{SolverSettings, native};
use undulate_core::{Model, Network, grid_of, system::NetworkSystem};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let runs: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(3);
    let rtol: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(3e-9);
    let atol: f64 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(3e-11);
    let isa = match args.get(4).map(String::as_str) {
        None | Some("detect") => Isa::detect(),
        Some("baseline") => Isa::Baseline,
        Some("avx2") => Isa::Avx2,
        Some("avx512") => Isa::Avx512,
        Some(other) => panic!("unknown instruction set {other}"),
    };
    let method = match args.get(5).map(String::as_str) {
        None | Some("dop853") => undulate_core::model::Method::Dop853,
        Some("dopri5") => undulate_core::model::Method::Dopri5,
        Some(other) => panic!("unknown native method {other}"),
    };
    let model = Model::paper();
    let net = Network::from_model(&model).expect("default model");
    let sys = NetworkSystem::new(&net);
    let y0 = sys.pack(&net.initial_states(&model));
    let settings = SolverSettings {
        rtol,
        atol,
        method,
        ..SolverSettings::tight()
    };
    let mut best = f64::INFINITY;
    let mut evals = 0;
    for _ in 0..runs {
        let s = native::solve_with(isa, &sys, &y0, &grid_of(&model), &settings).expect("solves");
        best = best.min(s.stats.wall_s);
        evals = s.stats.rhs_evaluations;
    }
    println!(
        "{}: best of {runs}: {:.2} ms, {evals} rhs evaluations, {:.1} ns/evaluation",
        isa.name(),
        best * 1e3,
        best * 1e9 / evals as f64
    );
}

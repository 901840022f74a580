//! Side-by-side speed of the crate path and the ensemble path, and how the ensemble scales.
//!
//! `cargo bench -p undulate-sweep --features bench --bench ensemble` runs a short version (well under a minute);
//! `-- --full` runs the numbers quoted in docs/sweep.md. Timings are wall clock; the machine is
//! shared, so read ratios rather than absolute values.
//!
//! Sections: `solve` (integration only, single thread, runs/s of the default 12-pair network,
//! t 0..2000, rtol 1e-6), `parallel` (both paths over all cores with rayon), `pairs` (cost per run
//! against the number of pairs), `t_end` (cost per run against the time span).

use rayon::prelude::*;
use std::time::Instant;
use undulate_core::model::{Backend, Method, Model};
use undulate_core::network::Network;
use undulate_core::solver::native::NativeIntegrator;
use undulate_core::solver::{CrateIntegrator, Integrator, SolverSettings};
use undulate_core::system::NetworkSystem;
use undulate_sweep::ensemble::{EnsembleSolver, LANES, Layout, Member};

fn model(sets: &[String]) -> Model {
    Model::from_toml_str("", "bench", sets).unwrap()
}

fn gap_models(runs: usize, extra: &[String]) -> Vec<Model> {
    (0..runs)
        .map(|i| {
            let mut sets = extra.to_vec();
            sets.push(format!(
                "coupling.gap={}",
                0.04 + 0.02 * i as f64 / runs as f64
            ));
            model(&sets)
        })
        .collect()
}

fn crate_runs(models: &[Model], parallel: bool) -> f64 {
    single_runs(models, parallel, &CrateIntegrator)
}

fn single_runs(models: &[Model], parallel: bool, integrator: &(dyn Integrator + Sync)) -> f64 {
    let one = |m: &Model| {
        let net = Network::from_model(m).unwrap();
        let sys = NetworkSystem::new(&net);
        let y0 = sys.pack(&net.initial_states(m));
        let s = SolverSettings::from(&m.solver);
        integrator
            .solve(&sys, &y0, &undulate_core::grid_of(m), &s)
            .unwrap()
            .stats
            .steps
    };
    let start = Instant::now();
    // Includes building each network and its resting states, as a sweep does.
    let steps: usize = if parallel {
        models.par_iter().map(one).sum()
    } else {
        models.iter().map(one).sum()
    };
    assert!(steps > 0);
    start.elapsed().as_secs_f64()
}

fn ensemble_runs(models: &[Model], parallel: bool) -> f64 {
    let members: Vec<Member> = models
        .iter()
        .map(|m| {
            let net = Network::from_model(m).unwrap();
            Member::new(&net, &net.initial_states(m))
        })
        .collect();
    let m0 = &models[0];
    let solver = EnsembleSolver::new(
        members[0].structure.clone(),
        undulate_core::grid_of(m0),
        m0.solver.rtol,
        m0.solver.atol,
    );
    // Integration only: the members (networks, resting states) are built before the clock starts.
    // As a sweep runs it: one streaming solver per thread, all pulling runs from one queue, each
    // run's column buffer handed back for a later run.
    let threads = if parallel {
        rayon::current_num_threads()
    } else {
        1
    };
    let next = std::sync::atomic::AtomicUsize::new(0);
    let steps = std::sync::atomic::AtomicUsize::new(0);
    let start = Instant::now();
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| {
                let mut source = || {
                    let j = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    members.get(j).map(|m| (j, m.clone()))
                };
                let width = 2 * members[0].structure.neurons;
                solver.solve_stream(&mut source, Layout::Columns { width }, None, |_, r| {
                    let c = r.unwrap();
                    steps.fetch_add(c.stats.steps, std::sync::atomic::Ordering::Relaxed);
                    Some(c.y)
                });
            });
        }
    });
    let elapsed = start.elapsed().as_secs_f64();
    assert!(steps.into_inner() > 0);
    elapsed
}

fn main() {
    let full = std::env::args().any(|a| a == "--full");
    // `--scaling`: only the pairs and t_end sections, with the 1000-pair network.
    let scaling = std::env::args().any(|a| a == "--scaling");
    let runs = if full { 200 } else { 24 };
    let threads = rayon::current_num_threads();
    println!(
        "# undulate-sweep ensemble bench ({} mode, {threads} threads)",
        if full { "full" } else { "short" }
    );

    if !scaling {
        speed(runs, threads);
    }
    scale(full || scaling, full);
}

fn speed(runs: usize, threads: usize) {
    let models = gap_models(runs, &[]);
    let mut dp5 = models.clone();
    for m in &mut dp5 {
        m.solver.method = Method::Dopri5;
        m.solver.backend = Backend::Crate;
    }
    let (tc8, tc5, te) = (
        crate_runs(&models, false),
        crate_runs(&dp5, false),
        ensemble_runs(&models, false),
    );
    let tn = single_runs(&models, false, &NativeIntegrator);
    println!("solve  12 pairs t 0..2000 rtol 1e-6, 20001 samples, 1 thread:");
    println!("  crate dop853 {:8.1} runs/s", runs as f64 / tc8);
    println!("  crate dopri5 {:8.1} runs/s", runs as f64 / tc5);
    println!("  native dop853 {:7.1} runs/s", runs as f64 / tn);
    println!(
        "  ensemble     {:8.1} runs/s   ({:.1}x dop853, {:.1}x dopri5)",
        runs as f64 / te,
        tc8 / te,
        tc5 / te
    );
    let (pc, pe) = (crate_runs(&models, true), ensemble_runs(&models, true));
    println!(
        "parallel over {threads} threads: crate dop853 {:.1} runs/s, ensemble {:.1} runs/s",
        runs as f64 / pc,
        runs as f64 / pe
    );
    // A coarser output grid (what a sweep needs for its metrics) removes most dense-output work.
    let coarse = gap_models(runs, &["simulation.samples=4001".into()]);
    let tcoarse = ensemble_runs(&coarse, true);
    println!(
        "parallel, 4001 samples: ensemble {:.1} runs/s",
        runs as f64 / tcoarse
    );
    // A sweep's steady state: each thread's last runs share their step with idle lanes, which
    // costs a few runs' time per thread, so a long queue shows the rate of a long sweep.
    let long = 8 * runs;
    let queue = gap_models(long, &["simulation.samples=4001".into()]);
    let tlong = ensemble_runs(&queue, true);
    println!(
        "parallel, 4001 samples, {long} runs (a long sweep's rate): ensemble {:.1} runs/s",
        long as f64 / tlong
    );
}

fn scale(big: bool, full: bool) {
    println!("pairs  (t 0..2000, 4001 samples, 1 thread): seconds per run, per run and pair");
    let pair_counts: &[usize] = if big {
        &[6, 12, 24, 48, 96, 1000]
    } else {
        &[6, 12, 24, 48, 96]
    };
    for &p in pair_counts {
        // Whole multiples of the lane count, so that no lane idles.
        let n = if p >= 1000 {
            LANES
        } else if full {
            4 * LANES
        } else {
            2 * LANES
        };
        let ms = gap_models(
            n,
            &[
                format!("network.pairs={p}"),
                "simulation.samples=4001".into(),
            ],
        );
        let t = ensemble_runs(&ms, false) / n as f64;
        println!(
            "  {p:5} pairs  {:9.5} s/run  {:9.3e} s/(run pair)",
            t,
            t / p as f64
        );
    }
    println!(
        "t_end  (12 pairs, output every 0.5, 1 thread): seconds per run, per run and time unit"
    );
    for &t_end in &[500.0, 1000.0, 2000.0, 4000.0] {
        let n = if full { 4 * LANES } else { 2 * LANES };
        let samples = (t_end / 0.5) as usize + 1;
        let ms = gap_models(
            n,
            &[
                format!("simulation.t_end={t_end}"),
                format!("simulation.samples={samples}"),
            ],
        );
        let t = ensemble_runs(&ms, false) / n as f64;
        println!(
            "  t_end {t_end:6}  {:9.5} s/run  {:9.3e} s/(run time)",
            t,
            t / t_end
        );
    }
}

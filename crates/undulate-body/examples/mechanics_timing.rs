//! Times the closed loop (`body.mechanics = "elastic"`) on the default 12-pair network against
//! the network alone, for agar and water, and prints the real-time factor at the model's time
//! scale: `cargo run --release -p undulate-body --features examples --example mechanics_timing`.

use std::time::Instant;
use undulate_core::Model;
use undulate_core::model::Mechanics;

fn best_of<T>(runs: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut best = f64::INFINITY;
    let mut out = None;
    for _ in 0..runs {
        let t = Instant::now();
        out = Some(f());
        best = best.min(t.elapsed().as_secs_f64());
    }
    (best, out.unwrap())
}

fn main() {
    let base = Model::paper();
    let (t_net, run) = best_of(5, || undulate_core::simulate(&base).unwrap());
    let span_s =
        (base.simulation.t_end - base.simulation.t_start) * base.environment.seconds_per_unit;
    println!(
        "network alone: {:.1} ms, {} steps ({:.0}x real time over {span_s} s)",
        t_net * 1e3,
        run.trajectory.stats.steps,
        span_s / t_net
    );
    for medium in [1.0, 0.0] {
        let mut m = base.clone();
        m.body.mechanics = Mechanics::Elastic;
        m.environment.medium = medium;
        let (t, r) = best_of(3, || undulate_body::simulate(&m).unwrap());
        let s = r.run.trajectory.stats;
        println!(
            "elastic body, medium {medium}: {:.1} ms, {} steps, {} rhs evaluations ({:.2} us each), {:.0}x real time",
            t * 1e3,
            s.steps,
            s.rhs_evaluations,
            t * 1e6 / s.rhs_evaluations as f64,
            span_s / t
        );
    }
}

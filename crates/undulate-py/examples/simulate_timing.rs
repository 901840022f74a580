//! Times the library call that `undulate.Model().simulate()` makes, `undulate_core::simulate` on
//! the default model, in-process from Rust: best and median of N calls (default 20), in ms.
//! `bench/python_speed.py` runs it beside the same call from Python to measure the binding's overhead.

fn main() {
    let runs: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(20);
    let model = undulate_core::Model::paper();
    let _ = undulate_core::simulate(&model).expect("the default model solves");
    let mut times: Vec<f64> = (0..runs.max(1))
        .map(|_| {
            let t0 = std::time::Instant::now();
            let run = undulate_core::simulate(&model).expect("the default model solves");
            let dt = t0.elapsed().as_secs_f64();
            std::hint::black_box(run);
            dt
        })
        .collect();
    times.sort_by(f64::total_cmp);
    println!(
        "best {:.3} median {:.3}",
        times[0] * 1e3,
        times[times.len() / 2] * 1e3
    );
}

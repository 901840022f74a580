//! Times resistive force theory on the default run (every sample, 20001 frames of 49-point
//! skeletons), separately from the skeletons themselves:
//! `cargo run --release -p undulate-body --features examples --example locomotion_timing`.

use std::time::Instant;
use undulate_body::locomotion::{Environment, Locomotion};
use undulate_core::{Model, simulate};

fn main() {
    let mut model = Model::paper();
    model.coupling.gap = 0.07;
    let run = simulate(&model).unwrap();
    let frames: Vec<usize> = (0..run.trajectory.len()).collect();
    let t0 = Instant::now();
    let (_, _, sk) =
        undulate_body::skeletons_of_run(&model, &run.network, &run.trajectory, &frames).unwrap();
    let t_sk = t0.elapsed();
    let points: Vec<Vec<[f64; 2]>> = sk.into_iter().map(|s| s.points).collect();
    let times: Vec<f64> = frames.iter().map(|&i| run.trajectory.t[i]).collect();
    let env = Environment::from_config(&model.environment).unwrap();
    let mut best = f64::INFINITY;
    let mut track = None;
    for _ in 0..5 {
        let t1 = Instant::now();
        track = Some(Locomotion::solve(&points, &times, &env).unwrap());
        best = best.min(t1.elapsed().as_secs_f64());
    }
    let track = track.unwrap();
    let s = track.summary(1.0, 1.0, 0.05, Some(37.685), None);
    println!(
        "{} frames: skeletons {:.1} ms, RFT solve best of 5 {:.2} ms ({:.0} ns/frame); whole run {:.3} mm/s",
        frames.len(),
        t_sk.as_secs_f64() * 1e3,
        best * 1e3,
        best * 1e9 / frames.len() as f64,
        s.speed_mm_per_s
    );
}

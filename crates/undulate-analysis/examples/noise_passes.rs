//! What each pass of the simple nonlinear noise reduction (`chaos::noise`) does on the chaos
//! panel's systems with added observation noise: per pass, the level the estimator reads and
//! the true distance from the clean series (both in % of the standard deviation), on the
//! embedding `chaos::analyze` would use. The measurements are in docs/chaos.md.
//!
//! `cargo run --release -p undulate-analysis --features examples --example noise_passes`

#[path = "../tests/it/chaos_panel/systems.rs"]
mod systems;

use systems::*;
use undulate_analysis::chaos::noise;
use undulate_analysis::embedding::{choose_emb_dim, choose_lag, choose_min_tsep};

fn sd(x: &[f64]) -> f64 {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / n).sqrt()
}

/// Six passes on `x` with `level` noise, each with the radius `chaos::noise::reduce` would
/// give it (the level re-estimated).
fn passes(name: &str, x: &[f64], level: f64) {
    let y = noisy(x, level, 100 + (level * 1000.0) as u64);
    let (s, s0) = (sd(&y), sd(x));
    let tsep = choose_min_tsep(&y).0;
    let lag = choose_lag(&y).0;
    let emb = choose_emb_dim(&y, lag, tsep).0;
    // Odd, as `chaos::noise::reduce` makes it (its middle coordinate is the one replaced).
    let e = emb.max(2) | 1;
    let mut z = y.clone();
    let mut out = String::new();
    for _ in 0..7 {
        let cur = noise::noise_level(&z, e, lag, tsep).unwrap_or(0.0);
        let err = (z.iter().zip(x).map(|(p, q)| (p - q).powi(2)).sum::<f64>() / x.len() as f64)
            .sqrt()
            / s0;
        out += &format!(" | {:.2} / {:.2}", 100.0 * cur / s, 100.0 * err);
        let spread = (2.0 * e as f64).sqrt();
        z = noise::reduce_pass(&z, e, lag, tsep, noise::RADIUS_SIGMAS * cur * spread);
    }
    println!("| {name} | {:.0}% | {e}, {lag}{out} |", 100.0 * level);
}

fn main() {
    let rossler = Rossler {
        a: 0.2,
        b: 0.2,
        c: 5.7,
    };
    println!("| system | noise | emb, lag | passes 0 .. 6: estimated / true level (%) |");
    let (x, _) = sample_flow(&Lorenz, 0, 10_000, 0.01, 0.0025, 50.0, 2000.0);
    passes("Lorenz dt 0.01", &x, 0.01);
    passes("Lorenz dt 0.01", &x, 0.05);
    let (x, _) = sample_flow(&Lorenz, 0, 10_000, 0.05, 0.0025, 50.0, 2000.0);
    passes("Lorenz dt 0.05", &x, 0.05);
    let (x, _) = sample_flow(&rossler, 0, 20_000, 0.1, 0.01, 200.0, 2000.0);
    passes("Rössler dt 0.1", &x, 0.01);
    passes("Rössler dt 0.1", &x, 0.05);
    let (x, _) = sample_flow(&rossler, 0, 10_000, 0.2, 0.01, 200.0, 2000.0);
    passes("Rössler dt 0.2", &x, 0.01);
    passes("2-torus dt 0.1", &torus(10_000, 0.1), 0.01);
    let (x, _) = sample_map(&Ikeda, 5000, 0);
    passes("Ikeda", &x, 0.01);
    let (x, _) = sample_map(&Ikeda, 20_000, 0);
    passes("Ikeda, 20000", &x, 0.01);
    let (x, _) = sample_map(&GeneralisedHenon, 10_000, 0);
    passes("generalised Hénon", &x, 0.01);
    let (x, _) = sample_map(&Logistic(4.0), 5000, 0);
    passes("logistic", &x, 0.05);
    let (x, _) = sample_map(&Henon, 5000, 0);
    passes("Hénon", &x, 0.05);
}

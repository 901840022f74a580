//! What each pass of the local projective noise reduction (`chaos::noise::project_pass`) does
//! on the chaos panel's systems with added observation noise, beside the simple reduction
//! (`chaos::noise::reduce_pass`): per pass, the level the estimator reads and the true distance
//! from the clean series (both in % of the standard deviation). The measurements are in
//! docs/chaos.md.
//!
//! `cargo run --release -p undulate-analysis --features examples --example noise_projection [-- EMB_EXTRA RADIUS]`;
//! with `analyze` after them, `chaos::analyze` (whose noise reduction projects first) on each
//! panel series with observation noise, against the exact exponent.

#[path = "../tests/it/chaos_panel/systems.rs"]
mod systems;

use systems::*;
use undulate_analysis::chaos::{ChaosOptions, analyze, noise};
use undulate_analysis::embedding::{choose_emb_dim, choose_lag, choose_min_tsep};

fn sd(x: &[f64]) -> f64 {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / n).sqrt()
}

fn passes(name: &str, x: &[f64], level: f64, extra: usize, radius: f64) {
    let y = noisy(x, level, 100 + (level * 1000.0) as u64);
    let (s, s0) = (sd(&y), sd(x));
    let tsep = choose_min_tsep(&y).0;
    let lag = choose_lag(&y).0;
    let emb = choose_emb_dim(&y, lag, tsep).0;
    let q = emb.saturating_sub(1).max(1);
    let e = (emb + extra).max(q + 1).max(3);
    let err = |z: &[f64]| {
        (z.iter().zip(x).map(|(p, q)| (p - q).powi(2)).sum::<f64>() / x.len() as f64).sqrt() / s0
    };
    let mut z = y.clone();
    let mut out = String::new();
    for _ in 0..5 {
        let cur = noise::noise_level(&z, emb.max(2) | 1, lag, tsep).unwrap_or(0.0);
        out += &format!(" | {:.2} / {:.2}", 100.0 * cur / s, 100.0 * err(&z));
        let spread = (2.0 * e as f64).sqrt();
        z = noise::project_pass(&z, e, lag, tsep, radius * cur * spread, q);
    }
    println!(
        "| {name} | {:.0}% | {e}, {lag}, q {q}{out} |",
        100.0 * level
    );
}

/// `chaos::analyze` (its noise reductions included) on `x` with `level` noise.
fn analysed(name: &str, x: &[f64], dt: f64, truth: f64, level: f64) {
    let y = noisy(x, level, 100 + (level * 1000.0) as u64);
    let r = analyze(&y, dt, &ChaosOptions::default()).unwrap();
    let off = if truth > 0.0 {
        format!("{:+.1}%", 100.0 * (r.lyapunov_max / truth - 1.0))
    } else {
        "-".into()
    };
    println!(
        "| {name} | {:.0}% | {} | {:.4} | {:.4} ({}) | {off} | {:.2}% ({} + {}) {:.2}% |",
        100.0 * level,
        r.verdict,
        truth,
        r.lyapunov_max,
        r.lyapunov_max_from,
        100.0 * r.noise.level,
        r.noise.projection_passes,
        r.noise.passes,
        100.0 * r.noise.residual_level
    );
}

fn analyse_panel() {
    let rossler = Rossler {
        a: 0.2,
        b: 0.2,
        c: 5.7,
    };
    println!(
        "| system | noise | verdict | exact | lyapunov_max (from) | off | level (projection + simple passes) left |"
    );
    let (x, ex) = sample_flow(&rossler, 0, 20_000, 0.1, 0.01, 200.0, 2000.0);
    analysed("Rössler dt 0.1", &x, 0.1, ex[0], 0.01);
    analysed("Rössler dt 0.1", &x, 0.1, ex[0], 0.05);
    let (x, ex) = sample_flow(&rossler, 0, 10_000, 0.2, 0.01, 200.0, 2000.0);
    analysed("Rössler dt 0.2", &x, 0.2, ex[0], 0.01);
    let (x, ex) = sample_map(&Ikeda, 20_000, 100_000);
    analysed("Ikeda, 20000", &x, 1.0, ex[0], 0.01);
    let (x, ex) = sample_flow(&Lorenz, 0, 10_000, 0.01, 0.0025, 50.0, 2000.0);
    analysed("Lorenz dt 0.01", &x, 0.01, ex[0], 0.01);
    analysed("Lorenz dt 0.01", &x, 0.01, ex[0], 0.05);
    let (x, ex) = sample_flow(&Lorenz, 0, 10_000, 0.05, 0.0025, 50.0, 2000.0);
    analysed("Lorenz dt 0.05", &x, 0.05, ex[0], 0.01);
    analysed("Lorenz dt 0.05", &x, 0.05, ex[0], 0.05);
    let (x, ex) = sample_map(&Henon, 5000, 100_000);
    analysed("Hénon", &x, 1.0, ex[0], 0.01);
    analysed("Hénon", &x, 1.0, ex[0], 0.05);
    let (x, ex) = sample_map(&Logistic(4.0), 5000, 100_000);
    analysed("logistic", &x, 1.0, ex[0], 0.01);
    analysed("logistic", &x, 1.0, ex[0], 0.05);
    let (x, ex) = sample_map(&Ikeda, 5000, 100_000);
    analysed("Ikeda", &x, 1.0, ex[0], 0.01);
    let (x, ex) = sample_map(&GeneralisedHenon, 10_000, 100_000);
    analysed("generalised Hénon", &x, 1.0, ex[0], 0.01);
    analysed("2-torus dt 0.1", &torus(10_000, 0.1), 0.1, 0.0, 0.01);
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let extra: usize = a.get(1).and_then(|v| v.parse().ok()).unwrap_or(2);
    let radius: f64 = a.get(2).and_then(|v| v.parse().ok()).unwrap_or(2.0);
    if a.get(3).is_some_and(|v| v == "analyze") {
        analyse_panel();
        return;
    }
    let rossler = Rossler {
        a: 0.2,
        b: 0.2,
        c: 5.7,
    };
    println!("| system | noise | emb, lag, q | passes 0 .. 4: estimated / true level (%) |");
    let (x, _) = sample_flow(&Lorenz, 0, 10_000, 0.01, 0.0025, 50.0, 2000.0);
    passes("Lorenz dt 0.01", &x, 0.01, extra, radius);
    passes("Lorenz dt 0.01", &x, 0.05, extra, radius);
    let (x, _) = sample_flow(&Lorenz, 0, 10_000, 0.05, 0.0025, 50.0, 2000.0);
    passes("Lorenz dt 0.05", &x, 0.05, extra, radius);
    let (x, _) = sample_flow(&rossler, 0, 20_000, 0.1, 0.01, 200.0, 2000.0);
    passes("Rössler dt 0.1", &x, 0.01, extra, radius);
    passes("Rössler dt 0.1", &x, 0.05, extra, radius);
    let (x, _) = sample_flow(&rossler, 0, 10_000, 0.2, 0.01, 200.0, 2000.0);
    passes("Rössler dt 0.2", &x, 0.01, extra, radius);
    passes("2-torus dt 0.1", &torus(10_000, 0.1), 0.01, extra, radius);
    let (x, _) = sample_map(&Ikeda, 5000, 0);
    passes("Ikeda", &x, 0.01, extra, radius);
    let (x, _) = sample_map(&Ikeda, 20_000, 0);
    passes("Ikeda, 20000", &x, 0.01, extra, radius);
    let (x, _) = sample_map(&GeneralisedHenon, 10_000, 0);
    passes("generalised Hénon", &x, 0.01, extra, radius);
    let (x, _) = sample_map(&Logistic(4.0), 5000, 0);
    passes("logistic", &x, 0.05, extra, radius);
    let (x, _) = sample_map(&Henon, 5000, 0);
    passes("Hénon", &x, 0.05, extra, radius);
}

//! The correlation sum alone, for bench/chaos.py to time beside `nolds.corr_dim` at equal
//! settings: `cargo run --release -p undulate-analysis --features examples --example corr_dim -- FILE EMB LAG THEILER`
//! reads one number per line and prints `{"dimension": .., "seconds": ..}` (the seconds of
//! `chaos::dimension::correlation_dimension` only, reading excluded).

use std::time::Instant;
use undulate_analysis::chaos::dimension::correlation_dimension;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    if a.len() != 5 {
        eprintln!("usage: corr_dim FILE EMB LAG THEILER");
        std::process::exit(2);
    }
    let text = std::fs::read_to_string(&a[1]).unwrap_or_else(|e| {
        eprintln!("{}: {e}", a[1]);
        std::process::exit(1)
    });
    let x: Vec<f64> = text
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            l.trim().parse().unwrap_or_else(|_| {
                eprintln!("{}: not a number: {l:?}", a[1]);
                std::process::exit(1)
            })
        })
        .collect();
    let num = |i: usize| -> usize {
        a[i].parse().unwrap_or_else(|_| {
            eprintln!("argument {i}: not a count: {:?}", a[i]);
            std::process::exit(2)
        })
    };
    let t0 = Instant::now();
    let d = correlation_dimension(&x, num(2), num(3), num(4), 0.1);
    let s = t0.elapsed().as_secs_f64();
    let dim = d.and_then(|d| d.dimension);
    println!(
        "{{\"dimension\": {}, \"seconds\": {s}}}",
        dim.map_or("null".into(), |v| v.to_string())
    );
}

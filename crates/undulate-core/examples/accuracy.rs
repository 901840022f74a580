//! Worst deviation from the SciPy reference (data/reference/trajectory_reference.csv, the
//! repository's copy: see data/reference/README.md) and solve
//! time for each backend, method and tolerance given on the command line as
//! `backend:method:rtol:atol` (default: a scan). Used to pick the loosest tolerance that matches a
//! given accuracy (the benchmark's "equal accuracy").
//!
//! `cargo run --release -p undulate-core --features examples --example accuracy -- native:dop853:1e-9:1e-11`

use std::path::PathBuf;
use undulate_core::{Model, simulate};

fn main() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/reference/trajectory_reference.csv");
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let mut cases: Vec<String> = std::env::args().skip(1).collect();
    if cases.is_empty() {
        for b in [
            "native:dop853",
            "crate:dop853",
            "crate:dopri5",
            "crate:verner65",
        ] {
            for (r, a) in [
                ("1e-6", "1e-9"),
                ("1e-7", "1e-9"),
                ("1e-8", "1e-10"),
                ("1e-9", "1e-11"),
            ] {
                cases.push(format!("{b}:{r}:{a}"));
            }
        }
    }
    for case in cases {
        let p: Vec<&str> = case.split(':').collect();
        let sets = [
            format!("solver.backend={}", p[0]),
            format!("solver.method={}", p[1]),
            format!("solver.rtol={}", p[2]),
            format!("solver.atol={}", p[3]),
        ];
        let model = Model::load(None, &sets).expect("valid case");
        let best = (0..5)
            .map(|_| simulate(&model).expect("solves"))
            .min_by(|a, b| {
                a.trajectory
                    .stats
                    .wall_s
                    .total_cmp(&b.trajectory.stats.wall_s)
            })
            .unwrap();
        let traj = &best.trajectory;
        let mut worst: f64 = 0.0;
        for (r, row) in rows.iter().enumerate() {
            let ours = traj.row(r * 10);
            for c in 1..row.len() {
                worst = worst.max((ours[c] - row[c]).abs());
            }
        }
        let s = traj.stats;
        println!(
            "{case:32} worst {worst:9.2e}  {:8.2} ms  {:7} rhs evaluations  {} steps  {} rejected",
            s.wall_s * 1e3,
            s.rhs_evaluations,
            s.steps,
            s.rejected_steps
        );
    }
}

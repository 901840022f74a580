//! `undulate lyapunov` against Python's `nolds.lyap_r` on the same series. Skips (with a note) when
//! python3 with numpy and nolds is absent, unless UNDULATE_REQUIRE_EXTERNAL=1.

use crate::external;
use crate::support::{python_with_nolds, undulate};
use std::process::Command;

#[test]
fn rosenstein_agrees_with_nolds() {
    if let Err(why) = python_with_nolds() {
        external::missing(
            "python3 with numpy and nolds (pip install numpy 'nolds==0.6.2')",
            &why,
        );
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // Two series: the Lorenz x coordinate (chaotic) and the default model's head membrane potential
    // (periodic), both from undulate.
    let lorenz = dir.path().join("lorenz.csv");
    {
        let (mut x, mut y, mut z) = (1.0f64, 1.0f64, 20.0f64);
        let h = 0.001;
        let mut text = String::from("t,x\n");
        for i in 0..(3000 * 10 + 5000) {
            // RK4 with h = 0.001, sampled every 10 steps after a transient.
            let f = |x: f64, y: f64, z: f64| {
                (10.0 * (y - x), x * (28.0 - z) - y, x * y - 8.0 / 3.0 * z)
            };
            let k1 = f(x, y, z);
            let k2 = f(x + h / 2.0 * k1.0, y + h / 2.0 * k1.1, z + h / 2.0 * k1.2);
            let k3 = f(x + h / 2.0 * k2.0, y + h / 2.0 * k2.1, z + h / 2.0 * k2.2);
            let k4 = f(x + h * k3.0, y + h * k3.1, z + h * k3.2);
            x += h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
            y += h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
            z += h / 6.0 * (k1.2 + 2.0 * k2.2 + 2.0 * k3.2 + k4.2);
            if i >= 5000 && (i - 5000) % 10 == 0 {
                text.push_str(&format!("{},{x:?}\n", (i - 5000) as f64 * h));
            }
        }
        std::fs::write(&lorenz, text).unwrap();
    }
    let sim = dir.path().join("sim");
    let o = undulate()
        .args([
            "simulate",
            "-o",
            sim.to_str().unwrap(),
            "--set",
            "simulation.t_start=0",
            "--set",
            "simulation.t_end=600",
            "--set",
            "simulation.samples=3001",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let cases = [
        (lorenz.clone(), "x", 0.01, "5", "10", "60"),
        (sim.join("trajectory.csv"), "V0_v", 0.2, "4", "8", "20"),
    ];
    for (path, column, dt, emb, lag, len) in cases {
        let o = undulate()
            .args([
                "lyapunov",
                "--series",
                path.to_str().unwrap(),
                "--column",
                column,
                "--dt",
                &dt.to_string(),
            ])
            .args([
                "--emb-dim",
                emb,
                "--lag",
                lag,
                "--trajectory-len",
                len,
                "--json",
            ])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let d: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let ours = d["lyapunov_max"].as_f64().unwrap();
        let our_tsep = d["min_tsep"].as_u64().unwrap();
        // nolds chooses min_tsep itself (the mean period); the same choice is part of the check.
        let script = format!(
            "import csv, numpy as np, nolds\n\
             rows = list(csv.DictReader(open({p:?})))\n\
             x = np.array([float(r[{column:?}]) for r in rows])\n\
             le, (ks, div, poly) = nolds.lyap_r(x, emb_dim={emb}, lag={lag}, min_tsep=None, tau={dt}, trajectory_len={len}, fit='poly', debug_data=True)\n\
             print(repr(float(le)))\n",
            p = path.to_str().unwrap()
        );
        let py = Command::new("python3")
            .args(["-c", &script])
            .output()
            .unwrap();
        assert!(
            py.status.success(),
            "{}",
            String::from_utf8_lossy(&py.stderr)
        );
        let theirs: f64 = String::from_utf8_lossy(&py.stdout).trim().parse().unwrap();
        println!("{column}: undulate {ours} (min_tsep {our_tsep}), nolds {theirs}");
        assert!(
            (ours - theirs).abs() <= 1e-9 * theirs.abs().max(1e-3),
            "{column}: undulate {ours} vs nolds {theirs}"
        );
    }
}

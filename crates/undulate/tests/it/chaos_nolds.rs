//! `undulate chaos` on the Hénon map: its JSON fields, and its spectrum against Python's
//! `nolds.lyap_e` (Eckmann et al.'s local-Jacobian method) on the same series. Skips (with a note)
//! when python3 with numpy and nolds is absent, unless UNDULATE_REQUIRE_EXTERNAL=1.
//! (`nolds.corr_dim` has no Theiler window and fits every radius given, which puts Hénon near 0.9
//! over the scaling region; the correlation dimension is checked against Grassberger and
//! Procaccia's 1.21 in crates/undulate-analysis/tests/chaos_panel.rs instead.)

use crate::support::python_with_nolds;
use std::process::Command;

#[test]
fn the_henon_spectrum_agrees_with_nolds_lyap_e() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("henon.csv");
    let (mut a, mut b) = (0.1f64, 0.1f64);
    let mut text = String::from("t,x\n");
    for i in 0..3100 {
        let na = 1.0 - 1.4 * a * a + b;
        b = 0.3 * a;
        a = na;
        if i >= 100 {
            text.push_str(&format!("{},{a:?}\n", i - 100));
        }
    }
    std::fs::write(&csv, text).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_undulate"))
        .args([
            "chaos",
            "--series",
            csv.to_str().unwrap(),
            "--column",
            "x",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for f in [
        "lyapunov_max",
        "lyapunov_spectrum",
        "kaplan_yorke_dimension",
        "correlation_dimension",
        "surrogates",
        "zero_one",
        "recurrence",
        "verdict",
        "reason",
    ] {
        assert!(r.get(f).is_some(), "no {f}");
    }
    for (k, f) in [
        ("surrogates", "statistic"),
        ("surrogates", "p_value"),
        ("surrogates", "count"),
        ("zero_one", "K"),
        ("recurrence", "rate"),
        ("recurrence", "determinism"),
        ("recurrence", "laminarity"),
    ] {
        assert!(r[k].get(f).is_some(), "no {k}.{f}");
    }
    assert_eq!(r["verdict"], "chaotic", "{}", r["reason"]);
    let ours: Vec<f64> = r["lyapunov_spectrum"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(ours.len(), 2);
    if let Err(why) = python_with_nolds() {
        if std::env::var("UNDULATE_REQUIRE_EXTERNAL").as_deref() == Ok("1") {
            panic!("python3 with numpy and nolds is required (UNDULATE_REQUIRE_EXTERNAL=1): {why}");
        }
        println!(
            "skipped: python3 with numpy and nolds not usable (pip install numpy 'nolds==0.6.2'): {why}"
        );
        return;
    }
    let script = format!(
        "import numpy as np, nolds\n\
         x = np.loadtxt({:?}, delimiter=',', skiprows=1)[:, 1]\n\
         print(' '.join(repr(float(v)) for v in nolds.lyap_e(x, emb_dim=2, matrix_dim=2, min_nb=8)))\n",
        csv.to_str().unwrap()
    );
    let o = Command::new("python3")
        .args(["-c", &script])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let theirs: Vec<f64> = String::from_utf8_lossy(&o.stdout)
        .split_whitespace()
        .map(|v| v.parse().unwrap())
        .collect();
    println!("undulate {ours:?}, nolds.lyap_e {theirs:?}");
    // Both estimate Hénon's (0.419, -1.624) from 3000 samples with local linear fits.
    for (a, b) in ours.iter().zip(&theirs) {
        assert!((a - b).abs() < 0.1, "undulate {ours:?} vs nolds {theirs:?}");
    }
}

/// A WCON recording whose eigenworm amplitudes `a1..a3` are `amps(t)` (the N2 basis, a 1 mm
/// worm of 49 points), `frames` frames every `dt` seconds.
fn posture_wcon(path: &std::path::Path, frames: &[[f64; 3]], dt: f64) {
    let basis = undulate_analysis::eigenworms::Basis::n2();
    let (mut xs, mut ys, mut ts) = (Vec::new(), Vec::new(), Vec::new());
    for (f, a) in frames.iter().enumerate() {
        let (mut x, mut y) = (vec![0.0f64], vec![0.0f64]);
        for j in 0..48 {
            let th: f64 = (0..3).map(|k| a[k] * basis.modes[k][j]).sum();
            x.push(x[j] + th.cos() / 48.0);
            y.push(y[j] + th.sin() / 48.0);
        }
        xs.push(x);
        ys.push(y);
        ts.push(f as f64 * dt);
    }
    let doc = serde_json::json!({
        "units": {"t": "s", "x": "mm", "y": "mm"},
        "data": [{"id": "w", "t": ts, "x": xs, "y": ys}],
    });
    std::fs::write(path, doc.to_string()).unwrap();
}

/// The Lorenz system's (x, y, z) every `dt` after a transient (RK4, steps of 0.0025).
fn lorenz(n: usize, dt: f64) -> Vec<[f64; 3]> {
    let f = |s: [f64; 3]| {
        [
            10.0 * (s[1] - s[0]),
            s[0] * (28.0 - s[2]) - s[1],
            s[0] * s[1] - 8.0 / 3.0 * s[2],
        ]
    };
    let sub = (dt / 0.0025).round() as usize;
    let h = dt / sub as f64;
    let mut s = [1.0, 1.0, 20.0];
    let mut out = Vec::with_capacity(n);
    for i in 0..n + 5000 {
        if i >= 5000 {
            out.push(s);
        }
        for _ in 0..sub {
            let k1 = f(s);
            let k2 = f(std::array::from_fn(|j| s[j] + h / 2.0 * k1[j]));
            let k3 = f(std::array::from_fn(|j| s[j] + h / 2.0 * k2[j]));
            let k4 = f(std::array::from_fn(|j| s[j] + h * k3[j]));
            s = std::array::from_fn(|j| {
                s[j] + h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
            });
        }
    }
    out
}

#[test]
fn a_recording_whose_posture_follows_lorenz_has_its_exponent() {
    // Eigenworm amplitudes (x, y, z - 25) / 10 of Lorenz (10, 28, 8/3) with one time unit a
    // second: the largest exponent is 0.9056 s^-1 (Benettin on the equations,
    // crates/undulate-analysis/tests/lyapunov_known.rs).
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("lorenz.wcon");
    let dt = 0.02;
    let amps: Vec<[f64; 3]> = lorenz(6000, dt)
        .into_iter()
        .map(|s| [s[0] / 10.0, s[1] / 10.0, (s[2] - 25.0) / 10.0])
        .collect();
    posture_wcon(&path, &amps, dt);
    let p = path.to_str().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_undulate"))
        .args(["chaos", "--recording", p, "--modes", "3", "--json"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(r["channels"], serde_json::json!(["a1", "a2", "a3"]));
    assert_eq!(r["verdict"], "chaotic", "{}", r["reason"]);
    let l = r["lyapunov_max"].as_f64().unwrap();
    println!(
        "joint a1..a3: {l} s^-1 (emb {}, lags {})",
        r["emb_dim"], r["lags"]
    );
    assert!((l / 0.9056 - 1.0).abs() < 0.1, "{l}");
    // A limit cycle (a travelling wave's two leading amplitudes) is not chaos.
    let cycle: Vec<[f64; 3]> = (0..4000)
        .map(|i| {
            let p = i as f64 * 0.05 * std::f64::consts::TAU / 2.0;
            [p.sin(), p.cos(), 0.2 * (2.0 * p).sin()]
        })
        .collect();
    posture_wcon(&path, &cycle, 0.05);
    let o = Command::new(env!("CARGO_BIN_EXE_undulate"))
        .args(["chaos", "--recording", p, "--modes", "3", "--json"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_ne!(r["verdict"], "chaotic", "{}", r["reason"]);
    // The figure is of one series.
    let o = Command::new(env!("CARGO_BIN_EXE_undulate"))
        .args(["chaos", "--recording", p, "--plot", "x.png"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("give --column"), "{e}");
}

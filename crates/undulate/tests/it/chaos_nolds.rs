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

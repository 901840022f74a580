//! `undulate analyze --recording`: a synthetic travelling wave of known frequency and wavelength
//! written as WCON by the test, skeletons that undulate itself writes, and the errors.

use crate::support::run;

fn json(args: &[&str]) -> serde_json::Value {
    let o = run(args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

/// A 49-point skeleton of length `len` mm whose tangent angle is
/// `amp sin(2 pi (s / wavelength - f t))` (a wave travelling head to tail).
fn skeleton(t: f64, f: f64, wavelength: f64, amp: f64, len: f64) -> (Vec<f64>, Vec<f64>) {
    let (mut x, mut y) = (vec![0.0], vec![0.0]);
    let ds = len / 48.0;
    for j in 0..48 {
        let s = (j as f64 + 0.5) / 48.0;
        let th = amp * (std::f64::consts::TAU * (s / wavelength - f * t)).sin();
        x.push(x[j] + ds * th.cos());
        y.push(y[j] + ds * th.sin());
    }
    (x, y)
}

#[test]
fn a_synthetic_travelling_wave_is_measured() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("wave.wcon");
    let (f, wl) = (0.45, 0.65);
    let mut data = Vec::new();
    for (id, frames) in [("worm-a", 600usize), ("worm-b", 10)] {
        let t: Vec<f64> = (0..frames).map(|i| i as f64 / 30.0).collect();
        let (mut xs, mut ys) = (Vec::new(), Vec::new());
        for (i, &tt) in t.iter().enumerate() {
            let (x, y) = skeleton(tt, f, wl, 0.8, 1.1);
            let mut x: Vec<serde_json::Value> = x.into_iter().map(Into::into).collect();
            // One frame with a missing point: skipped, not an error.
            if i == 17 {
                x[5] = serde_json::Value::Null;
            }
            xs.push(x);
            ys.push(y);
        }
        data.push(serde_json::json!({"id": id, "t": t, "x": xs, "y": ys}));
    }
    let doc = serde_json::json!({
        "units": {"t": "s", "x": "mm", "y": "mm"},
        "data": data,
    });
    std::fs::write(&path, doc.to_string()).unwrap();
    let p = path.to_str().unwrap();
    let d = json(&["analyze", "--recording", p, "--worm", "worm-a", "--json"]);
    let freq = d["frequency"].as_f64().unwrap();
    let wavelength = d["wavelength_body_lengths"].as_f64().unwrap();
    println!("frequency {freq} (true {f}), wavelength {wavelength} (true {wl})");
    assert!((freq / f - 1.0).abs() < 0.01, "{freq}");
    assert!((d["period"].as_f64().unwrap() * f - 1.0).abs() < 0.01);
    assert!((wavelength / wl - 1.0).abs() < 0.03, "{wavelength}");
    assert_eq!(d["wave_direction"], "head_to_tail");
    assert_eq!(d["frames_skipped"], 1);
    assert!((d["body_length_mm"].as_f64().unwrap() - 1.1).abs() < 1e-9);
    // Curvature amplitude: amp * 2 pi / wavelength radians per body length, the same everywhere.
    let expect = 0.8 * std::f64::consts::TAU / wl;
    for v in d["curvature_amplitude_profile"].as_array().unwrap() {
        let v = v.as_f64().unwrap();
        assert!((v / expect - 1.0).abs() < 0.05, "{v} vs {expect}");
    }
    // A periodic wave is not chaos.
    for m in d["eigenworm_lyapunov"].as_array().unwrap() {
        assert_ne!(m["verdict"], "chaotic", "{m}");
    }
    // The same keys as analyze --json where the quantity is the same.
    for key in [
        "frequency",
        "period",
        "wavelength_body_lengths",
        "eigenworm_variance_4",
        "lyapunov_max",
        "eigenworms",
    ] {
        assert!(d.get(key).is_some(), "{key}");
    }
    // Errors: no such worm (did you mean), too few frames.
    let o = run(&["analyze", "--recording", p, "--worm", "worm-c"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("no such worm") && err.contains("worm-a"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    let o = run(&["analyze", "--recording", p, "--worm", "worm-b"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("at least 20 needed"),
        "{err}"
    );
}

#[test]
fn undulates_own_skeletons_measure_like_the_model() {
    let dir = tempfile::tempdir().unwrap();
    let wcon = dir.path().join("run.wcon");
    let set = [
        "--set",
        "simulation.t_end=600",
        "--set",
        "simulation.samples=6001",
    ];
    let mut args = vec!["export", "wcon", "-o", wcon.to_str().unwrap()];
    args.extend(set);
    args.extend(["--frame-step", "0.5", "--from", "150"]);
    let o = run(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rec = json(&["analyze", "--recording", wcon.to_str().unwrap(), "--json"]);
    let mut args = vec![
        "analyze",
        "--json",
        "--lyapunov-time",
        "0",
        "--t-min",
        "150",
    ];
    args.extend(set);
    let model = json(&args);
    let spu = model["seconds_per_time_unit"].as_f64().unwrap();
    // Same postures, same code: the eigenworm statistics agree within 1%.
    let (a, b) = (
        rec["eigenworm_variance_4"].as_f64().unwrap(),
        model["eigenworm_variance_4"].as_f64().unwrap(),
    );
    println!("eigenworm_variance_4: recording {a}, model {b}");
    assert!((a - b).abs() < 0.01, "{a} vs {b}");
    let (a, b) = (
        rec["eigenworms"]["phase_frequency"].as_f64().unwrap(),
        model["eigenworms"]["phase_frequency"].as_f64().unwrap() / spu,
    );
    println!("phase_frequency: recording {a} /s, model {b} /s");
    assert!((a / b - 1.0).abs() < 0.02, "{a} vs {b}");
    let (a, b) = (
        rec["frequency"].as_f64().unwrap(),
        model["frequency"].as_f64().unwrap() / spu,
    );
    println!("frequency: recording {a} Hz (posture), model {b} Hz (head neuron)");
    assert!((a / b - 1.0).abs() < 0.1, "{a} vs {b}");
}

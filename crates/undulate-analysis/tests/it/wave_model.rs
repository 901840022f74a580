//! Wave metrics of the paper's model against data/reference/README.md and an independent
//! SciPy trajectory.

use undulate_analysis::wave::{WaveDirection, WaveMetrics, WaveOptions, bending_of, crossings};
use undulate_core::model::Model;

fn run_of(sets: &[&str]) -> undulate_core::Run {
    let mut model = Model::load(None, sets).unwrap();
    model.solver.rtol = 1e-10;
    model.solver.atol = 1e-12;
    undulate_core::simulate(&model).unwrap()
}

/// The repository's test data (data/README.md).
fn data() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data")
}

#[test]
fn default_model_matches_reference() {
    let run = run_of(&[]);
    // The reference measures crossings for t >= 500.
    let opts = WaveOptions {
        t_min: Some(500.0),
        ..WaveOptions::default()
    };
    let m = WaveMetrics::from_run(&run.trajectory, &run.network, &Default::default(), &opts);
    // README: head period 37.68544 (exact crossings on the dense solution), antiphase 0.5000.
    let p = m.period.unwrap();
    assert!((p - 37.68544).abs() < 5e-5, "period {p}");
    let a = m.head_antiphase.unwrap();
    assert!((a - 0.5).abs() < 5e-5, "antiphase {a}");
    // The paper's chain does not lock 1:1 beyond the first body pair: pair 2 onwards skips beats
    // (about 36 firings per 39 head cycles). It must be reported as such.
    assert!(m.pairs[0].locked && m.pairs[1].locked);
    assert!(!m.all_locked);
    for pm in &m.pairs[2..] {
        assert!(
            !pm.locked && pm.firing_ratio.unwrap() < 0.95,
            "pair {}: {:?}",
            pm.pair,
            pm.firing_ratio
        );
        assert!(pm.lag.is_none() && pm.lag_fraction.is_none());
    }
    assert_eq!(m.wave_direction, WaveDirection::None);
    assert!(m.wavelength_body_lengths.is_none() && m.wave_speed.is_none());
    assert!(
        m.amplitude_profile
            .iter()
            .all(|a| a.is_some_and(|a| a > 0.0))
    );

    // The same firings in the independent SciPy trajectory (sampled every 1.0).
    let path = data().join("reference/trajectory_reference.csv");
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("reading {}: {e}", path.display()));
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let t: Vec<f64> = rows.iter().map(|r| r[0]).collect();
    for (k, name) in run.trajectory.names.iter().enumerate() {
        let col = header
            .iter()
            .position(|h| *h == format!("{name}_v"))
            .unwrap();
        let v: Vec<f64> = rows.iter().map(|r| r[col]).collect();
        let theirs = crossings(&t, &v, None, 0.0, 0.5, 500.0);
        assert_eq!(theirs.len(), m.neurons[k].firings, "{name}");
        if name == "V0" {
            let (pr, _) = undulate_analysis::wave::period_of(&theirs);
            assert!(
                (pr.unwrap() - p).abs() < 2e-3,
                "coarse reference period {pr:?}"
            );
        }
    }
}

#[test]
fn locked_chain_bending_harmonics_match_the_filtered_drive() {
    // With stronger gap junctions the chain locks 1:1 and a single wave travels head to tail.
    let run = run_of(&["coupling.gap=0.07"]);
    let opts = WaveOptions::default();
    let m = WaveMetrics::from_run(&run.trajectory, &run.network, &Default::default(), &opts);
    println!("{}", serde_json::to_string(&m).unwrap());
    assert!(m.all_locked);
    assert_eq!(m.wave_direction, WaveDirection::HeadToTail);
    let p = m.period.unwrap();
    let lags: Vec<f64> = m.pairs.iter().map(|p| p.lag.unwrap()).collect();
    assert!(lags.windows(2).all(|w| w[1] > w[0]), "{lags:?}");
    let wl = m.wavelength_body_lengths.unwrap();
    let nwl = m.neural_wavelength_body_lengths.unwrap();
    // The bending wave and the neural wave have the same wavelength to within the filter's smear.
    assert!((wl - nwl).abs() < 0.1 * nwl, "{wl} vs {nwl}");
    // The harmonic bending drive agrees with the directly filtered one (the muscles' recipe).
    let t = &run.trajectory.t;
    let dt = t[1] - t[0];
    let t_min = m.window[0];
    for (k, pm) in m.pairs.iter().enumerate() {
        let v = run.trajectory.v(2 * k);
        let d = run.trajectory.v(2 * k + 1);
        let x: Vec<f64> = v
            .iter()
            .zip(d)
            .map(|(a, b)| a.max(0.0) - b.max(0.0))
            .collect();
        let b = undulate_body::filter::gaussian_filter1d(&x, 4.0 / dt, 4.0);
        let direct = bending_of(t, &b, p, t_min).unwrap();
        let amp = pm.bending_amplitude.unwrap();
        assert!(
            (amp - direct.amplitude).abs() < 5e-3 * direct.amplitude,
            "pair {k}: {amp} vs {}",
            direct.amplitude
        );
        let s = pm.sinusoidality.unwrap();
        assert!(
            (s - direct.sinusoidality).abs() < 5e-3,
            "pair {k}: {s} vs {}",
            direct.sinusoidality
        );
        let ph = pm.bending_phase.unwrap();
        let dph = (ph - direct.phase + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        assert!(dph.abs() < 5e-3, "pair {k}: phase {ph} vs {}", direct.phase);
    }
}

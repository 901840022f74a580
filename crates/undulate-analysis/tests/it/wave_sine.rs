//! Wave metrics on a pure sine travelling wave with known period, lags and wavelength.

use undulate_analysis::wave::{
    WaveDirection, WaveMetrics, WaveOptions, bending_of, wavelength_from_phases,
};
use undulate_core::{Model, Network, Trajectory};

#[test]
fn pure_sine_wave() {
    // v_Vk = 2 sin(omega (t - k c)), v_Dk = 2 sin(omega (t - k c) - pi): a wave of period T whose
    // pairs lag by c each, on the paper's 12-pair network (names and pairs only).
    let net = Network::from_model(&Model::paper()).unwrap();
    let (period, c) = (40.0, 1.7);
    let omega = std::f64::consts::TAU / period;
    let t: Vec<f64> = (0..8001).map(|i| i as f64 * 0.1).collect();
    let mut v = Vec::new();
    for n in &net.neurons {
        let k = n.pair.unwrap() as f64;
        let shift = if n.name.starts_with('D') {
            std::f64::consts::PI
        } else {
            0.0
        };
        v.push(
            t.iter()
                .map(|t| 2.0 * (omega * (t - k * c) - shift).sin())
                .collect::<Vec<f64>>(),
        );
    }
    let w = vec![vec![0.0; t.len()]; v.len()];
    let names = net.neurons.iter().map(|n| n.name.clone()).collect();
    // Not a solution of the network: the network's slopes are only a guide for the Hermite
    // refinement, which stays bracketed by the samples, so the crossings are still exact to 1e-6.
    let traj = Trajectory::from_series(t.clone(), names, &v, &w);
    let m = WaveMetrics::from_run(&traj, &net, &Default::default(), &WaveOptions::default());
    assert!((m.period.unwrap() - period).abs() < 1e-6, "{:?}", m.period);
    assert!((m.head_antiphase.unwrap() - 0.5).abs() < 1e-6);
    assert!(m.all_locked);
    for p in &m.pairs {
        assert!(
            (p.lag.unwrap() - p.pair as f64 * c).abs() < 1e-5,
            "pair {}: {:?}",
            p.pair,
            p.lag
        );
        assert!((p.lag_fraction.unwrap() - p.pair as f64 * c / period).abs() < 1e-6);
        assert!((p.antiphase.unwrap() - 0.5).abs() < 1e-6);
        assert!((p.firing_ratio.unwrap() - 1.0).abs() < 1e-9);
    }
    assert_eq!(m.wave_direction, WaveDirection::HeadToTail);
    // 12 pairs over one body length: c per 1/12 body length, so speed 1 / (12 c) and wavelength
    // speed * period.
    let speed = 1.0 / (12.0 * c);
    assert!((m.wave_speed.unwrap() - speed).abs() < 1e-6 * speed);
    assert!((m.neural_wavelength_body_lengths.unwrap() - speed * period).abs() < 1e-5);
    // Bending wavelength: relu(sin) - relu(-sin) = sin, so the drive is a sine of the same phase.
    assert!(
        (m.wavelength_body_lengths.unwrap() - speed * period).abs() < 1e-5,
        "{:?}",
        m.wavelength_body_lengths
    );
    // relu(2 sin) - relu(-2 sin) = 2 sin, filtered by the Gaussian: amplitude 2 exp(-(omega sigma)^2/2).
    let gain = (-0.5 * (omega * 4.0f64).powi(2)).exp();
    for a in &m.amplitude_profile {
        assert!((a.unwrap() - 2.0 * gain).abs() < 1e-3, "{a:?}");
    }
    assert!((m.sinusoidality.unwrap() - 1.0).abs() < 1e-6);

    // The time-domain path on the bare sine.
    let b = bending_of(&t, &v[0], period, 200.0).unwrap();
    assert!((b.amplitude - 2.0).abs() < 1e-3 && (b.sinusoidality - 1.0).abs() < 1e-6);
    // A square-ish wave is less sinusoidal: share of a square wave's power in its fundamental is 8/pi^2.
    let sq: Vec<f64> = v[0].iter().map(|x| x.signum()).collect();
    let b = bending_of(&t, &sq, period, 200.0).unwrap();
    assert!(
        (b.sinusoidality - 8.0 / std::f64::consts::PI.powi(2)).abs() < 5e-3,
        "{}",
        b.sinusoidality
    );
    // Phases along a body give the wavelength directly.
    let pos: Vec<f64> = (0..12).map(|k| (k as f64 + 0.5) / 12.0).collect();
    let ph: Vec<f64> = (0..12).map(|k| -(omega * k as f64 * c)).collect();
    let (wl, dir) = wavelength_from_phases(&pos, &ph).unwrap();
    assert!((wl - speed * period).abs() < 1e-9 && dir == WaveDirection::HeadToTail);
    // No lock, no wavelength: a pair at another frequency.
    let mut v2 = v.clone();
    for i in [10, 11] {
        v2[i] = t.iter().map(|t| 2.0 * (omega * 1.3 * t).sin()).collect();
    }
    let traj2 = Trajectory::from_series(t.clone(), traj.names.clone(), &v2, &w);
    let m2 = WaveMetrics::from_run(&traj2, &net, &Default::default(), &WaveOptions::default());
    assert!(!m2.all_locked && !m2.pairs[5].locked && m2.wavelength_body_lengths.is_none());
    assert!((m2.pairs[5].firing_ratio.unwrap() - 1.3).abs() < 1e-3);
    // Degenerate inputs never panic.
    let empty = Trajectory::from_series(
        vec![],
        traj.names.clone(),
        &vec![vec![]; 24],
        &vec![vec![]; 24],
    );
    let m3 = WaveMetrics::from_run(&empty, &net, &Default::default(), &WaveOptions::default());
    assert!(m3.period.is_none() && !m3.all_locked);
}

//! Unit tests of the wave metrics.

use super::bending::kernels;
use super::firing::refine;
use super::*;
use std::f64::consts::TAU;

#[test]
fn hysteresis_ignores_ripple() {
    let t: Vec<f64> = (0..2001).map(|i| i as f64 * 0.01).collect();
    // A slow sine plus ripple that crosses zero many times near each upward crossing.
    let x: Vec<f64> = t
        .iter()
        .map(|t| (TAU * t / 5.0).sin() + 0.05 * (TAU * t * 20.0).sin())
        .collect();
    let c = crossings(&t, &x, None, 0.0, 0.5, 0.0);
    assert_eq!(c.len(), 3, "{c:?}");
}

#[test]
fn relative_phase_wraps() {
    let a: Vec<f64> = (0..20).map(|i| i as f64 * 10.0).collect();
    let b: Vec<f64> = a.iter().map(|x| x + 9.5).collect();
    let (m, s) = relative_phase(&a, &b, 10.0).unwrap();
    assert!((m + 0.05).abs() < 1e-12 && s < 1e-6, "{m} {s}");
}

#[test]
fn wavelength_of_a_pure_wave() {
    let pos: Vec<f64> = (0..12).map(|k| (k as f64 + 0.5) / 12.0).collect();
    let ph: Vec<f64> = pos
        .iter()
        .map(|s| (1.0 - TAU * s / 0.8).rem_euclid(TAU) - std::f64::consts::PI)
        .collect();
    let (l, d) = wavelength_from_phases(&pos, &ph).unwrap();
    assert!((l - 0.8).abs() < 1e-12);
    assert_eq!(d, WaveDirection::HeadToTail);
}

/// The block-skipping detector finds exactly what a sample-by-sample one finds, NaNs,
/// infinities, ripples and series of every length included.
#[test]
fn block_skipping_finds_the_same_crossings_as_the_plain_scan() {
    fn plain(t: &[f64], x: &[f64], thr: f64, hyst: f64, t_min: f64) -> Vec<f64> {
        let n = t.len().min(x.len());
        let (mut out, mut armed, low) = (Vec::new(), false, thr - hyst.abs());
        for i in 0..n {
            let xi = x[i];
            if !xi.is_finite() {
                armed = false;
                continue;
            }
            if xi < low {
                armed = true;
            }
            if armed && i + 1 < n && xi < thr && x[i + 1] >= thr && x[i + 1].is_finite() {
                armed = false;
                if t[i + 1] >= t_min {
                    let tc = refine(t, x, i, None, thr);
                    if tc >= t_min {
                        out.push(tc);
                    }
                }
            }
        }
        out
    }
    let mut seed = 12345u64;
    let mut rand = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut found = 0;
    for len in [0, 1, 2, 15, 16, 17, 33, 100, 1000] {
        for trial in 0..20 {
            let t: Vec<f64> = (0..len).map(|i| i as f64 * 0.1).collect();
            let x: Vec<f64> = (0..len)
                .map(|i| {
                    let u = rand();
                    if trial % 4 == 1 && u < 0.01 {
                        f64::NAN
                    } else if trial % 4 == 2 && u < 0.01 {
                        f64::INFINITY
                    } else {
                        (i as f64 * 0.05 * (1.0 + trial as f64)).sin() + 0.3 * (rand() - 0.5)
                    }
                })
                .collect();
            let t_min = if trial % 2 == 0 {
                0.0
            } else {
                len as f64 * 0.03
            };
            let want = plain(&t, &x, 0.1, 0.4, t_min);
            let got = crossings(&t, &x, None, 0.1, 0.4, t_min);
            assert_eq!(got.len(), want.len(), "len {len} trial {trial}");
            for (a, b) in got.iter().zip(&want) {
                assert_eq!(a.to_bits(), b.to_bits());
            }
            found += want.len();
        }
    }
    assert!(found > 100, "{found}");
}

#[test]
fn every_instruction_set_path_gives_the_same_bits() {
    // (The muscle filter's paths are tested in `undulate_body::filter`.)
    let table: Vec<f64> = (0..40 * 21).map(|i| (i as f64 * 0.71).cos()).collect();
    let drives: Vec<Vec<f64>> = (0..3)
        .map(|k| {
            (0..40)
                .map(|i| ((i * (k + 3)) % 17) as f64 * 0.1 - 0.8)
                .collect()
        })
        .collect();
    let block: Vec<(usize, &[f64])> = drives.iter().map(|d| &d[..]).enumerate().collect();
    let mut reference: Option<Vec<f64>> = None;
    for isa in Isa::available() {
        // Width 21: two whole vectors and a remainder.
        let mut projection = vec![0.5; 3 * 21];
        kernels::project(isa, &table, 21, &block, &mut projection);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        match &reference {
            None => reference = Some(projection),
            Some(p) => assert_eq!(bits(p), bits(&projection), "{isa:?} projection"),
        }
    }
    // The projection is the plain sum in sample order.
    let p = reference.unwrap();
    for (k, d) in drives.iter().enumerate() {
        for j in 0..21 {
            let mut s = 0.5;
            for i in 0..40 {
                s += d[i] * table[i * 21 + j];
            }
            assert_eq!(s.to_bits(), p[k * 21 + j].to_bits());
        }
    }
    // Whole runs, an unlocked chain (the filter) and a locked one (the projections).
    for gap in ["coupling.gap=0.05", "coupling.gap=0.07"] {
        let model = undulate_core::Model::load(
            None,
            &[gap, "simulation.t_end=1000", "simulation.samples=2001"],
        )
        .unwrap();
        let run = undulate_core::simulate(&model).unwrap();
        let opts = WaveOptions::default();
        let (net, mus) = (&run.network, &model.muscles);
        let base = WaveMetrics::from_run_on(Isa::Baseline, &run.trajectory, net, mus, &opts);
        assert_eq!(base.all_locked, gap.ends_with("0.07"), "{gap}");
        for isa in Isa::available() {
            let m = WaveMetrics::from_run_on(isa, &run.trajectory, net, mus, &opts);
            assert_eq!(format!("{m:?}"), format!("{base:?}"), "{gap} {isa:?}");
        }
    }
}

//! The elastic body's own undulation: the frequency, wavelength and curvature amplitude profile of
//! the curvature wave on its midline (`body.mechanics = "elastic"`).
//!
//! Gait measurements on real worms (Fang-Yen et al. 2010, PNAS 107:20323) are of the body's
//! curvature, not of its neurons. In the closed loop the two differ: the medium holds the body
//! back, so the body's wave can be shorter and smaller than the drive's, and without a head CPG
//! the rhythm is the body's own. [`WaveMetrics`](crate::wave::WaveMetrics) measures the neural
//! wave (the head pair's firings, the phase of the filtered drive); [`BodyWave`] measures the
//! mechanical one, from each pair's dimensionless curvature
//! ([`MechanicalRun::curvatures`]: curvature times body length at the pair's middle).
//!
//! * **Period**: the mean spacing of the upward crossings of its mean by the curvature of the
//!   middle pair (`P / 2`), found by [`crate::wave::crossings`] with half its amplitude as the
//!   hysteresis; at least three crossings (two whole cycles) in the window.
//! * **Amplitude** per pair: `sqrt(2)` times the standard deviation of its curvature (a
//!   sinusoid's amplitude) over the whole cycles between the first and last crossing, or over
//!   the window when there is no period.
//! * **Wavelength**: each pair's phase at the body's frequency (its Fourier coefficient over the
//!   whole cycles between the first and last crossing, trapezoidal weights), unwrapped from head
//!   to tail; the least-squares slope `d phase / d s` over the pairs whose amplitude is at least
//!   a tenth of the largest (at least three) gives `lambda = -2 pi / slope` body lengths,
//!   positive when the wave travels from head to tail.

use crate::wave::crossings;
use serde::Serialize;
use undulate_body::mechanics::MechanicalRun;

/// The body's curvature wave over an analysis window (module doc).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BodyWave {
    /// Period of the middle pair's curvature (model time units; `None` with under two cycles).
    pub period: Option<f64>,
    /// Its frequency in Hz (`seconds_per_unit` seconds per model time unit).
    pub frequency_hz: Option<f64>,
    /// Wavelength of the curvature wave in body lengths, positive head to tail (`None` without
    /// a period or with fewer than three pairs that bend).
    pub wavelength_body_lengths: Option<f64>,
    /// Curvature amplitude per pair, head to tail (dimensionless: curvature times body length).
    pub curvature_amplitude: Vec<f64>,
}

impl BodyWave {
    /// The wave of `body`'s curvatures from `t_min` to the end.
    pub fn of_run(body: &MechanicalRun, t_min: f64, seconds_per_unit: f64) -> BodyWave {
        let t = body.times();
        let series: Vec<Vec<f64>> = (0..body.pairs)
            .map(|k| (0..t.len()).map(|i| body.curvatures(i)[k]).collect())
            .collect();
        BodyWave::of_series(
            t,
            body.curvature_positions(),
            &series,
            t_min,
            seconds_per_unit,
        )
    }

    /// The wave of the curvature `series` (one per pair, head first, sampled at `t`; series `k`
    /// measured at arc length `positions[k]` body lengths from the head) from `t_min` to the end.
    pub fn of_series(
        t: &[f64],
        positions: &[f64],
        series: &[Vec<f64>],
        t_min: f64,
        seconds_per_unit: f64,
    ) -> BodyWave {
        let start = t.partition_point(|&x| x < t_min);
        let (mean, amp): (Vec<f64>, Vec<f64>) = series
            .iter()
            .map(|x| {
                let w = &x[start.min(x.len())..];
                if w.is_empty() {
                    return (0.0, 0.0);
                }
                let n = w.len() as f64;
                let m = w.iter().sum::<f64>() / n;
                let var = w.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / n;
                (m, (2.0 * var).sqrt())
            })
            .unzip();
        let mut out = BodyWave {
            period: None,
            frequency_hz: None,
            wavelength_body_lengths: None,
            curvature_amplitude: amp,
        };
        let p = series.len();
        if p == 0 {
            return out;
        }
        let mid = p / 2;
        let amp_mid = out.curvature_amplitude[mid];
        if amp_mid.is_nan() || amp_mid <= 1e-9 {
            return out;
        }
        let c = crossings(t, &series[mid], None, mean[mid], 0.5 * amp_mid, t_min);
        if c.len() < 3 {
            return out;
        }
        let period = (c[c.len() - 1] - c[0]) / (c.len() - 1) as f64;
        out.period = Some(period);
        out.frequency_hz = Some(1.0 / (period * seconds_per_unit));

        // Each pair's phase at the body's frequency over the whole cycles c[0]..c[last].
        let (a, b) = (
            t.partition_point(|&x| x < c[0]),
            t.partition_point(|&x| x <= c[c.len() - 1]),
        );
        if b < a + 2 {
            return out;
        }
        // The amplitudes again over the whole cycles (a part cycle biases a standard deviation).
        for (x, a_k) in series.iter().zip(out.curvature_amplitude.iter_mut()) {
            let w = &x[a..b.min(x.len())];
            let n = w.len() as f64;
            let m = w.iter().sum::<f64>() / n;
            *a_k = (2.0 * w.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / n).sqrt();
        }
        let amp = &out.curvature_amplitude;
        let omega = std::f64::consts::TAU / period;
        let phase = |x: &[f64]| {
            let (mut re, mut im) = (0.0, 0.0);
            for i in a..b {
                let dt_l = if i > a { t[i] - t[i - 1] } else { 0.0 };
                let dt_r = if i + 1 < b { t[i + 1] - t[i] } else { 0.0 };
                let w = 0.5 * (dt_l + dt_r);
                let (s, co) = (omega * t[i]).sin_cos();
                re += w * x[i] * co;
                im -= w * x[i] * s;
            }
            im.atan2(re)
        };
        let top = amp.iter().cloned().fold(0.0, f64::max);
        let mut pts: Vec<(f64, f64)> = Vec::new();
        let mut last: Option<f64> = None;
        for (k, x) in series.iter().enumerate() {
            if amp[k] < 0.1 * top {
                continue;
            }
            let mut ph = phase(x);
            if let Some(l) = last {
                // Unwrap: the step from the previous bending pair into (-pi, pi].
                let tau = std::f64::consts::TAU;
                ph = l + (ph - l - tau * ((ph - l) / tau).round());
            }
            last = Some(ph);
            pts.push((positions[k], ph));
        }
        if pts.len() < 3 {
            return out;
        }
        let n = pts.len() as f64;
        let (ms, mp) = (
            pts.iter().map(|q| q.0).sum::<f64>() / n,
            pts.iter().map(|q| q.1).sum::<f64>() / n,
        );
        let sxy: f64 = pts.iter().map(|q| (q.0 - ms) * (q.1 - mp)).sum();
        let sxx: f64 = pts.iter().map(|q| (q.0 - ms) * (q.0 - ms)).sum();
        let slope = sxy / sxx;
        if slope.is_finite() && slope != 0.0 {
            out.wavelength_body_lengths = Some(-std::f64::consts::TAU / slope);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A travelling curvature wave `A_k sin(2 pi (t / T - s_k / lambda))` on 12 pairs.
    fn wave(period: f64, lambda: f64, amp: impl Fn(usize) -> f64) -> (Vec<f64>, Vec<Vec<f64>>) {
        let t: Vec<f64> = (0..4001).map(|i| i as f64 * 0.05).collect();
        let series = (0..12)
            .map(|k| {
                let s = (k as f64 + 0.5) / 12.0;
                t.iter()
                    .map(|&x| amp(k) * (std::f64::consts::TAU * (x / period - s / lambda)).sin())
                    .collect()
            })
            .collect();
        (t, series)
    }

    /// The pairs' middles, where `wave` samples the curvature.
    fn middles() -> Vec<f64> {
        (0..12).map(|k| (k as f64 + 0.5) / 12.0).collect()
    }

    #[test]
    fn a_known_travelling_wave_is_measured() {
        for (period, lambda) in [(7.3, 0.65), (31.0, 1.5), (12.0, -0.9)] {
            let (t, s) = wave(period, lambda, |k| 2.0 + 0.5 * (k as f64 * 0.3).sin());
            let w = BodyWave::of_series(&t, &middles(), &s, 50.0, 0.05);
            let p = w.period.unwrap();
            assert!((p - period).abs() < 1e-3 * period, "{p} vs {period}");
            let f = w.frequency_hz.unwrap();
            assert!((f - 1.0 / (period * 0.05)).abs() < 1e-3 * f);
            let l = w.wavelength_body_lengths.unwrap();
            assert!((l - lambda).abs() < 1e-2 * lambda.abs(), "{l} vs {lambda}");
            for (k, a) in w.curvature_amplitude.iter().enumerate() {
                let want = 2.0 + 0.5 * (k as f64 * 0.3).sin();
                assert!((a - want).abs() < 1e-2 * want, "pair {k}: {a} vs {want}");
            }
        }
    }

    #[test]
    fn a_standing_or_still_body_has_no_wavelength() {
        // A still body: no period, no wavelength, zero amplitudes.
        let (t, s) = wave(10.0, 1.0, |_| 0.0);
        let w = BodyWave::of_series(&t, &middles(), &s, 0.0, 0.05);
        assert_eq!((w.period, w.wavelength_body_lengths), (None, None));
        assert!(w.curvature_amplitude.iter().all(|&a| a == 0.0));
        // A standing wave (every pair in phase): an infinite wavelength is reported as none.
        let (t, s) = wave(10.0, f64::INFINITY, |_| 1.0);
        let w = BodyWave::of_series(&t, &middles(), &s, 0.0, 0.05);
        assert!(w.period.is_some());
        assert!(
            w.wavelength_body_lengths.is_none_or(|l| l.abs() > 100.0),
            "{:?}",
            w.wavelength_body_lengths
        );
    }
}

//! The joint delay embedding of several simultaneous series (a worm's eigenworm amplitudes
//! `a1..aK`): each series with its own delays, `(a_1(t), a_1(t + L_1), .., a_1(t + (E - 1) L_1),
//! .., a_K(t), .., a_K(t + (E - 1) L_K))`, and on it the largest exponent, its verdict and the
//! correlation dimension ([`analyze_joint`]; `undulate chaos --recording FILE.wcon`).
//!
//! * Each series is standardised (mean 0, standard deviation 1), so that every amplitude weighs
//!   alike in the distances.
//! * Its delay `L_k` is chosen as for one series ([`crate::embedding::choose_lag`]); the Theiler
//!   window is the longest of the series' mean periods.
//! * The delays per series `E` are the first with under 5% false nearest neighbours of the joint
//!   embedding (Kennel's tests, as [`crate::delay::false_neighbour_fraction`], the next
//!   delay of every series added at once; the attractor's size is `sqrt(K)`), else the one with
//!   the fewest, at most [`MAX_DELAYS`].
//! * The points are laid out column by column, coordinate `d` of point `t` at `d M + t` (`M`
//!   points): that is a delay embedding of the concatenated columns with delay `M`, so the
//!   estimators of a single series (the neighbour tree, Rosenstein's and Kantz's curves, their
//!   scaling regions and verdict, [`crate::lyapunov::estimate_series`]; the correlation sum,
//!   [`super::dimension`]) run on it unchanged. The shortest `L_k` is the delay that makes it a
//!   sampled flow (aligned separations, local slopes over several delays).
//!
//! The surrogate test, the spectrum from local Jacobians and the 0-1 test are of one series (the
//! Jacobian's companion form and the surrogates' Fourier phases need a scalar series) and are
//! not part of the joint report; the verdict is the divergence curve's.

use super::dimension::{self, CorrelationDimension};
use crate::delay::nearest_neighbours;
use crate::lyapunov::{
    Chosen, LyapunovError, SeriesEstimate, SeriesOptions, check_series, estimate_embedded,
};
use serde::Serialize;

/// Most delays per series tried.
pub const MAX_DELAYS: usize = 6;

/// The joint analysis (the JSON of `undulate chaos --recording` without `--column`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointReport {
    /// Largest exponent per time unit (Rosenstein in the scaling region).
    pub lyapunov_max: f64,
    /// `"chaotic"`, `"periodic / not chaotic"` or `"noise"`.
    pub verdict: &'static str,
    /// Why, in words.
    pub reason: String,
    /// Correlation dimension of the joint embedding, `None` without a scaling region.
    pub correlation_dimension: Option<f64>,
    /// The series embedded, in order.
    pub channels: Vec<String>,
    /// Delay of each series, samples.
    pub lags: Vec<usize>,
    /// Delays per series `E`.
    pub delays_per_channel: usize,
    /// `"given"`, `"false_nearest_neighbours_below_5%"` or `"false_nearest_neighbours_fewest"`.
    pub delays_from: &'static str,
    /// False-neighbour fraction with 1, 2, .. delays per series (empty when given).
    pub false_neighbours: Vec<f64>,
    /// Coordinates of a point (`channels x delays_per_channel`).
    pub emb_dim: usize,
    /// Theiler window, samples.
    pub min_tsep: usize,
    /// Sampling interval.
    pub dt: f64,
    /// Samples of each series.
    pub samples: usize,
    /// The largest exponent's estimate in full (its `lag` is the column length of the layout,
    /// module docs).
    pub largest: SeriesEstimate,
    /// The correlation sum in full.
    pub dimension: Option<CorrelationDimension>,
}

/// The points of the joint embedding, column-major (module docs), and their number.
fn layout(series: &[Vec<f64>], lags: &[usize], delays: usize) -> Option<(Vec<f64>, usize)> {
    let n = series[0].len();
    let span = lags.iter().map(|l| l * (delays - 1)).max()?;
    let m = n.checked_sub(span)?;
    let mut z = Vec::with_capacity(m * delays * series.len());
    for (s, &l) in series.iter().zip(lags) {
        for e in 0..delays {
            z.extend_from_slice(&s[e * l..e * l + m]);
        }
    }
    Some((z, m))
}

/// Share of false nearest neighbours of the joint embedding with `delays` delays per series when
/// the next delay of every series is added (module docs), on at most 2000 points.
fn joint_false_fraction(series: &[Vec<f64>], lags: &[usize], delays: usize, tsep: usize) -> f64 {
    let Some((z, m)) = layout(series, lags, delays + 1) else {
        return f64::NAN;
    };
    let k = series.len();
    let emb = k * delays;
    // The first `delays` delays of each series, laid out over the same m points.
    let mut zd = Vec::with_capacity(m * emb);
    for c in 0..k {
        for e in 0..delays {
            let col = c * (delays + 1) + e;
            zd.extend_from_slice(&z[col * m..(col + 1) * m]);
        }
    }
    let ra = (k as f64).sqrt();
    let step = m.div_ceil(2000).max(1);
    let queries: Vec<usize> = (0..m).step_by(step).collect();
    let found = nearest_neighbours(&zd, emb, m, m, tsep, queries.iter().copied(), usize::MAX);
    let (mut false_nn, mut total) = (0usize, 0usize);
    for (&i, &(r, j)) in queries.iter().zip(&found) {
        if j == usize::MAX {
            continue;
        }
        let extra: f64 = (0..k)
            .map(|c| {
                let col = c * (delays + 1) + delays;
                (z[col * m + i] - z[col * m + j]).powi(2)
            })
            .sum::<f64>()
            .sqrt();
        let r_next = (r * r + extra * extra).sqrt();
        total += 1;
        if (r > 0.0 && extra / r > 15.0) || r_next / ra > 2.0 {
            false_nn += 1;
        }
    }
    if total == 0 {
        f64::NAN
    } else {
        false_nn as f64 / total as f64
    }
}

/// The largest exponent, verdict and correlation dimension of the joint delay embedding of the
/// `channels` (`(name, samples)`, all sampled together every `dt`; module docs). `opts.emb_dim`
/// is the delays per series, `opts.lag` one delay for every series, `opts.min_tsep` the Theiler
/// window, each chosen from the data when `None`.
pub fn analyze_joint(
    channels: &[(String, Vec<f64>)],
    dt: f64,
    opts: &SeriesOptions,
    dimension_tolerance: f64,
) -> Result<JointReport, LyapunovError> {
    let Some(first) = channels.first() else {
        return Err(LyapunovError::Input("no series to embed".into()));
    };
    let n = first.1.len();
    for (name, s) in channels {
        if s.len() != n {
            return Err(LyapunovError::Input(format!(
                "series {name} has {} samples, {} has {n}: a joint embedding needs them together",
                s.len(),
                first.0
            )));
        }
        check_series(s, dt).map_err(|e| LyapunovError::Input(format!("series {name}: {e}")))?;
    }
    let series: Vec<Vec<f64>> = channels
        .iter()
        .map(|(_, s)| {
            let mean = s.iter().sum::<f64>() / n as f64;
            let sd = (s.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
            s.iter().map(|v| (v - mean) / sd).collect()
        })
        .collect();
    let lags: Vec<usize> = match opts.lag {
        Some(0) => return Err(LyapunovError::Input("lag = 0 must be at least 1".into())),
        Some(l) => vec![l; series.len()],
        None => series
            .iter()
            .map(|s| crate::embedding::choose_lag(s).0)
            .collect(),
    };
    let (min_tsep, min_tsep_from) = match opts.min_tsep {
        Some(t) => (t, "given"),
        None => (
            series
                .iter()
                .map(|s| crate::embedding::choose_min_tsep(s).0)
                .max()
                .unwrap_or(1),
            "mean_period",
        ),
    };
    let (delays, delays_from, false_neighbours) = match opts.emb_dim {
        Some(0) => {
            return Err(LyapunovError::Input(
                "emb_dim = 0 must be at least 1".into(),
            ));
        }
        Some(e) => (e, "given", Vec::new()),
        None => {
            let f: Vec<f64> = (1..=MAX_DELAYS)
                .map(|e| joint_false_fraction(&series, &lags, e, min_tsep))
                .collect();
            match f.iter().position(|v| v.is_finite() && *v < 0.05) {
                Some(i) => (i + 1, "false_nearest_neighbours_below_5%", f),
                None => {
                    let best = f
                        .iter()
                        .enumerate()
                        .filter(|(_, v)| v.is_finite())
                        .min_by(|a, b| a.1.total_cmp(b.1))
                        .map_or(1, |(i, _)| i + 1);
                    (best, "false_nearest_neighbours_fewest", f)
                }
            }
        }
    };
    let (z, m) = layout(&series, &lags, delays).ok_or_else(|| {
        LyapunovError::Input(format!(
            "{n} samples cannot be embedded with {delays} delays of up to {} samples",
            lags.iter().max().unwrap_or(&0)
        ))
    })?;
    let emb = series.len() * delays;
    let (lo, hi) = z
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let step = *lags.iter().min().unwrap_or(&1);
    let fresh = lags.iter().map(|l| (delays - 1) * l).max().unwrap_or(0) + 1;
    let largest = estimate_embedded(
        &z,
        dt,
        opts,
        (lo, hi),
        Chosen {
            emb,
            emb_from: delays_from,
            false_neighbours: false_neighbours.clone(),
            lag: m,
            lag_from: "column_length",
            min_tsep,
            min_tsep_from,
            step,
            fresh,
        },
    )?;
    let dimension = dimension::correlation_dimension(&z, emb, m, min_tsep, dimension_tolerance);
    let verdict = match largest.verdict {
        "noise / no scaling region" => "noise",
        v => v,
    };
    Ok(JointReport {
        lyapunov_max: largest.lyapunov_max,
        verdict,
        reason: largest.verdict_reason.clone(),
        correlation_dimension: dimension.as_ref().and_then(|d| d.dimension),
        channels: channels.iter().map(|c| c.0.clone()).collect(),
        lags,
        delays_per_channel: delays,
        delays_from,
        false_neighbours,
        emb_dim: emb,
        min_tsep,
        dt,
        samples: n,
        largest,
        dimension,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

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
    fn lorenz_x_and_z_together_give_its_exponent() {
        // The largest exponent of Lorenz (10, 28, 8/3) is 0.9056 (Benettin on its equations;
        // crates/undulate-analysis/tests/lyapunov_known.rs).
        let s = lorenz(10_000, 0.02);
        let ch = vec![
            ("x".to_string(), s.iter().map(|v| v[0]).collect::<Vec<_>>()),
            ("z".to_string(), s.iter().map(|v| v[2]).collect()),
        ];
        let r = analyze_joint(&ch, 0.02, &SeriesOptions::default(), 0.1).unwrap();
        assert_eq!(r.verdict, "chaotic", "{}", r.reason);
        assert!(
            (r.lyapunov_max / 0.9056 - 1.0).abs() < 0.1,
            "{} ({r:?})",
            r.lyapunov_max
        );
        assert_eq!(r.emb_dim, 2 * r.delays_per_channel);
    }

    #[test]
    fn a_limit_cycle_in_two_amplitudes_is_not_chaos() {
        // Two phase-shifted harmonics of one cycle (a travelling wave's first two eigenworms).
        let ch: Vec<(String, Vec<f64>)> = (0..2)
            .map(|k| {
                let v = (0..6000)
                    .map(|i| {
                        let p = i as f64 * 0.05 + k as f64 * 1.3;
                        p.sin() + 0.3 * (2.0 * p).cos()
                    })
                    .collect();
                (format!("a{}", k + 1), v)
            })
            .collect();
        let r = analyze_joint(&ch, 0.05, &SeriesOptions::default(), 0.1).unwrap();
        assert_ne!(r.verdict, "chaotic", "{}", r.reason);
    }

    #[test]
    fn unequal_lengths_are_an_error() {
        let ch = vec![
            (
                "a1".to_string(),
                vec![0.0, 1.0, 2.0, 0.5, 1.5, 0.2, 0.9, 1.1, 0.3, 0.7, 1.9],
            ),
            ("a2".to_string(), vec![1.0; 3]),
        ];
        let e = analyze_joint(&ch, 1.0, &SeriesOptions::default(), 0.1)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("series a2 has 3 samples"), "{e}");
    }
}

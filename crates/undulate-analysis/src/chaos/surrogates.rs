//! The surrogate-data test against linear Gaussian noise (Theiler et al. 1992), with iterated
//! amplitude-adjusted Fourier-transform surrogates (Schreiber and Schmitz 1996).
//!
//! The null hypothesis: the series is a static monotone transform of a linear Gaussian process.
//! Each IAAFT surrogate keeps the series' values (the same sorted amplitudes) and, as closely as
//! both allow together, its power spectrum, with everything else (the phases) random: starting
//! from a random shuffle it alternates replacing the Fourier amplitudes by the original's (phases
//! kept) and the values by the original's sorted values (ranks kept), until the ranks no longer
//! change or [`MAX_ITERATIONS`] passes.
//!
//! The discriminating statistic is the nonlinear prediction error: each delay vector's nearest
//! neighbour (more than the Theiler window away) predicts its value `horizon` samples ahead,
//! and the statistic is the RMS error of those predictions over the series' standard deviation.
//! Determinism makes the data more predictable than any of its linear surrogates; linear noise
//! is predicted as well (or badly) as its surrogates. The p-value is the rank one, one-sided:
//! `p = (1 + #{surrogates predicted at least as well as the data}) / (count + 1)`, and the null is
//! rejected when `p <= alpha`.
//!
//! The test runs on at most [`MAX_LENGTH`] samples (the first), which keeps the Fourier transforms
//! cheap; surrogates are drawn from ChaCha8 with a given seed, so the result is reproducible.

use crate::delay::{embed_len, nearest_neighbours};
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use rustfft::{FftPlanner, num_complex::Complex};
use serde::Serialize;

/// Most IAAFT passes per surrogate.
pub const MAX_ITERATIONS: usize = 100;
/// Longest stretch of the series the test uses.
pub const MAX_LENGTH: usize = 8192;
/// Most reference points of the prediction error.
pub const MAX_PREDICTIONS: usize = 2000;

/// The surrogate test's result (`surrogates` in the JSON of `undulate chaos`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SurrogateTest {
    /// The data's statistic (normalised nonlinear prediction error).
    pub statistic: f64,
    /// Rank p-value (one-sided).
    pub p_value: f64,
    /// Number of surrogates.
    pub count: usize,
    /// Each surrogate's statistic.
    pub surrogate_statistics: Vec<f64>,
    /// Whether the null (linear Gaussian noise, monotonically transformed) is rejected at `alpha`.
    pub rejected: bool,
    /// The significance level.
    pub alpha: f64,
    /// Samples tested.
    pub samples: usize,
    /// Prediction horizon, samples.
    pub horizon: usize,
}

/// One IAAFT surrogate of `x` (module docs).
pub fn iaaft(x: &[f64], rng: &mut ChaCha8Rng) -> Vec<f64> {
    let n = x.len();
    let mut planner = FftPlanner::new();
    let fwd = planner.plan_fft_forward(n);
    let inv = planner.plan_fft_inverse(n);
    let mut sorted = x.to_vec();
    sorted.sort_by(f64::total_cmp);
    let mut buf: Vec<Complex<f64>> = x.iter().map(|&v| Complex::new(v, 0.0)).collect();
    fwd.process(&mut buf);
    let amp: Vec<f64> = buf.iter().map(|c| c.norm()).collect();
    // A random shuffle (Fisher-Yates).
    let mut s = x.to_vec();
    for i in (1..n).rev() {
        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
        s.swap(i, j);
    }
    let mut ranks: Vec<u32> = Vec::new();
    let mut order: Vec<(f64, u32)> = Vec::with_capacity(n);
    for _ in 0..MAX_ITERATIONS {
        for (b, &v) in buf.iter_mut().zip(&s) {
            *b = Complex::new(v, 0.0);
        }
        fwd.process(&mut buf);
        for (b, &a) in buf.iter_mut().zip(&amp) {
            let norm = b.norm();
            *b = if norm > 0.0 {
                *b * (a / norm)
            } else {
                Complex::new(a, 0.0)
            };
        }
        inv.process(&mut buf);
        order.clear();
        order.extend(buf.iter().enumerate().map(|(i, c)| (c.re, i as u32)));
        order.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let changed = ranks.is_empty() || order.iter().zip(&ranks).any(|(a, b)| a.1 != *b);
        for (rank, &(_, i)) in order.iter().enumerate() {
            s[i as usize] = sorted[rank];
        }
        if !changed {
            break;
        }
        ranks.clear();
        ranks.extend(order.iter().map(|p| p.1));
    }
    s
}

/// Normalised nonlinear prediction error of `x` in the `(emb, lag)` embedding, `horizon` samples
/// ahead, neighbours more than `theiler` apart (module docs).
pub fn prediction_error(x: &[f64], emb: usize, lag: usize, theiler: usize, horizon: usize) -> f64 {
    let span = (emb - 1) * lag;
    let Some(m) = embed_len(x.len().saturating_sub(horizon), emb, lag) else {
        return f64::NAN;
    };
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let sd = (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
    let step = m.div_ceil(MAX_PREDICTIONS).max(1);
    let queries: Vec<usize> = (0..m).step_by(step).collect();
    let found = nearest_neighbours(x, emb, lag, m, theiler, queries.iter().copied(), usize::MAX);
    let (mut s, mut c) = (0.0, 0usize);
    for (&i, &(_, j)) in queries.iter().zip(&found) {
        if j == usize::MAX {
            continue;
        }
        let e = x[i + span + horizon] - x[j + span + horizon];
        s += e * e;
        c += 1;
    }
    if c == 0 || !(sd > 0.0) {
        f64::NAN
    } else {
        (s / c as f64).sqrt() / sd
    }
}

/// The surrogate test of `x` with `count` IAAFT surrogates drawn from `seed` (module docs).
#[allow(clippy::too_many_arguments)]
pub fn surrogate_test(
    x: &[f64],
    emb: usize,
    lag: usize,
    theiler: usize,
    horizon: usize,
    count: usize,
    alpha: f64,
    seed: u64,
) -> SurrogateTest {
    let x = &x[..x.len().min(MAX_LENGTH)];
    let statistic = prediction_error(x, emb, lag, theiler, horizon);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let surrogate_statistics: Vec<f64> = (0..count)
        .map(|_| {
            let s = iaaft(x, &mut rng);
            prediction_error(&s, emb, lag, theiler, horizon)
        })
        .collect();
    let as_good = surrogate_statistics
        .iter()
        .filter(|&&v| !(v > statistic))
        .count();
    let p_value = (1 + as_good) as f64 / (count + 1) as f64;
    SurrogateTest {
        statistic,
        p_value,
        count,
        surrogate_statistics,
        rejected: p_value <= alpha,
        alpha,
        samples: x.len(),
        horizon,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_surrogate_keeps_the_values_and_nearly_the_spectrum() {
        let x: Vec<f64> = (0..1024)
            .map(|i| (i as f64 * 0.1).sin() + 0.3 * (i as f64 * 0.37).cos().powi(3))
            .collect();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let s = iaaft(&x, &mut rng);
        let (mut a, mut b) = (x.clone(), s.clone());
        a.sort_by(f64::total_cmp);
        b.sort_by(f64::total_cmp);
        assert_eq!(a, b);
        assert_ne!(x, s);
        let power = |v: &[f64]| {
            let mut buf: Vec<Complex<f64>> = v.iter().map(|&u| Complex::new(u, 0.0)).collect();
            FftPlanner::new()
                .plan_fft_forward(v.len())
                .process(&mut buf);
            buf.iter().map(|c| c.norm()).collect::<Vec<f64>>()
        };
        let (pa, pb) = (power(&x), power(&s));
        let total: f64 = pa.iter().map(|v| v * v).sum();
        let diff: f64 = pa.iter().zip(&pb).map(|(u, v)| (u - v).powi(2)).sum();
        assert!(diff / total < 0.01, "{}", diff / total);
    }
}

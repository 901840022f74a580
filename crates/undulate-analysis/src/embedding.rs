//! Delay-embedding parameters chosen from the data: the delay (first minimum of the mutual
//! information), the embedding dimension (false nearest neighbours) and the Theiler window (the
//! mean period), each with the rule that chose it, for [`crate::lyapunov::estimate_series`].
//!
//! * **Delay.** A series whose autocorrelation at one sample is already below `1/e` (a map, or
//!   noise) is embedded with delay 1: there is nothing to decorrelate. Otherwise the delay is the
//!   first local minimum of the mutual information `I(tau)` between `x(t)` and `x(t + tau)`
//!   (Fraser and Swinney 1986), estimated on a 32 x 32 equal-width histogram; where `I` has no
//!   minimum up to `n / 10`, the first lag at which the autocorrelation falls below `1/e`.
//! * **Dimension.** [`false_neighbour_fraction`] (Kennel et al. 1992) for `m = 1..=10`: the first
//!   `m` with under 5% false neighbours; if there is none, the first `m` with under 10% that the
//!   next dimension no longer halves (the floor that observation noise leaves); if there is none
//!   either, the dimension with the fewest.
//! * **Theiler window.** The mean period [`mean_period_samples`], as Rosenstein et al. (1993)
//!   advise and `nolds` does: a neighbour must come from another pass of the orbit.

use crate::delay::{false_neighbour_fraction, mean_period_samples};

/// Largest embedding dimension tried.
pub const MAX_EMB_DIM: usize = 10;

/// Bins per axis of the mutual-information histogram.
const MI_BINS: usize = 32;

/// Autocorrelation (mean removed, normalised to 1 at lag 0) at `lag`.
pub fn autocorrelation(x: &[f64], lag: usize) -> f64 {
    let n = x.len();
    if lag >= n {
        return 0.0;
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    let c0: f64 = x.iter().map(|v| (v - mean).powi(2)).sum();
    if !(c0 > 0.0) {
        return 0.0;
    }
    let c: f64 = (0..n - lag)
        .map(|i| (x[i] - mean) * (x[i + lag] - mean))
        .sum();
    c / c0
}

/// Mutual information in nats between `x(t)` and `x(t + lag)`, from a histogram of equal-width
/// bins over the series' range.
pub fn mutual_information(x: &[f64], lag: usize) -> f64 {
    let n = x.len();
    if lag >= n {
        return 0.0;
    }
    let (lo, hi) = x
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    if !(hi > lo) {
        return 0.0;
    }
    let bin = |v: f64| (((v - lo) / (hi - lo) * MI_BINS as f64) as usize).min(MI_BINS - 1);
    let pairs = n - lag;
    let mut joint = vec![0u32; MI_BINS * MI_BINS];
    let mut pa = [0u32; MI_BINS];
    let mut pb = [0u32; MI_BINS];
    for i in 0..pairs {
        let (a, b) = (bin(x[i]), bin(x[i + lag]));
        joint[a * MI_BINS + b] += 1;
        pa[a] += 1;
        pb[b] += 1;
    }
    let np = pairs as f64;
    let mut mi = 0.0;
    for a in 0..MI_BINS {
        for b in 0..MI_BINS {
            let c = joint[a * MI_BINS + b];
            if c > 0 {
                let pab = c as f64 / np;
                mi += pab * (pab / (pa[a] as f64 / np * pb[b] as f64 / np)).ln();
            }
        }
    }
    mi
}

/// The delay in samples and the rule that chose it (see the module docs):
/// `"autocorrelation_below_1/e_at_1"`, `"mutual_information_minimum"` or
/// `"autocorrelation_1/e"`.
pub fn choose_lag(x: &[f64]) -> (usize, &'static str) {
    let inv_e = 1.0 / std::f64::consts::E;
    if autocorrelation(x, 1) < inv_e {
        return (1, "autocorrelation_below_1/e_at_1");
    }
    let limit = (x.len() / 10).max(2);
    let mut prev = mutual_information(x, 1);
    let mut cur = mutual_information(x, 2);
    for lag in 2..limit {
        let next = mutual_information(x, lag + 1);
        if cur < prev && cur <= next {
            return (lag, "mutual_information_minimum");
        }
        prev = cur;
        cur = next;
    }
    for lag in 1..=limit {
        if autocorrelation(x, lag) < inv_e {
            return (lag, "autocorrelation_1/e");
        }
    }
    (limit, "autocorrelation_1/e")
}

/// The embedding dimension, the rule that chose it, and the false-neighbour fraction of each
/// dimension tried (from 1), for delay `lag` and Theiler window `min_tsep` (module docs).
pub fn choose_emb_dim(x: &[f64], lag: usize, min_tsep: usize) -> (usize, &'static str, Vec<f64>) {
    let fractions: Vec<f64> = (1..=MAX_EMB_DIM)
        .map(|e| false_neighbour_fraction(x, e, lag, min_tsep, 2000))
        .collect();
    if let Some(i) = fractions.iter().position(|f| f.is_finite() && *f < 0.05) {
        return (i + 1, "false_nearest_neighbours_below_5%", fractions);
    }
    for i in 0..MAX_EMB_DIM - 1 {
        let (f, g) = (fractions[i], fractions[i + 1]);
        if f.is_finite() && f < 0.1 && !(g < 0.5 * f) {
            return (i + 1, "false_nearest_neighbours_floor", fractions);
        }
    }
    let best = fractions
        .iter()
        .enumerate()
        .filter(|(_, f)| f.is_finite())
        .min_by(|a, b| a.1.total_cmp(b.1))
        .map_or(MAX_EMB_DIM, |(i, _)| i + 1);
    (best, "false_nearest_neighbours_fewest", fractions)
}

/// The Theiler window in samples and its rule (`"mean_period"`).
pub fn choose_min_tsep(x: &[f64]) -> (usize, &'static str) {
    (mean_period_samples(x), "mean_period")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mutual_information_of_a_copy_is_its_entropy_and_of_noise_near_zero() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let x: Vec<f64> = (0..20000)
            .map(|_| {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                (state >> 11) as f64 / (1u64 << 53) as f64
            })
            .collect();
        // Lag 0 pairs a sample with itself: I = H of the 32-bin histogram, about ln 32.
        assert!((mutual_information(&x, 0) - (32f64).ln()).abs() < 0.01);
        // Independent samples: near zero (the estimate's bias is about bins^2 / 2n = 0.026).
        assert!(
            mutual_information(&x, 1) < 0.05,
            "{}",
            mutual_information(&x, 1)
        );
    }

    #[test]
    fn a_sine_is_delayed_by_the_mutual_information_rule() {
        // Period 200 samples. The histogram estimate of a noise-free sine has shallow minima
        // before the quarter period; the rule takes the first, never a later one.
        let x: Vec<f64> = (0..20000)
            .map(|i| (i as f64 * std::f64::consts::TAU / 200.0).sin())
            .collect();
        let (lag, from) = choose_lag(&x);
        assert_eq!(from, "mutual_information_minimum");
        assert!((2..=55).contains(&lag), "{lag}");
    }

    #[test]
    fn the_henon_map_needs_two_dimensions() {
        let (mut a, mut b) = (0.1, 0.1);
        let mut x = Vec::new();
        for i in 0..5100 {
            let na = 1.0 - 1.4 * a * a + b;
            b = 0.3 * a;
            a = na;
            if i >= 100 {
                x.push(a);
            }
        }
        let (lag, _) = choose_lag(&x);
        assert_eq!(lag, 1);
        let (m, _, f) = choose_emb_dim(&x, lag, 10);
        assert_eq!(m, 2, "{f:?}");
    }
}

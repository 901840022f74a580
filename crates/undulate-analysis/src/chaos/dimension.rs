//! The correlation dimension (Grassberger and Procaccia 1983) of a delay embedding.
//!
//! `C(r)` is the share of pairs of delay vectors closer than `r`, over pairs more than the
//! Theiler window apart in time (Theiler 1986: neighbours along the same stretch of orbit would
//! make any flow look one-dimensional at small `r`). On an attractor `C(r) ~ r^D2` over a range
//! of `r` between the noise (or the lack of pairs) below and the attractor's size above. The
//! dimension is the least-squares slope of `ln C` against `ln r` over that *scaling region*:
//! among the windows of `ln r` (on a grid of [`BINS`] log-spaced radii) over which every local
//! slope (taken over [`LOCAL_SPAN`] bins) lies within `D (1 +- tolerance)` of the window's own
//! slope `D`, the widest in `ln r`, limited to radii where at least [`MIN_PAIRS`] pairs are closer
//! (below that the sum is counting noise) and `C(r) <= MAX_SHARE` (above that the attractor's
//! edge bends the curve).
//!
//! At most [`MAX_REFERENCES`] reference points (evenly spaced) are paired with every embedded
//! point: the sum's statistics come from the pairs, and `references x points` distances keep the
//! cost linear in the series' length.

use crate::delay::{dist, embed_len};
use serde::Serialize;

/// Log-spaced radii the correlation sum is evaluated at.
pub const BINS: usize = 96;
/// Bins over which a local slope `d ln C / d ln r` is taken.
pub const LOCAL_SPAN: usize = 4;
/// Fewest pairs closer than `r` for `C(r)` to enter the scaling region.
pub const MIN_PAIRS: u64 = 200;
/// Largest `C(r)` of the scaling region.
pub const MAX_SHARE: f64 = 0.2;
/// Smallest width in `ln r` of a scaling region.
pub const MIN_WIDTH: f64 = 1.0;
/// Reference points paired with every other point.
pub const MAX_REFERENCES: usize = 2000;

/// The correlation sum and the dimension read from it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CorrelationDimension {
    /// `D2`, the slope in the scaling region; `None` where there is none.
    pub dimension: Option<f64>,
    /// Standard error of that slope (least squares).
    pub std_error: Option<f64>,
    /// The scaling region `[r_lo, r_hi]` in the series' units.
    pub region: Option<[f64; 2]>,
    /// `ln r` of each radius.
    pub ln_r: Vec<f64>,
    /// `ln C(r)` (`-inf` where no pair is closer).
    pub ln_c: Vec<f64>,
    /// Local slopes `d ln C / d ln r` at each radius (`NaN` where undefined).
    pub local_slopes: Vec<f64>,
    /// Embedding used.
    pub emb_dim: usize,
    /// Delay used, samples.
    pub lag: usize,
    /// Theiler window used, samples.
    pub theiler: usize,
    /// Pairs counted.
    pub pairs: u64,
}

/// The correlation sum of the `(emb, lag)` delay vectors of `x` at [`BINS`] radii and its
/// dimension, excluding pairs at most `theiler` samples apart; `tolerance` is the relative spread
/// of local slopes allowed in the scaling region (module docs). `None` when the series is too
/// short for the embedding.
pub fn correlation_dimension(
    x: &[f64],
    emb: usize,
    lag: usize,
    theiler: usize,
    tolerance: f64,
) -> Option<CorrelationDimension> {
    let m = embed_len(x.len(), emb, lag)?;
    if m < 2 * theiler + 10 {
        return None;
    }
    let step = m.div_ceil(MAX_REFERENCES).max(1);
    let refs: Vec<usize> = (0..m).step_by(step).collect();
    // The range of distances: from a sample of pairs, widened so that nothing falls outside.
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for &i in refs.iter().step_by(refs.len().div_ceil(200).max(1)) {
        for j in (0..m).step_by(m.div_ceil(2000).max(1)) {
            if i.abs_diff(j) > theiler {
                let d = dist(x, i, j, emb, lag);
                if d > 0.0 {
                    lo = lo.min(d);
                    hi = hi.max(d);
                }
            }
        }
    }
    if !(hi > 0.0 && lo.is_finite()) {
        return None;
    }
    let (l0, l1) = ((lo / 1e3).ln(), (hi * 1.5).ln());
    let w = (l1 - l0) / BINS as f64;
    let mut hist = vec![0u64; BINS + 1];
    let mut pairs = 0u64;
    for &i in &refs {
        for j in 0..m {
            if i.abs_diff(j) <= theiler {
                continue;
            }
            pairs += 1;
            let d = dist(x, i, j, emb, lag);
            // Bin b holds the distances in [exp(l0 + b w), exp(l0 + (b + 1) w)).
            let b = if d > 0.0 {
                (((d.ln() - l0) / w).floor().max(0.0) as usize).min(BINS)
            } else {
                0
            };
            hist[b] += 1;
        }
    }
    if pairs == 0 {
        return None;
    }
    // C at r_k = exp(l0 + k w): the pairs in bins below k.
    let mut cum = vec![0u64; BINS + 1];
    for k in 1..=BINS {
        cum[k] = cum[k - 1] + hist[k - 1];
    }
    let ln_r: Vec<f64> = (0..=BINS).map(|k| l0 + k as f64 * w).collect();
    let ln_c: Vec<f64> = cum
        .iter()
        .map(|&c| {
            if c > 0 {
                (c as f64 / pairs as f64).ln()
            } else {
                f64::NEG_INFINITY
            }
        })
        .collect();
    let h = LOCAL_SPAN / 2;
    let local_slopes: Vec<f64> = (0..=BINS)
        .map(|k| {
            if k < h || k + h > BINS || !ln_c[k - h].is_finite() {
                f64::NAN
            } else {
                (ln_c[k + h] - ln_c[k - h]) / (ln_r[k + h] - ln_r[k - h])
            }
        })
        .collect();
    let usable: Vec<bool> = (0..=BINS)
        .map(|k| {
            cum[k] >= MIN_PAIRS
                && (cum[k] as f64 / pairs as f64) <= MAX_SHARE
                && local_slopes[k].is_finite()
                && local_slopes[k] > 0.0
        })
        .collect();
    let mut best: Option<(usize, usize)> = None;
    for a in 0..=BINS {
        if !usable[a] {
            continue;
        }
        let (mut mn, mut mx) = (f64::INFINITY, f64::NEG_INFINITY);
        for b in a..=BINS {
            if !usable[b] {
                break;
            }
            mn = mn.min(local_slopes[b]);
            mx = mx.max(local_slopes[b]);
            if mx > mn * (1.0 + tolerance) / (1.0 - tolerance) {
                break;
            }
            if (ln_r[b] - ln_r[a]) < MIN_WIDTH {
                continue;
            }
            let s = slope(&ln_r[a..=b], &ln_c[a..=b]).0;
            if mn < s * (1.0 - tolerance) || mx > s * (1.0 + tolerance) {
                continue;
            }
            if best.is_none_or(|(p, q)| b - a > q - p) {
                best = Some((a, b));
            }
        }
    }
    let (dimension, std_error, region) = match best {
        Some((a, b)) => {
            let (s, se) = slope(&ln_r[a..=b], &ln_c[a..=b]);
            (Some(s), Some(se), Some([ln_r[a].exp(), ln_r[b].exp()]))
        }
        None => (None, None, None),
    };
    Some(CorrelationDimension {
        dimension,
        std_error,
        region,
        ln_r,
        ln_c,
        local_slopes,
        emb_dim: emb,
        lag,
        theiler,
        pairs,
    })
}

/// Least-squares slope of `y` against `x` and its standard error.
pub(crate) fn slope(x: &[f64], y: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (a, b) in x.iter().zip(y) {
        sxy += (a - mx) * (b - my);
        sxx += (a - mx).powi(2);
    }
    let s = sxy / sxx;
    let c = my - s * mx;
    let ssr: f64 = x.iter().zip(y).map(|(a, b)| (b - c - s * a).powi(2)).sum();
    let se = if n > 2.0 {
        (ssr / (n - 2.0) / sxx).sqrt()
    } else {
        f64::NAN
    };
    (s, se)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_on_a_circle_are_one_dimensional() {
        // An irrational rotation fills the circle uniformly: D2 = 1 in any embedding.
        #[allow(clippy::approx_constant, reason = "an arbitrary rotation, not 2 pi")]
        let x: Vec<f64> = (0..8000)
            .map(|i| (i as f64 * 0.618_034 * 6.283).sin())
            .collect();
        let d = correlation_dimension(&x, 2, 1, 0, 0.1).unwrap();
        let dim = d.dimension.unwrap();
        assert!((dim - 1.0).abs() < 0.05, "{dim}");
    }

    #[test]
    fn uniform_noise_fills_the_embedding() {
        let mut s = 0x1234_5678_9abc_def1u64;
        let x: Vec<f64> = (0..8000)
            .map(|_| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                (s >> 11) as f64 / (1u64 << 53) as f64
            })
            .collect();
        let d = correlation_dimension(&x, 3, 1, 0, 0.1).unwrap();
        let dim = d.dimension.unwrap();
        assert!((dim - 3.0).abs() < 0.2, "{dim}");
    }
}

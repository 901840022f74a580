//! Recurrence quantification (Zbilut and Webber 1992; Marwan et al. 2007) and the recurrence
//! plot.
//!
//! Delay vectors `i` and `j` recur when they are within `epsilon` of each other:
//! `R(i, j) = 1` for `|y(i) - y(j)| <= epsilon`, counted only for `|i - j|` beyond the Theiler
//! window (the same stretch of orbit is not a return). `epsilon` is [`EPSILON_SHARE`] of the mean
//! distance between delay vectors (Marwan's rule of thumb: small against the attractor's size).
//! On at most [`MAX_POINTS`] consecutive delay vectors (a stride of samples apart, so that they
//! cover several periods of a finely sampled flow):
//! * **rate**: the share of recurrent pairs;
//! * **determinism**: the share of recurrent points on diagonal lines of at least [`MIN_LINE`]
//!   (stretches of orbit that return together: high for deterministic dynamics, low for noise);
//! * **laminarity**: the share on vertical lines of at least [`MIN_LINE`] (states that are
//!   trapped for a while: laminar phases, intermittency).

use crate::delay::{dist, embed_len};
use serde::Serialize;

/// Most delay vectors of the recurrence matrix.
pub const MAX_POINTS: usize = 2000;
/// Shortest line counted by determinism and laminarity.
pub const MIN_LINE: usize = 2;
/// `epsilon` as a share of the mean distance between delay vectors.
pub const EPSILON_SHARE: f64 = 0.1;

/// Recurrence quantification (`recurrence` in the JSON of `undulate chaos`) and the plot.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Recurrence {
    /// Recurrence rate.
    pub rate: f64,
    /// Determinism.
    pub determinism: f64,
    /// Laminarity.
    pub laminarity: f64,
    /// The threshold, in the series' units.
    pub epsilon: f64,
    /// Delay vectors in the matrix.
    pub points: usize,
    /// Samples between consecutive delay vectors.
    pub stride: usize,
    /// Theiler window, in delay vectors.
    pub theiler: usize,
    /// The recurrence matrix, row-major `points x points` (not in the JSON).
    #[serde(skip)]
    pub matrix: Vec<bool>,
}

/// Recurrence quantification of the `(emb, lag)` delay vectors of `x`, taking every `stride`-th
/// one, pairs within `theiler` samples excluded. `None` when there are fewer than ten points.
pub fn recurrence(
    x: &[f64],
    emb: usize,
    lag: usize,
    stride: usize,
    theiler: usize,
) -> Option<Recurrence> {
    let stride = stride.max(1);
    let m = embed_len(x.len(), emb, lag)?;
    let idx: Vec<usize> = (0..m).step_by(stride).take(MAX_POINTS).collect();
    let n = idx.len();
    if n < 10 {
        return None;
    }
    let w = theiler / stride;
    let mut d = vec![0.0; n * n];
    let (mut sum, mut cnt) = (0.0, 0usize);
    for a in 0..n {
        for b in a + 1..n {
            let v = dist(x, idx[a], idx[b], emb, lag);
            d[a * n + b] = v;
            d[b * n + a] = v;
            sum += v;
            cnt += 1;
        }
    }
    let epsilon = EPSILON_SHARE * sum / cnt.max(1) as f64;
    let matrix: Vec<bool> = (0..n * n)
        .map(|k| {
            let (a, b) = (k / n, k % n);
            a.abs_diff(b) > w && d[k] <= epsilon
        })
        .collect();
    let total: usize = matrix.iter().filter(|&&r| r).count();
    let pairs = (0..n)
        .map(|a| (0..n).filter(|&b| a.abs_diff(b) > w).count())
        .sum::<usize>();
    let rate = if pairs > 0 {
        total as f64 / pairs as f64
    } else {
        0.0
    };
    // Diagonal lines: runs along each diagonal b - a = k.
    let mut on_diagonals = 0usize;
    for k in 1..n as isize {
        for sign in [-1isize, 1] {
            let off = k * sign;
            let mut run = 0usize;
            for a in 0..n as isize {
                let b = a + off;
                let r = b >= 0 && (b as usize) < n && matrix[a as usize * n + b as usize];
                if r {
                    run += 1;
                } else {
                    if run >= MIN_LINE {
                        on_diagonals += run;
                    }
                    run = 0;
                }
            }
            if run >= MIN_LINE {
                on_diagonals += run;
            }
        }
    }
    let mut on_verticals = 0usize;
    for b in 0..n {
        let mut run = 0usize;
        for a in 0..n {
            if matrix[a * n + b] {
                run += 1;
            } else {
                if run >= MIN_LINE {
                    on_verticals += run;
                }
                run = 0;
            }
        }
        if run >= MIN_LINE {
            on_verticals += run;
        }
    }
    let share = |v: usize| {
        if total > 0 {
            v as f64 / total as f64
        } else {
            0.0
        }
    };
    Some(Recurrence {
        rate,
        determinism: share(on_diagonals),
        laminarity: share(on_verticals),
        epsilon,
        points: n,
        stride,
        theiler: w,
        matrix,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_periodic_orbit_is_deterministic_and_noise_is_not() {
        let x: Vec<f64> = (0..3000).map(|i| (i as f64 * 0.2).sin()).collect();
        let r = recurrence(&x, 2, 8, 1, 40).unwrap();
        assert!(r.determinism > 0.95, "{r:?}");
        let mut s = 0x9e37_79b9_7f4a_7c15u64;
        let y: Vec<f64> = (0..3000)
            .map(|_| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                (s >> 11) as f64 / (1u64 << 53) as f64
            })
            .collect();
        let r = recurrence(&y, 3, 1, 1, 0).unwrap();
        assert!(r.determinism < 0.3, "{}", r.determinism);
    }
}

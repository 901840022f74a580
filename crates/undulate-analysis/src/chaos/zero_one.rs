//! The 0-1 test for chaos (Gottwald and Melbourne 2004), in its correlation form (Gottwald and
//! Melbourne 2009): an independent verdict that needs no embedding.
//!
//! For a frequency `c`, the series drives a planar walk `p(n) = sum_j x(j) cos(j c)`,
//! `q(n) = sum_j x(j) sin(j c)`. A regular series keeps the walk bounded; a chaotic one makes it
//! diffuse like Brownian motion. With the mean-square displacement
//! `M(n) = < (p(j + n) - p(j))^2 + (q(j + n) - q(j))^2 >_j` (for `n` up to a tenth of the series)
//! less its oscillating part `V_osc(c, n) = <x>^2 (1 - cos(n c)) / (1 - cos c)`, `K_c` is the
//! correlation of `n` with `D(n) = M(n) - V_osc(c, n)`; `K` is the median of `K_c` over
//! [`FREQUENCIES`] frequencies drawn uniformly from `(pi/5, 4 pi/5)` (away from resonances at
//! `0` and `pi`). `K` near 1: chaos (or noise: the test says "not regular", not "deterministic");
//! near 0: regular.
//!
//! A flow sampled finely is regular on short scales; the test sees chaos only where samples are
//! about as far apart as the flow decorrelates, so the series is first thinned to one sample per
//! `stride` (the embedding delay, about a quarter of the mean period), at most [`MAX_SAMPLES`].

use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use serde::Serialize;

/// Frequencies `c` whose `K_c` are combined.
pub const FREQUENCIES: usize = 100;
/// Most samples of the thinned series.
pub const MAX_SAMPLES: usize = 4000;

/// The 0-1 test's result (`zero_one` in the JSON of `undulate chaos`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ZeroOne {
    /// The median `K_c`.
    #[serde(rename = "K")]
    pub k: f64,
    /// Samples of the thinned series.
    pub samples: usize,
    /// Every `stride`-th sample was used.
    pub stride: usize,
}

/// `K_c` for one frequency on `x` (module docs).
pub fn k_of(x: &[f64], c: f64) -> f64 {
    let n = x.len();
    let ncut = (n / 10).max(2);
    let mean = x.iter().sum::<f64>() / n as f64;
    let (mut p, mut q) = (vec![0.0; n], vec![0.0; n]);
    let (mut sp, mut sq) = (0.0, 0.0);
    for (j, &v) in x.iter().enumerate() {
        let a = (j + 1) as f64 * c;
        sp += v * a.cos();
        sq += v * a.sin();
        p[j] = sp;
        q[j] = sq;
    }
    let ns: Vec<f64> = (1..=ncut).map(|k| k as f64).collect();
    let d: Vec<f64> = (1..=ncut)
        .map(|k| {
            let cnt = n - ncut;
            let mut s = 0.0;
            for j in 0..cnt {
                let (dp, dq) = (p[j + k] - p[j], q[j + k] - q[j]);
                s += dp * dp + dq * dq;
            }
            let m = s / cnt as f64;
            m - mean * mean * (1.0 - (k as f64 * c).cos()) / (1.0 - c.cos())
        })
        .collect();
    correlation(&ns, &d)
}

fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma).powi(2);
        sbb += (y - mb).powi(2);
    }
    if saa > 0.0 && sbb > 0.0 {
        sab / (saa * sbb).sqrt()
    } else {
        0.0
    }
}

/// The 0-1 test of `x` thinned to every `stride`-th sample, frequencies drawn from `seed`.
pub fn zero_one(x: &[f64], stride: usize, seed: u64) -> ZeroOne {
    let stride = stride.max(1);
    let thin: Vec<f64> = x
        .iter()
        .step_by(stride)
        .copied()
        .take(MAX_SAMPLES)
        .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let pi = std::f64::consts::PI;
    let mut ks: Vec<f64> = (0..FREQUENCIES)
        .map(|_| {
            let u = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
            k_of(&thin, pi / 5.0 + u * 3.0 * pi / 5.0)
        })
        .collect();
    ks.sort_by(f64::total_cmp);
    let k = if ks.is_empty() {
        f64::NAN
    } else {
        ks[ks.len() / 2]
    };
    ZeroOne {
        k,
        samples: thin.len(),
        stride,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_logistic_map_is_one_and_a_quasiperiodic_series_zero() {
        let mut x = vec![0.1234f64];
        for _ in 0..3000 {
            let v = *x.last().unwrap();
            x.push(3.97 * v * (1.0 - v));
        }
        let k = zero_one(&x, 1, 1).k;
        assert!(k > 0.9, "{k}");
        let y: Vec<f64> = (0..3000)
            .map(|i| (i as f64 * 0.3).sin() + 0.5 * (i as f64 * 0.3 * 2f64.sqrt()).sin())
            .collect();
        let k = zero_one(&y, 1, 1).k;
        assert!(k < 0.2, "{k}");
    }
}

//! The Lyapunov spectrum of a series from local Jacobians (Eckmann and Ruelle 1985; Sano and
//! Sawada 1985; with the delay-coordinate form of Eckmann, Kamphorst, Ruelle and Ciliberto 1986),
//! and the Kaplan-Yorke dimension.
//!
//! In delay coordinates `y(i) = (x(i), x(i + L), .., x(i + (m - 1) L))` one delay `L` later every
//! coordinate but the last is already known: the map `y(i) -> y(i + L)` shifts them, and only
//! `x(i + m L)` is new. Its tangent map is the companion matrix whose last row `a` is the gradient
//! of `x(i + m L)` with respect to `y(i)`. At each point of the orbit, `a` (and an intercept) is
//! fitted by least squares to the neighbours `y(j)` within a radius `epsilon` (more than the
//! Theiler window away in time): `x(j + m L) - x(i + m L) = a . (y(j) - y(i)) + c`. Fitting one row
//! instead of the `m x m` matrix of Sano and Sawada keeps every equation exact in the shifted
//! coordinates. The products of these matrices along the orbit, re-orthonormalised by QR at every
//! step, give the exponents: `lambda_k = sum ln |R_kk| / (steps L dt)`.
//!
//! `epsilon` starts at twice the median nearest-neighbour distance (as Kantz's estimate, small
//! enough for the linear regime) and is doubled, at most [`MAX_DOUBLINGS`] times, until a point
//! has at least `2 m + 2` neighbours; at most [`MAX_NEIGHBOURS`] of the nearest are fitted. A point
//! whose fit stays underdetermined is skipped (the orbit jumps by one delay and the product
//! restarts its next factor there).
//!
//! Only the largest exponents of a delay embedding are the system's own: with `m` above the
//! attractor's dimension the extra ones are spurious (they describe the directions off the
//! attractor, which the fits see only through noise) and are reported for completeness.

use crate::delay::{DelayTree, TREE_MAX_DIM, dist, embed_len, nearest_neighbours};
use serde::Serialize;

/// Neighbours kept per fit (the nearest within `epsilon`).
pub const MAX_NEIGHBOURS: usize = 40;
/// Times `epsilon` may be doubled for a point with too few neighbours.
pub const MAX_DOUBLINGS: usize = 4;
/// Most orbit points whose Jacobians enter the product.
pub const MAX_STEPS: usize = 20_000;

/// The spectrum and the numbers it came from.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SpectrumEstimate {
    /// Exponents per time unit, largest first.
    pub exponents: Vec<f64>,
    /// Kaplan-Yorke dimension of these exponents ([`kaplan_yorke`]).
    pub kaplan_yorke_dimension: f64,
    /// Embedding dimension (the number of exponents).
    pub emb_dim: usize,
    /// Delay, samples (also the evolution time of each Jacobian).
    pub lag: usize,
    /// The starting neighbourhood radius.
    pub epsilon: f64,
    /// Jacobians multiplied.
    pub steps: usize,
}

/// The Kaplan-Yorke (Lyapunov) dimension of exponents sorted largest first:
/// `j + (lambda_1 + .. + lambda_j) / |lambda_(j+1)|`, `j` the most exponents with a non-negative
/// sum. `0` when the largest is negative; the number of exponents when every partial sum is
/// non-negative.
pub fn kaplan_yorke(exponents: &[f64]) -> f64 {
    let mut sum = 0.0;
    for (j, &l) in exponents.iter().enumerate() {
        if sum + l < 0.0 {
            return if j == 0 {
                0.0
            } else {
                j as f64 + sum / l.abs()
            };
        }
        sum += l;
    }
    exponents.len() as f64
}

/// Solves the least-squares problem `min |A c - b|` for `p` unknowns by the normal equations with
/// Cholesky (`A^T A` is small, `p <= m + 1`); `None` when it is singular.
fn least_squares(rows: &[Vec<f64>], b: &[f64], p: usize) -> Option<Vec<f64>> {
    let mut ata = vec![0.0; p * p];
    let mut atb = vec![0.0; p];
    for (r, &v) in rows.iter().zip(b) {
        for i in 0..p {
            atb[i] += r[i] * v;
            for j in 0..=i {
                ata[i * p + j] += r[i] * r[j];
            }
        }
    }
    let scale = (0..p).map(|i| ata[i * p + i]).fold(0.0f64, f64::max);
    // Cholesky, lower triangle.
    let mut l = vec![0.0; p * p];
    for i in 0..p {
        for j in 0..=i {
            let mut s = ata[i * p + j];
            for k in 0..j {
                s -= l[i * p + k] * l[j * p + k];
            }
            if i == j {
                if !(s > 1e-12 * scale) {
                    return None;
                }
                l[i * p + i] = s.sqrt();
            } else {
                l[i * p + j] = s / l[j * p + j];
            }
        }
    }
    let mut z = vec![0.0; p];
    for i in 0..p {
        let mut s = atb[i];
        for k in 0..i {
            s -= l[i * p + k] * z[k];
        }
        z[i] = s / l[i * p + i];
    }
    let mut c = vec![0.0; p];
    for i in (0..p).rev() {
        let mut s = z[i];
        for k in i + 1..p {
            s -= l[k * p + i] * c[k];
        }
        c[i] = s / l[i * p + i];
    }
    Some(c)
}

/// The spectrum of the `(emb, lag)` delay embedding of `x` sampled every `dt` (module docs),
/// neighbours more than `theiler` samples apart. `epsilon`: the starting radius (`None`: twice
/// the median nearest-neighbour distance). `None` when the series is too short.
pub fn spectrum(
    x: &[f64],
    dt: f64,
    emb: usize,
    lag: usize,
    theiler: usize,
    epsilon: Option<f64>,
) -> Option<SpectrumEstimate> {
    let emb = emb.max(1);
    // The fits need x(j + m L): points whose next delay vector is inside the series.
    let m = embed_len(x.len(), emb + 1, lag)?;
    if m < 2 * theiler + 4 * emb + 10 {
        return None;
    }
    let epsilon = match epsilon {
        Some(e) => e,
        None => {
            let step = m.div_ceil(2000).max(1);
            let mut d: Vec<f64> =
                nearest_neighbours(x, emb, lag, m, theiler, (0..m).step_by(step), usize::MAX)
                    .into_iter()
                    .filter(|p| p.1 != usize::MAX && p.0 > 0.0)
                    .map(|p| p.0)
                    .collect();
            if d.is_empty() {
                return None;
            }
            d.sort_by(f64::total_cmp);
            2.0 * d[d.len() / 2]
        }
    };
    let tree = (emb <= TREE_MAX_DIM).then(|| DelayTree::new(x, emb, lag, m));
    let need = 2 * emb + 2;
    // Tangent vectors (columns), orthonormal.
    let mut q: Vec<Vec<f64>> = (0..emb)
        .map(|j| (0..emb).map(|i| if i == j { 1.0 } else { 0.0 }).collect())
        .collect();
    let mut sums = vec![0.0; emb];
    let mut steps = 0usize;
    let mut found = Vec::new();
    let mut rows: Vec<Vec<f64>> = Vec::new();
    let mut rhs: Vec<f64> = Vec::new();
    // The orbit advances by one delay per Jacobian; several interleaved orbits cover the series
    // when it is longer than MAX_STEPS delays.
    let mut i = 0usize;
    while i < m && steps < MAX_STEPS {
        let mut r = epsilon;
        let mut ok = false;
        for _ in 0..=MAX_DOUBLINGS {
            found.clear();
            match &tree {
                Some(t) => t.within(i, r, theiler, &mut found),
                None => {
                    for j in 0..m {
                        if i.abs_diff(j) > theiler {
                            let d = dist(x, i, j, emb, lag);
                            if d <= r {
                                found.push((d, j));
                            }
                        }
                    }
                }
            }
            if found.len() >= need {
                ok = true;
                break;
            }
            r *= 2.0;
        }
        if ok {
            if found.len() > MAX_NEIGHBOURS {
                found.select_nth_unstable_by(MAX_NEIGHBOURS, |a, b| {
                    a.0.total_cmp(&b.0).then(a.1.cmp(&b.1))
                });
                found.truncate(MAX_NEIGHBOURS);
            }
            rows.clear();
            rhs.clear();
            for &(_, j) in &found {
                let mut row: Vec<f64> = (0..emb).map(|k| x[j + k * lag] - x[i + k * lag]).collect();
                row.push(1.0);
                rows.push(row);
                rhs.push(x[j + emb * lag] - x[i + emb * lag]);
            }
            if let Some(a) = least_squares(&rows, &rhs, emb + 1) {
                // J u: shift the coordinates up, the new last one is a . u.
                for u in q.iter_mut() {
                    let last: f64 = (0..emb).map(|k| a[k] * u[k]).sum();
                    u.rotate_left(1);
                    u[emb - 1] = last;
                }
                let growth = gram_schmidt(&mut q);
                if growth.iter().all(|g| *g > 0.0 && g.is_finite()) {
                    for (s, g) in sums.iter_mut().zip(&growth) {
                        *s += g.ln();
                    }
                    steps += 1;
                } else {
                    q = (0..emb)
                        .map(|j| (0..emb).map(|i| if i == j { 1.0 } else { 0.0 }).collect())
                        .collect();
                }
            }
        }
        i += lag;
    }
    if steps == 0 {
        return None;
    }
    let mut exponents: Vec<f64> = sums
        .iter()
        .map(|s| s / (steps as f64 * lag as f64 * dt))
        .collect();
    exponents.sort_by(|a, b| b.total_cmp(a));
    Some(SpectrumEstimate {
        kaplan_yorke_dimension: kaplan_yorke(&exponents),
        exponents,
        emb_dim: emb,
        lag,
        epsilon,
        steps,
    })
}

/// Modified Gram-Schmidt, twice, on the vectors `u`: orthonormal afterwards; returns the norms.
fn gram_schmidt(u: &mut [Vec<f64>]) -> Vec<f64> {
    let mut r = vec![0.0; u.len()];
    for j in 0..u.len() {
        for _ in 0..2 {
            for i in 0..j {
                let dot: f64 = u[i].iter().zip(&u[j]).map(|(a, b)| a * b).sum();
                let ui = u[i].clone();
                u[j].iter_mut().zip(&ui).for_each(|(b, a)| *b -= dot * a);
            }
        }
        let norm = u[j].iter().map(|v| v * v).sum::<f64>().sqrt();
        r[j] = norm;
        if norm > 0.0 {
            u[j].iter_mut().for_each(|v| *v /= norm);
        }
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kaplan_yorke_of_known_spectra() {
        // Lorenz: 2 + 0.906 / 14.572.
        assert!((kaplan_yorke(&[0.906, 0.0, -14.572]) - 2.0622).abs() < 1e-3);
        assert_eq!(kaplan_yorke(&[-0.1, -1.0]), 0.0);
        assert_eq!(kaplan_yorke(&[0.0, -1.0]), 1.0);
        assert_eq!(kaplan_yorke(&[0.5, 0.1]), 2.0);
    }

    #[test]
    fn the_henon_spectrum_from_its_series() {
        let (mut a, mut b) = (0.1f64, 0.1f64);
        let mut x = Vec::new();
        for i in 0..10_100 {
            let na = 1.0 - 1.4 * a * a + b;
            b = 0.3 * a;
            a = na;
            if i >= 100 {
                x.push(a);
            }
        }
        let s = spectrum(&x, 1.0, 2, 1, 10, None).unwrap();
        // ln 0.3 = -1.204 is their sum (the map's constant Jacobian determinant -0.3).
        assert!((s.exponents[0] - 0.419).abs() < 0.03, "{:?}", s.exponents);
        assert!((s.exponents[1] + 1.623).abs() < 0.05, "{:?}", s.exponents);
    }
}

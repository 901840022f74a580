//! Kantz's estimate of the largest Lyapunov exponent (Kantz 1994), the second estimator of
//! [`crate::lyapunov::estimate_series`].
//!
//! Where Rosenstein follows each point's single nearest neighbour, Kantz averages over every
//! neighbour within a distance `epsilon`:
//! `S(k) = < ln( mean_{j in U(i)} |y(i + k) - y(j + k)| ) >_i`, `U(i)` the delay vectors within
//! `epsilon` of `y(i)` and more than the Theiler window away in time. The slope of `S` in its
//! scaling region ([`crate::scaling`]) is the exponent per sample. Averaging over a neighbourhood
//! makes it less sensitive to one unlucky neighbour and to noise than Rosenstein's method, so the
//! two estimates disagreeing is a warning about the data.
//!
//! `epsilon` defaults to twice the median nearest-neighbour distance (small enough to stay
//! in the linear regime, large enough for several neighbours on most points). At most
//! [`MAX_REFERENCES`] reference points (evenly spaced) and the [`MAX_NEIGHBOURS`] nearest
//! neighbours of each are used.

use crate::delay::{
    DelayTree, Separation, TREE_MAX_DIM, aligned_dist_along, alignment, dist, separation,
    shifted_orbit,
};

/// Reference points averaged over (evenly spaced through the series).
pub const MAX_REFERENCES: usize = 20_000;
/// Neighbours kept per reference point (the nearest ones within `epsilon`).
pub const MAX_NEIGHBOURS: usize = 32;
/// Most distances (references x neighbours x steps) a curve is averaged over.
pub const KANTZ_WORK: usize = 100_000_000;

/// Kantz's divergence curve `S(k)`, `k = 0..len`, of the delay vectors `(emb, lag)` of the first
/// `m` points of `x`, and the number of reference points that had a neighbour; the separations
/// measured as `sep` says (as Rosenstein's curve of [`crate::lyapunov::estimate_series`]).
#[allow(clippy::too_many_arguments)]
pub(crate) fn kantz_curve(
    x: &[f64],
    emb: usize,
    lag: usize,
    m: usize,
    min_tsep: usize,
    epsilon: f64,
    len: usize,
    sep: Separation,
) -> (Vec<f64>, usize) {
    let tree = (emb <= TREE_MAX_DIM).then(|| DelayTree::new(x, emb, lag, m));
    // Long curves follow fewer references, so that the work (references x neighbours x steps)
    // stays below KANTZ_WORK: the mean over a thousand references is already smooth.
    let refs = (KANTZ_WORK / (len.max(1) * MAX_NEIGHBOURS)).clamp(1000, MAX_REFERENCES);
    let step = m.div_ceil(refs).max(1);
    let mut sums = vec![0.0; len];
    let mut counts = vec![0usize; len];
    let mut used = 0;
    let mut found = Vec::new();
    let mut taus = Vec::new();
    let mut orbits = Vec::new();
    for i in (0..m).step_by(step) {
        found.clear();
        match &tree {
            Some(t) => t.within(i, epsilon, min_tsep, &mut found),
            None => {
                for j in 0..m {
                    if i.abs_diff(j) > min_tsep {
                        let d = dist(x, i, j, emb, lag);
                        if d <= epsilon {
                            found.push((d, j));
                        }
                    }
                }
            }
        }
        if found.is_empty() {
            continue;
        }
        if found.len() > MAX_NEIGHBOURS {
            found.select_nth_unstable_by(MAX_NEIGHBOURS, |a, b| {
                a.0.total_cmp(&b.0).then(a.1.cmp(&b.1))
            });
            found.truncate(MAX_NEIGHBOURS);
        }
        used += 1;
        taus.clear();
        taus.extend(found.iter().map(|&(_, j)| {
            if sep == Separation::Aligned {
                alignment(x, i, j, emb, lag)
            } else {
                0.0
            }
        }));
        // Each aligned neighbour's orbit, interpolated once along the steps it is followed.
        let width = len + (emb - 1) * lag;
        orbits.clear();
        for (&(_, j), &tau) in found.iter().zip(&taus) {
            if tau != 0.0 {
                shifted_orbit(x, j, tau, width.min(x.len() - j), &mut orbits);
                orbits.resize(orbits.len().next_multiple_of(width), 0.0);
            } else {
                orbits.resize(orbits.len() + width, 0.0);
            }
        }
        for k in 0..len {
            if i + k >= m {
                break;
            }
            let (mut s, mut c) = (0.0, 0usize);
            for (q, (&(_, j), &tau)) in found.iter().zip(&taus).enumerate() {
                if j + k < m {
                    s += if sep == Separation::Aligned && tau != 0.0 {
                        let orbit = &orbits[q * width..(q + 1) * width];
                        aligned_dist_along(x, i + k, orbit, k, emb, lag)
                    } else {
                        separation(sep, x, i + k, j + k, tau, emb, lag, m)
                    };
                    c += 1;
                }
            }
            if c > 0 && s > 0.0 {
                sums[k] += (s / c as f64).ln();
                counts[k] += 1;
            }
        }
    }
    let curve = sums
        .iter()
        .zip(&counts)
        .map(|(s, &c)| {
            if c > 0 {
                s / c as f64
            } else {
                f64::NEG_INFINITY
            }
        })
        .collect();
    (curve, used)
}

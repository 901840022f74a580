//! Observation noise: its level, estimated from the data, and two nonlinear noise reductions
//! that [`super::analyze`] applies, in this order, before estimating when the level is high
//! enough to flatten the divergence curves: local projective noise reduction ([`project_pass`];
//! Grassberger et al. 1993, TISEAN's `project`/`ghkss`) and Schreiber's simple one (Schreiber
//! 1993, "Extremely simple nonlinear noise-reduction method", Phys. Rev. E 47, 2401; TISEAN's
//! `lazy`).
//!
//! **Level.** Where a delay embedding of dimension `m` unfolds the attractor, the sample one step
//! after a delay vector's last coordinate is a smooth function of the vector. At each of at most
//! [`LEVEL_REFERENCES`] reference points that function is fitted as a plane (least squares with
//! an intercept, `p = m + 1` unknowns) through the nearest `k = 2 p + 4` neighbours (outside the
//! Theiler window; the predicted sample takes no part in choosing them) and evaluated at the
//! reference point. On clean data the residual is the plane's curvature error, well under a
//! percent of the series' spread; with independent noise of standard deviation `sigma` it is
//! `eta_next - a . eta_vector` plus the fit's own error, of variance
//! `sigma^2 (1 + |a|^2) (1 + p / k)`. The estimate divides each
//! squared residual by that factor and takes the median (robust to the few fits across a fold of
//! the attractor), over `0.455`, the median of a squared standard normal. The estimate is right
//! at a percent of noise and low at several (on Hénon, 3.4% for 5%): the neighbours are chosen
//! on the noisy vectors, so they share part of the reference point's noise. It decides whether
//! to reduce and sets the radius; a low estimate makes the reduction cautious, not wrong. Linear noise (AR) has
//! its innovations as its "level" (they are unpredictable from the neighbours), which is why the
//! reduction is applied only between [`MIN_LEVEL`] and [`MAX_LEVEL`] of the standard deviation.
//!
//! **Reduction.** Each sample, as the middle coordinate of its delay vector, is replaced by the
//! mean middle coordinate over the delay vectors within a radius `r` of it (itself included,
//! others outside the Theiler window: an average over other passes of the orbit, not along its
//! own stretch, which would be a low-pass filter). Neighbours closer than `r` in every coordinate
//! sit on the same piece of attractor, so their middle coordinates differ by noise and the
//! attractor's curvature only. `r` is [`RADIUS_SIGMAS`] times the noise's Euclidean spread
//! `sigma sqrt(2 m)` of two noisy copies of one point. The pass is repeated with the level
//! re-estimated, at most [`MAX_PASSES`] times, until the level is below [`MIN_LEVEL`].
//!
//! **Projection first.** Averaging one coordinate moves a flow's samples along the orbit as
//! well as across it; projecting each delay vector onto its neighbourhood's local plane
//! ([`project_pass`]: `emb - 1` dimensions in `emb + 2`, [`PROJECTION_EXTRA_DIM`]) removes
//! only the displacement off the attractor. [`reduce`] applies at most [`MAX_PROJECTIONS`]
//! projections (radius as above, in the projection's dimension), then the simple reduction's
//! passes while the level is still above [`MIN_LEVEL`]. docs/chaos.md gives how far each
//! brings the chaos panel's noisy series to their clean ones (example `noise_projection`).

use crate::delay::{DelayTree, TREE_MAX_DIM, embed_len};
use serde::Serialize;

/// Reference points whose local fits estimate the level.
pub const LEVEL_REFERENCES: usize = 2000;
/// Below this level (relative to the standard deviation) the series is left as it is.
pub const MIN_LEVEL: f64 = 0.005;
/// Above this level the series is mostly unpredictable (noise, or linear noise's innovations):
/// there is no attractor to project onto, and it is left as it is.
pub const MAX_LEVEL: f64 = 0.1;
/// Radius of the averaging neighbourhood, in units of the noise's spread `sigma sqrt(2 m)`.
pub const RADIUS_SIGMAS: f64 = 2.0;
/// Most reduction passes.
pub const MAX_PASSES: usize = 2;
/// Most neighbours averaged per sample (the nearest within the radius).
pub const MAX_AVERAGED: usize = 64;
/// Most passes of the local projection ([`project_pass`]), before the simple reduction's.
pub const MAX_PROJECTIONS: usize = 2;
/// Delays added to the analysis' embedding for the projection: its planes are fitted in
/// `emb + 2` dimensions, so that each sample is an inner coordinate of several vectors.
pub const PROJECTION_EXTRA_DIM: usize = 2;

/// What [`reduce`] did (`noise` in the JSON of `undulate chaos`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NoiseReduction {
    /// The estimated observation-noise level of the series as given, relative to its standard
    /// deviation.
    pub level: f64,
    /// The level left after the reduction (the same as `level` when none was applied).
    pub residual_level: f64,
    /// Reduction passes applied (0: the series was analysed as given).
    pub passes: usize,
    /// Embedding of the reduction: dimension (odd) and delay in samples.
    pub emb_dim: usize,
    /// Delay, samples.
    pub lag: usize,
    /// Radius of the first pass, in the series' units.
    pub radius: f64,
    /// Local projection passes applied before the simple reduction's ([`project_pass`]).
    pub projection_passes: usize,
    /// Embedding dimension of the projection (the delay is `lag`).
    pub projection_emb_dim: usize,
    /// Dimension of the local planes projected onto (the analysis' embedding dimension less one).
    pub manifold_dim: usize,
    /// Radius of the first projection pass, in the series' units.
    pub projection_radius: f64,
    /// Why it was or was not applied.
    pub reason: String,
}

fn std_dev(x: &[f64]) -> f64 {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt()
}

/// Solves the small symmetric system `a c = b` (`p x p`, row-major) by Gaussian elimination
/// with partial pivoting; `None` when it is singular.
fn solve(mut a: Vec<f64>, mut b: Vec<f64>, p: usize) -> Option<Vec<f64>> {
    let scale = (0..p).map(|i| a[i * p + i].abs()).fold(0.0f64, f64::max);
    for col in 0..p {
        let piv =
            (col..p).max_by(|&i, &j| a[i * p + col].abs().total_cmp(&a[j * p + col].abs()))?;
        if !(a[piv * p + col].abs() > 1e-12 * scale) {
            return None;
        }
        if piv != col {
            for k in 0..p {
                a.swap(col * p + k, piv * p + k);
            }
            b.swap(col, piv);
        }
        for r in col + 1..p {
            let f = a[r * p + col] / a[col * p + col];
            for k in col..p {
                a[r * p + k] -= f * a[col * p + k];
            }
            b[r] -= f * b[col];
        }
    }
    let mut c = vec![0.0; p];
    for r in (0..p).rev() {
        let mut s = b[r];
        for k in r + 1..p {
            s -= a[r * p + k] * c[k];
        }
        c[r] = s / a[r * p + r];
    }
    Some(c)
}

/// The observation-noise level of `x` (standard deviation, in the series' units) from local
/// planes through the `(emb, lag)` delay vectors (module docs). `None` when the series
/// is too short or no fit could be made.
pub fn noise_level(x: &[f64], emb: usize, lag: usize, theiler: usize) -> Option<f64> {
    // Each delay vector predicts the sample one step after its last coordinate.
    let m = embed_len(x.len(), emb, lag)?.checked_sub(1)?;
    if emb > TREE_MAX_DIM || m < 2 * theiler + 100 {
        return None;
    }
    let ahead = (emb - 1) * lag + 1;
    // Unknowns: the emb coefficients and the intercept.
    let p = emb + 1;
    let k = 2 * p + 4;
    let tree = DelayTree::new(x, emb, lag, m);
    let step = m.div_ceil(LEVEL_REFERENCES).max(1);
    let mut scaled = Vec::new();
    let mut found = Vec::new();
    let mut row = vec![0.0; p];
    for i in (0..m).step_by(step) {
        // The k nearest outside the Theiler window: grow a ball until it holds them.
        let mut r = tree.nearest_outside(i, theiler, 0.0, usize::MAX).0;
        if !(r.is_finite() && r > 0.0) {
            continue;
        }
        for _ in 0..40 {
            found.clear();
            tree.within(i, r, theiler, &mut found);
            if found.len() >= k {
                break;
            }
            r *= 1.5;
        }
        if found.len() < k {
            continue;
        }
        found.select_nth_unstable_by(k - 1, |a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        found.truncate(k);
        let mut ata = vec![0.0; p * p];
        let mut atb = vec![0.0; p];
        for &(_, j) in &found {
            for d in 0..emb {
                row[d] = x[j + d * lag] - x[i + d * lag];
            }
            row[p - 1] = 1.0;
            let y = x[j + ahead] - x[i + ahead];
            for a in 0..p {
                atb[a] += row[a] * y;
                for b in 0..p {
                    ata[a * p + b] += row[a] * row[b];
                }
            }
        }
        let Some(c) = solve(ata, atb, p) else {
            continue;
        };
        // At the reference point every difference is 0: the prediction is the intercept.
        let e = c[p - 1];
        let a2: f64 = c[..p - 1].iter().map(|v| v * v).sum();
        scaled.push(e * e / ((1.0 + a2) * (1.0 + p as f64 / k as f64)));
    }
    if scaled.len() < 20 {
        return None;
    }
    scaled.sort_by(f64::total_cmp);
    Some((scaled[scaled.len() / 2] / 0.4549).sqrt())
}

/// One pass of the simple noise reduction with radius `r` (module docs).
pub fn reduce_pass(x: &[f64], emb: usize, lag: usize, theiler: usize, r: f64) -> Vec<f64> {
    let mut out = x.to_vec();
    let Some(m) = embed_len(x.len(), emb, lag) else {
        return out;
    };
    if emb > TREE_MAX_DIM {
        return out;
    }
    let mid = emb / 2;
    let tree = DelayTree::new(x, emb, lag, m);
    let mut found = Vec::new();
    for i in 0..m {
        found.clear();
        tree.within(i, r, theiler, &mut found);
        if found.is_empty() {
            continue;
        }
        if found.len() > MAX_AVERAGED {
            found.select_nth_unstable_by(MAX_AVERAGED, |a, b| {
                a.0.total_cmp(&b.0).then(a.1.cmp(&b.1))
            });
            found.truncate(MAX_AVERAGED);
        }
        let s: f64 = found.iter().map(|&(_, j)| x[j + mid * lag]).sum::<f64>() + x[i + mid * lag];
        out[i + mid * lag] = s / (found.len() + 1) as f64;
    }
    out
}

/// Fewest neighbours of a local projection ([`project_pass`]; TISEAN's `project -k`): the
/// radius grows by `sqrt 2` (at most [`GROWTH_STEPS`] times) until a vector has them.
pub const MIN_PROJECTED: usize = 30;
/// Most times a projection's radius is grown to find [`MIN_PROJECTED`] neighbours.
pub const GROWTH_STEPS: usize = 6;

/// The nearest (at most [`MAX_AVERAGED`]) delay vectors within `r` of vector `i`, outside the
/// Theiler window, the radius grown as [`MIN_PROJECTED`] says; `i` itself is appended. Empty
/// when too few are found.
fn projection_neighbours(
    tree: &DelayTree,
    i: usize,
    r: f64,
    theiler: usize,
    found: &mut Vec<(f64, usize)>,
) {
    let mut r = r;
    for _ in 0..=GROWTH_STEPS {
        found.clear();
        tree.within(i, r, theiler, found);
        if found.len() >= MIN_PROJECTED {
            break;
        }
        r *= std::f64::consts::SQRT_2;
    }
    if found.len() < MIN_PROJECTED {
        found.clear();
        return;
    }
    if found.len() > MAX_AVERAGED {
        found.select_nth_unstable_by(MAX_AVERAGED, |a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        found.truncate(MAX_AVERAGED);
    }
    found.push((0.0, i));
}

/// One pass of local projective noise reduction (Grassberger, Hegger, Kantz, Schaffrath and
/// Schreiber 1993, "On noise reduction methods for chaotic data", Chaos 3, 127; the
/// `project` program of Kantz and Schreiber's book and TISEAN, whose weights and
/// curvature correction this follows): in each delay vector's neighbourhood (within `r`,
/// outside the Theiler window) the attractor is locally a `q`-dimensional piece of a plane
/// through the neighbourhood's centre; the vector's displacement from that centre along the
/// other `emb - q` directions (the smallest eigenvectors of the neighbourhood's covariance) is
/// noise, and is removed. The covariance weights the first and last coordinates 10^4 times the
/// others, so that the correction falls on the inner ones (each sample is inner in `emb - 2`
/// vectors, whose corrections add up to their mean). The centre is corrected for the
/// attractor's curvature (twice the neighbourhood's mean minus the mean of the neighbours'
/// means). `q` must be under `emb`; otherwise, or where the series is too short, it is returned
/// as it is.
pub fn project_pass(
    x: &[f64],
    emb: usize,
    lag: usize,
    theiler: usize,
    r: f64,
    q: usize,
) -> Vec<f64> {
    let mut out = x.to_vec();
    let Some(m) = embed_len(x.len(), emb, lag) else {
        return out;
    };
    if !(3..=TREE_MAX_DIM).contains(&emb) || q == 0 || q >= emb {
        return out;
    }
    let small = 1e-4;
    let sr = 2.0 * small + emb as f64 - 2.0; // the inverse weights sum to 1
    let wt: Vec<f64> = (0..emb)
        .map(|c| {
            if c == 0 || c == emb - 1 {
                sr / small
            } else {
                sr
            }
        })
        .collect();
    let tree = DelayTree::new(x, emb, lag, m);
    // First sweep: each vector's neighbours and their centre of mass.
    let mut found = Vec::new();
    let mut start = Vec::with_capacity(m + 1);
    let mut nbrs: Vec<usize> = Vec::new();
    let mut cm = vec![0.0; m * emb];
    start.push(0);
    for i in 0..m {
        projection_neighbours(&tree, i, r, theiler, &mut found);
        if found.is_empty() {
            // Too few neighbours: not corrected, and its own centre is itself.
            found.push((0.0, i));
        } else {
            nbrs.extend(found.iter().map(|&(_, j)| j));
        }
        for &(_, j) in &found {
            for c in 0..emb {
                cm[i * emb + c] += x[j + c * lag];
            }
        }
        for c in 0..emb {
            cm[i * emb + c] /= found.len() as f64;
        }
        start.push(nbrs.len());
    }
    // Second sweep: project each vector onto its neighbourhood's plane.
    let mut centre = vec![0.0; emb];
    let mut cov = nalgebra::DMatrix::<f64>::zeros(emb, emb);
    for i in 0..m {
        let js = &nbrs[start[i]..start[i + 1]];
        if js.is_empty() {
            continue;
        }
        let n = js.len() as f64;
        for c in 0..emb {
            let s: f64 = js.iter().map(|&k| cm[k * emb + c]).sum();
            centre[c] = 2.0 * cm[i * emb + c] - s / n;
        }
        cov.fill(0.0);
        for &j in js {
            for a in 0..emb {
                let da = x[j + a * lag] - centre[a];
                for b in a..emb {
                    cov[(a, b)] += da * (x[j + b * lag] - centre[b]);
                }
            }
        }
        for a in 0..emb {
            for b in a..emb {
                let v = wt[a] * wt[b] * cov[(a, b)] / n;
                cov[(a, b)] = v;
                cov[(b, a)] = v;
            }
        }
        let eig = nalgebra::SymmetricEigen::new(cov.clone());
        let mut order: Vec<usize> = (0..emb).collect();
        order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
        for &e in &order[..emb - q] {
            let v = eig.eigenvectors.column(e);
            let along: f64 = (0..emb)
                .map(|c| v[c] * wt[c] * (x[i + c * lag] - centre[c]))
                .sum();
            for c in 0..emb {
                out[i + c * lag] -= along * v[c] / (wt[c] * wt[c]);
            }
        }
    }
    out
}

/// The series with its observation noise reduced, and what was done (module docs): `emb` is
/// made odd (at least 3) for the reduction's embedding.
pub fn reduce(x: &[f64], emb: usize, lag: usize, theiler: usize) -> (Vec<f64>, NoiseReduction) {
    let manifold = emb.saturating_sub(1).max(1);
    let projection_emb = (emb + PROJECTION_EXTRA_DIM)
        .max(manifold + 1)
        .clamp(3, TREE_MAX_DIM);
    let emb = (emb.max(2) | 1).min(TREE_MAX_DIM - 1);
    let sd = std_dev(x);
    let level = noise_level(x, emb, lag, theiler).map(|s| s / sd);
    let mut report = NoiseReduction {
        level: level.unwrap_or(f64::NAN),
        residual_level: level.unwrap_or(f64::NAN),
        passes: 0,
        emb_dim: emb,
        lag,
        radius: 0.0,
        projection_passes: 0,
        projection_emb_dim: projection_emb,
        manifold_dim: manifold,
        projection_radius: 0.0,
        reason: String::new(),
    };
    let Some(level) = level else {
        report.reason = "too few samples to estimate the noise level: analysed as given".into();
        return (x.to_vec(), report);
    };
    if level < MIN_LEVEL {
        report.reason = format!(
            "noise level {:.2}% of the standard deviation, under {}%: analysed as given",
            100.0 * level,
            100.0 * MIN_LEVEL
        );
        return (x.to_vec(), report);
    }
    if level > MAX_LEVEL {
        report.reason = format!(
            "{:.1}% of the standard deviation is unpredictable from the neighbours (over {}%: \
             noise, or a linear process's innovations, not observation noise on an attractor): \
             analysed as given",
            100.0 * level,
            100.0 * MAX_LEVEL
        );
        return (x.to_vec(), report);
    }
    let mut y = x.to_vec();
    let mut cur = level;
    let spread = (2.0 * projection_emb as f64).sqrt();
    while report.projection_passes < MAX_PROJECTIONS && cur >= MIN_LEVEL {
        let r = RADIUS_SIGMAS * cur * sd * spread;
        if report.projection_passes == 0 {
            report.projection_radius = r;
        }
        y = project_pass(&y, projection_emb, lag, theiler, r, manifold);
        report.projection_passes += 1;
        cur = noise_level(&y, emb, lag, theiler).map_or(0.0, |s| s / sd);
    }
    let spread = (2.0 * emb as f64).sqrt();
    while report.passes < MAX_PASSES && cur >= MIN_LEVEL {
        let r = RADIUS_SIGMAS * cur * sd * spread;
        if report.passes == 0 {
            report.radius = r;
        }
        y = reduce_pass(&y, emb, lag, theiler, r);
        report.passes += 1;
        cur = noise_level(&y, emb, lag, theiler).map_or(0.0, |s| s / sd);
    }
    report.residual_level = cur;
    report.reason = format!(
        "noise level {:.2}% of the standard deviation: {} pass(es) of local projective noise \
         reduction ({manifold}-dimensional planes in embedding {projection_emb}, delay {lag}, \
         first radius {:.3}) and {} of simple nonlinear noise reduction (embedding {emb}) leave \
         {:.2}%",
        100.0 * level,
        report.projection_passes,
        report.projection_radius,
        report.passes,
        100.0 * cur
    );
    (y, report)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn henon(n: usize) -> Vec<f64> {
        let (mut a, mut b) = (0.1f64, 0.1f64);
        let mut x = Vec::new();
        for i in 0..n + 100 {
            let na = 1.0 - 1.4 * a * a + b;
            b = 0.3 * a;
            a = na;
            if i >= 100 {
                x.push(a);
            }
        }
        x
    }

    fn gauss(n: usize, seed: u64) -> Vec<f64> {
        let mut s = seed;
        let mut u = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            ((s >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        (0..n)
            .map(|_| (-2.0 * u().ln()).sqrt() * (std::f64::consts::TAU * u()).cos())
            .collect()
    }

    #[test]
    fn the_level_of_added_noise_is_found_and_reduced() {
        let x = henon(10_000);
        let sd = std_dev(&x);
        let clean = noise_level(&x, 3, 1, 10).unwrap() / sd;
        assert!(clean < MIN_LEVEL, "clean Hénon: {clean}");
        for level in [0.01, 0.05] {
            let y: Vec<f64> = x
                .iter()
                .zip(gauss(x.len(), 7))
                .map(|(v, g)| v + level * sd * g)
                .collect();
            let est = noise_level(&y, 3, 1, 10).unwrap() / sd;
            // Right at 1%; low at 5% (module docs: neighbours chosen on noisy vectors).
            let (lo, hi) = if level < 0.02 { (0.8, 1.2) } else { (0.5, 1.0) };
            assert!((lo..hi).contains(&(est / level)), "{level}: {est}");
            let (z, rep) = reduce(&y, 3, 1, 10);
            assert!(rep.projection_passes + rep.passes > 0, "{rep:?}");
            // Closer to the clean series than the noisy one was.
            let err = |a: &[f64]| {
                (a.iter().zip(&x).map(|(p, q)| (p - q).powi(2)).sum::<f64>() / x.len() as f64)
                    .sqrt()
                    / sd
            };
            assert!(
                err(&z) < 0.7 * err(&y),
                "{level}: {} vs {}",
                err(&z),
                err(&y)
            );
        }
    }

    #[test]
    fn the_projection_moves_a_noisy_map_towards_the_clean_one() {
        // Hénon with 5% noise: two passes in 5 dimensions onto planes of 2 (docs/chaos.md's
        // table: 5.06% from the clean series before, 1.47% after).
        let x = henon(5000);
        let sd = std_dev(&x);
        let y: Vec<f64> = x
            .iter()
            .zip(gauss(x.len(), 11))
            .map(|(v, g)| v + 0.05 * sd * g)
            .collect();
        let err = |a: &[f64]| {
            (a.iter().zip(&x).map(|(p, q)| (p - q).powi(2)).sum::<f64>() / x.len() as f64).sqrt()
                / sd
        };
        let mut z = y.clone();
        for _ in 0..2 {
            let level = noise_level(&z, 3, 1, 10).unwrap();
            z = project_pass(&z, 5, 1, 10, RADIUS_SIGMAS * level * 10f64.sqrt(), 2);
        }
        assert!(err(&z) < 0.4 * err(&y), "{} vs {}", err(&z), err(&y));
        // A plane as wide as the embedding projects nothing away.
        assert_eq!(project_pass(&y, 5, 1, 10, 0.1, 5), y);
    }

    #[test]
    fn white_noise_is_left_alone() {
        let x = gauss(5000, 3);
        let (y, rep) = reduce(&x, 3, 1, 1);
        assert_eq!(rep.passes, 0, "{rep:?}");
        assert!(rep.level > MAX_LEVEL);
        assert_eq!(x, y);
    }
}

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

use crate::delay::{embed_len, sq_dist, sq_dists_from};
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
    let (lo, hi) = distance_range(x, m, &refs, emb, lag, theiler)?;
    let (l0, l1) = ((lo / 1e3).ln(), (hi * 1.5).ln());
    let w = (l1 - l0) / BINS as f64;
    let (hist, pairs) = pair_histogram(x, m, &refs, step, emb, lag, theiler, l0, w);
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

/// The smallest and largest nonzero distance over a sample of the pairs (at most 200 reference
/// points against at most 2000 points): the radii grid spans them, widened so that nothing falls
/// outside. Taken on squared distances, whose square roots keep the order, so the extremes are
/// those of the distances bit for bit. `None` when every sampled pair coincides.
fn distance_range(
    x: &[f64],
    m: usize,
    refs: &[usize],
    emb: usize,
    lag: usize,
    theiler: usize,
) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    let mut keep = |s: f64| {
        if s > 0.0 {
            lo = lo.min(s);
            hi = hi.max(s);
        }
    };
    let jstep = m.div_ceil(2000).max(1);
    let mut buf = Vec::new();
    for &i in refs.iter().step_by(refs.len().div_ceil(200).max(1)) {
        if jstep == 1 {
            // Every point: the two runs of `j` outside the Theiler window, vectorised.
            for (j0, j1) in [(0, i.saturating_sub(theiler)), (i + theiler + 1, m)] {
                if j0 < j1 {
                    buf.resize(j1 - j0, 0.0);
                    sq_dists_from(x, i, j0, &mut buf, emb, lag);
                    buf.iter().for_each(|&s| keep(s));
                }
            }
        } else {
            for j in (0..m).step_by(jstep) {
                if i.abs_diff(j) > theiler {
                    keep(sq_dist(x, i, j, emb, lag));
                }
            }
        }
    }
    (hi > 0.0 && lo.is_finite()).then(|| (lo.sqrt(), hi.sqrt()))
}

/// Bin `b` of the radii grid holds the distances in `[exp(l0 + b w), exp(l0 + (b + 1) w))`;
/// below the grid (and a distance of 0) is bin 0, above it bin [`BINS`]. This is the definition
/// [`SquaredBins`] computes without a logarithm.
fn bin_of_distance(d: f64, l0: f64, w: f64) -> usize {
    if d > 0.0 {
        (((d.ln() - l0) / w).floor().max(0.0) as usize).min(BINS)
    } else {
        0
    }
}

/// Mantissa bits below the exponent that index [`SquaredBins`]' table: a table cell spans at
/// most a factor `1 + 1/16` in squared distance (0.061 in `ln s`), under the width of one bin
/// (`2 w` in `ln s`, at least `2 ln(1500) / BINS = 0.15`, since the grid spans at least the
/// factor 1500 that `correlation_dimension` widens it by), so at most one bin edge lies in a cell.
const CELL_BITS: u32 = 4;
/// Cells of the table: every exponent (11 bits) and [`CELL_BITS`] mantissa bits of a `f64` whose
/// sign is dropped, so any bits index it.
const CELLS: usize = 1 << (11 + CELL_BITS);

/// [`bin_of_distance`] of `sqrt(s)` from the squared distance `s`, with the same result for
/// every `s`, and neither a square root nor a logarithm per pair: the bin is the number of edges
/// `t[k]` (the smallest `s` in bin `k` or above, found once by bisection over the bits of `s`)
/// at or below `s`, read from a table indexed by the exponent and the top mantissa bits of `s`
/// and one comparison with the next edge (`bin_of_distance` is monotone in `s`, since the square
/// root and the logarithm are). A histogram of ~10^6 pairs spends most of its time on the
/// logarithm otherwise.
struct SquaredBins {
    /// `t[k]` for `k` in `1..=BINS`; `t[0] = 0` and NaN above `BINS`, which no `s` reaches (as
    /// long as a `u8` from the table, plus one, so that no index is checked).
    t: [f64; 257],
    /// For each cell, the edges `t[k]` below the cell's smallest `s` (0 in the NaN cells).
    table: Box<[u8; CELLS]>,
}

impl SquaredBins {
    /// `None` where a table cell would hold two edges, which the grids of `correlation_dimension`
    /// never do ([`CELL_BITS`]); a finer grid is binned by [`bin_of_distance`] itself.
    fn new(l0: f64, w: f64) -> Option<SquaredBins> {
        let mut t = [f64::NAN; 257];
        t[0] = 0.0;
        let inf = f64::INFINITY.to_bits();
        let mut below = 0u64; // bits of an `s` below every edge still to find
        for (k, tk) in t.iter_mut().enumerate().take(BINS + 1).skip(1) {
            if bin_of_distance(f64::INFINITY, l0, w) < k {
                // A grid without finite ends (an infinite distance): no `s` reaches bin `k`.
                continue;
            }
            // The smallest bits whose `s` is in bin `k` or above (`+inf` is).
            let (mut a, mut b) = (below, inf);
            while b - a > 1 {
                let mid = a + (b - a) / 2;
                if bin_of_distance(f64::from_bits(mid).sqrt(), l0, w) >= k {
                    b = mid;
                } else {
                    a = mid;
                }
            }
            *tk = f64::from_bits(b);
            below = a;
        }
        let mut table: Box<[u8; CELLS]> = vec![0u8; CELLS].into_boxed_slice().try_into().ok()?;
        let nan_cells = (f64::INFINITY.to_bits() >> (52 - CELL_BITS)) as usize + 1;
        let mut k = 0usize;
        for (c, e) in table.iter_mut().enumerate().take(nan_cells) {
            let lo = f64::from_bits((c as u64) << (52 - CELL_BITS));
            let first = k;
            while k < BINS && t[k + 1] < lo {
                k += 1;
            }
            // The edges in the cell before this one.
            if k > first + 1 {
                return None;
            }
            *e = k as u8;
        }
        // The edges left are at `+inf` (the last cell): at most one, as in every other cell.
        if t[k + 1..=BINS].iter().filter(|e| !e.is_nan()).count() > 1 {
            return None;
        }
        Some(SquaredBins { t, table })
    }

    #[inline(always)]
    fn bin(&self, s: f64) -> usize {
        let b0 = self.table[((s.to_bits() >> (52 - CELL_BITS)) as usize) & (CELLS - 1)] as usize;
        b0 + usize::from(s >= self.t[b0 + 1])
    }
}

/// Distances binned per pass: a block of squared distances stays in the first-level cache.
const BLOCK: usize = 1024;

/// The histogram over the radii grid (bins as [`bin_of_distance`]) of the pairs `(i, j)`, `i` a
/// reference point, `j` any point more than `theiler` samples away, and the number of pairs.
/// Where every point is a reference (`step == 1`) each unordered pair is measured once and
/// counted twice, as the pair from either end would be (the distance is symmetric bit for bit).
#[allow(
    clippy::too_many_arguments,
    reason = "the embedding, the window and the grid"
)]
fn pair_histogram(
    x: &[f64],
    m: usize,
    refs: &[usize],
    step: usize,
    emb: usize,
    lag: usize,
    theiler: usize,
    l0: f64,
    w: f64,
) -> (Vec<u64>, u64) {
    let (hists, pairs) = match SquaredBins::new(l0, w) {
        Some(bins) => pair_counts(x, m, refs, step, emb, lag, theiler, |s| bins.bin(s)),
        None => pair_counts(x, m, refs, step, emb, lag, theiler, |s| {
            bin_of_distance(s.sqrt(), l0, w)
        }),
    };
    let twice = if step == 1 { 2 } else { 1 };
    let hist = (0..=BINS)
        .map(|b| twice * hists.iter().map(|h| h[b]).sum::<u64>())
        .collect();
    (hist, twice * pairs)
}

/// [`pair_histogram`]'s pairs, binned by `bin` (at most 256) into four histograms, one per
/// position in a group of four pairs, so that consecutive pairs in the same bin do not wait on
/// each other's increment; with `step == 1` only the pairs `j > i`.
#[allow(
    clippy::too_many_arguments,
    reason = "the embedding, the window and the binning"
)]
#[inline(always)]
fn pair_counts(
    x: &[f64],
    m: usize,
    refs: &[usize],
    step: usize,
    emb: usize,
    lag: usize,
    theiler: usize,
    bin: impl Fn(f64) -> usize,
) -> ([[u64; 257]; 4], u64) {
    let mut hists = [[0u64; 257]; 4];
    let mut buf = vec![0.0; BLOCK];
    let mut pairs = 0u64;
    for &i in refs {
        let before = if step == 1 {
            0
        } else {
            i.saturating_sub(theiler)
        };
        for (j0, j1) in [(0, before), (i + theiler + 1, m)] {
            let mut j = j0;
            while j < j1 {
                let n = BLOCK.min(j1 - j);
                let block = &mut buf[..n];
                sq_dists_from(x, i, j, block, emb, lag);
                let mut quads = block.chunks_exact(4);
                for q in &mut quads {
                    for (h, &s) in hists.iter_mut().zip(q) {
                        h[bin(s)] += 1;
                    }
                }
                for &s in quads.remainder() {
                    hists[0][bin(s)] += 1;
                }
                pairs += n as u64;
                j += n;
            }
        }
    }
    (hists, pairs)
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
    use crate::delay::dist;

    fn xorshift(s: &mut u64) -> f64 {
        *s ^= *s << 13;
        *s ^= *s >> 7;
        *s ^= *s << 17;
        (*s >> 11) as f64 / (1u64 << 53) as f64
    }

    #[test]
    fn squared_bins_are_the_logarithms_bins() {
        let mut r = 0x9e37_79b9_7f4a_7c15u64;
        for (lo, hi) in [(1e-3, 40.0), (2.5e-9, 3e-2), (0.7, 0.7), (1e-12, 1e12)] {
            let (l0, l1) = ((lo / 1e3f64).ln(), (hi * 1.5f64).ln());
            let w = (l1 - l0) / BINS as f64;
            let bins = SquaredBins::new(l0, w).expect("one edge per cell");
            let exact = |s: f64| bin_of_distance(s.sqrt(), l0, w);
            // Each edge and its neighbours in the bits, where a rounding would show.
            for k in 1..=BINS {
                let b = bins.t[k].to_bits();
                for s in [b - 2, b - 1, b, b + 1, b + 2].map(f64::from_bits) {
                    assert_eq!(bins.bin(s), exact(s), "edge {k}, s = {s:e}");
                }
            }
            for _ in 0..200_000 {
                // Log-uniform over the grid and beyond both ends.
                let s = ((l0 - 3.0) * 2.0 + xorshift(&mut r) * (l1 - l0 + 6.0) * 2.0).exp();
                assert_eq!(bins.bin(s), exact(s), "s = {s:e}");
            }
            for s in [
                0.0,
                f64::MIN_POSITIVE,
                5e-324,
                f64::MAX,
                f64::INFINITY,
                f64::NAN,
            ] {
                assert_eq!(bins.bin(s), exact(s), "s = {s:e}");
            }
        }
    }

    #[test]
    fn a_grid_finer_than_the_table_has_no_squared_bins() {
        // Bins 0.01 wide in ln r: several edges in one cell of the table, so the definition
        // itself bins (`pair_histogram`'s other path).
        assert!(SquaredBins::new(-5.0, 0.01).is_none());
        assert!(SquaredBins::new(-5.0, 10f64.ln() / BINS as f64 * 5.0).is_some());
    }

    #[test]
    fn the_histogram_is_every_pairs_from_each_reference() {
        // Hénon's x: 1300 points (every point a reference, pairs measured once) and 4500
        // (every third point), with and without a Theiler window.
        let (mut a, mut b) = (0.1, 0.3);
        let x: Vec<f64> = (0..4600)
            .map(|_| {
                (a, b) = (1.0 - 1.4 * a * a + b, 0.3 * a);
                a
            })
            .skip(100)
            .collect();
        for (n, theiler) in [(1300, 0), (1300, 7), (4500, 0), (4500, 7)] {
            let (emb, lag) = (3, 2);
            let m = embed_len(n, emb, lag).unwrap();
            let step = m.div_ceil(MAX_REFERENCES).max(1);
            let refs: Vec<usize> = (0..m).step_by(step).collect();
            let (lo, hi) = distance_range(&x[..n], m, &refs, emb, lag, theiler).unwrap();
            let (mut lo_d, mut hi_d) = (f64::INFINITY, 0.0f64);
            for &i in refs.iter().step_by(refs.len().div_ceil(200).max(1)) {
                for j in (0..m).step_by(m.div_ceil(2000).max(1)) {
                    let d = dist(&x, i, j, emb, lag);
                    if i.abs_diff(j) > theiler && d > 0.0 {
                        (lo_d, hi_d) = (lo_d.min(d), hi_d.max(d));
                    }
                }
            }
            assert_eq!((lo, hi), (lo_d, hi_d), "n {n}, theiler {theiler}");
            let (l0, l1) = ((lo / 1e3).ln(), (hi * 1.5).ln());
            let w = (l1 - l0) / BINS as f64;
            let (hist, pairs) = pair_histogram(&x[..n], m, &refs, step, emb, lag, theiler, l0, w);
            let mut want = vec![0u64; BINS + 1];
            let mut want_pairs = 0u64;
            for &i in &refs {
                for j in 0..m {
                    if i.abs_diff(j) > theiler {
                        want_pairs += 1;
                        want[bin_of_distance(dist(&x, i, j, emb, lag), l0, w)] += 1;
                    }
                }
            }
            assert_eq!(
                (hist, pairs),
                (want, want_pairs),
                "n {n}, theiler {theiler}"
            );
        }
    }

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

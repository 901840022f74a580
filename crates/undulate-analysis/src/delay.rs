//! Delay embedding's machinery, below every series estimator (Rosenstein and the series
//! estimate in [`crate::lyapunov`], Kantz in [`crate::kantz`], the embedding's choices in
//! [`crate::embedding`], the markers of [`crate::chaos`]): distances between delay vectors, the
//! separation measures, the k-d tree of delay vectors and its neighbour searches, the mean period,
//! the autocorrelation lag and the false-nearest-neighbour fraction.

pub(crate) fn embed_len(n: usize, emb: usize, lag: usize) -> Option<usize> {
    let span = (emb - 1) * lag + 1;
    (n >= span).then(|| n - span + 1)
}

#[inline]
pub(crate) fn dist(x: &[f64], i: usize, j: usize, emb: usize, lag: usize) -> f64 {
    sq_dist(x, i, j, emb, lag).sqrt()
}

/// The squared distance of delay vectors `i` and `j`: [`dist`] before its square root.
#[inline]
pub(crate) fn sq_dist(x: &[f64], i: usize, j: usize, emb: usize, lag: usize) -> f64 {
    let mut s = 0.0;
    for k in 0..emb {
        let d = x[i + k * lag] - x[j + k * lag];
        s += d * d;
    }
    s
}

/// `out[t] = sq_dist(x, i, j0 + t, emb, lag)` for every `t`, with the same operations in the same
/// order (so the same bits), one coordinate at a time over contiguous `j`, which vectorises.
pub(crate) fn sq_dists_from(
    x: &[f64],
    i: usize,
    j0: usize,
    out: &mut [f64],
    emb: usize,
    lag: usize,
) {
    for k in 0..emb {
        let xi = x[i + k * lag];
        let xs = &x[j0 + k * lag..j0 + k * lag + out.len()];
        if k == 0 {
            // `0.0 + d * d` is `d * d`, bit for bit (a square is never -0).
            for (o, &v) in out.iter_mut().zip(xs) {
                let d = xi - v;
                *o = d * d;
            }
        } else {
            for (o, &v) in out.iter_mut().zip(xs) {
                let d = xi - v;
                *o += d * d;
            }
        }
    }
}

/// How the separation of a pair is measured along the divergence curves of
/// [`estimate_series`] (reported as `separation`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Separation {
    /// The distance of the delay vectors (a map).
    Plain,
    /// From the neighbour's closest approach between samples ([`alignment`]; a sampled flow).
    Aligned,
    /// Across the flow only ([`transverse_dist`]; phase-coherent oscillations).
    Transverse,
}

impl Separation {
    pub(crate) fn name(self) -> &'static str {
        match self {
            Separation::Plain => "plain",
            Separation::Aligned => "aligned",
            Separation::Transverse => "transverse",
        }
    }
}

/// The distance of delay vectors `i` and `j` across the flow at `i`: the component of
/// `y(j) - y(i)` orthogonal to the orbit's direction there (the central difference
/// `y(i + 1) - y(i - 1)`, one-sided at the ends of the `m` embedded points). In a phase-coherent
/// oscillation the phase offset of neighbours (along the orbit) grows only by shear, linearly,
/// and would bend the start of the curve; across the orbit only the stretching is left.
#[inline]
pub(crate) fn transverse_dist(
    x: &[f64],
    i: usize,
    j: usize,
    emb: usize,
    lag: usize,
    m: usize,
) -> f64 {
    let (a, b) = (i.saturating_sub(1), (i + 1).min(m - 1));
    let (mut dd, mut vv, mut dv) = (0.0, 0.0, 0.0);
    for k in 0..emb {
        let d = x[j + k * lag] - x[i + k * lag];
        let v = x[b + k * lag] - x[a + k * lag];
        dd += d * d;
        vv += v * v;
        dv += d * v;
    }
    if vv > 0.0 {
        (dd - dv * dv / vv).max(0.0).sqrt()
    } else {
        dd.sqrt()
    }
}

/// The separation of pair `(i, j)` after it was shifted by `tau` samples, as `sep` measures it.
#[inline]
#[allow(clippy::too_many_arguments)]
pub(crate) fn separation(
    sep: Separation,
    x: &[f64],
    i: usize,
    j: usize,
    tau: f64,
    emb: usize,
    lag: usize,
    m: usize,
) -> f64 {
    match sep {
        Separation::Plain => dist(x, i, j, emb, lag),
        Separation::Aligned => aligned_dist(x, i, j, tau, emb, lag),
        Separation::Transverse => transverse_dist(x, i, j, emb, lag, m),
    }
}

/// `x` at the fractional index `s` (clamped to the series): cubic Lagrange interpolation through
/// the four samples around it, linear next to the ends.
#[inline]
fn interpolate(x: &[f64], s: f64) -> f64 {
    let n = x.len();
    let s = s.clamp(0.0, (n - 1) as f64);
    // s >= 0, where truncation is the floor.
    let f = (s as usize).min(n - 1);
    let t = s - f as f64;
    if t == 0.0 {
        return x[f];
    }
    if f >= 1 && f + 2 < n {
        let (a, b, c, d) = (x[f - 1], x[f], x[f + 1], x[f + 2]);
        -t * (t - 1.0) * (t - 2.0) / 6.0 * a + (t + 1.0) * (t - 1.0) * (t - 2.0) / 2.0 * b
            - (t + 1.0) * t * (t - 2.0) / 2.0 * c
            + (t + 1.0) * t * (t - 1.0) / 6.0 * d
    } else {
        x[f] + t * (x[(f + 1).min(n - 1)] - x[f])
    }
}

/// The distance of delay vector `i` to the neighbour's orbit `tau` samples after its point `j`
/// ([`interpolate`]d; `tau = 0` is [`dist`]).
#[inline]
pub(crate) fn aligned_dist(x: &[f64], i: usize, j: usize, tau: f64, emb: usize, lag: usize) -> f64 {
    if tau == 0.0 {
        return dist(x, i, j, emb, lag);
    }
    let mut s = 0.0;
    for k in 0..emb {
        let d = x[i + k * lag] - interpolate(x, (j + k * lag) as f64 + tau);
        s += d * d;
    }
    s.sqrt()
}

/// The neighbour `j`'s orbit shifted by `tau` samples, `out[t] = interpolate(x, (j + t) + tau)`
/// for `t` in `0..count`: every sample [`aligned_dist`] reads along `count - (emb - 1) lag` steps
/// of the pair, interpolated once instead of once per coordinate and step.
pub(crate) fn shifted_orbit(x: &[f64], j: usize, tau: f64, count: usize, out: &mut Vec<f64>) {
    out.extend((0..count).map(|t| interpolate(x, (j + t) as f64 + tau)));
}

/// [`aligned_dist`] of points `i` and `j + k` from the neighbour's [`shifted_orbit`] `orbit` of
/// `j` (`tau != 0`): the same operations in the same order, so the same bits.
#[inline]
pub(crate) fn aligned_dist_along(
    x: &[f64],
    i: usize,
    orbit: &[f64],
    k: usize,
    emb: usize,
    lag: usize,
) -> f64 {
    let mut s = 0.0;
    for c in 0..emb {
        let d = x[i + c * lag] - orbit[k + c * lag];
        s += d * d;
    }
    s.sqrt()
}

/// The time shift `tau` in `[-1, 1]` samples of the neighbour `j`'s orbit that brings it closest
/// to point `i` (golden-section search on the interpolated orbit). On a sampled flow the nearest
/// sample of another pass lies up to half a sample along the orbit: an offset in phase, which
/// the flow does not stretch (its zero exponent) and which on weak chaos (Rössler) outweighs the
/// separation across the orbit that it does stretch. Following the neighbour's orbit from its
/// closest point measures the stretching from the true separation.
pub(crate) fn alignment(x: &[f64], i: usize, j: usize, emb: usize, lag: usize) -> f64 {
    let g = |tau: f64| aligned_dist(x, i, j, tau, emb, lag);
    let r = 0.5 * (5f64.sqrt() - 1.0);
    let (mut a, mut b) = (-1.0f64, 1.0f64);
    let (mut c, mut d) = (b - r * (b - a), a + r * (b - a));
    let (mut gc, mut gd) = (g(c), g(d));
    for _ in 0..30 {
        if gc < gd {
            b = d;
            d = c;
            gd = gc;
            c = b - r * (b - a);
            gc = g(c);
        } else {
            a = c;
            c = d;
            gc = gd;
            d = a + r * (b - a);
            gd = g(d);
        }
    }
    let tau = 0.5 * (a + b);
    if g(tau) < g(0.0) { tau } else { 0.0 }
}

/// A k-d tree over the delay vectors `(x[j], x[j + lag], ..., x[j + (emb - 1) lag])` of the first
/// `m` points of a series, for exact nearest-neighbour queries outside a temporal window.
///
/// A query gives exactly what a linear scan over `j` in `0..m` gives (the smallest [`dist`], ties
/// to the smaller index, `j` with `|i - j| <= min_tsep` skipped), in about `log m` steps instead
/// of `m`: distances are computed by the same [`dist`], and a subtree is skipped only when its
/// splitting plane is farther than the best distance so far, or when its points' bounding box
/// lies wholly farther than that or wholly inside the excluded ball of `min_dist` (the box's
/// nearest and farthest distances bound every point's [`dist`] even after rounding, since they
/// are summed over the same coordinates in the same order from differences that are each no
/// larger, or no smaller, and rounding is monotonic).
pub(crate) struct DelayTree<'a> {
    x: &'a [f64],
    emb: usize,
    lag: usize,
    /// Point indices in tree order: the median of each range is its node.
    order: Vec<usize>,
    /// The splitting axis of the node at each position of `order`.
    axis: Vec<u8>,
    /// The bounding box of each node's range of at least two points: `emb` lower corners, then
    /// `emb` upper corners, at `2 emb` times the node's position in `order`.
    boxes: Vec<f64>,
}

impl<'a> DelayTree<'a> {
    pub(crate) fn new(x: &'a [f64], emb: usize, lag: usize, m: usize) -> Self {
        let mut t = DelayTree {
            x,
            emb,
            lag,
            order: (0..m).collect(),
            axis: vec![0; m],
            boxes: vec![0.0; 2 * emb * m],
        };
        t.build(0, m);
        t
    }

    #[inline]
    fn coord(&self, j: usize, d: usize) -> f64 {
        self.x[j + d * self.lag]
    }

    /// Splits `order[lo..hi]` at its median along the axis of widest spread.
    fn build(&mut self, lo: usize, hi: usize) {
        if hi - lo <= 1 {
            return;
        }
        let mid = lo + (hi - lo) / 2;
        let mut best = (f64::NEG_INFINITY, 0usize);
        for d in 0..self.emb {
            let (mut mn, mut mx) = (f64::INFINITY, f64::NEG_INFINITY);
            for &j in &self.order[lo..hi] {
                let v = self.coord(j, d);
                mn = mn.min(v);
                mx = mx.max(v);
            }
            self.boxes[2 * self.emb * mid + d] = mn;
            self.boxes[2 * self.emb * mid + self.emb + d] = mx;
            if mx - mn > best.0 {
                best = (mx - mn, d);
            }
        }
        let d = best.1;
        let (x, lag) = (self.x, self.lag);
        self.order[lo..hi]
            .select_nth_unstable_by(mid - lo, |&a, &b| x[a + d * lag].total_cmp(&x[b + d * lag]));
        // d < emb <= TREE_MAX_DIM, so it fits.
        self.axis[mid] = d as u8;
        self.build(lo, mid);
        self.build(mid + 1, hi);
    }

    /// The gap along axis `d` between point `i` and the box with corners `lower` and `upper`
    /// (0 where `i` lies between them): no point in the box is nearer to `i` along `d`.
    #[inline]
    fn box_gap(&self, lower: &[f64], upper: &[f64], i: usize, d: usize) -> f64 {
        let q = self.coord(i, d);
        // At most one of the two is positive (lower <= upper), so the sum is that one, exactly.
        (lower[d] - q).max(0.0) + (q - upper[d]).max(0.0)
    }

    /// The lower and upper corners of the bounding box of the node at position `mid`.
    #[inline]
    fn node_box(&self, mid: usize) -> (&[f64], &[f64]) {
        self.boxes[2 * self.emb * mid..2 * self.emb * (mid + 1)].split_at(self.emb)
    }

    /// Whether every point of the node at position `mid` (a range of at least two points) is
    /// farther from point `i` than `best`: the box's nearest distance, summed as [`dist`] is, is
    /// no larger than any point's, and once its partial sum passes `best` squared (with a margin
    /// for rounding) the rest can only add to it.
    #[inline]
    fn box_farther_than(&self, mid: usize, i: usize, best: f64) -> bool {
        let (lower, upper) = self.node_box(mid);
        let limit = best * best * (1.0 + 1e-12);
        let mut near = 0.0;
        for d in 0..self.emb {
            let gap = self.box_gap(lower, upper, i, d);
            near += gap * gap;
            if near > limit {
                return true;
            }
        }
        near.sqrt() > best
    }

    /// The smallest and the largest distance from point `i` to the bounding box of the node at
    /// position `mid` (a range of at least two points), computed as [`dist`] is: no point of the
    /// range is nearer than the first or farther than the second.
    #[inline]
    fn box_bounds(&self, mid: usize, i: usize) -> (f64, f64) {
        let (lower, upper) = self.node_box(mid);
        let (mut near, mut far) = (0.0, 0.0);
        for d in 0..self.emb {
            let gap = self.box_gap(lower, upper, i, d);
            near += gap * gap;
            let q = self.coord(i, d);
            let span = (q - lower[d]).abs().max((upper[d] - q).abs());
            far += span * span;
        }
        (near.sqrt(), far.sqrt())
    }

    /// The nearest point to point `i` with `|i - j| > min_tsep` and at least `min_dist` away,
    /// as `(distance, j)`; `(inf, none)` when there is none.
    pub(crate) fn nearest_outside(
        &self,
        i: usize,
        min_tsep: usize,
        min_dist: f64,
        none: usize,
    ) -> (f64, usize) {
        let mut best = (f64::INFINITY, none);
        self.search(0, self.order.len(), i, min_tsep, min_dist, &mut best);
        best
    }

    /// Every point `j` within `radius` of point `i` (by [`dist`]) with `|i - j| > min_tsep`,
    /// appended to `out` as `(distance, j)` in no particular order.
    pub(crate) fn within(
        &self,
        i: usize,
        radius: f64,
        min_tsep: usize,
        out: &mut Vec<(f64, usize)>,
    ) {
        self.search_within(0, self.order.len(), i, radius, min_tsep, out);
    }

    fn search_within(
        &self,
        lo: usize,
        hi: usize,
        i: usize,
        radius: f64,
        min_tsep: usize,
        out: &mut Vec<(f64, usize)>,
    ) {
        if lo >= hi {
            return;
        }
        let mid = lo + (hi - lo) / 2;
        if hi - lo >= BOX_TEST_MIN && self.box_farther_than(mid, i, radius) {
            return;
        }
        let j = self.order[mid];
        if i.abs_diff(j) > min_tsep {
            let dd = dist(self.x, i, j, self.emb, self.lag);
            if dd <= radius {
                out.push((dd, j));
            }
        }
        if hi - lo == 1 {
            return;
        }
        let d = self.axis[mid] as usize;
        let diff = self.coord(i, d) - self.coord(j, d);
        // The left range holds coordinates <= the node's, the right range >= it.
        if -diff <= radius {
            self.search_within(mid + 1, hi, i, radius, min_tsep, out);
        }
        if diff <= radius {
            self.search_within(lo, mid, i, radius, min_tsep, out);
        }
    }

    fn search(
        &self,
        lo: usize,
        hi: usize,
        i: usize,
        min_tsep: usize,
        min_dist: f64,
        best: &mut (f64, usize),
    ) {
        if lo >= hi {
            return;
        }
        let mid = lo + (hi - lo) / 2;
        if hi - lo >= BOX_TEST_MIN {
            // Every point of the range is at least `near` and at most `far` away: none beats
            // the best so far (a tie may have the smaller index, so only a farther box prunes),
            // or none is outside the excluded ball.
            if min_dist > 0.0 {
                let (near, far) = self.box_bounds(mid, i);
                if near > best.0 || far < min_dist {
                    return;
                }
            } else if self.box_farther_than(mid, i, best.0) {
                return;
            }
        }
        let j = self.order[mid];
        if i.abs_diff(j) > min_tsep {
            let dd = dist(self.x, i, j, self.emb, self.lag);
            if dd >= min_dist && (dd < best.0 || (dd == best.0 && j < best.1)) {
                *best = (dd, j);
            }
        }
        if hi - lo == 1 {
            return;
        }
        let d = self.axis[mid] as usize;
        let diff = self.coord(i, d) - self.coord(j, d);
        let (near, far) = if diff < 0.0 {
            ((lo, mid), (mid + 1, hi))
        } else {
            ((mid + 1, hi), (lo, mid))
        };
        self.search(near.0, near.1, i, min_tsep, min_dist, best);
        // Every point across the plane is at least |diff| away (up to rounding, hence the
        // margin); on a tie it may still have the smaller index, so only a farther plane prunes.
        if diff.abs() <= best.0 * (1.0 + 1e-12) {
            self.search(far.0, far.1, i, min_tsep, min_dist, best);
        }
    }
}

/// The smallest range whose bounding box a search tests: near the leaves a box costs more than
/// the few points it could skip.
const BOX_TEST_MIN: usize = 32;

/// Embedding dimensions up to this use [`DelayTree`]; wider ones (where a k-d tree prunes little)
/// scan linearly.
pub(crate) const TREE_MAX_DIM: usize = 64;

/// The nearest neighbour of each point `i` in `queries` among the points `0..m`, outside
/// `|i - j| <= min_tsep`: `(distance, j)`, `(inf, none)` where there is none.
pub(crate) fn nearest_neighbours(
    x: &[f64],
    emb: usize,
    lag: usize,
    m: usize,
    min_tsep: usize,
    queries: impl Iterator<Item = usize>,
    none: usize,
) -> Vec<(f64, usize)> {
    nearest_neighbours_beyond(x, emb, lag, m, min_tsep, 0.0, queries, none)
}

/// [`nearest_neighbours`] among the points at least `min_dist` away (with `min_dist = 0` the
/// same answers).
#[allow(clippy::too_many_arguments)]
pub(crate) fn nearest_neighbours_beyond(
    x: &[f64],
    emb: usize,
    lag: usize,
    m: usize,
    min_tsep: usize,
    min_dist: f64,
    queries: impl Iterator<Item = usize>,
    none: usize,
) -> Vec<(f64, usize)> {
    if emb <= TREE_MAX_DIM {
        let tree = DelayTree::new(x, emb, lag, m);
        queries
            .map(|i| tree.nearest_outside(i, min_tsep, min_dist, none))
            .collect()
    } else {
        queries
            .map(|i| nearest_by_scan(x, emb, lag, m, min_tsep, min_dist, i, none))
            .collect()
    }
}

/// The linear scan [`DelayTree`] answers like.
#[allow(clippy::too_many_arguments)]
fn nearest_by_scan(
    x: &[f64],
    emb: usize,
    lag: usize,
    m: usize,
    min_tsep: usize,
    min_dist: f64,
    i: usize,
    none: usize,
) -> (f64, usize) {
    let mut best = (f64::INFINITY, none);
    for j in 0..m {
        if i.abs_diff(j) <= min_tsep {
            continue;
        }
        let dd = dist(x, i, j, emb, lag);
        if dd >= min_dist && dd < best.0 {
            best = (dd, j);
        }
    }
    best
}

/// `min_tsep` as `nolds` chooses it: the mean period `ceil(1 / f_mean)`, `f_mean` the power-weighted
/// mean frequency of the series zero-padded to `2n - 1`, capped at `n / 4`.
pub fn mean_period_samples(x: &[f64]) -> usize {
    use rustfft::{FftPlanner, num_complex::Complex};
    let n = x.len();
    let len = 2 * n - 1;
    let mut buf: Vec<Complex<f64>> = x
        .iter()
        .map(|&v| Complex::new(v, 0.0))
        .chain(std::iter::repeat(Complex::new(0.0, 0.0)))
        .take(len)
        .collect();
    FftPlanner::new().plan_fft_forward(len).process(&mut buf);
    let half = len / 2 + 1;
    let (mut num, mut den) = (0.0, 0.0);
    for (k, c) in buf.iter().enumerate().take(half).skip(1) {
        let p = c.norm_sqr();
        num += k as f64 / len as f64 * p;
        den += p;
    }
    let cap = (0.25 * n as f64) as usize;
    if !(den > 0.0 && num > 0.0) {
        return cap.max(1);
    }
    let tsep = (den / num).ceil() as usize;
    tsep.min(cap)
}

/// The first delay at which the autocorrelation (mean removed) falls below `1 - 1/e` of its value at
/// zero (at most `n / 10`).
pub fn autocorrelation_lag(x: &[f64]) -> usize {
    let n = x.len();
    let mean = x.iter().sum::<f64>() / n as f64;
    let c0: f64 = x.iter().map(|v| (v - mean).powi(2)).sum();
    if !(c0 > 0.0) {
        return 1;
    }
    let limit = (n / 10).max(1);
    for lag in 1..=limit {
        let c: f64 = (0..n - lag)
            .map(|i| (x[i] - mean) * (x[i + lag] - mean))
            .sum();
        if c < c0 * (1.0 - 1.0 / std::f64::consts::E) {
            return lag;
        }
    }
    limit
}

/// Share of false nearest neighbours at embedding dimension `emb` (Kennel's distance-ratio test,
/// threshold 15, and the attractor-size test, threshold 2), on at most `max_points` points.
pub fn false_neighbour_fraction(
    x: &[f64],
    emb: usize,
    lag: usize,
    min_tsep: usize,
    max_points: usize,
) -> f64 {
    let Some(m) = embed_len(x.len(), emb + 1, lag) else {
        return f64::NAN;
    };
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    let ra = (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / x.len() as f64).sqrt();
    let step = (m / max_points.max(1)).max(1);
    let (mut false_nn, mut total) = (0usize, 0usize);
    let queries: Vec<usize> = (0..m).step_by(step).collect();
    let found = nearest_neighbours(
        x,
        emb,
        lag,
        m,
        min_tsep,
        queries.iter().copied(),
        usize::MAX,
    );
    for (&i, &best) in queries.iter().zip(&found) {
        if best.1 == usize::MAX {
            continue;
        }
        let (r, j) = best;
        let extra = (x[i + emb * lag] - x[j + emb * lag]).abs();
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

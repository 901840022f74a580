//! Lyapunov exponents: of a model (Benettin's method on the variational equations) and of a
//! measured time series: [`rosenstein`] exactly as `nolds.lyap_r`, and [`estimate_series`], which
//! chooses its parameters from the data, fits only the scaling region and adds Kantz's estimate
//! and a verdict (the default of `undulate lyapunov`).
//!
//! ## Benettin
//! The state `x` and `m` tangent vectors `u_1..u_m` are integrated together,
//! `x' = f(x)`, `u_j' = J(x) u_j`, through the project's [`Integrator`] (so the same error control
//! applies to the tangent vectors). Every `interval` time units the vectors are re-orthonormalised
//! by a QR decomposition (modified Gram-Schmidt, applied twice); `ln |R_jj|` accumulates into the
//! `j`-th exponent. For the network the rectifier's derivative is a step (its current is
//! continuous, so no saltation term is needed). The running estimate is
//! `lambda_j(t) = sum ln R_jj / (t - t_0)`; the standard error is that of the mean over `blocks`
//! equal blocks of intervals (batch means).
//!
//! ## Rosenstein
//! Delay-embed the series (dimension `m`, delay `L` samples), pair each point with its nearest
//! neighbour at least `min_tsep` samples away in time, follow both for `trajectory_len` steps, and
//! fit a line to the mean log distance against steps. This follows `nolds.lyap_r` step for step
//! (same defaults, same choice of `min_tsep` as the mean period from the power spectrum), so the two
//! agree on the same series. The delay, when not given, is where the autocorrelation (mean removed)
//! first falls below `1 - 1/e` of its value at zero; the embedding dimension, when not given, is
//! the first with under 1% false nearest neighbours (Kennel et al. 1992).

use serde::Serialize;
use std::ops::ControlFlow;
use std::sync::atomic::{AtomicU64, Ordering};
use undulate_core::progress::{Phase, Progress, Silent};
use undulate_core::solver::{Integrator, OdeRhs, SolveError, SolverSettings, TimeGrid};
use undulate_core::system::NetworkSystem;

pub use crate::scaling::ScalingRegion;

/// A system with its Jacobian-vector product: what Benettin's method needs.
pub trait Variational {
    /// State dimension.
    fn dim(&self) -> usize;
    /// `dx/dt = f(t, x)`.
    fn rhs(&self, t: f64, x: &[f64], dx: &mut [f64]);
    /// `out = J(t, x) u`.
    fn jacobian_times(&self, t: f64, x: &[f64], u: &[f64], out: &mut [f64]);
}

impl Variational for NetworkSystem {
    fn dim(&self) -> usize {
        OdeRhs::dim(self)
    }
    fn rhs(&self, t: f64, x: &[f64], dx: &mut [f64]) {
        OdeRhs::rhs(self, t, x, dx)
    }
    fn jacobian_times(&self, _t: f64, x: &[f64], u: &[f64], out: &mut [f64]) {
        NetworkSystem::jacobian_times(self, x, u, out)
    }
}

/// The Lorenz system, the standard test of Lyapunov estimators (`sigma 10, rho 28, beta 8/3`:
/// `lambda = (0.9056, 0, -14.5723)`, sum `-(sigma + 1 + beta) = -13.667`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lorenz {
    /// Prandtl number.
    pub sigma: f64,
    /// Rayleigh number.
    pub rho: f64,
    /// Geometric factor.
    pub beta: f64,
}

impl Default for Lorenz {
    fn default() -> Self {
        Lorenz {
            sigma: 10.0,
            rho: 28.0,
            beta: 8.0 / 3.0,
        }
    }
}

impl Variational for Lorenz {
    fn dim(&self) -> usize {
        3
    }
    fn rhs(&self, _t: f64, x: &[f64], dx: &mut [f64]) {
        dx[0] = self.sigma * (x[1] - x[0]);
        dx[1] = x[0] * (self.rho - x[2]) - x[1];
        dx[2] = x[0] * x[1] - self.beta * x[2];
    }
    fn jacobian_times(&self, _t: f64, x: &[f64], u: &[f64], out: &mut [f64]) {
        out[0] = self.sigma * (u[1] - u[0]);
        out[1] = (self.rho - x[2]) * u[0] - u[1] - x[0] * u[2];
        out[2] = x[1] * u[0] + x[0] * u[1] - self.beta * u[2];
    }
}

/// The state and `m` tangent vectors as one [`OdeRhs`]: `[x, u_1, .., u_m]`.
pub struct Extended<'a> {
    sys: &'a dyn Variational,
    m: usize,
}

impl<'a> Extended<'a> {
    /// `sys` with `m` tangent vectors.
    pub fn new(sys: &'a dyn Variational, m: usize) -> Self {
        Extended { sys, m }
    }
}

impl OdeRhs for Extended<'_> {
    fn dim(&self) -> usize {
        self.sys.dim() * (1 + self.m)
    }
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        let d = self.sys.dim();
        let (x, us) = y.split_at(d);
        let (dx, dus) = dy.split_at_mut(d);
        self.sys.rhs(t, x, dx);
        for (u, du) in us.chunks_exact(d).zip(dus.chunks_exact_mut(d)) {
            self.sys.jacobian_times(t, x, u, du);
        }
    }
    fn component_name(&self, i: usize) -> String {
        let d = self.sys.dim();
        if i < d {
            format!("x[{i}]")
        } else {
            format!("u{}[{}]", i / d, i % d)
        }
    }
}

/// Why an estimate could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LyapunovError {
    /// The solve failed.
    #[error(transparent)]
    Solve(#[from] SolveError),
    /// The options or the data do not allow an estimate.
    #[error("{0}")]
    Input(String),
}

/// Settings of [`benettin`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BenettinOptions {
    /// Number of exponents (tangent vectors), at most the dimension.
    pub exponents: usize,
    /// Time between re-orthonormalisations.
    pub interval: f64,
    /// Time integrated before anything is measured (the state settles on its attractor and the
    /// vectors align), not counted.
    pub transient: f64,
    /// Time measured after the transient.
    pub time: f64,
    /// Batches for the standard error.
    pub blocks: usize,
    /// Points of the running estimate kept (evenly spaced).
    pub running_points: usize,
    /// Integrator settings for the extended system.
    pub settings: SolverSettings,
}

impl Default for BenettinOptions {
    fn default() -> Self {
        BenettinOptions {
            exponents: 1,
            interval: 1.0,
            transient: 100.0,
            time: 1000.0,
            blocks: 10,
            running_points: 100,
            settings: SolverSettings {
                rtol: 1e-9,
                atol: 1e-11,
                ..SolverSettings::tight()
            },
        }
    }
}

/// One point of the running estimate.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunningPoint {
    /// Time since the end of the transient.
    pub t: f64,
    /// Estimates at that time.
    pub exponents: Vec<f64>,
}

/// The result of [`benettin`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Spectrum {
    /// Exponents, largest first (per time unit of the system).
    pub exponents: Vec<f64>,
    /// Standard error of each (batch means).
    pub std_error: Vec<f64>,
    /// Sum of the exponents computed.
    pub sum: f64,
    /// Measured time.
    pub time: f64,
    /// Re-orthonormalisations.
    pub intervals: usize,
    /// The running estimate.
    pub running: Vec<RunningPoint>,
}

/// Modified Gram-Schmidt, twice, on `m` vectors of length `d` stored one after another: leaves
/// them orthonormal and returns `|R_jj|` (the growth of each direction).
pub fn orthonormalise(u: &mut [f64], d: usize, m: usize) -> Vec<f64> {
    let mut r = vec![0.0; m];
    for j in 0..m {
        for _pass in 0..2 {
            for i in 0..j {
                let (a, b) = u.split_at_mut(j * d);
                let ui = &a[i * d..(i + 1) * d];
                let uj = &mut b[..d];
                let dot: f64 = ui.iter().zip(uj.iter()).map(|(x, y)| x * y).sum();
                uj.iter_mut().zip(ui).for_each(|(y, x)| *y -= dot * x);
            }
        }
        let uj = &mut u[j * d..(j + 1) * d];
        let norm = uj.iter().map(|x| x * x).sum::<f64>().sqrt();
        r[j] = norm;
        if norm > 0.0 {
            uj.iter_mut().for_each(|x| *x /= norm);
        }
    }
    r
}

/// Integrates `y` over `[t, t + h]` with `integrator`.
fn advance(
    rhs: &dyn OdeRhs,
    y: &mut [f64],
    t: f64,
    h: f64,
    integrator: &dyn Integrator,
    settings: &SolverSettings,
    progress: &dyn Progress,
) -> Result<(), SolveError> {
    let s = integrator.solve_observed(rhs, y, &TimeGrid::new(t, t + h, 2), settings, progress)?;
    y.copy_from_slice(s.state(1));
    Ok(())
}

/// Passes the reports of one interval's solve on as [`Phase::Lyapunov`] time of the whole
/// estimate (from `offset`, of `total`), so that a watcher sees one advancing count and can stop
/// the estimate inside an interval.
struct Intervals<'a> {
    inner: &'a dyn Progress,
    /// The interval's start, as `f64` bits (`Progress` is `Sync`).
    offset: AtomicU64,
    total: f64,
}

impl Progress for Intervals<'_> {
    fn update(&self, phase: Phase, done: f64, _total: f64) -> ControlFlow<()> {
        let done = match phase {
            Phase::Solve => f64::from_bits(self.offset.load(Ordering::Relaxed)) + done,
            _ => done,
        };
        self.inner.update(Phase::Lyapunov, done, self.total)
    }

    fn stopped(&self, t: f64) -> SolveError {
        self.inner.stopped(t)
    }
}

/// The leading Lyapunov spectrum of `sys` from `x0` (Benettin et al. 1980).
///
/// ```
/// use undulate_analysis::lyapunov::{benettin, BenettinOptions, Lorenz};
/// use undulate_core::solver::CrateIntegrator;
/// let opts = BenettinOptions { exponents: 3, interval: 0.5, transient: 20.0, time: 300.0, ..Default::default() };
/// let s = benettin(&Lorenz::default(), &[1.0, 1.0, 20.0], &opts, &CrateIntegrator).unwrap();
/// assert!((s.sum + 13.667).abs() < 0.01);
/// ```
pub fn benettin(
    sys: &dyn Variational,
    x0: &[f64],
    opts: &BenettinOptions,
    integrator: &dyn Integrator,
) -> Result<Spectrum, LyapunovError> {
    benettin_observed(sys, x0, opts, integrator, &Silent)
}

/// [`benettin`], reporting the model time integrated (the transient included) to `progress` as
/// [`Phase::Lyapunov`], which may stop the estimate (also inside one renormalisation interval).
pub fn benettin_observed(
    sys: &dyn Variational,
    x0: &[f64],
    opts: &BenettinOptions,
    integrator: &dyn Integrator,
    progress: &dyn Progress,
) -> Result<Spectrum, LyapunovError> {
    let d = sys.dim();
    let m = opts.exponents;
    if x0.len() != d {
        return Err(LyapunovError::Input(format!(
            "initial state has {} components, the system {d}",
            x0.len()
        )));
    }
    if m == 0 || m > d {
        return Err(LyapunovError::Input(format!(
            "exponents = {m} must be between 1 and the dimension {d}"
        )));
    }
    if !(opts.interval > 0.0 && opts.time >= opts.interval && opts.transient >= 0.0) {
        return Err(LyapunovError::Input(format!(
            "need interval > 0, time >= interval and transient >= 0 (interval {}, time {}, transient {})",
            opts.interval, opts.time, opts.transient
        )));
    }
    let ext = Extended::new(sys, m);
    let mut y = vec![0.0; d * (1 + m)];
    y[..d].copy_from_slice(x0);
    // Deterministic, generic starting vectors (a fixed quasi-random fill), then orthonormalised.
    for (i, u) in y[d..].iter_mut().enumerate() {
        *u = ((i as f64 + 1.0) * 0.618_033_988_749_895).fract() - 0.5;
    }
    orthonormalise(&mut y[d..], d, m);
    // Transient: the state and the vectors together, so the vectors align too.
    let mut t = 0.0;
    let n_transient = (opts.transient / opts.interval).ceil() as usize;
    let intervals = (opts.time / opts.interval).round().max(1.0) as usize;
    let watch = Intervals {
        inner: progress,
        offset: AtomicU64::new(0),
        total: (n_transient + intervals) as f64 * opts.interval,
    };
    let step = |y: &mut [f64], t: f64| -> Result<(), SolveError> {
        watch.offset.store(t.to_bits(), Ordering::Relaxed);
        advance(
            &ext,
            y,
            t,
            opts.interval,
            integrator,
            &opts.settings,
            &watch,
        )?;
        let done = t + opts.interval;
        if watch.update(Phase::Lyapunov, done, watch.total).is_break() {
            return Err(watch.stopped(done));
        }
        Ok(())
    };
    for _ in 0..n_transient {
        step(&mut y, t)?;
        orthonormalise(&mut y[d..], d, m);
        t += opts.interval;
    }
    let blocks = opts.blocks.clamp(1, intervals);
    let mut sums = vec![0.0; m];
    let mut block_sums = vec![vec![0.0; m]; blocks];
    let mut block_len = vec![0usize; blocks];
    let every = (intervals / opts.running_points.max(1)).max(1);
    let mut running = Vec::new();
    for k in 0..intervals {
        step(&mut y, t)?;
        t += opts.interval;
        let r = orthonormalise(&mut y[d..], d, m);
        let b = k * blocks / intervals;
        block_len[b] += 1;
        for j in 0..m {
            let l = r[j].ln();
            sums[j] += l;
            block_sums[b][j] += l;
        }
        if (k + 1) % every == 0 || k + 1 == intervals {
            let tt = (k + 1) as f64 * opts.interval;
            running.push(RunningPoint {
                t: tt,
                exponents: sums.iter().map(|s| s / tt).collect(),
            });
        }
    }
    let total = intervals as f64 * opts.interval;
    let exponents: Vec<f64> = sums.iter().map(|s| s / total).collect();
    let std_error = (0..m)
        .map(|j| {
            if blocks < 2 {
                return f64::NAN;
            }
            let means: Vec<f64> = (0..blocks)
                .map(|b| block_sums[b][j] / (block_len[b] as f64 * opts.interval))
                .collect();
            let mu = means.iter().sum::<f64>() / blocks as f64;
            let var = means.iter().map(|x| (x - mu).powi(2)).sum::<f64>() / (blocks - 1) as f64;
            (var / blocks as f64).sqrt()
        })
        .collect();
    Ok(Spectrum {
        sum: exponents.iter().sum(),
        exponents,
        std_error,
        time: total,
        intervals,
        running,
    })
}

/// Settings of [`rosenstein`]; `None` means "choose" (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RosensteinOptions {
    /// Embedding dimension (`None`: false nearest neighbours).
    pub emb_dim: Option<usize>,
    /// Delay in samples (`None`: autocorrelation below `1 - 1/e`).
    pub lag: Option<usize>,
    /// Smallest separation in samples of a point and its neighbour (`None`: the mean period).
    pub min_tsep: Option<usize>,
    /// Steps the neighbours are followed (the fit's length).
    pub trajectory_len: usize,
    /// Steps skipped at the start of the fit.
    pub fit_offset: usize,
}

impl Default for RosensteinOptions {
    fn default() -> Self {
        RosensteinOptions {
            emb_dim: None,
            lag: None,
            min_tsep: None,
            trajectory_len: 20,
            fit_offset: 0,
        }
    }
}

/// The result of [`rosenstein`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Rosenstein {
    /// Largest Lyapunov exponent per time unit (`slope / dt`).
    pub lyapunov_max: f64,
    /// The same per sample.
    pub per_sample: f64,
    /// Embedding dimension used.
    pub emb_dim: usize,
    /// `"given"` or `"false_nearest_neighbours"`.
    pub emb_dim_from: &'static str,
    /// Delay used, samples.
    pub lag: usize,
    /// `"given"` or `"autocorrelation"`.
    pub lag_from: &'static str,
    /// Temporal separation used, samples.
    pub min_tsep: usize,
    /// Steps followed.
    pub trajectory_len: usize,
    /// Mean log distance at each step (the curve the line is fitted to).
    pub divergence: Vec<f64>,
    /// Number of points (orbit vectors) that were followed.
    pub trajectories: usize,
}

pub(crate) fn embed_len(n: usize, emb: usize, lag: usize) -> Option<usize> {
    let span = (emb - 1) * lag + 1;
    (n >= span).then(|| n - span + 1)
}

#[inline]
pub(crate) fn dist(x: &[f64], i: usize, j: usize, emb: usize, lag: usize) -> f64 {
    let mut s = 0.0;
    for k in 0..emb {
        let d = x[i + k * lag] - x[j + k * lag];
        s += d * d;
    }
    s.sqrt()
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
    let f = (s.floor() as usize).min(n - 1);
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
/// splitting plane is farther than the best distance so far.
pub(crate) struct DelayTree<'a> {
    x: &'a [f64],
    emb: usize,
    lag: usize,
    /// Point indices in tree order: the median of each range is its node.
    order: Vec<usize>,
    /// The splitting axis of the node at each position of `order`.
    axis: Vec<u8>,
}

impl<'a> DelayTree<'a> {
    pub(crate) fn new(x: &'a [f64], emb: usize, lag: usize, m: usize) -> Self {
        let mut t = DelayTree {
            x,
            emb,
            lag,
            order: (0..m).collect(),
            axis: vec![0; m],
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
        let mut best = (f64::NEG_INFINITY, 0usize);
        for d in 0..self.emb {
            let (mut mn, mut mx) = (f64::INFINITY, f64::NEG_INFINITY);
            for &j in &self.order[lo..hi] {
                let v = self.coord(j, d);
                mn = mn.min(v);
                mx = mx.max(v);
            }
            if mx - mn > best.0 {
                best = (mx - mn, d);
            }
        }
        let d = best.1;
        let mid = lo + (hi - lo) / 2;
        let (x, lag) = (self.x, self.lag);
        self.order[lo..hi]
            .select_nth_unstable_by(mid - lo, |&a, &b| x[a + d * lag].total_cmp(&x[b + d * lag]));
        // d < emb <= TREE_MAX_DIM, so it fits.
        self.axis[mid] = d as u8;
        self.build(lo, mid);
        self.build(mid + 1, hi);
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

/// The checks every series estimate makes first: finite samples, `dt > 0`, at least ten
/// samples, not constant. Returns the series' range `(lo, hi)`.
pub(crate) fn check_series(x: &[f64], dt: f64) -> Result<(f64, f64), LyapunovError> {
    let n = x.len();
    if let Some(i) = x.iter().position(|v| !v.is_finite()) {
        return Err(LyapunovError::Input(format!(
            "sample {i} is not a finite number"
        )));
    }
    if !(dt > 0.0) {
        return Err(LyapunovError::Input(format!("dt = {dt} must be positive")));
    }
    if n < 10 {
        return Err(LyapunovError::Input(format!("{n} samples are too few")));
    }
    let (lo, hi) = x
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    if lo == hi {
        return Err(LyapunovError::Input(format!(
            "the series is constant (every sample is {lo}): it has no divergence to measure"
        )));
    }
    Ok((lo, hi))
}

/// Largest Lyapunov exponent of a series sampled every `dt` (Rosenstein et al. 1993).
///
/// ```
/// use undulate_analysis::lyapunov::{rosenstein, RosensteinOptions};
/// // The logistic map at r = 4 has lambda = ln 2 per step.
/// let mut x = vec![0.1234];
/// for _ in 0..3000 { let v = *x.last().unwrap(); x.push(4.0 * v * (1.0 - v)); }
/// let opts = RosensteinOptions { emb_dim: Some(2), lag: Some(1), min_tsep: Some(10), trajectory_len: 6, ..Default::default() };
/// let r = rosenstein(&x, 1.0, &opts).unwrap();
/// assert!((r.lyapunov_max - 2f64.ln()).abs() < 0.1, "{}", r.lyapunov_max);
/// ```
pub fn rosenstein(
    x: &[f64],
    dt: f64,
    opts: &RosensteinOptions,
) -> Result<Rosenstein, LyapunovError> {
    let n = x.len();
    check_series(x, dt)?;
    if opts.trajectory_len < 2 {
        return Err(LyapunovError::Input(format!(
            "trajectory_len = {} must be at least 2 (the exponent is the slope of a line through \
             that many steps)",
            opts.trajectory_len
        )));
    }
    let traj_len = opts.trajectory_len;
    let min_tsep = opts.min_tsep.unwrap_or_else(|| mean_period_samples(x));
    let (lag, lag_from) = match opts.lag {
        Some(l) if l >= 1 => (l, "given"),
        Some(l) => {
            return Err(LyapunovError::Input(format!(
                "lag = {l} must be at least 1"
            )));
        }
        None => (autocorrelation_lag(x), "autocorrelation"),
    };
    let (emb, emb_from) = match opts.emb_dim {
        Some(e) if e >= 1 => (e, "given"),
        Some(e) => {
            return Err(LyapunovError::Input(format!(
                "emb_dim = {e} must be at least 1"
            )));
        }
        None => {
            let mut chosen = 10;
            for e in 1..=10 {
                let f = false_neighbour_fraction(x, e, lag, min_tsep, 500);
                if f.is_finite() && f < 0.01 {
                    chosen = e;
                    break;
                }
            }
            (chosen, "false_nearest_neighbours")
        }
    };
    let m = embed_len(n, emb, lag).ok_or_else(|| {
        LyapunovError::Input(format!(
            "{n} samples cannot be embedded with emb_dim {emb} and lag {lag}"
        ))
    })?;
    if m < traj_len {
        return Err(LyapunovError::Input(format!(
            "{n} samples are too few to follow a trajectory of {traj_len} steps"
        )));
    }
    let ntraj = m - traj_len + 1;
    if ntraj < 2 * min_tsep + 2 {
        return Err(LyapunovError::Input(format!(
            "too few samples ({n}): at least {} trajectories are needed with min_tsep = {min_tsep}, only {ntraj} fit",
            2 * min_tsep + 2
        )));
    }
    // Nearest neighbour of each point among the first ntraj, outside the temporal window.
    let nb: Vec<usize> = nearest_neighbours(x, emb, lag, ntraj, min_tsep, 0..ntraj, 0)
        .into_iter()
        .map(|(_, j)| j)
        .collect();
    // Every pair stays inside the embedded points for all traj_len steps (i, j < ntraj).
    let refs: Vec<usize> = (0..ntraj).collect();
    let divergence = rosenstein_curve(x, emb, lag, m, &refs, &nb, traj_len);
    let pts: Vec<(f64, f64)> = divergence
        .iter()
        .enumerate()
        .filter(|(_, d)| d.is_finite())
        .map(|(k, &d)| (k as f64, d))
        .skip(opts.fit_offset)
        .collect();
    if pts.len() < 2 {
        let finite = divergence.iter().filter(|d| d.is_finite()).count();
        return Err(LyapunovError::Input(format!(
            "every neighbour coincides with its point at {} of the {traj_len} steps: no \
             divergence to fit (a series of repeated values?)",
            traj_len - finite
        )));
    }
    let per_sample = {
        let nf = pts.len() as f64;
        let mx = pts.iter().map(|p| p.0).sum::<f64>() / nf;
        let my = pts.iter().map(|p| p.1).sum::<f64>() / nf;
        let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
        let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
        sxy / sxx
    };
    Ok(Rosenstein {
        lyapunov_max: per_sample / dt,
        per_sample,
        emb_dim: emb,
        emb_dim_from: emb_from,
        lag,
        lag_from,
        min_tsep,
        trajectory_len: traj_len,
        divergence,
        trajectories: ntraj,
    })
}

/// Settings of [`estimate_series`]; every `None` is chosen from the data (module docs of
/// [`crate::embedding`], and [`estimate_series`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SeriesOptions {
    /// Embedding dimension (`None`: false nearest neighbours).
    pub emb_dim: Option<usize>,
    /// Delay in samples (`None`: first minimum of the mutual information).
    pub lag: Option<usize>,
    /// Theiler window in samples (`None`: the mean period).
    pub min_tsep: Option<usize>,
    /// Steps the divergence is followed (`None`: doubled from 64 until the curve saturates).
    pub trajectory_len: Option<usize>,
    /// Neighbourhood radius of Kantz's method (`None`: twice the median nearest-neighbour
    /// distance).
    pub kantz_epsilon: Option<f64>,
    /// Relative spread of local slopes allowed inside Rosenstein's scaling region
    /// ([`crate::scaling`]); Kantz's region allows twice it (at most 0.5).
    pub slope_tolerance: f64,
    /// Relative difference above which Rosenstein's and Kantz's estimates are said to disagree.
    pub agreement_tolerance: f64,
}

impl Default for SeriesOptions {
    fn default() -> Self {
        SeriesOptions {
            emb_dim: None,
            lag: None,
            min_tsep: None,
            trajectory_len: None,
            kantz_epsilon: None,
            slope_tolerance: 0.1,
            agreement_tolerance: 0.15,
        }
    }
}

/// Kantz's estimate, part of [`SeriesEstimate`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct KantzEstimate {
    /// Largest exponent per time unit: the slope in the scaling region, or over the whole curve
    /// where there is none.
    pub lyapunov_max: f64,
    /// Standard error of that slope, per time unit.
    pub std_error: f64,
    /// Neighbourhood radius.
    pub epsilon: f64,
    /// `"given"` or `"2 x median nearest-neighbour distance"`.
    pub epsilon_from: &'static str,
    /// Reference points that had at least one neighbour.
    pub references: usize,
    /// The straight part of the curve, `None` where there is none.
    pub scaling_region: Option<ScalingRegion>,
    /// `S(k)`.
    pub divergence: Vec<f64>,
}

/// The result of [`estimate_series`]. Field names shared with [`Rosenstein`] mean the same.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SeriesEstimate {
    /// Largest exponent per time unit (Rosenstein, in the scaling region; over the whole curve
    /// where there is none, and then `verdict` says not to read it as chaos).
    pub lyapunov_max: f64,
    /// The same per sample.
    pub per_sample: f64,
    /// Standard error of the fitted slope, per time unit.
    pub std_error: f64,
    /// `"chaotic"`, `"periodic / not chaotic"` or `"noise / no scaling region"` ([`crate::scaling`]).
    pub verdict: &'static str,
    /// Why, in words.
    pub verdict_reason: String,
    /// Embedding dimension used.
    pub emb_dim: usize,
    /// `"given"` or the rule that chose it ([`crate::embedding`]).
    pub emb_dim_from: &'static str,
    /// False-neighbour fraction for dimensions 1, 2, .. (empty when the dimension was given).
    pub false_neighbours: Vec<f64>,
    /// Delay used, samples.
    pub lag: usize,
    /// `"given"` or the rule that chose it.
    pub lag_from: &'static str,
    /// Theiler window used, samples.
    pub min_tsep: usize,
    /// `"given"` or `"mean_period"`.
    pub min_tsep_from: &'static str,
    /// Steps followed.
    pub trajectory_len: usize,
    /// `"given"`, `"saturated"` (doubled until the curve levelled off) or `"a quarter of the
    /// series"` (the longest tried; the curve had not levelled off).
    pub trajectory_len_from: &'static str,
    /// Rosenstein's scaling region (steps), `None` where there is none.
    pub scaling_region: Option<ScalingRegion>,
    /// The same region in time units from the start of the divergence, `[start, end]`.
    pub scaling_region_time: Option<[f64; 2]>,
    /// Rosenstein's mean log divergence at each step.
    pub divergence: Vec<f64>,
    /// Orbit points followed (Rosenstein).
    pub trajectories: usize,
    /// Smallest initial separation of Rosenstein's pairs, in the series' units: the mean
    /// distance of nearest neighbours once every delay coordinate is new (on noisy data at least
    /// the noise floor). Each reference point is paired with its nearest neighbour at least this
    /// far away.
    pub min_separation: f64,
    /// Mean log distance of unrelated points (pairs a third of the series apart): the level a
    /// chaotic curve mixes up to.
    pub random_level: f64,
    /// The same at the same phase of the oscillation (phase-coherent chaos mixes only up to
    /// it).
    pub phase_level: f64,
    /// How separations were measured: `"plain"` (a map), `"aligned"` (a sampled flow: each
    /// neighbour followed from its closest approach between samples) or `"transverse"` (a
    /// phase-coherent oscillation: across the orbit only).
    pub separation: &'static str,
    /// Kantz's estimate on the same embedding.
    pub kantz: KantzEstimate,
    /// Whether the two estimates are within `agreement_tolerance` of each other (relative to the
    /// larger in magnitude).
    pub estimators_agree: bool,
    /// The tolerance of `estimators_agree`.
    pub agreement_tolerance: f64,
    /// The slope tolerance of the scaling regions.
    pub slope_tolerance: f64,
}

/// Mean log distance after `k = 0..len` steps of each reference point and its nearest neighbour
/// (`refs` and `nb` paired), over the pairs that stay inside the `m` embedded points.
fn rosenstein_curve(
    x: &[f64],
    emb: usize,
    lag: usize,
    m: usize,
    refs: &[usize],
    nb: &[usize],
    len: usize,
) -> Vec<f64> {
    divergence_curve(x, emb, lag, m, refs, nb, len, Separation::Plain)
}

/// [`rosenstein_curve`] with the separations measured as `sep` says.
#[allow(clippy::too_many_arguments)]
fn divergence_curve(
    x: &[f64],
    emb: usize,
    lag: usize,
    m: usize,
    refs: &[usize],
    nb: &[usize],
    len: usize,
    sep: Separation,
) -> Vec<f64> {
    let taus: Vec<f64> = if sep == Separation::Aligned {
        refs.iter()
            .zip(nb)
            .map(|(&i, &j)| alignment(x, i, j, emb, lag))
            .collect()
    } else {
        vec![0.0; refs.len()]
    };
    (0..len)
        .map(|k| {
            let (mut s, mut c) = (0.0, 0usize);
            for ((&i, &j), &tau) in refs.iter().zip(nb).zip(&taus) {
                if i + k < m && j + k < m {
                    let d = separation(sep, x, i + k, j + k, tau, emb, lag, m);
                    if d > 0.0 {
                        s += d.ln();
                        c += 1;
                    }
                }
            }
            if c > 0 {
                s / c as f64
            } else {
                f64::NEG_INFINITY
            }
        })
        .collect()
}

/// Mean log distance of pairs of embedded points a third of the series apart (unrelated in
/// time): the level a divergence curve reaches when neighbours are unrelated.
fn random_pair_level(x: &[f64], emb: usize, lag: usize, m: usize) -> f64 {
    let shift = (m / 3).max(1);
    let (mut s, mut c) = (0.0, 0usize);
    for i in (0..m).step_by(m.div_ceil(20_000).max(1)) {
        let d = dist(x, i, (i + shift) % m, emb, lag);
        if d > 0.0 {
            s += d.ln();
            c += 1;
        }
    }
    if c > 0 {
        s / c as f64
    } else {
        f64::NEG_INFINITY
    }
}

/// Mean log distance of each reference point to the nearest of the points one mean period
/// (`period` samples) long, a third of the series away: unrelated in time but at the same phase
/// of the oscillation. Phase-coherent chaos (Rössler) mixes neighbours across the band of its
/// orbit while their phases stay together for many turns, so its divergence levels off here,
/// not at [`random_pair_level`], which also counts the distance across the orbit between
/// different phases.
fn phase_matched_level(x: &[f64], emb: usize, lag: usize, m: usize, period: usize) -> f64 {
    let shift = (m / 3).max(1);
    let period = period.clamp(1, m / 3 + 1);
    let (mut s, mut c) = (0.0, 0usize);
    for i in (0..m).step_by(m.div_ceil(2000).max(1)) {
        let mut best = f64::INFINITY;
        for k in 0..period {
            let d = dist(x, i, (i + shift + k) % m, emb, lag);
            best = best.min(d);
        }
        if best > 0.0 && best.is_finite() {
            s += best.ln();
            c += 1;
        }
    }
    if c > 0 {
        s / c as f64
    } else {
        f64::NEG_INFINITY
    }
}

/// Whether a divergence curve has levelled off: its second half rises by at most a tenth of the
/// whole curve's rise (plus 0.05, for curves that never rise).
fn saturated(y: &[f64]) -> bool {
    let len = y.iter().position(|v| !v.is_finite()).unwrap_or(y.len());
    if len < 8 {
        return false;
    }
    let y = &y[..len];
    let top = y.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (slope, _, _) = crate::scaling::fit_line(y, len / 2, len - 1);
    slope * (len - 1 - len / 2) as f64 <= 0.1 * (top - y[0]) + 0.05
}

/// The slope of `y` in `region`, or over all its finite points where there is none:
/// `(slope, std_error)` per step.
fn region_slope(y: &[f64], region: Option<&ScalingRegion>) -> (f64, f64) {
    match region {
        Some(r) => (r.slope, r.slope_std_error),
        None => {
            let len = y.iter().position(|v| !v.is_finite()).unwrap_or(y.len());
            if len < 2 {
                (f64::NAN, f64::NAN)
            } else {
                let (s, se, _) = crate::scaling::fit_line(y, 0, len - 1);
                (s, se)
            }
        }
    }
}

/// Most reference points the Rosenstein curve of [`estimate_series`] averages over.
const MAX_ROSENSTEIN_REFERENCES: usize = 20_000;

/// Delays over which the local slopes of both divergence curves are taken when the delay
/// exceeds one sample (a sampled flow): about one period of the orbit's rotation.
pub const SPAN_DELAYS: usize = 4;

/// The largest Lyapunov exponent of a series sampled every `dt`, right by default: every
/// parameter chosen from the data (see [`crate::embedding`]), the line fitted only in the
/// scaling region of the divergence curve ([`crate::scaling`]), Rosenstein's and Kantz's
/// estimates side by side, and a verdict on whether the series is chaotic at all.
///
/// Unlike [`rosenstein`] (which follows `nolds.lyap_r` exactly, first `trajectory_len` steps
/// fitted), every embedded point is a reference point and the curve is followed until it
/// saturates: with no trajectory length given it is doubled from 64 steps until the second half
/// of the curve is flat (`saturated`), at most a quarter of the series.
///
/// **Observation noise.** Nearest neighbours chosen on noisy values are mostly pairs whose true
/// separation lies far below the noise: their distance stays at the noise floor for several
/// steps while the others grow, which flattens the start of the curve (on the known systems
/// with noise of 1% of the standard deviation, 0.86-0.90 of the true exponent at every
/// embedding dimension). So each reference point is paired instead with its nearest neighbour
/// at least `min_separation` away, the mean distance of the nearest neighbours once every delay
/// coordinate is new (one step on when the delay exceeds one sample, since the coordinates are
/// `lag` apart; `(emb - 1) lag + 1` steps on with delay 1): by then the noise the neighbours were
/// chosen on has been replaced by fresh noise, so on noisy data this is at least the noise
/// floor, and pairs that start above it grow from the first steps (Kantz and Schreiber's advice
/// for Kantz's method, neighbourhoods larger than the noise level, applied to Rosenstein's
/// pairs). On clean data it only starts the pairs a few steps further up the same curve.
///
/// **Sampled flows.** How each pair's separation is measured along the curves (`separation`)
/// is module-level: each neighbour's orbit is followed from its closest approach between
/// samples (`alignment`), and on a phase-coherent oscillation (the curve levels off short of
/// unrelated points but at the level of unrelated points at the same phase) only across the
/// orbit (`transverse_dist`).
///
/// ```
/// use undulate_analysis::lyapunov::{estimate_series, SeriesOptions};
/// // The logistic map at r = 4: lambda = ln 2 per step.
/// let mut x = vec![0.1234];
/// for _ in 0..5000 { let v = *x.last().unwrap(); x.push(4.0 * v * (1.0 - v)); }
/// let r = estimate_series(&x, 1.0, &SeriesOptions::default()).unwrap();
/// assert_eq!(r.verdict, "chaotic");
/// assert!((r.lyapunov_max / 2f64.ln() - 1.0).abs() < 0.1, "{}", r.lyapunov_max);
/// ```
pub fn estimate_series(
    x: &[f64],
    dt: f64,
    opts: &SeriesOptions,
) -> Result<SeriesEstimate, LyapunovError> {
    let (lo, hi) = check_series(x, dt)?;
    if let Some(t) = opts.trajectory_len.filter(|&t| t < 2) {
        return Err(LyapunovError::Input(format!(
            "trajectory_len = {t} must be at least 2 (the exponent is the slope of a line through \
             that many steps)"
        )));
    }
    if !(opts.slope_tolerance > 0.0 && opts.slope_tolerance < 1.0) {
        return Err(LyapunovError::Input(format!(
            "slope_tolerance = {} must be between 0 and 1",
            opts.slope_tolerance
        )));
    }
    if !(opts.agreement_tolerance > 0.0) {
        return Err(LyapunovError::Input(format!(
            "agreement_tolerance = {} must be positive",
            opts.agreement_tolerance
        )));
    }
    if let Some(e) = opts.kantz_epsilon.filter(|e| !(e.is_finite() && *e > 0.0)) {
        return Err(LyapunovError::Input(format!(
            "kantz_epsilon = {e} must be a positive number"
        )));
    }
    let (min_tsep, min_tsep_from) = match opts.min_tsep {
        Some(t) => (t, "given"),
        None => crate::embedding::choose_min_tsep(x),
    };
    let (lag, lag_from) = match opts.lag {
        Some(0) => return Err(LyapunovError::Input("lag = 0 must be at least 1".into())),
        Some(l) => (l, "given"),
        None => crate::embedding::choose_lag(x),
    };
    let (emb, emb_from, false_neighbours) = match opts.emb_dim {
        Some(0) => {
            return Err(LyapunovError::Input(
                "emb_dim = 0 must be at least 1".into(),
            ));
        }
        Some(e) => (e, "given", Vec::new()),
        None => crate::embedding::choose_emb_dim(x, lag, min_tsep),
    };
    let fresh = (emb - 1) * lag + 1;
    estimate_embedded(
        x,
        dt,
        opts,
        (lo, hi),
        Chosen {
            emb,
            emb_from,
            false_neighbours,
            lag,
            lag_from,
            min_tsep,
            min_tsep_from,
            step: lag,
            fresh,
        },
    )
}

/// The embedding [`estimate_embedded`] works on, each choice with the rule that made it.
pub(crate) struct Chosen {
    /// Coordinates of a point.
    pub emb: usize,
    pub emb_from: &'static str,
    pub false_neighbours: Vec<f64>,
    /// Index distance between the coordinates of a point (for a scalar series its delay; for
    /// the column-major points of [`crate::chaos::multivariate`] the number of points).
    pub lag: usize,
    pub lag_from: &'static str,
    pub min_tsep: usize,
    pub min_tsep_from: &'static str,
    /// The delay in time steps (samples) between a point's coordinates: above one, the series
    /// is a sampled flow (separations aligned, local slopes over [`SPAN_DELAYS`] delays).
    pub step: usize,
    /// The first step at which no coordinate is one the neighbours were chosen on.
    pub fresh: usize,
}

/// [`estimate_series`] after the embedding is chosen: point `i` has the coordinates
/// `x[i + d lag]`, `d < emb`, and point `i + 1` is one sample later.
pub(crate) fn estimate_embedded(
    x: &[f64],
    dt: f64,
    opts: &SeriesOptions,
    (lo, hi): (f64, f64),
    c: Chosen,
) -> Result<SeriesEstimate, LyapunovError> {
    let Chosen {
        emb,
        emb_from,
        false_neighbours,
        lag,
        lag_from,
        min_tsep,
        min_tsep_from,
        step: delay_step,
        fresh,
    } = c;
    let n = x.len();
    let m = embed_len(n, emb, lag).ok_or_else(|| {
        LyapunovError::Input(format!(
            "{n} samples cannot be embedded with emb_dim {emb} and lag {lag}"
        ))
    })?;
    if m < 2 * min_tsep + 8 {
        return Err(LyapunovError::Input(format!(
            "too few samples ({n}): {m} embedded points leave too few neighbours outside \
             min_tsep = {min_tsep}"
        )));
    }
    let max_len = (m / 4).max(8);
    if let Some(t) = opts.trajectory_len.filter(|&t| t > m / 2) {
        return Err(LyapunovError::Input(format!(
            "{n} samples are too few to follow a trajectory of {t} steps (at most {} with \
             emb_dim {emb} and lag {lag})",
            m / 2
        )));
    }
    let step = m.div_ceil(MAX_ROSENSTEIN_REFERENCES).max(1);
    let refs: Vec<usize> = (0..m).step_by(step).collect();
    let found = nearest_neighbours(x, emb, lag, m, min_tsep, refs.iter().copied(), usize::MAX);
    let (refs, pairs): (Vec<usize>, Vec<(f64, usize)>) = refs
        .into_iter()
        .zip(found)
        .filter(|(_, (_, j))| *j != usize::MAX)
        .unzip();
    let nb: Vec<usize> = pairs.iter().map(|p| p.1).collect();
    // The floor of the separations: where the nearest neighbours are once every delay
    // coordinate is new. On noisy data the neighbours were chosen on noise that has since been
    // replaced, so this is at least the noise floor; Rosenstein's pairs are then each reference
    // point's nearest neighbour at least that far away, which start above the floor and grow
    // from the first steps (module docs).
    // With a delay above one sample, one step on already replaces every coordinate by a sample
    // the neighbours were not chosen on (the coordinates are `lag` apart); with delay 1 that
    // takes `fresh` steps. Measuring the floor at the first such step keeps a clean flow's pairs
    // near their own nearest-neighbour distance instead of where they have drifted to after
    // `(emb - 1) lag` steps, which on weak chaos (Rössler) leaves too little of the linear range.
    let floor_at = if delay_step > 1 { 1 } else { fresh };
    let min_separation = rosenstein_curve(x, emb, lag, m, &refs, &nb, floor_at + 1)[floor_at].exp();
    let min_separation = if min_separation.is_finite() {
        min_separation
    } else {
        0.0
    };
    let beyond = nearest_neighbours_beyond(
        x,
        emb,
        lag,
        m,
        min_tsep,
        min_separation,
        refs.iter().copied(),
        usize::MAX,
    );
    let (refs, nb): (Vec<usize>, Vec<usize>) = refs
        .iter()
        .zip(beyond)
        .filter(|(_, (_, j))| *j != usize::MAX)
        .map(|(&i, (_, j))| (i, j))
        .unzip();
    if refs.is_empty() {
        return Err(LyapunovError::Input(format!(
            "no reference point has a neighbour at least {min_separation} away outside \
             min_tsep = {min_tsep}"
        )));
    }
    // A sampled flow (delay above one sample): each neighbour's orbit is followed from its
    // closest approach between samples ([`alignment`]).
    let follow = |sep: Separation| match opts.trajectory_len {
        Some(t) => (
            t,
            "given",
            divergence_curve(x, emb, lag, m, &refs, &nb, t, sep),
        ),
        None => {
            let mut len = 64.min(max_len);
            loop {
                let curve = divergence_curve(x, emb, lag, m, &refs, &nb, len, sep);
                if saturated(&curve) {
                    break (len, "saturated", curve);
                }
                if len >= max_len {
                    break (len, "a quarter of the series", curve);
                }
                len = (2 * len).min(max_len);
            }
        }
    };
    let mut sep = if delay_step > 1 {
        Separation::Aligned
    } else {
        Separation::Plain
    };
    let (mut traj_len, mut traj_from, mut divergence) = follow(sep);
    let random_level = random_pair_level(x, emb, lag, m);
    let phase_level = phase_matched_level(x, emb, lag, m, min_tsep);
    // Phase-coherent oscillation: the curve levels off short of unrelated points but where
    // unrelated points at the same phase are. Its neighbours' phases drift apart only by
    // shear, which bends the start of the curve; measured across the orbit only the
    // stretching is left ([`transverse_dist`]).
    let top = divergence
        .iter()
        .skip(1)
        .copied()
        .take_while(|v| v.is_finite())
        .fold(f64::NEG_INFINITY, f64::max);
    let gap = crate::scaling::MIXING_GAP;
    if delay_step > 1 && top < random_level - gap && top >= phase_level - gap {
        sep = Separation::Transverse;
        (traj_len, traj_from, divergence) = follow(sep);
    }
    // On a sampled flow both curves oscillate with the orbit's rotation (Lorenz x at dt 0.01:
    // local slopes over one delay swing by +-35% about the straight rise), so there local
    // slopes are taken over SPAN_DELAYS delays, about one period of that rotation (the first
    // minimum of the mutual information falls near a quarter of it); a map (delay 1) keeps one.
    let span = if delay_step > 1 {
        SPAN_DELAYS * delay_step
    } else {
        delay_step
    };
    let region = crate::scaling::scaling_region(&divergence, opts.slope_tolerance, span);
    let (verdict, verdict_reason) = crate::scaling::verdict(
        &divergence,
        region.as_ref(),
        random_level,
        phase_level,
        fresh,
    );
    let (per_sample, se) = region_slope(&divergence, region.as_ref());
    // Kantz on the same embedding.
    let (epsilon, epsilon_from) = match opts.kantz_epsilon {
        Some(e) => (e, "given"),
        None => {
            let mut d: Vec<f64> = pairs.iter().map(|p| p.0).filter(|d| *d > 0.0).collect();
            d.sort_by(f64::total_cmp);
            let med = d.get(d.len() / 2).copied().unwrap_or((hi - lo) * 1e-3);
            (2.0 * med, "2 x median nearest-neighbour distance")
        }
    };
    let (kdiv, references) =
        crate::kantz::kantz_curve(x, emb, lag, m, min_tsep, epsilon, traj_len, sep);
    // Kantz's curve wiggles more (a mean of distances is ruled by the largest), so its local
    // slopes are allowed twice the spread, over the same span as Rosenstein's.
    // Its transient ends when Rosenstein's does: the search starts where his straight part does.
    let from = region.map_or(0, |r| r.start);
    let kregion =
        crate::scaling::scaling_region(&kdiv[from..], (2.0 * opts.slope_tolerance).min(0.5), span)
            .map(|r| {
                let (start, end) = (r.start + from, r.end + from);
                let (slope, slope_std_error, intercept) =
                    crate::scaling::fit_line(&kdiv, start, end);
                ScalingRegion {
                    start,
                    end,
                    slope,
                    slope_std_error,
                    intercept,
                    rise: r.rise,
                }
            });
    let (kslope, kse) = region_slope(&kdiv, kregion.as_ref());
    let kantz = KantzEstimate {
        lyapunov_max: kslope / dt,
        std_error: kse / dt,
        epsilon,
        epsilon_from,
        references,
        scaling_region: kregion,
        divergence: kdiv,
    };
    if !per_sample.is_finite() {
        return Err(LyapunovError::Input(
            "the neighbours coincide with their reference points at every step, so there is no \
             divergence to measure: the series repeats exactly (a periodic signal sampled in step \
             with its period?), and the data do not define an exponent (a periodic orbit's is 0)"
                .into(),
        ));
    }
    let (a, b) = (per_sample / dt, kantz.lyapunov_max);
    let estimators_agree = (a - b).abs() <= opts.agreement_tolerance * a.abs().max(b.abs());
    Ok(SeriesEstimate {
        lyapunov_max: a,
        per_sample,
        std_error: se / dt,
        verdict,
        verdict_reason,
        emb_dim: emb,
        emb_dim_from: emb_from,
        false_neighbours,
        lag,
        lag_from,
        min_tsep,
        min_tsep_from,
        trajectory_len: traj_len,
        trajectory_len_from: traj_from,
        scaling_region_time: region.map(|r| [r.start as f64 * dt, r.end as f64 * dt]),
        scaling_region: region,
        divergence,
        trajectories: refs.len(),
        min_separation,
        random_level,
        phase_level,
        separation: sep.name(),
        kantz,
        estimators_agree,
        agreement_tolerance: opts.agreement_tolerance,
        slope_tolerance: opts.slope_tolerance,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn orthonormalise_returns_growths() {
        let mut u = vec![3.0, 0.0, 0.0, 1.0, 2.0, 0.0];
        let r = orthonormalise(&mut u, 3, 2);
        assert!((r[0] - 3.0).abs() < 1e-15 && (r[1] - 2.0).abs() < 1e-15);
        assert_eq!(u, vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
    }

    /// The neighbour search as it was, a scan over every pair, for the tree to agree with.
    fn brute_force_neighbours(
        x: &[f64],
        emb: usize,
        lag: usize,
        m: usize,
        tsep: usize,
    ) -> Vec<usize> {
        brute_force_beyond(x, emb, lag, m, tsep, 0.0)
    }

    /// The same among the points at least `min_dist` away.
    fn brute_force_beyond(
        x: &[f64],
        emb: usize,
        lag: usize,
        m: usize,
        tsep: usize,
        min_dist: f64,
    ) -> Vec<usize> {
        (0..m)
            .map(|i| {
                let mut best = (f64::INFINITY, 0usize);
                for j in 0..m {
                    if i.abs_diff(j) <= tsep {
                        continue;
                    }
                    let dd = dist(x, i, j, emb, lag);
                    if dd >= min_dist && dd < best.0 {
                        best = (dd, j);
                    }
                }
                best.1
            })
            .collect()
    }

    #[test]
    fn the_tree_finds_the_neighbours_the_scan_finds() {
        // A noisy oscillation, a chaotic map, and a coarsely quantised series full of ties.
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut noise = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let sine: Vec<f64> = (0..3000)
            .map(|i| (i as f64 * 0.07).sin() + 0.05 * noise())
            .collect();
        let mut logistic = vec![0.1234];
        for _ in 0..2500 {
            let v = *logistic.last().unwrap();
            logistic.push(4.0 * v * (1.0 - v));
        }
        let quantised: Vec<f64> = sine.iter().map(|v| (v * 8.0).round() / 8.0).collect();
        for x in [&sine, &logistic, &quantised] {
            for (emb, lag, tsep) in [(1, 1, 0), (2, 1, 10), (3, 5, 90), (7, 2, 40)] {
                let m = embed_len(x.len(), emb, lag).unwrap();
                let tree: Vec<usize> = nearest_neighbours(x, emb, lag, m, tsep, 0..m, 0)
                    .into_iter()
                    .map(|(_, j)| j)
                    .collect();
                assert_eq!(
                    tree,
                    brute_force_neighbours(x, emb, lag, m, tsep),
                    "emb {emb} lag {lag} tsep {tsep}"
                );
                // Outside a ball too (estimate_series' pairs above the noise floor).
                let beyond: Vec<usize> =
                    nearest_neighbours_beyond(x, emb, lag, m, tsep, 0.05, 0..m, 0)
                        .into_iter()
                        .map(|(_, j)| j)
                        .collect();
                assert_eq!(
                    beyond,
                    brute_force_beyond(x, emb, lag, m, tsep, 0.05),
                    "emb {emb} lag {lag} tsep {tsep}, beyond 0.05"
                );
            }
        }
        // Wider embeddings scan; the same answers either way.
        let m = embed_len(sine.len(), TREE_MAX_DIM + 1, 1).unwrap();
        let wide: Vec<usize> = nearest_neighbours(&sine, TREE_MAX_DIM + 1, 1, m, 5, 0..m, 0)
            .into_iter()
            .map(|(_, j)| j)
            .collect();
        assert_eq!(
            wide,
            brute_force_neighbours(&sine, TREE_MAX_DIM + 1, 1, m, 5)
        );
    }

    #[test]
    fn constant_series_and_short_fits_are_errors() {
        let e = rosenstein(&[0.25; 500], 1.0, &RosensteinOptions::default())
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "the series is constant (every sample is 0.25): it has no divergence to measure"
        );
        let x: Vec<f64> = (0..500).map(|i| (i as f64 * 0.3).sin()).collect();
        for len in [0, 1] {
            let opts = RosensteinOptions {
                trajectory_len: len,
                ..Default::default()
            };
            let e = rosenstein(&x, 1.0, &opts).unwrap_err().to_string();
            assert!(
                e.starts_with(&format!("trajectory_len = {len} must be at least 2")),
                "{e}"
            );
        }
        // A series that repeats exactly: every neighbour sits on its point.
        let periodic: Vec<f64> = (0..600).map(|i| [0.0, 1.0, 3.0, 2.0][i % 4]).collect();
        let opts = RosensteinOptions {
            emb_dim: Some(2),
            lag: Some(1),
            min_tsep: Some(4),
            trajectory_len: 5,
            ..Default::default()
        };
        let e = rosenstein(&periodic, 1.0, &opts).unwrap_err().to_string();
        assert!(
            e.starts_with("every neighbour coincides with its point"),
            "{e}"
        );
    }

    #[test]
    fn bad_inputs_are_errors() {
        assert!(rosenstein(&[1.0, f64::NAN, 2.0], 1.0, &RosensteinOptions::default()).is_err());
        assert!(rosenstein(&[1.0; 5], 1.0, &RosensteinOptions::default()).is_err());
        let opts = BenettinOptions {
            exponents: 4,
            ..Default::default()
        };
        assert!(
            benettin(
                &Lorenz::default(),
                &[1.0, 1.0, 1.0],
                &opts,
                &undulate_core::solver::CrateIntegrator
            )
            .is_err()
        );
    }
}

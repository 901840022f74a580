//! Benettin's method on the variational equations (the module docs of [`crate::lyapunov`]).

use super::LyapunovError;
use serde::Serialize;
use std::ops::ControlFlow;
use std::sync::atomic::{AtomicU64, Ordering};
use undulate_core::progress::{Phase, Progress, Silent};
use undulate_core::solver::{Integrator, OdeRhs, SolveError, SolverSettings, TimeGrid};
use undulate_core::system::NetworkSystem;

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

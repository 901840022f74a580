//! The project-owned integration interface and its implementation on the `differential-equations`
//! crate.
//!
//! Every consumer (the network, the analog circuit, variational equations) writes its right-hand
//! side as an [`OdeRhs`] and asks an [`Integrator`] for samples on a uniform [`TimeGrid`]. The grid
//! values come from the method's dense output (no fixed step, tolerances honoured). A state that
//! becomes non-finite stops the solve with the time and the component.
//!
//! ```
//! use undulate_core::solver::{CrateIntegrator, Integrator, OdeRhs, SolverSettings, TimeGrid};
//! struct Decay;
//! impl OdeRhs for Decay {
//!     fn dim(&self) -> usize { 1 }
//!     fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) { dy[0] = -y[0]; }
//! }
//! let grid = TimeGrid::new(0.0, 1.0, 11);
//! let s = CrateIntegrator.solve(&Decay, &[1.0], &grid, &SolverSettings::tight()).unwrap();
//! assert!((s.state(10)[0] - (-1.0f64).exp()).abs() < 1e-10);
//! ```

pub mod cascade;
pub mod control;
mod dop853;
mod dop853_tableau;
mod dopri5;
pub mod dopri5_tableau;
pub mod ensemble;
mod kernels;
mod kinks;
pub mod native;
pub mod noise;
pub mod record;

pub use crate::ode::{OdeRhs, PiecewiseSmooth, SolveError};
pub use native::NativeIntegrator;

use crate::model::{Method, SolverConfig};
use crate::progress::{Phase, Progress, Silent};
use differential_equations::prelude::*;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// The switching functions of a system, or none: what the native integrators hold while they
/// step. A smooth system has no switching functions, no modes and no kinks, and its mode's field
/// is its right-hand side, as if it implemented [`PiecewiseSmooth`] with none.
#[derive(Clone, Copy)]
pub(crate) struct Switching<'a> {
    rhs: &'a dyn OdeRhs,
    piecewise: Option<&'a dyn PiecewiseSmooth>,
}

impl<'a> Switching<'a> {
    pub(crate) fn of(rhs: &'a dyn OdeRhs) -> Self {
        Switching {
            rhs,
            piecewise: rhs.piecewise(),
        }
    }
    pub(crate) fn count(&self) -> usize {
        self.piecewise.map_or(0, |p| p.switching_count())
    }
    pub(crate) fn mode_len(&self) -> usize {
        self.piecewise.map_or(0, |p| p.mode_len())
    }
    pub(crate) fn switching(&self, y: &[f64], g: &mut [f64]) {
        if let Some(p) = self.piecewise {
            p.switching(y, g)
        }
    }
    pub(crate) fn mode_coefficients(&self, positive: &[bool], coef: &mut [f64]) {
        if let Some(p) = self.piecewise {
            p.mode_coefficients(positive, coef)
        }
    }
    pub(crate) fn rhs_mode(&self, t: f64, y: &[f64], coef: &[f64], dy: &mut [f64]) {
        match self.piecewise {
            Some(p) => p.rhs_mode(t, y, coef, dy),
            None => self.rhs.rhs(t, y, dy),
        }
    }
    pub(crate) fn kink_sizes(&self, size: &mut [f64], component: &mut [usize]) {
        if let Some(p) = self.piecewise {
            p.kink_sizes(size, component)
        }
    }
}

/// `samples` equally spaced times from `t_start` to `t_end`, both included.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeGrid {
    /// First time.
    pub t_start: f64,
    /// Last time.
    pub t_end: f64,
    /// Number of times (at least 2).
    pub samples: usize,
}

impl TimeGrid {
    /// A grid; `samples` must be at least 2 and `t_end > t_start`.
    pub fn new(t_start: f64, t_end: f64, samples: usize) -> Self {
        TimeGrid {
            t_start,
            t_end,
            samples,
        }
    }
    /// Time of sample `i`, computed directly (no accumulated rounding); the last is exactly `t_end`.
    #[inline]
    pub fn time(&self, i: usize) -> f64 {
        if i + 1 == self.samples {
            self.t_end
        } else {
            // span * i / div is exact whenever the grid times are representable (0.1 steps of 0..2000).
            self.t_start + (self.t_end - self.t_start) * i as f64 / (self.samples - 1) as f64
        }
    }
    /// Every time of the grid.
    pub fn times(&self) -> Vec<f64> {
        (0..self.samples).map(|i| self.time(i)).collect()
    }
}

/// Method and error control.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverSettings {
    /// Integration method.
    pub method: Method,
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// Largest step (`f64::INFINITY` for none).
    pub max_step: f64,
    /// Step budget.
    pub max_steps: usize,
}

impl SolverSettings {
    /// DOP853 at rtol 1e-10, atol 1e-12: for reference-grade solves and tests.
    pub fn tight() -> Self {
        SolverSettings {
            method: Method::Dop853,
            rtol: 1e-10,
            atol: 1e-12,
            max_step: f64::INFINITY,
            max_steps: 10_000_000,
        }
    }
}

impl From<&SolverConfig> for SolverSettings {
    fn from(c: &SolverConfig) -> Self {
        SolverSettings {
            method: c.method,
            rtol: c.rtol,
            atol: c.atol,
            max_step: c.max_step,
            max_steps: c.max_steps,
        }
    }
}

/// What a solve cost.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct SolveStats {
    /// Accepted steps.
    pub steps: usize,
    /// Rejected steps.
    pub rejected_steps: usize,
    /// Right-hand-side evaluations.
    pub rhs_evaluations: usize,
    /// Jacobian evaluations: 0 for the explicit Runge-Kutta methods, which need none.
    #[serde(default)]
    pub jacobian_evaluations: usize,
    /// Wall time of the solve in seconds.
    pub wall_s: f64,
    /// How the network was integrated: `whole` (one system) or `cascade` (block by block,
    /// [`cascade`]); `solver.path` in `run.json`. In a cascade the counts above are summed over
    /// the blocks, each block's evaluation covering only its own neurons and inputs.
    #[serde(default)]
    pub path: SolvePath,
    /// An elastic body's rod (`solver.body` in `run.json`; absent for the network alone): how it
    /// was integrated and what its own solve cost. On the downstream path the counts above are
    /// the network's (with its muscles'), the rod's are here, and `wall_s` covers both.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub body: Option<BodyStats>,
}

/// What an elastic body's rod cost ([`SolveStats::body`]).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct BodyStats {
    /// How the rod was integrated.
    pub path: BodyPath,
    /// The rod's accepted steps (on the coupled path: the closed loop's).
    pub steps: usize,
    /// The rod's rejected steps.
    pub rejected_steps: usize,
    /// Evaluations of the rod's right-hand side.
    pub rhs_evaluations: usize,
    /// Jacobian evaluations of the rod's solve: 0 for the explicit Runge-Kutta methods.
    #[serde(default)]
    pub jacobian_evaluations: usize,
    /// Wall time of the rod's own solve in seconds (on the coupled path: the closed loop's).
    pub wall_s: f64,
}

/// How an elastic body's rod was integrated ([`BodyStats::path`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BodyPath {
    /// In one system with the network and the muscles (the closed loop with feedback, or
    /// `solver.path = "whole"`).
    #[default]
    Coupled,
    /// After them, with its own steps, reading the muscles through their dense output (the
    /// one-way coupling of a body without proprioception).
    Downstream,
}

impl BodyPath {
    /// The `run.json` spelling.
    pub fn name(self) -> &'static str {
        match self {
            BodyPath::Coupled => "coupled",
            BodyPath::Downstream => "downstream",
        }
    }
}

/// Which path integrated a network ([`SolveStats::path`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SolvePath {
    /// The whole network as one system.
    #[default]
    Whole,
    /// Block by block along the dependency graph ([`cascade`]).
    Cascade,
}

impl SolvePath {
    /// The `run.json` spelling.
    pub fn name(self) -> &'static str {
        match self {
            SolvePath::Whole => "whole",
            SolvePath::Cascade => "cascade",
        }
    }
}

/// An empty buffer with room for `len` output values.
///
/// A full default run's samples take 7.7 MB, and on virtualised machines the kernel's first-touch
/// page faults for that much fresh memory cost a large share of a solve (measured in
/// `docs/perf/`). On Linux, therefore:
/// * the buffer's interior is offered for transparent huge pages (`madvise(MADV_HUGEPAGE)`; a
///   hint, without effect where huge pages are off), which roughly halves that cost;
/// * a buffer of at least [`PREFAULT_BYTES`] is populated by a short-lived helper thread
///   (`madvise(MADV_POPULATE_WRITE)`, Linux 5.14+; a no-op error elsewhere), which runs ahead of
///   the solve as it fills the buffer front to back, so that the solve finds its pages ready on a
///   machine with a second core. Populating never changes the contents, so the helper cannot
///   race with the solve's writes. Sweeps' smaller, reused buffers are left alone, and so are
///   the buffers of [`output_buffer_busy`].
pub fn output_buffer(len: usize) -> Vec<f64> {
    output_buffer_with(len, true)
}

/// [`output_buffer`] without the helper thread, for code that already keeps every core busy (the
/// sweep's parallel ensembles), where a helper would only take turns with the solves.
pub fn output_buffer_busy(len: usize) -> Vec<f64> {
    output_buffer_with(len, false)
}

fn output_buffer_with(len: usize, prefault: bool) -> Vec<f64> {
    let v: Vec<f64> = Vec::with_capacity(len);
    #[cfg(target_os = "linux")]
    {
        const HUGE: usize = 2 << 20;
        let start = v.as_ptr() as usize;
        let bytes = v.capacity() * std::mem::size_of::<f64>();
        let end = start + bytes;
        let (a, b) = (start.next_multiple_of(HUGE), end / HUGE * HUGE);
        if b > a {
            // SAFETY: [a, b) lies inside this vector's own allocation, and MADV_HUGEPAGE changes
            // only how the kernel backs the pages, never their contents.
            unsafe {
                libc::madvise(a as *mut libc::c_void, b - a, libc::MADV_HUGEPAGE);
            }
        }
        if prefault && bytes >= PREFAULT_BYTES {
            let (lo, hi) = (start.next_multiple_of(4096), end / 4096 * 4096);
            if hi > lo {
                let _ = std::thread::Builder::new()
                    .name("undulate-prefault".into())
                    .spawn(move || {
                        // SAFETY: MADV_POPULATE_WRITE only makes the kernel back the range now
                        // instead of on first write; it never changes memory contents. Should
                        // the buffer be freed first, the call fails harmlessly (ENOMEM) or
                        // populates memory that a later allocation will use.
                        unsafe {
                            libc::madvise(
                                lo as *mut libc::c_void,
                                hi - lo,
                                libc::MADV_POPULATE_WRITE,
                            );
                        }
                    });
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = prefault;
    v
}

/// Output buffers at least this large (bytes) are populated ahead of the solve by a helper
/// thread (see [`output_buffer`]).
pub const PREFAULT_BYTES: usize = 4 << 20;

/// States on the grid, row-major: sample `i` is `y[i*dim .. (i+1)*dim]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Samples {
    /// The grid.
    pub grid: TimeGrid,
    /// State dimension.
    pub dim: usize,
    /// Row-major states.
    pub y: Vec<f64>,
    /// Cost.
    pub stats: SolveStats,
}

impl Samples {
    /// Wraps the rows an integrator wrote, checking that every grid time got one.
    pub(crate) fn complete(
        grid: &TimeGrid,
        dim: usize,
        y: Vec<f64>,
        stats: SolveStats,
    ) -> Result<Samples, SolveError> {
        if y.len() != dim * grid.samples {
            return Err(SolveError::Backend(format!(
                "dense output produced {} of {} samples",
                y.len() / dim.max(1),
                grid.samples
            )));
        }
        Ok(Samples {
            grid: *grid,
            dim,
            y,
            stats,
        })
    }

    /// The state at sample `i`.
    pub fn state(&self, i: usize) -> &[f64] {
        &self.y[i * self.dim..(i + 1) * self.dim]
    }
}

/// An integrator: any way of producing [`Samples`] of an [`OdeRhs`] on a grid.
pub trait Integrator {
    /// A short name recorded in outputs.
    fn name(&self, settings: &SolverSettings) -> String;
    /// Integrates from `y0` at `grid.t_start` and samples at every grid time.
    fn solve(
        &self,
        rhs: &dyn OdeRhs,
        y0: &[f64],
        grid: &TimeGrid,
        settings: &SolverSettings,
    ) -> Result<Samples, SolveError> {
        self.solve_observed(rhs, y0, grid, settings, &Silent)
    }
    /// [`Integrator::solve`], reporting the model time reached to `progress`
    /// ([`Phase::Solve`], every 64 steps), which may stop the solve
    /// ([`SolveError::Stopped`]). The observer only reads: the samples are the same bits.
    fn solve_observed(
        &self,
        rhs: &dyn OdeRhs,
        y0: &[f64],
        grid: &TimeGrid,
        settings: &SolverSettings,
        progress: &dyn Progress,
    ) -> Result<Samples, SolveError>;
}

/// Steps between two reports of a solve to its [`Progress`].
pub(crate) const PROGRESS_EVERY: usize = 64;

/// Reports `x` to `progress` every [`PROGRESS_EVERY`] steps (`step` counts them), and turns a
/// request to stop into [`SolveError::Stopped`].
#[inline]
pub(crate) fn report(
    progress: &dyn Progress,
    step: usize,
    x: f64,
    grid: &TimeGrid,
) -> Result<(), SolveError> {
    if step.is_multiple_of(PROGRESS_EVERY)
        && progress
            .update(Phase::Solve, x - grid.t_start, grid.t_end - grid.t_start)
            .is_break()
    {
        return Err(progress.stopped(x));
    }
    Ok(())
}

/// The explicit Runge-Kutta methods of the `differential-equations` crate.
#[derive(Debug, Clone, Copy, Default)]
pub struct CrateIntegrator;

struct Adapter<'a> {
    rhs: &'a dyn OdeRhs,
}

impl ODE<f64, Vec<f64>> for Adapter<'_> {
    #[inline]
    fn diff(&self, t: f64, y: &Vec<f64>, dydt: &mut Vec<f64>) {
        self.rhs.rhs(t, y, dydt);
    }
}

/// Writes the grid samples that fall inside each accepted step and watches for non-finite states.
struct GridSolout<'a> {
    grid: TimeGrid,
    next: usize,
    out: &'a mut Vec<f64>,
    non_finite: &'a mut Option<(f64, usize)>,
    steps: &'a mut usize,
    progress: &'a dyn Progress,
    stopped: &'a mut Option<f64>,
}

impl Solout<f64, Vec<f64>> for GridSolout<'_> {
    fn solout<I>(
        &mut self,
        t_curr: f64,
        _t_prev: f64,
        y_curr: &Vec<f64>,
        _y_prev: &Vec<f64>,
        interpolator: &mut I,
        _solution: &mut Solution<f64, Vec<f64>>,
    ) -> ControlFlag<f64, Vec<f64>>
    where
        I: Interpolation<f64, Vec<f64>> + ?Sized,
    {
        *self.steps += 1;
        if let Some(i) = y_curr.iter().position(|x| !x.is_finite()) {
            *self.non_finite = Some((t_curr, i));
            return ControlFlag::Terminate;
        }
        if report(self.progress, *self.steps, t_curr, &self.grid).is_err() {
            *self.stopped = Some(t_curr);
            return ControlFlag::Terminate;
        }
        while self.next < self.grid.samples {
            let t = self.grid.time(self.next);
            if t > t_curr {
                break;
            }
            if t == t_curr {
                self.out.extend_from_slice(y_curr);
            } else {
                match interpolator.interpolate(t) {
                    Ok(y) => self.out.extend_from_slice(&y),
                    Err(_) => return ControlFlag::Terminate,
                }
            }
            self.next += 1;
        }
        ControlFlag::Continue
    }
}

pub(crate) fn check_input(rhs: &dyn OdeRhs, y0: &[f64], grid: &TimeGrid) -> Result<(), SolveError> {
    if y0.len() != rhs.dim() {
        return Err(SolveError::BadInput(format!(
            "initial state has {} components, the system {}",
            y0.len(),
            rhs.dim()
        )));
    }
    if let Some(i) = y0.iter().position(|x| !x.is_finite()) {
        return Err(SolveError::NonFinite {
            t: grid.t_start,
            component: rhs.component_name(i),
        });
    }
    if grid.samples < 2 || !(grid.t_end > grid.t_start) {
        return Err(SolveError::BadInput(format!("bad grid {grid:?}")));
    }
    Ok(())
}

impl Integrator for CrateIntegrator {
    fn name(&self, settings: &SolverSettings) -> String {
        format!("differential-equations {}", settings.method.name())
    }

    fn solve_observed(
        &self,
        rhs: &dyn OdeRhs,
        y0: &[f64],
        grid: &TimeGrid,
        settings: &SolverSettings,
        progress: &dyn Progress,
    ) -> Result<Samples, SolveError> {
        check_input(rhs, y0, grid)?;
        let start = Instant::now();
        let dim = rhs.dim();
        let mut out = Vec::with_capacity(dim * grid.samples);
        out.extend_from_slice(y0);
        let mut non_finite = None;
        let mut steps = 0usize;
        let mut stopped = None;
        let adapter = Adapter { rhs };
        let solout = GridSolout {
            grid: *grid,
            next: 1,
            out: &mut out,
            non_finite: &mut non_finite,
            steps: &mut steps,
            progress,
            stopped: &mut stopped,
        };
        let h_max = if settings.max_step.is_finite() {
            settings.max_step
        } else {
            grid.t_end - grid.t_start
        };
        let problem = IVP::ode(&adapter, grid.t_start, grid.t_end, y0.to_vec());
        macro_rules! run {
            ($m:expr) => {
                problem
                    .solout(solout)
                    .method(
                        $m.rtol(settings.rtol)
                            .atol(settings.atol)
                            .h_max(h_max)
                            .max_steps(settings.max_steps),
                    )
                    .solve()
            };
        }
        let result = match settings.method {
            Method::Dop853 => run!(ExplicitRungeKutta::dop853()),
            Method::Dopri5 => run!(ExplicitRungeKutta::dopri5()),
            Method::Verner65 => run!(ExplicitRungeKutta::rkv656e()),
        };
        let wall_s = start.elapsed().as_secs_f64();
        if let Some((t, i)) = non_finite {
            return Err(SolveError::NonFinite {
                t,
                component: rhs.component_name(i),
            });
        }
        if let Some(t) = stopped {
            return Err(progress.stopped(t));
        }
        let solution = result.map_err(|e| match e {
            differential_equations::error::Error::MaxSteps { t, .. } => SolveError::MaxSteps {
                t,
                steps: settings.max_steps,
            },
            differential_equations::error::Error::StepSize { t, y } => {
                match y.iter().position(|x| !x.is_finite()) {
                    Some(i) => SolveError::NonFinite {
                        t,
                        component: rhs.component_name(i),
                    },
                    None => SolveError::StepSize {
                        t,
                        h_min: control::step_floor(t, grid.t_end - grid.t_start),
                    },
                }
            }
            other => SolveError::Backend(format!("{other:?}")),
        })?;
        Samples::complete(
            grid,
            dim,
            out,
            SolveStats {
                steps: solution.steps.accepted,
                rejected_steps: solution.steps.rejected,
                rhs_evaluations: solution.evals.function,
                jacobian_evaluations: solution.evals.jacobian,
                wall_s,
                path: SolvePath::Whole,
                body: None,
            },
        )
    }
}

//! Step-size control, written once for every Runge-Kutta method and every layout: Hairer's PI
//! controller, his initial-step heuristic, and the walk over the output grid.
//!
//! The methods and layouts differ in how they form their stages and reduce the error over their
//! components (one run in padded `[f64; 8]` chunks for `super::dopri5` and `super::dop853`,
//! eight runs in lanes for [`super::ensemble`]); what follows from the error norm, and which grid
//! times a step covers, is decided here, the same way for all of them. The two single-run methods
//! also share their step loop's bookkeeping (`Stepper`: the checks before an attempt, the
//! verdict on its error, what an accepted or rejected step does to the time and step size).

use super::kernels::{Chunk, flat};
use super::{OdeRhs, Samples, SolveError, SolveStats, SolverSettings, TimeGrid};
use crate::progress::Progress;
use std::time::Instant;

/// Hairer's PI step-size controller (`dopri5.f`, `dop853.f`): after a step of size `h` with error
/// norm `err`, the next step is `h / fac` with
///
/// ```text
/// fac = clamp(err^expo1 / facold^beta / safe, facc2, facc1),   expo1 = 1/q - 0.75 beta
/// ```
///
/// where `facold` is the error norm of the last accepted step (at least 1e-4). A rejected step is
/// retried with `h / min(facc1, err^expo1 / safe)`. The callers compute the two powers themselves
/// ([`PiController::powers`], or in the ensemble all lanes at once), since how they are computed
/// is part of each layout's speed; what is done with them is here.
///
/// ```
/// use undulate_core::solver::control::PiController;
/// let c = PiController::DOPRI5;
/// let (fac11, _) = c.powers(1.0);
/// // An error exactly at the tolerance shrinks the step by the safety factor (and facold).
/// let h = c.proposal(1.0, fac11, c.initial_facold_beta());
/// assert!(h > 0.2 && h < 10.0);
/// // A huge error shrinks by at most facc1 = 5.
/// assert_eq!(c.after_rejection(1.0, c.powers(1e12).0), 0.2);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PiController {
    /// The exponent of `facold` (the "I" part): 0.04 in `dopri5.f`, 0 in `dop853.f`.
    pub beta: f64,
    /// The exponent of the current error.
    pub expo1: f64,
    /// Safety factor.
    pub safe: f64,
    /// The largest factor a step may shrink by.
    pub facc1: f64,
    /// The inverse of the largest factor a step may grow by.
    pub facc2: f64,
}

impl PiController {
    /// `dopri5.f`'s defaults: beta 0.04, safety 0.9, factors 0.2 .. 10.
    pub const DOPRI5: PiController = PiController {
        beta: super::dopri5_tableau::BETA,
        expo1: super::dopri5_tableau::EXPO1,
        safe: super::dopri5_tableau::SAFE,
        facc1: super::dopri5_tableau::FACC1,
        facc2: super::dopri5_tableau::FACC2,
    };
    /// `dop853.f`'s defaults: beta 0, safety 0.9, factors 0.333 .. 6.
    pub const DOP853: PiController = PiController {
        beta: 0.0,
        expo1: 1.0 / 8.0,
        safe: 0.9,
        facc1: 1.0 / 0.333,
        facc2: 1.0 / 6.0,
    };

    /// `facold^beta` before the first step (`facold = 1e-4`).
    pub fn initial_facold_beta(&self) -> f64 {
        if self.beta == 0.0 {
            1.0
        } else {
            1e-4f64.powf(self.beta)
        }
    }

    /// `err^expo1`, and `max(err, 1e-4)^beta` (the next `facold^beta` if the step is accepted).
    ///
    /// With `beta = 0` the first is `err^(1/8)`, taken as three square roots (correctly rounded on
    /// every machine, so as reproducible as `powf` and cheaper), and the second is 1.
    #[inline]
    pub fn powers(&self, err: f64) -> (f64, f64) {
        if self.beta == 0.0 && self.expo1 == 0.125 {
            (err.sqrt().sqrt().sqrt(), 1.0)
        } else if self.beta == 0.0 {
            (err.powf(self.expo1), 1.0)
        } else {
            (err.powf(self.expo1), err.max(1e-4).powf(self.beta))
        }
    }

    /// The step after a step of size `h` whose error gave `fac11 = err^expo1`, with `facold_beta`
    /// from the last accepted step: what an accepted step proposes next.
    #[inline]
    pub fn proposal(&self, h: f64, fac11: f64, facold_beta: f64) -> f64 {
        h / (fac11 / facold_beta / self.safe).clamp(self.facc2, self.facc1)
    }

    /// The step to retry with after a rejected step of size `h` (`fac11 = err^expo1`).
    #[inline]
    pub fn after_rejection(&self, h: f64, fac11: f64) -> f64 {
        h / self.facc1.min(fac11 / self.safe)
    }
}

/// How the initial-step heuristic normalises its norms.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NormKind {
    /// Root of the sum of squares, as `dopri5.f` and `dop853.f`'s `hinit`.
    Sum,
    /// Root of the mean square over the components (as SciPy's `select_initial_step`), used by
    /// the ensemble.
    Mean,
}

/// The smallest step a single-run method takes at time `t` of a run spanning `span`: ten
/// units in the last place of the larger of `|t|` and the span. Below it the step no longer
/// moves `t` on the run's scale (near `t = 0` it could shrink through the subnormals for
/// millions of steps), so the solve stops with [`super::SolveError::StepSize`].
pub fn step_floor(t: f64, span: f64) -> f64 {
    10.0 * f64::EPSILON * t.abs().max(span.abs())
}

/// Hairer's initial step heuristic (`hinit`) for a method of order `order`.
///
/// The caller has reduced, over its own layout, `dnf = sum (f0_i / sk_i)^2` and
/// `dny = sum (y0_i / sk_i)^2` with `sk_i = atol + rtol |y0_i|`, over `dim` components;
/// `second(h)` takes the explicit Euler step `y1 = y0 + h f0`, evaluates `f1 = f(y1)` and returns
/// `sum ((f1_i - f0_i) / sk_i)^2`. The result is at most `hmax`.
///
/// Always inlined: `second` evaluates a vector right-hand side in the ensemble, and a closure is
/// compiled with the instruction set of the function it ends up in.
#[inline(always)]
pub fn hinit(
    order: f64,
    norm: NormKind,
    dim: usize,
    dnf: f64,
    dny: f64,
    hmax: f64,
    second: impl FnOnce(f64) -> f64,
) -> f64 {
    let mut h = if dnf <= 1e-10 || dny <= 1e-10 {
        1e-6
    } else {
        (dny / dnf).sqrt() * 0.01
    };
    h = h.min(hmax);
    let der2 = second(h);
    let der12 = match norm {
        NormKind::Sum => (der2.sqrt() / h).abs().max(dnf.sqrt()),
        NormKind::Mean => (der2.sqrt() / h / (dim as f64).sqrt()).max((dnf / dim as f64).sqrt()),
    };
    let h1 = if der12 <= 1e-15 {
        (1e-6f64).max(h.abs() * 1e-3)
    } else {
        (0.01 / der12).powf(1.0 / order)
    };
    (100.0 * h.abs()).min(h1).min(hmax)
}

/// The output grid as an integrator walks it: the next sample to write and its time (infinite
/// past the last), so that "does this step cover a sample" is one comparison.
#[derive(Debug, Clone, Copy, Default)]
pub struct GridCursor {
    /// The next sample's index.
    pub index: usize,
    /// Its time, infinite past the grid's end.
    pub time: f64,
}

impl GridCursor {
    /// At sample `index` of `grid`.
    #[inline]
    pub fn at(grid: &TimeGrid, index: usize) -> Self {
        GridCursor {
            index,
            time: if index < grid.samples {
                grid.time(index)
            } else {
                f64::INFINITY
            },
        }
    }
    /// On to the next sample.
    #[inline]
    pub fn advance(&mut self, grid: &TimeGrid) {
        *self = GridCursor::at(grid, self.index + 1);
    }
}

/// [`hinit`] for one run in plain slices (`dopri5.f`'s sums): `f0 = f(x, y)`; `y1` and `f1` are
/// scratch.
#[allow(clippy::too_many_arguments)]
pub(super) fn initial_step(
    order: f64,
    rhs: &dyn OdeRhs,
    x: f64,
    y: &[f64],
    f0: &[f64],
    settings: &SolverSettings,
    hmax: f64,
    y1: &mut [f64],
    f1: &mut [f64],
) -> f64 {
    let n = y.len();
    let sk = |i: usize| settings.atol + settings.rtol * y[i].abs();
    let mut dnf = 0.0;
    let mut dny = 0.0;
    for i in 0..n {
        dnf += (f0[i] / sk(i)).powi(2);
        dny += (y[i] / sk(i)).powi(2);
    }
    hinit(order, NormKind::Sum, n, dnf, dny, hmax, |h| {
        for i in 0..n {
            y1[i] = y[i] + h * f0[i];
        }
        rhs.rhs(x + h, y1, f1);
        let mut der2 = 0.0;
        for i in 0..n {
            der2 += ((f1[i] - f0[i]) / sk(i)).powi(2);
        }
        der2
    })
}

/// What the controller makes of an attempt's error norm ([`Stepper::judge`]).
#[derive(Debug, Clone, Copy)]
pub(super) enum Verdict {
    /// `err <= 1`: the step proposed next, and `facold^beta` to keep if the step is kept.
    Accept { hnew: f64, facold_beta: f64 },
    /// `err > 1`: `err^expo1`, from which [`Stepper::rejected`] shrinks the step.
    Reject { fac11: f64 },
}

/// The step loop of one run as DOPRI5 and DOP853 share it: the time and step size, the
/// controller and its memory, the step budget and the next grid sample. Each method's loop reads
///
/// ```text
/// begin (progress, budget, step floor) -> its aim (kinks) -> aim_at_end -> its attempt (stages)
///   -> its error norm -> check_trial -> judge -> accepted .. its samples .. next_step
///                                              | rejected .. retry
/// ```
///
/// and only the stages, the error norm, the dense output and the kink handling are its own.
/// It holds only plain values and is used only by inlined methods, so that it stays in
/// registers: the buffers, whose addresses reach out-of-line calls, are the method's own.
pub(super) struct Stepper<'g> {
    /// Start of the current step.
    pub x: f64,
    /// The step being attempted (or proposed).
    pub h: f64,
    /// The largest step.
    pub hmax: f64,
    pub control: PiController,
    /// `facold^beta` of the last accepted step, computed once per accepted step rather than for
    /// every attempt.
    pub facold_beta: f64,
    /// Whether the last attempt was rejected (the next accepted step may then not grow).
    pub reject: bool,
    /// Whether the current attempt ends the run.
    pub last: bool,
    /// Attempts so far.
    pub nstep: usize,
    pub stats: SolveStats,
    /// The next sample to write.
    pub next: GridCursor,
    pub grid: &'g TimeGrid,
    max_steps: usize,
}

impl<'g> Stepper<'g> {
    /// At the grid's start; `h` is the caller's to set (its initial step).
    #[inline(always)]
    pub(super) fn new(
        control: PiController,
        grid: &'g TimeGrid,
        settings: &SolverSettings,
    ) -> Self {
        let x = grid.t_start;
        let hmax = if settings.max_step.is_finite() {
            settings.max_step
        } else {
            grid.t_end - x
        };
        Stepper {
            x,
            h: 0.0,
            hmax,
            control,
            facold_beta: control.initial_facold_beta(),
            reject: false,
            last: false,
            nstep: 0,
            stats: SolveStats::default(),
            next: GridCursor::at(grid, 1),
            grid,
            max_steps: settings.max_steps,
        }
    }

    /// Before an attempt: reports progress (the observer may stop the run), and stops at the step
    /// budget or where the step no longer moves the time ([`step_floor`]).
    #[inline(always)]
    pub(super) fn begin(&self, progress: &dyn Progress) -> Result<(), SolveError> {
        super::report(progress, self.nstep, self.x, self.grid)?;
        if self.nstep >= self.max_steps {
            return Err(SolveError::MaxSteps {
                t: self.x,
                steps: self.nstep,
            });
        }
        let h_min = step_floor(self.x, self.grid.t_end - self.grid.t_start);
        if self.h.abs() <= h_min {
            return Err(SolveError::StepSize { t: self.x, h_min });
        }
        Ok(())
    }

    /// Counts the attempt; with `stretch`, a step that would leave a sliver before the grid's
    /// end (within 1%) ends there instead, as the run's last.
    #[inline(always)]
    pub(super) fn aim_at_end(&mut self, stretch: bool) {
        if stretch && (self.x + 1.01 * self.h - self.grid.t_end) > 0.0 {
            self.h = self.grid.t_end - self.x;
            self.last = true;
        }
        self.nstep += 1;
    }

    /// A non-finite trial state `ynew` (its first `n` values, in chunks) stops the run with its
    /// time and component; a non-finite norm from finite states (an overflow) is rejected by the
    /// controller like any large error.
    #[inline(always)]
    pub(super) fn check_trial(
        &self,
        err: f64,
        rhs: &dyn OdeRhs,
        ynew: &[Chunk],
        n: usize,
    ) -> Result<(), SolveError> {
        if !err.is_finite()
            && let Some(i) = flat(ynew, n).iter().position(|v| !v.is_finite())
        {
            return Err(SolveError::NonFinite {
                t: self.x + self.h,
                component: rhs.component_name(i),
            });
        }
        Ok(())
    }

    /// The controller's verdict on the attempt's error norm.
    #[inline(always)]
    pub(super) fn judge(&self, err: f64) -> Verdict {
        // The powers in each branch, so that a rejection computes only the one it needs.
        if err <= 1.0 {
            let (fac11, facold_beta) = self.control.powers(err);
            let hnew = self.control.proposal(self.h, fac11, self.facold_beta);
            Verdict::Accept { hnew, facold_beta }
        } else {
            Verdict::Reject {
                fac11: self.control.powers(err).0,
            }
        }
    }

    /// The step is kept: the controller remembers its error.
    #[inline(always)]
    pub(super) fn accepted(&mut self, facold_beta: f64) {
        self.facold_beta = facold_beta;
        self.stats.steps += 1;
    }

    /// `hnew` at most the largest step.
    #[inline(always)]
    pub(super) fn capped(&self, hnew: f64) -> f64 {
        if hnew.abs() > self.hmax {
            self.hmax
        } else {
            hnew
        }
    }

    /// Hairer's rule after a rejection: the accepted step that follows one proposes no growth.
    #[inline(always)]
    pub(super) fn no_growth_after_rejection(&self, hnew: f64) -> f64 {
        if self.reject {
            hnew.abs().min(self.h.abs())
        } else {
            hnew
        }
    }

    /// After an accepted step (with `x` moved to its end): on with step `hnew`. Whether the run
    /// is done.
    #[inline(always)]
    pub(super) fn next_step(&mut self, hnew: f64) -> bool {
        self.reject = false;
        self.h = hnew;
        self.last
    }

    /// The step is rejected: the step to retry with (which the caller may cut further, then
    /// [`Stepper::retry`]). A rejection before the first accepted step is not counted, as in
    /// Hairer's codes.
    #[inline(always)]
    pub(super) fn rejected(&mut self, fac11: f64) -> f64 {
        let hnew = self.control.after_rejection(self.h, fac11);
        self.reject = true;
        if self.stats.steps >= 1 {
            self.stats.rejected_steps += 1;
        }
        self.last = false;
        hnew
    }

    /// Retry from the same start with step `h`.
    #[inline(always)]
    pub(super) fn retry(&mut self, h: f64) {
        self.h = h;
    }

    /// The samples of the finished run of dimension `dim`: its rows `out`, started at `started`.
    #[inline(always)]
    pub(super) fn finish(
        mut self,
        out: Vec<f64>,
        started: Instant,
        dim: usize,
    ) -> Result<Samples, SolveError> {
        self.stats.wall_s = started.elapsed().as_secs_f64();
        Samples::complete(self.grid, dim, out, self.stats)
    }
}

/// The output rows of a run at the grid's start: `y0` written, room for the rest.
pub(super) fn first_row(y0: &[f64], grid: &TimeGrid) -> Vec<f64> {
    let mut out = super::output_buffer(y0.len() * grid.samples);
    out.extend_from_slice(y0);
    out
}

/// A non-finite value in an accepted state `y` at time `t` stops the run, naming its component.
#[inline(always)]
pub(super) fn finite(rhs: &dyn OdeRhs, t: f64, y: &[f64]) -> Result<(), SolveError> {
    if let Some(i) = y.iter().position(|v| !v.is_finite()) {
        return Err(SolveError::NonFinite {
            t,
            component: rhs.component_name(i),
        });
    }
    Ok(())
}

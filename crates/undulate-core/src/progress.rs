//! Progress of long work, reported to whoever watches it, who may also stop it.
//!
//! The libraries never draw a progress bar or print: a solve, a sweep, a fit or a video reports to
//! a [`Progress`] it is handed, and the front end decides what to show (the command line draws
//! one bar style, Python calls a callable or draws a bar, the server streams the numbers to the
//! page). The same observer can stop the work: a page whose model changed again, a request past
//! its time budget, Ctrl-C. Stopped work ends with its own error (for a solve,
//! [`crate::solver::SolveError::Stopped`]), never with a half result.
//!
//! ```
//! use std::ops::ControlFlow;
//! use std::sync::atomic::{AtomicUsize, Ordering};
//! use undulate_core::progress::{Phase, Progress};
//! use undulate_core::{model::Model, simulate_observed};
//!
//! /// Counts the reports and stops the solve past t = 50.
//! struct StopAt50(AtomicUsize);
//! impl Progress for StopAt50 {
//!     fn update(&self, phase: Phase, done: f64, _total: f64) -> ControlFlow<()> {
//!         self.0.fetch_add(1, Ordering::Relaxed);
//!         if phase == Phase::Solve && done > 50.0 { ControlFlow::Break(()) } else { ControlFlow::Continue(()) }
//!     }
//! }
//! let mut model = Model::paper();
//! model.simulation.t_end = 200.0;
//! model.simulation.samples = 2001;
//! let watch = StopAt50(AtomicUsize::new(0));
//! assert!(simulate_observed(&model, &watch).is_err());
//! assert!(watch.0.load(Ordering::Relaxed) > 1);
//! ```

use crate::ode::SolveError;
use std::ops::ControlFlow;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// What the work is counting when it reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Phase {
    /// Model time integrated (`done` from 0 to `t_end - t_start`).
    Solve,
    /// Runs of a sweep finished.
    Runs,
    /// Generations of a fit finished.
    Generations,
    /// Video frames drawn.
    Frames,
    /// Model time integrated by a Lyapunov estimate (the state with its tangent vectors, its
    /// transient included).
    Lyapunov,
}

impl Phase {
    /// The phase's name, as the server streams it and Python's callables receive it.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Solve => "solve",
            Phase::Runs => "runs",
            Phase::Generations => "generations",
            Phase::Frames => "frames",
            Phase::Lyapunov => "lyapunov",
        }
    }

    /// The unit a bar shows for it.
    pub fn unit(self) -> &'static str {
        match self {
            Phase::Solve => "time units",
            Phase::Runs => "runs",
            Phase::Generations => "generations",
            Phase::Frames => "frames",
            Phase::Lyapunov => "time units",
        }
    }
}

/// An observer of long work. `update` is called from the thread doing the work (from several at
/// once in a parallel sweep, hence `Sync`), a few times a second at most per thread for a solve
/// (every 64 steps), once per run, generation or frame otherwise. Returning
/// [`ControlFlow::Break`] stops the work at the next such point.
pub trait Progress: Sync {
    /// `done` of `total` units of `phase` are finished.
    fn update(&self, phase: Phase, done: f64, total: f64) -> ControlFlow<()>;

    /// The error a solve stopped by this observer at model time `t` ends with: by default
    /// [`SolveError::Stopped`]; an observer with a named time budget says which
    /// ([`Cancel::with_named_budget`]).
    fn stopped(&self, t: f64) -> SolveError {
        SolveError::Stopped { t }
    }
}

/// Watches nothing and never stops anything.
#[derive(Debug, Clone, Copy, Default)]
pub struct Silent;

impl Progress for Silent {
    #[inline]
    fn update(&self, _: Phase, _: f64, _: f64) -> ControlFlow<()> {
        ControlFlow::Continue(())
    }
}

/// Stops work when asked to ([`Cancel::cancel`], from any thread) or when its time budget is
/// spent, and passes every report on to an inner observer.
pub struct Cancel<'a> {
    inner: &'a dyn Progress,
    cancelled: AtomicBool,
    deadline: Option<Instant>,
    budget: Option<Duration>,
    /// The model key or setting the budget comes from, named in the error.
    budget_key: Option<&'static str>,
}

impl<'a> Cancel<'a> {
    /// Reports go to `inner`; no budget.
    pub fn new(inner: &'a dyn Progress) -> Self {
        Cancel {
            inner,
            cancelled: AtomicBool::new(false),
            deadline: None,
            budget: None,
            budget_key: None,
        }
    }

    /// Also stops the work once `budget` has passed from now.
    pub fn with_budget(mut self, budget: Duration) -> Self {
        // A budget too long to add to now is no budget.
        self.deadline = Instant::now().checked_add(budget);
        self.budget = Some(budget);
        self
    }

    /// Also stops the work once `budget` has passed from now, and ends a stopped solve with
    /// [`SolveError::WallTime`] naming `key` (the setting a user raises to allow more).
    pub fn with_named_budget(mut self, budget: Duration, key: &'static str) -> Self {
        self = self.with_budget(budget);
        self.budget_key = Some(key);
        self
    }

    /// Reports go to `inner`, under the wall-time budget of `model`'s `solver.max_wall_seconds`
    /// from now: what every run of a model is given.
    pub fn for_model(model: &crate::Model, inner: &'a dyn Progress) -> Self {
        Cancel::new(inner).with_named_budget(model.solver.wall_budget(), "solver.max_wall_seconds")
    }

    /// Asks the work to stop at its next report.
    pub fn cancel(&self) {
        self.cancelled.store(true, Ordering::Relaxed);
    }

    /// Whether the work was asked to stop or ran past the budget.
    pub fn is_cancelled(&self) -> bool {
        self.cancelled.load(Ordering::Relaxed)
    }

    /// The time budget, if any.
    pub fn budget(&self) -> Option<Duration> {
        self.budget
    }

    /// Whether the budget (if any) is spent.
    pub fn past_budget(&self) -> bool {
        self.deadline.is_some_and(|d| Instant::now() >= d)
    }
}

impl Progress for Cancel<'_> {
    fn update(&self, phase: Phase, done: f64, total: f64) -> ControlFlow<()> {
        if self.past_budget() {
            self.cancel();
        }
        if self.is_cancelled() {
            return ControlFlow::Break(());
        }
        self.inner.update(phase, done, total)
    }

    fn stopped(&self, t: f64) -> SolveError {
        match (self.budget_key, self.budget) {
            (Some(key), Some(budget)) if self.past_budget() => SolveError::WallTime {
                t,
                seconds: budget.as_secs_f64(),
                key: key.to_string(),
            },
            _ => self.inner.stopped(t),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cancel_stops_and_forwards() {
        struct Count(std::sync::atomic::AtomicUsize);
        impl Progress for Count {
            fn update(&self, _: Phase, _: f64, _: f64) -> ControlFlow<()> {
                self.0.fetch_add(1, Ordering::Relaxed);
                ControlFlow::Continue(())
            }
        }
        let count = Count(Default::default());
        let c = Cancel::new(&count);
        assert!(c.update(Phase::Runs, 1.0, 2.0).is_continue());
        c.cancel();
        assert!(c.update(Phase::Runs, 2.0, 2.0).is_break());
        assert_eq!(count.0.load(Ordering::Relaxed), 1);
        let spent = Cancel::new(&Silent).with_budget(Duration::ZERO);
        assert!(spent.update(Phase::Solve, 0.0, 1.0).is_break());
        assert!(spent.is_cancelled());
        assert_eq!(spent.stopped(1.0), SolveError::Stopped { t: 1.0 });
        let named =
            Cancel::new(&Silent).with_named_budget(Duration::ZERO, "solver.max_wall_seconds");
        assert!(named.update(Phase::Solve, 0.0, 1.0).is_break());
        let e = named.stopped(2.5).to_string();
        assert!(
            e.contains("solver.max_wall_seconds") && e.contains("t = 2.5"),
            "{e}"
        );
    }
}

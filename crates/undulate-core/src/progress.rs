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
}

impl Phase {
    /// The phase's name, as the server streams it and Python's callables receive it.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Solve => "solve",
            Phase::Runs => "runs",
            Phase::Generations => "generations",
            Phase::Frames => "frames",
        }
    }

    /// The unit a bar shows for it.
    pub fn unit(self) -> &'static str {
        match self {
            Phase::Solve => "time units",
            Phase::Runs => "runs",
            Phase::Generations => "generations",
            Phase::Frames => "frames",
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
}

impl<'a> Cancel<'a> {
    /// Reports go to `inner`; no budget.
    pub fn new(inner: &'a dyn Progress) -> Self {
        Cancel {
            inner,
            cancelled: AtomicBool::new(false),
            deadline: None,
            budget: None,
        }
    }

    /// Also stops the work once `budget` has passed from now.
    pub fn with_budget(mut self, budget: Duration) -> Self {
        self.deadline = Some(Instant::now() + budget);
        self.budget = Some(budget);
        self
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
    }
}

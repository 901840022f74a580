//! What an ODE system is ([`OdeRhs`], and [`PiecewiseSmooth`] for one with kinks) and how a solve
//! of it can fail ([`SolveError`]): the terms the network's system, the integrators and the
//! progress observers share, below all three.

/// A first-order system `dy/dt = f(t, y)`.
pub trait OdeRhs {
    /// Number of state components.
    fn dim(&self) -> usize;
    /// Writes `f(t, y)` into `dy` (same length as `y`).
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]);
    /// A readable name for component `i`, used in error messages.
    fn component_name(&self, i: usize) -> String {
        format!("y[{i}]")
    }
    /// The system's kinks, for integrators that step on them ([`PiecewiseSmooth`]); `None` (the
    /// default) for a smooth system.
    fn piecewise(&self) -> Option<&dyn PiecewiseSmooth> {
        None
    }
}

/// A system whose right-hand side is only piecewise smooth, with the kinks described by affine
/// *switching functions* `g_j(y)`: a rectifier switching on or off, a corner of a
/// piecewise-linear nonlinearity. The native integrators use them to end a step on a kink (DOP853)
/// or to integrate one smooth *mode* at a time and switch mode on the kinks (DOPRI5); other
/// integrators ignore them. A system offers it through [`OdeRhs::piecewise`].
pub trait PiecewiseSmooth: OdeRhs {
    /// Number of switching functions.
    fn switching_count(&self) -> usize;
    /// Writes the `switching_count()` switching functions at `y` into `g`.
    fn switching(&self, y: &[f64], g: &mut [f64]);
    /// Number of coefficients that describe one mode: the smooth vector field the system has
    /// wherever every switching function keeps a given sign (a rectifier fixed on or off, a
    /// piecewise-linear neuron fixed on one segment). 0 (the default) if the system offers no
    /// modes; the native DOPRI5 then steps it as a smooth system.
    fn mode_len(&self) -> usize {
        0
    }
    /// Writes into `coef` (`mode_len()` values) the mode in which switching function `j` is
    /// positive exactly where `positive[j]`.
    fn mode_coefficients(&self, _positive: &[bool], _coef: &mut [f64]) {}
    /// `f(t, y)` of the mode `coef`. Equal to [`OdeRhs::rhs`] wherever the switching functions
    /// have the mode's signs, and smooth across them.
    fn rhs_mode(&self, t: f64, y: &[f64], _coef: &[f64], dy: &mut [f64]) {
        self.rhs(t, y, dy)
    }
    /// For each switching function, the size of its kink: how much the derivative of the
    /// right-hand side jumps per unit of the switching function, and the component whose rate
    /// has the kink. The integrator uses them to bound the error of switching mode a hair early
    /// or late.
    fn kink_sizes(&self, _size: &mut [f64], _component: &mut [usize]) {}
}

/// Why a solve failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolveError {
    /// The state stopped being finite.
    #[error("the state became non-finite at t = {t} (first in {component})")]
    NonFinite {
        /// End of the step where it appeared.
        t: f64,
        /// Name of the first non-finite component.
        component: String,
    },
    /// The step budget ran out.
    #[error(
        "the step count budget of {steps} steps was exceeded at t = {t} (raise solver.max_steps or loosen the tolerances)"
    )]
    MaxSteps {
        /// Time reached.
        t: f64,
        /// Steps taken.
        steps: usize,
    },
    /// The step size fell below what double precision resolves on the run's span.
    #[error(
        "the step size fell below {h_min:e} at t = {t}, the tolerances cannot be met (loosen solver.rtol and solver.atol; a system this stiff is beyond an explicit method)"
    )]
    StepSize {
        /// Time reached.
        t: f64,
        /// The smallest step allowed there ([`crate::solver::control::step_floor`] for the single-run methods).
        h_min: f64,
    },
    /// The initial state has the wrong length or is not finite, or the grid is bad.
    #[error("bad input: {0}")]
    BadInput(String),
    /// Anything else the backend reports.
    #[error("solver failed: {0}")]
    Backend(String),
    /// The run passed its wall-time budget (`key`: the setting that gives it, e.g.
    /// `solver.max_wall_seconds`).
    #[error(
        "the run passed its wall-time budget of {seconds} s at t = {t} (raise {key}, shorten the run or loosen the tolerances)"
    )]
    WallTime {
        /// Time reached.
        t: f64,
        /// The budget in seconds.
        seconds: f64,
        /// The setting that gives the budget.
        key: String,
    },
    /// The solve's observer ([`crate::progress::Progress`]) stopped it: cancelled, or past its time budget.
    #[error("stopped at t = {t} (cancelled, or past its time budget)")]
    Stopped {
        /// Time reached.
        t: f64,
    },
}

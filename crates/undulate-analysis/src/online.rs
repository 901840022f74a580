//! Firings found in the integrator's own steps: the online half of the wave metrics.
//!
//! The sampled path ([`WaveMetrics::from_run`]) finds each neuron's firings in its samples: an
//! upward crossing of the threshold between two samples, refined on the cubic Hermite
//! interpolant of the two samples and the exact slopes there. [`OnlineFirings`] runs the same
//! detector on the *steps* of the integrator instead: it is fed every accepted step (its two
//! ends, the potential and its time derivative at both, which a Runge-Kutta method with FSAL has
//! at hand: DOPRI5's first and last stages), applies the same hysteresis rule to the step ends,
//! and refines a crossing inside a step on the step's own cubic Hermite interpolant
//! ([`hermite_crossing`], the one refinement both paths share). Nothing is sampled for it, and
//! the crossing is located on the solution's own continuous extension rather than on an
//! interpolant of samples half a time unit apart.
//!
//! Periods, jitters, firing ratios, phase lags, antiphase and locking follow from the firing
//! times alone, in [`WaveMetrics::from_firings_on`], the computation shared with the sampled
//! path. The bending metrics need the waveform of the drive `relu(v_V) - relu(v_D)` (its
//! harmonic content over whole cycles of the head's period, which is only known once the run is
//! over, or its filtered extremes when the chain does not lock), so they still read the
//! membrane potentials on the metrics grid; an online caller samples only those (half the state:
//! [`undulate_core::solver::ensemble::EnsembleSolver::solve_stream_observed`] with width `n`).
//!
//! ## Agreement with the sampled path
//! Both detectors apply the hysteresis rule to points of the same trajectory (step ends here,
//! samples there) and refine on a cubic through exact slopes, so they find the same firings;
//! the times differ by the two interpolants' errors: the sampled cubic spans 0.5 time units (the
//! sweeps' metrics grid), the step's about 0.2, against a firing's upstroke of a few time units.
//! How close the two paths are is asserted by `tests/online_metrics.rs` (and `undulate-sweep`'s
//! `tests/online_rows.rs`), within the sweep-against-`analyze` test's tolerances; the figures
//! measured are in `docs/perf/2026-12-18-online-metrics.md`.
//!
//! ```
//! use undulate_analysis::online::OnlineFirings;
//! use undulate_analysis::wave::WaveOptions;
//! // x(t) = sin(t), stepped by 0.3: upward zero crossings at 2 pi k.
//! let mut f = OnlineFirings::new(1, &WaveOptions::default(), 1.0);
//! let (mut t, h) = (0.0f64, 0.3);
//! while t < 20.0 {
//!     f.step_neuron(0, t, t + h, t.sin(), (t + h).sin(), t.cos(), (t + h).cos());
//!     t += h;
//! }
//! let c = &f.firings()[0];
//! assert_eq!(c.len(), 3);
//! assert!((c[0] - std::f64::consts::TAU).abs() < 1e-3);
//! ```
//!
//! [`WaveMetrics::from_run`]: crate::wave::WaveMetrics::from_run
//! [`WaveMetrics::from_firings_on`]: crate::wave::WaveMetrics::from_firings_on

use crate::wave::{WaveOptions, hermite_crossing};
use undulate_core::solver::ensemble::LaneStep;

/// The firing detector of [`crate::wave::crossings`] for every neuron of a run, fed one step at a
/// time. Reusable: [`OnlineFirings::restart`] keeps its buffers for the next run.
#[derive(Debug, Clone, Default)]
pub struct OnlineFirings {
    threshold: f64,
    low: f64,
    t_min: f64,
    armed: Vec<bool>,
    times: Vec<Vec<f64>>,
}

impl OnlineFirings {
    /// A detector for `neurons` neurons with the options' threshold and hysteresis, counting
    /// firings at `t >= t_min` (the window's start: [`WaveOptions::window_start`]).
    pub fn new(neurons: usize, opts: &WaveOptions, t_min: f64) -> Self {
        let mut f = OnlineFirings::default();
        f.restart(neurons, opts, t_min);
        f
    }

    /// Starts a new run, keeping the buffers.
    pub fn restart(&mut self, neurons: usize, opts: &WaveOptions, t_min: f64) {
        self.threshold = opts.threshold;
        self.low = opts.threshold - opts.hysteresis.abs();
        self.t_min = t_min;
        self.armed.clear();
        self.armed.resize(neurons, false);
        self.times.truncate(neurons);
        for t in &mut self.times {
            t.clear();
        }
        self.times.resize_with(neurons, Vec::new);
    }

    /// One step of neuron `k` from `t0` to `t1`: its potential `x0`, `x1` and its time
    /// derivative `m0`, `m1` at the two ends. The rule of [`crate::wave::crossings`] with the
    /// step's start as the sample: a non-finite `x0` disarms, `x0` below `threshold -
    /// hysteresis` arms, and an armed `x0 < threshold <= x1` is a firing, refined on the step's
    /// cubic Hermite interpolant and counted from `t_min` on.
    #[inline]
    pub fn step_neuron(&mut self, k: usize, t0: f64, t1: f64, x0: f64, x1: f64, m0: f64, m1: f64) {
        let thr = self.threshold;
        let armed = &mut self.armed[k];
        if !x0.is_finite() {
            *armed = false;
            return;
        }
        if x0 < self.low {
            *armed = true;
        }
        if *armed && x0 < thr && x1 >= thr && x1.is_finite() {
            *armed = false;
            if t1 >= self.t_min {
                let tc = hermite_crossing(t0, t1 - t0, x0, x1, m0, m1, thr);
                if tc >= self.t_min {
                    self.times[k].push(tc);
                }
            }
        }
    }

    /// One accepted step of the ensemble integrator: every neuron `k` (state component `k` is
    /// its potential, the network's split layout).
    #[inline]
    pub fn observe(&mut self, s: &LaneStep<'_>) {
        for k in 0..self.armed.len() {
            self.step_neuron(k, s.t0, s.t1, s.y0(k), s.y1(k), s.f0(k), s.f1(k));
        }
    }

    /// Each neuron's firing times so far, sorted.
    pub fn firings(&self) -> &[Vec<f64>] {
        &self.times
    }

    /// The firing times, handed over (the detector is empty afterwards).
    pub fn take_firings(&mut self) -> Vec<Vec<f64>> {
        std::mem::take(&mut self.times)
    }
}

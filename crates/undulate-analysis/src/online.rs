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
//! [`undulate_core::solver::ensemble::EnsembleSolver::solve_stream`] with `Layout::Columns { width: n }`).
//!
//! ## Agreement with the sampled path
//! Both detectors apply the hysteresis rule to points of the same trajectory (step ends here,
//! samples there) and refine on a cubic through exact slopes, so they find the same firings;
//! the times differ by the two interpolants' errors: the sampled cubic spans 0.5 time units (the
//! sweeps' metrics grid), the step's about 0.2, against a firing's upstroke of a few time units.
//! How close the two paths are is asserted by `tests/it/online_metrics.rs` (and `undulate-sweep`'s
//! `tests/it/online_rows.rs`), within the sweep-against-`analyze` test's tolerances; the figures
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
use undulate_core::isa::Isa;
use undulate_core::solver::ensemble::{LANES, LaneStep, StepLanes};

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
    #[allow(
        clippy::too_many_arguments,
        reason = "one step's ends: times, values and slopes"
    )]
    pub fn step_neuron(&mut self, k: usize, t0: f64, t1: f64, x0: f64, x1: f64, m0: f64, m1: f64) {
        let armed = u32::from(self.armed[k]);
        let (finite, low, cross) = Levels::of(self.threshold, self.low).bits(x0, x1);
        let (armed, fired) = hysteresis(armed, 1, finite, low, cross);
        self.armed[k] = armed != 0;
        if fired != 0 {
            record(
                &mut self.times[k],
                self.t_min,
                self.threshold,
                t0,
                t1,
                x0,
                x1,
                m0,
                m1,
            );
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

/// The detector's levels: the threshold and the re-arming level below it.
#[derive(Debug, Clone, Copy)]
struct Levels {
    threshold: f64,
    low: f64,
}

impl Levels {
    fn of(threshold: f64, low: f64) -> Self {
        Levels { threshold, low }
    }

    /// For one step `x0 -> x1`: whether `x0` is finite, whether it is below the re-arming level,
    /// and whether the step crosses the threshold upwards (`x0 < threshold <= x1`, `x1` finite),
    /// as bits (1 or 0).
    #[inline(always)]
    fn bits(self, x0: f64, x1: f64) -> (u32, u32, u32) {
        (
            u32::from(x0.is_finite()),
            u32::from(x0 < self.low),
            u32::from(x0 < self.threshold && x1 >= self.threshold && x1.is_finite()),
        )
    }
}

/// The hysteresis rule of [`crate::wave::crossings`] on bit masks, one bit per run (lane): for
/// the runs in `active`, a non-finite start (`finite` clear) disarms, a start below the
/// re-arming level (`low`) arms, and an armed upward crossing (`cross`) fires and disarms.
/// Returns the new armed mask and the runs that fired. The scalar detector calls it with one
/// bit, the lane detector with eight: the same rule for both.
#[inline(always)]
fn hysteresis(armed: u32, active: u32, finite: u32, low: u32, cross: u32) -> (u32, u32) {
    let ok = active & finite;
    let armed = (armed & !(active & !finite)) | (ok & low);
    let fired = armed & ok & cross;
    (armed & !fired, fired)
}

/// A firing found in the step `t0 -> t1`: refined on the step's cubic Hermite interpolant and
/// kept when it falls at or after `t_min`.
#[allow(clippy::too_many_arguments)]
#[inline]
fn record(
    times: &mut Vec<f64>,
    t_min: f64,
    threshold: f64,
    t0: f64,
    t1: f64,
    x0: f64,
    x1: f64,
    m0: f64,
    m1: f64,
) {
    if t1 >= t_min {
        let tc = hermite_crossing(t0, t1 - t0, x0, x1, m0, m1, threshold);
        if tc >= t_min {
            times.push(tc);
        }
    }
}

/// [`OnlineFirings`] for the [`LANES`] runs of an ensemble side by side: each lane's detector
/// restarts when its lane takes a new run, and each step of the integrator is read once for all
/// lanes ([`StepLanes`]): per neuron, the eight lanes' step ends are compared with the levels in
/// one vector operation each (on the instruction-set path given) and the rule is applied to the
/// eight bits at once; only a firing (one step in hundreds) goes to the refinement, lane by lane.
/// The firing times are those of one [`OnlineFirings`] per run, bit for bit (the same rule, the
/// comparisons exact on every path, and the same refinement).
#[derive(Debug, Clone)]
pub struct LaneFirings {
    isa: Isa,
    levels: Levels,
    t_min: f64,
    members: [usize; LANES],
    /// Per neuron, bit `l`: armed in lane `l`.
    armed: Vec<u32>,
    /// Per lane, per neuron: the firing times of the lane's run.
    times: Vec<Vec<Vec<f64>>>,
    /// The step's firings: (neuron, lanes).
    fired: Vec<(usize, u32)>,
}

impl LaneFirings {
    /// Detectors for runs of `neurons` neurons with the options' threshold and hysteresis,
    /// counting firings at `t >= t_min`, comparing on path `isa` (a path this CPU lacks falls
    /// back to the portable one); every lane empty.
    pub fn new(isa: Isa, neurons: usize, opts: &WaveOptions, t_min: f64) -> Self {
        LaneFirings {
            isa: undulate_core::isa::usable(isa),
            levels: Levels::of(opts.threshold, opts.threshold - opts.hysteresis.abs()),
            t_min,
            members: [usize::MAX; LANES],
            armed: vec![0; neurons],
            times: vec![vec![Vec::new(); neurons]; LANES],
            fired: Vec::new(),
        }
    }

    /// One step of the integrator: lanes that took a new run start afresh, then every accepted
    /// lane's step is tested.
    #[inline]
    pub fn observe(&mut self, s: &StepLanes<'_>) {
        for l in s.accepted_lanes() {
            if self.members[l] != s.members[l] {
                self.members[l] = s.members[l];
                for t in &mut self.times[l] {
                    t.clear();
                }
                for a in &mut self.armed {
                    *a &= !(1 << l);
                }
            }
        }
        self.fired.clear();
        lane_kernels::scan(self.isa, self.levels, s, &mut self.armed, &mut self.fired);
        for &(k, mut lanes) in &self.fired {
            while lanes != 0 {
                let l = lanes.trailing_zeros() as usize;
                lanes &= lanes - 1;
                let step = s.lane(l);
                record(
                    &mut self.times[l][k],
                    self.t_min,
                    self.levels.threshold,
                    step.t0,
                    step.t1,
                    step.y0(k),
                    step.y1(k),
                    step.f0(k),
                    step.f1(k),
                );
            }
        }
    }

    /// The firing times of run `member`, if a lane holds it.
    pub fn firings_of(&self, member: usize) -> Option<&[Vec<f64>]> {
        let l = self.members.iter().position(|&m| m == member)?;
        Some(&self.times[l])
    }

    /// Forgets run `member` (its lane's next run starts afresh whatever its index).
    pub fn release(&mut self, member: usize) {
        for m in &mut self.members {
            if *m == member {
                *m = usize::MAX;
            }
        }
    }
}

mod lane_kernels {
    use super::{Levels, hysteresis};
    use undulate_core::isa::Isa;
    use undulate_core::simd::Simd;
    use undulate_core::solver::ensemble::StepLanes;

    /// The rule for every neuron `k` over the lanes of step `s`: updates `armed[k]` and pushes
    /// `(k, lanes that fired)` where any did.
    pub(super) fn scan(
        isa: Isa,
        levels: Levels,
        s: &StepLanes<'_>,
        armed: &mut [u32],
        fired: &mut Vec<(usize, u32)>,
    ) {
        undulate_core::dispatch!(
            isa,
            scan_with(
                levels: Levels,
                s: &StepLanes<'_>,
                armed: &mut [u32],
                fired: &mut Vec<(usize, u32)>
            )
        )
    }

    /// The bits of [`Levels::bits`] for the eight lanes at once. `not_greater` is `!(a > b)`,
    /// true also for NaN, so each comparison is written as the complement of its opposite:
    /// `x < c` is `!(c <= x or unordered)`, finite is `!(inf <= |x| or unordered)`, and
    /// `x1 >= c` (true for no NaN) is `c <= x1 or unordered`, anded with `x1` finite.
    ///
    /// # Safety
    /// The CPU runs `V`'s instructions.
    #[inline(always)]
    unsafe fn scan_with<V: Simd>(
        levels: Levels,
        s: &StepLanes<'_>,
        armed: &mut [u32],
        fired: &mut Vec<(usize, u32)>,
    ) {
        // SAFETY (every vector operation): the caller's promise about the CPU; the lanes are
        // aligned `Lane`s.
        unsafe {
            let thr = V::splat(levels.threshold);
            let low = V::splat(levels.low);
            let inf = V::splat(f64::INFINITY);
            for (k, a) in armed.iter_mut().enumerate() {
                let x0 = V::load(s.y0_lanes(k));
                let x1 = V::load(s.y1_lanes(k));
                let finite = !inf.not_greater(x0.abs());
                let below = !low.not_greater(x0);
                let cross = !thr.not_greater(x0) & thr.not_greater(x1) & !inf.not_greater(x1.abs());
                let (now, f) = hysteresis(
                    *a,
                    s.accepted,
                    u32::from(finite),
                    u32::from(below),
                    u32::from(cross),
                );
                *a = now;
                if f != 0 {
                    fired.push((k, f));
                }
            }
        }
    }
}

//! Wave metrics: periods, 1:1 locking, phase lags, antiphase, wave direction and speed,
//! wavelength, bending-amplitude profile and sinusoidality.
//!
//! The entry point for a whole run is [`WaveMetrics::from_run`]; it is cheap (a few crossing
//! searches and a handful of Fourier projections), allocates little and never panics: what is
//! undefined (a neuron that never fires, a chain that does not lock 1:1) is reported as `None`
//! (`null` in JSON) or `locked = false`, never averaged into a plausible number.
//!
//! ## Conventions
//! * A *firing* of a neuron is an upward crossing of `threshold` (default 0) by its membrane
//!   potential, counted only once the potential has been below `threshold - hysteresis` since the
//!   previous firing. The crossing time is refined on a cubic Hermite interpolant of the samples,
//!   with the exact time derivative of the network's right-hand side when the network is known
//!   (the dense solution's own slope), otherwise with centred differences.
//! * Only firings at `t >= t_min` count (default: the last three quarters of the run).
//! * The *period* of a neuron is the mean interval between its counted firings.
//! * Phases are fractions of a head cycle; a lag of pair `k` is the time from a head firing to the
//!   corresponding firing of pair `k`, accumulated segment by segment (each segment lag is the
//!   circular mean of `k`'s firings relative to `k-1`'s, in `(-1/2, 1/2]` of a cycle).
//! * Pair `k` sits at body position `s_k = (k + 1/2) / pairs` (segment centres, body lengths).
//! * The bending drive of pair `k` is `b_k = G_sigma * (relu(v_Vk) - relu(v_Dk))`, as the muscles
//!   compute it, with the model's own `[muscles]` filter (`sigma`, `truncate`:
//!   [`undulate_body::filter::GaussianFilter`], the one owner of that filter). For a locked chain
//!   it is periodic with the head period, and its Fourier coefficients are those of
//!   `relu(v_Vk) - relu(v_Dk)` times the filter's gain at each harmonic
//!   ([`GaussianFilter::gain`]); that is how [`WaveMetrics::from_run`] gets the amplitude,
//!   the sinusoidality (share of the oscillatory power in the fundamental) and the phase of the
//!   bending along the body without filtering whole series.

mod bending;
mod firing;
mod locking;
#[cfg(test)]
mod tests;

pub use bending::{Bending, bending_of};
use bending::{direct_bending, harmonic_bending};
pub use firing::{crossings, hermite_crossing, period_of, upward_zero_crossings};
use locking::slope_of;
pub use locking::{relative_phase, wavelength_from_phases};

use serde::Serialize;
use undulate_body::filter::GaussianFilter;
use undulate_core::isa::Isa;
use undulate_core::model::MuscleConfig;
use undulate_core::network::{Network, Side};
use undulate_core::system::NetworkSystem;
use undulate_core::trajectory::Trajectory;

/// Settings of the wave analysis. `Default` gives the documented values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WaveOptions {
    /// Firing threshold on the membrane potential.
    pub threshold: f64,
    /// The potential must fall this far below the threshold before the next firing counts.
    pub hysteresis: f64,
    /// Start of the analysis window; `None`: `t_start + 0.25 (t_end - t_start)`.
    pub t_min: Option<f64>,
    /// A pair is 1:1 locked when its firing ratio is within this of 1 ...
    pub lock_tolerance: f64,
    /// ... and the circular spread of its segment lag is below this many cycles.
    pub jitter_tolerance: f64,
}

impl Default for WaveOptions {
    fn default() -> Self {
        WaveOptions {
            threshold: 0.0,
            hysteresis: 0.5,
            t_min: None,
            lock_tolerance: 0.01,
            jitter_tolerance: 0.05,
        }
    }
}

/// A [`WaveOptions`] value that cannot give meaningful metrics.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{key} = {value}: {reason}")]
pub struct OptionError {
    /// The option (`threshold`, `hysteresis`, `t_min`, `lock_tolerance`, `jitter_tolerance`).
    pub key: &'static str,
    /// Its value.
    pub value: f64,
    /// What is wrong with it.
    pub reason: String,
}

impl WaveOptions {
    /// Where the analysis window of a run from `t_first` to `t_last` starts: `t_min`, or when it
    /// is not given the end of the first quarter (the transient discarded). Every path (sampled
    /// or online) takes its window from here.
    pub fn window_start(&self, t_first: f64, t_last: f64) -> f64 {
        self.t_min.unwrap_or(t_first + 0.25 * (t_last - t_first))
    }

    /// Checks the options for a run from `t_start` to `t_end`: every value finite, the
    /// hysteresis and the tolerances not negative, and `t_min` (when given) inside the run, so
    /// that the analysis window is not empty.
    pub fn check(&self, t_start: f64, t_end: f64) -> Result<(), OptionError> {
        let bad = |key, value, reason: &str| {
            Err(OptionError {
                key,
                value,
                reason: reason.to_string(),
            })
        };
        for (key, value) in [
            ("threshold", self.threshold),
            ("hysteresis", self.hysteresis),
            ("lock_tolerance", self.lock_tolerance),
            ("jitter_tolerance", self.jitter_tolerance),
        ] {
            if !value.is_finite() {
                return bad(key, value, "must be finite");
            }
            if key != "threshold" && value < 0.0 {
                return bad(key, value, "must not be negative");
            }
        }
        if let Some(t) = self.t_min
            && !(t.is_finite() && t >= t_start && t < t_end)
        {
            return bad(
                "t_min",
                t,
                &format!("must lie in the run, {t_start} <= t_min < {t_end}"),
            );
        }
        Ok(())
    }
}

/// Firing statistics of one neuron.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NeuronPeriod {
    /// Neuron name.
    pub name: String,
    /// Firings counted in the window.
    pub firings: usize,
    /// Mean interval between firings (`None` with fewer than two).
    pub period: Option<f64>,
    /// Standard deviation of the intervals over their mean (`None` with fewer than three firings).
    pub jitter: Option<f64>,
}

/// Metrics of one dorsal/ventral pair (pair 0 is the head oscillator).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PairMetrics {
    /// Pair index (0 = head).
    pub pair: usize,
    /// Body position of the pair's segment centre, body lengths from the head.
    pub position: f64,
    /// Firing frequency of the pair's ventral neuron over the head's (1 for 1:1 locking; 0 if it
    /// never fires).
    pub firing_ratio: Option<f64>,
    /// The same for the dorsal neuron.
    pub firing_ratio_dorsal: Option<f64>,
    /// Both neurons fire 1:1 with the head with a steady lag.
    pub locked: bool,
    /// Time from a head firing to the pair's (ventral) firing of the same wave (`None` unless the
    /// pair and every pair before it is locked).
    pub lag: Option<f64>,
    /// `lag / period`.
    pub lag_fraction: Option<f64>,
    /// Lag behind the previous pair, time units.
    pub segment_lag: Option<f64>,
    /// Circular spread of the segment lag, cycles.
    pub lag_jitter: Option<f64>,
    /// Phase of the dorsal firing after the ventral one, cycles (0.5 = antiphase).
    pub antiphase: Option<f64>,
    /// Half the peak-to-peak value of the bending drive `b_k`.
    pub bending_amplitude: Option<f64>,
    /// Share of the bending drive's oscillatory power in the head's fundamental (1 = pure sine;
    /// `None` unless the chain locks 1:1).
    pub sinusoidality: Option<f64>,
    /// Phase of the bending drive's fundamental, radians (`b ~ A cos(omega t + phase)`).
    pub bending_phase: Option<f64>,
}

/// Direction of the travelling wave.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum WaveDirection {
    /// Phase lags grow from head to tail (forward crawling).
    HeadToTail,
    /// Phase lags grow from tail to head.
    TailToHead,
    /// No single travelling wave (the chain does not lock, or there is no lag).
    None,
}

/// Everything [`WaveMetrics::from_run`] measures. Field names are the JSON contract of
/// `undulate analyze --json` and of the sweep tables.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WaveMetrics {
    /// Analysis window `[t_min, t_end]`.
    pub window: [f64; 2],
    /// Head (V0) period, model time units.
    pub period: Option<f64>,
    /// `1 / period`.
    pub frequency: Option<f64>,
    /// Phase of the head's dorsal firing after its ventral one, cycles (0.5 = antiphase).
    pub head_antiphase: Option<f64>,
    /// Per-neuron firing statistics, network order.
    pub neurons: Vec<NeuronPeriod>,
    /// Per-pair metrics, head first.
    pub pairs: Vec<PairMetrics>,
    /// Every pair locks 1:1 to the head.
    pub all_locked: bool,
    /// Direction of the wave (`none` unless all pairs lock).
    pub wave_direction: WaveDirection,
    /// Speed of the wave in body lengths per time unit, from the lags of the neurons.
    pub wave_speed: Option<f64>,
    /// Wavelength of the bending wave in body lengths (from the phase of the bending drive, i.e. of
    /// the body's curvature, along the body; `None` unless all pairs lock).
    pub wavelength_body_lengths: Option<f64>,
    /// Wavelength from the neural lags: `wave_speed * period`.
    pub neural_wavelength_body_lengths: Option<f64>,
    /// Bending amplitude per pair, head to tail (same as `pairs[k].bending_amplitude`).
    pub amplitude_profile: Vec<Option<f64>>,
    /// Mean sinusoidality over the pairs (`None` unless every pair has one).
    pub sinusoidality: Option<f64>,
    /// Largest Lyapunov exponent (filled in only when asked for: it costs a variational solve).
    pub lyapunov_max: Option<f64>,
    /// Share of posture variance in eigenworms 1-4 (filled in only when postures are analysed).
    pub eigenworm_variance_4: Option<f64>,
}

/// The neurons of each pair: `(ventral, dorsal)` indices, head first.
fn pair_indices(net: &Network, names: &[String]) -> Vec<(Option<usize>, Option<usize>)> {
    (0..net.pairs())
        .map(|k| {
            let find = |side| {
                net.find(k, side)
                    .and_then(|i| names.iter().position(|x| *x == net.neurons[i].name))
            };
            (find(Side::Ventral), find(Side::Dorsal))
        })
        .collect()
}

/// The membrane potentials of a run's neurons on a uniform grid, borrowed: what the bending
/// metrics read (from a [`Trajectory`], or from an integrator that sampled only the potentials).
#[derive(Debug, Clone)]
pub struct Potentials<'a> {
    /// The grid's times.
    pub t: &'a [f64],
    /// Each neuron's potential at those times (every series as long as `t`).
    pub v: Vec<&'a [f64]>,
}

impl Potentials<'_> {
    fn len(&self) -> usize {
        self.t.len()
    }
}

impl WaveMetrics {
    /// Measures a finished run. `traj` must come from `net` for the exact slopes to be used (it is
    /// checked by names; otherwise slopes come from centred differences). Never panics.
    ///
    /// ```
    /// use undulate_analysis::wave::{WaveMetrics, WaveOptions};
    /// let mut model = undulate_core::Model::paper();
    /// model.simulation.t_end = 800.0;
    /// model.simulation.samples = 8001;
    /// let run = undulate_core::simulate(&model).unwrap();
    /// let m = WaveMetrics::from_run(&run.trajectory, &run.network, &model.muscles, &WaveOptions::default());
    /// assert!((m.period.unwrap() - 37.685).abs() < 0.01);
    /// assert!((m.head_antiphase.unwrap() - 0.5).abs() < 0.01);
    /// ```
    pub fn from_run(
        traj: &Trajectory,
        net: &Network,
        muscles: &MuscleConfig,
        opts: &WaveOptions,
    ) -> WaveMetrics {
        Self::from_run_on(Isa::detect(), traj, net, muscles, opts)
    }

    /// [`WaveMetrics::from_run`] with the muscle filter and the harmonic projections (its two
    /// wide loops) on instruction-set path `isa`, or on the baseline where this CPU lacks it.
    /// Every path gives the same bits (the same operations in the same order); `from_run` takes
    /// the fastest. For tests and benchmarks.
    ///
    /// ```
    /// use undulate_analysis::wave::{WaveMetrics, WaveOptions};
    /// use undulate_core::isa::Isa;
    /// let mut model = undulate_core::Model::paper();
    /// model.simulation.t_end = 400.0;
    /// model.simulation.samples = 801;
    /// let run = undulate_core::simulate(&model).unwrap();
    /// let opts = WaveOptions::default();
    /// let (net, m) = (&run.network, &model.muscles);
    /// let fast = WaveMetrics::from_run(&run.trajectory, net, m, &opts);
    /// let base = WaveMetrics::from_run_on(Isa::Baseline, &run.trajectory, net, m, &opts);
    /// assert_eq!(format!("{fast:?}"), format!("{base:?}"));
    /// ```
    pub fn from_run_on(
        isa: Isa,
        traj: &Trajectory,
        net: &Network,
        muscles: &MuscleConfig,
        opts: &WaveOptions,
    ) -> WaveMetrics {
        let isa = undulate_core::isa::usable(isa);
        let n_samples = traj.len();
        let (t_first, t_last) = if n_samples > 0 {
            (traj.t[0], traj.t[n_samples - 1])
        } else {
            (0.0, 0.0)
        };
        let t_min = opts.window_start(t_first, t_last);
        let consistent = traj.names.len() == net.neurons.len()
            && traj
                .names
                .iter()
                .zip(&net.neurons)
                .all(|(a, b)| *a == b.name);
        let system = consistent.then(|| NetworkSystem::new(net));
        let n = traj.neurons();
        // Firing times of every neuron.
        // Exact slopes, only evaluated at the few samples bracketing a crossing.
        let mut fire: Vec<Vec<f64>> = Vec::with_capacity(n);
        for k in 0..n {
            let times = match &system {
                Some(sys) => {
                    let slope = |i: usize| sys.membrane_rate(k, &|j| traj.v(j)[i], traj.w(k)[i]);
                    crossings(
                        &traj.t,
                        traj.v(k),
                        Some(&slope),
                        opts.threshold,
                        opts.hysteresis,
                        t_min,
                    )
                }
                None => crossings(
                    &traj.t,
                    traj.v(k),
                    None,
                    opts.threshold,
                    opts.hysteresis,
                    t_min,
                ),
            };
            fire.push(times);
        }
        let potentials = Potentials {
            t: &traj.t,
            v: (0..n).map(|k| traj.v(k)).collect(),
        };
        Self::from_firings_on(
            isa,
            &traj.names,
            &fire,
            [t_min, t_last],
            &potentials,
            net,
            muscles,
            opts,
        )
    }

    /// The metrics of a run from its firing times and its membrane potentials on a uniform grid:
    /// the one computation behind the sampled path ([`WaveMetrics::from_run_on`], which finds the
    /// firings in the samples) and the online one ([`crate::online::OnlineFirings`], which finds
    /// them in the integrator's steps).
    ///
    /// * `names`: the neurons, in the order of `firings` and `potentials.v`;
    /// * `firings`: each neuron's counted firing times in the window, sorted (as [`crossings`]);
    /// * `window`: `[t_min, t_last]`, the analysis window (its start is where firings count);
    /// * `potentials`: the membrane potentials on the grid, for the bending drive.
    ///
    /// The bending metrics read the potentials (the filtered drive needs the waveform, not only
    /// its firings). Never panics. `isa` as in [`WaveMetrics::from_run_on`].
    #[allow(
        clippy::too_many_arguments,
        reason = "a run's parts, as `from_run_on` unpacks them"
    )]
    pub fn from_firings_on(
        isa: Isa,
        names: &[String],
        firings: &[Vec<f64>],
        window: [f64; 2],
        potentials: &Potentials<'_>,
        net: &Network,
        muscles: &MuscleConfig,
        opts: &WaveOptions,
    ) -> WaveMetrics {
        let isa = undulate_core::isa::usable(isa);
        let [t_min, t_last] = window;
        let n = names.len();
        let fire: Vec<&[f64]> = (0..n)
            .map(|k| firings.get(k).map_or(&[][..], |f| &f[..]))
            .collect();
        let neurons: Vec<NeuronPeriod> = (0..n)
            .map(|k| {
                let (period, jitter) = period_of(fire[k]);
                NeuronPeriod {
                    name: names[k].clone(),
                    firings: fire[k].len(),
                    period,
                    jitter,
                }
            })
            .collect();
        let pairs_idx = pair_indices(net, names);
        let n_pairs = pairs_idx.len();
        let head_v = pairs_idx.first().and_then(|p| p.0);
        let period = head_v.and_then(|i| neurons[i].period);
        let mut out = WaveMetrics {
            window: [t_min, t_last],
            period,
            frequency: period.map(|p| 1.0 / p),
            head_antiphase: None,
            neurons,
            pairs: Vec::with_capacity(n_pairs),
            all_locked: false,
            wave_direction: WaveDirection::None,
            wave_speed: None,
            wavelength_body_lengths: None,
            neural_wavelength_body_lengths: None,
            amplitude_profile: Vec::new(),
            sinusoidality: None,
            lyapunov_max: None,
            eigenworm_variance_4: None,
        };
        let mut all_locked = n_pairs > 0 && period.is_some();
        let mut cumulative = Some(0.0);
        for (k, &(iv, id)) in pairs_idx.iter().enumerate() {
            let position = (k as f64 + 0.5) / n_pairs as f64;
            let ratio = |i: Option<usize>| -> Option<f64> {
                let (p, i) = (period?, i?);
                Some(match out.neurons[i].period {
                    Some(pk) => p / pk,
                    None => 0.0,
                })
            };
            let (rv, rd) = (ratio(iv), ratio(id));
            let antiphase = match (iv, id, iv.and_then(|i| out.neurons[i].period)) {
                (Some(a), Some(b), Some(p)) => {
                    relative_phase(fire[a], fire[b], p).map(|(m, _)| m.rem_euclid(1.0))
                }
                _ => None,
            };
            // Segment lag: this pair's ventral firings after the previous pair's (the head's
            // dorsal neuron is locked to its ventral one, so the head's segment lag is 0).
            let (segment, jitter) = match (k, iv, period) {
                (0, Some(_), Some(_)) => (Some(0.0), Some(0.0)),
                (_, Some(a), Some(p)) if k > 0 => match pairs_idx[k - 1].0 {
                    Some(prev) => relative_phase(fire[prev], fire[a], p)
                        .map_or((None, None), |(m, s)| (Some(m * p), Some(s))),
                    None => (None, None),
                },
                _ => (None, None),
            };
            let near_one =
                |r: Option<f64>| r.is_some_and(|r| (r - 1.0).abs() <= opts.lock_tolerance);
            let dorsal_steady = match (iv, id, period) {
                (Some(a), Some(b), Some(p)) => relative_phase(fire[a], fire[b], p)
                    .is_some_and(|(_, s)| s <= opts.jitter_tolerance),
                _ => false,
            };
            let locked = near_one(rv)
                && near_one(rd)
                && dorsal_steady
                && jitter.is_some_and(|s| s <= opts.jitter_tolerance);
            all_locked &= locked;
            cumulative = match (cumulative, segment, locked) {
                (Some(c), Some(s), true) => Some(c + s),
                _ => None,
            };
            out.pairs.push(PairMetrics {
                pair: k,
                position,
                firing_ratio: rv,
                firing_ratio_dorsal: rd,
                locked,
                lag: cumulative,
                lag_fraction: cumulative.zip(period).map(|(c, p)| c / p),
                segment_lag: segment,
                lag_jitter: jitter,
                antiphase,
                bending_amplitude: None,
                sinusoidality: None,
                bending_phase: None,
            });
        }
        out.head_antiphase = out.pairs.first().and_then(|p| p.antiphase);
        out.all_locked = all_locked;
        if let (true, Some(p)) = (all_locked, period) {
            // Neural wave: regression of the lag on position.
            let pos: Vec<f64> = out.pairs.iter().map(|p| p.position).collect();
            let lags: Vec<f64> = out
                .pairs
                .iter()
                .map(|p| p.lag.unwrap_or(f64::NAN))
                .collect();
            if n_pairs >= 2
                && lags.iter().all(|l| l.is_finite())
                && let Some(s) = slope_of(&pos, &lags)
                && s != 0.0
            {
                out.wave_direction = if s > 0.0 {
                    WaveDirection::HeadToTail
                } else {
                    WaveDirection::TailToHead
                };
                out.wave_speed = Some(1.0 / s.abs());
                out.neural_wavelength_body_lengths = Some(p / s.abs());
            }
            harmonic_bending(
                isa,
                potentials,
                &pairs_idx,
                p,
                t_min,
                muscles,
                &mut out.pairs,
            );
            let phases: Vec<f64> = out
                .pairs
                .iter()
                .map(|p| p.bending_phase.unwrap_or(f64::NAN))
                .collect();
            out.wavelength_body_lengths = wavelength_from_phases(&pos, &phases)
                .map(|(l, _)| l)
                .filter(|l| l.is_finite());
        } else {
            direct_bending(isa, potentials, &pairs_idx, t_min, muscles, &mut out.pairs);
        }
        out.amplitude_profile = out.pairs.iter().map(|p| p.bending_amplitude).collect();
        let sins: Vec<f64> = out.pairs.iter().filter_map(|p| p.sinusoidality).collect();
        out.sinusoidality = (!sins.is_empty() && sins.len() == out.pairs.len())
            .then(|| sins.iter().sum::<f64>() / sins.len() as f64);
        out
    }
}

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

/// Upward threshold crossings with hysteresis, refined by cubic Hermite interpolation.
///
/// `slope(i)` gives `dx/dt` at sample `i` when known; otherwise centred differences are used.
/// Non-finite samples disarm the detector. Returns crossing times `>= t_min`.
///
/// ```
/// use undulate_analysis::wave::crossings;
/// let t: Vec<f64> = (0..1001).map(|i| i as f64 * 0.01).collect();
/// let x: Vec<f64> = t.iter().map(|t| (std::f64::consts::TAU * t).sin()).collect();
/// let c = crossings(&t, &x, None, 0.0, 0.5, 0.5);
/// // Upward zero crossings of sin(2 pi t) at t = 1, 2, ..., 9 (t = 0 is not armed yet).
/// assert_eq!(c.len(), 9);
/// assert!((c[0] - 1.0).abs() < 1e-9);
/// ```
pub fn crossings(
    t: &[f64],
    x: &[f64],
    slope: Option<&dyn Fn(usize) -> f64>,
    threshold: f64,
    hysteresis: f64,
    t_min: f64,
) -> Vec<f64> {
    let n = t.len().min(x.len());
    let mut out = Vec::new();
    let mut armed = false;
    let low = threshold - hysteresis.abs();
    // The detector, one sample at a time.
    let mut step = |i: usize, armed: &mut bool| {
        let xi = x[i];
        if !xi.is_finite() {
            *armed = false;
            return;
        }
        if xi < low {
            *armed = true;
        }
        if *armed && i + 1 < n && xi < threshold && x[i + 1] >= threshold && x[i + 1].is_finite() {
            *armed = false;
            // A crossing inside [t_i, t_(i+1)] cannot reach t_min when t_(i+1) is before it.
            if t[i + 1] >= t_min {
                let tc = refine(t, x, i, slope, threshold);
                if tc >= t_min {
                    out.push(tc);
                }
            }
        }
    };
    // Most stretches of a series hold no crossing: a block of samples with no upward step
    // through the threshold and no non-finite value can only arm the detector, which a
    // branch-free test over the block decides; only the few other blocks run the detector sample
    // by sample. (Comparisons with NaN are false, so a NaN must be looked for on its own.)
    const BLOCK: usize = 16;
    let mut i = 0;
    while i + BLOCK < n {
        let (mut quiet, mut below) = (true, false);
        for j in i..i + BLOCK {
            let (a, b) = (x[j], x[j + 1]);
            // `a - a == 0.0` is `a` finite (NaN and infinities give NaN), without a branch.
            #[allow(clippy::eq_op)]
            let finite = a - a == 0.0;
            quiet &= !((a < threshold) & (b >= threshold)) & finite;
            below |= a < low;
        }
        if quiet {
            armed |= below;
        } else {
            for j in i..i + BLOCK {
                step(j, &mut armed);
            }
        }
        i += BLOCK;
    }
    for j in i..n {
        step(j, &mut armed);
    }
    out
}

/// Upward zero crossings of a series, linearly interpolated between the two samples around
/// each: [`crossings`] with threshold 0, no hysteresis and no Hermite refinement (a slope that
/// is not finite makes [`crossings`] interpolate linearly). `undulate render` spaces its film
/// strip by the period between the last two.
///
/// ```
/// use undulate_analysis::wave::upward_zero_crossings;
/// let t = [0.0, 1.0, 2.0, 3.0, 4.0];
/// let x = [-1.0, 1.0, -1.0, -1.0, 3.0];
/// assert_eq!(upward_zero_crossings(&t, &x), vec![0.5, 3.25]);
/// ```
pub fn upward_zero_crossings(t: &[f64], x: &[f64]) -> Vec<f64> {
    let linear = |_: usize| f64::NAN;
    crossings(t, x, Some(&linear), 0.0, 0.0, f64::NEG_INFINITY)
}

fn fd_slope(t: &[f64], x: &[f64], i: usize) -> f64 {
    let n = x.len();
    let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
    if b == a || !(x[a].is_finite() && x[b].is_finite()) {
        return f64::NAN;
    }
    (x[b] - x[a]) / (t[b] - t[a])
}

fn refine(t: &[f64], x: &[f64], i: usize, slope: Option<&dyn Fn(usize) -> f64>, thr: f64) -> f64 {
    let (t0, t1, x0, x1) = (t[i], t[i + 1], x[i], x[i + 1]);
    let h = t1 - t0;
    let (m0, m1) = match slope {
        Some(s) => (s(i), s(i + 1)),
        None => (fd_slope(t, x, i), fd_slope(t, x, i + 1)),
    };
    hermite_crossing(t0, h, x0, x1, m0, m1, thr)
}

/// The upward crossing of `thr` on `[t0, t0 + h]` by the cubic Hermite interpolant of the values
/// `x0 < thr <= x1` and slopes `m0`, `m1` at the two ends (the first crossing where the cubic
/// wiggles), by safeguarded Newton steps inside a bracket; linear interpolation where a slope is
/// not finite. The one refinement of every threshold crossing: [`crossings`] calls it on the two
/// samples around a crossing, [`crate::online`] on the integrator's step around one.
///
/// ```
/// use undulate_analysis::wave::hermite_crossing;
/// // x = t^3 - 1/8 on [0, 1]: x(0) = -1/8, x(1) = 7/8, slopes 0 and 3; crosses 0 at t = 1/2.
/// let tc = hermite_crossing(0.0, 1.0, -0.125, 0.875, 0.0, 3.0, 0.0);
/// assert!((tc - 0.5).abs() < 1e-15);
/// ```
pub fn hermite_crossing(t0: f64, h: f64, x0: f64, x1: f64, m0: f64, m1: f64, thr: f64) -> f64 {
    let linear = t0 + h * (thr - x0) / (x1 - x0);
    if !(m0.is_finite() && m1.is_finite() && h > 0.0) {
        return linear;
    }
    // Cubic Hermite on s in [0, 1]; p(0) < thr <= p(1), so bisection always converges.
    let p = |s: f64| {
        let s2 = s * s;
        let s3 = s2 * s;
        (2.0 * s3 - 3.0 * s2 + 1.0) * x0
            + (s3 - 2.0 * s2 + s) * h * m0
            + (-2.0 * s3 + 3.0 * s2) * x1
            + (s3 - s2) * h * m1
            - thr
    };
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    // The Hermite curve may wiggle; start from the first sign change on a coarse scan.
    let mut prev = p(0.0);
    for k in 1..=8 {
        let s = k as f64 / 8.0;
        let v = p(s);
        if prev < 0.0 && v >= 0.0 {
            lo = s - 0.125;
            hi = s;
            break;
        }
        prev = v;
    }
    // Safeguarded Newton on the cubic: quadratic convergence (a handful of steps instead of 60
    // halvings), falling back to bisection whenever a step would leave the bracket.
    let dp = |s: f64| {
        let s2 = s * s;
        (6.0 * s2 - 6.0 * s) * x0
            + (3.0 * s2 - 4.0 * s + 1.0) * h * m0
            + (-6.0 * s2 + 6.0 * s) * x1
            + (3.0 * s2 - 2.0 * s) * h * m1
    };
    let mut s = 0.5 * (lo + hi);
    for _ in 0..60 {
        let v = p(s);
        if v < 0.0 {
            lo = s;
        } else {
            hi = s;
        }
        let mut next = s - v / dp(s);
        if !(next > lo && next < hi) {
            next = 0.5 * (lo + hi);
        }
        let done = (next - s).abs() <= 4.0 * f64::EPSILON || hi - lo <= 4.0 * f64::EPSILON;
        s = next;
        if done {
            break;
        }
    }
    t0 + h * s
}

/// Mean interval and relative spread of a sorted list of firing times.
pub fn period_of(times: &[f64]) -> (Option<f64>, Option<f64>) {
    if times.len() < 2 {
        return (None, None);
    }
    let m = times.len() - 1;
    let mean = (times[m] - times[0]) / m as f64;
    if !(mean > 0.0) {
        return (None, None);
    }
    let jitter = if m >= 2 {
        let var = times
            .windows(2)
            .map(|w| (w[1] - w[0] - mean).powi(2))
            .sum::<f64>()
            / m as f64;
        Some(var.sqrt() / mean)
    } else {
        None
    };
    (Some(mean), jitter)
}

/// Circular mean (in cycles, `(-1/2, 1/2]`) and circular spread `sqrt(-2 ln R)` (in cycles) of the
/// phases of `late` firings after the latest `early` firing, in units of `period`.
pub fn relative_phase(early: &[f64], late: &[f64], period: f64) -> Option<(f64, f64)> {
    if early.is_empty() || late.is_empty() || !(period > 0.0) {
        return None;
    }
    let (mut c, mut s, mut n) = (0.0, 0.0, 0usize);
    let mut j = 0;
    for &tl in late {
        while j + 1 < early.len() && early[j + 1] <= tl {
            j += 1;
        }
        if early[j] > tl {
            continue;
        }
        let phi = std::f64::consts::TAU * (tl - early[j]) / period;
        c += phi.cos();
        s += phi.sin();
        n += 1;
    }
    if n == 0 {
        return None;
    }
    let (c, s) = (c / n as f64, s / n as f64);
    let r = (c * c + s * s).sqrt().min(1.0);
    let mean = s.atan2(c) / std::f64::consts::TAU;
    let spread = if r > 0.0 {
        (-2.0 * r.ln()).max(0.0).sqrt() / std::f64::consts::TAU
    } else {
        f64::INFINITY
    };
    Some((mean, spread))
}

/// Bending metrics of one series computed in the time domain (for bending drives or curvatures
/// given explicitly, e.g. by the muscles of `undulate-body`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Bending {
    /// Half the peak-to-peak value in the window.
    pub amplitude: f64,
    /// Power of the fundamental over the series' variance in the window.
    pub sinusoidality: f64,
    /// Phase of the fundamental, radians (`x ~ A cos(omega t + phase)`).
    pub phase: f64,
}

/// Time-domain bending metrics of `x(t)` for the fundamental period `period`, over the longest
/// whole number of periods that fits after `t_min`. `None` when fewer than one period fits or the
/// series is constant.
///
/// ```
/// use undulate_analysis::wave::bending_of;
/// let t: Vec<f64> = (0..4001).map(|i| i as f64 * 0.1).collect();
/// let x: Vec<f64> = t.iter().map(|t| 0.7 * (std::f64::consts::TAU * t / 40.0 + 0.3).cos()).collect();
/// let b = bending_of(&t, &x, 40.0, 0.0).unwrap();
/// assert!((b.amplitude - 0.7).abs() < 1e-6 && (b.sinusoidality - 1.0).abs() < 1e-9 && (b.phase - 0.3).abs() < 1e-9);
/// ```
pub fn bending_of(t: &[f64], x: &[f64], period: f64, t_min: f64) -> Option<Bending> {
    let n = t.len().min(x.len());
    if n < 3 || !(period > 0.0) {
        return None;
    }
    let t_end = t[n - 1];
    let cycles = ((t_end - t_min) / period).floor();
    if !(cycles >= 1.0) {
        return None;
    }
    let t_stop = t_min + cycles * period;
    let idx: Vec<usize> = (0..n)
        .filter(|&i| t[i] >= t_min && t[i] <= t_stop + 1e-9 * period)
        .collect();
    if idx.len() < 3 || idx.iter().any(|&i| !x[i].is_finite()) {
        return None;
    }
    // Trapezoid weights over the window's samples (the window ends within a sample of whole
    // cycles, so the fundamental and the mean are orthogonal to that accuracy).
    let omega = std::f64::consts::TAU / period;
    let (mut w_sum, mut mean, mut a, mut b) = (0.0, 0.0, 0.0, 0.0);
    let mut weights = Vec::with_capacity(idx.len());
    for (j, &i) in idx.iter().enumerate() {
        let left = if j > 0 { t[i] - t[idx[j - 1]] } else { 0.0 };
        let right = if j + 1 < idx.len() {
            t[idx[j + 1]] - t[i]
        } else {
            0.0
        };
        let w = 0.5 * (left + right);
        weights.push(w);
        w_sum += w;
        mean += w * x[i];
        let (s, c) = (omega * t[i]).sin_cos();
        a += w * x[i] * c;
        b += w * x[i] * s;
    }
    mean /= w_sum;
    let (a, b) = (2.0 * a / w_sum, 2.0 * b / w_sum);
    let var: f64 = idx
        .iter()
        .zip(&weights)
        .map(|(&i, w)| w * (x[i] - mean).powi(2))
        .sum::<f64>()
        / w_sum;
    if !(var > 0.0) {
        return None;
    }
    let (lo, hi) = idx
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &i| {
            (lo.min(x[i]), hi.max(x[i]))
        });
    // x ~ a cos(wt) + b sin(wt) = A cos(wt + phase) with A cos(phase) = a, -A sin(phase) = b.
    Some(Bending {
        amplitude: 0.5 * (hi - lo),
        sinusoidality: ((a * a + b * b) / 2.0 / var).min(1.0),
        phase: (-b).atan2(a),
    })
}

/// Wavelength (body lengths) and direction from the phase of one oscillation at several body
/// positions: the least-squares slope of the unwrapped phase against position. For a wave
/// `cos(omega t - 2 pi s / lambda)` the phase falls along the body (head to tail).
pub fn wavelength_from_phases(positions: &[f64], phases: &[f64]) -> Option<(f64, WaveDirection)> {
    if positions.len() != phases.len()
        || positions.len() < 2
        || phases.iter().any(|p| !p.is_finite())
    {
        return None;
    }
    let mut un = Vec::with_capacity(phases.len());
    un.push(phases[0]);
    for w in phases.windows(2) {
        let d = (w[1] - w[0] + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        let last = *un.last().expect("not empty");
        un.push(last + d);
    }
    let slope = slope_of(positions, &un)?;
    if slope == 0.0 {
        return Some((f64::INFINITY, WaveDirection::None));
    }
    let dir = if slope < 0.0 {
        WaveDirection::HeadToTail
    } else {
        WaveDirection::TailToHead
    };
    Some((std::f64::consts::TAU / slope.abs(), dir))
}

fn slope_of(x: &[f64], y: &[f64]) -> Option<f64> {
    let n = x.len() as f64;
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    if !(sxx > 0.0) {
        return None;
    }
    let s = sxy / sxx;
    s.is_finite().then_some(s)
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

/// Samples per sigma at which the harmonic path evaluates the muscle filter's gain, at least.
const MIN_TAPS_PER_SIGMA: f64 = 40.0;

/// Fourier coefficients of `relu(v_V) - relu(v_D)` at the head's harmonics over whole cycles,
/// times the muscle filter's gain: the periodic bending drive without filtering series.
fn harmonic_bending(
    isa: Isa,
    traj: &Potentials<'_>,
    pairs: &[(Option<usize>, Option<usize>)],
    period: f64,
    t_min: f64,
    muscles: &MuscleConfig,
    out: &mut [PairMetrics],
) {
    let n = traj.len();
    if n < 3 {
        return;
    }
    let t = &traj.t;
    let dt = (t[n - 1] - t[0]) / (n - 1) as f64;
    if !(dt > 0.0) {
        return;
    }
    // The muscle filter's gain, sampled at the trajectory's spacing or at 40 samples per sigma
    // where that is finer (the default model's own grid): on the model's grid exactly what the
    // muscle stage applies, and on a coarser metrics grid (sweeps) still the fine-grid gain, not
    // the aliased gain of a kernel with few taps.
    let sigma = muscles.sigma;
    let per_sigma = (sigma / dt).max(MIN_TAPS_PER_SIGMA);
    let filter = GaussianFilter::new(per_sigma, muscles.truncate);
    let tap = sigma / per_sigma;
    let cycles = ((t[n - 1] - t_min) / period).floor();
    if !(cycles >= 1.0) {
        return;
    }
    let t_stop = t_min + cycles * period;
    let omega = std::f64::consts::TAU / period;
    // Enough harmonics for the filtered drive to be resolved to 1e-7 of its fundamental's gain.
    let max_h = if sigma > 0.0 {
        ((2.0 * 16.0f64.ln() * 2.0).sqrt() / (omega * sigma)).ceil() as usize + 1
    } else {
        64
    };
    let harmonics = max_h.clamp(4, 64);
    let gain: Vec<f64> = (1..=harmonics)
        .map(|h| filter.gain(h as f64 * omega * tap))
        .collect();
    let lo = t.partition_point(|&x| x < t_min);
    let hi = t.partition_point(|&x| x <= t_stop + 1e-9 * period);
    if hi < lo + 3 {
        return;
    }
    let mut re = vec![0.0; harmonics];
    let mut im = vec![0.0; harmonics];
    // cos and sin of every harmonic h w t, by the angle-addition recurrence from the
    // fundamental's (sin, cos). They are the same for every pair, so they are tabulated once; each
    // pair's projection is then a plain multiply-add over the harmonics (the same operations in
    // the same order as running the recurrence per pair, so the same bits).
    fn harmonic_table(fundamental: impl Iterator<Item = (f64, f64)>, harmonics: usize) -> Vec<f64> {
        let (lower, _) = fundamental.size_hint();
        let mut table = Vec::with_capacity(lower * 2 * harmonics);
        for (s1, c1) in fundamental {
            let (mut c, mut s) = (c1, s1);
            for _ in 0..harmonics {
                table.push(c);
                table.push(s);
                let cn = c * c1 - s * s1;
                s = s * c1 + c * s1;
                c = cn;
            }
        }
        table
    }
    // Trapezoid weights and harmonics at every sample of the window, and on the reconstruction
    // grid of one period.
    let weights: Vec<f64> = (lo..hi)
        .map(|i| {
            let left = if i > lo { t[i] - t[i - 1] } else { 0.0 };
            let right = if i + 1 < hi { t[i + 1] - t[i] } else { 0.0 };
            0.5 * (left + right)
        })
        .collect();
    let sample_cs = harmonic_table((lo..hi).map(|i| (omega * t[i]).sin_cos()), harmonics);
    let m = 720;
    let grid_cs = harmonic_table(
        (0..m).map(|j| (std::f64::consts::TAU * j as f64 / m as f64).sin_cos()),
        harmonics,
    );
    // The weighted drive `w_i x_i` of every pair over the window (none for a pair with a
    // non-finite sample), then all pairs' projections on the harmonics: `sum_i w_i x_i cs_ij`
    // for each column `j` of the table (cos and sin of each harmonic), summed in sample order.
    // Running over the samples once for a few pairs at a time keeps their sums side by side in
    // cache and vectorises over the table's columns.
    // The drive is relu(v_V) - relu(v_D); a missing neuron contributes 0.
    let none = vec![0.0; hi - lo];
    let drive: Vec<Option<Vec<f64>>> = pairs
        .iter()
        .map(|&(iv, id)| {
            let series = |k: Option<usize>| k.map_or(&none[..], |k| &traj.v[k][lo..hi]);
            let (vs, ds) = (series(iv), series(id));
            let mut finite = true;
            let d: Vec<f64> = vs
                .iter()
                .zip(ds)
                .zip(&weights)
                .map(|((a, b), w)| {
                    let x = a.max(0.0) - b.max(0.0);
                    finite &= x.is_finite();
                    w * x
                })
                .collect();
            finite.then_some(d)
        })
        .collect();
    let mut w_sum = 0.0;
    for &w in &weights {
        w_sum += w;
    }
    let width = 2 * harmonics;
    let mut projection = vec![0.0; pairs.len() * width];
    for first in (0..pairs.len()).step_by(4) {
        let block: Vec<(usize, &[f64])> = (first..(first + 4).min(pairs.len()))
            .filter_map(|k| drive[k].as_deref().map(|d| (k, d)))
            .collect();
        kernels::project(isa, &sample_cs, width, &block, &mut projection);
    }
    for (k, acc) in projection.chunks_exact(width).enumerate() {
        if drive[k].is_none() || !(w_sum > 0.0) {
            continue;
        }
        for h in 0..harmonics {
            re[h] = acc[2 * h];
            im[h] = acc[2 * h + 1];
        }
        // x ~ sum_h a_h cos(h w t) + b_h sin(h w t), then filtered: times gain_h.
        let a: Vec<f64> = (0..harmonics)
            .map(|h| 2.0 * re[h] / w_sum * gain[h])
            .collect();
        let b: Vec<f64> = (0..harmonics)
            .map(|h| 2.0 * im[h] / w_sum * gain[h])
            .collect();
        let power: f64 = a.iter().zip(&b).map(|(a, b)| (a * a + b * b) / 2.0).sum();
        let (mut mn, mut mx) = (f64::INFINITY, f64::NEG_INFINITY);
        for cs in grid_cs.chunks_exact(2 * harmonics) {
            let mut y = 0.0;
            for h in 0..harmonics {
                y += a[h] * cs[2 * h] + b[h] * cs[2 * h + 1];
            }
            mn = mn.min(y);
            mx = mx.max(y);
        }
        let p = &mut out[k];
        if power > 0.0 {
            p.bending_amplitude = Some(0.5 * (mx - mn));
            p.sinusoidality = Some(((a[0] * a[0] + b[0] * b[0]) / 2.0 / power).min(1.0));
            p.bending_phase = Some((-b[0]).atan2(a[0]));
        } else {
            p.bending_amplitude = Some(0.0);
        }
    }
}

/// Kernels wider than this (in samples) are applied to the whole series at once (the filter's
/// FFT path) rather than summed directly at the sampled points. Narrower ones keep the direct
/// sums, whose bits are the same on every architecture (the fingerprints of
/// `crates/undulate-sweep/tests/it/same_bits_everywhere.rs` hold under qemu on aarch64 too).
const WIDE_KERNEL: usize = 16 * undulate_body::filter::FFT_RADIUS;

/// For an unlocked chain: the bending amplitude of the filtered drive in the window, directly. No
/// sinusoidality or phase: a pair that skips beats has no single fundamental (projected on its
/// mean firing rate, a 37.7/75 alternation shows almost no power), so they stay undefined.
fn direct_bending(
    isa: Isa,
    traj: &Potentials<'_>,
    pairs: &[(Option<usize>, Option<usize>)],
    t_min: f64,
    muscles: &MuscleConfig,
    out: &mut [PairMetrics],
) {
    let n = traj.len();
    if n < 3 {
        return;
    }
    let dt = (traj.t[n - 1] - traj.t[0]) / (n - 1) as f64;
    if !(dt > 0.0) {
        return;
    }
    let lo = traj.t.partition_point(|&x| x < t_min);
    if lo >= n {
        return;
    }
    let filter = GaussianFilter::new(muscles.sigma / dt, muscles.truncate);
    let mut x = vec![0.0; n];
    let mut filtered = Vec::with_capacity(n);
    let none = vec![0.0; n];
    for (k, &(iv, id)) in pairs.iter().enumerate() {
        // relu(v_V) - relu(v_D); a missing neuron contributes 0.
        let series = |k: Option<usize>| k.map_or(&none[..], |k| traj.v[k]);
        for ((x, a), b) in x.iter_mut().zip(series(iv)).zip(series(id)) {
            *x = a.max(0.0) - b.max(0.0);
        }
        if x.iter().any(|v| !v.is_finite()) {
            continue;
        }
        // The filtered drive is smooth on the scale of sigma: look for its extremes every few
        // samples, then refine each at full resolution around the best coarse sample.
        let stride = ((filter.sigma() / 8.0).floor() as usize).max(1);
        let (mut imin, mut imax) = (lo, lo);
        let (mut vmin, mut vmax) = (f64::INFINITY, f64::NEG_INFINITY);
        let mut visit = |i: usize, v: f64| {
            if v < vmin {
                (vmin, imin) = (v, i);
            }
            if v > vmax {
                (vmax, imax) = (v, i);
            }
        };
        if stride == 1 {
            // Every sample: the interior eight at a time (the same values as `at`, faster), in
            // one pass on the vector path, then visited in order.
            let r = filter.radius();
            let first = lo.max(r);
            let blocks = if first + 7 + r < n {
                (n - r - first) / 8
            } else {
                0
            };
            filter.interior_blocks_on(isa, &x, first, blocks, &mut filtered);
            let mut i = lo;
            while i < n {
                if i >= first && i < first + 8 * blocks {
                    visit(i, filtered[i - first]);
                } else {
                    visit(i, filter.at(&x, i));
                }
                i += 1;
            }
        } else if filter.radius() > WIDE_KERNEL {
            // A kernel this wide (a short run on a fine grid) costs O(radius) a sample summed
            // directly: the whole series by the filter's FFT path instead, then every sample.
            let whole = filter.apply(&x);
            for (i, &v) in whole.iter().enumerate().skip(lo) {
                visit(i, v);
            }
        } else {
            for i in (lo..n).step_by(stride).chain(std::iter::once(n - 1)) {
                visit(i, filter.at(&x, i));
            }
        }
        if filter.radius() <= WIDE_KERNEL {
            for i in imin.saturating_sub(stride).max(lo)..(imin + stride + 1).min(n) {
                vmin = vmin.min(filter.at(&x, i));
            }
            for i in imax.saturating_sub(stride).max(lo)..(imax + stride + 1).min(n) {
                vmax = vmax.max(filter.at(&x, i));
            }
        }
        if vmax >= vmin {
            out[k].bending_amplitude = Some(0.5 * (vmax - vmin));
        }
    }
}

/// The harmonic projection, the wave analysis's own wide loop, written with
/// [`undulate_core::simd`]'s explicit vectors and compiled for each instruction-set path (the
/// crate is built for the baseline, so left to the compiler it would run two lanes wide). It does
/// the same IEEE operations in the same order on every path, so all give the same bits. (The
/// muscle filter's wide loop belongs to [`undulate_body::filter`].)
mod kernels {
    use undulate_core::isa::Isa;
    use undulate_core::simd::{Lane, Simd};

    /// Eight values of `s` from `k` as one vector.
    /// # Safety
    /// The CPU runs `V`'s instructions; `k + 8 <= s.len()` is checked.
    #[inline(always)]
    unsafe fn load8<V: Simd>(s: &[f64], k: usize) -> V {
        let eight: &Lane = s[k..k + 8].try_into().expect("eight values");
        // SAFETY: the caller's promise about the CPU.
        unsafe { V::load(eight) }
    }

    /// For each `(k, d)` of `block` and each column `j` of the table `cs` (rows of `width`, one
    /// per sample): `projection[k width + j] += d[i] cs[i][j]` over the samples `i` in order.
    pub(super) fn project(
        isa: Isa,
        cs: &[f64],
        width: usize,
        block: &[(usize, &[f64])],
        projection: &mut [f64],
    ) {
        undulate_core::dispatch!(
            isa,
            project_with(cs: &[f64], width: usize, block: &[(usize, &[f64])], projection: &mut [f64])
        )
    }

    /// # Safety
    /// The CPU runs `V`'s instructions.
    #[inline(always)]
    unsafe fn project_with<V: Simd>(
        cs: &[f64],
        width: usize,
        block: &[(usize, &[f64])],
        projection: &mut [f64],
    ) {
        let vector = width / 8 * 8;
        for (ii, row) in cs.chunks_exact(width).enumerate() {
            for &(k, d) in block {
                let a = d[ii];
                let acc = &mut projection[k * width..(k + 1) * width];
                // SAFETY (all vector operations): the caller's promise about the CPU.
                unsafe {
                    let av = V::splat(a);
                    let mut j = 0;
                    while j < vector {
                        let s: &mut Lane = (&mut acc[j..j + 8]).try_into().expect("eight");
                        V::load(s).add(av.mul(load8::<V>(row, j))).store(s);
                        j += 8;
                    }
                }
                for j in vector..width {
                    acc[j] += a * row[j];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::TAU;

    #[test]
    fn hysteresis_ignores_ripple() {
        let t: Vec<f64> = (0..2001).map(|i| i as f64 * 0.01).collect();
        // A slow sine plus ripple that crosses zero many times near each upward crossing.
        let x: Vec<f64> = t
            .iter()
            .map(|t| (TAU * t / 5.0).sin() + 0.05 * (TAU * t * 20.0).sin())
            .collect();
        let c = crossings(&t, &x, None, 0.0, 0.5, 0.0);
        assert_eq!(c.len(), 3, "{c:?}");
    }

    #[test]
    fn relative_phase_wraps() {
        let a: Vec<f64> = (0..20).map(|i| i as f64 * 10.0).collect();
        let b: Vec<f64> = a.iter().map(|x| x + 9.5).collect();
        let (m, s) = relative_phase(&a, &b, 10.0).unwrap();
        assert!((m + 0.05).abs() < 1e-12 && s < 1e-6, "{m} {s}");
    }

    #[test]
    fn wavelength_of_a_pure_wave() {
        let pos: Vec<f64> = (0..12).map(|k| (k as f64 + 0.5) / 12.0).collect();
        let ph: Vec<f64> = pos
            .iter()
            .map(|s| (1.0 - TAU * s / 0.8).rem_euclid(TAU) - std::f64::consts::PI)
            .collect();
        let (l, d) = wavelength_from_phases(&pos, &ph).unwrap();
        assert!((l - 0.8).abs() < 1e-12);
        assert_eq!(d, WaveDirection::HeadToTail);
    }

    /// The block-skipping detector finds exactly what a sample-by-sample one finds, NaNs,
    /// infinities, ripples and series of every length included.
    #[test]
    fn block_skipping_finds_the_same_crossings_as_the_plain_scan() {
        fn plain(t: &[f64], x: &[f64], thr: f64, hyst: f64, t_min: f64) -> Vec<f64> {
            let n = t.len().min(x.len());
            let (mut out, mut armed, low) = (Vec::new(), false, thr - hyst.abs());
            for i in 0..n {
                let xi = x[i];
                if !xi.is_finite() {
                    armed = false;
                    continue;
                }
                if xi < low {
                    armed = true;
                }
                if armed && i + 1 < n && xi < thr && x[i + 1] >= thr && x[i + 1].is_finite() {
                    armed = false;
                    if t[i + 1] >= t_min {
                        let tc = refine(t, x, i, None, thr);
                        if tc >= t_min {
                            out.push(tc);
                        }
                    }
                }
            }
            out
        }
        let mut seed = 12345u64;
        let mut rand = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut found = 0;
        for len in [0, 1, 2, 15, 16, 17, 33, 100, 1000] {
            for trial in 0..20 {
                let t: Vec<f64> = (0..len).map(|i| i as f64 * 0.1).collect();
                let x: Vec<f64> = (0..len)
                    .map(|i| {
                        let u = rand();
                        if trial % 4 == 1 && u < 0.01 {
                            f64::NAN
                        } else if trial % 4 == 2 && u < 0.01 {
                            f64::INFINITY
                        } else {
                            (i as f64 * 0.05 * (1.0 + trial as f64)).sin() + 0.3 * (rand() - 0.5)
                        }
                    })
                    .collect();
                let t_min = if trial % 2 == 0 {
                    0.0
                } else {
                    len as f64 * 0.03
                };
                let want = plain(&t, &x, 0.1, 0.4, t_min);
                let got = crossings(&t, &x, None, 0.1, 0.4, t_min);
                assert_eq!(got.len(), want.len(), "len {len} trial {trial}");
                for (a, b) in got.iter().zip(&want) {
                    assert_eq!(a.to_bits(), b.to_bits());
                }
                found += want.len();
            }
        }
        assert!(found > 100, "{found}");
    }

    #[test]
    fn every_instruction_set_path_gives_the_same_bits() {
        // (The muscle filter's paths are tested in `undulate_body::filter`.)
        let table: Vec<f64> = (0..40 * 21).map(|i| (i as f64 * 0.71).cos()).collect();
        let drives: Vec<Vec<f64>> = (0..3)
            .map(|k| {
                (0..40)
                    .map(|i| ((i * (k + 3)) % 17) as f64 * 0.1 - 0.8)
                    .collect()
            })
            .collect();
        let block: Vec<(usize, &[f64])> = drives.iter().map(|d| &d[..]).enumerate().collect();
        let mut reference: Option<Vec<f64>> = None;
        for isa in Isa::available() {
            // Width 21: two whole vectors and a remainder.
            let mut projection = vec![0.5; 3 * 21];
            kernels::project(isa, &table, 21, &block, &mut projection);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            match &reference {
                None => reference = Some(projection),
                Some(p) => assert_eq!(bits(p), bits(&projection), "{isa:?} projection"),
            }
        }
        // The projection is the plain sum in sample order.
        let p = reference.unwrap();
        for (k, d) in drives.iter().enumerate() {
            for j in 0..21 {
                let mut s = 0.5;
                for i in 0..40 {
                    s += d[i] * table[i * 21 + j];
                }
                assert_eq!(s.to_bits(), p[k * 21 + j].to_bits());
            }
        }
        // Whole runs, an unlocked chain (the filter) and a locked one (the projections).
        for gap in ["coupling.gap=0.05", "coupling.gap=0.07"] {
            let model = undulate_core::Model::load(
                None,
                &[gap, "simulation.t_end=1000", "simulation.samples=2001"],
            )
            .unwrap();
            let run = undulate_core::simulate(&model).unwrap();
            let opts = WaveOptions::default();
            let (net, mus) = (&run.network, &model.muscles);
            let base = WaveMetrics::from_run_on(Isa::Baseline, &run.trajectory, net, mus, &opts);
            assert_eq!(base.all_locked, gap.ends_with("0.07"), "{gap}");
            for isa in Isa::available() {
                let m = WaveMetrics::from_run_on(isa, &run.trajectory, net, mus, &opts);
                assert_eq!(format!("{m:?}"), format!("{base:?}"), "{gap} {isa:?}");
            }
        }
    }
}

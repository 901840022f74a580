//! The chaos toolkit: the markers of chaos as the field measures them on a series, each by its
//! own module, and [`analyze`], which runs them all on one delay embedding and gives one verdict.
//!
//! * the largest exponent and its divergence curves: [`crate::lyapunov::estimate_series`]
//!   (Rosenstein and Kantz in their scaling regions, with the embedding chosen by
//!   [`crate::embedding`]);
//! * [`dimension`]: the correlation dimension (Grassberger-Procaccia, Theiler window, scaling
//!   region);
//! * [`spectrum`]: the Lyapunov spectrum from local Jacobians (Eckmann-Ruelle / Sano-Sawada) and
//!   the Kaplan-Yorke dimension;
//! * [`surrogates`]: IAAFT surrogates, the nonlinear prediction error, a rank p-value;
//! * [`zero_one`]: the Gottwald-Melbourne 0-1 test;
//! * [`recurrence`]: recurrence rate, determinism, laminarity and the recurrence plot.
//!
//! The verdict ([`analyze`]): `"noise"` when neighbours are unrelated as soon as the delay
//! vectors are new (the estimator's noise verdict), or when the series cannot be told from its
//! linear surrogates (a straight divergence of neighbours in coloured noise is not chaos);
//! `"periodic / not chaotic"` when the divergence curve shows no exponential separation that
//! mixes neighbours (a cycle or torus); `"chaotic"` when it does and the surrogates are rejected,
//! and also where the curve has no straight stretch at all but rises [`FALLBACK_RISE`]
//! e-foldings to the level of unrelated points, the 0-1 test says not regular and the surrogates
//! are rejected (the exponent then Kantz's, else the spectrum's: `lyapunov_max_from`). The
//! dimension, the spectrum and the recurrence measures are reported beside it, and the reason
//! says where they disagree. Before any of it the observation noise is estimated and, where it
//! is high enough, reduced ([`noise`]); the surrogate test is of the series as given.

pub mod dimension;
pub mod multivariate;
pub mod noise;
pub mod recurrence;
pub mod spectrum;
pub mod surrogates;
pub mod zero_one;

use crate::lyapunov::series::{check_series_options, choose_embedding, estimate_series_on};
use crate::lyapunov::{LyapunovError, SeriesEstimate, SeriesOptions, estimate_series};
use serde::Serialize;

pub use dimension::CorrelationDimension;
pub use multivariate::{JointReport, analyze_joint};
pub use noise::NoiseReduction;
pub use recurrence::Recurrence;
pub use spectrum::SpectrumEstimate;
pub use surrogates::SurrogateTest;
pub use zero_one::ZeroOne;

/// The 0-1 test's `K` above which a series is called not regular.
pub const ZERO_ONE_CHAOS: f64 = 0.8;

/// The rise (e-foldings after the first step) a divergence curve without a straight stretch
/// needs before the 0-1 test and the surrogates may call it chaos: the panel's maps without
/// one rise by 2.7-4.6, the model's jittery periodic detector series by 0.3-1.9.
pub const FALLBACK_RISE: f64 = 2.0;

/// Whether Rosenstein's curve rises by [`FALLBACK_RISE`] e-foldings after its first step and
/// reaches within [`crate::scaling::MIXING_GAP`] of the level of unrelated points (or of
/// unrelated points at the same phase, where lower).
fn mixes(l: &SeriesEstimate) -> bool {
    let finite: Vec<f64> = l
        .divergence
        .iter()
        .copied()
        .take_while(|v| v.is_finite())
        .collect();
    if finite.len() < 2 {
        return false;
    }
    let top = finite[1..]
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    top - finite[1] >= FALLBACK_RISE
        && top >= l.random_level.min(l.phase_level) - crate::scaling::MIXING_GAP
}

/// The power of time Rosenstein's curve must outgrow somewhere (its steepest octave,
/// [`growth_power`]) before the fallback verdict may call it chaos. A limit cycle whose phase
/// diffuses under dynamical noise separates neighbours like `sqrt(t)` (power 0.5), one whose
/// neighbouring orbits turn at different rates (shear, a torus) like `t` (power 1); an
/// exponential separation `e^(lambda t)` has the local power `lambda t`, which grows until the
/// neighbours mix. Real curves are steeper than those ideal powers where the noise floor and
/// the cycle's uneven speed bend them, so the limit lies between the fastest known noisy cycle
/// or torus (the panel's `noisy_cycles_are_not_chaos` asserts that none outgrows it) and the
/// slowest chaotic series the fallback decides; docs/chaos.md has the table of both.
pub const FALLBACK_POWER: f64 = 1.3;

/// The steepest growth of Rosenstein's curve as a power of time: the largest
/// `(y(2k) - y(k)) / ln 2` (the local slope of `ln d` against `ln t` over one octave of time)
/// for `k` from one delay (on a sampled flow the curve wiggles with the orbit's rotation within
/// a delay; on a map one step) while `2k` has not passed the curve's top. `NaN` when the curve is
/// too short for one octave.
pub fn growth_power(l: &SeriesEstimate) -> f64 {
    let finite: Vec<f64> = l
        .divergence
        .iter()
        .copied()
        .take_while(|v| v.is_finite())
        .collect();
    let Some(top_at) = (1..finite.len()).max_by(|&a, &b| finite[a].total_cmp(&finite[b])) else {
        return f64::NAN;
    };
    (l.lag.max(1)..=top_at / 2)
        .map(|k| (finite[2 * k] - finite[k]) / std::f64::consts::LN_2)
        .fold(f64::NAN, f64::max)
}

/// Settings of [`analyze`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ChaosOptions {
    /// The largest exponent's estimator (and through it the embedding: `emb_dim`, `lag`,
    /// `min_tsep`, each chosen from the data when `None`).
    pub series: SeriesOptions,
    /// Surrogates drawn.
    pub surrogates: usize,
    /// Significance level of the surrogate test.
    pub alpha: f64,
    /// Seed of the surrogates and of the 0-1 test's frequencies.
    pub seed: u64,
    /// Relative spread of local slopes allowed in the correlation sum's scaling region.
    pub dimension_tolerance: f64,
}

impl Default for ChaosOptions {
    fn default() -> Self {
        ChaosOptions {
            series: SeriesOptions::default(),
            surrogates: 19,
            alpha: 0.05,
            seed: 29,
            dimension_tolerance: 0.1,
        }
    }
}

/// The whole report: the JSON of `undulate chaos --json` and of `undulate.chaos` in Python.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChaosReport {
    /// Largest exponent per time unit (Rosenstein in the scaling region; see
    /// `lyapunov_max_from`).
    pub lyapunov_max: f64,
    /// Which estimate `lyapunov_max` is: `"rosenstein"` (his curve's scaling region), or, where
    /// that curve has no straight stretch but the 0-1 test and the surrogates say chaos,
    /// `"kantz"` (Kantz's curve's scaling region) or, where that has none, `"spectrum"` (the
    /// spectrum's largest).
    pub lyapunov_max_from: &'static str,
    /// The spectrum from local Jacobians, per time unit, largest first.
    pub lyapunov_spectrum: Vec<f64>,
    /// Kaplan-Yorke dimension of that spectrum.
    pub kaplan_yorke_dimension: f64,
    /// Correlation dimension, `None` where the correlation sum has no scaling region.
    pub correlation_dimension: Option<f64>,
    /// The surrogate test.
    pub surrogates: SurrogateTest,
    /// The 0-1 test.
    pub zero_one: ZeroOne,
    /// Recurrence quantification.
    pub recurrence: Recurrence,
    /// The steepest growth of Rosenstein's curve as a power of time ([`growth_power`]): where
    /// the curve has no straight stretch, the fallback verdict asks for more than
    /// [`FALLBACK_POWER`] (faster than any drift of a noisy cycle).
    pub divergence_growth_power: f64,
    /// `"chaotic"`, `"periodic / not chaotic"` or `"noise"`.
    pub verdict: &'static str,
    /// Why, in words.
    pub reason: String,
    /// Sampling interval of the series.
    pub dt: f64,
    /// Samples analysed.
    pub samples: usize,
    /// The observation-noise level and the noise reduction applied before estimating
    /// ([`noise`]).
    pub noise: NoiseReduction,
    /// The largest exponent's estimate in full (embedding, curves, Kantz).
    pub largest: SeriesEstimate,
    /// The correlation sum in full.
    pub dimension: Option<CorrelationDimension>,
    /// The spectrum in full.
    pub spectrum: Option<SpectrumEstimate>,
}

/// The options' own checks: at least one surrogate, `alpha` and `dimension_tolerance` in (0, 1).
fn check_options(opts: &ChaosOptions) -> Result<(), LyapunovError> {
    if opts.surrogates == 0 {
        return Err(LyapunovError::Input(
            "surrogates = 0: the surrogate test needs at least one".into(),
        ));
    }
    if !(opts.alpha > 0.0 && opts.alpha < 1.0) {
        return Err(LyapunovError::Input(format!(
            "alpha = {} must be between 0 and 1",
            opts.alpha
        )));
    }
    if !(opts.dimension_tolerance > 0.0 && opts.dimension_tolerance < 1.0) {
        return Err(LyapunovError::Input(format!(
            "dimension_tolerance = {} must be between 0 and 1",
            opts.dimension_tolerance
        )));
    }
    Ok(())
}

/// The verdict and its reason, and the largest exponent with the estimate it comes from: the
/// divergence curve's verdict, checked against the surrogates, and where the curve has no straight
/// stretch the fallback (the 0-1 test, the surrogates and the separation's growth power).
fn decide(
    largest: &SeriesEstimate,
    surrogates: &SurrogateTest,
    zero_one: &ZeroOne,
    spectrum_max: f64,
    power: f64,
) -> (&'static str, String, f64, &'static str) {
    let mut lyapunov_max = largest.lyapunov_max;
    let mut lyapunov_max_from = "rosenstein";
    let (verdict, reason) = match largest.verdict {
        "noise / no scaling region" => ("noise", largest.verdict_reason.clone()),
        "chaotic" if !surrogates.rejected => (
            "noise",
            format!(
                "{}, but the series is predicted no better than its linear surrogates \
                 (prediction error {:.3}, p = {:.3} over {} IAAFT surrogates): it cannot be \
                 told from linear noise",
                largest.verdict_reason, surrogates.statistic, surrogates.p_value, surrogates.count
            ),
        ),
        "chaotic" => (
            "chaotic",
            format!(
                "{}; the linear surrogates are rejected (p = {:.3}); 0-1 test K = {:.2}",
                largest.verdict_reason, surrogates.p_value, zero_one.k
            ),
        ),
        // No straight stretch of Rosenstein's curve: with two positive exponents, or a map whose
        // neighbours mix within a few steps, its rise bends from the start. If it still rises by
        // FALLBACK_RISE e-foldings to where unrelated points are (a periodic signal with jitter
        // or phase noise stays below one or the other), the independent markers decide: the 0-1 test says the series is not regular, the surrogates that it is
        // not linear noise. The exponent is Kantz's in his curve's scaling region (averaging a
        // neighbourhood, his curve bends less), else the spectrum's largest (local Jacobians
        // need no straight stretch, but noise inflates them more).
        // A noisy limit cycle also mixes without a straight stretch (its phase diffuses), and
        // its series is not regular and not linear noise either: what tells them apart is how
        // fast the separation grows, exponentially or no faster than a power of time
        // (FALLBACK_POWER).
        _ if largest.scaling_region.is_none()
            && mixes(largest)
            && zero_one.k > ZERO_ONE_CHAOS
            && surrogates.rejected
            && power > FALLBACK_POWER
            && (largest.kantz.scaling_region.is_some_and(|r| r.slope > 0.0)
                || spectrum_max > 0.0) =>
        {
            let how = if largest.kantz.scaling_region.is_some_and(|r| r.slope > 0.0) {
                lyapunov_max = largest.kantz.lyapunov_max;
                lyapunov_max_from = "kantz";
                "Kantz's curve in its scaling region"
            } else {
                lyapunov_max = spectrum_max;
                lyapunov_max_from = "spectrum";
                "the largest exponent of the spectrum from local Jacobians"
            };
            (
                "chaotic",
                format!(
                    "{}; but it grows faster than a power of time (locally as t^{power:.2}, \
                     over {FALLBACK_POWER}), the 0-1 test says not regular (K = {:.2} > \
                     {ZERO_ONE_CHAOS}) and the linear surrogates are rejected (p = {:.3}): \
                     chaotic, the exponent from {how}",
                    largest.verdict_reason, zero_one.k, surrogates.p_value
                ),
            )
        }
        _ if largest.scaling_region.is_none()
            && mixes(largest)
            && zero_one.k > ZERO_ONE_CHAOS
            && surrogates.rejected =>
        {
            (
                "periodic / not chaotic",
                format!(
                    "{}; the 0-1 test says not regular (K = {:.2}) and the linear surrogates \
                     are rejected (p = {:.3}), but the separation grows no faster than t^{power:.2} \
                     (at most {FALLBACK_POWER}; exponential growth outgrows every power): a \
                     cycle or torus whose phase diffuses or drifts under noise, not chaos",
                    largest.verdict_reason, zero_one.k, surrogates.p_value
                ),
            )
        }
        _ => (
            "periodic / not chaotic",
            format!("{}; 0-1 test K = {:.2}", largest.verdict_reason, zero_one.k),
        ),
    };
    (verdict, reason, lyapunov_max, lyapunov_max_from)
}

/// Every marker of chaos of `x` sampled every `dt`, on one embedding, with a verdict (module
/// docs).
pub fn analyze(x: &[f64], dt: f64, opts: &ChaosOptions) -> Result<ChaosReport, LyapunovError> {
    check_options(opts)?;
    // The noise level is read on the embedding the series as given asks for.
    let so = &opts.series;
    check_series_options(x, dt, so)?;
    let chosen = choose_embedding(x, so)?;
    let (clean, noise) = noise::reduce(x, chosen.emb, chosen.lag, chosen.min_tsep);
    let y = &clean[..];
    // Where the noise reduction left every sample as it was, the embedding chosen on them is the
    // one the estimate would choose again.
    let unchanged = y.len() == x.len() && y.iter().zip(x).all(|(a, b)| a.to_bits() == b.to_bits());
    let largest = if unchanged {
        estimate_series_on(y, dt, so, chosen)?
    } else {
        estimate_series(y, dt, so)?
    };
    let (emb, lag, tsep) = (largest.emb_dim, largest.lag, largest.min_tsep);
    let dimension = dimension::correlation_dimension(y, emb, lag, tsep, opts.dimension_tolerance);
    let spec = spectrum::spectrum(y, dt, emb, lag, tsep, None);
    // The surrogate test is of the data as measured.
    let surrogates = surrogates::surrogate_test(
        x,
        emb,
        lag,
        tsep,
        lag,
        opts.surrogates,
        opts.alpha,
        opts.seed,
    );
    let zero_one = zero_one::zero_one(y, lag, opts.seed);
    let recurrence =
        recurrence::recurrence(y, emb, lag, lag.div_ceil(4), tsep).ok_or_else(|| {
            LyapunovError::Input(format!(
                "{} samples are too few for a recurrence plot",
                x.len()
            ))
        })?;
    let spectrum_max = spec
        .as_ref()
        .and_then(|s| s.exponents.first().copied())
        .unwrap_or(f64::NAN);
    let power = growth_power(&largest);
    let (verdict, reason, lyapunov_max, lyapunov_max_from) =
        decide(&largest, &surrogates, &zero_one, spectrum_max, power);
    let (lyapunov_spectrum, kaplan_yorke_dimension) = match &spec {
        Some(s) => (s.exponents.clone(), s.kaplan_yorke_dimension),
        None => (Vec::new(), f64::NAN),
    };
    Ok(ChaosReport {
        lyapunov_max,
        lyapunov_max_from,
        lyapunov_spectrum,
        kaplan_yorke_dimension,
        correlation_dimension: dimension.as_ref().and_then(|d| d.dimension),
        surrogates,
        zero_one,
        recurrence,
        divergence_growth_power: power,
        verdict,
        reason,
        dt,
        samples: x.len(),
        noise,
        largest,
        dimension,
        spectrum: spec,
    })
}

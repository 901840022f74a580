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
//! mixes neighbours (a cycle or torus); `"chaotic"` when it does and the surrogates are rejected.
//! The 0-1 test, the dimension, the spectrum and the recurrence measures are reported beside it,
//! and the reason says where they disagree.

pub mod dimension;
pub mod recurrence;
pub mod spectrum;
pub mod surrogates;
pub mod zero_one;

use crate::lyapunov::{LyapunovError, SeriesEstimate, SeriesOptions, estimate_series};
use serde::Serialize;

pub use dimension::CorrelationDimension;
pub use recurrence::Recurrence;
pub use spectrum::SpectrumEstimate;
pub use surrogates::SurrogateTest;
pub use zero_one::ZeroOne;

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
    /// Largest exponent per time unit (Rosenstein in the scaling region).
    pub lyapunov_max: f64,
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
    /// `"chaotic"`, `"periodic / not chaotic"` or `"noise"`.
    pub verdict: &'static str,
    /// Why, in words.
    pub reason: String,
    /// Sampling interval of the series.
    pub dt: f64,
    /// Samples analysed.
    pub samples: usize,
    /// The largest exponent's estimate in full (embedding, curves, Kantz).
    pub largest: SeriesEstimate,
    /// The correlation sum in full.
    pub dimension: Option<CorrelationDimension>,
    /// The spectrum in full.
    pub spectrum: Option<SpectrumEstimate>,
}

/// Every marker of chaos of `x` sampled every `dt`, on one embedding, with a verdict (module
/// docs).
pub fn analyze(x: &[f64], dt: f64, opts: &ChaosOptions) -> Result<ChaosReport, LyapunovError> {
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
    let largest = estimate_series(x, dt, &opts.series)?;
    let (emb, lag, tsep) = (largest.emb_dim, largest.lag, largest.min_tsep);
    let dimension = dimension::correlation_dimension(x, emb, lag, tsep, opts.dimension_tolerance);
    let spec = spectrum::spectrum(x, dt, emb, lag, tsep, None);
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
    let zero_one = zero_one::zero_one(x, lag, opts.seed);
    let recurrence =
        recurrence::recurrence(x, emb, lag, lag.div_ceil(4), tsep).ok_or_else(|| {
            LyapunovError::Input(format!(
                "{} samples are too few for a recurrence plot",
                x.len()
            ))
        })?;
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
        _ => (
            "periodic / not chaotic",
            format!("{}; 0-1 test K = {:.2}", largest.verdict_reason, zero_one.k),
        ),
    };
    let (lyapunov_spectrum, kaplan_yorke_dimension) = match &spec {
        Some(s) => (s.exponents.clone(), s.kaplan_yorke_dimension),
        None => (Vec::new(), f64::NAN),
    };
    Ok(ChaosReport {
        lyapunov_max: largest.lyapunov_max,
        lyapunov_spectrum,
        kaplan_yorke_dimension,
        correlation_dimension: dimension.as_ref().and_then(|d| d.dimension),
        surrogates,
        zero_one,
        recurrence,
        verdict,
        reason,
        dt,
        samples: x.len(),
        largest,
        dimension,
        spectrum: spec,
    })
}

//! The series estimate: parameters chosen from the data, the scaling region fitted, Kantz's
//! estimate beside Rosenstein's, and a verdict (the default of `undulate lyapunov`).

use super::rosenstein::check_series;
use super::*;
use crate::delay::*;
use serde::Serialize;

/// Settings of [`estimate_series`]; every `None` is chosen from the data (module docs of
/// [`crate::embedding`], and [`estimate_series`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SeriesOptions {
    /// Embedding dimension (`None`: false nearest neighbours).
    pub emb_dim: Option<usize>,
    /// Delay in samples (`None`: first minimum of the mutual information).
    pub lag: Option<usize>,
    /// Theiler window in samples (`None`: the mean period).
    pub min_tsep: Option<usize>,
    /// Steps the divergence is followed (`None`: doubled from 64 until the curve saturates).
    pub trajectory_len: Option<usize>,
    /// Neighbourhood radius of Kantz's method (`None`: twice the median nearest-neighbour
    /// distance).
    pub kantz_epsilon: Option<f64>,
    /// Relative spread of local slopes allowed inside Rosenstein's scaling region
    /// ([`crate::scaling`]); Kantz's region allows twice it (at most 0.5).
    pub slope_tolerance: f64,
    /// Relative difference above which Rosenstein's and Kantz's estimates are said to disagree.
    pub agreement_tolerance: f64,
}

impl Default for SeriesOptions {
    fn default() -> Self {
        SeriesOptions {
            emb_dim: None,
            lag: None,
            min_tsep: None,
            trajectory_len: None,
            kantz_epsilon: None,
            slope_tolerance: 0.1,
            agreement_tolerance: 0.15,
        }
    }
}

/// Kantz's estimate, part of [`SeriesEstimate`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct KantzEstimate {
    /// Largest exponent per time unit: the slope in the scaling region, or over the whole curve
    /// where there is none.
    pub lyapunov_max: f64,
    /// Standard error of that slope, per time unit.
    pub std_error: f64,
    /// Neighbourhood radius.
    pub epsilon: f64,
    /// `"given"` or `"2 x median nearest-neighbour distance"`.
    pub epsilon_from: &'static str,
    /// Reference points that had at least one neighbour.
    pub references: usize,
    /// The straight part of the curve, `None` where there is none.
    pub scaling_region: Option<ScalingRegion>,
    /// `S(k)`.
    pub divergence: Vec<f64>,
}

/// The result of [`estimate_series`]. Field names shared with [`Rosenstein`] mean the same.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SeriesEstimate {
    /// Largest exponent per time unit (Rosenstein, in the scaling region; over the whole curve
    /// where there is none, and then `verdict` says not to read it as chaos).
    pub lyapunov_max: f64,
    /// The same per sample.
    pub per_sample: f64,
    /// Standard error of the fitted slope, per time unit.
    pub std_error: f64,
    /// `"chaotic"`, `"periodic / not chaotic"` or `"noise / no scaling region"` ([`crate::scaling`]).
    pub verdict: &'static str,
    /// Why, in words.
    pub verdict_reason: String,
    /// Embedding dimension used.
    pub emb_dim: usize,
    /// `"given"` or the rule that chose it ([`crate::embedding`]).
    pub emb_dim_from: &'static str,
    /// False-neighbour fraction for dimensions 1, 2, .. (empty when the dimension was given).
    pub false_neighbours: Vec<f64>,
    /// Delay used, samples.
    pub lag: usize,
    /// `"given"` or the rule that chose it.
    pub lag_from: &'static str,
    /// Theiler window used, samples.
    pub min_tsep: usize,
    /// `"given"` or `"mean_period"`.
    pub min_tsep_from: &'static str,
    /// Steps followed.
    pub trajectory_len: usize,
    /// `"given"`, `"saturated"` (doubled until the curve levelled off) or `"a quarter of the
    /// series"` (the longest tried; the curve had not levelled off).
    pub trajectory_len_from: &'static str,
    /// Rosenstein's scaling region (steps), `None` where there is none.
    pub scaling_region: Option<ScalingRegion>,
    /// The same region in time units from the start of the divergence, `[start, end]`.
    pub scaling_region_time: Option<[f64; 2]>,
    /// Rosenstein's mean log divergence at each step.
    pub divergence: Vec<f64>,
    /// Orbit points followed (Rosenstein).
    pub trajectories: usize,
    /// Smallest initial separation of Rosenstein's pairs, in the series' units: the mean
    /// distance of nearest neighbours once every delay coordinate is new (on noisy data at least
    /// the noise floor). Each reference point is paired with its nearest neighbour at least this
    /// far away.
    pub min_separation: f64,
    /// Mean log distance of unrelated points (pairs a third of the series apart): the level a
    /// chaotic curve mixes up to.
    pub random_level: f64,
    /// The same at the same phase of the oscillation (phase-coherent chaos mixes only up to
    /// it).
    pub phase_level: f64,
    /// How separations were measured: `"plain"` (a map), `"aligned"` (a sampled flow: each
    /// neighbour followed from its closest approach between samples) or `"transverse"` (a
    /// phase-coherent oscillation: across the orbit only).
    pub separation: &'static str,
    /// Kantz's estimate on the same embedding.
    pub kantz: KantzEstimate,
    /// Whether the two estimates are within `agreement_tolerance` of each other (relative to the
    /// larger in magnitude).
    pub estimators_agree: bool,
    /// The tolerance of `estimators_agree`.
    pub agreement_tolerance: f64,
    /// The slope tolerance of the scaling regions.
    pub slope_tolerance: f64,
}

/// Mean log distance after `k = 0..len` steps of each reference point and its nearest neighbour
/// (`refs` and `nb` paired), over the pairs that stay inside the `m` embedded points.
pub(super) fn rosenstein_curve(
    x: &[f64],
    emb: usize,
    lag: usize,
    m: usize,
    refs: &[usize],
    nb: &[usize],
    len: usize,
) -> Vec<f64> {
    divergence_curve(x, emb, lag, m, refs, nb, len, Separation::Plain)
}

/// [`rosenstein_curve`] with the separations measured as `sep` says.
#[allow(clippy::too_many_arguments)]
fn divergence_curve(
    x: &[f64],
    emb: usize,
    lag: usize,
    m: usize,
    refs: &[usize],
    nb: &[usize],
    len: usize,
    sep: Separation,
) -> Vec<f64> {
    let mut curve = Vec::with_capacity(len);
    Divergence::new(x, (emb, lag, m), (refs, nb), sep).extend_to(&mut curve, len);
    curve
}

/// The pairs `(refs, nb)` followed with separation `sep`, each from its closest approach where
/// `sep` is [`Separation::Aligned`]: a divergence curve whose every step is computed on its own,
/// so a longer curve extends a shorter one with the same values.
struct Divergence<'a> {
    x: &'a [f64],
    shape: (usize, usize, usize),
    pairs: (&'a [usize], &'a [usize]),
    taus: Vec<f64>,
    sep: Separation,
}

impl<'a> Divergence<'a> {
    fn new(
        x: &'a [f64],
        (emb, lag, m): (usize, usize, usize),
        (refs, nb): (&'a [usize], &'a [usize]),
        sep: Separation,
    ) -> Self {
        let taus = if sep == Separation::Aligned {
            refs.iter()
                .zip(nb)
                .map(|(&i, &j)| alignment(x, i, j, emb, lag))
                .collect()
        } else {
            vec![0.0; refs.len()]
        };
        Divergence {
            x,
            shape: (emb, lag, m),
            pairs: (refs, nb),
            taus,
            sep,
        }
    }

    /// Appends steps `curve.len()..len` to `curve`.
    fn extend_to(&self, curve: &mut Vec<f64>, len: usize) {
        let (emb, lag, m) = self.shape;
        let (refs, nb) = self.pairs;
        let x = self.x;
        for k in curve.len()..len {
            let (mut s, mut c) = (0.0, 0usize);
            for ((&i, &j), &tau) in refs.iter().zip(nb).zip(&self.taus) {
                if i + k < m && j + k < m {
                    let d = separation(self.sep, x, i + k, j + k, tau, emb, lag, m);
                    if d > 0.0 {
                        s += d.ln();
                        c += 1;
                    }
                }
            }
            curve.push(if c > 0 {
                s / c as f64
            } else {
                f64::NEG_INFINITY
            });
        }
    }
}

/// Mean log distance of pairs of embedded points a third of the series apart (unrelated in
/// time): the level a divergence curve reaches when neighbours are unrelated.
fn random_pair_level(x: &[f64], emb: usize, lag: usize, m: usize) -> f64 {
    let shift = (m / 3).max(1);
    let (mut s, mut c) = (0.0, 0usize);
    for i in (0..m).step_by(m.div_ceil(20_000).max(1)) {
        let d = dist(x, i, (i + shift) % m, emb, lag);
        if d > 0.0 {
            s += d.ln();
            c += 1;
        }
    }
    if c > 0 {
        s / c as f64
    } else {
        f64::NEG_INFINITY
    }
}

/// Mean log distance of each reference point to the nearest of the points one mean period
/// (`period` samples) long, a third of the series away: unrelated in time but at the same phase
/// of the oscillation. Phase-coherent chaos (Rössler) mixes neighbours across the band of its
/// orbit while their phases stay together for many turns, so its divergence levels off here,
/// not at [`random_pair_level`], which also counts the distance across the orbit between
/// different phases.
fn phase_matched_level(x: &[f64], emb: usize, lag: usize, m: usize, period: usize) -> f64 {
    let shift = (m / 3).max(1);
    let period = period.clamp(1, m / 3 + 1);
    let (mut s, mut c) = (0.0, 0usize);
    for i in (0..m).step_by(m.div_ceil(2000).max(1)) {
        let mut best = f64::INFINITY;
        for k in 0..period {
            let d = dist(x, i, (i + shift + k) % m, emb, lag);
            best = best.min(d);
        }
        if best > 0.0 && best.is_finite() {
            s += best.ln();
            c += 1;
        }
    }
    if c > 0 {
        s / c as f64
    } else {
        f64::NEG_INFINITY
    }
}

/// Whether a divergence curve has levelled off: its second half rises by at most a tenth of the
/// whole curve's rise (plus 0.05, for curves that never rise).
fn saturated(y: &[f64]) -> bool {
    let len = y.iter().position(|v| !v.is_finite()).unwrap_or(y.len());
    if len < 8 {
        return false;
    }
    let y = &y[..len];
    let top = y.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (slope, _, _) = crate::scaling::fit_line(y, len / 2, len - 1);
    slope * (len - 1 - len / 2) as f64 <= 0.1 * (top - y[0]) + 0.05
}

/// The slope of `y` in `region`, or over all its finite points where there is none:
/// `(slope, std_error)` per step.
fn region_slope(y: &[f64], region: Option<&ScalingRegion>) -> (f64, f64) {
    match region {
        Some(r) => (r.slope, r.slope_std_error),
        None => {
            let len = y.iter().position(|v| !v.is_finite()).unwrap_or(y.len());
            if len < 2 {
                (f64::NAN, f64::NAN)
            } else {
                let (s, se, _) = crate::scaling::fit_line(y, 0, len - 1);
                (s, se)
            }
        }
    }
}

/// Most reference points the Rosenstein curve of [`estimate_series`] averages over.
const MAX_ROSENSTEIN_REFERENCES: usize = 20_000;

/// Delays over which the local slopes of both divergence curves are taken when the delay
/// exceeds one sample (a sampled flow): about one period of the orbit's rotation.
pub const SPAN_DELAYS: usize = 4;

/// The largest Lyapunov exponent of a series sampled every `dt`, right by default: every
/// parameter chosen from the data (see [`crate::embedding`]), the line fitted only in the
/// scaling region of the divergence curve ([`crate::scaling`]), Rosenstein's and Kantz's
/// estimates side by side, and a verdict on whether the series is chaotic at all.
///
/// Unlike [`rosenstein`] (which follows `nolds.lyap_r` exactly, first `trajectory_len` steps
/// fitted), every embedded point is a reference point and the curve is followed until it
/// saturates: with no trajectory length given it is doubled from 64 steps until the second half
/// of the curve is flat (`saturated`), at most a quarter of the series.
///
/// **Observation noise.** Nearest neighbours chosen on noisy values are mostly pairs whose true
/// separation lies far below the noise: their distance stays at the noise floor for several
/// steps while the others grow, which flattens the start of the curve (on the known systems
/// with noise of 1% of the standard deviation, 0.86-0.90 of the true exponent at every
/// embedding dimension). So each reference point is paired instead with its nearest neighbour
/// at least `min_separation` away, the mean distance of the nearest neighbours once every delay
/// coordinate is new (one step on when the delay exceeds one sample, since the coordinates are
/// `lag` apart; `(emb - 1) lag + 1` steps on with delay 1): by then the noise the neighbours were
/// chosen on has been replaced by fresh noise, so on noisy data this is at least the noise
/// floor, and pairs that start above it grow from the first steps (Kantz and Schreiber's advice
/// for Kantz's method, neighbourhoods larger than the noise level, applied to Rosenstein's
/// pairs). On clean data it only starts the pairs a few steps further up the same curve.
///
/// **Sampled flows.** How each pair's separation is measured along the curves (`separation`)
/// is module-level: each neighbour's orbit is followed from its closest approach between
/// samples (`alignment`), and on a phase-coherent oscillation (the curve levels off short of
/// unrelated points but at the level of unrelated points at the same phase) only across the
/// orbit (`transverse_dist`).
///
/// ```
/// use undulate_analysis::lyapunov::{estimate_series, SeriesOptions};
/// // The logistic map at r = 4: lambda = ln 2 per step.
/// let mut x = vec![0.1234];
/// for _ in 0..5000 { let v = *x.last().unwrap(); x.push(4.0 * v * (1.0 - v)); }
/// let r = estimate_series(&x, 1.0, &SeriesOptions::default()).unwrap();
/// assert_eq!(r.verdict, "chaotic");
/// assert!((r.lyapunov_max / 2f64.ln() - 1.0).abs() < 0.1, "{}", r.lyapunov_max);
/// ```
pub fn estimate_series(
    x: &[f64],
    dt: f64,
    opts: &SeriesOptions,
) -> Result<SeriesEstimate, LyapunovError> {
    let range = check_series_options(x, dt, opts)?;
    let chosen = choose_embedding(x, opts)?;
    estimate_embedded(x, dt, opts, range, chosen)
}

/// [`estimate_series`] of `x` on an embedding [`choose_embedding`] chose with the same options
/// on these same samples (so the same answer, without choosing again).
pub(crate) fn estimate_series_on(
    x: &[f64],
    dt: f64,
    opts: &SeriesOptions,
    chosen: Chosen,
) -> Result<SeriesEstimate, LyapunovError> {
    let range = check_series_options(x, dt, opts)?;
    estimate_embedded(x, dt, opts, range, chosen)
}

/// The checks [`estimate_series`] makes of its series and options, in its order; the series'
/// range.
pub(crate) fn check_series_options(
    x: &[f64],
    dt: f64,
    opts: &SeriesOptions,
) -> Result<(f64, f64), LyapunovError> {
    let (lo, hi) = check_series(x, dt)?;
    if let Some(t) = opts.trajectory_len.filter(|&t| t < 2) {
        return Err(LyapunovError::Input(format!(
            "trajectory_len = {t} must be at least 2 (the exponent is the slope of a line through \
             that many steps)"
        )));
    }
    if !(opts.slope_tolerance > 0.0 && opts.slope_tolerance < 1.0) {
        return Err(LyapunovError::Input(format!(
            "slope_tolerance = {} must be between 0 and 1",
            opts.slope_tolerance
        )));
    }
    if !(opts.agreement_tolerance > 0.0) {
        return Err(LyapunovError::Input(format!(
            "agreement_tolerance = {} must be positive",
            opts.agreement_tolerance
        )));
    }
    if let Some(e) = opts.kantz_epsilon.filter(|e| !(e.is_finite() && *e > 0.0)) {
        return Err(LyapunovError::Input(format!(
            "kantz_epsilon = {e} must be a positive number"
        )));
    }
    Ok((lo, hi))
}

/// The embedding of `x` that [`estimate_series`] works on: each of `opts`' choices given or made
/// from the data, with the rule that made it.
pub(crate) fn choose_embedding(x: &[f64], opts: &SeriesOptions) -> Result<Chosen, LyapunovError> {
    let (min_tsep, min_tsep_from) = match opts.min_tsep {
        Some(t) => (t, "given"),
        None => crate::embedding::choose_min_tsep(x),
    };
    let (lag, lag_from) = match opts.lag {
        Some(0) => return Err(LyapunovError::Input("lag = 0 must be at least 1".into())),
        Some(l) => (l, "given"),
        None => crate::embedding::choose_lag(x),
    };
    let (emb, emb_from, false_neighbours) = match opts.emb_dim {
        Some(0) => {
            return Err(LyapunovError::Input(
                "emb_dim = 0 must be at least 1".into(),
            ));
        }
        Some(e) => (e, "given", Vec::new()),
        None => crate::embedding::choose_emb_dim(x, lag, min_tsep),
    };
    Ok(Chosen {
        emb,
        emb_from,
        false_neighbours,
        lag,
        lag_from,
        min_tsep,
        min_tsep_from,
        step: lag,
        fresh: (emb - 1) * lag + 1,
    })
}

/// The embedding [`estimate_embedded`] works on, each choice with the rule that made it.
pub(crate) struct Chosen {
    /// Coordinates of a point.
    pub emb: usize,
    pub emb_from: &'static str,
    pub false_neighbours: Vec<f64>,
    /// Index distance between the coordinates of a point (for a scalar series its delay; for
    /// the column-major points of [`crate::chaos::multivariate`] the number of points).
    pub lag: usize,
    pub lag_from: &'static str,
    pub min_tsep: usize,
    pub min_tsep_from: &'static str,
    /// The delay in time steps (samples) between a point's coordinates: above one, the series
    /// is a sampled flow (separations aligned, local slopes over [`SPAN_DELAYS`] delays).
    pub step: usize,
    /// The first step at which no coordinate is one the neighbours were chosen on.
    pub fresh: usize,
}

/// The reference points and their neighbours that Rosenstein's curve follows, with every
/// reference point's nearest neighbour (for Kantz's radius) and the floor of the separations.
struct Pairs {
    /// Each kept reference point's nearest neighbour: `(distance, index)`.
    nearest: Vec<(f64, usize)>,
    /// The reference points followed.
    refs: Vec<usize>,
    /// Their neighbours, at least `min_separation` away.
    nb: Vec<usize>,
    /// The separations' floor (module docs).
    min_separation: f64,
}

/// Chooses [`Pairs`] on the embedding `(emb, lag)` of `x` (`m` points), neighbours at least
/// `min_tsep` samples apart in time.
fn reference_pairs(
    x: &[f64],
    emb: usize,
    lag: usize,
    m: usize,
    min_tsep: usize,
    delay_step: usize,
    fresh: usize,
) -> Result<Pairs, LyapunovError> {
    let step = m.div_ceil(MAX_ROSENSTEIN_REFERENCES).max(1);
    let refs: Vec<usize> = (0..m).step_by(step).collect();
    let found = nearest_neighbours(x, emb, lag, m, min_tsep, refs.iter().copied(), usize::MAX);
    let (refs, pairs): (Vec<usize>, Vec<(f64, usize)>) = refs
        .into_iter()
        .zip(found)
        .filter(|(_, (_, j))| *j != usize::MAX)
        .unzip();
    let nb: Vec<usize> = pairs.iter().map(|p| p.1).collect();
    // The floor of the separations: where the nearest neighbours are once every delay
    // coordinate is new. On noisy data the neighbours were chosen on noise that has since been
    // replaced, so this is at least the noise floor; Rosenstein's pairs are then each reference
    // point's nearest neighbour at least that far away, which start above the floor and grow
    // from the first steps (module docs).
    // With a delay above one sample, one step on already replaces every coordinate by a sample
    // the neighbours were not chosen on (the coordinates are `lag` apart); with delay 1 that
    // takes `fresh` steps. Measuring the floor at the first such step keeps a clean flow's pairs
    // near their own nearest-neighbour distance instead of where they have drifted to after
    // `(emb - 1) lag` steps, which on weak chaos (Rössler) leaves too little of the linear range.
    let floor_at = if delay_step > 1 { 1 } else { fresh };
    let min_separation = rosenstein_curve(x, emb, lag, m, &refs, &nb, floor_at + 1)[floor_at].exp();
    let min_separation = if min_separation.is_finite() {
        min_separation
    } else {
        0.0
    };
    let beyond = nearest_neighbours_beyond(
        x,
        emb,
        lag,
        m,
        min_tsep,
        min_separation,
        refs.iter().copied(),
        usize::MAX,
    );
    let (refs, nb): (Vec<usize>, Vec<usize>) = refs
        .iter()
        .zip(beyond)
        .filter(|(_, (_, j))| *j != usize::MAX)
        .map(|(&i, (_, j))| (i, j))
        .unzip();
    if refs.is_empty() {
        return Err(LyapunovError::Input(format!(
            "no reference point has a neighbour at least {min_separation} away outside \
             min_tsep = {min_tsep}"
        )));
    }
    Ok(Pairs {
        nearest: pairs,
        refs,
        nb,
        min_separation,
    })
}

/// What Kantz's estimate takes from Rosenstein's on the same embedding.
struct KantzSettings<'a> {
    opts: &'a SeriesOptions,
    /// Every reference point's nearest neighbour (the radius, when not given: twice their median
    /// distance).
    nearest: &'a [(f64, usize)],
    /// The series' range.
    range: (f64, f64),
    traj_len: usize,
    sep: Separation,
    /// Where Rosenstein's straight part starts.
    from: usize,
    /// Local slopes' span, samples.
    span: usize,
    dt: f64,
}

/// Kantz's estimate on the embedding `(emb, lag, m points, min_tsep)` of `x`.
fn kantz_estimate(
    x: &[f64],
    (emb, lag, m, min_tsep): (usize, usize, usize, usize),
    k: KantzSettings<'_>,
) -> KantzEstimate {
    let KantzSettings {
        opts,
        nearest,
        range: (lo, hi),
        traj_len,
        sep,
        from,
        span,
        dt,
    } = k;
    let (epsilon, epsilon_from) = match opts.kantz_epsilon {
        Some(e) => (e, "given"),
        None => {
            let mut d: Vec<f64> = nearest.iter().map(|p| p.0).filter(|d| *d > 0.0).collect();
            d.sort_by(f64::total_cmp);
            let med = d.get(d.len() / 2).copied().unwrap_or((hi - lo) * 1e-3);
            (2.0 * med, "2 x median nearest-neighbour distance")
        }
    };
    let (kdiv, references) =
        crate::kantz::kantz_curve(x, emb, lag, m, min_tsep, epsilon, traj_len, sep);
    // Kantz's curve wiggles more (a mean of distances is ruled by the largest), so its local
    // slopes are allowed twice the spread, over the same span as Rosenstein's.
    // Its transient ends when Rosenstein's does: the search starts where his straight part does
    // (`from`).
    let kregion =
        crate::scaling::scaling_region(&kdiv[from..], (2.0 * opts.slope_tolerance).min(0.5), span)
            .map(|r| {
                let (start, end) = (r.start + from, r.end + from);
                let (slope, slope_std_error, intercept) =
                    crate::scaling::fit_line(&kdiv, start, end);
                ScalingRegion {
                    start,
                    end,
                    slope,
                    slope_std_error,
                    intercept,
                    rise: r.rise,
                }
            });
    let (kslope, kse) = region_slope(&kdiv, kregion.as_ref());
    KantzEstimate {
        lyapunov_max: kslope / dt,
        std_error: kse / dt,
        epsilon,
        epsilon_from,
        references,
        scaling_region: kregion,
        divergence: kdiv,
    }
}

/// Rosenstein's divergence curve of the pairs `(refs, nb)` with separation `sep`: `given` steps,
/// or doubled from 64 until it saturates or reaches `max_len` (how long, and why).
fn follow_pairs(
    x: &[f64],
    (emb, lag, m): (usize, usize, usize),
    (refs, nb): (&[usize], &[usize]),
    given: Option<usize>,
    max_len: usize,
    sep: Separation,
) -> (usize, &'static str, Vec<f64>) {
    let pairs = Divergence::new(x, (emb, lag, m), (refs, nb), sep);
    let mut curve = Vec::new();
    match given {
        Some(t) => {
            pairs.extend_to(&mut curve, t);
            (t, "given", curve)
        }
        None => {
            let mut len = 64.min(max_len);
            loop {
                pairs.extend_to(&mut curve, len);
                if saturated(&curve) {
                    break (len, "saturated", curve);
                }
                if len >= max_len {
                    break (len, "a quarter of the series", curve);
                }
                len = (2 * len).min(max_len);
            }
        }
    }
}

/// [`estimate_series`] after the embedding is chosen: point `i` has the coordinates
/// `x[i + d lag]`, `d < emb`, and point `i + 1` is one sample later.
pub(crate) fn estimate_embedded(
    x: &[f64],
    dt: f64,
    opts: &SeriesOptions,
    (lo, hi): (f64, f64),
    c: Chosen,
) -> Result<SeriesEstimate, LyapunovError> {
    let Chosen {
        emb,
        emb_from,
        false_neighbours,
        lag,
        lag_from,
        min_tsep,
        min_tsep_from,
        step: delay_step,
        fresh,
    } = c;
    let n = x.len();
    let m = embed_len(n, emb, lag).ok_or_else(|| {
        LyapunovError::Input(format!(
            "{n} samples cannot be embedded with emb_dim {emb} and lag {lag}"
        ))
    })?;
    if m < 2 * min_tsep + 8 {
        return Err(LyapunovError::Input(format!(
            "too few samples ({n}): {m} embedded points leave too few neighbours outside \
             min_tsep = {min_tsep}"
        )));
    }
    let max_len = (m / 4).max(8);
    if let Some(t) = opts.trajectory_len.filter(|&t| t > m / 2) {
        return Err(LyapunovError::Input(format!(
            "{n} samples are too few to follow a trajectory of {t} steps (at most {} with \
             emb_dim {emb} and lag {lag})",
            m / 2
        )));
    }
    let Pairs {
        nearest: pairs,
        refs,
        nb,
        min_separation,
    } = reference_pairs(x, emb, lag, m, min_tsep, delay_step, fresh)?;
    // A sampled flow (delay above one sample): each neighbour's orbit is followed from its
    // closest approach between samples ([`alignment`]).
    let follow = |sep: Separation| {
        follow_pairs(
            x,
            (emb, lag, m),
            (&refs, &nb),
            opts.trajectory_len,
            max_len,
            sep,
        )
    };
    let mut sep = if delay_step > 1 {
        Separation::Aligned
    } else {
        Separation::Plain
    };
    let (mut traj_len, mut traj_from, mut divergence) = follow(sep);
    let random_level = random_pair_level(x, emb, lag, m);
    let phase_level = phase_matched_level(x, emb, lag, m, min_tsep);
    // Phase-coherent oscillation: the curve levels off short of unrelated points but where
    // unrelated points at the same phase are. Its neighbours' phases drift apart only by
    // shear, which bends the start of the curve; measured across the orbit only the
    // stretching is left ([`transverse_dist`]).
    let top = divergence
        .iter()
        .skip(1)
        .copied()
        .take_while(|v| v.is_finite())
        .fold(f64::NEG_INFINITY, f64::max);
    let gap = crate::scaling::MIXING_GAP;
    if delay_step > 1 && top < random_level - gap && top >= phase_level - gap {
        sep = Separation::Transverse;
        (traj_len, traj_from, divergence) = follow(sep);
    }
    // On a sampled flow both curves oscillate with the orbit's rotation (Lorenz x at dt 0.01:
    // local slopes over one delay swing by +-35% about the straight rise), so there local
    // slopes are taken over SPAN_DELAYS delays, about one period of that rotation (the first
    // minimum of the mutual information falls near a quarter of it); a map (delay 1) keeps one.
    let span = if delay_step > 1 {
        SPAN_DELAYS * delay_step
    } else {
        delay_step
    };
    let region = crate::scaling::scaling_region(&divergence, opts.slope_tolerance, span);
    let (verdict, verdict_reason) = crate::scaling::verdict(
        &divergence,
        region.as_ref(),
        random_level,
        phase_level,
        fresh,
    );
    let (per_sample, se) = region_slope(&divergence, region.as_ref());
    let kantz = kantz_estimate(
        x,
        (emb, lag, m, min_tsep),
        KantzSettings {
            opts,
            nearest: &pairs,
            range: (lo, hi),
            traj_len,
            sep,
            from: region.map_or(0, |r| r.start),
            span,
            dt,
        },
    );
    if !per_sample.is_finite() {
        return Err(LyapunovError::Input(
            "the neighbours coincide with their reference points at every step, so there is no \
             divergence to measure: the series repeats exactly (a periodic signal sampled in step \
             with its period?), and the data do not define an exponent (a periodic orbit's is 0)"
                .into(),
        ));
    }
    let (a, b) = (per_sample / dt, kantz.lyapunov_max);
    let estimators_agree = (a - b).abs() <= opts.agreement_tolerance * a.abs().max(b.abs());
    Ok(SeriesEstimate {
        lyapunov_max: a,
        per_sample,
        std_error: se / dt,
        verdict,
        verdict_reason,
        emb_dim: emb,
        emb_dim_from: emb_from,
        false_neighbours,
        lag,
        lag_from,
        min_tsep,
        min_tsep_from,
        trajectory_len: traj_len,
        trajectory_len_from: traj_from,
        scaling_region_time: region.map(|r| [r.start as f64 * dt, r.end as f64 * dt]),
        scaling_region: region,
        divergence,
        trajectories: refs.len(),
        min_separation,
        random_level,
        phase_level,
        separation: sep.name(),
        kantz,
        estimators_agree,
        agreement_tolerance: opts.agreement_tolerance,
        slope_tolerance: opts.slope_tolerance,
    })
}

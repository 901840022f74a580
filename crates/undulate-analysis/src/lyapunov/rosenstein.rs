//! Rosenstein's estimate, exactly as `nolds.lyap_r` (the module docs of [`crate::lyapunov`]),
//! and the checks every series estimate makes first.

use super::LyapunovError;
use super::series::rosenstein_curve;
use crate::delay::*;
use serde::Serialize;

/// Settings of [`rosenstein`]; `None` means "choose" (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RosensteinOptions {
    /// Embedding dimension (`None`: false nearest neighbours).
    pub emb_dim: Option<usize>,
    /// Delay in samples (`None`: autocorrelation below `1 - 1/e`).
    pub lag: Option<usize>,
    /// Smallest separation in samples of a point and its neighbour (`None`: the mean period).
    pub min_tsep: Option<usize>,
    /// Steps the neighbours are followed (the fit's length).
    pub trajectory_len: usize,
    /// Steps skipped at the start of the fit.
    pub fit_offset: usize,
}

impl Default for RosensteinOptions {
    fn default() -> Self {
        RosensteinOptions {
            emb_dim: None,
            lag: None,
            min_tsep: None,
            trajectory_len: 20,
            fit_offset: 0,
        }
    }
}

/// The result of [`rosenstein`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Rosenstein {
    /// Largest Lyapunov exponent per time unit (`slope / dt`).
    pub lyapunov_max: f64,
    /// The same per sample.
    pub per_sample: f64,
    /// Embedding dimension used.
    pub emb_dim: usize,
    /// `"given"` or `"false_nearest_neighbours"`.
    pub emb_dim_from: &'static str,
    /// Delay used, samples.
    pub lag: usize,
    /// `"given"` or `"autocorrelation"`.
    pub lag_from: &'static str,
    /// Temporal separation used, samples.
    pub min_tsep: usize,
    /// Steps followed.
    pub trajectory_len: usize,
    /// Mean log distance at each step (the curve the line is fitted to).
    pub divergence: Vec<f64>,
    /// Number of points (orbit vectors) that were followed.
    pub trajectories: usize,
}

/// The checks every series estimate makes first: finite samples, `dt > 0`, at least ten
/// samples, not constant. Returns the series' range `(lo, hi)`.
pub(crate) fn check_series(x: &[f64], dt: f64) -> Result<(f64, f64), LyapunovError> {
    let n = x.len();
    if let Some(i) = x.iter().position(|v| !v.is_finite()) {
        return Err(LyapunovError::Input(format!(
            "sample {i} is not a finite number"
        )));
    }
    if !(dt > 0.0) {
        return Err(LyapunovError::Input(format!("dt = {dt} must be positive")));
    }
    if n < 10 {
        return Err(LyapunovError::Input(format!("{n} samples are too few")));
    }
    let (lo, hi) = x
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    if lo == hi {
        return Err(LyapunovError::Input(format!(
            "the series is constant (every sample is {lo}): it has no divergence to measure"
        )));
    }
    Ok((lo, hi))
}

/// Largest Lyapunov exponent of a series sampled every `dt` (Rosenstein et al. 1993).
///
/// ```
/// use undulate_analysis::lyapunov::{rosenstein, RosensteinOptions};
/// // The logistic map at r = 4 has lambda = ln 2 per step.
/// let mut x = vec![0.1234];
/// for _ in 0..3000 { let v = *x.last().unwrap(); x.push(4.0 * v * (1.0 - v)); }
/// let opts = RosensteinOptions { emb_dim: Some(2), lag: Some(1), min_tsep: Some(10), trajectory_len: 6, ..Default::default() };
/// let r = rosenstein(&x, 1.0, &opts).unwrap();
/// assert!((r.lyapunov_max - 2f64.ln()).abs() < 0.1, "{}", r.lyapunov_max);
/// ```
pub fn rosenstein(
    x: &[f64],
    dt: f64,
    opts: &RosensteinOptions,
) -> Result<Rosenstein, LyapunovError> {
    let n = x.len();
    check_series(x, dt)?;
    if opts.trajectory_len < 2 {
        return Err(LyapunovError::Input(format!(
            "trajectory_len = {} must be at least 2 (the exponent is the slope of a line through \
             that many steps)",
            opts.trajectory_len
        )));
    }
    let traj_len = opts.trajectory_len;
    let min_tsep = opts.min_tsep.unwrap_or_else(|| mean_period_samples(x));
    let (lag, lag_from) = match opts.lag {
        Some(l) if l >= 1 => (l, "given"),
        Some(l) => {
            return Err(LyapunovError::Input(format!(
                "lag = {l} must be at least 1"
            )));
        }
        None => (autocorrelation_lag(x), "autocorrelation"),
    };
    let (emb, emb_from) = match opts.emb_dim {
        Some(e) if e >= 1 => (e, "given"),
        Some(e) => {
            return Err(LyapunovError::Input(format!(
                "emb_dim = {e} must be at least 1"
            )));
        }
        None => {
            let mut chosen = 10;
            for e in 1..=10 {
                let f = false_neighbour_fraction(x, e, lag, min_tsep, 500);
                if f.is_finite() && f < 0.01 {
                    chosen = e;
                    break;
                }
            }
            (chosen, "false_nearest_neighbours")
        }
    };
    let m = embed_len(n, emb, lag).ok_or_else(|| {
        LyapunovError::Input(format!(
            "{n} samples cannot be embedded with emb_dim {emb} and lag {lag}"
        ))
    })?;
    if m < traj_len {
        return Err(LyapunovError::Input(format!(
            "{n} samples are too few to follow a trajectory of {traj_len} steps"
        )));
    }
    let ntraj = m - traj_len + 1;
    if ntraj < 2 * min_tsep + 2 {
        return Err(LyapunovError::Input(format!(
            "too few samples ({n}): at least {} trajectories are needed with min_tsep = {min_tsep}, only {ntraj} fit",
            2 * min_tsep + 2
        )));
    }
    // Nearest neighbour of each point among the first ntraj, outside the temporal window.
    let nb: Vec<usize> = nearest_neighbours(x, emb, lag, ntraj, min_tsep, 0..ntraj, 0)
        .into_iter()
        .map(|(_, j)| j)
        .collect();
    // Every pair stays inside the embedded points for all traj_len steps (i, j < ntraj).
    let refs: Vec<usize> = (0..ntraj).collect();
    let divergence = rosenstein_curve(x, emb, lag, m, &refs, &nb, traj_len);
    let pts: Vec<(f64, f64)> = divergence
        .iter()
        .enumerate()
        .filter(|(_, d)| d.is_finite())
        .map(|(k, &d)| (k as f64, d))
        .skip(opts.fit_offset)
        .collect();
    if pts.len() < 2 {
        let finite = divergence.iter().filter(|d| d.is_finite()).count();
        return Err(LyapunovError::Input(format!(
            "every neighbour coincides with its point at {} of the {traj_len} steps: no \
             divergence to fit (a series of repeated values?)",
            traj_len - finite
        )));
    }
    let per_sample = {
        let nf = pts.len() as f64;
        let mx = pts.iter().map(|p| p.0).sum::<f64>() / nf;
        let my = pts.iter().map(|p| p.1).sum::<f64>() / nf;
        let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
        let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
        sxy / sxx
    };
    Ok(Rosenstein {
        lyapunov_max: per_sample / dt,
        per_sample,
        emb_dim: emb,
        emb_dim_from: emb_from,
        lag,
        lag_from,
        min_tsep,
        trajectory_len: traj_len,
        divergence,
        trajectories: ntraj,
    })
}

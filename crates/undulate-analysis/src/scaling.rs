//! The scaling region of a divergence curve and the verdict it supports.
//!
//! A divergence curve `y(k)` (the mean log distance of neighbouring orbit points after `k` steps,
//! Rosenstein's or Kantz's) has three parts on a chaotic attractor: a short transient while the
//! separation turns into the most unstable direction, a straight rise of slope `lambda * dt`, and
//! a plateau once the separation reaches the attractor's size. The exponent is the slope of the
//! straight part only; fitting a fixed number of steps from the start (`nolds`' default of 20)
//! fits the transient instead.
//!
//! [`scaling_region`] finds the straight part: on a grid of at most [`GRID`] points along the
//! curve (every sample when it is short), it takes every window `[a, b]` whose least-squares
//! slope `S` is positive and whose every local slope (between consecutive grid points) lies
//! within `S (1 +- tolerance)`, and keeps the one with the largest rise `S (b - a)` (the one that
//! spans the most e-foldings of separation), of at least [`MIN_STEPS`] steps and two local
//! slopes (one alone says nothing about straightness). The fit's standard
//! error is the ordinary least-squares one of the samples inside the window.
//!
//! [`verdict`] then says what the curve shows (the criteria are also in `docs/analysis.md`):
//! * `"noise / no scaling region"`: as soon as every coordinate of the delay vectors is new
//!   (`(emb - 1) lag + 1` steps), neighbours are within one e-folding of the mean log distance
//!   of unrelated points (white noise: nothing deterministic to follow);
//! * `"chaotic"`: otherwise, a scaling region spanning at least [`MIN_RISE`] e-foldings, the
//!   curve reaching within [`MIXING_GAP`] of the level of unrelated points, or of unrelated
//!   points at the same phase of the oscillation where that is lower (chaos mixes
//!   neighbours until they are as far apart as any two points; neighbours on a cycle or torus
//!   that drift apart slowly level off far below it);
//! * `"periodic / not chaotic"`: otherwise (no exponential stretch: neighbours on a limit cycle
//!   or torus stay neighbours, or drift apart slower than exponentially; with observation noise
//!   the curve jumps to the noise level in the first step and stays there).

use serde::Serialize;

/// Grid points a curve is thinned to for the window search (the fit itself uses every sample).
pub const GRID: usize = 64;
/// Fewest steps (samples) a scaling region may span.
pub const MIN_STEPS: usize = 4;
/// Smallest rise (in units of ln distance) of a scaling region, and of a curve that is not flat.
pub const MIN_RISE: f64 = 1.0;
/// How far (in units of ln distance) below the level of unrelated points a chaotic curve may
/// level off: chaos mixes neighbours until they are about as far apart as unrelated points.
pub const MIXING_GAP: f64 = 1.0;

/// The straight part of a divergence curve and the line fitted to it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ScalingRegion {
    /// First step of the region (index into the curve).
    pub start: usize,
    /// Last step of the region (inclusive).
    pub end: usize,
    /// Slope per step (the exponent per sample).
    pub slope: f64,
    /// Standard error of the slope (least squares), per step.
    pub slope_std_error: f64,
    /// Intercept of the fitted line at step 0.
    pub intercept: f64,
    /// Rise of the line over the region (e-foldings of separation).
    pub rise: f64,
}

/// Least-squares line through `(k, y[k])` for `k` in `a..=b`: `(slope, std_error, intercept)`.
pub fn fit_line(y: &[f64], a: usize, b: usize) -> (f64, f64, f64) {
    let n = (b - a + 1) as f64;
    let mx = (a + b) as f64 / 2.0;
    let my = y[a..=b].iter().sum::<f64>() / n;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (k, v) in y.iter().enumerate().take(b + 1).skip(a) {
        sxy += (k as f64 - mx) * (v - my);
        sxx += (k as f64 - mx).powi(2);
    }
    let slope = sxy / sxx;
    let intercept = my - slope * mx;
    let ssr: f64 = (a..=b)
        .map(|k| (y[k] - intercept - slope * k as f64).powi(2))
        .sum();
    let se = if n > 2.0 {
        (ssr / (n - 2.0) / sxx).sqrt()
    } else {
        f64::NAN
    };
    (slope, se, intercept)
}

/// The scaling region of `y` (module docs), `None` when no window qualifies. Local slopes are
/// taken over `step` samples (the embedding delay: the time scale on which the curve's
/// wiggles average out), thinned further to at most [`GRID`] points. Non-finite points end the
/// usable curve.
pub fn scaling_region(y: &[f64], tolerance: f64, step: usize) -> Option<ScalingRegion> {
    let len = y.iter().position(|v| !v.is_finite()).unwrap_or(y.len());
    if len < MIN_STEPS + 1 {
        return None;
    }
    let y = &y[..len];
    let step = step.max(1).max((len - 1).div_ceil(GRID));
    let grid: Vec<usize> = (0..len).step_by(step).collect();
    let local: Vec<f64> = grid
        .windows(2)
        .map(|w| (y[w[1]] - y[w[0]]) / (w[1] - w[0]) as f64)
        .collect();
    // Prefix sums of y and k y for O(1) slopes.
    let (mut sy, mut sky) = (vec![0.0; len + 1], vec![0.0; len + 1]);
    for k in 0..len {
        sy[k + 1] = sy[k] + y[k];
        sky[k + 1] = sky[k] + k as f64 * y[k];
    }
    let slope_of = |a: usize, b: usize| {
        let n = (b - a + 1) as f64;
        let sk = (a + b) as f64 * n / 2.0;
        let skk: f64 = (a..=b).map(|k| (k * k) as f64).sum();
        let (syy, skyy) = (sy[b + 1] - sy[a], sky[b + 1] - sky[a]);
        (n * skyy - sk * syy) / (n * skk - sk * sk)
    };
    let mut best: Option<(usize, usize, f64)> = None;
    for a in 0..grid.len() {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for b in a + 1..grid.len() {
            lo = lo.min(local[b - 1]);
            hi = hi.max(local[b - 1]);
            if !(lo > 0.0) {
                break;
            }
            // Local slopes spread by more than 2 tolerance S: no longer window qualifies either.
            if hi > lo * (1.0 + tolerance) / (1.0 - tolerance) {
                break;
            }
            let (ka, kb) = (grid[a], grid[b]);
            // Straightness needs two local slopes to compare at least.
            if kb - ka < MIN_STEPS || b < a + 2 {
                continue;
            }
            let slope = slope_of(ka, kb);
            if !(slope > 0.0) || lo < slope * (1.0 - tolerance) || hi > slope * (1.0 + tolerance) {
                continue;
            }
            let rise = slope * (kb - ka) as f64;
            if best.is_none_or(|r| rise > r.2) {
                best = Some((ka, kb, rise));
            }
        }
    }
    let (start, end, rise) = best.filter(|r| r.2 >= MIN_RISE)?;
    let (slope, slope_std_error, intercept) = fit_line(y, start, end);
    Some(ScalingRegion {
        start,
        end,
        slope,
        slope_std_error,
        intercept,
        rise,
    })
}

/// What a divergence curve shows (module docs). `random_level` is the mean log distance of
/// pairs of points chosen without regard to nearness (the level of unrelated points),
/// `phase_level` that of unrelated points at the same phase (phase-coherent chaos mixes
/// neighbours only up to it); `fresh` the
/// first step at which no coordinate of the delay vectors is one the neighbours were chosen on
/// (`(emb - 1) lag + 1`).
pub fn verdict(
    y: &[f64],
    region: Option<&ScalingRegion>,
    random_level: f64,
    phase_level: f64,
    fresh: usize,
) -> (&'static str, String) {
    let finite: Vec<f64> = y.iter().copied().take_while(|v| v.is_finite()).collect();
    if finite.len() < 2 {
        return (
            "periodic / not chaotic",
            "the divergence curve has fewer than two finite points".into(),
        );
    }
    let at = fresh.clamp(1, finite.len() - 1);
    if finite[at] >= random_level - 1.0 {
        return (
            "noise / no scaling region",
            format!(
                "{at} steps later (every coordinate new) neighbours are as far apart as \
                 unrelated points (mean log distance {:.2} against {random_level:.2}): no \
                 determinism to follow",
                finite[at]
            ),
        );
    }
    let top = finite[1..]
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    let rise = top - finite[1];
    // Mixed means as far apart as unrelated points, or (phase-coherent chaos) as unrelated points
    // at the same phase.
    let mixed_level = random_level.min(phase_level);
    match region {
        Some(r) if r.slope > 0.0 && top < mixed_level - MIXING_GAP => (
            "periodic / not chaotic",
            format!(
                "the separation of neighbours rises by {:.2} e-foldings over steps {}..{} but \
                 levels off at a mean log distance of {top:.2}, more than {MIXING_GAP} below \
                 that of unrelated points ({random_level:.2}; at the same phase \
                 {phase_level:.2}): neighbours stay closer than unrelated points (a cycle or \
                 torus; chaos mixes them)",
                r.rise, r.start, r.end
            ),
        ),
        Some(r) if r.slope > 0.0 => (
            "chaotic",
            format!(
                "a straight (exponential) rise of {:.2} e-foldings over steps {}..{}",
                r.rise, r.start, r.end
            ),
        ),
        _ if rise < MIN_RISE => (
            "periodic / not chaotic",
            format!(
                "after the first step the separation of neighbours grows by {rise:.2} \
                 e-foldings in all (under {MIN_RISE}): they stay neighbours"
            ),
        ),
        _ => (
            "periodic / not chaotic",
            format!(
                "the separation of neighbours grows by {rise:.2} e-foldings, but along no \
                 straight (exponential) stretch of {MIN_RISE} e-foldings or more"
            ),
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A short transient of slope 2, a straight rise of slope 0.5 and a plateau.
    fn curve() -> Vec<f64> {
        (0..300)
            .map(|k| {
                let k = k as f64;
                if k < 3.0 {
                    -8.0 + 2.0 * k
                } else if k < 30.0 {
                    -2.0 + 0.5 * (k - 3.0)
                } else {
                    11.5
                }
            })
            .collect()
    }

    #[test]
    fn the_region_is_the_straight_part() {
        let y = curve();
        let r = scaling_region(&y, 0.2, 1).unwrap();
        // The window search runs on a grid of every 5th step here (300 steps, at most 64 points).
        assert!((3..=5).contains(&r.start) && r.end == 30, "{r:?}");
        assert!((r.slope - 0.5).abs() < 1e-12);
        // The plateau (11.5) is the level of unrelated points: mixed, chaos.
        assert_eq!(verdict(&y, Some(&r), 12.0, 12.0, 1).0, "chaotic");
        // Levelling off far below it, the neighbours stay close: not chaos.
        assert_eq!(
            verdict(&y, Some(&r), 22.0, 22.0, 1).0,
            "periodic / not chaotic"
        );
    }

    #[test]
    fn flat_and_jumping_curves_have_no_region() {
        let flat: Vec<f64> = (0..200).map(|k| -3.0 + 0.1 * (k as f64).sin()).collect();
        let r = scaling_region(&flat, 0.2, 1);
        assert_eq!(
            verdict(&flat, r.as_ref(), 0.0, 0.0, 1).0,
            "periodic / not chaotic"
        );
        let jump: Vec<f64> = (0..200).map(|k| if k == 0 { -5.0 } else { 0.0 }).collect();
        let r = scaling_region(&jump, 0.2, 1);
        assert!(r.is_none());
        assert_eq!(
            verdict(&jump, r.as_ref(), 0.1, 0.1, 1).0,
            "noise / no scaling region"
        );
    }
}

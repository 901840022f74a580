//! Firings: upward threshold crossings with hysteresis, refined on a cubic Hermite interpolant,
//! and the period of a train of them.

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

pub(super) fn refine(
    t: &[f64],
    x: &[f64],
    i: usize,
    slope: Option<&dyn Fn(usize) -> f64>,
    thr: f64,
) -> f64 {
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

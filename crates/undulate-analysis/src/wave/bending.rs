//! Bending: the amplitude, sinusoidality and phase of the muscles' bending drive, in the time
//! domain ([`bending_of`]) and, for a whole run, by harmonic projection through the muscle
//! filter's gain (`harmonic_bending`) or directly for an unlocked chain (`direct_bending`).

use super::*;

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

/// Samples per sigma at which the harmonic path evaluates the muscle filter's gain, at least.
const MIN_TAPS_PER_SIGMA: f64 = 40.0;

/// cos and sin of every harmonic h w t, by the angle-addition recurrence from the
/// fundamental's (sin, cos). They are the same for every pair, so they are tabulated once; each
/// pair's projection is then a plain multiply-add over the harmonics (the same operations in
/// the same order as running the recurrence per pair, so the same bits).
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

/// The weighted bending drive `w_i (relu(v_V) - relu(v_D))` of every pair over the samples of
/// `window` (a missing neuron contributes 0; `None` for a pair with a non-finite sample).
fn weighted_drives(
    traj: &Potentials<'_>,
    pairs: &[(Option<usize>, Option<usize>)],
    window: std::ops::Range<usize>,
    weights: &[f64],
) -> Vec<Option<Vec<f64>>> {
    let (lo, hi) = (window.start, window.end);
    let none = vec![0.0; hi - lo];
    pairs
        .iter()
        .map(|&(iv, id)| {
            let series = |k: Option<usize>| k.map_or(&none[..], |k| &traj.v[k][lo..hi]);
            let (vs, ds) = (series(iv), series(id));
            let mut finite = true;
            let d: Vec<f64> = vs
                .iter()
                .zip(ds)
                .zip(weights)
                .map(|((a, b), w)| {
                    let x = a.max(0.0) - b.max(0.0);
                    finite &= x.is_finite();
                    w * x
                })
                .collect();
            finite.then_some(d)
        })
        .collect()
}

/// Fourier coefficients of `relu(v_V) - relu(v_D)` at the head's harmonics over whole cycles,
/// times the muscle filter's gain: the periodic bending drive without filtering series.
pub(super) fn harmonic_bending(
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
    let drive = weighted_drives(traj, pairs, lo..hi, &weights);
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
pub(super) fn direct_bending(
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
pub(super) mod kernels {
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
    pub(in crate::wave) fn project(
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

//! The Gaussian smoothing filter of the muscle stage, with exactly the semantics of
//! `scipy.ndimage.gaussian_filter1d(x, sigma, mode="reflect", truncate=truncate)`. It is the one
//! owner of that filter: the muscles ([`crate::muscles`]), the posture and the wave metrics
//! (`undulate-analysis`) all filter through [`GaussianFilter`].
//!
//! * The kernel has radius `r = int(truncate * sigma + 0.5)` samples and weights
//!   `exp(-x^2 / (2 sigma^2))` for `x = -r..=r`, normalised to sum 1.
//! * Outside the series the input is mirrored about the edge *between* samples ("reflect", also
//!   called half-sample symmetric): `d c b a | a b c d | d c b a`. A series shorter than the
//!   kernel is mirrored again and again, as SciPy does.
//! * Each output is summed in SciPy's symmetric form, `w0 x_i + sum_j w_j (x_{i+j} + x_{i-j})`,
//!   eight outputs at a time on the widest instruction-set path the CPU has (every path gives the
//!   same bits). Kernels wider than [`FFT_RADIUS`] samples are applied by FFT convolution of the
//!   reflected series instead, so that the cost does not grow with the kernel's width (the same
//!   values to rounding, not the same bits). A kernel at least as wide as the series is first
//!   folded onto the reflection's period (`2n` samples: the reflected series repeats with it),
//!   so that a short run with a wide filter costs what its length costs, not its kernel's.
//! * The radius stops at [`MAX_RADIUS`] samples (`undulate_core::model::MAX_FILTER_REACH`): a
//!   model whose filter reaches farther is refused at load time, and [`GaussianFilter::of_muscles`]
//!   refuses it too.
//!
//! ```
//! use undulate_body::filter::{GaussianFilter, gaussian_filter1d};
//! let x = [0.0, 0.0, 1.0, 0.0, 0.0];
//! let y = gaussian_filter1d(&x, 1.0, 4.0);
//! assert!((y.iter().sum::<f64>() - 1.0).abs() < 1e-15); // reflection conserves the total here
//! assert!(y[2] > y[1] && y[1] > y[0]);
//! let f = GaussianFilter::new(1.0, 4.0);
//! assert_eq!(f.at(&x, 1), y[1]);
//! ```

use crate::BodyError;
use undulate_core::isa::{Isa, usable};
use undulate_core::model::MuscleConfig;
use undulate_core::simd::{Lane, Simd};

/// Kernels of a larger radius (in samples) are applied by FFT convolution.
pub const FFT_RADIUS: usize = 512;

/// The largest radius a filter has, in samples: the model's limit on the muscle filter's reach
/// (`undulate_core::model::MAX_FILTER_REACH`). A wider kernel is truncated there.
pub const MAX_RADIUS: usize = undulate_core::model::MAX_FILTER_REACH as usize;

/// A normalised, truncated Gaussian kernel and its application with reflecting ends.
#[derive(Debug, Clone, PartialEq)]
pub struct GaussianFilter {
    sigma: f64,
    /// The weights `w_0 ..= w_r` of the symmetric kernel (normalised over all `2r + 1`).
    half: Vec<f64>,
}

impl GaussianFilter {
    /// The filter of width `sigma` samples reaching `truncate` widths (at most [`MAX_RADIUS`]
    /// samples). A `sigma` that is not positive and finite gives the identity (radius 0), as
    /// does a kernel whose weights do not sum to a positive finite number.
    pub fn new(sigma: f64, truncate: f64) -> Self {
        let identity = GaussianFilter {
            sigma: 0.0,
            half: vec![1.0],
        };
        if !(sigma.is_finite() && sigma > 0.0 && truncate.is_finite() && truncate >= 0.0) {
            return identity;
        }
        let full = gaussian_kernel(sigma, truncate);
        if !full.iter().all(|w| w.is_finite()) {
            return identity;
        }
        let r = full.len() / 2;
        GaussianFilter {
            sigma,
            half: full[r..].to_vec(),
        }
    }

    /// The muscles' filter (`[muscles]`: `sigma` in time units, `truncate`) on a grid of spacing
    /// `dt`, after checking both keys.
    pub fn of_muscles(cfg: &MuscleConfig, dt: f64) -> Result<Self, BodyError> {
        check_muscles(cfg)?;
        let reach = cfg.sigma * cfg.truncate / dt;
        if !(reach <= MAX_RADIUS as f64) {
            return Err(BodyError::Config {
                key: "muscles.sigma",
                value: cfg.sigma.to_string(),
                reason: format!(
                    "the filter reaches sigma * truncate / dt = {reach:.3e} samples (dt = {dt}), \
                     at most {MAX_RADIUS}"
                ),
            });
        }
        Ok(GaussianFilter::new(cfg.sigma / dt, cfg.truncate))
    }

    /// Width in samples (0 for the identity).
    pub fn sigma(&self) -> f64 {
        self.sigma
    }

    /// Radius in samples.
    pub fn radius(&self) -> usize {
        self.half.len() - 1
    }

    /// All `2r + 1` weights, `x = -r..=r`.
    pub fn kernel(&self) -> Vec<f64> {
        self.half[1..]
            .iter()
            .rev()
            .chain(&self.half[..])
            .copied()
            .collect()
    }

    /// The filtered value at sample `i` of `x` (`i < x.len()`).
    pub fn at(&self, x: &[f64], i: usize) -> f64 {
        let (n, r, w) = (x.len(), self.radius(), &self.half[..]);
        let mut acc = x[i] * w[0];
        if i >= r && i + r < n {
            for j in 1..=r {
                acc += (x[i + j] + x[i - j]) * w[j];
            }
        } else {
            let (ii, ni) = (i as i64, n as i64);
            #[allow(
                clippy::needless_range_loop,
                reason = "`j` is the offset as well as the index of `w`"
            )]
            for j in 1..=r {
                let j64 = j as i64;
                acc += (x[reflect(ii + j64, ni)] + x[reflect(ii - j64, ni)]) * w[j];
            }
        }
        acc
    }

    /// The whole filtered series (empty for an empty input).
    pub fn apply(&self, x: &[f64]) -> Vec<f64> {
        if self.radius() > FFT_RADIUS && self.radius() >= x.len() {
            self.apply_folded(x)
        } else if self.radius() > FFT_RADIUS {
            self.apply_fft(x)
        } else {
            self.apply_direct_on(Isa::detect(), x)
        }
    }

    /// [`GaussianFilter::apply`] summed directly in the symmetric form, the interior eight
    /// outputs at a time on path `isa` (the baseline where this CPU lacks it). Every path gives
    /// the same bits as [`GaussianFilter::at`] at every sample.
    pub fn apply_direct_on(&self, isa: Isa, x: &[f64]) -> Vec<f64> {
        let (n, r) = (x.len(), self.radius());
        let mut out = Vec::with_capacity(n);
        let blocks = if n > 2 * r { (n - 2 * r) / 8 } else { 0 };
        let first = r.min(n);
        out.extend((0..first).map(|i| self.at(x, i)));
        let mut interior = Vec::new();
        self.interior_blocks_on(isa, x, first, blocks, &mut interior);
        out.extend_from_slice(&interior);
        out.extend((first + 8 * blocks..n).map(|i| self.at(x, i)));
        out
    }

    /// The filtered values at samples `first + 8 b + q` (`b < blocks`, `q < 8`) into `out`
    /// (resized to `8 blocks`), the same bits as [`GaussianFilter::at`]. All of them must be
    /// interior: `first >= radius` and `first + 8 blocks + radius <= x.len()` (checked).
    pub fn interior_blocks_on(
        &self,
        isa: Isa,
        x: &[f64],
        first: usize,
        blocks: usize,
        out: &mut Vec<f64>,
    ) {
        out.clear();
        out.resize(8 * blocks, 0.0);
        if blocks == 0 {
            return;
        }
        let r = self.radius();
        assert!(first >= r && first + 8 * blocks + r <= x.len());
        symmetric_blocks_on(usable(isa), &self.half, x, first, out);
    }

    /// The whole filtered series by FFT convolution of the reflected series: the values of
    /// [`GaussianFilter::apply_direct_on`] to rounding, at `O(n log n)` whatever the radius.
    pub fn apply_fft(&self, x: &[f64]) -> Vec<f64> {
        use rustfft::{FftPlanner, num_complex::Complex};
        let (n, r) = (x.len(), self.radius());
        if n == 0 || r == 0 {
            return x.iter().map(|v| v * self.half[0]).collect();
        }
        // The reflected series e[k] = x[reflect(k - r)], k < n + 2r; y[i] = sum_j w_j e[i + r + j].
        let len = n + 2 * r;
        let size = (len + 2 * r).next_power_of_two();
        let (ni, ri) = (n as i64, r as i64);
        let mut e: Vec<Complex<f64>> = (0..size)
            .map(|k| {
                let v = if k < len {
                    x[reflect(k as i64 - ri, ni)]
                } else {
                    0.0
                };
                Complex::new(v, 0.0)
            })
            .collect();
        let mut k: Vec<Complex<f64>> = vec![Complex::new(0.0, 0.0); size];
        for (j, w) in self.kernel().into_iter().enumerate() {
            k[j] = Complex::new(w, 0.0);
        }
        let mut planner = FftPlanner::new();
        let forward = planner.plan_fft_forward(size);
        forward.process(&mut e);
        forward.process(&mut k);
        for (a, b) in e.iter_mut().zip(&k) {
            *a *= b;
        }
        planner.plan_fft_inverse(size).process(&mut e);
        let scale = 1.0 / size as f64;
        // The full convolution's sample i + 2r is output i.
        (0..n).map(|i| e[i + 2 * r].re * scale).collect()
    }

    /// The whole filtered series with the kernel folded onto the reflection's period `P = 2n`:
    /// the reflected series `e` repeats every `P` samples, so `y_i = sum_m W_m e_(i+m mod P)`
    /// with `W_m` the sum of the weights `w_j`, `j = m mod P`, a circular convolution (`W` is
    /// symmetric as `w` is) of length `P` by FFT. The values of
    /// [`GaussianFilter::apply_direct_on`] to rounding, at `O(r + n log n)`.
    pub fn apply_folded(&self, x: &[f64]) -> Vec<f64> {
        use rustfft::{FftPlanner, num_complex::Complex};
        let n = x.len();
        if n == 0 {
            return Vec::new();
        }
        let p = 2 * n;
        let mut folded = vec![0.0; p];
        for (j, &w) in self.half.iter().enumerate() {
            folded[j % p] += w;
            if j > 0 {
                folded[(p - j % p) % p] += w;
            }
        }
        let ni = n as i64;
        let mut e: Vec<Complex<f64>> = (0..p)
            .map(|k| Complex::new(x[reflect(k as i64, ni)], 0.0))
            .collect();
        let mut k: Vec<Complex<f64>> = folded.iter().map(|&w| Complex::new(w, 0.0)).collect();
        let mut planner = FftPlanner::new();
        let forward = planner.plan_fft_forward(p);
        forward.process(&mut e);
        forward.process(&mut k);
        for (a, b) in e.iter_mut().zip(&k) {
            *a *= b;
        }
        planner.plan_fft_inverse(p).process(&mut e);
        let scale = 1.0 / p as f64;
        (0..n).map(|i| e[i].re * scale).collect()
    }

    /// The filter's gain on a sinusoid of `theta` radians per sample, away from the ends:
    /// `w0 + 2 sum_j w_j cos(j theta)` (1 at `theta = 0`).
    pub fn gain(&self, theta: f64) -> f64 {
        let mut acc = 0.0;
        for (j, w) in self.half.iter().enumerate().skip(1).rev() {
            acc += w * (j as f64 * theta).cos();
        }
        self.half[0] + 2.0 * acc
    }
}

/// Checks `[muscles]`: `sigma` and `truncate` positive and finite.
pub fn check_muscles(cfg: &MuscleConfig) -> Result<(), BodyError> {
    if !(cfg.sigma.is_finite() && cfg.sigma > 0.0) {
        return Err(BodyError::Config {
            key: "muscles.sigma",
            value: cfg.sigma.to_string(),
            reason: "must be positive and finite".into(),
        });
    }
    if !(cfg.truncate.is_finite() && cfg.truncate > 0.0) {
        return Err(BodyError::Config {
            key: "muscles.truncate",
            value: cfg.truncate.to_string(),
            reason: "must be positive and finite".into(),
        });
    }
    Ok(())
}

fn symmetric_blocks_on(isa: Isa, half: &[f64], x: &[f64], first: usize, out: &mut [f64]) {
    undulate_core::dispatch!(
        isa,
        symmetric_blocks(half: &[f64], x: &[f64], first: usize, out: &mut [f64])
    )
}

/// Eight neighbouring outputs side by side, each summed as [`GaussianFilter::at`] sums it.
///
/// # Safety
/// The CPU runs `V`'s instructions.
#[inline(always)]
unsafe fn symmetric_blocks<V: Simd>(half: &[f64], x: &[f64], first: usize, out: &mut [f64]) {
    #[inline(always)]
    unsafe fn load8<V: Simd>(s: &[f64], k: usize) -> V {
        let eight: &Lane = s[k..k + 8].try_into().expect("eight values");
        // SAFETY: the caller's promise about the CPU.
        unsafe { V::load(eight) }
    }
    for (b, o) in out.chunks_exact_mut(8).enumerate() {
        let i = first + 8 * b;
        // SAFETY (all vector operations): the caller's promise about the CPU.
        unsafe {
            let mut acc = load8::<V>(x, i).mul(V::splat(half[0]));
            for (j, &w) in half.iter().enumerate().skip(1) {
                let pair = load8::<V>(x, i + j).add(load8::<V>(x, i - j));
                acc = acc.add(pair.mul(V::splat(w)));
            }
            let lane: &mut Lane = o.try_into().expect("eight values");
            acc.store(lane);
        }
    }
}

/// The normalised Gaussian weights for `x = -r..=r`, `r = int(truncate * sigma + 0.5)`.
///
/// `sigma` is in samples and must be positive and finite (the caller checks; see
/// [`crate::muscles`]).
pub fn gaussian_kernel(sigma: f64, truncate: f64) -> Vec<f64> {
    let radius = kernel_radius(sigma, truncate);
    let r = radius as i64;
    let s2 = sigma * sigma;
    // SciPy evaluates exp(-0.5 / sigma^2 * x^2); the same expression keeps the last bits alike.
    let mut w: Vec<f64> = (-r..=r)
        .map(|x| (-0.5 / s2 * (x * x) as f64).exp())
        .collect();
    let sum: f64 = w.iter().sum();
    for v in &mut w {
        *v /= sum;
    }
    w
}

/// The kernel radius in samples: `int(truncate * sigma + 0.5)` (Python's `int` truncates).
pub fn kernel_radius(sigma: f64, truncate: f64) -> usize {
    ((truncate * sigma + 0.5).max(0.0) as usize).min(MAX_RADIUS)
}

/// Index of sample `i` (which may lie outside `0..n`) under half-sample-symmetric reflection.
#[inline]
fn reflect(i: i64, n: i64) -> usize {
    let period = 2 * n;
    let m = i.rem_euclid(period);
    (if m < n { m } else { period - 1 - m }) as usize
}

/// Smooths `x` with a Gaussian of width `sigma` samples, reflecting at both ends
/// (`scipy.ndimage.gaussian_filter1d` with `mode="reflect"`).
///
/// An empty input gives an empty output.
pub fn gaussian_filter1d(x: &[f64], sigma: f64, truncate: f64) -> Vec<f64> {
    GaussianFilter::new(sigma, truncate).apply(x)
}

/// Correlates `x` with a symmetric odd-length kernel, reflecting at both ends.
pub fn correlate_reflect(x: &[f64], kernel: &[f64]) -> Vec<f64> {
    debug_assert!(kernel.len() % 2 == 1, "the kernel has a centre");
    let r = kernel.len() / 2;
    GaussianFilter {
        sigma: 0.0,
        half: kernel[r..].to_vec(),
    }
    .apply_direct_on(Isa::detect(), x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn radius_follows_scipy_rounding() {
        assert_eq!(kernel_radius(40.0, 4.0), 160);
        assert_eq!(kernel_radius(1.0, 4.0), 4);
        assert_eq!(kernel_radius(0.6, 4.0), 2); // int(2.9) = 2
        assert_eq!(kernel_radius(0.625, 4.0), 3); // int(3.0) = 3
        assert_eq!(gaussian_kernel(40.0, 4.0).len(), 321);
    }

    #[test]
    fn kernel_by_hand() {
        // sigma = 1, truncate = 1: radius 1, weights e^-0.5, 1, e^-0.5 normalised.
        let k = gaussian_kernel(1.0, 1.0);
        let a = (-0.5f64).exp();
        let s = 1.0 + 2.0 * a;
        assert_eq!(k.len(), 3);
        assert!(
            (k[0] - a / s).abs() < 1e-16
                && (k[1] - 1.0 / s).abs() < 1e-16
                && (k[2] - a / s).abs() < 1e-16
        );
    }

    #[test]
    fn reflect_indices() {
        // d c b a | a b c d | d c b a for n = 4
        let got: Vec<usize> = (-4..8).map(|i| reflect(i, 4)).collect();
        assert_eq!(got, vec![3, 2, 1, 0, 0, 1, 2, 3, 3, 2, 1, 0]);
        // shorter than the kernel: keeps mirroring
        let got: Vec<usize> = (-5..7).map(|i| reflect(i, 2)).collect();
        assert_eq!(got, vec![0, 0, 1, 1, 0, 0, 1, 1, 0, 0, 1, 1]);
    }

    #[test]
    fn hand_computed_with_reflect_boundary() {
        // Kernel [1/4, 1/2, 1/4] (chosen directly), x = [1, 2, 3, 4]:
        // y0 = x0/4 (reflected a) + x0/2 + x1/4 = 0.25 + 0.5 + 0.5 = 1.25
        // y1 = 1/4 + 1 + 3/4 = 2, y2 = 3, y3 = 3/4 + 2 + 4/4 = 3.75
        let y = correlate_reflect(&[1.0, 2.0, 3.0, 4.0], &[0.25, 0.5, 0.25]);
        assert_eq!(y, vec![1.25, 2.0, 3.0, 3.75]);
        // sigma = 1, truncate = 1 on a step [0, 0, 1]; the extended series is 0 | 0 0 1 | 1, so
        // y0 = (a*0 + 0 + a*0)/s, y1 = (a*0 + 0 + a*1)/s, y2 = (a*0 + 1 + a*1)/s.
        let a = (-0.5f64).exp();
        let s = 1.0 + 2.0 * a;
        let y = gaussian_filter1d(&[0.0, 0.0, 1.0], 1.0, 1.0);
        assert_eq!(y[0], 0.0);
        assert!((y[1] - a / s).abs() < 1e-16);
        assert!((y[2] - (1.0 + a) / s).abs() < 1e-16);
    }

    #[test]
    fn kernel_wider_than_series() {
        // n = 1: every reflected sample is the sample itself, so the output equals the input.
        let y = gaussian_filter1d(&[2.5], 3.0, 4.0);
        assert!((y[0] - 2.5).abs() < 1e-14);
        // Constants are preserved everywhere (weights sum to 1), however short the series.
        let y = gaussian_filter1d(&[1.0, 1.0, 1.0], 10.0, 4.0);
        for v in y {
            assert!((v - 1.0).abs() < 1e-14);
        }
        // n = 2, kernel radius 2 of [w2 w1 w0 w1 w2]: x = [1, 0] extends to 0 1 | 1 0 | 0 1 ...
        let k = [0.1, 0.2, 0.4, 0.2, 0.1];
        let y = correlate_reflect(&[1.0, 0.0], &k);
        // y0 = w0*1 + w1*(x1 + x_-1) + w2*(x2 + x_-2) = 0.4 + 0.2*(0 + 1) + 0.1*(0 + 0) = 0.6
        // y1 = 0.4*0 + 0.2*(x2 + x0) + 0.1*(x3 + x_-1) = 0.2*(0 + 1) + 0.1*(1 + 1) = 0.4
        assert!((y[0] - 0.6).abs() < 1e-15 && (y[1] - 0.4).abs() < 1e-15);
    }

    #[test]
    fn empty_input() {
        assert!(gaussian_filter1d(&[], 2.0, 4.0).is_empty());
    }

    fn noise(n: usize, seed: u64) -> Vec<f64> {
        // A small LCG: reproducible inputs without a dependency.
        let mut s = seed;
        (0..n)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            })
            .collect()
    }

    #[test]
    fn every_instruction_set_path_gives_the_bits_of_the_single_sample_sum() {
        for (n, sigma) in [(1000, 40.0), (300, 3.3), (90, 8.0), (17, 6.0), (5, 0.7)] {
            let x = noise(n, n as u64);
            let f = GaussianFilter::new(sigma, 4.0);
            let single: Vec<u64> = (0..n).map(|i| f.at(&x, i).to_bits()).collect();
            for isa in Isa::available() {
                let y: Vec<u64> = f
                    .apply_direct_on(isa, &x)
                    .iter()
                    .map(|v| v.to_bits())
                    .collect();
                assert_eq!(y, single, "{isa:?} n {n} sigma {sigma}");
            }
        }
    }

    #[test]
    fn fft_convolution_agrees_with_the_direct_sum() {
        // Kernels narrower and far wider than the series (reflected many times).
        for (n, sigma) in [(4000, 200.0), (300, 150.0), (50, 300.0), (1, 200.0)] {
            let x = noise(n, 7);
            let f = GaussianFilter::new(sigma, 4.0);
            assert!(f.radius() > FFT_RADIUS);
            let direct = f.apply_direct_on(Isa::Baseline, &x);
            let fft = f.apply_fft(&x);
            let folded = f.apply_folded(&x);
            for (path, y) in [("fft", &fft), ("folded", &folded)] {
                let worst = direct
                    .iter()
                    .zip(y)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                assert!(worst < 1e-13, "{path} n {n} sigma {sigma}: {worst}");
            }
            let picked = if f.radius() >= n { folded } else { fft };
            assert_eq!(f.apply(&x), picked);
        }
    }

    #[test]
    fn a_kernel_far_wider_than_the_series_costs_the_series_length() {
        // A 1-unit run on the default grid (dt 5e-5) with the default filter: radius 320000
        // over 20001 samples, folded onto 40002. Against the direct sum on a shorter series.
        let x = noise(20001, 5);
        let f = GaussianFilter::new(4.0 / 5e-5, 4.0);
        assert_eq!(f.radius(), 320_000);
        let y = f.apply(&x);
        assert_eq!(y.len(), x.len());
        let short = noise(700, 9);
        let g = GaussianFilter::new(3000.0, 4.0);
        let direct = g.apply_direct_on(Isa::Baseline, &short);
        let folded = g.apply(&short);
        let worst = direct
            .iter()
            .zip(&folded)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-13, "{worst}");
    }

    #[test]
    fn an_unbounded_reach_stops_at_the_limit_and_the_muscles_refuse_it() {
        // sigma 1e20 samples: no allocation of 1e21 weights, no panic.
        let f = GaussianFilter::new(1e20, 4.0);
        assert_eq!(f.radius(), MAX_RADIUS);
        let e = GaussianFilter::of_muscles(
            &MuscleConfig {
                sigma: 1e9,
                truncate: 4.0,
            },
            0.1,
        )
        .unwrap_err();
        assert!(e.to_string().contains("muscles.sigma"), "{e}");
        assert!(e.to_string().contains("at most 10000000"), "{e}");
    }

    #[test]
    fn wide_kernels_cost_what_narrow_ones_cost() {
        // 20001 samples with a radius of 32000: the direct sum would take 1.3e9 multiply-adds
        // per series; the FFT path is what `apply` picks.
        let x = noise(20001, 3);
        let f = GaussianFilter::new(8000.0, 4.0);
        let y = f.apply(&x);
        assert_eq!(y.len(), x.len());
        let mean = x.iter().sum::<f64>() / x.len() as f64;
        assert!(y.iter().all(|v| (v - mean).abs() < 0.05));
    }

    #[test]
    fn gain_is_the_response_to_a_sinusoid() {
        let f = GaussianFilter::new(12.0, 4.0);
        assert!((f.gain(0.0) - 1.0).abs() < 1e-15);
        for theta in [0.01, 0.05, 0.2] {
            let x: Vec<f64> = (0..2000).map(|i| (theta * i as f64).cos()).collect();
            let y = f.apply(&x);
            // Away from the ends the output is the input times the gain.
            let i = 1000;
            assert!((y[i] - f.gain(theta) * x[i]).abs() < 1e-12, "{theta}");
            // And the sampled Gaussian's gain is the continuous one's (truncation at 4 sigma).
            let continuous = (-0.5 * (theta * 12.0f64).powi(2)).exp();
            assert!((f.gain(theta) - continuous).abs() < 1e-3, "{theta}");
        }
    }

    #[test]
    fn degenerate_widths_are_the_identity() {
        let x = noise(10, 1);
        for sigma in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert_eq!(GaussianFilter::new(sigma, 4.0).apply(&x), x);
        }
    }
}

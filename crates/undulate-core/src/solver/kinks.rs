//! Kink prediction: where the next switching function of a piecewise-smooth system
//! ([`super::PiecewiseSmooth::switching`]) crosses zero, so that a step can end on it. Shared by the
//! native DOP853 (which ends steps on the kinks) and the native DOPRI5 (which cuts steps to end
//! just past them and switches mode there).

use super::Switching;
use super::kernels::{Chunk, W, flat, flat_mut};
use crate::simd::Simd;

/// A kink closer to the step's start than this fraction is left to the ordinary controller.
pub(super) const KINK_THETA_MIN: f64 = 1e-3;

/// The first `tau > 0` where `g + r tau + q tau^2` vanishes (infinite if none). A function that
/// starts on zero is left to the step-size controller.
#[inline]
fn first_crossing(g: f64, r: f64, q: f64) -> f64 {
    if g == 0.0 {
        return f64::INFINITY;
    }
    let linear = if g * r < 0.0 { -g / r } else { f64::INFINITY };
    if q == 0.0 {
        return linear;
    }
    let disc = r * r - 4.0 * q * g;
    if disc < 0.0 {
        return f64::INFINITY;
    }
    // The cancellation-free pair of roots: t / q and g / t.
    let t = -0.5 * (r + r.signum() * disc.sqrt());
    let mut best = f64::INFINITY;
    for root in [t / q, g / t] {
        if root > 0.0 && root < best {
            best = root;
        }
    }
    best
}

/// Per lane, whether `g + r tau + q tau^2` may vanish within `0 < tau <= h`, given only the bound
/// `|q| <= 0.5 |dr| inv_dt` (the rate's change `dr` over the time `1 / inv_dt` since the last
/// prediction). A lane is ruled out where `|g|` exceeds everything the other terms can add, with
/// a margin for rounding. Cheap (no square root, no division, eight functions at once), so the
/// kink prediction runs it first and leaves the exact root to the few lanes it cannot rule out.
/// # Safety
/// The CPU must run `V`'s instructions (see [`Simd`]).
#[inline(always)]
unsafe fn may_cross<V: Simd>(g: V, r: V, dr: V, inv_dt: V, h: V) -> u8 {
    // SAFETY: the CPU runs `V`'s instructions (this function's contract), which is all the
    // unsafe calls below require.
    unsafe {
        let q_bound = V::splat(0.5).mul(dr.abs()).mul(inv_dt);
        let reach = r.abs().mul(h).add(q_bound.mul(h).mul(h));
        g.abs()
            .not_greater(V::splat(CANNOT_CROSS_MARGIN).mul(reach))
    }
}

/// [`may_cross`]'s allowance for rounding.
const CANNOT_CROSS_MARGIN: f64 = 1.001;

/// The kink landings' state, shared by the native DOP853 and DOPRI5 (which uses only the
/// prediction, aimed 1% past the kink): the switching functions at
/// the step's start, their rates at the last prediction, and whether the step being tried was
/// cut short to end on a kink.
///
/// The per-function buffers are padded to whole chunks so that the prediction's filter runs in
/// vectors; the padding (`g0 = +inf`, rates 0) can never be a candidate.
pub(super) struct Kinks {
    nsw: usize,
    g0: Vec<Chunk>,
    g1: Vec<f64>,
    g_zero: Vec<Chunk>,
    rate: Vec<Chunk>,
    rate_prev: Vec<Chunk>,
    rate_change: Vec<Chunk>,
    x_rate: Option<f64>,
    predicted: bool,
    /// How far past a predicted kink a landing aims, as a fraction of the step.
    overshoot: f64,
    /// Whether `rate` already holds `g(k1)` for the next prediction ([`Kinks::given_rates`]).
    rates_given: bool,
    /// Whether the step being tried ends on a predicted or bracketed kink.
    pub(super) landing: bool,
}

impl Kinks {
    /// The switching functions of `rhs` at the start state `y`.
    pub(super) fn new(sw: Switching<'_>, y: &[f64]) -> Self {
        let nsw = sw.count();
        let chunks = || vec![Chunk::default(); nsw.div_ceil(W)];
        let mut k = Kinks {
            nsw,
            g0: chunks(),
            g1: vec![0.0; nsw],
            g_zero: chunks(),
            rate: chunks(),
            rate_prev: chunks(),
            rate_change: chunks(),
            x_rate: None,
            predicted: true,
            overshoot: 1e-9,
            rates_given: false,
            landing: false,
        };
        for i in nsw..k.g0.len() * W {
            k.g0[i / W][i % W] = f64::INFINITY;
        }
        sw.switching(y, flat_mut(&mut k.g0, nsw));
        // Switching functions are affine, so their rates are g(k1) - g(0).
        if nsw > 0 {
            sw.switching(&vec![0.0; y.len()], flat_mut(&mut k.g_zero, nsw));
        }
        k
    }

    /// The step `h` from `x`, cut to end on the next kink predicted from the switching functions'
    /// rates `g(k1) - g(0)` and their change since the last prediction (a quadratic in time: a
    /// kink that comes from a curving approach, a neuron turning towards its neighbour, is missed
    /// by a straight line). Predicts once per accepted step, and not for a landing's retry.
    ///
    /// Most switching functions are far from zero: a vector filter ([`may_cross`]) rules out
    /// those that cannot reach it within the step, and only the rest (0.7 per prediction on the
    /// default network, of 24) get the exact root. As a scalar loop over all functions the filter
    /// was an eighth of a DOPRI5 solve; the vector form does the same arithmetic, lane by lane.
    /// # Safety
    /// The CPU must run `V`'s instructions (see [`Simd`]).
    #[inline(always)]
    pub(super) unsafe fn predict<V: Simd>(
        &mut self,
        sw: Switching<'_>,
        k1: &[f64],
        x: f64,
        h: f64,
    ) -> f64 {
        // SAFETY: the CPU runs `V`'s instructions (this function's contract), which is all the
        // unsafe calls below require.
        unsafe {
            let nsw = self.nsw;
            if nsw == 0 || self.predicted || self.landing {
                return h;
            }
            self.predicted = true;
            if self.rates_given {
                self.rates_given = false;
            } else {
                sw.switching(k1, flat_mut(&mut self.rate, nsw));
            }
            let dt = self.x_rate.map_or(0.0, |xr| x - xr);
            let inv_dt = if dt > 0.0 { 1.0 / dt } else { 0.0 };
            let (hv, inv) = (V::splat(h), V::splat(inv_dt));
            let mut tau = f64::INFINITY;
            for i in 0..self.g0.len() {
                let r = V::load(&self.rate[i]).sub(V::load(&self.g_zero[i]));
                let dr = r.sub(V::load(&self.rate_prev[i]));
                r.store(&mut self.rate_prev[i]);
                dr.store(&mut self.rate_change[i]);
                let mut candidates = may_cross(V::load(&self.g0[i]), r, dr, inv, hv);
                while candidates != 0 {
                    let j = i * W + candidates.trailing_zeros() as usize;
                    candidates &= candidates - 1;
                    let t = self.crossing(j, dt);
                    // A kink right at the start (a landing that stopped a hair short) is harmless
                    // and must not hide the next one.
                    if t > KINK_THETA_MIN * h {
                        tau = tau.min(t);
                    }
                }
            }
            self.x_rate = Some(x);
            if tau < h {
                self.landing = true;
                tau * (1.0 + self.overshoot)
            } else {
                h
            }
        }
    }

    /// Landings aim `overshoot` (a fraction of the step) past the predicted kink rather than a
    /// hair (1e-9) past it.
    pub(super) fn aiming_past(mut self, overshoot: f64) -> Self {
        self.overshoot = overshoot;
        self
    }

    /// The first crossing of switching function `j` after the step's start, from the quadratic
    /// of its last prediction (`dt` since the one before).
    #[inline(never)]
    fn crossing(&self, j: usize, dt: f64) -> f64 {
        let (r, dr) = (self.rate_prev[j / W][j % W], self.rate_change[j / W][j % W]);
        let half_accel = if dt > 0.0 { 0.5 * dr / dt } else { 0.0 };
        first_crossing(self.g0[j / W][j % W], r, half_accel)
    }

    /// The next prediction's `g(k1)`, already computed by the caller.
    pub(super) fn given_rates(&mut self, g_k1: &[f64]) {
        flat_mut(&mut self.rate, self.nsw).copy_from_slice(g_k1);
        self.rates_given = true;
    }

    /// An accepted step ended where the switching functions are `g`: they start the next.
    pub(super) fn accepted_at(&mut self, g: &[f64]) {
        flat_mut(&mut self.g0, self.nsw).copy_from_slice(g);
        self.predicted = false;
        self.rates_given = false;
    }

    /// An accepted step ended at `y`: its switching functions start the next.
    pub(super) fn accepted(&mut self, sw: Switching<'_>, y: &[f64]) {
        if self.nsw > 0 {
            sw.switching(y, flat_mut(&mut self.g0, self.nsw));
            self.predicted = false;
        }
    }

    /// A step `h` was rejected with trial end `ynew`: if it crossed a kink of the right-hand side
    /// (a rectifier switching), the retry ends on the kink, where both sides are smooth, instead
    /// of being shrunk until the kink's O(h^3) error fits the tolerance. `None` to let the
    /// controller decide.
    pub(super) fn rejected(&mut self, sw: Switching<'_>, ynew: &[f64], h: f64) -> Option<f64> {
        if self.nsw == 0 || self.landing {
            return None;
        }
        sw.switching(ynew, &mut self.g1);
        let mut theta = 1.0;
        for (&a, &b) in flat(&self.g0, self.nsw).iter().zip(&self.g1) {
            if (a > 0.0 && b < 0.0) || (a < 0.0 && b > 0.0) {
                // As in the prediction, a crossing at the very start is harmless.
                let th = a / (a - b);
                if th > KINK_THETA_MIN {
                    theta = f64::min(theta, th);
                }
            }
        }
        (theta < 1.0).then(|| {
            self.landing = true;
            theta * h * (1.0 + 1e-9)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[cfg(target_arch = "x86_64")]
    use crate::isa::Isa;
    use crate::simd::{Lane, Portable};

    /// What the cheap test rules out, the exact root finding would never have landed on.
    #[test]
    fn a_ruled_out_switching_function_has_no_root_within_the_step() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut uniform = |lo: f64, hi: f64| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            lo + (hi - lo) * (state >> 11) as f64 / (1u64 << 53) as f64
        };
        /// # Safety
        /// The CPU must run `V`.
        unsafe fn mask<V: Simd>(g: &Lane, r: &Lane, dr: &Lane, inv_dt: &Lane, h: &Lane) -> u8 {
            // SAFETY: the CPU runs `V`'s instructions (this function's contract), which is all
            // `V::load` and `may_cross` require.
            unsafe {
                may_cross(
                    V::load(g),
                    V::load(r),
                    V::load(dr),
                    V::load(inv_dt),
                    V::load(h),
                )
            }
        }
        let (mut ruled_out, mut kept) = (0, 0);
        for _ in 0..25_000 {
            let mut lanes = [[0.0; W]; 5];
            #[allow(clippy::needless_range_loop, reason = "`l` indexes five rows of lanes")]
            for l in 0..W {
                lanes[0][l] = uniform(-1.0, 1.0) * 10f64.powf(uniform(-8.0, 0.0));
                lanes[1][l] = uniform(-3.0, 3.0);
                lanes[2][l] = uniform(-1.0, 1.0) * 10f64.powf(uniform(-6.0, 0.0));
                lanes[3][l] = 1.0 / 10f64.powf(uniform(-4.0, 0.0));
                lanes[4][l] = 10f64.powf(uniform(-4.0, 0.0));
            }
            let [g, r, dr, inv_dt, h] = &lanes;
            // SAFETY: the portable path runs everywhere.
            let m = unsafe { mask::<Portable>(g, r, dr, inv_dt, h) };
            #[cfg(target_arch = "x86_64")]
            if Isa::available().contains(&Isa::Avx2) {
                #[target_feature(enable = "avx2")]
                fn avx2(l: &[Lane; 5]) -> u8 {
                    // SAFETY: compiled with AVX2, called only where the CPU has it.
                    unsafe { mask::<crate::simd::Avx2>(&l[0], &l[1], &l[2], &l[3], &l[4]) }
                }
                // SAFETY: the CPU has AVX2.
                assert_eq!(unsafe { avx2(&lanes) }, m);
            }
            #[cfg(target_arch = "x86_64")]
            if Isa::available().contains(&Isa::Avx512) {
                #[target_feature(enable = "avx512f")]
                fn avx512(l: &[Lane; 5]) -> u8 {
                    // SAFETY: compiled with AVX-512F, called only where the CPU has it.
                    unsafe { mask::<crate::simd::Avx512>(&l[0], &l[1], &l[2], &l[3], &l[4]) }
                }
                // SAFETY: the CPU has AVX-512F.
                assert_eq!(unsafe { avx512(&lanes) }, m);
            }
            for l in 0..W {
                if m & (1 << l) == 0 {
                    ruled_out += 1;
                    let t = first_crossing(g[l], r[l], 0.5 * dr[l] * inv_dt[l]);
                    assert!(t > h[l], "lane {l} of {lanes:?}: root at {t}");
                } else {
                    kept += 1;
                }
            }
        }
        // Both branches are exercised.
        assert!(
            ruled_out > 10_000 && kept > 10_000,
            "{ruled_out} ruled out, {kept} kept"
        );
    }
}

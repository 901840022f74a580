//! A native, allocation-free DOP853 integrator that ends steps on the network's kinks.
//!
//! Why a hand-written integrator when the `differential-equations` crate already has DOP853
//! ([`super::CrateIntegrator`], kept as the reference path and tested against this one)?
//!
//! * **Kinks.** The rectified coupling `D max(v_pre - v_post, 0)` makes the right-hand side only
//!   continuous, with a jump in its derivative whenever a rectifier switches. A step across such a
//!   kink has an `O(h^3)` local error whatever the method's order, so a standard controller rejects
//!   it and shrinks the step until the kink's error fits: on the paper's network about 45% of all
//!   steps are rejected at rtol 1e-9. Here the system exposes its switching functions
//!   ([`OdeRhs::switching`]: `v_pre - v_post` per rectified edge, `v -+ 1` per piecewise-linear
//!   neuron); the integrator predicts the next sign change from their rates and the rates' change
//!   since the last step (a quadratic in time, since most kinks come from one neuron curving
//!   towards its neighbour) and ends the step on it, and a step that was rejected across a kink is
//!   retried ending on the kink. A crossing within the first 0.1% of a step (a landing that fell a
//!   hair short) is ignored: it is harmless, and it must not hide the next kink. After a kink the
//!   controller starts from the landing step's own estimate. Measured on the default network, at
//!   the accuracy of the paper's odeint pipeline (worst grid deviation 3.5e-5): 167k right-hand-side
//!   evaluations, against 346k for plain DOP853 and 199k for this integrator's first, linear
//!   prediction. No general-purpose crate offers step control on switching surfaces.
//! * **What the landings cost, and why they stay.** About half of all accepted steps are landings
//!   (5.3k of 10.4k at rtol 1e-6; with plain coupling the network needs 3.7k steps): a far
//!   prediction often falls short, a second, short landing follows, and the step size regrows
//!   from that short step. Every way measured to spend fewer steps there lost accuracy faster than
//!   it saved evaluations, over rtol 1e-6..1e-8 (worst grid deviation from the SciPy reference;
//!   this integrator at rtol 3.2e-8: 167k evaluations, 3.5e-5): resuming the step size from before
//!   the cut (161k, 2.5e-4 at rtol 3.2e-8), resuming it only after a short second landing (138k,
//!   2.0e-4), ignoring crossings in the first 5% of a step (183k, 8.9e-4), aiming 2% past the
//!   prediction (161k, 8.4e-5), refusing every step that crosses a switching surface (185k,
//!   4.7e-5), and retrying a landing that fell short, extended by a Newton step on its switching
//!   function (159k, 1.4e-4). The worst deviation is spike timing (the head's phase and the
//!   pairs near their firing threshold), and spike timing is most sensitive right at the kinks:
//!   the short steps after a landing are what buys the accuracy. (For the same reason a
//!   rounding-level change to the step sizes, such as computing the controller's 1/8 power with
//!   square roots, moves these worst deviations by up to 2x: compare variants over several
//!   tolerances, never at one.)
//! * **No allocation in the step.** The crate clones its `Vec` state for every stage; this works
//!   over preallocated buffers.
//! * **Vectors.** States are padded to whole `[f64; 8]` chunks so every stage loop runs without a
//!   remainder, and the integrator is compiled for the baseline, AVX2 and AVX-512 and picks the
//!   widest at run time ([`crate::isa`]); all paths give the same bits.
//!
//! Otherwise it follows Hairer's `dop853.f`: same stages, the same mixed 5th/3rd-order error norm,
//! step-size rules and initial-step heuristic, and the same 7th-order dense output, which fills the
//! uniform output grid.
//!
//! The kink prediction (`Kinks`) serves a second method as well: `solver::native_dopri5`, DOPRI5
//! for `solver.method = "dopri5"`, which goes further: it integrates each rectifier mode's smooth
//! field, cuts steps to end just past the predicted kinks and switches mode there. At the paper's
//! odeint accuracy it needs 88k evaluations where this DOP853 needs 161k.

use super::dop853_tableau::*;
use super::{
    Integrator, OdeRhs, Samples, SolveError, SolveStats, SolverSettings, TimeGrid, check_input,
};
use crate::isa::Isa;
use crate::model::Method;
use crate::simd::{Portable, Simd};
use std::time::Instant;

/// The native integrators (`solver.backend = "native"`): DOP853, and DOPRI5
/// (`solver::native_dopri5`) for `solver.method = "dopri5"`.
#[derive(Debug, Clone, Copy, Default)]
pub struct NativeIntegrator;

/// Step-size control constants of dop853.f (its defaults).
const SAFE: f64 = 0.9;
const FAC1: f64 = 0.333;
const FAC2: f64 = 6.0;
const BETA: f64 = 0.0;
/// A kink closer to the step's start than this fraction is left to the ordinary controller.
pub(super) const KINK_THETA_MIN: f64 = 1e-3;

/// Components per chunk. The stage arithmetic runs over `[f64; W]` chunks, with the vector
/// operations of [`crate::simd`] (one AVX-512, two AVX2 instructions, or a portable loop per
/// operation) and no remainder loop; states are
/// padded with zeros to whole chunks (the right-hand side only ever sees the real components, so
/// the padding stays zero).
pub(super) const W: usize = crate::simd::LANES;
pub(super) type Chunk = crate::simd::Aligned;

/// The stage weights as vectors.
/// # Safety
/// The CPU must run `V`'s instructions (see [`Simd`]).
#[allow(unsafe_op_in_unsafe_fn)]
#[inline(always)]
unsafe fn weights<V: Simd, const M: usize>(terms: &[(f64, &[Chunk]); M]) -> [V; M] {
    let mut a = [V::splat(0.0); M];
    for j in 0..M {
        a[j] = V::splat(terms[j].0);
    }
    a
}

/// `sum_j a_j k_j[i]`, in stage order.
/// # Safety
/// As [`weights`], and `i` must index every `k_j`.
#[allow(unsafe_op_in_unsafe_fn)]
#[inline(always)]
unsafe fn weighted<V: Simd, const M: usize>(
    a: &[V; M],
    terms: &[(f64, &[Chunk]); M],
    i: usize,
) -> V {
    // Unchecked so that the unrolled sum keeps its pointers in registers. The sum starts from
    // the first term, not from zero: one addition fewer per chunk and stage.
    let mut acc = a[0].mul(V::load(terms[0].1.get_unchecked(i)));
    for j in 1..M {
        acc = acc.add(a[j].mul(V::load(terms[j].1.get_unchecked(i))));
    }
    acc
}

/// `out = y + h * sum(c_j k_j)`, the sum in stage order.
/// # Safety
/// The CPU must run `V`'s instructions (see [`Simd`]).
#[allow(unsafe_op_in_unsafe_fn)]
#[inline(always)]
pub(super) unsafe fn combine<V: Simd, const M: usize>(
    out: &mut [Chunk],
    y: &[Chunk],
    h: f64,
    terms: [(f64, &[Chunk]); M],
) {
    let c = out.len();
    let y = &y[..c];
    assert!(terms.iter().all(|(_, k)| k.len() >= c));
    let (hv, a) = (V::splat(h), weights::<V, M>(&terms));
    for i in 0..c {
        // SAFETY (of `weighted`): i < c <= every k's length (asserted above).
        V::load(&y[i])
            .add(hv.mul(weighted(&a, &terms, i)))
            .store(&mut out[i]);
    }
}

/// `out = sum(c_j k_j)`, in stage order.
/// # Safety
/// The CPU must run `V`'s instructions (see [`Simd`]).
#[allow(unsafe_op_in_unsafe_fn)]
#[inline(always)]
unsafe fn sum<V: Simd, const M: usize>(out: &mut [Chunk], terms: [(f64, &[Chunk]); M]) {
    let c = out.len();
    assert!(terms.iter().all(|(_, k)| k.len() >= c));
    let a = weights::<V, M>(&terms);
    for i in 0..c {
        // SAFETY (of `weighted`): as in `combine`.
        weighted(&a, &terms, i).store(&mut out[i]);
    }
}

#[inline(always)]
pub(super) fn flat(c: &[Chunk], n: usize) -> &[f64] {
    &crate::simd::flatten(c)[..n]
}

#[inline(always)]
pub(super) fn flat_mut(c: &mut [Chunk], n: usize) -> &mut [f64] {
    &mut crate::simd::flatten_mut(c)[..n]
}

/// Buffers of one solve: stages `k[1..=16]`, the state, the trial state, the dense-output
/// coefficients, all in zero-padded chunks.
struct Work {
    k: [Vec<Chunk>; 17],
    y: Vec<Chunk>,
    ytmp: Vec<Chunk>,
    ynew: Vec<Chunk>,
    cont: [Vec<Chunk>; 8],
    /// 0 on real components, 1 on padding: added to the error scale so that padding contributes
    /// exactly 0 to the norm even when `atol = 0`.
    pad: Vec<Chunk>,
    sample: Vec<Chunk>,
}

impl Work {
    fn new(n: usize) -> Self {
        let c = n.div_ceil(W);
        let zeros = || vec![Chunk::default(); c];
        let mut pad = zeros();
        for i in n..c * W {
            pad[i / W][i % W] = 1.0;
        }
        Work {
            k: std::array::from_fn(|_| zeros()),
            y: zeros(),
            ytmp: zeros(),
            ynew: zeros(),
            cont: std::array::from_fn(|_| zeros()),
            pad,
            sample: zeros(),
        }
    }
}

/// The 7th-order dense output at `s = (t - x_old)/h` (Hairer's `contd8`).
/// # Safety
/// The CPU must run `V`'s instructions (see [`Simd`]).
#[allow(unsafe_op_in_unsafe_fn)]
#[inline(always)]
unsafe fn dense<V: Simd>(cont: &[Vec<Chunk>; 8], s: f64, out: &mut [Chunk]) {
    let (sv, s1) = (V::splat(s), V::splat(1.0 - s));
    let c = out.len();
    let [c0, c1, c2, c3, c4, c5, c6, c7] = cont;
    let (c0, c1, c2, c3) = (&c0[..c], &c1[..c], &c2[..c], &c3[..c]);
    let (c4, c5, c6, c7) = (&c4[..c], &c5[..c], &c6[..c], &c7[..c]);
    for i in 0..c {
        let conpar = V::load(&c4[i])
            .add(sv.mul(V::load(&c5[i]).add(s1.mul(V::load(&c6[i]).add(sv.mul(V::load(&c7[i])))))));
        V::load(&c0[i])
            .add(
                sv.mul(
                    V::load(&c1[i]).add(
                        s1.mul(V::load(&c2[i]).add(sv.mul(V::load(&c3[i]).add(s1.mul(conpar))))),
                    ),
                ),
            )
            .store(&mut out[i]);
    }
}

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
#[allow(unsafe_op_in_unsafe_fn)]
#[inline(always)]
unsafe fn may_cross<V: Simd>(g: V, r: V, dr: V, inv_dt: V, h: V) -> u8 {
    let q_bound = V::splat(0.5).mul(dr.abs()).mul(inv_dt);
    let reach = r.abs().mul(h).add(q_bound.mul(h).mul(h));
    g.abs()
        .not_greater(V::splat(CANNOT_CROSS_MARGIN).mul(reach))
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
    pub(super) fn new(rhs: &dyn OdeRhs, y: &[f64]) -> Self {
        let nsw = rhs.switching_count();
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
        rhs.switching(y, flat_mut(&mut k.g0, nsw));
        // Switching functions are affine, so their rates are g(k1) - g(0).
        if nsw > 0 {
            rhs.switching(&vec![0.0; y.len()], flat_mut(&mut k.g_zero, nsw));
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
    #[allow(unsafe_op_in_unsafe_fn)]
    #[inline(always)]
    pub(super) unsafe fn predict<V: Simd>(
        &mut self,
        rhs: &dyn OdeRhs,
        k1: &[f64],
        x: f64,
        h: f64,
    ) -> f64 {
        let nsw = self.nsw;
        if nsw == 0 || self.predicted || self.landing {
            return h;
        }
        self.predicted = true;
        if self.rates_given {
            self.rates_given = false;
        } else {
            rhs.switching(k1, flat_mut(&mut self.rate, nsw));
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
    pub(super) fn accepted(&mut self, rhs: &dyn OdeRhs, y: &[f64]) {
        if self.nsw > 0 {
            rhs.switching(y, flat_mut(&mut self.g0, self.nsw));
            self.predicted = false;
        }
    }

    /// A step `h` was rejected with trial end `ynew`: if it crossed a kink of the right-hand side
    /// (a rectifier switching), the retry ends on the kink, where both sides are smooth, instead
    /// of being shrunk until the kink's O(h^3) error fits the tolerance. `None` to let the
    /// controller decide.
    pub(super) fn rejected(&mut self, rhs: &dyn OdeRhs, ynew: &[f64], h: f64) -> Option<f64> {
        if self.nsw == 0 || self.landing {
            return None;
        }
        rhs.switching(ynew, &mut self.g1);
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

/// Hairer's initial step heuristic (`hinit`) for a method of order `order`.
#[allow(clippy::too_many_arguments)]
pub(super) fn initial_step(
    order: f64,
    rhs: &dyn OdeRhs,
    x: f64,
    y: &[f64],
    f0: &[f64],
    settings: &SolverSettings,
    hmax: f64,
    y1: &mut [f64],
    f1: &mut [f64],
) -> f64 {
    let n = y.len();
    let sk = |i: usize| settings.atol + settings.rtol * y[i].abs();
    let mut dnf = 0.0;
    let mut dny = 0.0;
    for i in 0..n {
        dnf += (f0[i] / sk(i)).powi(2);
        dny += (y[i] / sk(i)).powi(2);
    }
    let mut h = if dnf <= 1e-10 || dny <= 1e-10 {
        1e-6
    } else {
        (dny / dnf).sqrt() * 0.01
    };
    h = h.min(hmax);
    for i in 0..n {
        y1[i] = y[i] + h * f0[i];
    }
    rhs.rhs(x + h, y1, f1);
    let mut der2 = 0.0;
    for i in 0..n {
        der2 += ((f1[i] - f0[i]) / sk(i)).powi(2);
    }
    let der2 = der2.sqrt() / h;
    let der12 = der2.abs().max(dnf.sqrt());
    let h1 = if der12 <= 1e-15 {
        (1e-6f64).max(h.abs() * 1e-3)
    } else {
        (0.01 / der12).powf(1.0 / order)
    };
    (100.0 * h.abs()).min(h1).min(hmax)
}

impl Integrator for NativeIntegrator {
    fn name(&self, settings: &SolverSettings) -> String {
        format!("undulate native {}", settings.method.name())
    }

    fn solve(
        &self,
        rhs: &dyn OdeRhs,
        y0: &[f64],
        grid: &TimeGrid,
        settings: &SolverSettings,
    ) -> Result<Samples, SolveError> {
        solve_with(Isa::detect(), rhs, y0, grid, settings)
    }
}

/// [`NativeIntegrator::solve`] on a chosen instruction-set path (for tests and benchmarks; the
/// integrator itself picks [`Isa::detect`]).
pub fn solve_with(
    isa: Isa,
    rhs: &dyn OdeRhs,
    y0: &[f64],
    grid: &TimeGrid,
    settings: &SolverSettings,
) -> Result<Samples, SolveError> {
    if !Isa::available().contains(&isa) {
        return Err(SolveError::BadInput(format!(
            "this CPU has no {} instructions",
            isa.name()
        )));
    }
    match isa {
        // SAFETY: the portable path runs on every CPU.
        Isa::Baseline => unsafe { solve_impl::<Portable>(rhs, y0, grid, settings) },
        // SAFETY: the CPU supports the path's instructions (checked above).
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => unsafe { solve_avx2(rhs, y0, grid, settings) },
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => unsafe { solve_avx512(rhs, y0, grid, settings) },
        #[cfg(not(target_arch = "x86_64"))]
        // SAFETY: as above.
        _ => unsafe { solve_impl::<Portable>(rhs, y0, grid, settings) },
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn solve_avx2(
    rhs: &dyn OdeRhs,
    y0: &[f64],
    grid: &TimeGrid,
    settings: &SolverSettings,
) -> Result<Samples, SolveError> {
    // SAFETY: only called once the CPU was found to have AVX2.
    unsafe { solve_impl::<crate::simd::Avx2>(rhs, y0, grid, settings) }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn solve_avx512(
    rhs: &dyn OdeRhs,
    y0: &[f64],
    grid: &TimeGrid,
    settings: &SolverSettings,
) -> Result<Samples, SolveError> {
    // SAFETY: only called once the CPU was found to have AVX-512F.
    unsafe { solve_impl::<crate::simd::Avx512>(rhs, y0, grid, settings) }
}

/// # Safety
/// The CPU must run `V`'s instructions (see [`Simd`]).
#[allow(unsafe_op_in_unsafe_fn)]
#[inline(always)]
unsafe fn solve_impl<V: Simd>(
    rhs: &dyn OdeRhs,
    y0: &[f64],
    grid: &TimeGrid,
    settings: &SolverSettings,
) -> Result<Samples, SolveError> {
    {
        check_input(rhs, y0, grid)?;
        if settings.method == Method::Dopri5 {
            return super::native_dopri5::solve_impl::<V>(rhs, y0, grid, settings);
        }
        if settings.method != Method::Dop853 {
            return Err(SolveError::BadInput(format!(
                "the native backend implements dop853 and dopri5, not {} (use solver.backend = \"crate\")",
                settings.method.name()
            )));
        }
        let start = Instant::now();
        let n = rhs.dim();
        let mut out = super::output_buffer(n * grid.samples);
        out.extend_from_slice(y0);
        let mut next = 1usize;

        let mut w = Work::new(n);
        flat_mut(&mut w.y, n).copy_from_slice(y0);
        let mut x = grid.t_start;
        let x_end = grid.t_end;
        let hmax = if settings.max_step.is_finite() {
            settings.max_step
        } else {
            x_end - x
        };
        let (rtol, atol) = (settings.rtol, settings.atol);
        let mut stats = SolveStats::default();

        rhs.rhs(x, flat(&w.y, n), flat_mut(&mut w.k[1], n));
        stats.rhs_evaluations += 1;
        let mut h = {
            let (k1, rest) = w.k.split_at_mut(2);
            let h = initial_step(
                8.0,
                rhs,
                x,
                flat(&w.y, n),
                flat(&k1[1], n),
                settings,
                hmax,
                flat_mut(&mut w.ytmp, n),
                flat_mut(&mut rest[0], n),
            );
            stats.rhs_evaluations += 1;
            h
        };
        let expo1 = 1.0 / 8.0 - BETA * 0.2;
        let facc1 = 1.0 / FAC1;
        let facc2 = 1.0 / FAC2;
        let mut facold: f64 = 1e-4;
        let mut reject = false;
        let mut last = false;
        let mut nstep = 0usize;
        // Kink landings.
        let mut kinks = Kinks::new(rhs, flat(&w.y, n));

        loop {
            if nstep >= settings.max_steps {
                return Err(SolveError::MaxSteps { t: x, steps: nstep });
            }
            if 0.1 * h.abs() <= f64::EPSILON * x.abs() {
                return Err(SolveError::StepSize { t: x });
            }
            // End the step on the next kink, if one is predicted within it.
            h = kinks.predict::<V>(rhs, flat(&w.k[1], n), x, h);
            if (x + 1.01 * h - x_end) > 0.0 {
                h = x_end - x;
                last = true;
            }
            nstep += 1;
            let k = &mut w.k;
            let (y, yt, ynew) = (&w.y, &mut w.ytmp, &mut w.ynew);
            macro_rules! stage {
                ($s:expr, $c:expr, [$( ($a:expr, $j:expr) ),+]) => {{
                    combine::<V, _>(yt, y, h, [$( ($a, &k[$j][..]) ),+]);
                    rhs.rhs(x + $c * h, flat(yt, n), flat_mut(&mut k[$s], n));
                }};
            }
            stage!(2, C2, [(A2_1, 1)]);
            stage!(3, C3, [(A3_1, 1), (A3_2, 2)]);
            stage!(4, C4, [(A4_1, 1), (A4_3, 3)]);
            stage!(5, C5, [(A5_1, 1), (A5_3, 3), (A5_4, 4)]);
            stage!(6, C6, [(A6_1, 1), (A6_4, 4), (A6_5, 5)]);
            stage!(7, C7, [(A7_1, 1), (A7_4, 4), (A7_5, 5), (A7_6, 6)]);
            stage!(
                8,
                C8,
                [(A8_1, 1), (A8_4, 4), (A8_5, 5), (A8_6, 6), (A8_7, 7)]
            );
            stage!(
                9,
                C9,
                [
                    (A9_1, 1),
                    (A9_4, 4),
                    (A9_5, 5),
                    (A9_6, 6),
                    (A9_7, 7),
                    (A9_8, 8)
                ]
            );
            stage!(
                10,
                C10,
                [
                    (A10_1, 1),
                    (A10_4, 4),
                    (A10_5, 5),
                    (A10_6, 6),
                    (A10_7, 7),
                    (A10_8, 8),
                    (A10_9, 9)
                ]
            );
            stage!(
                11,
                C11,
                [
                    (A11_1, 1),
                    (A11_4, 4),
                    (A11_5, 5),
                    (A11_6, 6),
                    (A11_7, 7),
                    (A11_8, 8),
                    (A11_9, 9),
                    (A11_10, 10)
                ]
            );
            stage!(
                12,
                1.0,
                [
                    (A12_1, 1),
                    (A12_4, 4),
                    (A12_5, 5),
                    (A12_6, 6),
                    (A12_7, 7),
                    (A12_8, 8),
                    (A12_9, 9),
                    (A12_10, 10),
                    (A12_11, 11)
                ]
            );
            stats.rhs_evaluations += 11;
            // The 8th-order increment (stored in k[13] until the FSAL evaluation overwrites it).
            {
                let (lo, hi) = k.split_at_mut(13);
                sum::<V, 8>(
                    &mut hi[0],
                    [
                        (B1, &lo[1][..]),
                        (B6, &lo[6]),
                        (B7, &lo[7]),
                        (B8, &lo[8]),
                        (B9, &lo[9]),
                        (B10, &lo[10]),
                        (B11, &lo[11]),
                        (B12, &lo[12]),
                    ],
                );
            }
            // Per-lane partial sums of the two error norms, added up in a fixed order at the end:
            // the same bits on every instruction-set path.
            let mut err_l = [0.0; W];
            let mut err2_l = [0.0; W];
            {
                let c = y.len();
                let (k1, k6, k7, k8, k9) =
                    (&k[1][..c], &k[6][..c], &k[7][..c], &k[8][..c], &k[9][..c]);
                let (k10, k11, k12, inc) = (&k[10][..c], &k[11][..c], &k[12][..c], &k[13][..c]);
                let (pad, ynew) = (&w.pad[..c], &mut ynew[..c]);
                let (hv, at, rt) = (V::splat(h), V::splat(atol), V::splat(rtol));
                let bhh = [V::splat(BHH1), V::splat(BHH2), V::splat(BHH3)];
                let e = [E1, E6, E7, E8, E9, E10, E11, E12];
                let mut ev = [V::splat(0.0); 8];
                for j in 0..8 {
                    ev[j] = V::splat(e[j]);
                }
                let (mut acc, mut acc2) = (V::splat(0.0), V::splat(0.0));
                for i in 0..c {
                    let (yc, ic) = (V::load(&y[i]), V::load(&inc[i]));
                    let (c1, c9, c12) = (V::load(&k1[i]), V::load(&k9[i]), V::load(&k12[i]));
                    let yn = yc.add(hv.mul(ic));
                    yn.store(&mut ynew[i]);
                    let sk = at.add(rt.mul(yc.abs().max(yn.abs()))).add(V::load(&pad[i]));
                    let e2 = ic
                        .sub(bhh[0].mul(c1))
                        .sub(bhh[1].mul(c9))
                        .sub(bhh[2].mul(c12));
                    let err = ev[0]
                        .mul(c1)
                        .add(ev[1].mul(V::load(&k6[i])))
                        .add(ev[2].mul(V::load(&k7[i])))
                        .add(ev[3].mul(V::load(&k8[i])))
                        .add(ev[4].mul(c9))
                        .add(ev[5].mul(V::load(&k10[i])))
                        .add(ev[6].mul(V::load(&k11[i])))
                        .add(ev[7].mul(c12));
                    let (r, r2) = (err.div(sk), e2.div(sk));
                    acc = acc.add(r.mul(r));
                    acc2 = acc2.add(r2.mul(r2));
                }
                acc.store(&mut err_l);
                acc2.store(&mut err2_l);
            }
            let err: f64 = err_l.iter().sum();
            let err2: f64 = err2_l.iter().sum();
            let mut deno = err + 0.01 * err2;
            if deno <= 0.0 {
                deno = 1.0;
            }
            let err = h.abs() * err * (1.0 / (deno * n as f64)).sqrt();
            if !err.is_finite()
                && let Some(i) = flat(ynew, n).iter().position(|v| !v.is_finite())
            {
                return Err(SolveError::NonFinite {
                    t: x + h,
                    component: rhs.component_name(i),
                });
            }
            // With beta = 0 the exponent is 1/8: three square roots (correctly rounded on every
            // machine, so still reproducible) instead of a pow call, 2% of a solve.
            let fac11 = if BETA == 0.0 {
                err.sqrt().sqrt().sqrt()
            } else {
                err.powf(expo1)
            };
            // dop853.f's default beta is 0, and x^0 = 1 for every x: skip the call.
            let facold_beta = if BETA == 0.0 { 1.0 } else { facold.powf(BETA) };
            let fac = (fac11 / facold_beta / SAFE).clamp(facc2, facc1);
            let mut hnew = h / fac;
            if err <= 1.0 {
                // Accepted.
                facold = err.max(1e-4);
                stats.steps += 1;
                let xph = x + h;
                rhs.rhs(xph, flat(ynew, n), flat_mut(&mut k[13], n));
                stats.rhs_evaluations += 1;
                if let Some(i) = flat(ynew, n).iter().position(|v| !v.is_finite()) {
                    return Err(SolveError::NonFinite {
                        t: xph,
                        component: rhs.component_name(i),
                    });
                }
                let needs_dense = next < grid.samples && grid.time(next) < xph;
                if needs_dense {
                    {
                        let [c0, c1, c2, c3, c4, c5, c6, c7] = &mut w.cont;
                        let c = y.len();
                        let (k1, k13) = (&k[1][..c], &k[13][..c]);
                        let (c0, c1, c2, c3) =
                            (&mut c0[..c], &mut c1[..c], &mut c2[..c], &mut c3[..c]);
                        let hv = V::splat(h);
                        for i in 0..c {
                            let (yc, ync) = (V::load(&y[i]), V::load(&ynew[i]));
                            let (a, b) = (V::load(&k1[i]), V::load(&k13[i]));
                            let ydiff = ync.sub(yc);
                            let bspl = hv.mul(a).sub(ydiff);
                            yc.store(&mut c0[i]);
                            ydiff.store(&mut c1[i]);
                            bspl.store(&mut c2[i]);
                            ydiff.sub(hv.mul(b)).sub(bspl).store(&mut c3[i]);
                        }
                        for (ci, d) in [
                            (c4, [D4_1, D4_6, D4_7, D4_8, D4_9, D4_10, D4_11, D4_12]),
                            (c5, [D5_1, D5_6, D5_7, D5_8, D5_9, D5_10, D5_11, D5_12]),
                            (c6, [D6_1, D6_6, D6_7, D6_8, D6_9, D6_10, D6_11, D6_12]),
                            (c7, [D7_1, D7_6, D7_7, D7_8, D7_9, D7_10, D7_11, D7_12]),
                        ] {
                            sum::<V, 8>(
                                ci,
                                [
                                    (d[0], &k[1][..]),
                                    (d[1], &k[6]),
                                    (d[2], &k[7]),
                                    (d[3], &k[8]),
                                    (d[4], &k[9]),
                                    (d[5], &k[10]),
                                    (d[6], &k[11]),
                                    (d[7], &k[12]),
                                ],
                            );
                        }
                    }
                    // Three more stages for the 7th-order interpolant.
                    stage!(
                        14,
                        C14,
                        [
                            (A14_1, 1),
                            (A14_7, 7),
                            (A14_8, 8),
                            (A14_9, 9),
                            (A14_10, 10),
                            (A14_11, 11),
                            (A14_12, 12),
                            (A14_13, 13)
                        ]
                    );
                    stage!(
                        15,
                        C15,
                        [
                            (A15_1, 1),
                            (A15_6, 6),
                            (A15_7, 7),
                            (A15_8, 8),
                            (A15_11, 11),
                            (A15_12, 12),
                            (A15_13, 13),
                            (A15_14, 14)
                        ]
                    );
                    stage!(
                        16,
                        C16,
                        [
                            (A16_1, 1),
                            (A16_6, 6),
                            (A16_7, 7),
                            (A16_8, 8),
                            (A16_9, 9),
                            (A16_13, 13),
                            (A16_14, 14),
                            (A16_15, 15)
                        ]
                    );
                    stats.rhs_evaluations += 3;
                    let c = y.len();
                    let (k13, k14, k15, k16) = (&k[13][..c], &k[14][..c], &k[15][..c], &k[16][..c]);
                    let [_, _, _, _, c4, c5, c6, c7] = &mut w.cont;
                    for (cr, d) in [
                        (c4, [D4_13, D4_14, D4_15, D4_16]),
                        (c5, [D5_13, D5_14, D5_15, D5_16]),
                        (c6, [D6_13, D6_14, D6_15, D6_16]),
                        (c7, [D7_13, D7_14, D7_15, D7_16]),
                    ] {
                        let cr = &mut cr[..c];
                        let hv = V::splat(h);
                        let dv = [
                            V::splat(d[0]),
                            V::splat(d[1]),
                            V::splat(d[2]),
                            V::splat(d[3]),
                        ];
                        for i in 0..c {
                            let sum = V::load(&cr[i])
                                .add(dv[0].mul(V::load(&k13[i])))
                                .add(dv[1].mul(V::load(&k14[i])))
                                .add(dv[2].mul(V::load(&k15[i])))
                                .add(dv[3].mul(V::load(&k16[i])));
                            hv.mul(sum).store(&mut cr[i]);
                        }
                    }
                }
                // Grid samples inside (x, xph].
                while next < grid.samples {
                    let t = grid.time(next);
                    if t > xph {
                        break;
                    }
                    if t == xph {
                        out.extend_from_slice(flat(ynew, n));
                    } else {
                        dense::<V>(&w.cont, (t - x) / h, &mut w.sample);
                        out.extend_from_slice(flat(&w.sample, n));
                    }
                    next += 1;
                }
                // FSAL: f(x + h, y_new) is the next step's k1, and y_new its start. Both move by
                // swapping buffers (what is left in k13 and ynew is overwritten before it is read).
                k.swap(1, 13);
                std::mem::swap(&mut w.y, &mut w.ynew);
                x = xph;
                if hnew.abs() > hmax {
                    hnew = hmax;
                }
                // After a kink the controller starts again from the landing step's own estimate:
                // resuming the step size from before the kink was measured to cost accuracy (the
                // dynamics change at a kink: a neuron starts to receive current) for few saved
                // evaluations.
                if kinks.landing {
                    kinks.landing = false;
                } else if reject {
                    hnew = hnew.abs().min(h.abs());
                }
                reject = false;
                kinks.accepted(rhs, flat(&w.y, n));
                if last {
                    break;
                }
            } else {
                hnew = h / facc1.min(fac11 / SAFE);
                // A step rejected across a kink is retried ending on it.
                if let Some(landing) = kinks.rejected(rhs, flat(ynew, n), h) {
                    hnew = landing;
                }
                reject = true;
                if stats.steps >= 1 {
                    stats.rejected_steps += 1;
                }
                last = false;
            }
            h = hnew;
        }
        stats.wall_s = start.elapsed().as_secs_f64();
        Samples::complete(grid, n, out, stats)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simd::Lane;
    use crate::solver::CrateIntegrator;

    struct Oscillator;
    impl OdeRhs for Oscillator {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
            dy[0] = y[1];
            dy[1] = -y[0];
        }
    }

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
        #[allow(unsafe_op_in_unsafe_fn)]
        unsafe fn mask<V: Simd>(g: &Lane, r: &Lane, dr: &Lane, inv_dt: &Lane, h: &Lane) -> u8 {
            may_cross(
                V::load(g),
                V::load(r),
                V::load(dr),
                V::load(inv_dt),
                V::load(h),
            )
        }
        let (mut ruled_out, mut kept) = (0, 0);
        for _ in 0..25_000 {
            let mut lanes = [[0.0; W]; 5];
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

    /// Both native methods at tight tolerances, with the grid accuracy each reaches.
    fn both_methods() -> [(SolverSettings, f64); 2] {
        let dopri5 = SolverSettings {
            method: Method::Dopri5,
            ..SolverSettings::tight()
        };
        [(SolverSettings::tight(), 1e-9), (dopri5, 1e-8)]
    }

    /// The dense output between steps is about as accurate as the steps themselves.
    #[test]
    fn harmonic_oscillator_on_the_grid() {
        let grid = TimeGrid::new(0.0, 50.0, 5001);
        for (settings, bound) in both_methods() {
            let s = NativeIntegrator
                .solve(&Oscillator, &[1.0, 0.0], &grid, &settings)
                .unwrap();
            let mut worst: f64 = 0.0;
            for i in 0..grid.samples {
                let t = grid.time(i);
                worst = worst
                    .max((s.state(i)[0] - t.cos()).abs())
                    .max((s.state(i)[1] + t.sin()).abs());
            }
            assert!(worst < bound, "{:?}: worst {worst:e}", settings.method);
            assert!(s.stats.steps > 10 && s.stats.steps < 20000, "{:?}", s.stats);
        }
    }

    struct Blowup;
    impl OdeRhs for Blowup {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
            dy[0] = y[0] * y[0];
        }
        fn component_name(&self, _i: usize) -> String {
            "x".into()
        }
    }

    #[test]
    fn finite_time_blowup_is_reported() {
        // y' = y^2, y(0) = 1 blows up at t = 1.
        let grid = TimeGrid::new(0.0, 2.0, 3);
        for (settings, _) in both_methods() {
            match NativeIntegrator.solve(&Blowup, &[1.0], &grid, &settings) {
                Err(SolveError::NonFinite { t, component }) => {
                    assert!((0.99..=1.01).contains(&t), "t = {t}");
                    assert_eq!(component, "x");
                }
                Err(SolveError::StepSize { t }) => assert!((0.99..=1.01).contains(&t), "t = {t}"),
                other => panic!("expected a blow-up error, got {other:?}"),
            }
        }
    }

    /// Every instruction-set path gives the same bits, on a system whose size is not a whole
    /// number of chunks (so the padding is exercised too).
    #[test]
    fn every_instruction_set_gives_the_same_bits() {
        let model = crate::Model::from_toml_str(
            "[simulation]\nt_end = 200.0\nsamples = 2001\n[network]\npairs = 5\n[coupling]\nbody_inhibition = -0.05\n",
            "t",
            &[] as &[&str],
        )
        .unwrap();
        let net = crate::Network::from_model(&model).unwrap();
        let sys = crate::system::NetworkSystem::new(&net);
        assert_ne!(sys.dim() % W, 0);
        let y0 = sys.pack(&net.initial_states(&model));
        let grid = crate::grid_of(&model);
        for method in [Method::Dop853, Method::Dopri5] {
            let settings = SolverSettings {
                method,
                ..SolverSettings::from(&model.solver)
            };
            let runs: Vec<Samples> = Isa::available()
                .into_iter()
                .map(|isa| {
                    let sys = sys.clone().with_isa(isa).unwrap();
                    solve_with(isa, &sys, &y0, &grid, &settings).unwrap()
                })
                .collect();
            for r in &runs[1..] {
                assert_eq!(r.y, runs[0].y, "{method:?}");
                assert_eq!(r.stats.rhs_evaluations, runs[0].stats.rhs_evaluations);
            }
        }
    }

    #[test]
    fn agrees_with_the_crate_path_on_the_network() {
        let model = crate::Model::from_toml_str(
            "[simulation]\nt_end = 300.0\nsamples = 3001\n",
            "t",
            &[] as &[&str],
        )
        .unwrap();
        let net = crate::Network::from_model(&model).unwrap();
        let sys = crate::system::NetworkSystem::new(&net);
        let y0 = sys.pack(&net.initial_states(&model));
        let grid = crate::grid_of(&model);
        let tight = SolverSettings {
            rtol: 1e-12,
            atol: 1e-13,
            ..SolverSettings::tight()
        };
        let a = NativeIntegrator.solve(&sys, &y0, &grid, &tight).unwrap();
        let b = CrateIntegrator.solve(&sys, &y0, &grid, &tight).unwrap();
        let worst =
            a.y.iter()
                .zip(&b.y)
                .map(|(p, q)| (p - q).abs())
                .fold(0.0, f64::max);
        assert!(worst < 1e-6, "native vs crate: {worst:e}");
    }
}

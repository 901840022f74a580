//! The ensemble integrator: Dormand-Prince 5(4) over several runs at once.
//!
//! Runs of a sweep share a network *structure* (neurons, nonlinearities, which couplings exist) and
//! differ in parameters. [`EnsembleSolver`] integrates [`LANES`] (8) of them side by side in a
//! structure-of-arrays layout: every state component is a `[f64; LANES]`, so each arithmetic
//! operation of the Runge-Kutta step works on all lanes at once: one AVX-512 instruction, two AVX2
//! ones, or a portable loop, chosen at run time (`crate::simd` spells the vector operations out, so
//! the compiler cannot vectorise the wrong way; no FMA, so every path gives the same bits).
//!
//! * **Method**: the Dormand-Prince 5(4) pair with FSAL and Hairer's 4th-order dense output
//!   (`dopri5.f`, written as weights of the stages so that it needs no coefficient arrays); the
//!   grid values come from the dense output as in the crate path. At the sweeps' tolerance
//!   (rtol 1e-6) it needs fewer right-hand-side evaluations than DOP853 or Verner 6(5), and the
//!   rectifiers' kinks cost it almost no extra steps (measurements: `docs/perf/`). Its tableau,
//!   step-size controller, initial step and grid walk are the single-run DOPRI5's
//!   ([`super::dopri5_tableau`], [`super::control`]); this module is the eight-lane layout.
//! * **Error control**: per lane, exactly Hairer's: the mixed norm
//!   `err = sqrt(mean_i (e_i / (atol + rtol max(|y0_i|, |y1_i|)))^2)`, a step is accepted when
//!   `err <= 1`; the step size follows Hairer's PI controller (`beta = 0.04`, safety 0.9, factor
//!   limits 0.2..10, no growth right after a rejection, [`PiController::DOPRI5`]) and his
//!   initial-step heuristic with root-mean-square norms ([`NormKind::Mean`]).
//! * **Per-lane step sizes**: every lane has its own time, step size and acceptance. Lanes never
//!   wait for each other: a lane that finishes its run is refilled with the next run of the queue.
//!   Because nothing crosses lanes, a run's result does not depend on which lane or which
//!   neighbours it had: it is bit-identical however the runs are grouped or sharded.
//! * **No allocation in the step**: the workspace (the stages) is allocated once per
//!   [`EnsembleSolver::solve_stream`] call, sized by the structure, and reused for every step and
//!   every run; only each run's output samples are a fresh buffer (unless the sink hands it back
//!   for a later run).
//! * **The step loop** (`EnsembleSolver::solve_inner`) reads as its phases over all lanes:
//!   refill idle lanes (start step), step sizes, attempt with the error norm, judge (accept or
//!   reject, per lane, by [`PiController::DOPRI5`]), sample, observe, finish, advance.
//!
//! ```
//! use undulate_core::{model::Model, network::Network, simulate};
//! use undulate_core::solver::ensemble::{EnsembleSolver, Member};
//! let mut model = Model::paper();
//! model.simulation.t_end = 100.0;
//! model.simulation.samples = 101;
//! let net = Network::from_model(&model).unwrap();
//! let member = Member::new(&net, &net.initial_states(&model));
//! let solver = EnsembleSolver::new(member.structure.clone(), undulate_core::grid_of(&model), model.solver.rtol, model.solver.atol);
//! let out = solver.solve_all(&[member]);
//! let samples = out[0].as_ref().unwrap();
//! let crate_run = simulate(&model).unwrap();
//! let v0 = crate_run.trajectory.v(0);
//! assert!((samples.state(100)[0] - v0[100]).abs() < 1e-3);
//! ```

use crate::isa::Isa;
use crate::network::Network;
use crate::neuron::{FhnForm, NeuronModel, NeuronParams};
use crate::solver::control::{GridCursor, NormKind, PiController, hinit};
use crate::solver::dopri5_tableau::*;
use crate::solver::kernels::{dopri5_dense, dopri5_error_sum};
use crate::solver::{Samples, SolveError, SolveStats, TimeGrid};
use crate::with_neuron_model;

pub use crate::simd::LANES;
use crate::simd::{Aligned, Lane, Simd};

pub use crate::network::Structure;

/// One run for the ensemble: its structure, parameters and initial state.
#[derive(Debug, Clone, PartialEq)]
pub struct Member {
    /// Its structure.
    pub structure: Structure,
    eps: Vec<f64>,
    gamma: Vec<f64>,
    alpha: Vec<f64>,
    drive: Vec<f64>,
    /// Each neuron's parameters, for the models not of FitzHugh-Nagumo form.
    params: Vec<NeuronParams>,
    d_rect: Vec<f64>,
    d_plain: Vec<f64>,
    y0: Vec<f64>,
}

impl Member {
    /// A run of `net` from the per-neuron initial states `(v, w)` (as [`Network::initial_states`]).
    pub fn new(net: &Network, initial: &[(f64, f64)]) -> Self {
        let c = net.compile();
        let n = c.structure.neurons;
        let mut y0 = vec![0.0; 2 * n];
        for (i, (v, w)) in initial.iter().enumerate() {
            y0[i] = *v;
            y0[n + i] = *w;
        }
        Member {
            structure: c.structure,
            eps: c.epsilon,
            gamma: c.gamma,
            alpha: c.alpha,
            drive: c.drive,
            params: c.params,
            d_rect: c.d_rectified,
            d_plain: c.d_plain,
            y0,
        }
    }
}

/// Integrates many runs of one [`Structure`] on a uniform grid with DOPRI5 across [`LANES`] lanes.
#[derive(Debug, Clone)]
pub struct EnsembleSolver {
    structure: Structure,
    grid: TimeGrid,
    rtol: f64,
    atol: f64,
    /// Largest step (infinite for none).
    pub max_step: f64,
    /// Step budget per run (accepted and rejected).
    pub max_steps: usize,
    /// The instruction-set path ([`Isa::detect`] by default; one this CPU lacks falls back to
    /// the baseline). Every path gives the same bits; [`Isa::Baseline`] is the portable
    /// reference the vector paths are tested against.
    pub isa: Isa,
}

// ln 2 split as in fdlibm: the high part has trailing zero bits, so `k * LN2_HI` is exact.
const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);

/// `ln x` for a positive, normal, finite `x`: an atanh series for the logarithm of the mantissa.
#[inline(always)]
fn ln_series(x: f64) -> f64 {
    // 1 / (2k + 1).
    const ATANH: [f64; 12] = {
        let mut c = [0.0; 12];
        let mut k = 0;
        while k < 12 {
            c[k] = 1.0 / (2 * k + 1) as f64;
            k += 1;
        }
        c
    };
    let bits = x.to_bits();
    let mut e = ((bits >> 52) & 0x7ff) as i64 - 1023;
    let mut m = f64::from_bits((bits & ((1u64 << 52) - 1)) | (1023u64 << 52));
    if m > std::f64::consts::SQRT_2 {
        m *= 0.5;
        e += 1;
    }
    // ln m = 2 atanh(s), |s| <= 0.1716.
    let s = (m - 1.0) / (m + 1.0);
    let s2 = s * s;
    let mut p = ATANH[11];
    for k in (0..11).rev() {
        p = p * s2 + ATANH[k];
    }
    let ef = e as f64;
    ef * LN2_HI + (ef * LN2_LO + 2.0 * s * p)
}

/// `exp y` for a moderate `y`: `2^k exp(r)`, `|r| <= ln 2 / 2`, with a Taylor polynomial.
#[inline(always)]
fn exp_series(y: f64) -> f64 {
    // 1 / j!.
    const EXP: [f64; 14] = {
        let mut c = [1.0; 14];
        let mut j = 1;
        while j < 14 {
            c[j] = c[j - 1] / j as f64;
            j += 1;
        }
        c
    };
    let k = (y * std::f64::consts::LOG2_E + 0.5).floor();
    let r = (y - k * LN2_HI) - k * LN2_LO;
    let mut q = EXP[13];
    for j in (0..13).rev() {
        q = q * r + EXP[j];
    }
    q * f64::from_bits(((k as i64 + 1023) as u64) << 52)
}

/// Whether the series apply to `x`: positive, normal and finite.
#[inline(always)]
fn series_apply(x: f64) -> bool {
    (f64::MIN_POSITIVE..f64::INFINITY).contains(&x)
}

/// `x^a` for every lane (`x > 0`, `0 < a < 1`), for the step-size controller.
///
/// The controller raises each lane's error norm to two fixed powers on every step; libm's `pow`
/// was 5% of a whole sweep. This is `exp(a ln x)` written out with plain arithmetic
/// ([`ln_series`], [`exp_series`]), so the compiler vectorises it over the lanes and it gives the
/// same bits on every path. It agrees with `powf` to about 1e-13 relative (tested), plenty for a
/// step size; zero, subnormal and non-finite inputs take `powf`.
#[cfg(test)]
fn powf_lanes(x: &Lane, a: f64) -> Lane {
    powf2_lanes(x, a, a, 0.0).0
}

/// `x^a` and `max(x, floor)^b` for every lane, as [`powf_lanes`] would give them, from one
/// logarithm (`floor` positive and normal, or 0 for none).
#[inline(always)]
fn powf2_lanes(x: &Lane, a: f64, b: f64, floor: f64) -> (Lane, Lane) {
    let ln_floor = if series_apply(floor) {
        ln_series(floor)
    } else {
        0.0
    };
    let (mut pa, mut pb) = ([0.0; LANES], [0.0; LANES]);
    for l in 0..LANES {
        let ln = ln_series(x[l]);
        pa[l] = exp_series(a * ln);
        // max(x, floor), as f64::max: NaN gives floor.
        let lnb = if x[l] >= floor { ln } else { ln_floor };
        pb[l] = exp_series(b * lnb);
    }
    for l in 0..LANES {
        if !series_apply(x[l]) {
            pa[l] = x[l].powf(a);
        }
        let m = x[l].max(floor);
        if !series_apply(m) {
            pb[l] = m.powf(b);
        }
    }
    (pa, pb)
}

/// The step-size controller, `dopri5.f`'s, as in the single-run DOPRI5 (the powers of the error
/// come from [`powf2_lanes`], all lanes at once).
const CONTROL: PiController = PiController::DOPRI5;

/// Per-lane parameters in SoA form.
struct Params {
    eps: Vec<Aligned>,
    gamma: Vec<Aligned>,
    alpha: Vec<Aligned>,
    drive: Vec<Aligned>,
    d_rect: Vec<Aligned>,
    d_plain: Vec<Aligned>,
    /// Per lane, each neuron's parameters, which the models not of FitzHugh-Nagumo form read
    /// (their rates are evaluated lane by lane); empty when the structure has no such model.
    lane_params: Vec<Vec<NeuronParams>>,
    /// `eps`, `gamma`, `alpha`, `drive`: the value, where one value holds for every neuron and
    /// every lane (as in most sweeps, which vary couplings): the right-hand side then keeps it
    /// in a register instead of loading it for every neuron and stage.
    uniform: [Option<f64>; 4],
    /// Maximal runs `start..end` of rectified edges with the same strength in every lane.
    rect_runs: Vec<(usize, usize)>,
}

impl Params {
    /// Room for the parameters of [`LANES`] runs of `s` (all zero).
    fn new(s: &Structure) -> Self {
        let lanes_of = |len: usize| vec![Aligned::default(); len];
        Params {
            eps: lanes_of(s.neurons),
            gamma: lanes_of(s.neurons),
            alpha: lanes_of(s.neurons),
            drive: lanes_of(s.neurons),
            d_rect: lanes_of(s.rectified.len()),
            d_plain: lanes_of(s.plain.len()),
            lane_params: if !needs_rates(s) {
                Vec::new()
            } else {
                // Idle lanes evaluate some parameters too: the paper's body class (whose
                // Morris-Lecar parameters are the defaults).
                vec![vec![crate::model::body_class(); s.neurons]; LANES]
            },
            uniform: [None; 4],
            rect_runs: (0..s.rectified.len()).map(|e| (e, e + 1)).collect(),
        }
    }

    /// Lane `l` takes the parameters of `m`.
    fn set_lane(&mut self, l: usize, m: &Member) {
        for i in 0..m.eps.len() {
            self.eps[i][l] = m.eps[i];
            self.gamma[i][l] = m.gamma[i];
            self.alpha[i][l] = m.alpha[i];
            self.drive[i][l] = m.drive[i];
        }
        for e in 0..m.d_rect.len() {
            self.d_rect[e][l] = m.d_rect[e];
        }
        for e in 0..m.d_plain.len() {
            self.d_plain[e][l] = m.d_plain[e];
        }
        if let Some(lane) = self.lane_params.get_mut(l) {
            lane.clone_from(&m.params);
        }
        self.find_shared();
    }

    fn find_shared(&mut self) {
        let one = |x: &[Aligned]| -> Option<f64> {
            let first = x.first()?[0];
            x.iter()
                .all(|l| l.iter().all(|v| v.to_bits() == first.to_bits()))
                .then_some(first)
        };
        self.uniform = [
            one(&self.eps),
            one(&self.gamma),
            one(&self.alpha),
            one(&self.drive),
        ];
        self.rect_runs.clear();
        for e in 0..self.d_rect.len() {
            match self.rect_runs.last_mut() {
                Some((start, end))
                    if self.d_rect[*start].map(f64::to_bits)
                        == self.d_rect[e].map(f64::to_bits) =>
                {
                    *end = e + 1
                }
                _ => self.rect_runs.push((e, e + 1)),
            }
        }
    }
}

/// The stage vectors, one `[f64; LANES]` per state component.
struct Work {
    y: Vec<Aligned>,
    y1: Vec<Aligned>,
    yt: Vec<Aligned>,
    k: [Vec<Aligned>; 7],
}

/// The state of one lane.
#[derive(Clone, Copy, Default)]
struct LaneState {
    /// Index of the member, `usize::MAX` when idle.
    member: usize,
    t: f64,
    h: f64,
    /// `facold^BETA` of Hairer's PI controller, kept rather than recomputed for every attempt.
    facold_beta: f64,
    rejected_last: bool,
    /// The next grid sample to write.
    next: GridCursor,
    stats: SolveStats,
}

/// The network's right-hand side for every lane. `RATES` says whether the structure has a neuron
/// model without a vector form (one that is not of FitzHugh-Nagumo form): only then is the
/// lane-by-lane fallback compiled in. Its calls of the models' scalar functions (`tanh`, `cosh`)
/// would otherwise sit in the step loop of every ensemble, holding their addresses in registers
/// and clobbering every vector register, so that the FitzHugh-Nagumo loop spills more values to
/// the stack (`docs/perf/2026-12-22-lanes.md`).
#[inline(always)]
/// # Safety
/// The CPU must run `V`'s instructions (see [`Simd`]).
unsafe fn rhs<V: Simd, const RATES: bool>(
    s: &Structure,
    p: &Params,
    y: &[Aligned],
    dy: &mut [Aligned],
) {
    // SAFETY: the CPU runs `V`'s instructions (this function's contract), which is all the
    // unsafe calls below require.
    unsafe {
        let n = s.neurons;
        let (v, w) = y.split_at(n);
        let (dv, dw) = dy.split_at_mut(n);
        let (v, w, dv, dw) = (&v[..n], &w[..n], &mut dv[..n], &mut dw[..n]);
        let (eps, gamma, alpha, drive) = (&p.eps[..n], &p.gamma[..n], &p.alpha[..n], &p.drive[..n]);
        // A parameter with one value over every neuron and lane stays in a register.
        let param = |u: Option<f64>, x: &Aligned| match u {
            Some(c) => V::splat(c),
            None => V::load(x),
        };
        let [ue, ug, ua, ud] = p.uniform;
        for &(a, b, kind) in &s.kinds {
            with_neuron_model!(
                kind,
                fhn = |m| {
                    for i in a..b.min(n) {
                        let (x, g) = (V::load(&v[i]), V::load(&w[i]));
                        let f = m.f_vector(x);
                        let (e, ga) = (param(ue, &eps[i]), param(ug, &gamma[i]));
                        let (al, dr) = (param(ua, &alpha[i]), param(ud, &drive[i]));
                        f.add(dr.sub(g)).store(&mut dv[i]);
                        e.mul(x.sub(ga.mul(g)).add(al)).store(&mut dw[i]);
                    }
                },
                other = |m| {
                    if !RATES {
                        unreachable!("a structure with a model of another form runs with RATES");
                    }
                    // No vector form: lane by lane through the model's scalar rates, the same
                    // operations as the single-run system's, so each lane gets its bits.
                    for i in a..b.min(n) {
                        for l in 0..LANES {
                            let q = &p.lane_params[l][i];
                            (dv[i][l], dw[i][l]) = m.rates(q, v[i][l], w[i][l], drive[i][l]);
                        }
                    }
                }
            )
        }
        let zero = V::splat(0.0);
        // Consecutive edges of one strength in every lane (a chain's gap junctions) load it once.
        for &(start, end) in &p.rect_runs {
            let d = V::load(&p.d_rect[start]);
            for &(from, to) in &s.rectified[start..end] {
                let (a, b) = (V::load(&v[from]), V::load(&v[to]));
                let o = V::load(&dv[to]);
                o.add(d.mul(a.sub(b).max(zero))).store(&mut dv[to]);
            }
        }
        for (e, &(from, to)) in s.plain.iter().enumerate() {
            let (a, b, d) = (V::load(&v[from]), V::load(&v[to]), V::load(&p.d_plain[e]));
            let o = V::load(&dv[to]);
            o.add(d.mul(a.sub(b))).store(&mut dv[to]);
        }
    }
}

/// `out = y + h * sum_s a_s k_s` for every component and lane (sums in stage order, so the bits do
/// not depend on the instruction set).
#[inline(always)]
/// # Safety
/// The CPU must run `V`'s instructions (see [`Simd`]).
unsafe fn combine<V: Simd, const S: usize>(
    out: &mut [Aligned],
    y: &[Aligned],
    h: &Lane,
    a: [f64; S],
    k: [&[Aligned]; S],
) {
    // SAFETY: the CPU runs `V`'s instructions (this function's contract), which is all the
    // unsafe calls below require.
    unsafe {
        let n = out.len();
        let y = &y[..n];
        assert!(k.iter().all(|x| x.len() >= n));
        let h = V::load(h);
        let mut av = [V::splat(0.0); S];
        for j in 0..S {
            av[j] = V::splat(a[j]);
        }
        let a = av;
        for i in 0..n {
            // SAFETY (of the unchecked index): i < n <= k[s].len() (asserted above).
            let term = |s: usize| a[s].mul(V::load(k[s].get_unchecked(i)));
            // From the first term, not from zero: one addition fewer per component and stage.
            let mut acc = term(0);
            for s in 1..S {
                acc = acc.add(term(s));
            }
            V::load(&y[i]).add(h.mul(acc)).store(&mut out[i]);
        }
    }
}

/// The six new stages of a DOPRI5 step (k1 given), the new state `y1` and the squared,
/// scaled error summed over components, per lane.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
/// # Safety
/// The CPU must run `V`'s instructions (see [`Simd`]).
unsafe fn stages<V: Simd, const RATES: bool>(
    s: &Structure,
    p: &Params,
    h: &Lane,
    y: &[Aligned],
    k: &mut [Vec<Aligned>; 7],
    yt: &mut [Aligned],
    y1: &mut [Aligned],
    rtol: f64,
    atol: f64,
) -> Lane {
    // SAFETY: the CPU runs `V`'s instructions (this function's contract), which is all the
    // unsafe calls below require.
    unsafe {
        let [k1, k2, k3, k4, k5, k6, k7] = k;
        combine::<V, 1>(yt, y, h, [A21], [k1]);
        rhs::<V, RATES>(s, p, yt, k2);
        combine::<V, 2>(yt, y, h, [A31, A32], [k1, k2]);
        rhs::<V, RATES>(s, p, yt, k3);
        combine::<V, 3>(yt, y, h, [A41, A42, A43], [k1, k2, k3]);
        rhs::<V, RATES>(s, p, yt, k4);
        combine::<V, 4>(yt, y, h, [A51, A52, A53, A54], [k1, k2, k3, k4]);
        rhs::<V, RATES>(s, p, yt, k5);
        combine::<V, 5>(yt, y, h, [A61, A62, A63, A64, A65], [k1, k2, k3, k4, k5]);
        rhs::<V, RATES>(s, p, yt, k6);
        combine::<V, 5>(y1, y, h, [A71, A73, A74, A75, A76], [k1, k3, k4, k5, k6]);
        rhs::<V, RATES>(s, p, y1, k7);
        let [k1, _, k3, k4, k5, k6, k7] = &*k;
        let ks = [&k1[..], &k3[..], &k4[..], &k5[..], &k6[..], &k7[..]];
        let mut out = [0.0; LANES];
        dopri5_error_sum(V::load(h), y, y1, ks, None, rtol, atol).store(&mut out);
        out
    }
}

/// The dense output of every lane at its own `theta` (fraction of its step) into `out`: Hairer's
/// 4th-order interpolant of `dopri5.f`, expanded into weights of the stages so that it needs no
/// coefficient arrays of its own:
/// `y0 + theta^2 (3 - 2 theta) (y1 - y0) + h sum_i w_i(theta) k_i`.
/// # Safety
/// The CPU must run `V`'s instructions (see [`Simd`]).
#[inline(always)]
unsafe fn interpolate<V: Simd>(
    theta: &Lane,
    h: &Lane,
    y: &[Aligned],
    y1: &[Aligned],
    k: &[Vec<Aligned>; 7],
    out: &mut [Aligned],
) {
    // SAFETY: the CPU runs `V`'s instructions (this function's contract), which is all the
    // unsafe calls below require.
    unsafe {
        let n = out.len();
        // Every slice cut to `n` up front, so that the loop below carries no bounds checks.
        let [k1, _, k3, k4, k5, k6, k7] = k;
        let ks = [&k1[..n], &k3[..n], &k4[..n], &k5[..n], &k6[..n], &k7[..n]];
        let (y, y1) = (&y[..n], &y1[..n]);
        // Per lane: the weight of y1 - y0 and of each stage (times h).
        let mut cy = [0.0; LANES];
        let mut w = [[0.0; LANES]; 6];
        for l in 0..LANES {
            let (c, wl) = dense_weights(theta[l], h[l]);
            cy[l] = c;
            for j in 0..6 {
                w[j][l] = wl[j];
            }
        }
        let cy = V::load(&cy);
        let w = [
            V::load(&w[0]),
            V::load(&w[1]),
            V::load(&w[2]),
            V::load(&w[3]),
            V::load(&w[4]),
            V::load(&w[5]),
        ];
        #[allow(
            clippy::needless_range_loop,
            reason = "`i` indexes the stages as well as `out`"
        )]
        for i in 0..n {
            dopri5_dense(cy, &w, y, y1, ks, i).store(&mut out[i]);
        }
    }
}

/// How [`EnsembleSolver::solve_stream`] lays out each run's samples (in [`Samples::y`], with
/// [`Samples::dim`] the components sampled).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// Rows of the whole state (split layout, `v` of neurons `0..n`, then `w`), as the crate
    /// path and [`Samples::state`] read them.
    Rows,
    /// Columns of the first `width` state components (e.g. `width = n`: the membrane
    /// potentials): component `i` at sample `j` is `y[i * samples + j]`, as a
    /// [`crate::trajectory::Trajectory`] keeps them, so that it can take them without a copy.
    /// Every element is written, so a buffer handed back for a later run may hold anything.
    Columns {
        /// The components sampled, at most the state dimension.
        width: usize,
    },
}

impl EnsembleSolver {
    /// A solver for runs of `structure` sampled on `grid` with tolerances `rtol`, `atol`, on the
    /// widest instruction-set path this CPU has.
    pub fn new(structure: Structure, grid: TimeGrid, rtol: f64, atol: f64) -> Self {
        EnsembleSolver {
            structure,
            grid,
            rtol,
            atol,
            max_step: f64::INFINITY,
            max_steps: 10_000_000,
            isa: Isa::detect(),
        }
    }

    /// The name recorded in outputs.
    pub fn name(&self) -> String {
        format!("undulate ensemble dopri5 x{LANES}")
    }

    /// Integrates every member (all of this solver's structure) and returns their samples in
    /// member order, in rows (split state layout, as the crate path): [`EnsembleSolver::solve_stream`]
    /// over the slice.
    ///
    /// # Panics
    /// If a member has another structure (group members by [`Member::structure`] first).
    pub fn solve_all(&self, members: &[Member]) -> Vec<Result<Samples, SolveError>> {
        for m in members {
            assert_eq!(
                m.structure, self.structure,
                "ensemble members must share one structure"
            );
        }
        let mut results: Vec<Option<Result<Samples, SolveError>>> =
            (0..members.len()).map(|_| None).collect();
        self.solve_stream(&mut slice_source(members), Layout::Rows, None, |i, r| {
            results[i] = Some(r);
            None
        });
        results
            .into_iter()
            .map(|r| r.expect("every member finishes"))
            .collect()
    }

    /// Integrates the members that `source` hands out one at a time, each with the index that
    /// identifies its result, until it returns `None`, and hands each result to `sink` (member
    /// index, result) as soon as its run ends, in completion order, its samples laid out as
    /// `layout` says. A lane that finishes a run takes the next member at once, so a caller that
    /// feeds one solver per thread from a shared queue keeps every lane busy until the queue runs
    /// dry.
    ///
    /// `sink` may give a buffer back for a later run to fill (any length: it is resized), so a
    /// sweep that reduces each run to a few numbers allocates eight output buffers in all instead
    /// of one per run. `observer`, where given, sees every step of the lanes ([`StepLanes`]:
    /// which lanes accepted it, their ends, the states and the right-hand side there), in order,
    /// before a lane's run is handed to `sink`: for measuring each run from the integrator's own
    /// steps rather than from the grid. The observer only reads, and the layout only says where
    /// values go: the steps, and so the sampled values, are bit for bit those of
    /// [`EnsembleSolver::solve_all`] whatever the layout, observer, grouping or path
    /// ([`EnsembleSolver::isa`]).
    ///
    /// # Panics
    /// If a member has another structure, or a [`Layout::Columns`] width exceeds the state
    /// dimension.
    pub fn solve_stream(
        &self,
        source: &mut dyn FnMut() -> Option<(usize, Member)>,
        layout: Layout,
        observer: Option<&mut dyn FnMut(&StepLanes<'_>)>,
        mut sink: impl FnMut(usize, Result<Samples, SolveError>) -> Option<Vec<f64>>,
    ) {
        let dim = 2 * self.structure.neurons;
        let (columns, width) = match layout {
            Layout::Rows => (false, dim),
            Layout::Columns { width } => (true, width),
        };
        assert!(
            width <= dim,
            "sampled width {width} exceeds the state dimension"
        );
        let isa = crate::isa::usable(self.isa);
        let rates = needs_rates(&self.structure);
        let (solver, sink): (&EnsembleSolver, &mut Sink) = (self, &mut sink);
        crate::dispatch!(
            isa,
            solve_lanes(
                solver: &EnsembleSolver,
                source: &mut Source<'_>,
                columns: bool,
                width: usize,
                observer: Option<&mut Observer<'_>>,
                sink: &mut Sink<'_>,
                rates: bool
            )
        )
    }

    /// The step loop over all lanes, in named phases. With `columns`, each run's samples are
    /// written column-major (component `i` at sample `j` is `y[i * samples + j]`) rather than in
    /// rows; only the first `width` components are sampled.
    /// # Safety
    /// The CPU must run `V`'s instructions (see [`Simd`]).
    #[inline(always)]
    unsafe fn solve_inner<V: Simd, const RATES: bool>(
        &self,
        source: &mut Source,
        columns: bool,
        width: usize,
        mut observer: Option<&mut Observer>,
        sink: &mut Sink,
    ) {
        // SAFETY: the CPU runs `V`'s instructions (this function's contract), which is all the
        // unsafe calls below require.
        unsafe {
            let mut run = Lanes::new(self, columns, width);
            while run.refill::<V, RATES>(source, sink) > 0 {
                let h = run.step_sizes();
                let errs = run.attempt::<V, RATES>(&h);
                let accepted = run.judge(&h, &errs, sink);
                let t_new = run.step_ends(&h);
                run.sample::<V>(&h, &t_new, &accepted);
                // Without an observer the step loop holds no call.
                if let Some(o) = observer.as_mut() {
                    run.observe(o, &accepted, &t_new);
                }
                run.finish(&accepted, &t_new, sink);
                run.advance::<V>(&accepted);
            }
        }
    }

    /// Hairer's starting step for lane `l` (`k[0]` holds `f(y0)`), with the root-mean-square
    /// norms of [`NormKind::Mean`]; uses `yt` and `k[1]` as scratch.
    /// # Safety
    /// As [`EnsembleSolver::solve_inner`].
    #[inline(always)]
    unsafe fn initial_step<V: Simd, const RATES: bool>(
        &self,
        s: &Structure,
        p: &Params,
        wk: &mut Work,
        l: usize,
        h_max: f64,
    ) -> f64 {
        // SAFETY: the CPU runs `V`'s instructions (this function's contract, as
        // `solve_inner`'s), which is all the unsafe calls below require.
        unsafe {
            let dim = wk.y.len();
            let (mut dnf, mut dny) = (0.0, 0.0);
            for i in 0..dim {
                let sk = self.atol + self.rtol * wk.y[i][l].abs();
                dnf += (wk.k[0][i][l] / sk).powi(2);
                dny += (wk.y[i][l] / sk).powi(2);
            }
            hinit(5.0, NormKind::Mean, dim, dnf, dny, h_max, |h| {
                for i in 0..dim {
                    for ll in 0..LANES {
                        wk.yt[i][ll] = wk.y[i][ll] + if ll == l { h * wk.k[0][i][ll] } else { 0.0 };
                    }
                }
                let [k1, k2, ..] = &mut wk.k;
                rhs::<V, RATES>(s, p, &wk.yt, k2);
                let mut der2 = 0.0;
                for i in 0..dim {
                    let sk = self.atol + self.rtol * wk.y[i][l].abs();
                    der2 += ((k2[i][l] - k1[i][l]) / sk).powi(2);
                }
                der2
            })
        }
    }
}

/// The eight lanes between the phases of the ensemble's step loop: their parameters, stages,
/// runs and output buffers.
struct Lanes<'s> {
    solver: &'s EnsembleSolver,
    p: Params,
    wk: Work,
    outputs: [Vec<f64>; LANES],
    lane: [LaneState; LANES],
    /// The source has no more members.
    exhausted: bool,
    h_max: f64,
    columns: bool,
    width: usize,
}

impl<'s> Lanes<'s> {
    fn new(solver: &'s EnsembleSolver, columns: bool, width: usize) -> Self {
        let s = &solver.structure;
        let dim = 2 * s.neurons;
        let lanes_of = |len: usize| vec![Aligned::default(); len];
        let span = solver.grid.t_end - solver.grid.t_start;
        let h_max = if solver.max_step.is_finite() {
            solver.max_step.min(span)
        } else {
            span
        };
        Lanes {
            solver,
            p: Params::new(s),
            wk: Work {
                y: lanes_of(dim),
                y1: lanes_of(dim),
                yt: lanes_of(dim),
                k: std::array::from_fn(|_| lanes_of(dim)),
            },
            outputs: std::array::from_fn(|_| Vec::new()),
            lane: [LaneState {
                member: usize::MAX,
                ..Default::default()
            }; LANES],
            exhausted: false,
            h_max,
            columns,
            width,
        }
    }

    /// Start step: idle lanes take the source's next members (their parameters, initial state,
    /// first row, `f(y0)` and initial step). How many lanes are running.
    /// # Safety
    /// The CPU must run `V`'s instructions (see [`Simd`]).
    #[inline(always)]
    unsafe fn refill<V: Simd, const RATES: bool>(
        &mut self,
        source: &mut Source,
        sink: &mut Sink,
    ) -> usize {
        // SAFETY: this function's contract.
        unsafe {
            let solver = self.solver;
            let (s, grid, width) = (&solver.structure, solver.grid, self.width);
            let dim = 2 * s.neurons;
            let mut active = 0;
            for l in 0..LANES {
                if self.lane[l].member == usize::MAX && !self.exhausted {
                    let Some((id, m)) = source() else {
                        self.exhausted = true;
                        continue;
                    };
                    assert_eq!(
                        m.structure, solver.structure,
                        "ensemble members must share one structure"
                    );
                    self.p.set_lane(l, &m);
                    for i in 0..dim {
                        self.wk.y[i][l] = m.y0[i];
                    }
                    let mut out = std::mem::take(&mut self.outputs[l]);
                    if self.columns {
                        // Every element is written before the run is handed out: a lent buffer
                        // of the right length is not cleared.
                        if out.len() != width * grid.samples {
                            out.clear();
                            out.resize(width * grid.samples, 0.0);
                        }
                        for (i, &y) in m.y0[..width].iter().enumerate() {
                            out[i * grid.samples] = y;
                        }
                    } else {
                        out.clear();
                        if out.capacity() < width * grid.samples {
                            out = crate::solver::output_buffer_busy(width * grid.samples);
                        }
                        out.extend_from_slice(&m.y0[..width]);
                    }
                    self.outputs[l] = out;
                    self.lane[l] = LaneState {
                        member: id,
                        t: grid.t_start,
                        h: 0.0,
                        facold_beta: CONTROL.initial_facold_beta(),
                        rejected_last: false,
                        next: GridCursor::at(&grid, 1),
                        stats: SolveStats::default(),
                    };
                    if let Some(i) = m.y0.iter().position(|x| !x.is_finite()) {
                        sink(
                            id,
                            Err(SolveError::NonFinite {
                                t: grid.t_start,
                                component: format!("y[{i}]"),
                            }),
                        );
                        self.lane[l].member = usize::MAX;
                        continue;
                    }
                    // k1 = f(y0) for the new lane (the other lanes' k1 are recomputed
                    // identically).
                    rhs::<V, RATES>(s, &self.p, &self.wk.y, &mut self.wk.k[0]);
                    self.lane[l].h =
                        solver.initial_step::<V, RATES>(s, &self.p, &mut self.wk, l, self.h_max);
                    self.lane[l].stats.rhs_evaluations += 2;
                }
                if self.lane[l].member != usize::MAX {
                    active += 1;
                }
            }
            active
        }
    }

    /// The step of every active lane, each its own (idle lanes take h = 0).
    #[inline(always)]
    fn step_sizes(&self) -> Lane {
        let t_end = self.solver.grid.t_end;
        let mut h: Lane = [0.0; LANES];
        for (hl_out, lane) in h.iter_mut().zip(&self.lane) {
            if lane.member != usize::MAX {
                let left = t_end - lane.t;
                let hl = lane.h.min(self.h_max);
                // Finish exactly at t_end, and avoid a sliver of a last step.
                *hl_out = if hl >= left || 1.01 * hl >= left {
                    left
                } else {
                    hl
                };
            }
        }
        h
    }

    /// Attempt and error norm: the stages of every lane, its trial state `y1`, and its
    /// root-mean-square error norm (idle lanes have err 0).
    /// # Safety
    /// The CPU must run `V`'s instructions (see [`Simd`]).
    #[inline(always)]
    unsafe fn attempt<V: Simd, const RATES: bool>(&mut self, h: &Lane) -> Lane {
        // SAFETY: this function's contract.
        unsafe {
            let (solver, wk) = (self.solver, &mut self.wk);
            let s = &solver.structure;
            let err2 = stages::<V, RATES>(
                s,
                &self.p,
                h,
                &wk.y,
                &mut wk.k,
                &mut wk.yt,
                &mut wk.y1,
                solver.rtol,
                solver.atol,
            );
            let dim = 2 * s.neurons;
            std::array::from_fn(|l| (err2[l] / dim as f64).sqrt())
        }
    }

    /// Accept or reject, lane by lane: each lane's next step size and counts, and the runs that
    /// end in an error (handed to `sink`). Which lanes accepted their step.
    #[inline(always)]
    fn judge(&mut self, h: &Lane, errs: &Lane, sink: &mut Sink) -> [bool; LANES] {
        let solver = self.solver;
        let n = solver.structure.neurons;
        let dim = 2 * n;
        let y1 = &self.wk.y1;
        let mut accepted = [false; LANES];
        // The controller's powers for all lanes at once.
        let (fac11, facold_beta) = powf2_lanes(errs, CONTROL.expo1, CONTROL.beta, 1e-4);
        for l in 0..LANES {
            let ls = &mut self.lane[l];
            if ls.member == usize::MAX {
                continue;
            }
            ls.stats.rhs_evaluations += 6;
            let err = errs[l];
            if !err.is_finite() {
                // A non-finite trial state: shrink hard and retry (as a rejection), unless the
                // step is already at the resolution limit.
                ls.stats.rejected_steps += 1;
                ls.h = h[l] * 0.1;
                ls.rejected_last = true;
                if ls.h.abs() <= 1e-14 * ls.t.abs().max(1.0) {
                    let i = (0..dim).find(|&i| !y1[i][l].is_finite()).unwrap_or(0);
                    sink(
                        ls.member,
                        Err(SolveError::NonFinite {
                            t: ls.t + h[l],
                            component: component_name(n, i),
                        }),
                    );
                    ls.member = usize::MAX;
                }
                continue;
            }
            let fac11 = fac11[l];
            let mut hnew = CONTROL.proposal(h[l], fac11, ls.facold_beta);
            if err <= 1.0 {
                ls.facold_beta = facold_beta[l];
                if ls.rejected_last {
                    hnew = hnew.min(h[l]);
                }
                ls.rejected_last = false;
                ls.stats.steps += 1;
                accepted[l] = true;
                ls.h = hnew;
            } else {
                ls.stats.rejected_steps += 1;
                ls.rejected_last = true;
                ls.h = CONTROL.after_rejection(h[l], fac11);
            }
            if ls.stats.steps + ls.stats.rejected_steps >= solver.max_steps {
                sink(
                    ls.member,
                    Err(SolveError::MaxSteps {
                        t: ls.t,
                        steps: solver.max_steps,
                    }),
                );
                ls.member = usize::MAX;
                accepted[l] = false;
            } else if !accepted[l] && ls.h.abs() <= 1e-14 * ls.t.abs().max(1.0) {
                let h_min = 1e-14 * ls.t.abs().max(1.0);
                sink(ls.member, Err(SolveError::StepSize { t: ls.t, h_min }));
                ls.member = usize::MAX;
            }
        }
        accepted
    }

    /// Where each lane's step ends (exactly `t_end` for a last step).
    #[inline(always)]
    fn step_ends(&self, h: &Lane) -> Lane {
        let t_end = self.solver.grid.t_end;
        std::array::from_fn(|l| {
            if h[l] == t_end - self.lane[l].t {
                t_end
            } else {
                self.lane[l].t + h[l]
            }
        })
    }

    /// Sample: the grid samples inside the accepted steps, in rounds: each round interpolates the
    /// next sample of every lane that has one, all lanes in one vector pass.
    /// # Safety
    /// The CPU must run `V`'s instructions (see [`Simd`]).
    #[inline(always)]
    unsafe fn sample<V: Simd>(&mut self, h: &Lane, t_new: &Lane, accepted: &[bool; LANES]) {
        // SAFETY: this function's contract.
        unsafe {
            let (grid, width, columns) = (self.solver.grid, self.width, self.columns);
            let wk = &mut self.wk;
            let (y, y1) = (&wk.y, &wk.y1);
            let lane = &mut self.lane;
            // Round r takes the r-th sample inside the step of every lane that has one; the test
            // is branch-free per lane (which lanes sample is close to random, and mispredicted
            // branches cost more than the arithmetic). A sample at the step's end is y1 itself.
            loop {
                let mut theta = [0.0; LANES];
                let mut take = [false; LANES];
                let mut at_end = [false; LANES];
                for l in 0..LANES {
                    let ts = lane[l].next.time;
                    let tk = accepted[l] & (ts <= t_new[l]);
                    take[l] = tk;
                    at_end[l] = ts == t_new[l];
                    theta[l] = if tk { (ts - lane[l].t) / h[l] } else { 0.0 };
                }
                if !take.iter().any(|&x| x) {
                    break;
                }
                if (0..LANES).any(|l| take[l] & !at_end[l]) {
                    interpolate::<V>(&theta, h, y, y1, &wk.k, &mut wk.yt[..width]);
                }
                for l in 0..LANES {
                    if take[l] {
                        let ls = &mut lane[l];
                        let state: &[Aligned] = if at_end[l] {
                            &y1[..width]
                        } else {
                            &wk.yt[..width]
                        };
                        write_sample(
                            &mut self.outputs[l],
                            columns,
                            grid.samples,
                            ls.next.index,
                            state,
                            l,
                        );
                        ls.next.advance(&grid);
                    }
                }
            }
        }
    }

    /// Shows the step of every lane to `observer` at once, before any run can end (k[0] = f(y),
    /// and k[6] = f(y1), the FSAL stage).
    #[inline(always)]
    fn observe(&self, observer: &mut Observer, accepted: &[bool; LANES], t_new: &Lane) {
        let mask = (0..LANES).fold(0u32, |m, l| m | (u32::from(accepted[l]) << l));
        if mask != 0 {
            observer(&StepLanes {
                accepted: mask,
                members: std::array::from_fn(|l| self.lane[l].member),
                t0: std::array::from_fn(|l| self.lane[l].t),
                t1: *t_new,
                y0: &self.wk.y,
                y1: &self.wk.y1,
                f0: &self.wk.k[0],
                f1: &self.wk.k[6],
            });
        }
    }

    /// Accepted lanes move to their step's end; a run that reaches `t_end` goes to `sink`, which
    /// may hand its buffer back for the lane's next run.
    #[inline(always)]
    fn finish(&mut self, accepted: &[bool; LANES], t_new: &Lane, sink: &mut Sink) {
        let grid = self.solver.grid;
        for l in 0..LANES {
            if !accepted[l] {
                continue;
            }
            let ls = &mut self.lane[l];
            let out = &mut self.outputs[l];
            // A non-finite y1 makes the error norm NaN (caught in `judge`), so accepted states
            // are finite.
            ls.t = t_new[l];
            if ls.t >= grid.t_end {
                let y_out = std::mem::take(out);
                let done = Samples {
                    grid,
                    dim: self.width,
                    y: y_out,
                    stats: ls.stats,
                };
                if let Some(buffer) = sink(ls.member, Ok(done)) {
                    *out = buffer;
                }
                ls.member = usize::MAX;
            }
        }
    }

    /// Accepted lanes move on (FSAL: k7 becomes k1); rejected lanes keep y and k1.
    /// # Safety
    /// The CPU must run `V`'s instructions (see [`Simd`]).
    #[inline(always)]
    unsafe fn advance<V: Simd>(&mut self, accepted: &[bool; LANES]) {
        // SAFETY: this function's contract.
        unsafe {
            let dim = 2 * self.solver.structure.neurons;
            let mask = V::load(&std::array::from_fn(
                |l| if accepted[l] { 1.0 } else { 0.0 },
            ));
            let wk = &mut self.wk;
            let [k1, .., k7] = &mut wk.k;
            let (y, y1, k1, k7) = (&mut wk.y[..dim], &wk.y1[..dim], &mut k1[..dim], &k7[..dim]);
            for i in 0..dim {
                V::select(mask, V::load(&y1[i]), V::load(&y[i])).store(&mut y[i]);
                V::select(mask, V::load(&k7[i]), V::load(&k1[i])).store(&mut k1[i]);
            }
        }
    }
}

/// Lane `l` of `state` as sample `j` of `out`: appended as a row, or into its place in each
/// column of `samples` values.
#[inline(always)]
fn write_sample(
    out: &mut Vec<f64>,
    columns: bool,
    samples: usize,
    j: usize,
    state: &[Aligned],
    l: usize,
) {
    if columns {
        for (column, x) in out.chunks_exact_mut(samples).zip(state) {
            column[j] = x[l];
        }
    } else {
        out.extend(state.iter().map(|x| x[l]));
    }
}

/// [`EnsembleSolver::solve_inner`] as a free function, for [`crate::dispatch!`]: the one
/// trampoline per instruction set, with the lane-by-lane fallback compiled in only where `rates`
/// ([`needs_rates`]; each instance is its own step loop).
/// # Safety
/// The CPU must run `V`'s instructions (see [`Simd`]).
#[inline(always)]
unsafe fn solve_lanes<V: Simd>(
    solver: &EnsembleSolver,
    source: &mut Source<'_>,
    columns: bool,
    width: usize,
    observer: Option<&mut Observer<'_>>,
    sink: &mut Sink<'_>,
    rates: bool,
) {
    // SAFETY: the caller's promise.
    unsafe {
        if rates {
            solver.solve_inner::<V, true>(source, columns, width, observer, sink)
        } else {
            solver.solve_inner::<V, false>(source, columns, width, observer, sink)
        }
    }
}

/// Whether a neuron model of `s` has no vector form, so that the right-hand side evaluates it
/// lane by lane through its scalar rates.
fn needs_rates(s: &Structure) -> bool {
    s.kinds.iter().any(|k| k.2.fhn().is_none())
}

/// What sees each step of the lanes (see [`EnsembleSolver::solve_stream`]).
type Observer<'a> = dyn FnMut(&StepLanes<'_>) + 'a;

/// One step of the integrator over all lanes, as [`EnsembleSolver::solve_stream`] shows
/// it to its observer: which lanes' steps were accepted, each lane's run and step ends, and the
/// states and right-hand sides of all lanes at both ends. An observer that measures the eight
/// runs side by side reads a component of all lanes at once ([`StepLanes::y0_lanes`] ...); one
/// that measures a run at a time takes [`StepLanes::lane`] of each accepted lane.
pub struct StepLanes<'a> {
    /// The lanes whose step was accepted: bit `l` for lane `l`. Only those lanes' values are a
    /// step of their run; the others' are to be ignored.
    pub accepted: u32,
    /// The index the source gave each lane's run (`usize::MAX` for an empty lane).
    pub members: [usize; LANES],
    /// Start of each lane's step.
    pub t0: Lane,
    /// End of each lane's step.
    pub t1: Lane,
    y0: &'a [Aligned],
    y1: &'a [Aligned],
    f0: &'a [Aligned],
    f1: &'a [Aligned],
}

impl<'a> StepLanes<'a> {
    /// Component `i` of the state at `t0`, every lane.
    #[inline(always)]
    pub fn y0_lanes(&self, i: usize) -> &Lane {
        &self.y0[i].0
    }
    /// Component `i` of the state at `t1`, every lane.
    #[inline(always)]
    pub fn y1_lanes(&self, i: usize) -> &Lane {
        &self.y1[i].0
    }
    /// The accepted lanes, in order.
    pub fn accepted_lanes(&self) -> impl Iterator<Item = usize> {
        (0..LANES).filter(|&l| self.accepted & (1 << l) != 0)
    }
    /// Lane `l`'s step (meaningful for an accepted lane).
    #[inline(always)]
    pub fn lane(&self, l: usize) -> LaneStep<'a> {
        LaneStep {
            lane: l,
            member: self.members[l],
            t0: self.t0[l],
            t1: self.t1[l],
            y0: self.y0,
            y1: self.y1,
            f0: self.f0,
            f1: self.f1,
        }
    }
}

/// One accepted step of one lane ([`StepLanes::lane`]): the run (`member`, its lane), the step's ends `t0 < t1`, and the state and the
/// right-hand side at both ends. With those four values per component the step's cubic Hermite
/// interpolant is known (the continuous extension that needs no stage values), which is what an
/// online measurement (threshold crossings, quadratures) reads.
pub struct LaneStep<'a> {
    /// The lane (0..[`LANES`]).
    pub lane: usize,
    /// The index the source gave the run.
    pub member: usize,
    /// Start of the step.
    pub t0: f64,
    /// End of the step.
    pub t1: f64,
    y0: &'a [Aligned],
    y1: &'a [Aligned],
    f0: &'a [Aligned],
    f1: &'a [Aligned],
}

impl LaneStep<'_> {
    /// Component `i` of the state at `t0`.
    #[inline(always)]
    pub fn y0(&self, i: usize) -> f64 {
        self.y0[i][self.lane]
    }
    /// Component `i` of the state at `t1`.
    #[inline(always)]
    pub fn y1(&self, i: usize) -> f64 {
        self.y1[i][self.lane]
    }
    /// Component `i` of the right-hand side at `t0`.
    #[inline(always)]
    pub fn f0(&self, i: usize) -> f64 {
        self.f0[i][self.lane]
    }
    /// Component `i` of the right-hand side at `t1`.
    #[inline(always)]
    pub fn f1(&self, i: usize) -> f64 {
        self.f1[i][self.lane]
    }
}

/// Where the members come from: (index, member), `None` when there are no more.
type Source<'a> = dyn FnMut() -> Option<(usize, Member)> + 'a;

/// The members of a slice in order, each with its position.
fn slice_source(members: &[Member]) -> impl FnMut() -> Option<(usize, Member)> + '_ {
    let mut it = members.iter().cloned().enumerate();
    move || it.next()
}

/// Where finished runs go: (member index, result) -> a buffer to reuse for the next run, if any.
type Sink<'a> = dyn FnMut(usize, Result<Samples, SolveError>) -> Option<Vec<f64>> + 'a;

fn component_name(n: usize, i: usize) -> String {
    if i < n {
        format!("neuron {i} (v)")
    } else {
        format!("neuron {} (w)", i - n)
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_controller_power_agrees_with_powf() {
        let mut worst: f64 = 0.0;
        let mut x = 1e-300;
        while x < 1e300 {
            for a in [super::CONTROL.expo1, super::CONTROL.beta, 0.5, 0.999] {
                let lanes: super::Lane = std::array::from_fn(|l| x * (1.0 + 0.37 * l as f64));
                let got = super::powf_lanes(&lanes, a);
                for l in 0..super::LANES {
                    let want = lanes[l].powf(a);
                    worst = worst.max(((got[l] - want) / want).abs());
                }
            }
            x *= 1.7;
        }
        assert!(worst < 1e-12, "worst relative error {worst:e}");
        // Zero, subnormal and non-finite lanes fall back to powf.
        let odd = [0.0, 1e-310, f64::INFINITY, f64::NAN, 1.0, 2.0, 0.5, 1e-4];
        let got = super::powf_lanes(&odd, 0.17);
        for l in 0..super::LANES {
            let want = odd[l].powf(0.17);
            assert!(
                got[l] == want
                    || (got[l] - want).abs() <= 1e-12 * want
                    || (got[l].is_nan() && want.is_nan()),
                "{} -> {} vs {}",
                odd[l],
                got[l],
                want
            );
        }
    }

    use super::*;
    use crate::model::{Method, Model};
    use crate::simd::Portable;
    use crate::solver::{CrateIntegrator, Integrator, OdeRhs, SolverSettings};
    use crate::system::NetworkSystem;

    /// The ensemble's right-hand side, every lane a different run, against the model's equations
    /// written out by hand for every neuron model and both coupling kinds.
    #[test]
    fn the_right_hand_side_is_the_model_written_out() {
        use crate::coupling::Rectification;
        use crate::neuron::ModelKind;
        for kind in ModelKind::ALL {
            let runs: Vec<Model> = (0..LANES)
                .map(|l| {
                    let gap = format!("coupling.gap={}", 0.03 + 0.01 * l as f64);
                    let alpha = format!("neurons.body.alpha={}", 0.45 + 0.005 * l as f64);
                    let body = format!("neurons.body.model={kind}");
                    let i_app =
                        format!("neurons.body.morris_lecar.i_app={}", 60.0 + 5.0 * l as f64);
                    // The chain's rectified gap junctions, and plain couplings added by hand.
                    let toml = r#"
[network]
pairs = 5
[[network.edges]]
from = "V3"
to = "V1"
D = 0.0312345
rectified = false
[[network.edges]]
from = "V1"
to = "D2"
D = -0.04
rectified = false
"#;
                    let mut sets = vec![gap, alpha, body];
                    if kind == ModelKind::MorrisLecar {
                        sets.push(i_app);
                    }
                    Model::from_toml_str(toml, "t", &sets).unwrap()
                })
                .collect();
            // Morris-Lecar's rates are tens of mV/ms: the same relative precision.
            let tol = |e: f64| match kind {
                ModelKind::MorrisLecar => 1e-13 * (1.0 + e.abs()),
                _ => 1e-13,
            };
            let members = members_of(&runs);
            let s = &members[0].structure;
            assert!(
                !s.rectified.is_empty() && !s.plain.is_empty(),
                "both coupling kinds"
            );
            let mut p = Params::new(s);
            for (l, m) in members.iter().enumerate() {
                p.set_lane(l, m);
            }
            let n = s.neurons;
            let state = |l: usize, i: usize| ((i * 37 + l * 11) % 23) as f64 * 0.17 - 1.9;
            let y: Vec<Aligned> = (0..2 * n)
                .map(|i| Aligned(std::array::from_fn(|l| state(l, i))))
                .collect();
            let mut dy = vec![Aligned::default(); 2 * n];
            // SAFETY: the portable path runs everywhere.
            unsafe { rhs::<Portable, true>(s, &p, &y, &mut dy) };
            // The FitzHugh-Nagumo-form models need no fallback, and give the same values without it.
            if s.kinds.iter().all(|k| k.2.fhn().is_some()) {
                let mut plain = dy.clone();
                // SAFETY: the portable path runs everywhere.
                unsafe { rhs::<Portable, false>(s, &p, &y, &mut plain) };
                assert_eq!(plain, dy, "{kind}");
            }
            for (l, m) in runs.iter().enumerate() {
                let net = Network::from_model(m).unwrap();
                let mut expected: Vec<f64> = (0..2 * n)
                    .map(|i| {
                        let x = net.neurons[i % n].params;
                        let (v, w) = (state(l, i % n), state(l, n + i % n));
                        let q = x.morris_lecar();
                        match (x.model, i < n) {
                            (ModelKind::MorrisLecar, true) => {
                                let m_inf = 0.5 * (1.0 + ((v - q.v1) / q.v2).tanh());
                                let i_ion = q.g_l * (v - q.v_l)
                                    + q.g_ca * m_inf * (v - q.v_ca)
                                    + q.g_k * w * (v - q.v_k);
                                (q.i_app - i_ion) / q.c + net.neurons[i].drive
                            }
                            (ModelKind::MorrisLecar, false) => {
                                let w_inf = 0.5 * (1.0 + ((v - q.v3) / q.v4).tanh());
                                let tau = 1.0 / ((v - q.v3) / (2.0 * q.v4)).cosh();
                                q.phi * (w_inf - w) / tau
                            }
                            (_, true) => {
                                let f = match x.model {
                                    ModelKind::Keener => {
                                        (2.0 / 3.0)
                                            * if v.abs() <= 1.0 {
                                                v
                                            } else {
                                                2.0 * v.signum() - v
                                            }
                                    }
                                    _ => v - v * v * v / 3.0,
                                };
                                f - w + net.neurons[i].drive
                            }
                            (_, false) => x.epsilon * (v - x.gamma * w + x.alpha),
                        }
                    })
                    .collect();
                for e in &net.edges {
                    let diff = state(l, e.from) - state(l, e.to);
                    expected[e.to] += e.strength
                        * match e.rectification {
                            Rectification::Rectified => diff.max(0.0),
                            Rectification::Plain => diff,
                        };
                }
                for i in 0..2 * n {
                    let got = dy[i][l];
                    assert!(
                        (got - expected[i]).abs() < tol(expected[i]),
                        "{kind} lane {l} y[{i}]: {got} vs {}",
                        expected[i]
                    );
                }
                // The single-run system, on every instruction-set path, reads the same compiled
                // network and gives the same equations.
                let yl: Vec<f64> = (0..2 * n).map(|i| state(l, i)).collect();
                for isa in crate::isa::Isa::available() {
                    let sys = NetworkSystem::new(&net).with_isa(isa).unwrap();
                    let mut d = vec![0.0; 2 * n];
                    sys.rhs(0.0, &yl, &mut d);
                    for i in 0..2 * n {
                        assert!(
                            (d[i] - expected[i]).abs() < tol(expected[i]),
                            "{kind} {} y[{i}]: {} vs {}",
                            isa.name(),
                            d[i],
                            expected[i]
                        );
                    }
                }
            }
        }
    }

    fn model(sets: &[&str]) -> Model {
        Model::from_toml_str("[simulation]\nt_end = 400.0\nsamples = 4001\n", "t", sets).unwrap()
    }

    fn crate_path(m: &Model, settings: SolverSettings) -> Samples {
        let net = Network::from_model(m).unwrap();
        let sys = NetworkSystem::new(&net);
        let y0 = sys.pack(&net.initial_states(m));
        CrateIntegrator
            .solve(&sys, &y0, &crate::grid_of(m), &settings)
            .unwrap()
    }

    fn members_of(models: &[Model]) -> Vec<Member> {
        models
            .iter()
            .map(|m| {
                let net = Network::from_model(m).unwrap();
                Member::new(&net, &net.initial_states(m))
            })
            .collect()
    }

    fn default_solver(members: &[Member], m: &Model) -> EnsembleSolver {
        EnsembleSolver::new(members[0].structure.clone(), crate::grid_of(m), 1e-6, 1e-9)
    }

    fn max_diff(a: &Samples, b: &Samples) -> f64 {
        a.y.iter()
            .zip(&b.y)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    }

    /// The ensemble and the crate's DOPRI5 at the same tolerances both sit within their tolerance
    /// of a tight DOP853 reference, on runs with different parameters solved side by side.
    #[test]
    fn agrees_with_the_crate_path_on_the_same_runs() {
        let sets: [&[&str]; 6] = [
            &[],
            &["coupling.gap=0.08"],
            &["coupling.head_inhibition=-0.3"],
            &["neurons.body.alpha=0.45"],
            &["coupling.gap=0.02", "coupling.drive=0.01"],
            &["neurons.head.epsilon=0.1"],
        ];
        let models: Vec<Model> = sets.iter().map(|s| model(s)).collect();
        let members = members_of(&models);
        let grid = crate::grid_of(&models[0]);
        let solver = EnsembleSolver::new(members[0].structure.clone(), grid, 1e-8, 1e-10);
        let out = solver.solve_all(&members);
        for (m, ens) in models.iter().zip(&out) {
            let ens = ens.as_ref().unwrap();
            let reference = crate_path(m, SolverSettings::tight());
            let crate5 = crate_path(
                m,
                SolverSettings {
                    method: Method::Dopri5,
                    rtol: 1e-8,
                    atol: 1e-10,
                    ..SolverSettings::tight()
                },
            );
            let (e_ens, e_crate) = (max_diff(ens, &reference), max_diff(&crate5, &reference));
            // Global error over 400 time units at rtol 1e-8, largest on the steep upstrokes of the
            // spikes (about 1e-4 for most runs; 0.05-0.08 for both paths on the weakly coupled,
            // driven run, whose phase is sensitive): the ensemble is as accurate as the crate's
            // DOPRI5 on every run.
            assert!(
                e_ens < 3.0 * e_crate.max(1e-6),
                "ensemble {e_ens:e} vs crate {e_crate:e}"
            );
            assert!(
                e_crate > 1e-3 || e_ens < 1e-3,
                "ensemble {e_ens:e} vs crate {e_crate:e}"
            );
            // Same method, same controller: the step counts agree closely.
            let (a, b) = (ens.stats.steps as f64, crate5.stats.steps as f64);
            assert!((a / b - 1.0).abs() < 0.2, "steps {a} vs {b}");
        }
    }

    /// The vector path this CPU takes and the portable path give the same bits.
    #[test]
    fn vector_and_portable_paths_agree_bit_for_bit() {
        let models: Vec<Model> = ["0.03", "0.05", "0.08"]
            .iter()
            .map(|g| {
                model(&[
                    &format!("coupling.gap={g}"),
                    "coupling.body_inhibition=-0.02",
                ])
            })
            .collect();
        let members = members_of(&models);
        let solver = default_solver(&members, &models[0]);
        let fast = solver.solve_all(&members);
        let portable = EnsembleSolver {
            isa: Isa::Baseline,
            ..solver.clone()
        }
        .solve_all(&members);
        for (a, b) in fast.iter().zip(&portable) {
            assert_eq!(a.as_ref().unwrap().y, b.as_ref().unwrap().y);
        }
    }

    /// Eleven runs over `coupling.gap` 0.03..0.08 and their solver.
    /// The observed stream samples only the first components, with the bits of the full solve, on
    /// every instruction-set path, and shows each run's accepted steps in order: contiguous from
    /// `t_start` to `t_end`, one per accepted step, with the states and slopes of the full solve.
    #[test]
    fn observed_streams_sample_part_of_the_state_and_show_every_step() {
        let (members, solver) = eleven_gaps();
        let rows = solver.solve_all(&members);
        let n = members[0].structure.neurons;
        let grid = solver.grid;
        for isa in Isa::available() {
            let mut it = members.iter().cloned().enumerate();
            let mut last_t = vec![grid.t_start; members.len()];
            let mut steps = vec![0usize; members.len()];
            let mut seen = vec![0; members.len()];
            let on_isa = EnsembleSolver {
                isa,
                ..solver.clone()
            };
            on_isa.solve_stream(
                &mut || it.next(),
                Layout::Columns { width: n },
                Some(&mut |all: &StepLanes<'_>| {
                    for l in all.accepted_lanes() {
                        let s = all.lane(l);
                        assert_eq!(
                            s.t0.to_bits(),
                            last_t[s.member].to_bits(),
                            "contiguous steps"
                        );
                        assert!(s.t1 > s.t0);
                        assert_eq!(all.y1_lanes(0)[l].to_bits(), s.y1(0).to_bits());
                        last_t[s.member] = s.t1;
                        steps[s.member] += 1;
                        assert!((0..2 * n).all(|i| s.y1(i).is_finite() && s.f1(i).is_finite()));
                    }
                }),
                |i, r| {
                    seen[i] += 1;
                    let c = r.unwrap();
                    let full = rows[i].as_ref().unwrap();
                    assert_eq!(c.dim, n);
                    assert_eq!(c.stats, full.stats);
                    let m = c.grid.samples;
                    assert_eq!(c.y.len(), n * m);
                    for j in 0..m {
                        for d in 0..n {
                            assert_eq!(c.y[d * m + j].to_bits(), full.state(j)[d].to_bits());
                        }
                    }
                    None
                },
            );
            assert!(seen.iter().all(|&c| c == 1), "{isa:?} {seen:?}");
            for (i, r) in rows.iter().enumerate() {
                assert_eq!(
                    steps[i],
                    r.as_ref().unwrap().stats.steps,
                    "{isa:?} member {i}"
                );
                assert_eq!(last_t[i], grid.t_end);
            }
        }
    }

    fn eleven_gaps() -> (Vec<Member>, EnsembleSolver) {
        let models: Vec<Model> = (0..11)
            .map(|k| model(&[&format!("coupling.gap={}", 0.03 + 0.005 * k as f64)]))
            .collect();
        let members = members_of(&models);
        let solver = default_solver(&members, &models[0]);
        (members, solver)
    }

    /// Rows in buffers handed back for later runs are those of `solve_all`, each member once.
    #[test]
    fn reused_row_buffers_hold_the_same_results() {
        let (members, solver) = eleven_gaps();
        let owned = solver.solve_all(&members);
        let mut seen = vec![0; members.len()];
        let mut it = members.iter().cloned().enumerate();
        solver.solve_stream(&mut || it.next(), Layout::Rows, None, |i, r| {
            seen[i] += 1;
            assert_eq!(
                r.as_ref().unwrap().y,
                owned[i].as_ref().unwrap().y,
                "member {i}"
            );
            r.ok().map(|s| s.y)
        });
        assert!(seen.iter().all(|&c| c == 1), "{seen:?}");
    }

    /// The column layout holds the same bits as the rows, also in reused buffers.
    #[test]
    fn columns_hold_the_rows_bit_for_bit() {
        let (members, solver) = eleven_gaps();
        let rows = solver.solve_all(&members);
        let mut seen = vec![0; members.len()];
        let mut it = members.iter().cloned().enumerate();
        let width = 2 * members[0].structure.neurons;
        solver.solve_stream(
            &mut || it.next(),
            Layout::Columns { width },
            None,
            |i, r| {
                seen[i] += 1;
                let c = r.unwrap();
                let s = rows[i].as_ref().unwrap();
                let m = c.grid.samples;
                assert_eq!(c.y.len(), s.y.len());
                assert_eq!(c.stats, s.stats);
                for j in 0..m {
                    for d in 0..c.dim {
                        assert_eq!(
                            c.y[d * m + j].to_bits(),
                            s.state(j)[d].to_bits(),
                            "member {i}"
                        );
                    }
                }
                // Hand back a buffer of another length every other run: it must be resized.
                Some(if i % 2 == 0 { c.y } else { vec![f64::NAN; 5] })
            },
        );
        assert!(seen.iter().all(|&c| c == 1), "{seen:?}");
    }

    /// A run gives the same bits alone or in any company and lane.
    #[test]
    fn results_do_not_depend_on_lane_or_neighbours() {
        let models: Vec<Model> = ["0.03", "0.05", "0.07", "0.09", "0.11"]
            .iter()
            .map(|g| model(&[&format!("coupling.gap={g}")]))
            .collect();
        let members = members_of(&models);
        let solver = default_solver(&members, &models[0]);
        let all = solver.solve_all(&members);
        let alone = solver.solve_all(&members[3..4]);
        assert_eq!(all[3].as_ref().unwrap().y, alone[0].as_ref().unwrap().y);
        let reversed: Vec<Member> = members.iter().rev().cloned().collect();
        let rev = solver.solve_all(&reversed);
        for i in 0..members.len() {
            assert_eq!(
                all[i].as_ref().unwrap().y,
                rev[members.len() - 1 - i].as_ref().unwrap().y
            );
        }
    }

    /// Parameters shared by every neuron and lane are held in registers (`Params::uniform`),
    /// others loaded per lane: a run gives the same bits either way. Alone, a run's idle
    /// neighbour lanes hold zeros, so nothing is uniform; among runs that vary only the gap, all
    /// four neuron parameters are; runs that vary alpha share all but alpha.
    #[test]
    fn parameters_held_in_registers_give_the_same_bits() {
        let (gaps, solver) = eleven_gaps();
        let together = solver.solve_all(&gaps);
        for i in [0, 5, 10] {
            let alone = solver.solve_all(&gaps[i..i + 1]);
            assert_eq!(
                together[i].as_ref().unwrap().y,
                alone[0].as_ref().unwrap().y,
                "gap run {i}"
            );
        }
        let models: Vec<Model> = (0..9)
            .map(|k| model(&[&format!("neurons.body.alpha={}", 0.465 + 0.002 * k as f64)]))
            .collect();
        let alphas = members_of(&models);
        let together = solver.solve_all(&alphas);
        for i in [0, 8] {
            let alone = solver.solve_all(&alphas[i..i + 1]);
            assert_eq!(
                together[i].as_ref().unwrap().y,
                alone[0].as_ref().unwrap().y,
                "alpha run {i}"
            );
        }
    }
}

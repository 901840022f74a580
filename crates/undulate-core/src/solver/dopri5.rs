//! The native DOPRI5: Dormand-Prince 5(4) that integrates a piecewise-smooth system one smooth
//! mode at a time and switches mode on the kinks.
//!
//! `solver.backend = "native"` with `solver.method = "dopri5"`. The same machinery as
//! [`super::dop853`] (zero-padded chunks, every instruction-set path with the same bits, no
//! allocation in the step) around Hairer's `dopri5.f`: its stages, error norm, PI step-size
//! controller (`beta = 0.04`) and 4th-order dense output, which needs no extra evaluations.
//!
//! **Modes.** The rectifiers (and the Keener neurons' corners) make the right-hand side only
//! continuous: a step across a kink has a low-order local error whatever the method's order, and
//! an error estimate that no longer tells the truth. Where the system offers them
//! ([`super::PiecewiseSmooth::mode_len`]), every stage of a step here uses one *mode*, the smooth field with each
//! rectifier held on or off, so the step and its error estimate see a smooth problem even when
//! the step runs past a kink. After each step that passes the error test, the switching functions'
//! signs at its end show whether one crossed zero inside it (the dense output then locates the
//! crossing):
//! * a crossing at most `delta` before the step's end (or, at the step's start, due within
//!   `delta`) switches the mode right there. `delta` bounds the error of that early or late switch,
//!   `size * rate * delta^2 / 2`, to a tenth of the kinked component's error tolerance
//!   ([`SNAP_FRACTION`]);
//! * a crossing further inside discards the step and redoes it ending on the crossing (found on
//!   the dense output), after which the mode switches.
//!
//! Most crossings are switched at a step's end: steps are cut to end just past the next predicted
//! crossing by the native DOP853's kink prediction ([`Kinks`]), aimed 1% past it
//! ([`LANDING_OVERSHOOT`]). After a cut step the step size resumes where it was before the cut:
//! the field is smooth on both sides, so the short step is no reason to shrink.
//!
//! Why modes: with the landings alone (steps ended on the kinks, the rectifiers active inside
//! the stages, as the native DOP853 does) the kinks' error is all the error at tight tolerances,
//! and the deviation from a reference moves erratically between neighbouring tolerances; with
//! modes it falls steadily with the tolerance. The cost is the bookkeeping at every step (two
//! switching-function evaluations and two vector passes) and a redone step or an extra
//! evaluation at each switch. (The measurements: `docs/perf/2026-12-14-avx512.md`.)
//!
//! Why a second native method beside DOP853: a 5th-order step costs 6 evaluations against
//! DOP853's 12 (and 3 more for its dense output). At the default rtol 1e-6 DOP853 is the more
//! accurate of the two, which is why it stays the default.
//!
//! A system with switching functions but no modes (none in undulate) is integrated as if it were
//! smooth, by plain DOPRI5 step control.
//!
//! **Left out:** a switching function that crosses zero and comes back within one step is not
//! seen; the kink prediction makes that rare, and its error is bounded by the step's tolerance
//! only through the prediction.

use super::control::{PiController, Stepper, Verdict, first_row, initial_step};
use super::dopri5_tableau::*;
use super::kernels::{Chunk, W, combine, dopri5_dense, dopri5_error_sum, flat, flat_mut};
use super::kinks::{KINK_THETA_MIN, Kinks};
use super::record::StepRecord;
use super::{OdeRhs, Samples, SolveError, SolverSettings, Switching, TimeGrid};
use crate::simd::{Lane, Simd};
use std::time::Instant;

/// The largest error allowed for switching a mode early or late, as a fraction of the kinked
/// component's error scale `atol + rtol |y|`.
pub(super) const SNAP_FRACTION: f64 = 0.1;

/// How far past a predicted kink a cut step aims, as a fraction of the step. Aiming 1% past
/// lets most predictions that fall a little short still end just past the kink, where the mode
/// switches at once (measured: 1e-9, 1e-3, 1e-2, 3e-2 and 1e-1; 1e-2 needed the fewest
/// evaluations for the same accuracy).
pub(super) const LANDING_OVERSHOOT: f64 = 1e-2;

/// What the switching functions say about a step accepted by the error test.
enum Crossings {
    /// Keep it (and switch the modes marked in [`Modes::switch`] at its end).
    Keep,
    /// Redo it with this step, ending on the first crossing inside it.
    Redo(f64),
    /// A crossing right at the step's start: switch those modes there and retry the step.
    AtStart,
}

/// The frozen-mode state of a piecewise-smooth system. The per-function values are padded to
/// whole chunks, so that the checks run on every step go eight functions at a time; padding
/// (all 0, sign +1) never crosses or switches.
struct Modes {
    nsw: usize,
    /// Per switching function: positive in the current mode, and the same as a sign (+-1).
    positive: Vec<bool>,
    sign: Vec<Chunk>,
    /// The current mode's coefficients ([`super::PiecewiseSmooth::mode_coefficients`]).
    coef: Vec<f64>,
    /// The switching functions at the step's start, at its trial end, and at `y = 0` (their
    /// constant part: rates are `g(k) - g(0)`, since they are affine).
    g0: Vec<Chunk>,
    g1: Vec<Chunk>,
    g_zero: Vec<Chunk>,
    /// `g(k1)` at the step's start (raw, without `g(0)` taken off); scratch later.
    scratch: Vec<Chunk>,
    /// `g(k7)`, the rates at a step's end (raw).
    end_rates: Vec<Chunk>,
    /// The rates of the switching functions at the six stages the dense output uses.
    stage_rates: Vec<[f64; 6]>,
    /// [`super::PiecewiseSmooth::kink_sizes`].
    size: Vec<Chunk>,
    component: Vec<usize>,
    /// Functions whose mode switches at the end of the step being kept (or, for
    /// [`Crossings::AtStart`], at its start).
    switch: Vec<bool>,
    /// Where in the step each function crossed (1 if it did not).
    theta: Vec<f64>,
}

impl Modes {
    /// The modes of `rhs` at `y`, or `None` if it has no switching functions or offers no modes.
    fn new(sw: Switching<'_>, y: &[f64]) -> Option<Self> {
        let nsw = sw.count();
        if nsw == 0 || sw.mode_len() == 0 {
            return None;
        }
        let chunks = || vec![Chunk::default(); nsw.div_ceil(W)];
        let mut m = Modes {
            nsw,
            positive: vec![false; nsw],
            sign: chunks(),
            coef: vec![0.0; sw.mode_len()],
            g0: chunks(),
            g1: chunks(),
            g_zero: chunks(),
            scratch: chunks(),
            end_rates: chunks(),
            stage_rates: vec![[0.0; 6]; nsw],
            size: chunks(),
            component: vec![0; nsw],
            switch: vec![false; nsw],
            theta: vec![1.0; nsw],
        };
        sw.switching(y, flat_mut(&mut m.g0, nsw));
        sw.switching(&vec![0.0; y.len()], flat_mut(&mut m.g_zero, nsw));
        sw.kink_sizes(flat_mut(&mut m.size, nsw), &mut m.component);
        let lanes = m.sign.len() * W;
        for s in flat_mut(&mut m.sign, lanes) {
            *s = 1.0;
        }
        for j in 0..nsw {
            m.set(j, flat(&m.g0, nsw)[j] > 0.0);
        }
        sw.mode_coefficients(&m.positive, &mut m.coef);
        Some(m)
    }

    fn set(&mut self, j: usize, positive: bool) {
        self.positive[j] = positive;
        self.sign[j / W][j % W] = if positive { 1.0 } else { -1.0 };
    }

    /// At a step's start (`y`, `k1 = f(y)` in the current mode): switches every function that is
    /// already past zero for its mode and still moving away, or that reaches zero on its tangent
    /// so soon that switching now errs by at most [`SNAP_FRACTION`] of the kinked component's
    /// error scale (`size * rate * dist^2 / 2` for a switch `dist` early). Whether any switched
    /// (then `k1` must be evaluated again). Leaves `g(k1)` in `self.scratch`.
    /// # Safety
    /// The CPU must run `V`'s instructions (see [`Simd`]).
    #[inline(always)]
    unsafe fn switch_at_start<V: Simd>(
        &mut self,
        sw: Switching<'_>,
        y: &[Chunk],
        k1: &[f64],
        atol: f64,
        rtol: f64,
    ) -> bool {
        // SAFETY: the CPU runs `V`'s instructions (this function's contract), which is all the
        // unsafe calls below require.
        unsafe {
            let nsw = self.nsw;
            sw.switching(k1, flat_mut(&mut self.scratch, nsw));
            // A bound on every kinked component's error scale, from the largest |y|: the vector test
            // below uses it, and only the functions it cannot rule out get their own scale (a
            // gather of the components at every step was 4% of a solve).
            let mut y_max = V::splat(0.0);
            for c in y {
                y_max = y_max.max(V::load(c).abs());
            }
            let mut lanes = [0.0; W];
            y_max.store(&mut lanes);
            let bound = atol + rtol * lanes.iter().fold(0.0f64, |a, &b| a.max(b));
            let y = flat(y, y.len() * W);
            let (zero, twice) = (V::splat(0.0), V::splat(2.0 * SNAP_FRACTION));
            let twice_bound = twice.mul(V::splat(bound));
            let mut any = false;
            for i in 0..self.sign.len() {
                // With the mode's sign s: s r < 0 is moving towards (or further past) zero, which it
                // reaches after s g / |r|: near if size (s g)^2 <= 2 SNAP_FRACTION scale |r|.
                let r = V::load(&self.scratch[i]).sub(V::load(&self.g_zero[i]));
                let s = V::load(&self.sign[i]);
                let (sg, sr) = (s.mul(V::load(&self.g0[i])), s.mul(r));
                let not_moving = zero.not_greater(sr);
                let past = sg.not_greater(zero);
                let may_be_near = V::load(&self.size[i])
                    .mul(sg)
                    .mul(sg)
                    .not_greater(twice_bound.mul(r.abs()));
                let mut candidates = !not_moving & (past | may_be_near);
                while candidates != 0 {
                    let l = candidates.trailing_zeros() as usize;
                    candidates &= candidates - 1;
                    let j = i * W + l;
                    let g = flat(&self.g0, nsw)[j];
                    let r = flat(&self.scratch, nsw)[j] - flat(&self.g_zero, nsw)[j];
                    let sg = if self.positive[j] { g } else { -g };
                    let scale = atol + rtol * y[self.component[j]].abs();
                    let size = flat(&self.size, nsw)[j];
                    if !(sg > 0.0) || size * sg * sg <= 2.0 * SNAP_FRACTION * scale * r.abs() {
                        self.set(j, !self.positive[j]);
                        any = true;
                    }
                }
            }
            if any {
                sw.mode_coefficients(&self.positive, &mut self.coef);
            }
            any
        }
    }

    /// After a step from `y` to `ynew` with stages `k` passed the error test: where the
    /// switching functions crossed zero inside it, and what to do.
    /// # Safety
    /// The CPU must run `V`'s instructions (see [`Simd`]).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    unsafe fn crossings<V: Simd>(
        &mut self,
        sw: Switching<'_>,
        n: usize,
        ynew: &[f64],
        k: &[Vec<Chunk>; 8],
        h: f64,
        atol: f64,
        rtol: f64,
    ) -> Crossings {
        // SAFETY: the CPU runs `V`'s instructions (this function's contract), which is all the
        // unsafe calls below require.
        unsafe {
            let nsw = self.nsw;
            sw.switching(ynew, flat_mut(&mut self.g1, nsw));
            self.switch.fill(false);
            self.theta.fill(1.0);
            let mut first = 1.0f64;
            let (mut end_rates_known, mut rates_known) = (false, false);
            let zero = V::splat(0.0);
            for i in 0..self.sign.len() {
                // Crossed: the end is on the far side of zero for the mode (s g1 < 0).
                let far = V::load(&self.sign[i]).mul(V::load(&self.g1[i]));
                let mut crossed = !zero.not_greater(far);
                while crossed != 0 {
                    let j = i * W + crossed.trailing_zeros() as usize;
                    crossed &= crossed - 1;
                    let (g0, g1) = (flat(&self.g0, nsw)[j], flat(&self.g1, nsw)[j]);
                    let positive = self.positive[j];
                    let start_side = |g: f64| if positive { g >= 0.0 } else { g <= 0.0 };
                    // Crossed just before the end (on the tangent at the end, `|g1| / |rate|` back):
                    // the mode switches there if that errs by at most SNAP_FRACTION of the scale.
                    if !end_rates_known {
                        end_rates_known = true;
                        sw.switching(flat(&k[7], n), flat_mut(&mut self.end_rates, nsw));
                    }
                    let r = flat(&self.end_rates, nsw)[j] - flat(&self.g_zero, nsw)[j];
                    let towards = if positive { r < 0.0 } else { r > 0.0 };
                    let scale = atol + rtol * ynew[self.component[j]].abs();
                    if towards
                        && start_side(g0)
                        && g1.abs() <= r.abs() * h
                        && flat(&self.size, nsw)[j] * g1 * g1
                            <= 2.0 * SNAP_FRACTION * scale * r.abs()
                    {
                        self.switch[j] = true;
                        continue;
                    }
                    // Otherwise the step is redone to end on the first crossing, found on the dense
                    // output. A function already on the far side at the start (a switch due there
                    // was missed) is wrong all along.
                    let theta = if !start_side(g0) {
                        0.0
                    } else {
                        if !rates_known {
                            rates_known = true;
                            for (q, s) in [1usize, 3, 4, 5, 6, 7].into_iter().enumerate() {
                                sw.switching(flat(&k[s], n), flat_mut(&mut self.scratch, nsw));
                                let (g, z) = (flat(&self.scratch, nsw), flat(&self.g_zero, nsw));
                                for jj in 0..nsw {
                                    self.stage_rates[jj][q] = g[jj] - z[jj];
                                }
                            }
                        }
                        let rates = self.stage_rates[j];
                        // g is affine, so g(y(theta)) is the interpolant's weights applied to g's
                        // values and rates.
                        let at = |theta: f64| {
                            let (cy, w) = dense_weights(theta, h);
                            let mut g = g0 + cy * (g1 - g0);
                            for q in 0..6 {
                                g += w[q] * rates[q];
                            }
                            g
                        };
                        // Bisection to a millionth of the step: the redone step ends on the
                        // bracket's far end, just past the crossing.
                        let (mut lo, mut hi) = (0.0f64, 1.0f64);
                        while hi - lo > 1e-6 {
                            let mid = 0.5 * (lo + hi);
                            if start_side(at(mid)) {
                                lo = mid;
                            } else {
                                hi = mid;
                            }
                        }
                        hi
                    };
                    self.theta[j] = theta;
                    first = first.min(theta);
                }
            }
            if first >= 1.0 {
                return Crossings::Keep;
            }
            if first < KINK_THETA_MIN {
                // The step is retried from its start: switch there only the functions that cross
                // right at it.
                for j in 0..nsw {
                    self.switch[j] = self.theta[j] < KINK_THETA_MIN;
                }
                return Crossings::AtStart;
            }
            // Just past the crossing, so that the redone step ends on the far side and switches
            // there.
            Crossings::Redo(first * h)
        }
    }

    /// Switches the modes marked in `switch`. Whether any switched.
    fn apply_switch(&mut self, sw: Switching<'_>) -> bool {
        let mut any = false;
        for j in 0..self.nsw {
            if self.switch[j] {
                self.switch[j] = false;
                self.set(j, !self.positive[j]);
                any = true;
            }
        }
        if any {
            sw.mode_coefficients(&self.positive, &mut self.coef);
        }
        any
    }
}

/// `f` in the current mode, or the plain right-hand side for a system without modes.
#[inline(always)]
fn eval(
    rhs: &dyn OdeRhs,
    sw: Switching<'_>,
    modes: &Option<Modes>,
    t: f64,
    y: &[f64],
    dy: &mut [f64],
) {
    match modes {
        Some(m) => sw.rhs_mode(t, y, &m.coef, dy),
        None => rhs.rhs(t, y, dy),
    }
}

/// Solves with DOPRI5 (called by [`super::native`] and [`super::cascade`] after their input
/// checks), handing every accepted step to `record` (the dense output downstream systems read,
/// [`super::record`]). Recording only reads the step: the samples are the same bits with or
/// without it. The step loop, in named phases.
/// # Safety
/// The CPU must run `V`'s instructions (see [`Simd`]).
#[inline(always)]
pub(super) unsafe fn solve_recording<V: Simd>(
    rhs: &dyn OdeRhs,
    y0: &[f64],
    grid: &TimeGrid,
    settings: &SolverSettings,
    progress: &dyn crate::progress::Progress,
    record: Option<&mut StepRecord>,
) -> Result<Samples, SolveError> {
    // SAFETY: the CPU runs `V`'s instructions (this function's contract), which is all the
    // unsafe calls below require.
    unsafe {
        let started = Instant::now();
        let mut record = record;
        if let Some(r) = record.as_deref_mut() {
            r.begin(crate::model::Method::Dopri5);
        }
        let mut st = Stepper::new(PiController::DOPRI5, grid, settings);
        let sw = Switching::of(rhs);
        let mut held = Held {
            modes: Modes::new(sw, y0),
            kinks: Kinks::new(sw, y0).aiming_past(LANDING_OVERSHOOT),
            out: first_row(y0, grid),
        };
        let mut run = Run::start(rhs, y0, settings, &mut held, record, &mut st);
        loop {
            st.begin(progress)?;
            run.start_step::<V>(&mut st);
            // A step redone to end on a kink keeps its end, even close to `t_end`: stretched to
            // `t_end` it would cross the kink again and be redone forever.
            st.aim_at_end(run.redo_next.is_none());
            run.attempt::<V>(&mut st);
            let err = run.error_norm::<V>(&st);
            st.check_trial(err, rhs, &run.ynew, run.n)?;
            match st.judge(err) {
                Verdict::Accept { hnew, facold_beta } => {
                    if run.keeps::<V>(&mut st, hnew) && run.accept::<V>(&mut st, hnew, facold_beta)
                    {
                        break;
                    }
                }
                Verdict::Reject { fac11 } => run.reject(&mut st, fac11),
            }
        }
        let n = run.n;
        st.finish(held.out, started, n)
    }
}

/// The parts of a DOPRI5 run whose addresses out-of-line calls take (the modes, the kink
/// landings, the output rows), held apart from [`Run`], which only borrows them: so that `Run`'s
/// own values (the buffers' pointers, the step's flags) can stay in registers.
struct Held {
    modes: Option<Modes>,
    kinks: Kinks,
    out: Vec<f64>,
}

/// One DOPRI5 run between the phases of its step loop: the buffers, the step's flags, and the
/// modes, kink landings and output rows it borrows from [`Held`] (the shared bookkeeping,
/// [`Stepper`], is handed to each phase).
struct Run<'a, 'r> {
    rhs: &'a dyn OdeRhs,
    sw: Switching<'a>,
    n: usize,
    /// Chunks per state.
    c: usize,
    rtol: f64,
    atol: f64,
    /// The stages k[1..=7], 1-based as in the literature (k[0] is unused); k[7] = f(y_new) is the
    /// next step's k[1] (FSAL).
    k: [Vec<Chunk>; 8],
    y: Vec<Chunk>,
    yt: Vec<Chunk>,
    ynew: Vec<Chunk>,
    tail: Lane,
    /// 1 on padding, added to the error scale so that padding adds exactly 0 to the norm.
    pad: Vec<Chunk>,
    modes: &'r mut Option<Modes>,
    kinks: &'r mut Kinks,
    out: &'r mut Vec<f64>,
    record: Option<&'r mut StepRecord>,
    /// Whether this step's start has been looked at (modes switched there, kink predicted).
    started: bool,
    /// A step cut to end on a predicted kink: the step size it was cut from.
    uncut: Option<f64>,
    /// A step redone to end on a crossing: the step size the discarded attempt proposed.
    redo_next: Option<f64>,
    /// Modes switched at the current step's start so far ([`Crossings::AtStart`]).
    switches_at_start: usize,
}

impl<'a, 'r> Run<'a, 'r> {
    /// Start step: `k1 = f(y0)` in the mode at `y0`, and Hairer's initial step.
    #[inline(always)]
    fn start(
        rhs: &'a dyn OdeRhs,
        y0: &[f64],
        settings: &SolverSettings,
        held: &'r mut Held,
        record: Option<&'r mut StepRecord>,
        st: &mut Stepper,
    ) -> Self {
        let n = rhs.dim();
        let c = n.div_ceil(W);
        let zeros = || vec![Chunk::default(); c];
        let Held { modes, kinks, out } = held;
        let mut k: [Vec<Chunk>; 8] = std::array::from_fn(|_| zeros());
        let (mut y, mut yt, ynew) = (zeros(), zeros(), zeros());
        let mut pad = zeros();
        for i in n..c * W {
            pad[i / W][i % W] = 1.0;
        }
        flat_mut(&mut y, n).copy_from_slice(y0);
        let sw = Switching::of(rhs);
        eval(rhs, sw, modes, st.x, flat(&y, n), flat_mut(&mut k[1], n));
        st.stats.rhs_evaluations += 1;
        st.h = {
            let [_, k1, k2, ..] = &mut k;
            let h = initial_step(
                5.0,
                rhs,
                st.x,
                flat(&y, n),
                flat(k1, n),
                settings,
                st.hmax,
                flat_mut(&mut yt, n),
                flat_mut(k2, n),
            );
            st.stats.rhs_evaluations += 1;
            h
        };
        Run {
            rhs,
            sw,
            n,
            c,
            rtol: settings.rtol,
            atol: settings.atol,
            k,
            y,
            yt,
            ynew,
            tail: [0.0; W],
            pad,
            modes,
            kinks,
            out,
            record,
            started: false,
            uncut: None,
            redo_next: None,
            switches_at_start: 0,
        }
    }

    /// At a new step's start (not at a retry of the same step): the modes that switch there, and
    /// the step cut to end just past the next predicted kink.
    /// # Safety
    /// The CPU must run `V`'s instructions (see [`Simd`]).
    #[inline(always)]
    unsafe fn start_step<V: Simd>(&mut self, st: &mut Stepper) {
        // SAFETY: this function's contract.
        unsafe {
            if self.started {
                return;
            }
            self.started = true;
            let (sw, n, k) = (self.sw, self.n, &mut self.k);
            if let Some(m) = self.modes.as_mut() {
                if m.switch_at_start::<V>(sw, &self.y, flat(&k[1], n), self.atol, self.rtol) {
                    sw.rhs_mode(st.x, flat(&self.y, n), &m.coef, flat_mut(&mut k[1], n));
                    st.stats.rhs_evaluations += 1;
                } else {
                    self.kinks.given_rates(flat(&m.scratch, m.nsw));
                }
            }
            if self.modes.is_some() {
                let h_pre = st.h;
                st.h = self
                    .kinks
                    .predict::<V>(sw, flat(&k[1], n), st.x, st.h)
                    .min(h_pre);
                self.uncut = (st.h < h_pre).then_some(h_pre);
            }
        }
    }

    /// Attempt: the six stages and the FSAL evaluation `k7 = f(y_new)`, all in the current mode.
    /// # Safety
    /// The CPU must run `V`'s instructions (see [`Simd`]).
    #[inline(always)]
    unsafe fn attempt<V: Simd>(&mut self, st: &mut Stepper) {
        // SAFETY: this function's contract.
        unsafe {
            let (rhs, sw, n, x, h) = (self.rhs, self.sw, self.n, st.x, st.h);
            let (y, yt, ynew) = (&self.y, &mut self.yt, &mut self.ynew);
            {
                let [_, k1, k2, k3, k4, k5, k6, _] = &mut self.k;
                let m = &self.modes;
                combine::<V, 1>(yt, y, h, [(A21, &k1[..])]);
                eval(rhs, sw, m, x + C2 * h, flat(yt, n), flat_mut(k2, n));
                combine::<V, 2>(yt, y, h, [(A31, &k1[..]), (A32, &k2[..])]);
                eval(rhs, sw, m, x + C3 * h, flat(yt, n), flat_mut(k3, n));
                combine::<V, 3>(yt, y, h, [(A41, &k1[..]), (A42, &k2[..]), (A43, &k3[..])]);
                eval(rhs, sw, m, x + C4 * h, flat(yt, n), flat_mut(k4, n));
                combine::<V, 4>(
                    yt,
                    y,
                    h,
                    [
                        (A51, &k1[..]),
                        (A52, &k2[..]),
                        (A53, &k3[..]),
                        (A54, &k4[..]),
                    ],
                );
                eval(rhs, sw, m, x + C5 * h, flat(yt, n), flat_mut(k5, n));
                combine::<V, 5>(
                    yt,
                    y,
                    h,
                    [
                        (A61, &k1[..]),
                        (A62, &k2[..]),
                        (A63, &k3[..]),
                        (A64, &k4[..]),
                        (A65, &k5[..]),
                    ],
                );
                eval(rhs, sw, m, x + h, flat(yt, n), flat_mut(k6, n));
                combine::<V, 5>(
                    ynew,
                    y,
                    h,
                    [
                        (A71, &k1[..]),
                        (A73, &k3[..]),
                        (A74, &k4[..]),
                        (A75, &k5[..]),
                        (A76, &k6[..]),
                    ],
                );
            }
            {
                let [_, _, _, _, _, _, _, k7] = &mut self.k;
                eval(rhs, sw, self.modes, x + h, flat(ynew, n), flat_mut(k7, n));
            }
            st.stats.rhs_evaluations += 6;
        }
    }

    /// Error norm: Hairer's root-mean-square norm of the embedded 4th-order error.
    /// # Safety
    /// The CPU must run `V`'s instructions (see [`Simd`]).
    #[inline(always)]
    unsafe fn error_norm<V: Simd>(&self, st: &Stepper) -> f64 {
        // SAFETY: this function's contract.
        unsafe {
            let mut err_l = [0.0; W];
            {
                let [_, k1, _, k3, k4, k5, k6, k7] = &self.k;
                let ks = [&k1[..], &k3[..], &k4[..], &k5[..], &k6[..], &k7[..]];
                let h = V::splat(st.h);
                dopri5_error_sum(
                    h,
                    &self.y,
                    &self.ynew,
                    ks,
                    Some(&self.pad),
                    self.rtol,
                    self.atol,
                )
                .store(&mut err_l);
            }
            (err_l.iter().sum::<f64>() / self.n as f64).sqrt()
        }
    }

    /// Kinks inside a step that passed the error test: whether to keep it. If not, it is retried:
    /// redone to end on the first crossing, or with modes switched at its start. `hnew` is what
    /// the controller proposed after it.
    /// # Safety
    /// The CPU must run `V`'s instructions (see [`Simd`]).
    #[inline(always)]
    unsafe fn keeps<V: Simd>(&mut self, st: &mut Stepper, hnew: f64) -> bool {
        // SAFETY: this function's contract.
        unsafe {
            let Some(m) = self.modes.as_mut() else {
                return true;
            };
            let (sw, n) = (self.sw, self.n);
            let ynew = flat(&self.ynew, n);
            match m.crossings::<V>(sw, n, ynew, &self.k, st.h, self.atol, self.rtol) {
                Crossings::Keep => true,
                Crossings::Redo(h_kink) => {
                    // The discarded attempt counts as rejected: it was tried and not kept.
                    st.stats.rejected_steps += 1;
                    self.redo_next = Some(self.redo_next.unwrap_or(hnew.min(st.hmax)));
                    st.h = h_kink;
                    st.last = false;
                    false
                }
                // A function that sits on zero (two potentials equal to rounding, as an input
                // copied into a cascade's block and a resting neuron can be) may call for a
                // switch at the start again and again, each undoing the last: after as many
                // switches at one start as there are functions, the step is kept, and they
                // switch at its end.
                Crossings::AtStart if self.switches_at_start < m.nsw => {
                    self.switches_at_start += 1;
                    st.stats.rejected_steps += 1;
                    m.apply_switch(sw);
                    sw.rhs_mode(st.x, flat(&self.y, n), &m.coef, flat_mut(&mut self.k[1], n));
                    st.stats.rhs_evaluations += 1;
                    st.last = false;
                    false
                }
                Crossings::AtStart => true,
            }
        }
    }

    /// Accept: the samples the step covers, its record, and on to the next step (`hnew` as the
    /// controller proposed it) in the mode that holds there. Whether the run is done.
    /// # Safety
    /// The CPU must run `V`'s instructions (see [`Simd`]).
    #[inline(always)]
    unsafe fn accept<V: Simd>(&mut self, st: &mut Stepper, hnew: f64, facold_beta: f64) -> bool {
        // SAFETY: this function's contract.
        unsafe {
            let n = self.n;
            self.switches_at_start = 0;
            st.accepted(facold_beta);
            let xph = st.x + st.h;
            self.sample::<V>(st, xph);
            if let Some(r) = self.record.as_deref_mut() {
                let [_, k1, _, k3, k4, k5, k6, k7] = &self.k;
                let ks = [k1, k3, k4, k5, k6, k7].map(|k| flat(k, n));
                r.push(st.x, st.h, flat(&self.y, n), flat(&self.ynew, n), ks);
            }
            self.k.swap(1, 7);
            std::mem::swap(&mut self.y, &mut self.ynew);
            st.x = xph;
            let mut hnew = st.capped(hnew);
            if let Some(m) = self.modes.as_mut() {
                std::mem::swap(&mut m.g0, &mut m.g1);
                if m.apply_switch(self.sw) {
                    // The mode changed: the FSAL stage belongs to the old one.
                    self.sw
                        .rhs_mode(st.x, flat(&self.y, n), &m.coef, flat_mut(&mut self.k[1], n));
                    st.stats.rhs_evaluations += 1;
                }
                if let Some(h_next) = self.redo_next.take() {
                    hnew = h_next;
                } else if let Some(h_pre) = self.uncut {
                    // The field is smooth on both sides of the kink: resume the step size it
                    // was cut from.
                    hnew = hnew.max(h_pre).min(st.hmax);
                } else {
                    hnew = st.no_growth_after_rejection(hnew);
                }
                self.kinks.landing = false;
                self.kinks.accepted_at(flat(&m.g0, m.nsw));
            } else {
                hnew = st.no_growth_after_rejection(hnew);
            }
            self.uncut = None;
            self.started = false;
            st.next_step(hnew)
        }
    }

    /// Reject: the controller's smaller step, from the same start.
    #[inline(always)]
    fn reject(&mut self, st: &mut Stepper, fac11: f64) {
        let hnew = st.rejected(fac11);
        self.redo_next = None;
        // A cut step that failed the error test is no reason to resume the size it was cut from.
        self.uncut = None;
        st.retry(hnew);
    }

    /// Sample: the grid times inside `(x, xph]` of the accepted step, from Hairer's 4th-order
    /// interpolant written as weights of the stages: y0 + theta^2 (3 - 2 theta) (y1 - y0) + h sum_i
    /// w_i k_i. At about one sample per step this reads less than forming dopri5.f's five
    /// coefficient vectors first.
    /// # Safety
    /// The CPU must run `V`'s instructions (see [`Simd`]).
    #[inline(always)]
    unsafe fn sample<V: Simd>(&mut self, st: &mut Stepper, xph: f64) {
        // SAFETY: this function's contract.
        unsafe {
            let (n, c) = (self.n, self.c);
            let (x, h) = (st.x, st.h);
            while st.next.time <= xph {
                let t = st.next.time;
                if t == xph {
                    self.out.extend_from_slice(flat(&self.ynew, n));
                } else {
                    let (cy, wl) = dense_weights((t - x) / h, h);
                    // No `array::map` (an out-of-line call: see `dopri5_error_sum`).
                    let w = [
                        V::splat(wl[0]),
                        V::splat(wl[1]),
                        V::splat(wl[2]),
                        V::splat(wl[3]),
                        V::splat(wl[4]),
                        V::splat(wl[5]),
                    ];
                    let cy = V::splat(cy);
                    let [_, k1, _, k3, k4, k5, k6, k7] = &self.k;
                    // Cut to the `c` chunks up front: the loop below carries no bounds checks.
                    let ks = [&k1[..c], &k3[..c], &k4[..c], &k5[..c], &k6[..c], &k7[..c]];
                    let (y, ynew) = (&self.y[..c], &self.ynew[..c]);
                    // Stored straight into the output's next row (no staging copy): whole
                    // chunks directly, a partial last chunk through `tail`.
                    let out = &mut *self.out;
                    out.reserve(n);
                    let row = out.len();
                    let dst = out.spare_capacity_mut().as_mut_ptr().cast::<f64>();
                    for i in 0..c {
                        let v = dopri5_dense(cy, &w, y, ynew, ks, i);
                        if (i + 1) * W <= n {
                            // SAFETY: lanes i*W..(i+1)*W of the row lie within the reserved
                            // spare capacity.
                            v.store_raw(dst.add(i * W));
                        } else {
                            v.store(&mut self.tail);
                            let rest = n - i * W;
                            // SAFETY: as above, for the row's last `rest` values.
                            std::ptr::copy_nonoverlapping(self.tail.as_ptr(), dst.add(i * W), rest);
                        }
                    }
                    // SAFETY: all n values of the row were written above.
                    out.set_len(row + n);
                }
                st.next.advance(st.grid);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::native::NativeIntegrator;
    use super::super::{CrateIntegrator, Integrator, PiecewiseSmooth};
    use super::*;
    use crate::model::Method;

    fn dopri5(rtol: f64, atol: f64) -> SolverSettings {
        SolverSettings {
            method: Method::Dopri5,
            rtol,
            atol,
            ..SolverSettings::tight()
        }
    }

    fn network(toml: &str) -> (crate::system::NetworkSystem, Vec<f64>, TimeGrid) {
        let model = crate::Model::from_toml_str(toml, "t", &[] as &[&str]).unwrap();
        let net = crate::Network::from_model(&model).unwrap();
        let sys = crate::system::NetworkSystem::new(&net);
        let y0 = sys.pack(&net.initial_states(&model));
        (sys, y0, crate::grid_of(&model))
    }

    /// Against the crate's DOPRI5 and the native DOP853 at tight tolerances, and the modes at
    /// work: at the same tolerance, far more accurate than the crate's DOPRI5 (which steps across
    /// the kinks) for fewer evaluations.
    #[test]
    fn agrees_with_the_crate_path_and_switches_modes_on_kinks() {
        let (sys, y0, grid) = network("[simulation]\nt_end = 300.0\nsamples = 3001\n");
        let worst = |a: &Samples, b: &Samples| {
            a.y.iter()
                .zip(&b.y)
                .map(|(p, q)| (p - q).abs())
                .fold(0.0, f64::max)
        };
        let tight = dopri5(1e-11, 1e-13);
        let native = NativeIntegrator.solve(&sys, &y0, &grid, &tight).unwrap();
        let crate_path = CrateIntegrator.solve(&sys, &y0, &grid, &tight).unwrap();
        let dop853 = NativeIntegrator
            .solve(
                &sys,
                &y0,
                &grid,
                &SolverSettings {
                    rtol: 1e-12,
                    atol: 1e-13,
                    ..SolverSettings::tight()
                },
            )
            .unwrap();
        assert!(
            worst(&native, &crate_path) < 1e-6,
            "native vs crate: {:e}",
            worst(&native, &crate_path)
        );
        assert!(
            worst(&native, &dop853) < 1e-6,
            "dopri5 vs dop853: {:e}",
            worst(&native, &dop853)
        );
        let loose = dopri5(1e-8, 1e-10);
        let native = NativeIntegrator.solve(&sys, &y0, &grid, &loose).unwrap();
        let crate_path = CrateIntegrator.solve(&sys, &y0, &grid, &loose).unwrap();
        let (e_native, e_crate) = (worst(&native, &dop853), worst(&crate_path, &dop853));
        assert!(
            native.stats.rhs_evaluations < crate_path.stats.rhs_evaluations
                && 10.0 * e_native < e_crate,
            "native {e_native:e} {:?}, crate {e_crate:e} {:?}",
            native.stats,
            crate_path.stats
        );
        assert!(
            worst(&native, &dop853) < 1e-4,
            "{:e}",
            worst(&native, &dop853)
        );
    }

    /// The Keener neurons' corners and body inhibition switch modes too: the same solution as the
    /// crate's DOP853 at tight tolerances.
    #[test]
    fn keener_corners_and_inhibition_agree_with_the_crate_path() {
        let (sys, y0, grid) = network(
            "[simulation]\nt_end = 200.0\nsamples = 2001\n[coupling]\nbody_inhibition = -0.05\n\
             [neurons.body]\nmodel = \"keener\"\n[network]\npairs = 6\n",
        );
        let native = NativeIntegrator
            .solve(&sys, &y0, &grid, &dopri5(1e-11, 1e-13))
            .unwrap();
        let reference = CrateIntegrator
            .solve(
                &sys,
                &y0,
                &grid,
                &SolverSettings {
                    rtol: 1e-12,
                    atol: 1e-14,
                    ..SolverSettings::tight()
                },
            )
            .unwrap();
        let worst = native
            .y
            .iter()
            .zip(&reference.y)
            .map(|(p, q)| (p - q).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-6, "{worst:e}");
    }

    /// `y' = (1, max(y0 - 1, 0))`: a kink at y0 = 1, with or without modes.
    struct Ramp {
        modes: bool,
    }
    impl OdeRhs for Ramp {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
            dy[0] = 1.0;
            dy[1] = (y[0] - 1.0).max(0.0);
        }
        fn piecewise(&self) -> Option<&dyn PiecewiseSmooth> {
            Some(self)
        }
    }
    impl PiecewiseSmooth for Ramp {
        fn switching_count(&self) -> usize {
            1
        }
        fn switching(&self, y: &[f64], g: &mut [f64]) {
            g[0] = y[0] - 1.0;
        }
        fn mode_len(&self) -> usize {
            if self.modes { 1 } else { 0 }
        }
        fn mode_coefficients(&self, positive: &[bool], coef: &mut [f64]) {
            coef[0] = if positive[0] { 1.0 } else { 0.0 };
        }
        fn rhs_mode(&self, _t: f64, y: &[f64], coef: &[f64], dy: &mut [f64]) {
            dy[0] = 1.0;
            dy[1] = coef[0] * (y[0] - 1.0);
        }
        fn kink_sizes(&self, size: &mut [f64], component: &mut [usize]) {
            size[0] = 1.0;
            component[0] = 1;
        }
    }

    /// `y' = (1, max(y0 - 1, 0))` from 0: `y1 = (t - 1)^2 / 2` after the kink at t = 1. Each
    /// mode's field is a polynomial that DOPRI5 integrates exactly, so with modes the only error
    /// is where the mode switches, bounded by the tolerance; stepping across the kink (the same
    /// system without modes) is off by far more for more evaluations.
    #[test]
    fn a_rectified_ramp_switches_mode_on_its_kink() {
        let grid = TimeGrid::new(0.0, 3.0, 31);
        let settings = dopri5(1e-6, 1e-9);
        let solve = |modes| {
            NativeIntegrator
                .solve(&Ramp { modes }, &[0.0, 0.0], &grid, &settings)
                .unwrap()
        };
        let error = |s: &Samples| {
            (0..grid.samples)
                .map(|i| {
                    let t = grid.time(i);
                    let exact = 0.5 * (t - 1.0).max(0.0).powi(2);
                    (s.state(i)[1] - exact).abs()
                })
                .fold(0.0, f64::max)
        };
        let (with, without) = (solve(true), solve(false));
        // The tolerance at y1 = 2 is about 2e-6; a switch a hair off the kink errs by a tenth of
        // the scale there.
        assert!(error(&with) < 1e-7, "with modes {:e}", error(&with));
        assert!(
            error(&without) > 10.0 * error(&with)
                && without.stats.rhs_evaluations > with.stats.rhs_evaluations,
            "with modes {:e} {:?}, without {:e} {:?}",
            error(&with),
            with.stats,
            error(&without),
            without.stats
        );
    }

    /// A kink in the last 1% of the run: the step redone to end on it must keep that end rather
    /// than be stretched to `t_end` again (which redid it until the step budget ran out).
    #[test]
    fn a_kink_just_before_the_end_is_redone_once() {
        let settings = SolverSettings {
            max_steps: 10_000,
            ..dopri5(1e-6, 1e-9)
        };
        for k in 1..400 {
            let t_end = 1.0 + k as f64 * 2.5e-5;
            let grid = TimeGrid::new(0.0, t_end, 11);
            let s = NativeIntegrator
                .solve(&Ramp { modes: true }, &[0.0, 0.0], &grid, &settings)
                .unwrap_or_else(|e| panic!("t_end {t_end}: {e}"));
            let exact = 0.5 * (t_end - 1.0).powi(2);
            assert!((s.state(10)[1] - exact).abs() < 1e-9, "t_end {t_end}");
        }
    }
}

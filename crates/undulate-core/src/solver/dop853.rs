//! The native DOP853: Hairer's `dop853.f` (its stages, mixed 5th/3rd-order error norm, step-size
//! rules, initial-step heuristic and 7th-order dense output) over zero-padded chunks, with no
//! allocation in the step, and ending steps on the system's kinks ([`super::kinks`]).
//!
//! Why steps end on kinks: the rectified coupling `D max(v_pre - v_post, 0)` makes the
//! right-hand side only continuous, with a jump in its derivative whenever a rectifier switches.
//! A step across such a kink has an `O(h^3)` local error whatever the method's order, so a
//! standard controller rejects it and shrinks the step until the kink's error fits. Here the
//! integrator predicts the next sign change of the switching functions and ends the step on it,
//! and a step that was rejected across a kink is retried ending on the kink. A crossing within
//! the first 0.1% of a step (a landing that fell a hair short) is ignored: it is harmless, and it
//! must not hide the next kink. After a kink the controller starts from the landing step's own
//! estimate: the short steps after a landing are what keeps spike timing accurate, which is most
//! sensitive right at the kinks. (For the same reason a rounding-level change to the step sizes
//! moves the worst deviations by up to 2x: compare variants over several tolerances, never at
//! one. The measurements behind these choices are in `docs/perf/`.)

use super::control::{PiController, Stepper, Verdict, finite, first_row, initial_step};
use super::dop853_tableau::*;
use super::kernels::{Chunk, W, combine, flat, flat_mut, sum};
use super::kinks::Kinks;
use super::record::StepRecord;
use super::{OdeRhs, Samples, SolveError, SolverSettings, Switching, TimeGrid};
use crate::simd::Simd;
use std::time::Instant;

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
#[inline(always)]
unsafe fn dense<V: Simd>(cont: &[Vec<Chunk>; 8], s: f64, out: &mut [Chunk]) {
    // SAFETY: the CPU runs `V`'s instructions (this function's contract), which is all the
    // unsafe calls below require.
    unsafe {
        let (sv, s1) = (V::splat(s), V::splat(1.0 - s));
        let c = out.len();
        let [c0, c1, c2, c3, c4, c5, c6, c7] = cont;
        let (c0, c1, c2, c3) = (&c0[..c], &c1[..c], &c2[..c], &c3[..c]);
        let (c4, c5, c6, c7) = (&c4[..c], &c5[..c], &c6[..c], &c7[..c]);
        for i in 0..c {
            let conpar = V::load(&c4[i]).add(
                sv.mul(V::load(&c5[i]).add(s1.mul(V::load(&c6[i]).add(sv.mul(V::load(&c7[i])))))),
            );
            V::load(&c0[i])
                .add(sv.mul(
                    V::load(&c1[i]).add(
                        s1.mul(V::load(&c2[i]).add(sv.mul(V::load(&c3[i]).add(s1.mul(conpar))))),
                    ),
                ))
                .store(&mut out[i]);
        }
    }
}

/// One stage: `yt = y + h sum a_j k_j`, then `k[s] = f(x + c h, yt)`.
macro_rules! stage {
    ($rhs:expr, $n:expr, $x:expr, $h:expr, $k:ident, $yt:expr, $y:expr;
     $s:expr, $c:expr, [$( ($a:expr, $j:expr) ),+]) => {{
        combine::<V, _>($yt, $y, $h, [$( ($a, &$k[$j][..]) ),+]);
        $rhs.rhs($x + $c * $h, flat($yt, $n), flat_mut(&mut $k[$s], $n));
    }};
}

/// Solves with DOP853 (called by [`super::native`] after its input checks), handing every
/// accepted step's dense output to `record` (what downstream systems read,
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
            r.begin(crate::model::Method::Dop853);
        }
        let mut st = Stepper::new(PiController::DOP853, grid, settings);
        let mut run = Run::start(rhs, y0, settings, &mut st);
        run.record = record;
        loop {
            st.begin(progress)?;
            run.aim::<V>(&mut st);
            run.attempt::<V>(&mut st);
            let err = run.error_norm::<V>(&st);
            st.check_trial(err, rhs, &run.w.ynew, run.n)?;
            match st.judge(err) {
                Verdict::Accept { hnew, facold_beta } => {
                    if run.accept::<V>(&mut st, hnew, facold_beta)? {
                        break;
                    }
                }
                Verdict::Reject { fac11 } => run.reject(&mut st, fac11),
            }
        }
        st.finish(run.out, started, run.n)
    }
}

/// One DOP853 run between the phases of its step loop: the buffers, the output rows and the
/// kink landings (the shared bookkeeping, [`Stepper`], is handed to each phase).
struct Run<'a> {
    rhs: &'a dyn OdeRhs,
    sw: Switching<'a>,
    n: usize,
    rtol: f64,
    atol: f64,
    w: Work,
    out: Vec<f64>,
    kinks: Kinks,
    /// Where every accepted step's dense output goes, if anywhere.
    record: Option<&'a mut StepRecord>,
}

impl<'a> Run<'a> {
    /// Start step: the first row, `k1 = f(y0)` and Hairer's initial step.
    #[inline(always)]
    fn start(rhs: &'a dyn OdeRhs, y0: &[f64], settings: &SolverSettings, st: &mut Stepper) -> Self {
        let n = rhs.dim();
        let out = first_row(y0, st.grid);
        let mut w = Work::new(n);
        flat_mut(&mut w.y, n).copy_from_slice(y0);
        rhs.rhs(st.x, flat(&w.y, n), flat_mut(&mut w.k[1], n));
        st.stats.rhs_evaluations += 1;
        st.h = {
            let (k1, rest) = w.k.split_at_mut(2);
            let h = initial_step(
                8.0,
                rhs,
                st.x,
                flat(&w.y, n),
                flat(&k1[1], n),
                settings,
                st.hmax,
                flat_mut(&mut w.ytmp, n),
                flat_mut(&mut rest[0], n),
            );
            st.stats.rhs_evaluations += 1;
            h
        };
        let sw = Switching::of(rhs);
        let kinks = Kinks::new(sw, flat(&w.y, n));
        Run {
            rhs,
            sw,
            n,
            rtol: settings.rtol,
            atol: settings.atol,
            w,
            out,
            kinks,
            record: None,
        }
    }

    /// Ends the step on the next kink, if one is predicted within it, or on the grid's end.
    /// # Safety
    /// The CPU must run `V`'s instructions (see [`Simd`]).
    #[inline(always)]
    unsafe fn aim<V: Simd>(&mut self, st: &mut Stepper) {
        // SAFETY: this function's contract.
        unsafe {
            st.h = self
                .kinks
                .predict::<V>(self.sw, flat(&self.w.k[1], self.n), st.x, st.h);
            st.aim_at_end(true);
        }
    }

    /// Attempt: stages 2 to 12, and the 8th-order increment (stored in k[13] until the FSAL
    /// evaluation overwrites it).
    /// # Safety
    /// The CPU must run `V`'s instructions (see [`Simd`]).
    #[inline(always)]
    unsafe fn attempt<V: Simd>(&mut self, st: &mut Stepper) {
        // SAFETY: this function's contract.
        unsafe {
            let (rhs, n, x, h) = (self.rhs, self.n, st.x, st.h);
            let k = &mut self.w.k;
            let (y, yt) = (&self.w.y, &mut self.w.ytmp);
            stage!(rhs, n, x, h, k, yt, y; 2, C2, [(A2_1, 1)]);
            stage!(rhs, n, x, h, k, yt, y; 3, C3, [(A3_1, 1), (A3_2, 2)]);
            stage!(rhs, n, x, h, k, yt, y; 4, C4, [(A4_1, 1), (A4_3, 3)]);
            stage!(rhs, n, x, h, k, yt, y; 5, C5, [(A5_1, 1), (A5_3, 3), (A5_4, 4)]);
            stage!(rhs, n, x, h, k, yt, y; 6, C6, [(A6_1, 1), (A6_4, 4), (A6_5, 5)]);
            stage!(rhs, n, x, h, k, yt, y; 7, C7, [(A7_1, 1), (A7_4, 4), (A7_5, 5), (A7_6, 6)]);
            stage!(
                rhs, n, x, h, k, yt, y;
                8,
                C8,
                [(A8_1, 1), (A8_4, 4), (A8_5, 5), (A8_6, 6), (A8_7, 7)]
            );
            stage!(
                rhs, n, x, h, k, yt, y;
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
                rhs, n, x, h, k, yt, y;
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
                rhs, n, x, h, k, yt, y;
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
                rhs, n, x, h, k, yt, y;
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
            st.stats.rhs_evaluations += 11;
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
    }

    /// Error norm: the trial state `y_new`, and `dop853.f`'s mixed 5th/3rd-order norm.
    /// # Safety
    /// The CPU must run `V`'s instructions (see [`Simd`]).
    #[inline(always)]
    unsafe fn error_norm<V: Simd>(&mut self, st: &Stepper) -> f64 {
        // SAFETY: this function's contract.
        unsafe {
            let (n, h, rtol, atol) = (self.n, st.h, self.rtol, self.atol);
            let (k, y, ynew) = (&self.w.k, &self.w.y, &mut self.w.ynew);
            // Per-lane partial sums of the two error norms, added up in a fixed order at the end:
            // the same bits on every instruction-set path.
            let mut err_l = [0.0; W];
            let mut err2_l = [0.0; W];
            {
                let c = y.len();
                let (k1, k6, k7, k8, k9) =
                    (&k[1][..c], &k[6][..c], &k[7][..c], &k[8][..c], &k[9][..c]);
                let (k10, k11, k12, inc) = (&k[10][..c], &k[11][..c], &k[12][..c], &k[13][..c]);
                let (pad, ynew) = (&self.w.pad[..c], &mut ynew[..c]);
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
            h.abs() * err * (1.0 / (deno * n as f64)).sqrt()
        }
    }

    /// Accept: the FSAL evaluation, the samples the step covers, and on to the next step
    /// (`hnew` as the controller proposed it). Whether the run is done.
    /// # Safety
    /// The CPU must run `V`'s instructions (see [`Simd`]).
    #[inline(always)]
    unsafe fn accept<V: Simd>(
        &mut self,
        st: &mut Stepper,
        hnew: f64,
        facold_beta: f64,
    ) -> Result<bool, SolveError> {
        // SAFETY: this function's contract.
        unsafe {
            let n = self.n;
            st.accepted(facold_beta);
            let xph = st.x + st.h;
            let w = &mut self.w;
            self.rhs
                .rhs(xph, flat(&w.ynew, n), flat_mut(&mut w.k[13], n));
            st.stats.rhs_evaluations += 1;
            finite(self.rhs, xph, flat(&w.ynew, n))?;
            if st.next.time < xph || self.record.is_some() {
                self.dense_coefficients::<V>(st);
            }
            if let Some(r) = self.record.as_deref_mut() {
                let cont = &self.w.cont;
                r.push_dop853(st.x, st.h, std::array::from_fn(|i| flat(&cont[i], n)));
            }
            self.sample::<V>(st, xph);
            // FSAL: f(x + h, y_new) is the next step's k1, and y_new its start. Both move by
            // swapping buffers (what is left in k13 and ynew is overwritten before it is read).
            let w = &mut self.w;
            w.k.swap(1, 13);
            std::mem::swap(&mut w.y, &mut w.ynew);
            st.x = xph;
            let mut hnew = st.capped(hnew);
            // After a kink the controller starts again from the landing step's own estimate:
            // resuming the step size from before the kink costs accuracy (the dynamics change at
            // a kink: a neuron starts to receive current) for few saved evaluations.
            if self.kinks.landing {
                self.kinks.landing = false;
            } else {
                hnew = st.no_growth_after_rejection(hnew);
            }
            self.kinks.accepted(self.sw, flat(&self.w.y, n));
            Ok(st.next_step(hnew))
        }
    }

    /// Reject: the controller's smaller step, or, for a step rejected across a kink, the step
    /// that ends on it.
    #[inline(always)]
    fn reject(&mut self, st: &mut Stepper, fac11: f64) {
        let h = st.h;
        let mut hnew = st.rejected(fac11);
        if let Some(landing) = self.kinks.rejected(self.sw, flat(&self.w.ynew, self.n), h) {
            hnew = landing;
        }
        st.retry(hnew);
    }

    /// The coefficients of the 7th-order dense output of the accepted step (Hairer's `cont`),
    /// with the three more stages it needs.
    /// # Safety
    /// The CPU must run `V`'s instructions (see [`Simd`]).
    #[inline(always)]
    unsafe fn dense_coefficients<V: Simd>(&mut self, st: &mut Stepper) {
        // SAFETY: this function's contract.
        unsafe {
            let (rhs, n, x, h) = (self.rhs, self.n, st.x, st.h);
            let w = &mut self.w;
            let k = &mut w.k;
            let (y, ynew, yt) = (&w.y, &w.ynew, &mut w.ytmp);
            {
                let [c0, c1, c2, c3, c4, c5, c6, c7] = &mut w.cont;
                let c = y.len();
                let (k1, k13) = (&k[1][..c], &k[13][..c]);
                let (c0, c1, c2, c3) = (&mut c0[..c], &mut c1[..c], &mut c2[..c], &mut c3[..c]);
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
                rhs, n, x, h, k, yt, y;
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
                rhs, n, x, h, k, yt, y;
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
                rhs, n, x, h, k, yt, y;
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
            st.stats.rhs_evaluations += 3;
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
    }

    /// Sample: the grid times inside `(x, xph]` of the accepted step.
    /// # Safety
    /// The CPU must run `V`'s instructions (see [`Simd`]).
    #[inline(always)]
    unsafe fn sample<V: Simd>(&mut self, st: &mut Stepper, xph: f64) {
        // SAFETY: this function's contract.
        unsafe {
            let (n, w) = (self.n, &mut self.w);
            while st.next.time <= xph {
                let t = st.next.time;
                if t == xph {
                    self.out.extend_from_slice(flat(&w.ynew, n));
                } else {
                    dense::<V>(&w.cont, (t - st.x) / st.h, &mut w.sample);
                    self.out.extend_from_slice(flat(&w.sample, n));
                }
                st.next.advance(st.grid);
            }
        }
    }
}

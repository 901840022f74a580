//! The native DOPRI5: Dormand-Prince 5(4) with the native DOP853's kink landings.
//!
//! `solver.backend = "native"` with `solver.method = "dopri5"`. The same machinery as
//! [`super::native`] (zero-padded chunks, every instruction-set path with the same bits, no
//! allocation in the step, steps ended on the rectifiers' kinks through [`Kinks`]) around Hairer's
//! `dopri5.f`: its stages, error norm, PI step-size controller (`beta = 0.04`) and 4th-order
//! dense output, which needs no extra evaluations.
//!
//! Why a second method: a 5th-order step costs 6 evaluations against DOP853's 12 (and 3 more for
//! its dense output), and once the kinks are landed on, the kinks' error no longer favours the
//! higher order. Measured on the default network at the accuracy of the paper's odeint pipeline
//! (6.4e-5 worst grid deviation from the SciPy reference): at rtol 3.2e-7, atol 3.2e-9 it is
//! 4.8e-5 off with 102k right-hand-side evaluations and 16.9k steps, 7.5-7.9 ms per solve, where
//! DOP853 needs rtol 1e-7 (4.6e-5), 161k evaluations and 11.0-11.8 ms. Without the landings the
//! same method needs rtol 1e-9 and 256k evaluations for that accuracy (the crate's DOPRI5: 284k).
//! At the default rtol 1e-6 it is less accurate than DOP853 (1.6e-4 against 7.9e-5), which is why
//! DOP853 stays the default.

use super::dopri5_tableau::*;
use super::native::{Chunk, Kinks, W, combine, flat, flat_mut, initial_step};
use super::{OdeRhs, Samples, SolveError, SolveStats, SolverSettings, TimeGrid};
use crate::simd::{Lane, Simd};
use std::time::Instant;

/// Solves with DOPRI5 (called by [`super::native::solve_with`] for `Method::Dopri5`, after its
/// input checks).
/// # Safety
/// The CPU must run `V`'s instructions (see [`Simd`]).
#[allow(unsafe_op_in_unsafe_fn)]
#[inline(always)]
pub(super) unsafe fn solve_impl<V: Simd>(
    rhs: &dyn OdeRhs,
    y0: &[f64],
    grid: &TimeGrid,
    settings: &SolverSettings,
) -> Result<Samples, SolveError> {
    let start = Instant::now();
    let n = rhs.dim();
    let c = n.div_ceil(W);
    let zeros = || vec![Chunk::default(); c];
    let mut out = super::output_buffer(n * grid.samples);
    out.extend_from_slice(y0);
    let mut next = 1usize;
    // The stages k[1..=7], 1-based as in the literature (k[0] is unused); k[7] = f(y_new) is the
    // next step's k[1] (FSAL).
    let mut k: [Vec<Chunk>; 8] = std::array::from_fn(|_| zeros());
    let (mut y, mut yt, mut ynew) = (zeros(), zeros(), zeros());
    let mut tail: Lane = [0.0; W];
    // 1 on padding, added to the error scale so that padding adds exactly 0 to the norm.
    let mut pad = zeros();
    for i in n..c * W {
        pad[i / W][i % W] = 1.0;
    }
    flat_mut(&mut y, n).copy_from_slice(y0);
    let mut x = grid.t_start;
    let x_end = grid.t_end;
    let hmax = if settings.max_step.is_finite() {
        settings.max_step
    } else {
        x_end - x
    };
    let (rtol, atol) = (settings.rtol, settings.atol);
    let mut stats = SolveStats::default();
    rhs.rhs(x, flat(&y, n), flat_mut(&mut k[1], n));
    stats.rhs_evaluations += 1;
    let mut h = {
        let [_, k1, k2, ..] = &mut k;
        let h = initial_step(
            5.0,
            rhs,
            x,
            flat(&y, n),
            flat(k1, n),
            settings,
            hmax,
            flat_mut(&mut yt, n),
            flat_mut(k2, n),
        );
        stats.rhs_evaluations += 1;
        h
    };
    let (expo1, facc1, facc2) = (EXPO1, FACC1, FACC2);
    // `facold^beta`, computed once per accepted step rather than for every attempt.
    let mut facold_beta: f64 = 1e-4f64.powf(BETA);
    let mut reject = false;
    let mut last = false;
    let mut nstep = 0usize;
    let mut kinks = Kinks::new(rhs, flat(&y, n));
    loop {
        if nstep >= settings.max_steps {
            return Err(SolveError::MaxSteps { t: x, steps: nstep });
        }
        if 0.1 * h.abs() <= f64::EPSILON * x.abs() {
            return Err(SolveError::StepSize { t: x });
        }
        h = kinks.predict::<V>(rhs, flat(&k[1], n), x, h);
        if (x + 1.01 * h - x_end) > 0.0 {
            h = x_end - x;
            last = true;
        }
        nstep += 1;
        {
            let [_, k1, k2, k3, k4, k5, k6, _] = &mut k;
            combine::<V, 1>(&mut yt, &y, h, [(A21, &k1[..])]);
            rhs.rhs(x + C2 * h, flat(&yt, n), flat_mut(k2, n));
            combine::<V, 2>(&mut yt, &y, h, [(A31, &k1[..]), (A32, &k2[..])]);
            rhs.rhs(x + C3 * h, flat(&yt, n), flat_mut(k3, n));
            combine::<V, 3>(
                &mut yt,
                &y,
                h,
                [(A41, &k1[..]), (A42, &k2[..]), (A43, &k3[..])],
            );
            rhs.rhs(x + C4 * h, flat(&yt, n), flat_mut(k4, n));
            combine::<V, 4>(
                &mut yt,
                &y,
                h,
                [
                    (A51, &k1[..]),
                    (A52, &k2[..]),
                    (A53, &k3[..]),
                    (A54, &k4[..]),
                ],
            );
            rhs.rhs(x + C5 * h, flat(&yt, n), flat_mut(k5, n));
            combine::<V, 5>(
                &mut yt,
                &y,
                h,
                [
                    (A61, &k1[..]),
                    (A62, &k2[..]),
                    (A63, &k3[..]),
                    (A64, &k4[..]),
                    (A65, &k5[..]),
                ],
            );
            rhs.rhs(x + h, flat(&yt, n), flat_mut(k6, n));
            combine::<V, 5>(
                &mut ynew,
                &y,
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
            let [_, _, _, _, _, _, _, k7] = &mut k;
            rhs.rhs(x + h, flat(&ynew, n), flat_mut(k7, n));
        }
        stats.rhs_evaluations += 6;
        let mut err_l = [0.0; W];
        {
            let hv = V::splat(h);
            let (at, rt) = (V::splat(atol), V::splat(rtol));
            let e = [
                V::splat(E1),
                V::splat(E3),
                V::splat(E4),
                V::splat(E5),
                V::splat(E6),
                V::splat(E7),
            ];
            let mut acc = V::splat(0.0);
            for i in 0..c {
                let (a, b) = (V::load(&y[i]), V::load(&ynew[i]));
                let mut s = e[0].mul(V::load(&k[1][i]));
                for (j, kk) in [3usize, 4, 5, 6, 7].iter().enumerate() {
                    s = s.add(e[j + 1].mul(V::load(&k[*kk][i])));
                }
                let err = hv.mul(s);
                let sk = at.add(rt.mul(a.abs().max(b.abs()))).add(V::load(&pad[i]));
                let r = err.div(sk);
                acc = acc.add(r.mul(r));
            }
            acc.store(&mut err_l);
        }
        let err = (err_l.iter().sum::<f64>() / n as f64).sqrt();
        // A non-finite trial state stops the run with its time and component; a non-finite norm
        // from finite states (an overflow) is rejected by the controller like any large error.
        if !err.is_finite()
            && let Some(i) = flat(&ynew, n).iter().position(|v| !v.is_finite())
        {
            return Err(SolveError::NonFinite {
                t: x + h,
                component: rhs.component_name(i),
            });
        }
        let fac11 = err.powf(expo1);
        let fac = (fac11 / facold_beta / SAFE).clamp(facc2, facc1);
        let mut hnew = h / fac;
        if err <= 1.0 {
            facold_beta = err.max(1e-4).powf(BETA);
            stats.steps += 1;
            let xph = x + h;
            // Grid samples inside (x, xph], from Hairer's 4th-order interpolant written as
            // weights of the stages: y0 + theta^2 (3 - 2 theta) (y1 - y0) + h sum_i w_i k_i. At
            // about one sample per step this reads less than forming dopri5.f's five
            // coefficient vectors first.
            while next < grid.samples {
                let t = grid.time(next);
                if t > xph {
                    break;
                }
                if t == xph {
                    out.extend_from_slice(flat(&ynew, n));
                } else {
                    let (cy, wl) = dense_weights((t - x) / h, h);
                    let cy = V::splat(cy);
                    let w = [
                        V::splat(wl[0]),
                        V::splat(wl[1]),
                        V::splat(wl[2]),
                        V::splat(wl[3]),
                        V::splat(wl[4]),
                        V::splat(wl[5]),
                    ];
                    // Stored straight into the output's next row (no staging copy): whole
                    // chunks directly, a partial last chunk through `tail`.
                    out.reserve(n);
                    let row = out.len();
                    let dst = out.spare_capacity_mut().as_mut_ptr().cast::<f64>();
                    for i in 0..c {
                        let a = V::load(&y[i]);
                        let mut s = w[0].mul(V::load(&k[1][i]));
                        for (j, kk) in [3usize, 4, 5, 6, 7].iter().enumerate() {
                            s = s.add(w[j + 1].mul(V::load(&k[*kk][i])));
                        }
                        let v = a.add(cy.mul(V::load(&ynew[i]).sub(a))).add(s);
                        if (i + 1) * W <= n {
                            // SAFETY: lanes i*W..(i+1)*W of the row lie within the reserved
                            // spare capacity, and `[f64; W]` has `f64`'s alignment.
                            v.store(&mut *dst.add(i * W).cast::<Lane>());
                        } else {
                            v.store(&mut tail);
                            let rest = n - i * W;
                            // SAFETY: as above, for the row's last `rest` values.
                            std::ptr::copy_nonoverlapping(tail.as_ptr(), dst.add(i * W), rest);
                        }
                    }
                    // SAFETY: all n values of the row were written above.
                    out.set_len(row + n);
                }
                next += 1;
            }
            k.swap(1, 7);
            std::mem::swap(&mut y, &mut ynew);
            x = xph;
            if hnew.abs() > hmax {
                hnew = hmax;
            }
            if kinks.landing {
                kinks.landing = false;
            } else if reject {
                hnew = hnew.abs().min(h.abs());
            }
            reject = false;
            kinks.accepted(rhs, flat(&y, n));
            if last {
                break;
            }
        } else {
            hnew = h / facc1.min(fac11 / SAFE);
            if let Some(landing) = kinks.rejected(rhs, flat(&ynew, n), h) {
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

#[cfg(test)]
mod tests {
    use super::super::native::NativeIntegrator;
    use super::super::{CrateIntegrator, Integrator};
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

    /// Against the crate's DOPRI5 and the native DOP853 at tight tolerances, and the landings at
    /// work: far fewer rejected steps than the crate's DOPRI5 at the same tolerance.
    #[test]
    fn agrees_with_the_crate_path_and_lands_on_kinks() {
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
        assert!(
            5 * native.stats.rejected_steps < crate_path.stats.rejected_steps,
            "native {:?}, crate {:?}",
            native.stats,
            crate_path.stats
        );
        assert!(
            worst(&native, &dop853) < 1e-4,
            "{:e}",
            worst(&native, &dop853)
        );
    }
}

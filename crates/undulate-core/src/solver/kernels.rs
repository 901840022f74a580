//! The chunk arithmetic the native integrators share: states padded to whole `[f64; 8]` chunks
//! and the Runge-Kutta stage sums over them, in [`crate::simd`]'s explicit vectors.

use crate::simd::Simd;

/// Components per chunk. The stage arithmetic runs over `[f64; W]` chunks, with the vector
/// operations of [`crate::simd`] (one AVX-512, two AVX2 instructions, or a portable loop per
/// operation) and no remainder loop; states are
/// padded with zeros to whole chunks (the right-hand side only ever sees the real components, so
/// the padding stays zero).
pub(crate) const W: usize = crate::simd::LANES;
pub(crate) type Chunk = crate::simd::Aligned;

/// The stage weights as vectors.
/// # Safety
/// The CPU must run `V`'s instructions (see [`Simd`]).
#[inline(always)]
pub(super) unsafe fn weights<V: Simd, const M: usize>(terms: &[(f64, &[Chunk]); M]) -> [V; M] {
    // SAFETY: the CPU runs `V`'s instructions (this function's contract), which is all the
    // unsafe calls below require.
    unsafe {
        let mut a = [V::splat(0.0); M];
        for j in 0..M {
            a[j] = V::splat(terms[j].0);
        }
        a
    }
}

/// `sum_j a_j k_j[i]`, in stage order.
/// # Safety
/// As [`weights`], and `i` must index every `k_j`.
#[inline(always)]
pub(super) unsafe fn weighted<V: Simd, const M: usize>(
    a: &[V; M],
    terms: &[(f64, &[Chunk]); M],
    i: usize,
) -> V {
    // SAFETY: the CPU runs `V`'s instructions and `i` indexes every `k_j` (this function's
    // contract): the loads are of `V`'s instructions and the unchecked indexing is in bounds.
    unsafe {
        // Unchecked so that the unrolled sum keeps its pointers in registers. The sum starts from
        // the first term, not from zero: one addition fewer per chunk and stage.
        let mut acc = a[0].mul(V::load(terms[0].1.get_unchecked(i)));
        for j in 1..M {
            acc = acc.add(a[j].mul(V::load(terms[j].1.get_unchecked(i))));
        }
        acc
    }
}

/// `out = y + h * sum(c_j k_j)`, the sum in stage order.
/// # Safety
/// The CPU must run `V`'s instructions (see [`Simd`]).
#[inline(always)]
pub(super) unsafe fn combine<V: Simd, const M: usize>(
    out: &mut [Chunk],
    y: &[Chunk],
    h: f64,
    terms: [(f64, &[Chunk]); M],
) {
    // SAFETY: the CPU runs `V`'s instructions (this function's contract), which is all the
    // unsafe calls below require.
    unsafe {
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
}

/// `out = sum(c_j k_j)`, in stage order.
/// # Safety
/// The CPU must run `V`'s instructions (see [`Simd`]).
#[inline(always)]
pub(super) unsafe fn sum<V: Simd, const M: usize>(out: &mut [Chunk], terms: [(f64, &[Chunk]); M]) {
    // SAFETY: the CPU runs `V`'s instructions (this function's contract), which is all the
    // unsafe calls below require.
    unsafe {
        let c = out.len();
        assert!(terms.iter().all(|(_, k)| k.len() >= c));
        let a = weights::<V, M>(&terms);
        #[allow(
            clippy::needless_range_loop,
            reason = "`i` indexes every term as well as `out`"
        )]
        for i in 0..c {
            // SAFETY (of `weighted`): as in `combine`.
            weighted(&a, &terms, i).store(&mut out[i]);
        }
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

/// `sum_j w_j k_j[i]` over the six stages that DOPRI5's error estimate and dense output weigh
/// (k1, k3..k7), in that order from the first term: one sum for both, in one run's chunks or in
/// the ensemble's lanes, so that every layout and path gives the same bits.
#[inline(always)]
pub(super) fn dopri5_stage_sum<V: Simd>(w: &[V; 6], k: [&[Chunk]; 6], i: usize) -> V {
    // SAFETY: a value of `V` exists (`w`), so the CPU runs `V`'s instructions.
    let load = |x: &Chunk| unsafe { V::load(x) };
    let mut acc = w[0].mul(load(&k[0][i]));
    for j in 1..6 {
        acc = acc.add(w[j].mul(load(&k[j][i])));
    }
    acc
}

/// DOPRI5's squared, scaled error summed over the components `y.len()` (chunks of one run, or
/// components of eight runs in lanes), per lane: `sum_i (h sum_j e_j k_j[i] / sk_i)^2` with
/// `sk_i = atol + rtol max(|y_i|, |y1_i|)` (plus `pad_i`, 1 on a chunk's padding, so that the
/// padding adds exactly 0). `k` are the stages k1, k3..k7.
/// # Safety
/// The CPU must run `V`'s instructions (see [`Simd`]).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) unsafe fn dopri5_error_sum<V: Simd>(
    h: V,
    y: &[Chunk],
    y1: &[Chunk],
    k: [&[Chunk]; 6],
    pad: Option<&[Chunk]>,
    rtol: f64,
    atol: f64,
) -> V {
    // SAFETY: the CPU runs `V`'s instructions (this function's contract), which is all the
    // unsafe calls below require.
    unsafe {
        use super::dopri5_tableau::{E1, E3, E4, E5, E6, E7};
        let n = y.len();
        // Written out rather than with `array::map`: a closure does not inherit the caller's target
        // features, so `map` stays an out-of-line call and its splats leave the vector registers.
        let y1 = &y1[..n];
        let k = [
            &k[0][..n],
            &k[1][..n],
            &k[2][..n],
            &k[3][..n],
            &k[4][..n],
            &k[5][..n],
        ];
        let (rt, at) = (V::splat(rtol), V::splat(atol));
        let e = [
            V::splat(E1),
            V::splat(E3),
            V::splat(E4),
            V::splat(E5),
            V::splat(E6),
            V::splat(E7),
        ];
        let mut acc = V::splat(0.0);
        for i in 0..n {
            let (a, b) = (V::load(&y[i]), V::load(&y1[i]));
            let err = h.mul(dopri5_stage_sum(&e, k, i));
            let mut sk = at.add(rt.mul(a.abs().max(b.abs())));
            if let Some(pad) = pad {
                sk = sk.add(V::load(&pad[i]));
            }
            let r = err.div(sk);
            acc = acc.add(r.mul(r));
        }
        acc
    }
}

/// DOPRI5's dense output at component `i`: Hairer's 4th-order interpolant of `dopri5.f` written
/// as weights of the stages, `y_i + cy (y1_i - y_i) + sum_j w_j k_j[i]`, with `cy` and `w` from
/// [`super::dopri5_tableau::dense_weights`] (`w` already times `h`); `k` are k1, k3..k7.
#[inline(always)]
pub(super) fn dopri5_dense<V: Simd>(
    cy: V,
    w: &[V; 6],
    y: &[Chunk],
    y1: &[Chunk],
    k: [&[Chunk]; 6],
    i: usize,
) -> V {
    // SAFETY: a value of `V` exists (`cy`), so the CPU runs `V`'s instructions.
    let load = |x: &Chunk| unsafe { V::load(x) };
    let a = load(&y[i]);
    a.add(cy.mul(load(&y1[i]).sub(a)))
        .add(dopri5_stage_sum(w, k, i))
}

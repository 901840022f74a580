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
#[allow(unsafe_op_in_unsafe_fn)]
#[inline(always)]
pub(super) unsafe fn weights<V: Simd, const M: usize>(terms: &[(f64, &[Chunk]); M]) -> [V; M] {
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
pub(super) unsafe fn weighted<V: Simd, const M: usize>(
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
pub(super) unsafe fn sum<V: Simd, const M: usize>(out: &mut [Chunk], terms: [(f64, &[Chunk]); M]) {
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

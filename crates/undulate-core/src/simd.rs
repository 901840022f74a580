//! Eight-wide `f64` vectors, written out per instruction set.
//!
//! Two integrators work on `[f64; 8]` values: the native DOP853 ([`crate::solver::native`]) over
//! chunks of eight state components, and the sweep crate's ensemble over eight runs at once. Left
//! to itself, the compiler vectorises their loops the wrong way round: across chunks, assembling
//! vectors from scattered scalars (gathers on AVX-512, inserts on AVX2), which measured 1.2-2.7x
//! slower than the intended code. [`Simd`] states the intended vector operations explicitly: once
//! for AVX-512 (one register), once for AVX2 (two) and once portably (plain arrays, the reference
//! semantics). All three do the same IEEE operations in the same order, with no fused
//! multiply-add, so they give the same bits. Why not a crate: `std::simd` is unstable, and the
//! stable SIMD crates pick their instruction set at compile time, while undulate's binaries
//! choose at run time ([`crate::isa`]).
//!
//! Eight lanes on every instruction set, on purpose: on AVX2 each operation is two registers side
//! by side (two four-lane groups interleaved), which spends the loops' integer work (indices,
//! bounds, branches) on eight runs at once; a four-lane layout would spend it on four, and
//! execute more instructions per run than the vector spills it saves
//! (`docs/perf/2026-12-22-lanes.md`). On aarch64 the portable path is
//! the one that runs, and the compiler turns its lane loops into NEON operations on two `f64`
//! each (without fusing multiply-adds), so it needs no hand-written NEON type.

/// Lanes per vector.
pub const LANES: usize = 8;
/// One value per lane.
pub type Lane = [f64; LANES];

/// A [`Lane`] on its own 64-byte cache line: the storage element of the integrators' buffers.
/// `Vec<[f64; 8]>` is only 8- or 16-byte aligned, so most of its eight-wide loads and stores would
/// straddle two cache lines. Dereferences to the `Lane`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[repr(C, align(64))]
pub struct Aligned(pub Lane);

impl std::ops::Deref for Aligned {
    type Target = Lane;
    #[inline(always)]
    fn deref(&self) -> &Lane {
        &self.0
    }
}

impl std::ops::DerefMut for Aligned {
    #[inline(always)]
    fn deref_mut(&mut self) -> &mut Lane {
        &mut self.0
    }
}

/// The values of `x` in order, as one slice.
#[inline(always)]
pub fn flatten(x: &[Aligned]) -> &[f64] {
    // SAFETY: `Aligned` is `repr(C)` around `[f64; LANES]`, whose size (64 bytes) is a multiple of
    // its alignment, so a slice of them is `x.len() * LANES` contiguous, initialised f64s.
    unsafe { std::slice::from_raw_parts(x.as_ptr().cast::<f64>(), x.len() * LANES) }
}

/// [`flatten`], mutably.
#[inline(always)]
pub fn flatten_mut(x: &mut [Aligned]) -> &mut [f64] {
    // SAFETY: as in `flatten`; the borrow of `x` is exclusive.
    unsafe { std::slice::from_raw_parts_mut(x.as_mut_ptr().cast::<f64>(), x.len() * LANES) }
}

/// An eight-lane vector of `f64`.
///
/// # Safety
/// Implementations may use instructions the baseline target lacks. A value can only be made by
/// [`Simd::load`] or [`Simd::splat`], which are `unsafe`: their caller promises that the CPU runs
/// the implementation's instructions (by checking [`crate::isa::Isa::available`] first). Every
/// other operation needs a value, so it is covered by that promise.
pub unsafe trait Simd: Copy {
    /// Loads a lane vector.
    ///
    /// # Safety
    /// The CPU must support this implementation's instructions.
    unsafe fn load(x: &Lane) -> Self;
    /// Every lane `x`.
    ///
    /// # Safety
    /// As [`Simd::load`].
    unsafe fn splat(x: f64) -> Self;
    /// Stores it.
    fn store(self, x: &mut Lane);
    /// Stores it through a raw pointer, which may point at uninitialised memory.
    ///
    /// # Safety
    /// `p` must be valid for writes of `LANES` values of `f64` (any alignment of `f64`).
    unsafe fn store_raw(self, p: *mut f64);
    /// `self + o`.
    fn add(self, o: Self) -> Self;
    /// `self - o`.
    fn sub(self, o: Self) -> Self;
    /// `self * o`.
    fn mul(self, o: Self) -> Self;
    /// `self / o`.
    fn div(self, o: Self) -> Self;
    /// `self > o ? self : o` per lane (x86 `max` semantics: `o` when either is NaN).
    fn max(self, o: Self) -> Self;
    /// `self < o ? self : o` per lane.
    fn min(self, o: Self) -> Self;
    /// `|self|`.
    fn abs(self) -> Self;
    /// Per lane, `a` where `mask` is non-zero, else `b`.
    fn select(mask: Self, a: Self, b: Self) -> Self;
    /// A bit mask with bit `l` set where `!(self > o)` in lane `l` (so also where either is NaN).
    fn not_greater(self, o: Self) -> u8;
}

/// Plain arrays: the portable path and the reference for the others.
#[derive(Clone, Copy)]
pub struct Portable(Lane);

macro_rules! lanewise {
    ($a:expr, $b:expr, |$x:ident, $y:ident| $e:expr) => {{
        let mut o = [0.0; LANES];
        for l in 0..LANES {
            let ($x, $y) = ($a.0[l], $b.0[l]);
            o[l] = $e;
        }
        Portable(o)
    }};
}

// SAFETY: plain Rust, no special instructions.
unsafe impl Simd for Portable {
    #[inline(always)]
    unsafe fn load(x: &Lane) -> Self {
        Portable(*x)
    }
    #[inline(always)]
    fn store(self, x: &mut Lane) {
        *x = self.0;
    }
    #[inline(always)]
    unsafe fn store_raw(self, p: *mut f64) {
        // SAFETY: the caller's contract.
        unsafe { std::ptr::copy_nonoverlapping(self.0.as_ptr(), p, LANES) }
    }
    #[inline(always)]
    unsafe fn splat(x: f64) -> Self {
        Portable([x; LANES])
    }
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        lanewise!(self, o, |x, y| x + y)
    }
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        lanewise!(self, o, |x, y| x - y)
    }
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        lanewise!(self, o, |x, y| x * y)
    }
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        lanewise!(self, o, |x, y| x / y)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        lanewise!(self, o, |x, y| if x > y { x } else { y })
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        lanewise!(self, o, |x, y| if x < y { x } else { y })
    }
    #[inline(always)]
    fn abs(self) -> Self {
        lanewise!(self, self, |x, _y| x.abs())
    }
    #[inline(always)]
    fn select(mask: Self, a: Self, b: Self) -> Self {
        Portable(std::array::from_fn(|l| {
            if mask.0[l] != 0.0 { a.0[l] } else { b.0[l] }
        }))
    }
    #[inline(always)]
    fn not_greater(self, o: Self) -> u8 {
        let mut m = 0u8;
        for l in 0..LANES {
            if !(self.0[l] > o.0[l]) {
                m |= 1 << l;
            }
        }
        m
    }
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{LANES, Lane, Simd};
    use std::arch::x86_64::*;

    /// Two AVX2 registers.
    #[derive(Clone, Copy)]
    pub struct Avx2(__m256d, __m256d);

    // SAFETY: only used inside functions compiled with `avx2` (see the trait's contract).
    unsafe impl Simd for Avx2 {
        #[inline(always)]
        unsafe fn load(x: &Lane) -> Self {
            let p = x.as_ptr();
            // SAFETY: `x` holds LANES = 8 values; AVX2 is enabled by the caller's contract.
            unsafe { Avx2(_mm256_loadu_pd(p), _mm256_loadu_pd(p.add(4))) }
        }
        #[inline(always)]
        fn store(self, x: &mut Lane) {
            // SAFETY: `x` holds LANES values.
            unsafe { self.store_raw(x.as_mut_ptr()) }
        }
        #[inline(always)]
        unsafe fn store_raw(self, p: *mut f64) {
            // SAFETY: the caller's contract, and AVX2 is enabled by the trait's.
            unsafe {
                _mm256_storeu_pd(p, self.0);
                _mm256_storeu_pd(p.add(4), self.1);
            }
        }
        #[inline(always)]
        unsafe fn splat(x: f64) -> Self {
            // SAFETY: AVX2 is enabled by the caller's contract.
            unsafe { Avx2(_mm256_set1_pd(x), _mm256_set1_pd(x)) }
        }
        #[inline(always)]
        fn add(self, o: Self) -> Self {
            // SAFETY: as above.
            unsafe { Avx2(_mm256_add_pd(self.0, o.0), _mm256_add_pd(self.1, o.1)) }
        }
        #[inline(always)]
        fn sub(self, o: Self) -> Self {
            // SAFETY: as above.
            unsafe { Avx2(_mm256_sub_pd(self.0, o.0), _mm256_sub_pd(self.1, o.1)) }
        }
        #[inline(always)]
        fn mul(self, o: Self) -> Self {
            // SAFETY: as above.
            unsafe { Avx2(_mm256_mul_pd(self.0, o.0), _mm256_mul_pd(self.1, o.1)) }
        }
        #[inline(always)]
        fn div(self, o: Self) -> Self {
            // SAFETY: as above.
            unsafe { Avx2(_mm256_div_pd(self.0, o.0), _mm256_div_pd(self.1, o.1)) }
        }
        #[inline(always)]
        fn max(self, o: Self) -> Self {
            // SAFETY: as above.
            unsafe { Avx2(_mm256_max_pd(self.0, o.0), _mm256_max_pd(self.1, o.1)) }
        }
        #[inline(always)]
        fn min(self, o: Self) -> Self {
            // SAFETY: as above.
            unsafe { Avx2(_mm256_min_pd(self.0, o.0), _mm256_min_pd(self.1, o.1)) }
        }
        #[inline(always)]
        fn abs(self) -> Self {
            // SAFETY: as above.
            unsafe {
                let m = _mm256_set1_pd(-0.0);
                Avx2(_mm256_andnot_pd(m, self.0), _mm256_andnot_pd(m, self.1))
            }
        }
        #[inline(always)]
        fn select(mask: Self, a: Self, b: Self) -> Self {
            // SAFETY: as above.
            unsafe {
                let z = _mm256_setzero_pd();
                let (m0, m1) = (
                    _mm256_cmp_pd::<_CMP_NEQ_UQ>(mask.0, z),
                    _mm256_cmp_pd::<_CMP_NEQ_UQ>(mask.1, z),
                );
                Avx2(
                    _mm256_blendv_pd(b.0, a.0, m0),
                    _mm256_blendv_pd(b.1, a.1, m1),
                )
            }
        }
        #[inline(always)]
        fn not_greater(self, o: Self) -> u8 {
            // SAFETY: as above.
            unsafe {
                let lo = _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_NGT_UQ>(self.0, o.0));
                let hi = _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_NGT_UQ>(self.1, o.1));
                (lo | (hi << 4)) as u8
            }
        }
    }

    /// One AVX-512 register.
    #[derive(Clone, Copy)]
    pub struct Avx512(__m512d);

    const _: () = assert!(LANES == 8);

    // SAFETY: only used inside functions compiled with `avx512f` (see the trait's contract).
    unsafe impl Simd for Avx512 {
        #[inline(always)]
        unsafe fn load(x: &Lane) -> Self {
            // SAFETY: `x` holds 8 values; AVX-512F is enabled by the caller's contract.
            unsafe { Avx512(_mm512_loadu_pd(x.as_ptr())) }
        }
        #[inline(always)]
        fn store(self, x: &mut Lane) {
            // SAFETY: `x` holds LANES values.
            unsafe { self.store_raw(x.as_mut_ptr()) }
        }
        #[inline(always)]
        unsafe fn store_raw(self, p: *mut f64) {
            // SAFETY: the caller's contract, and AVX-512F is enabled by the trait's.
            unsafe { _mm512_storeu_pd(p, self.0) }
        }
        #[inline(always)]
        unsafe fn splat(x: f64) -> Self {
            // SAFETY: AVX-512F is enabled by the caller's contract.
            unsafe { Avx512(_mm512_set1_pd(x)) }
        }
        #[inline(always)]
        fn add(self, o: Self) -> Self {
            // SAFETY: as above.
            unsafe { Avx512(_mm512_add_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn sub(self, o: Self) -> Self {
            // SAFETY: as above.
            unsafe { Avx512(_mm512_sub_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn mul(self, o: Self) -> Self {
            // SAFETY: as above.
            unsafe { Avx512(_mm512_mul_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn div(self, o: Self) -> Self {
            // SAFETY: as above.
            unsafe { Avx512(_mm512_div_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn max(self, o: Self) -> Self {
            // SAFETY: as above.
            unsafe { Avx512(_mm512_max_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn min(self, o: Self) -> Self {
            // SAFETY: as above.
            unsafe { Avx512(_mm512_min_pd(self.0, o.0)) }
        }
        #[inline(always)]
        fn abs(self) -> Self {
            // SAFETY: as above.
            unsafe { Avx512(_mm512_abs_pd(self.0)) }
        }
        #[inline(always)]
        fn select(mask: Self, a: Self, b: Self) -> Self {
            // SAFETY: as above.
            unsafe {
                let k = _mm512_cmp_pd_mask::<_CMP_NEQ_UQ>(mask.0, _mm512_setzero_pd());
                Avx512(_mm512_mask_blend_pd(k, b.0, a.0))
            }
        }
        #[inline(always)]
        fn not_greater(self, o: Self) -> u8 {
            // SAFETY: as above.
            unsafe { _mm512_cmp_pd_mask::<_CMP_NGT_UQ>(self.0, o.0) }
        }
    }
}

#[cfg(target_arch = "x86_64")]
pub use x86::{Avx2, Avx512};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn aligned_lanes_flatten_in_order() {
        let mut v = vec![Aligned::default(); 3];
        v[1][2] = 5.0;
        v[2].0[7] = 7.0;
        assert_eq!(std::mem::align_of::<Aligned>(), 64);
        assert_eq!(v.as_ptr() as usize % 64, 0);
        let f = flatten(&v);
        assert_eq!(f.len(), 24);
        assert_eq!((f[10], f[23]), (5.0, 7.0));
        flatten_mut(&mut v)[0] = 1.0;
        assert_eq!(v[0][0], 1.0);
    }

    /// Each path against the portable one, on values that include ties, signed zeros and
    /// numbers of very different size.
    #[test]
    fn every_path_matches_the_portable_one() {
        let a: Lane = [1.5, -0.0, 0.0, -3.25, 1e-300, 7.0, -1e10, 2.0 / 3.0];
        let b: Lane = [1.5, 0.0, -0.0, 2.0, -1e-300, 1.0 / 3.0, 1e-10, -5.5];
        /// # Safety
        /// The CPU must run `V`.
        unsafe fn run<V: Simd>(a: &Lane, b: &Lane) -> Vec<Lane> {
            // SAFETY: the CPU runs `V`'s instructions (this function's contract), which is all the
            // unsafe calls below require.
            unsafe {
                let (x, y) = (V::load(a), V::load(b));
                let ops = [
                    x.add(y),
                    x.sub(y),
                    x.mul(y),
                    x.div(y),
                    x.max(y),
                    x.min(y),
                    x.abs(),
                    V::splat(0.1).mul(x).add(y),
                    V::select(
                        V::load(&[0.0, 1.0, -0.0, f64::NAN, 2.0, 0.0, 1.0, 0.0]),
                        x,
                        y,
                    ),
                ];
                let mut out: Vec<Lane> = ops
                    .iter()
                    .map(|v| {
                        let mut o = [0.0; LANES];
                        v.store(&mut o);
                        o
                    })
                    .collect();
                let nan = V::load(&[f64::NAN, 0.0, 1.0, 0.0, f64::NAN, -1.0, 0.0, 0.0]);
                for m in [
                    x.not_greater(y),
                    y.not_greater(x),
                    x.not_greater(nan),
                    nan.not_greater(y),
                ] {
                    out.push(std::array::from_fn(|l| ((m >> l) & 1) as f64));
                }
                out
            }
        }
        // Bit for bit, except that NaN payloads (which the hardware and constant folding choose
        // differently, and which nothing reads) count as one value.
        let bits = |v: Vec<Lane>| -> Vec<u64> {
            v.iter()
                .flatten()
                .map(|x| if x.is_nan() { u64::MAX } else { x.to_bits() })
                .collect()
        };
        // SAFETY: the portable path runs everywhere.
        let portable = unsafe { run::<Portable>(&a, &b) };
        // `a > b` only in lanes 4, 5 and 7 (ties and signed zeros are not greater).
        let expected: Lane =
            std::array::from_fn(|l| if [4, 5, 7].contains(&l) { 0.0 } else { 1.0 });
        assert_eq!(portable[portable.len() - 4], expected);
        // Only x86-64 has other paths to compare with it.
        #[cfg_attr(not(target_arch = "x86_64"), allow(unused_variables))]
        let reference = bits(portable);
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx2") {
                #[target_feature(enable = "avx2")]
                fn avx2(a: &Lane, b: &Lane) -> Vec<Lane> {
                    // SAFETY: compiled with AVX2, called only where the CPU has it.
                    unsafe { run::<Avx2>(a, b) }
                }
                // SAFETY: the CPU has AVX2.
                assert_eq!(bits(unsafe { avx2(&a, &b) }), reference);
            }
            if std::is_x86_feature_detected!("avx512f") {
                #[target_feature(enable = "avx512f")]
                fn avx512(a: &Lane, b: &Lane) -> Vec<Lane> {
                    // SAFETY: compiled with AVX-512F, called only where the CPU has it.
                    unsafe { run::<Avx512>(a, b) }
                }
                // SAFETY: the CPU has AVX-512F.
                assert_eq!(bits(unsafe { avx512(&a, &b) }), reference);
            }
        }
    }
}

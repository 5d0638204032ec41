//! The AVX2 level: eight lanes in two 256-bit registers, with fused multiply-adds.
//!
//! Every intrinsic here needs AVX2 and FMA. A [`V2x256`] is only ever created by code
//! instantiated with `I = Avx2Fma`, which outside `simd/` happens only inside
//! [`WithIsa::with`](super::WithIsa::with) when [`super::dispatch`] hands it an [`Avx2Fma`]
//! token; the token exists only after [`Avx2Fma::try_new`] detected both features (its field
//! is private, so there is no other constructor, and this module is private, so the types
//! cannot be named elsewhere). Hence the `unsafe` blocks below: each intrinsic runs on a
//! processor that has it. Loads and stores cut the slice to `LANES` first.

use super::lanes::{Isa, LANES, Lanes, Level, WithIsa};
use std::arch::x86_64::*;
use std::ops::{Add, Mul, Neg, Sub};

/// Proof that the processor has AVX2 and FMA.
#[derive(Clone, Copy, Debug)]
pub struct Avx2Fma {
    _detected: (),
}

impl Avx2Fma {
    /// The token, if the processor has AVX2 and FMA.
    pub fn try_new() -> Option<Avx2Fma> {
        (is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")).then_some(Avx2Fma { _detected: () })
    }

    /// Runs `w` compiled for AVX2 and FMA.
    #[inline(always)]
    pub fn vectorize<W: WithIsa>(self, w: W) -> W::Output {
        // SAFETY: `self` exists, so `try_new` detected AVX2 and FMA, the features `instance` is
        // compiled for.
        unsafe { instance(self, w) }
    }
}

#[target_feature(enable = "avx2,fma")]
fn instance<W: WithIsa>(isa: Avx2Fma, w: W) -> W::Output {
    w.with(isa)
}

impl Isa for Avx2Fma {
    type V = V2x256;
    const LEVEL: Level = Level::Avx2;
}

/// Eight lanes in two AVX registers.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
pub struct V2x256([__m256d; 2]);

macro_rules! binary_256 {
    ($trait:ident, $method:ident, $f:ident) => {
        impl $trait for V2x256 {
            type Output = V2x256;
            #[inline(always)]
            fn $method(self, o: V2x256) -> V2x256 {
                // SAFETY: a `V2x256` exists only under an `Avx2Fma` token (module note).
                unsafe { V2x256([$f(self.0[0], o.0[0]), $f(self.0[1], o.0[1])]) }
            }
        }
    };
}

binary_256!(Add, add, _mm256_add_pd);
binary_256!(Sub, sub, _mm256_sub_pd);
binary_256!(Mul, mul, _mm256_mul_pd);

super::lanes::scalar_ops!(V2x256);

impl Lanes for V2x256 {
    // SAFETY: an all-zero bit pattern is 0.0 in every lane.
    const ZERO: V2x256 = unsafe { std::mem::transmute::<[f64; LANES], V2x256>([0.0; LANES]) };

    #[inline(always)]
    fn splat(v: f64) -> V2x256 {
        // SAFETY: a `V2x256` exists only under an `Avx2Fma` token (module note).
        unsafe { V2x256([_mm256_set1_pd(v), _mm256_set1_pd(v)]) }
    }

    #[inline(always)]
    fn load(s: &[f64]) -> V2x256 {
        let s = &s[..LANES];
        // SAFETY: a `V2x256` exists only under an `Avx2Fma` token (module note); the
        // slice has `LANES` entries (cut above), so every access is in bounds.
        unsafe { V2x256([_mm256_loadu_pd(s.as_ptr()), _mm256_loadu_pd(s.as_ptr().add(4))]) }
    }

    #[inline(always)]
    fn store(self, s: &mut [f64]) {
        let s = &mut s[..LANES];
        // SAFETY: a `V2x256` exists only under an `Avx2Fma` token (module note); the
        // slice has `LANES` entries (cut above), so every access is in bounds.
        unsafe {
            _mm256_storeu_pd(s.as_mut_ptr(), self.0[0]);
            _mm256_storeu_pd(s.as_mut_ptr().add(4), self.0[1]);
        }
    }

    #[inline(always)]
    fn sum(self) -> f64 {
        // SAFETY: a `V2x256` exists only under an `Avx2Fma` token (module note).
        unsafe {
            let s = _mm256_add_pd(self.0[0], self.0[1]);
            let lo = _mm256_castpd256_pd128(s);
            let hi = _mm256_extractf128_pd::<1>(s);
            let p = _mm_add_pd(lo, hi);
            _mm_cvtsd_f64(_mm_add_sd(p, _mm_unpackhi_pd(p, p)))
        }
    }

    #[inline(always)]
    fn fma(a: V2x256, b: V2x256, c: V2x256) -> V2x256 {
        // SAFETY: a `V2x256` exists only under an `Avx2Fma` token (module note).
        unsafe {
            V2x256([
                _mm256_fmadd_pd(a.0[0], b.0[0], c.0[0]),
                _mm256_fmadd_pd(a.0[1], b.0[1], c.0[1]),
            ])
        }
    }

    #[inline(always)]
    fn select_lt(self, bound: V2x256, a: V2x256, b: V2x256) -> V2x256 {
        // SAFETY: a `V2x256` exists only under an `Avx2Fma` token (module note).
        unsafe {
            let m0 = _mm256_cmp_pd::<_CMP_LT_OQ>(self.0[0], bound.0[0]);
            let m1 = _mm256_cmp_pd::<_CMP_LT_OQ>(self.0[1], bound.0[1]);
            V2x256([
                _mm256_blendv_pd(b.0[0], a.0[0], m0),
                _mm256_blendv_pd(b.0[1], a.0[1], m1),
            ])
        }
    }

    #[inline(always)]
    fn min(self, o: V2x256) -> V2x256 {
        // SAFETY: a `V2x256` exists only under an `Avx2Fma` token (module note).
        unsafe { V2x256([_mm256_min_pd(self.0[0], o.0[0]), _mm256_min_pd(self.0[1], o.0[1])]) }
    }

    #[inline(always)]
    fn max(self, o: V2x256) -> V2x256 {
        // SAFETY: a `V2x256` exists only under an `Avx2Fma` token (module note).
        unsafe { V2x256([_mm256_max_pd(self.0[0], o.0[0]), _mm256_max_pd(self.0[1], o.0[1])]) }
    }

    #[inline(always)]
    fn abs(self) -> V2x256 {
        // SAFETY: a `V2x256` exists only under an `Avx2Fma` token (module note).
        unsafe {
            let m = _mm256_set1_pd(-0.0);
            V2x256([_mm256_andnot_pd(m, self.0[0]), _mm256_andnot_pd(m, self.0[1])])
        }
    }

    #[inline(always)]
    fn sqrt(self) -> V2x256 {
        // SAFETY: a `V2x256` exists only under an `Avx2Fma` token (module note).
        unsafe { V2x256([_mm256_sqrt_pd(self.0[0]), _mm256_sqrt_pd(self.0[1])]) }
    }

    #[inline(always)]
    fn div(self, o: V2x256) -> V2x256 {
        // SAFETY: a `V2x256` exists only under an `Avx2Fma` token (module note).
        unsafe { V2x256([_mm256_div_pd(self.0[0], o.0[0]), _mm256_div_pd(self.0[1], o.0[1])]) }
    }

    #[inline(always)]
    fn pow2_of_shifted(t: V2x256) -> V2x256 {
        // SAFETY: a `V2x256` exists only under an `Avx2Fma` token (module note).
        unsafe {
            let shifter = _mm256_set1_epi64x(6_755_399_441_055_744.0f64.to_bits() as i64);
            let bias = _mm256_set1_epi64x(1022);
            let f = |v: __m256d| {
                let n = _mm256_sub_epi64(_mm256_castpd_si256(v), shifter);
                _mm256_castsi256_pd(_mm256_slli_epi64::<52>(_mm256_add_epi64(n, bias)))
            };
            V2x256([f(t.0[0]), f(t.0[1])])
        }
    }
}

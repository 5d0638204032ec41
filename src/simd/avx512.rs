//! The AVX-512 level: eight lanes in one 512-bit register.
//!
//! Every intrinsic here needs AVX-512F (and DQ for the integer and mask forms used). A [`V512`]
//! is only ever created by code instantiated with `I = Avx512`, which outside `simd/` happens
//! only inside [`WithIsa::with`](super::WithIsa::with) when [`super::dispatch`] hands it an
//! [`Avx512`] token; the token exists only after [`Avx512::try_new`] detected every feature the
//! level is compiled for (its field is private, so there is no other constructor, and this
//! module is private, so the types cannot be named elsewhere). Hence the `unsafe` blocks
//! below: each intrinsic runs on a processor that has it. Loads and stores cut the slice to
//! `LANES` first.

use super::lanes::{Isa, LANES, Lanes, Level, WithIsa};
use std::arch::x86_64::*;
use std::ops::{Add, Mul, Neg, Sub};

/// Proof that the processor has AVX-512F, DQ and VL, AVX2 and FMA.
#[derive(Clone, Copy, Debug)]
pub struct Avx512 {
    _detected: (),
}

impl Avx512 {
    /// The token, if the processor has every feature the AVX-512 level is compiled for.
    pub fn try_new() -> Option<Avx512> {
        let all = is_x86_feature_detected!("avx512f")
            && is_x86_feature_detected!("avx512dq")
            && is_x86_feature_detected!("avx512vl")
            && is_x86_feature_detected!("avx2")
            && is_x86_feature_detected!("fma");
        all.then_some(Avx512 { _detected: () })
    }

    /// Runs `w` compiled for AVX-512.
    #[inline(always)]
    pub fn vectorize<W: WithIsa>(self, w: W) -> W::Output {
        // SAFETY: `self` exists, so `try_new` detected every feature `instance` is compiled for.
        unsafe { instance(self, w) }
    }
}

#[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2,fma")]
fn instance<W: WithIsa>(isa: Avx512, w: W) -> W::Output {
    w.with(isa)
}

impl Isa for Avx512 {
    type V = V512;
    const LEVEL: Level = Level::Avx512;
}

/// Eight lanes in one AVX-512 register.
#[derive(Clone, Copy, Debug)]
#[repr(transparent)]
pub struct V512(__m512d);

macro_rules! binary_512 {
    ($trait:ident, $method:ident, $f:ident) => {
        impl $trait for V512 {
            type Output = V512;
            #[inline(always)]
            fn $method(self, o: V512) -> V512 {
                // SAFETY: a `V512` exists only under an `Avx512` token (module note).
                unsafe { V512($f(self.0, o.0)) }
            }
        }
    };
}

binary_512!(Add, add, _mm512_add_pd);
binary_512!(Sub, sub, _mm512_sub_pd);
binary_512!(Mul, mul, _mm512_mul_pd);

super::lanes::scalar_ops!(V512);

impl Lanes for V512 {
    // SAFETY: an all-zero bit pattern is 0.0 in every lane.
    const ZERO: V512 = unsafe { std::mem::transmute::<[f64; LANES], V512>([0.0; LANES]) };

    #[inline(always)]
    fn splat(v: f64) -> V512 {
        // SAFETY: a `V512` exists only under an `Avx512` token (module note).
        unsafe { V512(_mm512_set1_pd(v)) }
    }

    #[inline(always)]
    fn load(s: &[f64]) -> V512 {
        let s = &s[..LANES];
        // SAFETY: a `V512` exists only under an `Avx512` token (module note); the
        // slice has `LANES` entries (cut above), so every access is in bounds.
        unsafe { V512(_mm512_loadu_pd(s.as_ptr())) }
    }

    #[inline(always)]
    fn store(self, s: &mut [f64]) {
        let s = &mut s[..LANES];
        // SAFETY: a `V512` exists only under an `Avx512` token (module note); the
        // slice has `LANES` entries (cut above), so every access is in bounds.
        unsafe { _mm512_storeu_pd(s.as_mut_ptr(), self.0) }
    }

    #[inline(always)]
    fn sum(self) -> f64 {
        // SAFETY: a `V512` exists only under an `Avx512` token (module note).
        unsafe { _mm512_reduce_add_pd(self.0) }
    }

    #[inline(always)]
    fn fma(a: V512, b: V512, c: V512) -> V512 {
        // SAFETY: a `V512` exists only under an `Avx512` token (module note).
        unsafe { V512(_mm512_fmadd_pd(a.0, b.0, c.0)) }
    }

    #[inline(always)]
    fn select_lt(self, bound: V512, a: V512, b: V512) -> V512 {
        // SAFETY: a `V512` exists only under an `Avx512` token (module note).
        unsafe {
            let m = _mm512_cmp_pd_mask::<_CMP_LT_OQ>(self.0, bound.0);
            V512(_mm512_mask_blend_pd(m, b.0, a.0))
        }
    }

    #[inline(always)]
    fn min(self, o: V512) -> V512 {
        // SAFETY: a `V512` exists only under an `Avx512` token (module note).
        unsafe { V512(_mm512_min_pd(self.0, o.0)) }
    }

    #[inline(always)]
    fn max(self, o: V512) -> V512 {
        // SAFETY: a `V512` exists only under an `Avx512` token (module note).
        unsafe { V512(_mm512_max_pd(self.0, o.0)) }
    }

    #[inline(always)]
    fn abs(self) -> V512 {
        // SAFETY: a `V512` exists only under an `Avx512` token (module note).
        unsafe { V512(_mm512_abs_pd(self.0)) }
    }

    #[inline(always)]
    fn sqrt(self) -> V512 {
        // SAFETY: a `V512` exists only under an `Avx512` token (module note).
        unsafe { V512(_mm512_sqrt_pd(self.0)) }
    }

    #[inline(always)]
    fn div(self, o: V512) -> V512 {
        // SAFETY: a `V512` exists only under an `Avx512` token (module note).
        unsafe { V512(_mm512_div_pd(self.0, o.0)) }
    }

    #[inline(always)]
    fn lt_mask(self, bound: V512) -> u8 {
        // SAFETY: a `V512` exists only under an `Avx512` token (module note).
        unsafe { _mm512_cmp_pd_mask::<_CMP_LT_OQ>(self.0, bound.0) }
    }

    #[inline(always)]
    fn compress_store(self, mask: u8, dst: &mut [f64]) -> usize {
        let dst = &mut dst[..LANES];
        // The register form of compress and a full store: the memory form is microcoded.
        // SAFETY: a `V512` exists only under an `Avx512` token (module note); the
        // slice has `LANES` entries (cut above), so every access is in bounds.
        unsafe { _mm512_storeu_pd(dst.as_mut_ptr(), _mm512_maskz_compress_pd(mask, self.0)) };
        mask.count_ones() as usize
    }

    #[inline(always)]
    fn pow2_of_shifted(t: V512) -> V512 {
        // SAFETY: a `V512` exists only under an `Avx512` token (module note).
        unsafe {
            let shifter = _mm512_set1_epi64(6_755_399_441_055_744.0f64.to_bits() as i64);
            let n = _mm512_sub_epi64(_mm512_castpd_si512(t.0), shifter);
            let e = _mm512_add_epi64(n, _mm512_set1_epi64(1022));
            V512(_mm512_castsi512_pd(_mm512_slli_epi64::<52>(e)))
        }
    }
}

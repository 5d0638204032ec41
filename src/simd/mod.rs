//! Eight `f64` lanes per operation for the generated kernels, in the processor's own vector
//! registers.
//!
//! The generated loops process [`LANES`] neighbours at a time through the [`Lanes`] trait. Each
//! instruction-set level ([`Isa`]) has its own type: one AVX-512 register, two AVX2 registers,
//! or a plain array for any other target. Explicit vector types matter: with plain `[f64; 8]`
//! arrays the compiler splits the accumulators into scalars and reassembles them badly (measured
//! 7× slower for the moment loop). Sums over neighbours stay lane-wise until [`Lanes::sum`],
//! which is why the loop vectorises at all (a scalar floating-point reduction cannot be
//! reordered by the compiler).

// Lane loops index several arrays in step on purpose: that is the shape the vectoriser maps onto
// one instruction per operation.
#![allow(clippy::needless_range_loop)]

use std::ops::{Add, Mul, Neg, Sub};

/// Neighbours processed per step of the generated loops.
pub const LANES: usize = 8;

/// [`LANES`] values, one per neighbour, with the operations the kernels need.
pub trait Lanes:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Mul<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Neg<Output = Self>
{
    const ZERO: Self;
    fn splat(v: f64) -> Self;
    /// The first [`LANES`] values of `s`.
    fn load(s: &[f64]) -> Self;
    fn store(self, s: &mut [f64]);
    /// Through [`Lanes::load`] unless a type holds its lanes as an array anyway.
    #[inline(always)]
    fn from_array(a: [f64; LANES]) -> Self {
        Self::load(&a)
    }
    #[inline(always)]
    fn to_array(self) -> [f64; LANES] {
        let mut a = [0.0; LANES];
        self.store(&mut a);
        a
    }
    /// Sum of the lanes.
    fn sum(self) -> f64;
    /// `a · b + c`, fused where the instruction set has it.
    fn fma(a: Self, b: Self, c: Self) -> Self;
    /// `a` in the lanes where `self < bound`, `b` elsewhere.
    fn select_lt(self, bound: Self, a: Self, b: Self) -> Self;
    fn min(self, o: Self) -> Self;
    fn max(self, o: Self) -> Self;
    fn abs(self) -> Self;
    fn sqrt(self) -> Self;
    fn div(self, o: Self) -> Self;
    /// `2^{n−1}` from `t = x log₂e + 1.5·2^52`, whose low mantissa bits hold `n` (see
    /// [`Lanes::exp`]).
    fn pow2_of_shifted(t: Self) -> Self;

    /// `a` in the lanes where `lo ≤ self < hi`, `b` elsewhere.
    #[inline(always)]
    fn select_in(self, lo: f64, hi: f64, a: Self, b: Self) -> Self {
        let below = self.select_lt(Self::splat(lo), Self::splat(1.0), Self::ZERO);
        // Lanes under `hi` and not under `lo` keep `a`.
        let inside = self.select_lt(Self::splat(hi), Self::splat(1.0) - below, Self::ZERO);
        inside.select_lt(Self::splat(0.5), b, a)
    }

    /// `1 / max(self, floor)`.
    #[inline(always)]
    fn recip_at_least(self, floor: f64) -> Self {
        Self::splat(1.0).div(self.max(Self::splat(floor)))
    }

    /// `max(self, |o|)` lane by lane (for finite values).
    #[inline(always)]
    fn max_abs(self, o: Self) -> Self {
        self.max(o.abs())
    }

    /// Bit `l` set where lane `l` of `self` is below lane `l` of `bound` (false for NaN).
    #[inline(always)]
    fn lt_mask(self, bound: Self) -> u8 {
        let (a, b) = (self.to_array(), bound.to_array());
        (0..LANES).fold(0, |m, l| m | (u8::from(a[l] < b[l]) << l))
    }

    /// Writes the lanes whose bit is set in `mask`, in lane order, to `dst[0..]` and returns
    /// how many; `dst[..LANES]` may be overwritten beyond them (so it must hold [`LANES`]).
    #[inline(always)]
    fn compress_store(self, mask: u8, dst: &mut [f64]) -> usize {
        let dst = &mut dst[..LANES];
        let a = self.to_array();
        let mut k = 0;
        for (l, &v) in a.iter().enumerate() {
            dst[k] = v;
            k += usize::from(mask >> l & 1 == 1);
        }
        k
    }

    /// `exp(x)` lane by lane, accurate to about 1 ulp, without branches: `x = n ln 2 + r` with
    /// `|r| ≤ ln 2 / 2` (Cody–Waite split of `ln 2`), `exp(r)` by its Taylor series to degree 13
    /// (truncation `< r^14/14! < 2e-17`) evaluated by Estrin's scheme (four dependent steps
    /// instead of thirteen), times `2^n` built from its bits (as `2 · 2^{n−1}`, so that `n = 1024`
    /// near the top of the range still has a factor). Arguments are clamped to `[−708, 709]`
    /// (the kernels only need `[−9, 0]`).
    #[inline(always)]
    fn exp(self) -> Self {
        const LOG2E: f64 = std::f64::consts::LOG2_E;
        const LN2_HI: f64 = 6.931_471_803_691_238e-1;
        const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
        const SHIFTER: f64 = 6_755_399_441_055_744.0;
        // 1/i! for i = 0..=13.
        const C: [f64; 14] = [
            1.0,
            1.0,
            0.5,
            1.0 / 6.0,
            1.0 / 24.0,
            1.0 / 120.0,
            1.0 / 720.0,
            1.0 / 5_040.0,
            1.0 / 40_320.0,
            1.0 / 362_880.0,
            1.0 / 3_628_800.0,
            1.0 / 39_916_800.0,
            1.0 / 479_001_600.0,
            1.0 / 6_227_020_800.0,
        ];
        let x = self.max(Self::splat(-708.0)).min(Self::splat(709.0));
        let t = Self::fma(x, Self::splat(LOG2E), Self::splat(SHIFTER));
        let n = t - SHIFTER;
        let r = Self::fma(n, Self::splat(-LN2_LO), Self::fma(n, Self::splat(-LN2_HI), x));
        let c = |i: usize| Self::splat(C[i]);
        let r2 = r * r;
        let r4 = r2 * r2;
        let r8 = r4 * r4;
        let q0 = Self::fma(c(1), r, c(0));
        let q1 = Self::fma(c(3), r, c(2));
        let q2 = Self::fma(c(5), r, c(4));
        let q3 = Self::fma(c(7), r, c(6));
        let q4 = Self::fma(c(9), r, c(8));
        let q5 = Self::fma(c(11), r, c(10));
        let q6 = Self::fma(c(13), r, c(12));
        let s0 = Self::fma(q1, r2, q0);
        let s1 = Self::fma(q3, r2, q2);
        let s2 = Self::fma(q5, r2, q4);
        let t0 = Self::fma(s1, r4, s0);
        let t1 = Self::fma(q6, r4, s2);
        let p = Self::fma(t1, r8, t0);
        p * Self::pow2_of_shifted(t) * 2.0
    }
}

/// The bit pattern of `2^{n−1}` from `t = n + 1.5·2^52` (exponent field `n − 1 + 1023`).
#[inline(always)]
fn pow2_bits(t: f64) -> u64 {
    const SHIFTER: f64 = 6_755_399_441_055_744.0;
    t.to_bits().wrapping_sub(SHIFTER.to_bits()).wrapping_add(1022) << 52
}

/// An instruction-set level: which lane type the generated code runs on.
pub trait Isa {
    type V: Lanes;

    /// `a · b + c` (for the generated code's brevity).
    #[inline(always)]
    fn fma(a: Self::V, b: Self::V, c: Self::V) -> Self::V {
        Self::V::fma(a, b, c)
    }
}

/// Any target: plain arrays, two roundings for `a · b + c`.
pub struct Baseline;

impl Isa for Baseline {
    type V = V;
}

/// Eight lanes as a plain array, for any target (and for scalar uses of the lane code).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub struct V(pub [f64; LANES]);

macro_rules! portable_op {
    ($trait:ident, $method:ident, $op:tt) => {
        impl $trait for V {
            type Output = V;
            #[inline(always)]
            fn $method(self, o: V) -> V {
                let mut out = [0.0; LANES];
                for i in 0..LANES {
                    out[i] = self.0[i] $op o.0[i];
                }
                V(out)
            }
        }
    };
}

portable_op!(Add, add, +);
portable_op!(Sub, sub, -);
portable_op!(Mul, mul, *);

impl Mul<f64> for V {
    type Output = V;
    #[inline(always)]
    fn mul(self, o: f64) -> V {
        self * V::splat(o)
    }
}

impl Sub<f64> for V {
    type Output = V;
    #[inline(always)]
    fn sub(self, o: f64) -> V {
        self - V::splat(o)
    }
}

impl Neg for V {
    type Output = V;
    #[inline(always)]
    fn neg(self) -> V {
        let mut out = [0.0; LANES];
        for i in 0..LANES {
            out[i] = -self.0[i];
        }
        V(out)
    }
}

impl V {
    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> V {
        let mut out = [0.0; LANES];
        for i in 0..LANES {
            out[i] = f(self.0[i]);
        }
        V(out)
    }

    #[inline(always)]
    fn zip(self, o: V, f: impl Fn(f64, f64) -> f64) -> V {
        let mut out = [0.0; LANES];
        for i in 0..LANES {
            out[i] = f(self.0[i], o.0[i]);
        }
        V(out)
    }
}

impl Lanes for V {
    const ZERO: V = V([0.0; LANES]);

    #[inline(always)]
    fn splat(v: f64) -> V {
        V([v; LANES])
    }

    #[inline(always)]
    fn load(s: &[f64]) -> V {
        let mut out = [0.0; LANES];
        out.copy_from_slice(&s[..LANES]);
        V(out)
    }

    #[inline(always)]
    fn store(self, s: &mut [f64]) {
        s[..LANES].copy_from_slice(&self.0);
    }

    #[inline(always)]
    fn from_array(a: [f64; LANES]) -> V {
        V(a)
    }

    #[inline(always)]
    fn to_array(self) -> [f64; LANES] {
        self.0
    }

    /// Pairwise, as accurate as a sequential sum and shorter.
    #[inline(always)]
    fn sum(self) -> f64 {
        let v = self.0;
        ((v[0] + v[4]) + (v[2] + v[6])) + ((v[1] + v[5]) + (v[3] + v[7]))
    }

    #[inline(always)]
    fn fma(a: V, b: V, c: V) -> V {
        a * b + c
    }

    #[inline(always)]
    fn select_lt(self, bound: V, a: V, b: V) -> V {
        let mut out = [0.0; LANES];
        for i in 0..LANES {
            out[i] = if self.0[i] < bound.0[i] { a.0[i] } else { b.0[i] };
        }
        V(out)
    }

    #[inline(always)]
    fn min(self, o: V) -> V {
        self.zip(o, |a, b| if a < b { a } else { b })
    }

    #[inline(always)]
    fn max(self, o: V) -> V {
        self.zip(o, |a, b| if a > b { a } else { b })
    }

    #[inline(always)]
    fn abs(self) -> V {
        self.map(f64::abs)
    }

    #[inline(always)]
    fn sqrt(self) -> V {
        self.map(f64::sqrt)
    }

    #[inline(always)]
    fn div(self, o: V) -> V {
        self.zip(o, |a, b| a / b)
    }

    #[inline(always)]
    fn pow2_of_shifted(t: V) -> V {
        t.map(|v| f64::from_bits(pow2_bits(v)))
    }
}

#[cfg(target_arch = "x86_64")]
pub use x86::{Avx2, Avx512};

/// The x86-64 vector types. Their methods call intrinsics that need AVX2/FMA or AVX-512; they
/// are only ever used by code compiled for those features and reached after the processor was
/// checked to have them (`fast::level`).
#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{Isa, LANES, Lanes};
    use std::arch::x86_64::*;
    use std::ops::{Add, Mul, Neg, Sub};

    /// AVX2 with fused multiply-add: eight lanes in two 256-bit registers.
    pub struct Avx2;

    /// AVX-512: eight lanes in one 512-bit register.
    pub struct Avx512;

    impl Isa for Avx2 {
        type V = V2x256;
    }

    impl Isa for Avx512 {
        type V = V512;
    }

    /// Eight lanes in two AVX registers.
    #[derive(Clone, Copy, Debug)]
    #[repr(C, align(64))]
    pub struct V2x256([__m256d; 2]);

    /// Eight lanes in one AVX-512 register.
    #[derive(Clone, Copy, Debug)]
    #[repr(transparent)]
    pub struct V512(__m512d);

    // SAFETY (every `unsafe` block below): the intrinsics need AVX2 + FMA (`V2x256`) or AVX-512F/DQ
    // (`V512`); these types are only constructed inside functions compiled with those target
    // features, which run only after `fast::level` detected them. Loads and stores check the
    // slice length first.

    macro_rules! binary_256 {
        ($trait:ident, $method:ident, $f:ident) => {
            impl $trait for V2x256 {
                type Output = V2x256;
                #[inline(always)]
                fn $method(self, o: V2x256) -> V2x256 {
                    // SAFETY: reached only after `fast::level` detected the features (module note).
                    unsafe { V2x256([$f(self.0[0], o.0[0]), $f(self.0[1], o.0[1])]) }
                }
            }
        };
    }

    macro_rules! binary_512 {
        ($trait:ident, $method:ident, $f:ident) => {
            impl $trait for V512 {
                type Output = V512;
                #[inline(always)]
                fn $method(self, o: V512) -> V512 {
                    // SAFETY: reached only after `fast::level` detected the features (module note).
                    unsafe { V512($f(self.0, o.0)) }
                }
            }
        };
    }

    binary_256!(Add, add, _mm256_add_pd);
    binary_256!(Sub, sub, _mm256_sub_pd);
    binary_256!(Mul, mul, _mm256_mul_pd);
    binary_512!(Add, add, _mm512_add_pd);
    binary_512!(Sub, sub, _mm512_sub_pd);
    binary_512!(Mul, mul, _mm512_mul_pd);

    macro_rules! scalar_ops {
        ($t:ty) => {
            impl Mul<f64> for $t {
                type Output = $t;
                #[inline(always)]
                fn mul(self, o: f64) -> $t {
                    self * <$t>::splat(o)
                }
            }
            impl Sub<f64> for $t {
                type Output = $t;
                #[inline(always)]
                fn sub(self, o: f64) -> $t {
                    self - <$t>::splat(o)
                }
            }
            impl Neg for $t {
                type Output = $t;
                #[inline(always)]
                fn neg(self) -> $t {
                    <$t>::ZERO - self
                }
            }
        };
    }

    scalar_ops!(V2x256);
    scalar_ops!(V512);

    impl Lanes for V2x256 {
        // SAFETY: an all-zero bit pattern is 0.0 in every lane.
        const ZERO: V2x256 = unsafe { std::mem::transmute::<[f64; LANES], V2x256>([0.0; LANES]) };

        #[inline(always)]
        fn splat(v: f64) -> V2x256 {
            // SAFETY: reached only after `fast::level` detected the features (module note).
            unsafe { V2x256([_mm256_set1_pd(v), _mm256_set1_pd(v)]) }
        }

        #[inline(always)]
        fn load(s: &[f64]) -> V2x256 {
            let s = &s[..LANES];
            // SAFETY: reached only after `fast::level` detected the features (module note); the
            // slice has `LANES` entries (cut above), so every access is in bounds.
            unsafe { V2x256([_mm256_loadu_pd(s.as_ptr()), _mm256_loadu_pd(s.as_ptr().add(4))]) }
        }

        #[inline(always)]
        fn store(self, s: &mut [f64]) {
            let s = &mut s[..LANES];
            // SAFETY: reached only after `fast::level` detected the features (module note); the
            // slice has `LANES` entries (cut above), so every access is in bounds.
            unsafe {
                _mm256_storeu_pd(s.as_mut_ptr(), self.0[0]);
                _mm256_storeu_pd(s.as_mut_ptr().add(4), self.0[1]);
            }
        }

        #[inline(always)]
        fn sum(self) -> f64 {
            // SAFETY: reached only after `fast::level` detected the features (module note).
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
            // SAFETY: reached only after `fast::level` detected the features (module note).
            unsafe {
                V2x256([
                    _mm256_fmadd_pd(a.0[0], b.0[0], c.0[0]),
                    _mm256_fmadd_pd(a.0[1], b.0[1], c.0[1]),
                ])
            }
        }

        #[inline(always)]
        fn select_lt(self, bound: V2x256, a: V2x256, b: V2x256) -> V2x256 {
            // SAFETY: reached only after `fast::level` detected the features (module note).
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
            // SAFETY: reached only after `fast::level` detected the features (module note).
            unsafe { V2x256([_mm256_min_pd(self.0[0], o.0[0]), _mm256_min_pd(self.0[1], o.0[1])]) }
        }

        #[inline(always)]
        fn max(self, o: V2x256) -> V2x256 {
            // SAFETY: reached only after `fast::level` detected the features (module note).
            unsafe { V2x256([_mm256_max_pd(self.0[0], o.0[0]), _mm256_max_pd(self.0[1], o.0[1])]) }
        }

        #[inline(always)]
        fn abs(self) -> V2x256 {
            // SAFETY: reached only after `fast::level` detected the features (module note).
            unsafe {
                let m = _mm256_set1_pd(-0.0);
                V2x256([_mm256_andnot_pd(m, self.0[0]), _mm256_andnot_pd(m, self.0[1])])
            }
        }

        #[inline(always)]
        fn sqrt(self) -> V2x256 {
            // SAFETY: reached only after `fast::level` detected the features (module note).
            unsafe { V2x256([_mm256_sqrt_pd(self.0[0]), _mm256_sqrt_pd(self.0[1])]) }
        }

        #[inline(always)]
        fn div(self, o: V2x256) -> V2x256 {
            // SAFETY: reached only after `fast::level` detected the features (module note).
            unsafe { V2x256([_mm256_div_pd(self.0[0], o.0[0]), _mm256_div_pd(self.0[1], o.0[1])]) }
        }

        #[inline(always)]
        fn pow2_of_shifted(t: V2x256) -> V2x256 {
            // SAFETY: reached only after `fast::level` detected the features (module note).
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

    impl Lanes for V512 {
        // SAFETY: an all-zero bit pattern is 0.0 in every lane.
        const ZERO: V512 = unsafe { std::mem::transmute::<[f64; LANES], V512>([0.0; LANES]) };

        #[inline(always)]
        fn splat(v: f64) -> V512 {
            // SAFETY: reached only after `fast::level` detected the features (module note).
            unsafe { V512(_mm512_set1_pd(v)) }
        }

        #[inline(always)]
        fn load(s: &[f64]) -> V512 {
            let s = &s[..LANES];
            // SAFETY: reached only after `fast::level` detected the features (module note); the
            // slice has `LANES` entries (cut above), so every access is in bounds.
            unsafe { V512(_mm512_loadu_pd(s.as_ptr())) }
        }

        #[inline(always)]
        fn store(self, s: &mut [f64]) {
            let s = &mut s[..LANES];
            // SAFETY: reached only after `fast::level` detected the features (module note); the
            // slice has `LANES` entries (cut above), so every access is in bounds.
            unsafe { _mm512_storeu_pd(s.as_mut_ptr(), self.0) }
        }

        #[inline(always)]
        fn sum(self) -> f64 {
            // SAFETY: reached only after `fast::level` detected the features (module note).
            unsafe { _mm512_reduce_add_pd(self.0) }
        }

        #[inline(always)]
        fn fma(a: V512, b: V512, c: V512) -> V512 {
            // SAFETY: reached only after `fast::level` detected the features (module note).
            unsafe { V512(_mm512_fmadd_pd(a.0, b.0, c.0)) }
        }

        #[inline(always)]
        fn select_lt(self, bound: V512, a: V512, b: V512) -> V512 {
            // SAFETY: reached only after `fast::level` detected the features (module note).
            unsafe {
                let m = _mm512_cmp_pd_mask::<_CMP_LT_OQ>(self.0, bound.0);
                V512(_mm512_mask_blend_pd(m, b.0, a.0))
            }
        }

        #[inline(always)]
        fn min(self, o: V512) -> V512 {
            // SAFETY: reached only after `fast::level` detected the features (module note).
            unsafe { V512(_mm512_min_pd(self.0, o.0)) }
        }

        #[inline(always)]
        fn max(self, o: V512) -> V512 {
            // SAFETY: reached only after `fast::level` detected the features (module note).
            unsafe { V512(_mm512_max_pd(self.0, o.0)) }
        }

        #[inline(always)]
        fn abs(self) -> V512 {
            // SAFETY: reached only after `fast::level` detected the features (module note).
            unsafe { V512(_mm512_abs_pd(self.0)) }
        }

        #[inline(always)]
        fn sqrt(self) -> V512 {
            // SAFETY: reached only after `fast::level` detected the features (module note).
            unsafe { V512(_mm512_sqrt_pd(self.0)) }
        }

        #[inline(always)]
        fn div(self, o: V512) -> V512 {
            // SAFETY: reached only after `fast::level` detected the features (module note).
            unsafe { V512(_mm512_div_pd(self.0, o.0)) }
        }

        #[inline(always)]
        fn lt_mask(self, bound: V512) -> u8 {
            // SAFETY: reached only after `fast::level` detected the features (module note).
            unsafe { _mm512_cmp_pd_mask::<_CMP_LT_OQ>(self.0, bound.0) }
        }

        #[inline(always)]
        fn compress_store(self, mask: u8, dst: &mut [f64]) -> usize {
            let dst = &mut dst[..LANES];
            // The register form of compress and a full store: the memory form is microcoded.
            // SAFETY: reached only after `fast::level` detected the features (module note); the
            // slice has `LANES` entries (cut above), so every access is in bounds.
            unsafe { _mm512_storeu_pd(dst.as_mut_ptr(), _mm512_maskz_compress_pd(mask, self.0)) };
            mask.count_ones() as usize
        }

        #[inline(always)]
        fn pow2_of_shifted(t: V512) -> V512 {
            // SAFETY: reached only after `fast::level` detected the features (module note).
            unsafe {
                let shifter = _mm512_set1_epi64(6_755_399_441_055_744.0f64.to_bits() as i64);
                let n = _mm512_sub_epi64(_mm512_castpd_si512(t.0), shifter);
                let e = _mm512_add_epi64(n, _mm512_set1_epi64(1022));
                V512(_mm512_castsi512_pd(_mm512_slli_epi64::<52>(e)))
            }
        }
    }

    #[cfg(test)]
    mod tests {
        use super::*;

        #[test]
        fn vector_types_agree_with_the_portable_one() {
            let a: [f64; LANES] = [-8.9, -3.2, -0.7, 0.0, 0.3, 1.9, 4.2, 12.5];
            let b: [f64; LANES] = [0.5, -1.5, 2.0, -0.25, 3.0, 1.0, -4.0, 0.125];
            let p = super::super::V(a);
            let q = super::super::V(b);
            let want = [
                (p * q + p).to_array(),
                p.select_lt(q, p, q).to_array(),
                p.abs().sqrt().to_array(),
                (p - 1.0).exp().to_array(),
                [p.sum(); LANES],
                compressed(p, q),
            ];
            if is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma") {
                // SAFETY: features checked just above.
                let got = unsafe { avx2_ops(a, b) };
                compare(&got, &want);
            }
            if is_x86_feature_detected!("avx512f") && is_x86_feature_detected!("avx512dq") {
                // SAFETY: features checked just above.
                let got = unsafe { avx512_ops(a, b) };
                compare(&got, &want);
            }
        }

        fn compare(got: &[[f64; LANES]; 6], want: &[[f64; LANES]; 6]) {
            for (g, w) in got.iter().zip(want) {
                for (x, y) in g.iter().zip(w) {
                    assert!((x - y).abs() <= 4.0 * f64::EPSILON * y.abs().max(1.0), "{g:?} vs {w:?}");
                }
            }
        }

        #[target_feature(enable = "avx2,fma")]
        fn avx2_ops(a: [f64; LANES], b: [f64; LANES]) -> [[f64; LANES]; 6] {
            ops::<V2x256>(a, b)
        }

        #[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2,fma")]
        fn avx512_ops(a: [f64; LANES], b: [f64; LANES]) -> [[f64; LANES]; 6] {
            ops::<V512>(a, b)
        }

        #[inline(always)]
        fn ops<L: Lanes>(a: [f64; LANES], b: [f64; LANES]) -> [[f64; LANES]; 6] {
            let (p, q) = (L::from_array(a), L::from_array(b));
            [
                L::fma(p, q, p).to_array(),
                p.select_lt(q, p, q).to_array(),
                p.abs().sqrt().to_array(),
                (p - 1.0).exp().to_array(),
                [p.sum(); LANES],
                compressed(p, q),
            ]
        }

        /// The lanes of `p` below `q`, compressed, then their count in every remaining lane.
        #[inline(always)]
        fn compressed<L: Lanes>(p: L, q: L) -> [f64; LANES] {
            let mut d = [0.0; LANES];
            let k = p.compress_store(p.lt_mask(q), &mut d);
            d[k..].fill(k as f64);
            d
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compress_keeps_the_marked_lanes_in_order() {
        let a = V(std::array::from_fn(|i| 10.0 + i as f64));
        let bound = V([11.0, 0.0, 13.0, f64::NAN, 100.0, 0.0, 0.0, 18.0]);
        let mask = a.lt_mask(bound);
        assert_eq!(
            mask, 0b1001_0101,
            "10 < 11, 12 < 13, 14 < 100, 17 < 18; NaN compares false"
        );
        let mut dst = [-1.0; LANES + 2];
        assert_eq!(a.compress_store(mask, &mut dst), 4);
        assert_eq!(&dst[..4], &[10.0, 12.0, 14.0, 17.0]);
        assert_eq!(dst[LANES..], [-1.0, -1.0], "nothing written past LANES");
        assert_eq!(a.compress_store(0, &mut dst), 0);
        assert_eq!(a.compress_store(u8::MAX, &mut dst), LANES);
        assert_eq!(&dst[..LANES], &a.0);
    }

    #[test]
    fn arithmetic_is_lanewise() {
        let a = V(std::array::from_fn(|i| i as f64));
        let b = V::splat(2.0);
        assert_eq!((a * b + a - b).0[3], 3.0 * 2.0 + 3.0 - 2.0);
        assert_eq!((a * 0.5).0[4], 2.0);
        assert_eq!(a.sum(), 28.0);
        assert_eq!((-a).0[1], -1.0);
        assert_eq!(
            a.select_in(2.0, 5.0, V::splat(1.0), V::ZERO).0,
            [0.0, 0.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0]
        );
    }

    #[test]
    fn exp_matches_the_standard_library_to_two_ulps() {
        let mut worst = 0.0f64;
        for i in 0..=200_000 {
            let x = -708.0 + 1417.0 * (i as f64 / 200_000.0);
            let got = V::splat(x).exp().0[0];
            let want = x.exp();
            worst = worst.max(((got - want) / want).abs() / f64::EPSILON);
        }
        assert!(worst <= 2.0, "worst relative error {worst} ulp");
        assert_eq!(V::splat(0.0).exp().0[0], 1.0);
        let clamped = V::splat(-800.0).exp().0[0];
        assert!(
            (clamped / (-708.0f64).exp() - 1.0).abs() < 4.0 * f64::EPSILON,
            "{clamped}"
        );
    }
}

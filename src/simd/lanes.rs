//! What every instruction-set level shares: the [`Lanes`] operations the generated kernels use,
//! the [`Isa`] trait a level token implements, the [`Level`] names, and [`WithIsa`], the code that
//! runs at one level. Below the level files (`avx512.rs`, `avx2.rs`, `portable.rs`) and the
//! dispatch in `mod.rs`, which import it; it imports neither.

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
pub(super) fn pow2_bits(t: f64) -> u64 {
    const SHIFTER: f64 = 6_755_399_441_055_744.0;
    t.to_bits().wrapping_sub(SHIFTER.to_bits()).wrapping_add(1022) << 52
}

/// An instruction-set level: which lane type the generated code runs on. Implemented by the
/// level tokens.
pub trait Isa: Copy + 'static {
    type V: Lanes;
    /// Which level this is (its name is what [`available`], [`active`] and `KSPH_ISA` use).
    const LEVEL: Level;

    /// `a · b + c` (for the generated code's brevity).
    #[inline(always)]
    fn fma(a: Self::V, b: Self::V, c: Self::V) -> Self::V {
        Self::V::fma(a, b, c)
    }
}

/// The instruction-set levels, lowest first.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Level {
    Portable,
    Avx2,
    Avx512,
}

impl Level {
    /// Every level, best first.
    pub(super) const ALL: [Level; 3] = [Level::Avx512, Level::Avx2, Level::Portable];

    /// The name used by `KSPH_ISA`, [`available`] and [`active`].
    pub const fn name(self) -> &'static str {
        match self {
            Level::Portable => "portable",
            Level::Avx2 => "avx2",
            Level::Avx512 => "avx512",
        }
    }

    pub(super) fn parse(s: &str) -> Option<Level> {
        Level::ALL.into_iter().find(|l| l.name() == s.trim())
    }
}

/// Which levels a kernel has instances for; [`dispatch`] runs the best of them not above the
/// active level (portable is always among them).
#[derive(Clone, Copy, Debug)]
pub struct Levels {
    pub(super) avx512: bool,
    pub(super) avx2: bool,
}

impl Levels {
    /// Every level: the generated kernels.
    pub const ALL: Levels = Levels {
        avx512: true,
        avx2: true,
    };
    /// AVX-512 where active, else portable (kernels whose AVX2 build was not worth having).
    pub const AVX512_OR_PORTABLE: Levels = Levels {
        avx512: true,
        avx2: false,
    };
    /// AVX2 and FMA at AVX2 or above, else portable (kernels measured no faster with AVX-512).
    pub const AVX2_OR_PORTABLE: Levels = Levels {
        avx512: false,
        avx2: true,
    };
}

/// Code that runs at one instruction-set level (pulp's `WithSimd`): `with` is instantiated once
/// per level in [`Levels`] and inlined into that level's `#[target_feature]` function.
pub trait WithIsa {
    type Output;
    /// The levels to build instances for.
    const LEVELS: Levels = Levels::ALL;
    /// Runs at the level of `isa` (a token: its existence proves the processor has the level).
    fn with<S: Isa>(self, isa: S) -> Self::Output;
}

/// `* f64`, `- f64` and negation through the lane operations, for the x86 lane types.
#[cfg(target_arch = "x86_64")]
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

#[cfg(target_arch = "x86_64")]
pub(super) use scalar_ops;

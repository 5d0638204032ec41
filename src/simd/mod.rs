//! Eight `f64` lanes per operation for the generated kernels, in the processor's own vector
//! registers, and the one place that decides which instruction set runs.
//!
//! The generated loops process [`LANES`] neighbours at a time through the [`Lanes`] trait. Each
//! instruction-set level ([`Isa`]) has its own file and lane type: one AVX-512 register
//! (`avx512.rs`), two AVX2 registers (`avx2.rs`), or a plain array for any other target
//! (`portable.rs`). Explicit vector types matter: with plain `[f64; 8]` arrays the compiler
//! splits the accumulators into scalars and reassembles them badly (measured 7× slower for the
//! moment loop). Sums over neighbours stay lane-wise until [`Lanes::sum`], which is why the loop
//! vectorises at all (a scalar floating-point reduction cannot be reordered by the compiler).
//!
//! # Tokens and the one dispatch
//!
//! Each level is a token type (pulp's habit): `Avx512`, `Avx2Fma` and [`Portable`]. The x86
//! tokens have a private field and one constructor, `try_new`, which returns `Some` only when
//! `is_x86_feature_detected!` found every feature the level is compiled for; a value of the type
//! is the proof of detection. The x86 tokens and lane types live in private modules: nothing
//! outside `simd/` can name them, so code outside reaches their lanes only as `S::V` inside
//! [`WithIsa::with`], which [`dispatch`] calls with a token it holds. The `unsafe` calls into the
//! `#[target_feature]` instances and the intrinsics in the lane types rest on that, as stated once
//! in each level's file.
//!
//! Every kernel that depends on the level is a [`WithIsa`] (generic over the level, monomorphised,
//! inlined into each level's `#[target_feature]` instance) run through [`dispatch`], which picks
//! the level from a choice made once per process; the kernel lists the levels it has instances
//! for ([`WithIsa::LEVELS`]) and gets the best of them not above the active level.
//!
//! # Forcing a level: `KSPH_ISA`
//!
//! The environment variable `KSPH_ISA` (`avx512`, `avx2` or `portable`), read once at the first
//! dispatch, caps the level: the process runs at the best level the processor has that is not
//! above the request, so a level the processor lacks is never reached (`KSPH_ISA=avx512` on an
//! AVX2 machine runs AVX2). Unset, empty or unrecognised, it is ignored and the best level runs;
//! the older `KSPH_NO_SIMD` (any value) means `portable` when `KSPH_ISA` is not set.
//! [`available`] and [`active`] (public as `ksph::isa`) tell tests and studies which levels exist
//! and which one runs.

use std::ops::{Add, Mul, Neg, Sub};
use std::sync::OnceLock;

#[cfg(target_arch = "x86_64")]
mod avx2;
#[cfg(target_arch = "x86_64")]
mod avx512;
mod portable;

pub(crate) use portable::{Portable, V};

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
    const ALL: [Level; 3] = [Level::Avx512, Level::Avx2, Level::Portable];

    /// The name used by `KSPH_ISA`, [`available`] and [`active`].
    pub const fn name(self) -> &'static str {
        match self {
            Level::Portable => "portable",
            Level::Avx2 => "avx2",
            Level::Avx512 => "avx512",
        }
    }

    fn parse(s: &str) -> Option<Level> {
        Level::ALL.into_iter().find(|l| l.name() == s.trim())
    }

    /// Whether this processor has the level (always, for `Portable`).
    fn detected(self) -> bool {
        match self {
            Level::Portable => true,
            #[cfg(target_arch = "x86_64")]
            Level::Avx2 => avx2::Avx2Fma::try_new().is_some(),
            #[cfg(target_arch = "x86_64")]
            Level::Avx512 => avx512::Avx512::try_new().is_some(),
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }
}

/// Which levels a kernel has instances for; [`dispatch`] runs the best of them not above the
/// active level (portable is always among them).
#[derive(Clone, Copy, Debug)]
pub struct Levels {
    avx512: bool,
    avx2: bool,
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

/// The tokens this process runs with: those of the active level and of every level below it
/// that the processor has.
#[derive(Clone, Copy, Debug)]
struct Tokens {
    active: Level,
    #[cfg(target_arch = "x86_64")]
    avx512: Option<avx512::Avx512>,
    #[cfg(target_arch = "x86_64")]
    avx2: Option<avx2::Avx2Fma>,
}

/// The level `KSPH_ISA` (or the older `KSPH_NO_SIMD`) asks for, if any.
fn requested() -> Option<Level> {
    match std::env::var("KSPH_ISA") {
        Ok(v) if !v.trim().is_empty() => Level::parse(&v),
        _ => std::env::var_os("KSPH_NO_SIMD").map(|_| Level::Portable),
    }
}

/// Chosen once per process: detection, capped by the request.
fn tokens() -> &'static Tokens {
    static TOKENS: OnceLock<Tokens> = OnceLock::new();
    TOKENS.get_or_init(|| {
        let cap = requested().unwrap_or(Level::Avx512);
        #[cfg(target_arch = "x86_64")]
        let avx512 = if cap >= Level::Avx512 {
            avx512::Avx512::try_new()
        } else {
            None
        };
        #[cfg(target_arch = "x86_64")]
        let avx2 = if cap >= Level::Avx2 {
            avx2::Avx2Fma::try_new()
        } else {
            None
        };
        #[cfg(target_arch = "x86_64")]
        let active = if avx512.is_some() {
            Level::Avx512
        } else if avx2.is_some() {
            Level::Avx2
        } else {
            Level::Portable
        };
        #[cfg(not(target_arch = "x86_64"))]
        let active = {
            let _ = cap;
            Level::Portable
        };
        Tokens {
            active,
            #[cfg(target_arch = "x86_64")]
            avx512,
            #[cfg(target_arch = "x86_64")]
            avx2,
        }
    })
}

/// Runs `w` at the best of its [`WithIsa::LEVELS`] not above the active level: the one place
/// that turns the process's choice of level into a call of a `#[target_feature]` instance.
#[inline(always)]
pub fn dispatch<W: WithIsa>(w: W) -> W::Output {
    let _tokens = tokens();
    #[cfg(target_arch = "x86_64")]
    {
        if W::LEVELS.avx512
            && let Some(t) = _tokens.avx512
        {
            return t.vectorize(w);
        }
        if W::LEVELS.avx2
            && let Some(t) = _tokens.avx2
        {
            return t.vectorize(w);
        }
    }
    Portable.vectorize(w)
}

/// The instruction-set levels this processor has, best first (`"avx512"`, `"avx2"`,
/// `"portable"`): the values `KSPH_ISA` can force.
pub fn available() -> Vec<&'static str> {
    Level::ALL
        .into_iter()
        .filter(|l| l.detected())
        .map(Level::name)
        .collect()
}

/// The level this process runs the generated kernels at: the best available one, capped by
/// `KSPH_ISA` (read once).
pub fn active() -> &'static str {
    tokens().active.name()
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
use scalar_ops;

#[cfg(test)]
mod tests {
    use super::*;

    /// Every level the processor has computes what the portable lanes compute.
    #[test]
    fn vector_types_agree_with_the_portable_one() {
        let ops = Ops {
            a: [-8.9, -3.2, -0.7, 0.0, 0.3, 1.9, 4.2, 12.5],
            b: [0.5, -1.5, 2.0, -0.25, 3.0, 1.0, -4.0, 0.125],
        };
        let want = Portable.vectorize(ops);
        #[cfg(target_arch = "x86_64")]
        {
            if let Some(t) = avx2::Avx2Fma::try_new() {
                compare(&t.vectorize(ops), &want);
            }
            if let Some(t) = avx512::Avx512::try_new() {
                compare(&t.vectorize(ops), &want);
            }
        }
    }

    fn compare(got: &[[f64; LANES]; 6], want: &[[f64; LANES]; 6]) {
        for (g, w) in got.iter().zip(want) {
            for (x, y) in g.iter().zip(w) {
                assert!((x - y).abs() <= 4.0 * f64::EPSILON * y.abs().max(1.0), "{g:?} vs {w:?}");
            }
        }
    }

    #[derive(Clone, Copy)]
    struct Ops {
        a: [f64; LANES],
        b: [f64; LANES],
    }

    impl WithIsa for Ops {
        type Output = [[f64; LANES]; 6];
        #[inline(always)]
        fn with<S: Isa>(self, _: S) -> Self::Output {
            let (p, q) = (S::V::from_array(self.a), S::V::from_array(self.b));
            [
                S::fma(p, q, p).to_array(),
                p.select_lt(q, p, q).to_array(),
                p.abs().sqrt().to_array(),
                (p - 1.0).exp().to_array(),
                [p.sum(); LANES],
                compressed(p, q),
            ]
        }
    }

    /// The lanes of `p` below `q`, compressed, then their count in every remaining lane.
    #[inline(always)]
    fn compressed<L: Lanes>(p: L, q: L) -> [f64; LANES] {
        let mut d = [0.0; LANES];
        let k = p.compress_store(p.lt_mask(q), &mut d);
        d[k..].fill(k as f64);
        d
    }

    #[test]
    fn levels_parse_by_name_and_the_active_one_is_available() {
        for l in Level::ALL {
            assert_eq!(Level::parse(l.name()), Some(l));
        }
        assert_eq!(Level::parse("sse9"), None);
        assert!(available().contains(&active()), "{} not in {:?}", active(), available());
        assert_eq!(available().last(), Some(&"portable"));
    }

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

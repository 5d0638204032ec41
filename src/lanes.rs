//! A fixed-width bundle of `f64` lanes for the generated kernels.
//!
//! The generated assembly processes [`LANES`] neighbours at a time with plain element-wise
//! arithmetic on [`V`]; the compiler maps it onto whatever vector width the target has. Sums over
//! neighbours stay lane-wise until [`V::sum`], which is why the loop vectorises at all (a scalar
//! floating-point reduction cannot be reordered by the compiler).

use std::ops::{Add, Mul, Neg, Sub};

/// Neighbours processed per step of the generated loops.
pub const LANES: usize = 8;

/// [`LANES`] values, one per neighbour.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub struct V(pub [f64; LANES]);

impl V {
    pub const ZERO: V = V([0.0; LANES]);

    #[inline(always)]
    pub fn splat(v: f64) -> V {
        V([v; LANES])
    }

    /// The first [`LANES`] values of `s` (the batch is padded, so they exist).
    #[inline(always)]
    pub fn load(s: &[f64]) -> V {
        let mut out = [0.0; LANES];
        out.copy_from_slice(&s[..LANES]);
        V(out)
    }

    #[inline(always)]
    pub fn store(self, s: &mut [f64]) {
        s[..LANES].copy_from_slice(&self.0);
    }

    /// Sum of the lanes, pairwise (as accurate as a sequential sum, and shorter).
    #[inline(always)]
    pub fn sum(self) -> f64 {
        let v = self.0;
        ((v[0] + v[4]) + (v[2] + v[6])) + ((v[1] + v[5]) + (v[3] + v[7]))
    }
}

macro_rules! lanewise {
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
        impl $trait<f64> for V {
            type Output = V;
            #[inline(always)]
            fn $method(self, o: f64) -> V {
                let mut out = [0.0; LANES];
                for i in 0..LANES {
                    out[i] = self.0[i] $op o;
                }
                V(out)
            }
        }
    };
}

lanewise!(Add, add, +);
lanewise!(Sub, sub, -);
lanewise!(Mul, mul, *);

impl Neg for V {
    type Output = V;
    #[inline(always)]
    fn neg(self) -> V {
        V(self.0.map(|x| -x))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arithmetic_is_lanewise() {
        let a = V(std::array::from_fn(|i| i as f64));
        let b = V::splat(2.0);
        assert_eq!((a * b + a - b).0[3], 3.0 * 2.0 + 3.0 - 2.0);
        assert_eq!((a * 0.5).0[4], 2.0);
        assert_eq!(a.sum(), 28.0);
        assert_eq!((-a).0[1], -1.0);
    }
}

/// How `a · b + c` is computed: two roundings on targets without FMA, one with it.
pub trait Isa {
    fn fma(a: V, b: V, c: V) -> V;
}

/// `a · b + c` with a multiplication and an addition (any target).
pub struct Separate;

/// `a · b + c` fused (only inside code compiled with the `fma` target feature, where
/// `f64::mul_add` is one instruction rather than a library call).
pub struct Fused;

impl Isa for Separate {
    #[inline(always)]
    fn fma(a: V, b: V, c: V) -> V {
        a * b + c
    }
}

impl Isa for Fused {
    #[inline(always)]
    fn fma(a: V, b: V, c: V) -> V {
        let mut out = [0.0; LANES];
        for i in 0..LANES {
            out[i] = a.0[i].mul_add(b.0[i], c.0[i]);
        }
        V(out)
    }
}

impl V {
    /// `a` in the lanes where `self < bound`, `b` elsewhere.
    #[inline(always)]
    pub fn select_lt(self, bound: V, a: V, b: V) -> V {
        V(std::array::from_fn(|i| if self.0[i] < bound.0[i] { a.0[i] } else { b.0[i] }))
    }

    /// `a` in the lanes where `lo ≤ self < hi`, `b` elsewhere.
    #[inline(always)]
    pub fn select_in(self, lo: f64, hi: f64, a: V, b: V) -> V {
        V(std::array::from_fn(|i| if self.0[i] >= lo && self.0[i] < hi { a.0[i] } else { b.0[i] }))
    }

    /// `max(self, |o|)` lane by lane (for finite values; no NaN handling, no serial chain).
    #[inline(always)]
    pub fn max_abs(self, o: V) -> V {
        V(std::array::from_fn(|i| {
            let a = o.0[i].abs();
            if a > self.0[i] { a } else { self.0[i] }
        }))
    }

    #[inline(always)]
    pub fn sqrt(self) -> V {
        V(self.0.map(f64::sqrt))
    }

    /// `exp(x)` lane by lane, accurate to about 1 ulp, in plain arithmetic that vectorises:
    /// `x = n ln 2 + r` with `|r| ≤ ln 2 / 2` (Cody–Waite split of `ln 2`), `exp(r)` by its Taylor
    /// series to degree 13 (truncation `< r^14/14! < 2e-17`), times `2^n` built from its bits
    /// (as `2 · 2^{n−1}`, so that `n = 1024` near the top of the range still has a factor).
    /// Arguments are clamped to `[−708, 709]` (the kernels only need `[−9, 0]`): no branch, so
    /// the lanes vectorise.
    #[inline(always)]
    pub fn exp(self) -> V {
        const LOG2E: f64 = std::f64::consts::LOG2_E;
        const LN2_HI: f64 = 6.931_471_803_691_238_164_90e-1;
        const LN2_LO: f64 = 1.908_214_929_270_587_700_02e-10;
        // 1.5 · 2^52: adding and subtracting it rounds to the nearest integer.
        const SHIFTER: f64 = 6_755_399_441_055_744.0;
        let mut out = [0.0; LANES];
        for i in 0..LANES {
            let x = self.0[i].clamp(-708.0, 709.0);
            let t = x * LOG2E + SHIFTER;
            let n = t - SHIFTER;
            let r = (x - n * LN2_HI) - n * LN2_LO;
            let mut p = 1.0 / 6_227_020_800.0;
            p = p * r + 1.0 / 479_001_600.0;
            p = p * r + 1.0 / 39_916_800.0;
            p = p * r + 1.0 / 3_628_800.0;
            p = p * r + 1.0 / 362_880.0;
            p = p * r + 1.0 / 40_320.0;
            p = p * r + 1.0 / 5_040.0;
            p = p * r + 1.0 / 720.0;
            p = p * r + 1.0 / 120.0;
            p = p * r + 1.0 / 24.0;
            p = p * r + 1.0 / 6.0;
            p = p * r + 0.5;
            p = p * r + 1.0;
            p = p * r + 1.0;
            // n − 1 + 1023 in the exponent field: 2^{n−1}.
            let bits = t.to_bits().wrapping_sub(SHIFTER.to_bits()).wrapping_add(1022) << 52;
            out[i] = p * f64::from_bits(bits) * 2.0;
        }
        V(out)
    }
}

#[cfg(test)]
mod exp_tests {
    use super::*;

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
        assert!((clamped / (-708.0f64).exp() - 1.0).abs() < 4.0 * f64::EPSILON, "{clamped}");
    }
}

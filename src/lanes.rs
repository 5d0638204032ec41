//! A fixed-width bundle of `f64` lanes for the generated kernels.
//!
//! The generated assembly processes [`LANES`] neighbours at a time with plain element-wise
//! arithmetic on [`V`]; the compiler maps it onto whatever vector width the target has. Sums over
//! neighbours stay lane-wise until [`V::sum`], which is why the loop vectorises at all (a scalar
//! floating-point reduction cannot be reordered by the compiler).

// Lane loops index several arrays in step on purpose: that is the shape the vectoriser maps onto
// one instruction per operation.
#![allow(clippy::needless_range_loop)]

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
        let mut out = [0.0; LANES];
        for i in 0..LANES {
            out[i] = -self.0[i];
        }
        V(out)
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
        let mut out = [0.0; LANES];
        for i in 0..LANES {
            out[i] = if self.0[i] < bound.0[i] { a.0[i] } else { b.0[i] };
        }
        V(out)
    }

    /// `a` in the lanes where `lo ≤ self < hi`, `b` elsewhere.
    #[inline(always)]
    pub fn select_in(self, lo: f64, hi: f64, a: V, b: V) -> V {
        let mut out = [0.0; LANES];
        for i in 0..LANES {
            out[i] = if self.0[i] >= lo && self.0[i] < hi {
                a.0[i]
            } else {
                b.0[i]
            };
        }
        V(out)
    }

    /// `max(self, |o|)` lane by lane (for finite values; no NaN handling, no serial chain).
    #[inline(always)]
    pub fn max_abs(self, o: V) -> V {
        let mut out = [0.0; LANES];
        for i in 0..LANES {
            let a = o.0[i].abs();
            out[i] = if a > self.0[i] { a } else { self.0[i] };
        }
        V(out)
    }

    #[inline(always)]
    pub fn sqrt(self) -> V {
        let mut out = [0.0; LANES];
        for i in 0..LANES {
            out[i] = self.0[i].sqrt();
        }
        V(out)
    }

    /// `1 / max(self, floor)`.
    #[inline(always)]
    pub fn recip_at_least(self, floor: f64) -> V {
        let mut out = [0.0; LANES];
        for i in 0..LANES {
            out[i] = 1.0 / self.0[i].max(floor);
        }
        V(out)
    }

    /// `exp(x)` lane by lane, accurate to about 1 ulp, with [`Separate`] arithmetic; see
    /// [`V::exp_with`].
    #[inline(always)]
    pub fn exp(self) -> V {
        self.exp_with::<Separate>()
    }

    /// `exp(x)` lane by lane, accurate to about 1 ulp, in plain arithmetic that vectorises:
    /// `x = n ln 2 + r` with `|r| ≤ ln 2 / 2` (Cody–Waite split of `ln 2`), `exp(r)` by its Taylor
    /// series to degree 13 (truncation `< r^14/14! < 2e-17`) evaluated by Estrin's scheme (four
    /// dependent steps instead of thirteen), times `2^n` built from its bits (as `2 · 2^{n−1}`,
    /// so that `n = 1024` near the top of the range still has a factor). Arguments are clamped
    /// to `[−708, 709]` (the kernels only need `[−9, 0]`): no branch, so the lanes vectorise.
    #[inline(always)]
    pub fn exp_with<I: Isa>(self) -> V {
        const LOG2E: f64 = std::f64::consts::LOG2_E;
        const LN2_HI: f64 = 6.931_471_803_691_238e-1;
        const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
        // 1.5 · 2^52: adding and subtracting it rounds to the nearest integer.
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
        let mut x = V::ZERO;
        for i in 0..LANES {
            x.0[i] = self.0[i].clamp(-708.0, 709.0);
        }
        let t = I::fma(x, V::splat(LOG2E), V::splat(SHIFTER));
        let n = t - SHIFTER;
        let r = I::fma(n, V::splat(-LN2_LO), I::fma(n, V::splat(-LN2_HI), x));
        let c = |i: usize| V::splat(C[i]);
        let r2 = r * r;
        let r4 = r2 * r2;
        let r8 = r4 * r4;
        let q: [V; 7] = [
            I::fma(c(1), r, c(0)),
            I::fma(c(3), r, c(2)),
            I::fma(c(5), r, c(4)),
            I::fma(c(7), r, c(6)),
            I::fma(c(9), r, c(8)),
            I::fma(c(11), r, c(10)),
            I::fma(c(13), r, c(12)),
        ];
        let s0 = I::fma(q[1], r2, q[0]);
        let s1 = I::fma(q[3], r2, q[2]);
        let s2 = I::fma(q[5], r2, q[4]);
        let t0 = I::fma(s1, r4, s0);
        let t1 = I::fma(q[6], r4, s2);
        let p = I::fma(t1, r8, t0);
        let mut out = [0.0; LANES];
        for i in 0..LANES {
            // n − 1 + 1023 in the exponent field: 2^{n−1}.
            let bits = t.0[i].to_bits().wrapping_sub(SHIFTER.to_bits()).wrapping_add(1022) << 52;
            out[i] = p.0[i] * f64::from_bits(bits) * 2.0;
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
            let fused = V::splat(x).exp_with::<Fused>().0[0];
            worst = worst.max(((fused - x.exp()) / x.exp()).abs() / f64::EPSILON);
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

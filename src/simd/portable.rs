//! The portable level: eight lanes as a plain array, for any processor (and for the scalar uses
//! of the lane code in `kernel/`). Safe Rust only; the compiler maps the lane loops onto
//! whatever vector registers the baseline target has (SSE2 on x86-64).

// Lane loops index several arrays in step on purpose: that is the shape the vectoriser maps onto
// one instruction per operation.
#![allow(clippy::needless_range_loop)]

use super::lanes::{Isa, LANES, Lanes, Level, WithIsa, pow2_bits};
use std::ops::{Add, Mul, Neg, Sub};

/// The portable level's token. It proves nothing, so it is a plain unit struct anyone may build.
#[derive(Clone, Copy, Debug)]
pub struct Portable;

impl Portable {
    /// Runs `w` at this level: an ordinary (not `#[target_feature]`) function, out of line like
    /// the other levels' instances.
    #[inline(always)]
    pub fn vectorize<W: WithIsa>(self, w: W) -> W::Output {
        instance(self, w)
    }
}

fn instance<W: WithIsa>(isa: Portable, w: W) -> W::Output {
    w.with(isa)
}

impl Isa for Portable {
    type V = V;
    const LEVEL: Level = Level::Portable;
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

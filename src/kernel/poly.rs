//! Polynomials and Laurent polynomials in the radius `q` with exact rational coefficients, enough
//! to define the piecewise kernels and to derive their radial functions `F_m` exactly; then one
//! rounding per coefficient to evaluate them in `f64`.
//!
//! Exactness matters: a coefficient that should cancel to zero but is left at 1e-15 by rounding
//! becomes, after the recurrence `F_{m+1} = F_m'/q` divides by `q` twice, a spurious pole that
//! ruins the values near `q = 0`.

use crate::simd::Lanes;
use num_rational::Ratio;
use std::ops::{Add, Mul};

/// An exact rational coefficient.
pub type Rational = Ratio<i128>;

/// `n / d` as a [`Rational`].
pub fn rat(n: i128, d: i128) -> Rational {
    Rational::new(n, d)
}

fn to_f64(r: &Rational) -> f64 {
    // Both parts are far below 2^53 for every kernel here, so this rounds once.
    *r.numer() as f64 / *r.denom() as f64
}

/// `Σ_n c_n q^n` for `n = low, low + 1, …`; `low` may be negative (`F_m` of non-smooth terms).
#[derive(Clone, Debug, PartialEq)]
pub struct Laurent {
    pub low: i32,
    pub coeffs: Vec<Rational>,
}

impl Laurent {
    /// An ordinary polynomial with coefficients of `q^0, q^1, …`.
    pub fn poly(coeffs: &[Rational]) -> Laurent {
        Laurent {
            low: 0,
            coeffs: coeffs.to_vec(),
        }
        .trimmed()
    }

    /// `a + b q`.
    pub fn linear(a: Rational, b: Rational) -> Laurent {
        Laurent::poly(&[a, b])
    }

    pub fn pow(&self, n: u32) -> Laurent {
        (0..n).fold(Laurent::poly(&[rat(1, 1)]), |acc, _| &acc * self)
    }

    pub(crate) fn trimmed(mut self) -> Laurent {
        let zero = rat(0, 1);
        while self.coeffs.last() == Some(&zero) {
            self.coeffs.pop();
        }
        let lead = self.coeffs.iter().take_while(|c| **c == zero).count();
        self.coeffs.drain(..lead);
        self.low += lead as i32;
        if self.coeffs.is_empty() {
            self.low = 0;
        }
        self
    }

    /// `dF/dq`.
    fn derivative(&self) -> Laurent {
        let coeffs = self
            .coeffs
            .iter()
            .enumerate()
            .map(|(i, c)| c * Rational::from(i128::from(self.low + i as i32)))
            .collect();
        Laurent {
            low: self.low - 1,
            coeffs,
        }
        .trimmed()
    }

    /// `F / q`.
    fn over_q(mut self) -> Laurent {
        self.low -= 1;
        self
    }

    /// `F'(q)/q`: the radial recurrence of docs/method.md §7, term by term
    /// (`c_n q^n → n c_n q^(n−2)`).
    pub fn derivative_over_q(&self) -> Laurent {
        self.derivative().over_q()
    }

    pub fn scaled(mut self, s: Rational) -> Laurent {
        self.coeffs.iter_mut().for_each(|c| *c *= s);
        self.trimmed()
    }

    /// The `f64` version for evaluation.
    pub fn to_f64(&self) -> LaurentF64 {
        LaurentF64 {
            low: self.low,
            coeffs: self.coeffs.iter().map(to_f64).collect(),
        }
    }
}

impl Mul for &Laurent {
    type Output = Laurent;
    fn mul(self, o: &Laurent) -> Laurent {
        if self.coeffs.is_empty() || o.coeffs.is_empty() {
            return Laurent { low: 0, coeffs: vec![] };
        }
        let mut coeffs = vec![rat(0, 1); self.coeffs.len() + o.coeffs.len() - 1];
        for (i, a) in self.coeffs.iter().enumerate() {
            for (j, b) in o.coeffs.iter().enumerate() {
                coeffs[i + j] += a * b;
            }
        }
        Laurent {
            low: self.low + o.low,
            coeffs,
        }
        .trimmed()
    }
}

impl Add for &Laurent {
    type Output = Laurent;
    fn add(self, o: &Laurent) -> Laurent {
        if self.coeffs.is_empty() {
            return o.clone();
        }
        if o.coeffs.is_empty() {
            return self.clone();
        }
        let low = self.low.min(o.low);
        let high = (self.low + self.coeffs.len() as i32).max(o.low + o.coeffs.len() as i32);
        let mut coeffs = vec![rat(0, 1); (high - low) as usize];
        for (src, l) in [(self, self.low), (o, o.low)] {
            for (i, c) in src.coeffs.iter().enumerate() {
                coeffs[(l - low) as usize + i] += c;
            }
        }
        Laurent { low, coeffs }.trimmed()
    }
}

/// A [`Laurent`] polynomial rounded to `f64` for evaluation.
#[derive(Clone, Debug, PartialEq)]
pub struct LaurentF64 {
    pub low: i32,
    pub coeffs: Vec<f64>,
}

impl LaurentF64 {
    /// The value at `q`. Terms with negative powers are dropped below `q = 1e-30`: they only ever
    /// appear multiplied by a polynomial `P_{r,m}(y)` that vanishes faster (docs/method.md §7), so the
    /// product's limit is what dropping them gives, to within `1e-30` relative.
    #[inline]
    pub fn eval(&self, q: f64) -> f64 {
        const TINY: f64 = 1e-30;
        if self.low < 0 && q < TINY {
            // Only the non-negative powers survive: Σ_{n ≥ 0} c_n q^n.
            let skip = (-self.low) as usize;
            return horner(self.coeffs.get(skip..).unwrap_or(&[]), q);
        }
        horner(&self.coeffs, q) * q.powi(self.low)
    }
}

#[inline]
fn horner(coeffs: &[f64], q: f64) -> f64 {
    coeffs.iter().rev().fold(0.0, |acc, &c| acc * q + c)
}

#[inline(always)]
fn horner_lanes<L: Lanes>(coeffs: &[f64], q: L) -> L {
    // Unfused on purpose: the same kernel values on every instruction set (and in the scalar
    // `Kernel::radial`), so that the generated and reference paths weigh neighbours alike.
    coeffs.iter().rev().fold(L::ZERO, |acc, &c| acc * q + L::splat(c))
}

impl LaurentF64 {
    /// [`LaurentF64::eval`] on [`LANES`](crate::simd::LANES) radii at once;
    /// `inv_q = 1/max(q, 1e-30)`.
    #[inline(always)]
    pub(crate) fn eval_lanes<L: Lanes>(&self, q: L, inv_q: L) -> L {
        let full = horner_lanes(&self.coeffs, q);
        if self.low >= 0 {
            return (0..self.low).fold(full, |acc, _| acc * q);
        }
        let scaled = (0..-self.low).fold(full, |acc, _| acc * inv_q);
        let skip = (-self.low) as usize;
        let regular = horner_lanes(self.coeffs.get(skip..).unwrap_or(&[]), q);
        q.select_lt(L::splat(1e-30), regular, scaled)
    }
}

impl FactoredF64 {
    /// [`FactoredF64::eval`] on [`LANES`](crate::simd::LANES) radii at once (see
    /// [`LaurentF64::eval_lanes`]).
    #[inline(always)]
    pub(crate) fn eval_lanes<L: Lanes>(&self, q: L, inv_q: L) -> L {
        let c = self.cofactor.eval_lanes(q, inv_q);
        if self.p == 0 {
            return c;
        }
        let e = L::splat(self.a) - q;
        (0..self.p).fold(c, |acc, _| acc * e)
    }
}

/// `(a − q)^p · L(q)`: a piece of a compactly supported kernel in factored form, so that values
/// near the edge `q → a`, where the expanded polynomial would cancel catastrophically, keep their
/// full relative accuracy.
#[derive(Clone, Debug, PartialEq)]
pub struct Factored {
    pub a: Rational,
    pub p: u32,
    pub cofactor: Laurent,
}

impl Factored {
    /// A piece with no edge factor.
    pub fn plain(l: Laurent) -> Factored {
        Factored {
            a: rat(0, 1),
            p: 0,
            cofactor: l,
        }
    }

    /// `(a − q)^p · l`.
    pub fn times(a: Rational, p: u32, l: Laurent) -> Factored {
        Factored { a, p, cofactor: l }
    }

    /// `F'(q)/q` with `F' = (a − q)^{p−1} [(a − q) L' − p L]`.
    pub fn derivative_over_q(&self) -> Factored {
        if self.p == 0 {
            return Factored::plain(self.cofactor.derivative_over_q());
        }
        let l = &self.cofactor;
        let bracket = &(&Laurent::linear(self.a, rat(-1, 1)) * &l.derivative())
            + &l.clone().scaled(Rational::from(-i128::from(self.p)));
        Factored {
            a: self.a,
            p: self.p - 1,
            cofactor: bracket.over_q().trimmed(),
        }
    }

    /// The product multiplied out.
    pub fn expanded(&self) -> Laurent {
        &Laurent::linear(self.a, rat(-1, 1)).pow(self.p) * &self.cofactor
    }

    pub fn to_f64(&self) -> FactoredF64 {
        FactoredF64 {
            a: to_f64(&self.a),
            p: self.p as i32,
            cofactor: self.cofactor.to_f64(),
        }
    }
}

/// A [`Factored`] piece rounded to `f64` for evaluation.
#[derive(Clone, Debug, PartialEq)]
pub struct FactoredF64 {
    pub a: f64,
    pub p: i32,
    pub cofactor: LaurentF64,
}

impl FactoredF64 {
    #[inline]
    pub fn eval(&self, q: f64) -> f64 {
        let edge = if self.p == 0 { 1.0 } else { (self.a - q).powi(self.p) };
        edge * self.cofactor.eval(q)
    }
}

/// `∫_a^b f(q) dq` by 16-point Gauss–Legendre quadrature: exact (up to rounding) for
/// polynomials of degree ≤ 31, and free of the cancellation of integrating expanded monomials.
pub fn gauss_legendre(a: f64, b: f64, f: impl Fn(f64) -> f64) -> f64 {
    const N: usize = 16;
    let (mid, half) = (0.5 * (a + b), 0.5 * (b - a));
    let mut sum = 0.0;
    for i in 0..N {
        // Newton's iteration on P_N from the Chebyshev guess converges to full precision.
        let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (N as f64 + 0.5)).cos();
        let mut dp = 0.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=N {
                let k = k as f64;
                let p2 = ((2.0 * k - 1.0) * x * p1 - (k - 1.0) * p0) / k;
                p0 = p1;
                p1 = p2;
            }
            dp = N as f64 * (x * p1 - p0) / (x * x - 1.0);
            let dx = p1 / dp;
            x -= dx;
            if dx.abs() < 1e-16 {
                break;
            }
        }
        let w = 2.0 / ((1.0 - x * x) * dp * dp);
        sum += w * f(mid + half * x);
    }
    sum * half
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recurrence_on_a_cubic_term_gives_a_pole() {
        // w = q^3: F_1 = 3 q, F_2 = 3/q.
        let w = Laurent::poly(&[rat(0, 1), rat(0, 1), rat(0, 1), rat(1, 1)]);
        let f1 = w.derivative_over_q();
        assert_eq!(
            f1,
            Laurent {
                low: 1,
                coeffs: vec![rat(3, 1)]
            }
        );
        let f2 = f1.derivative_over_q().to_f64();
        assert_eq!(
            f2,
            LaurentF64 {
                low: -1,
                coeffs: vec![3.0]
            }
        );
        assert_eq!(f2.eval(0.5), 6.0);
        assert_eq!(f2.eval(0.0), 0.0);
    }

    #[test]
    fn cancelling_coefficients_cancel_exactly() {
        // (1 − q/2)^6 (1 + 3q + 35q²/12) has no q or q³ term, exactly.
        let w = &Laurent::linear(rat(1, 1), rat(-1, 2)).pow(6) * &Laurent::poly(&[rat(1, 1), rat(3, 1), rat(35, 12)]);
        assert_eq!(w.coeffs[1], rat(0, 1));
        assert_eq!(w.coeffs[3], rat(0, 1));
        assert_eq!(w.derivative_over_q().derivative_over_q().low, 0);
    }

    #[test]
    fn factored_recurrence_matches_the_expanded_one() {
        let factored = Factored::times(rat(2, 1), 4, Laurent::poly(&[rat(1, 16), rat(2, 16)]));
        let mut f = factored;
        for _ in 0..3 {
            let e = f.expanded().to_f64();
            let g = f.to_f64();
            for q in [0.1, 0.7, 1.3, 1.9] {
                let (a, b) = (e.eval(q), g.eval(q));
                assert!((a - b).abs() <= 1e-13 * a.abs().max(1.0), "{a} vs {b} at {q}");
            }
            f = f.derivative_over_q();
        }
    }

    #[test]
    fn quadrature_is_exact_for_polynomials() {
        let v = gauss_legendre(0.0, 2.0, |q| q.powi(13));
        assert!((v - 2f64.powi(14) / 14.0).abs() < 1e-12 * v);
    }
}
